//! Receding-horizon tracking (issue 13): the slip-unaware baseline plans the unicycle's motion, a
//! reachable reference is tracked exactly, bad references are clear errors.

use slipmpc::jobs::run::{run_closed_loop, summarize, TrackingSummary};
use slipmpc::jobs::{controller_settings, ocp_config};
use slipmpc::model::{slip_velocities, Params};
use slipmpc::mpc::{Controller, ControllerSettings, Horizon, Predictor};
use slipmpc::ocp::OcpConfig;
use slipmpc::scenario::Scenario;
use slipmpc::sim::{self, Phase, Plant};
use slipmpc::solver::Silent;
use std::path::PathBuf;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("slipmpc-tracking-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A rolling state of the paper's robot with forward speed `vx` and turn rate `om`.
fn rolling(vx: f64, om: f64) -> [f64; 8] {
    let p = Params::default();
    let (l, r) = (p.half_track, p.wheel_radius);
    [
        0.0,
        0.0,
        0.3,
        vx,
        0.0,
        om,
        -(vx + l * om) / r,
        -(vx - l * om) / r,
    ]
}

#[test]
fn the_rolling_predictor_plans_the_unicycle() {
    let p = Params::default();
    let ocp = OcpConfig {
        initial_state: rolling(0.5, 0.2),
        target: [2.0, 1.5, 0.8, 0.0, 0.0, 0.0, 0.0, 0.0],
        horizon: 4.0,
        intervals: 40,
        ..OcpConfig::default()
    };
    let mut settings = ControllerSettings::default();
    settings.planner.predictor = Predictor::Rolling;
    let mut c = Controller::new(&ocp, &settings).unwrap();
    let cmd = c.step(0.0, &ocp.initial_state).unwrap();
    assert_eq!(cmd.status.name(), "converged");
    let (z, u) = (cmd.plan_states(), cmd.plan_controls());
    let (l, r) = (p.half_track, p.wheel_radius);
    for (j, zj) in z.iter().enumerate() {
        // On the rolling manifold at every node: no lateral speed, no slip.
        let v = slip_velocities(&p, zj);
        let slip = v.iter().map(|s| s[0].hypot(s[1])).fold(0.0, f64::max);
        assert!(
            zj[4].abs() < 1e-8 && slip < 1e-8,
            "node {j}: vy {}, slip {slip}",
            zj[4]
        );
    }
    // The poses follow the unicycle kinematics x' = v cos θ, y' = v sin θ, θ' = ω with the wheel
    // speeds' v = −r (w1 + w2)/2 and ω = r (w2 − w1)/(2L): integrate them finely (RK4, v and ω
    // linear over each interval) and compare with the plan's nodes.
    let h = ocp.step();
    let mut pose = [z[0][0], z[0][1], z[0][2]];
    let speeds = |zj: &[f64; 8]| (-r * (zj[6] + zj[7]) / 2.0, r * (zj[7] - zj[6]) / (2.0 * l));
    let mut worst = 0.0_f64;
    for j in 0..u.len() {
        let ((va, wa), (vb, wb)) = (speeds(&z[j]), speeds(&z[j + 1]));
        let sub = 50;
        let dt = h / sub as f64;
        let f = |s: f64, q: [f64; 3]| {
            let (v, w) = (va + s * (vb - va), wa + s * (wb - wa));
            [v * q[2].cos(), v * q[2].sin(), w]
        };
        for k in 0..sub {
            let s0 = k as f64 / sub as f64;
            let ds = 1.0 / sub as f64;
            let add = |q: [f64; 3], d: [f64; 3], c: f64| std::array::from_fn(|i| q[i] + c * d[i]);
            let k1 = f(s0, pose);
            let k2 = f(s0 + ds / 2.0, add(pose, k1, dt / 2.0));
            let k3 = f(s0 + ds / 2.0, add(pose, k2, dt / 2.0));
            let k4 = f(s0 + ds, add(pose, k3, dt));
            pose = std::array::from_fn(|i| {
                pose[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
        }
        let e = (0..3)
            .map(|i| (pose[i] - z[j + 1][i]).abs())
            .fold(0.0, f64::max);
        worst = worst.max(e);
    }
    // The midpoint rule is second order: O(h²) over the horizon.
    assert!(worst < 2e-3, "largest pose difference {worst}");
}

/// A plant trajectory from a feasible input, written as a reference CSV.
fn plant_reference(dir: &std::path::Path) -> (PathBuf, [f64; 8]) {
    let z0 = rolling(1.0, 0.0);
    let mut plant = Plant::new(Params::default(), z0, sim::Settings::default()).unwrap();
    // Gentle torques: the wheels keep rolling on the dry floor.
    for k in 0..160 {
        let t = k as f64 * 0.05;
        let u = [1.5 * (0.4 * t).sin(), -1.0 + 0.5 * (0.3 * t).cos()];
        plant.advance(&Phase::motor(0.05, u)).unwrap();
    }
    assert!(
        plant.events().is_empty(),
        "the reference input must keep both wheels rolling"
    );
    let mut text = String::from("t,x,y,theta,vx,omega\n");
    let mut last = f64::NEG_INFINITY;
    for s in plant.samples() {
        if s.t > last {
            text += &format!(
                "{},{},{},{},{},{}\n",
                s.t, s.z[0], s.z[1], s.z[2], s.z[3], s.z[5]
            );
            last = s.t;
        }
    }
    let path = dir.join("plant.csv");
    std::fs::write(&path, text).unwrap();
    (path, z0)
}

#[test]
fn a_reachable_reference_is_tracked_to_a_millimetre() {
    let dir = temp_dir("reachable");
    let (file, z0) = plant_reference(&dir);
    let text = format!(
        "name = \"reachable\"\n[task]\ninitial_state = {z0:?}\nreference = {file:?}\nhorizon = 2.0\n\
         intervals = 40\nduration = 5.0\n"
    );
    let s = Scenario::from_toml(&text, &dir.join("reachable.toml")).unwrap();
    assert_eq!(s.mpc.horizon_for(&s.task), Horizon::Receding);
    let run = run_closed_loop(&s, &mut Silent).unwrap();
    assert_eq!(run.steps.len(), 100);
    let summary = summarize(&s, &run);
    let t = summary.tracking.expect("tracking metrics");
    eprintln!("reachable reference: {t:?}");
    assert!(t.max_lateral_error <= 1e-3, "{t:?}");
    assert_eq!(t.fallbacks, 0);
    // A tracking run's success is the tracking criterion, its final error the position error
    // against the reference at the end (not the unused `[task] target`).
    assert!(t.success && summary.success, "{t:?}");
    assert_eq!(summary.final_error, t.final_position_error);
    assert!(t.final_position_error <= 1e-3, "{t:?}");
    assert_eq!(summary.tolerance, s.task.band);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn bad_references_are_errors_naming_the_file_the_row_and_the_column() {
    let dir = temp_dir("bad");
    let scenario = |reference: &str| {
        format!(
            "[task]\ninitial_state = [0.0,0.0,0.0,0.0,0.0,0.0,0.0,0.0]\nreference = {reference}\n\
             horizon = 2.0\nintervals = 40\nduration = 5.0\n"
        )
    };
    let cases = [
        (
            "nan.csv",
            "t,x,y,theta\n0,0,0,0\n0.1,0,nan,0\n",
            "row 2 (line 3), column `y`",
        ),
        (
            "back.csv",
            "t,x,y,theta\n0,0,0,0\n0.2,0,0,0\n0.1,0,0,0\n",
            "row 3 (line 4), column `t`",
        ),
        (
            "cols.csv",
            "t,x,theta\n0,0,0\n1,1,0\n",
            "missing column `y`",
        ),
    ];
    for (name, body, want) in cases {
        std::fs::write(dir.join(name), body).unwrap();
        let e = Scenario::from_toml(&scenario(&format!("\"{name}\"")), &dir.join("s.toml"))
            .unwrap_err();
        let msg = e.to_string();
        assert_eq!(e.key(), Some("task.reference"), "{msg}");
        assert!(msg.contains(name) && msg.contains(want), "{msg}");
    }
    let e = Scenario::from_toml(&scenario("\"absent.csv\""), &dir.join("s.toml")).unwrap_err();
    assert!(e.to_string().contains("absent.csv"), "{e}");
    let e = Scenario::from_toml(
        &scenario("{ shape = \"circle\", radius = -1.0 }"),
        &dir.join("s.toml"),
    )
    .unwrap_err();
    assert!(e.to_string().contains("radius"), "{e}");
    for share in ["0.0", "1.5", "nan"] {
        let text = scenario("{ shape = \"circle\" }") + &format!("min_in_band = {share}\n");
        let e = Scenario::from_toml(&text, &dir.join("s.toml")).unwrap_err();
        assert_eq!(e.key(), Some("task.min_in_band"), "{e}");
    }
    // A receding horizon needs a duration.
    let text = "[task]\ninitial_state = [0.0,0.0,0.0,0.0,0.0,0.0,0.0,0.0]\ntarget = [0.0,0.0,0.0,0.0,0.0,0.0,0.0,0.0]\nhorizon = 2.0\nintervals = 40\n[mpc]\nhorizon = \"receding\"\n";
    let e = Scenario::from_toml(text, &dir.join("s.toml")).unwrap_err();
    assert_eq!(e.key(), Some("task.duration"), "{e}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_receding_controller_keeps_its_window() {
    let s = Scenario::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/track-circle-dry.toml"
    ))
    .unwrap();
    let mut c = Controller::new(&ocp_config(&s), &controller_settings(&s)).unwrap();
    assert_eq!(c.steps(), None);
    let mut plant = Plant::new(s.plant, s.task.initial_state, sim::Settings::default()).unwrap();
    for _ in 0..10 {
        let cmd = c.step(plant.time(), &plant.state()).unwrap();
        assert_eq!(cmd.plan_controls().len(), s.task.intervals);
        plant.run(cmd.phases()).unwrap();
    }
}

/// The tracking summary of the closed loop of `scenarios/{name}.toml`, a reference whose peak lateral
/// acceleration reaches 0.9 of the floor's grip.
fn ice_tracking(name: &str) -> TrackingSummary {
    let s = Scenario::load(format!(
        "{}/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let r = s.task.reference.as_ref().unwrap();
    assert!(r.peak_lateral_acceleration() >= 0.9 * s.plant.mu_static * s.plant.gravity);
    let run = run_closed_loop(&s, &mut Silent).unwrap();
    summarize(&s, &run).tracking.unwrap()
}

/// The ice targets on the paper's robot (`scenarios/track-eight-ice-offset*.toml`): a constant-speed
/// figure-eight at 0.904 μ_s g, started 0.3 m beside the path. The rolling baseline corrects as if the
/// grip were unlimited, the wheels slide and it spins off the path; the hybrid predictor knows the
/// friction limit, rejoins the path within the band and stays there.
#[test]
fn on_ice_the_hybrid_predictor_tracks_where_the_rolling_baseline_spins_out() {
    let (hybrid, rolling) = std::thread::scope(|s| {
        let rolling = s.spawn(|| ice_tracking("track-eight-ice-offset-rolling"));
        (
            ice_tracking("track-eight-ice-offset"),
            rolling.join().unwrap(),
        )
    });
    eprintln!("hybrid {hybrid:?}\nrolling {rolling:?}");
    assert!(hybrid.in_band_fraction >= 0.9, "{hybrid:?}");
    assert!(
        hybrid.rms_lateral_error <= rolling.rms_lateral_error / 3.0,
        "hybrid {} vs rolling {}",
        hybrid.rms_lateral_error,
        rolling.rms_lateral_error
    );
}

/// The same ice target on zoo robots (`scenarios/track-eight-ice-offset-<robot>.toml`): started 0.3 m
/// beside the path, the hybrid predictor rejoins it and meets the tracking criterion (in band for at
/// least 90 % of the time, no fallback step). Their rolling baselines, which spin off the path with a
/// fallback at most steps, take minutes each and are measured in the README instead.
#[test]
fn on_ice_the_hybrid_predictor_tracks_on_zoo_robots_without_a_fallback() {
    let names = [
        "track-eight-ice-offset-jackal",
        "track-eight-ice-offset-pioneer-3dx",
        "track-eight-ice-offset-husky",
    ];
    let results: Vec<TrackingSummary> = std::thread::scope(|s| {
        let handles: Vec<_> = names
            .iter()
            .map(|name| s.spawn(move || ice_tracking(name)))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (name, t) in names.iter().zip(&results) {
        assert!(t.in_band_fraction >= 0.9, "{name}: {t:?}");
        assert_eq!(t.fallbacks, 0, "{name}: {t:?}");
        assert!(t.success, "{name}: {t:?}");
    }
}
