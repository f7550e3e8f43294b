//! Reliability (issue 6): bad input is rejected with file, key and value and never panics (a
//! property test mutates scenario files and pushes them through parse, validate, solve and run);
//! CLI faults exit non-zero with a clear message; a failed run leaves no complete-looking output;
//! injected solver faults are recorded with their status and fall back; disturbances are
//! reproducible from their seed; the friction patch is crossed exactly.

use proptest::prelude::*;
use slipmpc::jobs::run::{run, run_closed_loop, summarize, RunOptions};
use slipmpc::jobs::{mpc_settings, ocp_config, planner_settings};
use slipmpc::model::{Mode, Params};
use slipmpc::mpc::{self, ClosedLoopProblem, Planner};
use slipmpc::scenario::{InputError, Scenario};
use slipmpc::sim::{FrictionPatch, Phase, Plant, Settings};
use slipmpc::solver::{Silent, SolverStatus};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A short, cheap scenario (N = 5): the base of the mutations.
const BASE: &str = r#"name = "fuzz"
[robot]
mu_static = 0.7
mu_dynamic = 0.6
wheel_radius = 4.0
[task]
initial_state = [0.0, 1.0, 0.5, 0.0, 0.0, 0.0, 0.5, 0.5]
target = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
free = []
horizon = 2.0
intervals = 5
tolerance = 0.5
[cost]
terminal = 1e4
motor = [0.3, 0.3]
penalty_schedule = [1.0, 10.0, 100.0]
[plant]
mu_dynamic = 0.5
[mpc]
guard_ratio = 1.05
[disturbance]
seed = 3
noise = [0.01, 0.01, 0.0, 0.0, 0.0, 0.0, 0.01, 0.01]
[disturbance.push]
time = 1.0
lateral = 0.2
"#;

fn parse(text: &str) -> Result<Scenario, InputError> {
    Scenario::from_toml(text, Path::new("dir/fuzz-case.toml"))
}

fn ci_short() -> Scenario {
    Scenario::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/ci-short.toml")).unwrap()
}

/// The key of the `Invalid` error for `text` (and the message names the file and the value).
fn invalid_key(text: &str) -> String {
    match parse(text) {
        Err(e @ InputError::Invalid { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("fuzz-case.toml"), "{msg}");
            e.key().unwrap().to_owned()
        }
        other => panic!("expected an Invalid error for\n{text}\ngot {other:?}"),
    }
}

fn replace(old: &str, new: &str) -> String {
    assert!(BASE.contains(old), "{old}");
    BASE.replacen(old, new, 1)
}

#[test]
fn base_parses_with_its_disturbances() {
    let s = parse(BASE).unwrap();
    assert_eq!(s.disturbance.seed, 3);
    assert_eq!(s.disturbance.push.unwrap().time, 1.0);
    assert_eq!(s.disturbance.noise[6], 0.01);
    assert_eq!(s.plant.mu_dynamic, 0.5);
}

#[test]
fn every_bad_value_names_its_key() {
    let cases: &[(&str, &str, &str)] = &[
        ("horizon = 2.0", "horizon = nan", "task.horizon"),
        ("horizon = 2.0", "horizon = -1.0", "task.horizon"),
        ("intervals = 5", "intervals = 0", "task.intervals"),
        (
            "intervals = 5",
            "intervals = 100000000000",
            "task.intervals",
        ),
        ("tolerance = 0.5", "tolerance = inf", "task.tolerance"),
        ("free = []", "free = [\"z\"]", "task.free"),
        (
            "initial_state = [0.0, 1.0, 0.5, 0.0, 0.0, 0.0, 0.5, 0.5]",
            "initial_state = [0.0, 1.0, 0.5]",
            "task.initial_state",
        ),
        (
            "target = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
            "target = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -inf]",
            "task.target[7] (w2)",
        ),
        ("mu_static = 0.7", "mu_static = 0.5", "robot.mu_static"),
        (
            "wheel_radius = 4.0",
            "wheel_radius = 0.0",
            "robot.wheel_radius",
        ),
        (
            "[robot]\n",
            "[robot]\nbody_inertia = -2.0\n",
            "robot.body_inertia",
        ),
        ("[robot]\n", "[robot]\nbody_mass = nan\n", "robot.body_mass"),
        (
            "[plant]\n",
            "[plant]\nwheel_inertia = 0.0\n",
            "plant.wheel_inertia",
        ),
        ("terminal = 1e4", "terminal = -1.0", "cost.terminal"),
        (
            "penalty_schedule = [1.0, 10.0, 100.0]",
            "penalty_schedule = [1.0, 100.0, 10.0]",
            "cost.penalty_schedule",
        ),
        ("guard_ratio = 1.05", "guard_ratio = 0.5", "mpc.guard_ratio"),
        ("seed = 3", "seed = -3", "disturbance.seed"),
        (
            "noise = [0.01, 0.01, 0.0, 0.0, 0.0, 0.0, 0.01, 0.01]",
            "noise = [0.01, 0.01]",
            "disturbance.noise",
        ),
        (
            "noise = [0.01, 0.01, 0.0, 0.0, 0.0, 0.0, 0.01, 0.01]",
            "noise = [0.01, 0.01, 0.0, -1.0, 0.0, 0.0, 0.01, 0.01]",
            "disturbance.noise[3] (vx)",
        ),
        (
            "noise = [0.01, 0.01, 0.0, 0.0, 0.0, 0.0, 0.01, 0.01]",
            "noise = [0.01, 0.01, 0.0, 0.0, nan, 0.0, 0.01, 0.01]",
            "disturbance.noise[4] (vy)",
        ),
        ("time = 1.0", "time = 2.0", "disturbance.push.time"),
        ("lateral = 0.2", "lateral = inf", "disturbance.push.lateral"),
    ];
    for (old, new, key) in cases {
        assert_eq!(invalid_key(&replace(old, new)), *key, "{new}");
    }
    let patch = |body: &str| format!("{BASE}[disturbance.patch]\n{body}\n");
    assert_eq!(
        invalid_key(&patch("x = [1.0, 0.0]\ny = [0.0, 1.0]\nscale = 0.5")),
        "disturbance.patch.x"
    );
    assert_eq!(
        invalid_key(&patch("x = [0.0, 1.0]\ny = [0.0]\nscale = 0.5")),
        "disturbance.patch.y"
    );
    assert_eq!(
        invalid_key(&patch("x = [0.0, 1.0]\ny = [0.0, 1.0]\nscale = 0.0")),
        "disturbance.patch.scale"
    );
}

#[test]
fn unknown_keys_and_wrong_types_are_parse_errors_naming_the_key() {
    for (old, new, word) in [
        ("seed = 3", "seed = 3\nsigma = 1.0", "sigma"),
        ("lateral = 0.2", "lateral = 0.2\nangle = 1.0", "angle"),
        ("seed = 3", "seed = \"three\"", "seed"),
        ("horizon = 2.0", "horizon = \"long\"", "horizon"),
        ("[plant]\n", "[plant]\nmu_kinetic = 0.5\n", "mu_kinetic"),
    ] {
        match parse(&replace(old, new)) {
            Err(e @ InputError::Parse { .. }) => {
                let msg = e.to_string();
                assert!(
                    msg.contains("fuzz-case.toml") && msg.contains(word),
                    "{msg}"
                );
            }
            other => panic!("{new}: expected a parse error, got {other:?}"),
        }
    }
}

/// Every number in a finished run's summary that must be finite.
fn assert_finite_summary(s: &slipmpc::jobs::run::RunSummary) {
    assert!(s.final_state.iter().all(|v| v.is_finite()), "{s:?}");
    for v in [
        s.final_error,
        s.motor_energy,
        s.closed_loop_cost,
        s.energy_residual,
    ] {
        assert!(v.is_finite(), "{s:?}");
    }
    for st in &s.steps {
        assert!(
            st.alpha.is_finite() && st.torque.iter().all(|u| u.is_finite()),
            "{st:?}"
        );
    }
}

/// Parse, validate, solve the open-loop problem and run the closed loop; nothing may panic, and
/// whatever finishes has finite outputs. Larger problems only go through parse and validate (to
/// keep the test cheap).
fn exercise(text: &str) {
    let Ok(s) = parse(text) else { return };
    let cheap = s.task.intervals <= 8 && s.task.horizon <= 10.0;
    if !cheap {
        return;
    }
    let settings = planner_settings(&s);
    if let Ok(mut planner) = Planner::new(ocp_config(&s), &settings) {
        if let Ok(plan) = planner.solve_cold(&settings, &mut Silent) {
            if plan.status() == SolverStatus::Converged {
                assert!(plan.objective.is_finite() && plan.final_error.is_finite());
                assert!(plan.x.iter().all(|v| v.is_finite()));
            }
        }
    }
    if let Ok(run) = run_closed_loop(&s, &mut Silent) {
        assert_finite_summary(&summarize(&s, &run));
    }
}

const TOKENS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "0.0",
    "1e308",
    "-1e308",
    "1e-300",
    "3",
    "\"x\"",
    "[]",
    "[1.0, 2.0]",
    "true",
    "{}",
    "0.3",
    "7.5",
    "[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
];

/// `BASE` with one mutation: a value replaced, a line dropped, doubled or truncated, or an
/// unknown key added.
fn mutate(line: usize, kind: u8, token: usize, cut: usize) -> String {
    let lines: Vec<&str> = BASE.lines().collect();
    let i = line % lines.len();
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    match kind % 5 {
        0 => {
            if let Some((k, _)) = lines[i].split_once(" = ") {
                out[i] = format!("{k} = {}", TOKENS[token % TOKENS.len()]);
            }
        }
        1 => {
            out.remove(i);
        }
        2 => out.insert(i, lines[i].to_string()),
        3 => {
            let l = lines[i];
            out[i] = l[..cut.min(l.len())].to_string();
        }
        _ => out.insert(i + 1, format!("unknown_{token} = 1")),
    }
    out.join("\n")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_scenarios_never_panic(line in 0usize..40, kind in 0u8..5, token in 0usize..64, cut in 0usize..40) {
        exercise(&mutate(line, kind, token, cut));
    }

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = parse(&text);
    }

    #[test]
    fn random_values_in_range_run_without_nan(
        y in -2.0f64..2.0, theta in -3.0f64..3.0, w in -3.0f64..3.0,
        mu in 0.05f64..1.5, noise in 0.0f64..0.05, push in -1.0f64..1.0,
    ) {
        let text = BASE
            .replacen("[0.0, 1.0, 0.5, 0.0, 0.0, 0.0, 0.5, 0.5]",
                &format!("[0.0, {y}, {theta}, 0.0, 0.0, 0.0, {w}, {}]", -w), 1)
            .replacen("[plant]\nmu_dynamic = 0.5", &format!("[plant]\nmu_dynamic = {mu}\nmu_static = {}", mu + 0.1), 1)
            .replacen("noise = [0.01, 0.01,", &format!("noise = [{noise}, {noise},"), 1)
            .replacen("lateral = 0.2", &format!("lateral = {push}"), 1);
        exercise(&text);
    }
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slipmpc"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("slipmpc-rel-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn fails_with(args: &[&str], needles: &[&str]) {
    let out = bin().args(args).output().unwrap();
    assert!(!out.status.success(), "{args:?} succeeded");
    let err = String::from_utf8_lossy(&out.stderr);
    for n in needles {
        assert!(err.contains(n), "{args:?}: stderr lacks `{n}`:\n{err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn cli_faults_exit_non_zero_with_a_clear_message() {
    let d = tmp("cli");
    let missing = d.join("nope.toml");
    let m = missing.to_str().unwrap();
    fails_with(&["run", m], &["cannot read scenario file", "nope.toml"]);
    fails_with(&["solve", m], &["nope.toml"]);
    fails_with(&["sweep", m], &["nope.toml"]);
    let bad = d.join("bad.toml");
    std::fs::write(&bad, "[task\nhorizon = = 3").unwrap();
    fails_with(&["run", bad.to_str().unwrap()], &["bad.toml"]);
    let range = d.join("range.toml");
    std::fs::write(&range, BASE.replacen("horizon = 2.0", "horizon = -2.0", 1)).unwrap();
    fails_with(
        &["run", range.to_str().unwrap()],
        &["range.toml", "task.horizon", "-2.0"],
    );
    let scen = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/ci-short.toml");
    let s = scen.to_str().unwrap();
    // An output folder inside a file cannot be created.
    fails_with(
        &["run", s, "--out", "/dev/null/out", "--no-plots"],
        &["/dev/null/out"],
    );
    fails_with(
        &["sweep", "sweeps/ci.toml", "--out", "/dev/null/out"],
        &["/dev/null/out"],
    );
    fails_with(&["sweep", "sweeps/ci.toml", "--shard", "3/3"], &["--shard"]);
    fails_with(
        &["merge", d.to_str().unwrap(), "--out", d.to_str().unwrap()],
        &["sweep.json"],
    );
}

#[test]
fn a_failed_run_leaves_no_summary() {
    let d = tmp("failed-run");
    // An earlier run's summary, and a folder where trajectory.csv should go: writing fails.
    std::fs::write(d.join("summary.json"), "{}").unwrap();
    std::fs::create_dir(d.join("trajectory.csv")).unwrap();
    std::fs::write(d.join("trajectory.csv").join("x"), "x").unwrap();
    let s = ci_short();
    let opts = RunOptions { plots: false };
    assert!(run(&s, &d, opts, &mut Silent).is_err());
    assert!(!d.join("summary.json").exists(), "stale summary left");
    let names: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.contains(".tmp")), "{names:?}");
    // The same folder, repaired, gets a complete run.
    std::fs::remove_dir_all(d.join("trajectory.csv")).unwrap();
    run(&s, &d, opts, &mut Silent).unwrap();
    assert!(d.join("summary.json").exists() && d.join("trajectory.csv").exists());
}

/// Runs `ci-short` with faults injected at steps 2 and 3 by `inject`.
fn with_faults(inject: impl FnOnce(&mut mpc::Faults)) -> (mpc::ClosedLoop, Scenario) {
    let s = ci_short();
    let mut settings = mpc_settings(&s);
    inject(&mut settings.faults);
    let problem = ClosedLoopProblem {
        ocp: ocp_config(&s),
        plant: s.plant,
    };
    (mpc::run(&problem, &settings, &mut Silent).unwrap(), s)
}

fn check_fault(run: &mpc::ClosedLoop, s: &Scenario, status: SolverStatus) {
    assert_eq!(run.steps.len(), s.task.intervals);
    for k in [2, 3] {
        assert!(run.steps[k].fallback, "step {k}");
        assert_eq!(run.steps[k].status, status, "step {k}");
    }
    let sum = summarize(s, run);
    assert_eq!(sum.fallbacks, 2);
    assert_eq!(sum.faults.injected_steps, 2);
    assert_eq!(sum.faults.fallbacks.total(), 2);
    assert!(sum.faults.failed_solves.total() >= 2);
    assert_finite_summary(&sum);
    let json = serde_json::to_value(&sum).unwrap();
    assert_eq!(json["faults"]["fallbacks"][status.name()], 2, "{json}");
}

#[test]
fn injected_iteration_limits_fall_back_and_are_counted() {
    let (run, s) = with_faults(|f| f.iteration_limit_at = vec![2, 3]);
    check_fault(&run, &s, SolverStatus::IterationLimit);
}

#[test]
fn injected_time_limits_fall_back_and_are_counted() {
    let (run, s) = with_faults(|f| f.time_limit_at = vec![2, 3]);
    check_fault(&run, &s, SolverStatus::TimeLimit);
}

#[test]
fn a_nan_from_the_model_falls_back_and_is_counted() {
    let (run, s) = with_faults(|f| f.nan_model_at = vec![2, 3]);
    check_fault(&run, &s, SolverStatus::NumericalFailure);
    assert!(summarize(&s, &run).success);
}

#[test]
fn a_fault_at_the_first_step_still_completes() {
    let (run, s) = with_faults(|f| f.nan_model_at = vec![0]);
    assert!(run.steps[0].fallback);
    assert_finite_summary(&summarize(&s, &run));
}

fn disturbed(seed: u64) -> Scenario {
    let mut s = ci_short();
    s.disturbance.seed = seed;
    s.disturbance.noise = [0.01, 0.01, 0.005, 0.01, 0.0, 0.01, 0.02, 0.02];
    s.disturbance.push = Some(slipmpc::sim::disturbance::Push {
        time: 1.3,
        lateral: 0.4,
    });
    s
}

fn strip_timings(mut v: serde_json::Value) -> serde_json::Value {
    v["wall_ms"] = serde_json::Value::Null;
    v["solve_ms"] = serde_json::Value::Null;
    for step in v["steps"].as_array_mut().unwrap() {
        step["solve_ms"] = serde_json::Value::Null;
    }
    v
}

#[test]
fn disturbances_are_reproducible_from_the_seed() {
    let go = |s: &Scenario| {
        let run = run_closed_loop(s, &mut Silent).unwrap();
        let sum = summarize(s, &run);
        assert_finite_summary(&sum);
        (run, strip_timings(serde_json::to_value(&sum).unwrap()))
    };
    let (run, a) = go(&disturbed(11));
    let (_, b) = go(&disturbed(11));
    let (_, c) = go(&disturbed(12));
    assert_eq!(a, b);
    assert_ne!(a["final_state"], c["final_state"]);
    // The push lands on time: vy jumps by 0.4 at t = 1.3 (rows just before and after).
    assert_eq!(run.disturbance.push_applied_at, Some(1.3));
    assert_eq!(run.disturbance.noisy_measurements, 10);
    let at: Vec<_> = run
        .plant
        .samples()
        .iter()
        .filter(|x| (x.t - 1.3).abs() < 1e-12)
        .collect();
    assert!(at.len() >= 2, "{at:?}");
    let jump = at.last().unwrap().z[4] - at[0].z[4];
    assert!((jump - 0.4).abs() < 1e-9, "vy jump {jump}");
    // Without noise the measured state is the plant's: same run as the undisturbed one.
    let mut quiet = ci_short();
    quiet.disturbance.seed = 99;
    let (_, q1) = go(&quiet);
    let (_, q0) = go(&ci_short());
    assert_eq!(q1, q0);
}

/// Rolling straight along +x at 1 m/s with no torque: no friction is needed, so the robot crosses
/// a patch `x ∈ [0.5, 1.0]` at exactly t = 0.5 and t = 1.0.
#[test]
fn the_friction_patch_is_crossed_exactly() {
    let p = Params::default();
    let z0 = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -0.25, -0.25];
    let mut plant = Plant::new(p, z0, Settings::default()).unwrap();
    let patch = FrictionPatch {
        x: [0.5, 1.0],
        y: [-1.0, 1.0],
        scale: 0.5,
    };
    plant.set_friction_patch(Some(patch)).unwrap();
    assert!(!plant.on_patch());
    plant.advance(&Phase::motor(0.75, [0.0; 2])).unwrap();
    assert!(plant.on_patch());
    assert_eq!(plant.params().mu_dynamic, 0.3);
    plant.advance(&Phase::motor(0.75, [0.0; 2])).unwrap();
    assert!(!plant.on_patch());
    assert_eq!(plant.params().mu_dynamic, 0.6);
    let c = plant.patch_crossings();
    assert_eq!(c.len(), 2, "{c:?}");
    assert!(c[0].entered && !c[1].entered);
    assert!(
        (c[0].t - 0.5).abs() < 1e-11 && (c[1].t - 1.0).abs() < 1e-11,
        "{c:?}"
    );
    assert!(plant.energy_residual().abs() < 1e-9);
}

/// Accelerating with a torque that rolling on normal ground supports but not on an icy patch: the
/// wheels start to slide exactly at the crossing.
#[test]
fn a_slippery_patch_makes_rolling_wheels_slide_at_its_edge() {
    let p = Params::default();
    let z0 = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -0.25, -0.25];
    let mut plant = Plant::new(p, z0, Settings::default()).unwrap();
    plant
        .set_friction_patch(Some(FrictionPatch {
            x: [0.5, 5.0],
            y: [-1.0, 1.0],
            scale: 0.05,
        }))
        .unwrap();
    plant.advance(&Phase::motor(0.6, [-2.0, -2.0])).unwrap();
    let c = plant.patch_crossings();
    assert_eq!(c.len(), 1, "{c:?}");
    let e = plant.events();
    assert!(!e.is_empty(), "no slip at the patch");
    assert_eq!(e[0].to, Mode::Sliding);
    assert!((e[0].t - c[0].t).abs() < 1e-12, "{e:?} {c:?}");
    // The robot is on the boundary then: interpolate from the samples around the crossing.
    let s = plant
        .samples()
        .iter()
        .find(|s| (s.t - c[0].t).abs() < 1e-12)
        .unwrap();
    assert!((s.z[0] - 0.5).abs() < 1e-9, "x at the crossing {}", s.z[0]);
    assert!(plant.energy_residual().abs() < 1e-8);
}

#[test]
fn a_closed_loop_over_a_patch_runs_and_records_the_crossings() {
    let mut s = ci_short();
    s.disturbance.patch = Some(FrictionPatch {
        x: [-1.0, 1.0],
        y: [0.2, 0.6],
        scale: 0.5,
    });
    let run = run_closed_loop(&s, &mut Silent).unwrap();
    let sum = summarize(&s, &run);
    assert_finite_summary(&sum);
    assert!(!sum.patch_crossings.is_empty(), "{sum:?}");
    assert!(sum.energy_residual.abs() < 1e-6);
}
