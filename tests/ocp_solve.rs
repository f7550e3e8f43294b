//! The embedded OCP solved by the paper's scheme against MODEL.md's reference optima, and the
//! solver's behaviour on degenerate and unfinishable problems.

mod common;

use slipmpc::mpc::{Planner, PlannerSettings};
use slipmpc::ocp::OcpConfig;
use slipmpc::solver::{Silent, SolverStatus};

fn task2() -> OcpConfig {
    OcpConfig::paper_task2()
}

fn solve(cfg: OcpConfig, settings: &PlannerSettings) -> slipmpc::mpc::Plan {
    let mut planner = Planner::new(cfg, settings).unwrap();
    planner.solve_cold(settings, &mut Silent).unwrap()
}

#[test]
fn task1_reaches_the_reference_optimum() {
    let plan = solve(OcpConfig::default(), &PlannerSettings::default());
    assert_eq!(plan.status(), SolverStatus::Converged);
    assert!(plan.max_defect <= 1e-8, "max defect {}", plan.max_defect);
    // MODEL.md §3: J ≈ 89.15 (independent implementation).
    assert!(
        (plan.objective - 89.15).abs() <= 0.005 * 89.15,
        "J = {}",
        plan.objective
    );
    assert_eq!(plan.result.stages.len(), 6);
    let t = plan.terms;
    assert!((t.terminal + t.motor + t.slip - plan.objective).abs() < 1e-9);
}

#[test]
fn task2_reaches_the_reference_optimum() {
    let plan = solve(task2(), &PlannerSettings::default());
    assert_eq!(plan.status(), SolverStatus::Converged);
    assert!(plan.max_defect <= 1e-8, "max defect {}", plan.max_defect);
    assert!(
        (plan.objective - 99.27).abs() <= 0.005 * 99.27,
        "J = {}",
        plan.objective
    );
}

#[test]
fn degenerate_problem_with_undetermined_torques_converges() {
    // At rest on the target: J = 0 is optimal with zero torque; wherever α = 0 the motor torques do
    // not enter the problem at all (α u² = 0 and the embedded torque is the brake's), so the
    // Hessian is singular in u there.
    let cfg = OcpConfig {
        initial_state: [0.0; 8],
        target: [0.0; 8],
        intervals: 20,
        horizon: 2.0,
        ..OcpConfig::default()
    };
    let plan = solve(cfg, &PlannerSettings::default());
    assert_eq!(plan.status(), SolverStatus::Converged);
    assert!(plan.objective.abs() < 1e-6, "J = {}", plan.objective);
    assert!(plan.max_defect <= 1e-8);
}

#[test]
fn one_iteration_gives_a_status() {
    let mut settings = PlannerSettings::default();
    settings.scheme.penalty.max_iterations = 1;
    settings.scheme.hard.max_iterations = 1;
    // The rescue schemes would run unlimited after the limited scheme.
    settings.rescue.clear();
    let plan = solve(OcpConfig::default(), &settings);
    assert_eq!(plan.status(), SolverStatus::IterationLimit);
    assert!(plan.result.stages.iter().all(|s| s.info.iterations <= 1));
}

#[test]
fn complementarity_friction_reaches_model_md_optima() {
    // MODEL.md §3: contact forces as variables with relaxed complementarity (τ down to 1e-6) reach
    // 89.18 (task 1) and 99.29 (task 2).
    let settings = PlannerSettings {
        predictor: slipmpc::mpc::Predictor::complementarity(),
        ..PlannerSettings::default()
    };
    for (cfg, want) in [(OcpConfig::default(), 89.18), (task2(), 99.29)] {
        let plan = solve(cfg, &settings);
        assert_eq!(plan.status(), SolverStatus::Converged);
        assert!(plan.max_defect <= 1e-8, "max defect {}", plan.max_defect);
        assert!(
            (plan.objective - want).abs() <= 0.005 * want,
            "J = {} (want {want})",
            plan.objective
        );
    }
}

#[test]
fn paper_task_constructors_match_the_scenario_files() {
    let dir = env!("CARGO_MANIFEST_DIR");
    for (file, cfg) in [
        ("paper-point", OcpConfig::paper_task1()),
        ("paper-line", OcpConfig::paper_task2()),
    ] {
        let s = slipmpc::scenario::Scenario::load(format!("{dir}/scenarios/{file}.toml")).unwrap();
        assert_eq!(slipmpc::jobs::ocp_config(&s), cfg, "{file}");
    }
}

/// Measurement behind the penalty stages' default tolerance (`continuation.rs`): 30 cold solves from
/// initial states of tasks 1 and 2 perturbed by up to 30 %, with the default tolerance and with 1e-4.
/// Prints one line per start; asserts only that both settings converge mostly.
#[test]
#[ignore = "measurement (about 10 s); run with --ignored --nocapture"]
fn perturbed_starts_penalty_tolerance() {
    let tight = {
        let mut s = PlannerSettings::default();
        s.scheme.penalty = slipmpc::solver::Settings {
            max_iterations: s.scheme.penalty.max_iterations,
            ..slipmpc::solver::Settings::loose(1e-4)
        };
        s
    };
    let default = PlannerSettings::default();
    let mut rng = common::Rng(12345);
    let mut uniform = move || rng.range(-1.0, 1.0);
    let mut totals = [(0.0, 0usize, 0usize); 2];
    for trial in 0..30 {
        let mut cfg = if trial % 2 == 0 {
            OcpConfig::paper_task1()
        } else {
            task2()
        };
        for v in cfg.initial_state.iter_mut() {
            *v += 0.3 * uniform() * v.abs().max(0.3);
        }
        let mut line = format!("start {trial:2}:");
        for (k, settings) in [&default, &tight].into_iter().enumerate() {
            let plan = solve(cfg, settings);
            let ok = plan.status() == SolverStatus::Converged;
            totals[k].0 += plan.objective;
            totals[k].1 += plan.result.iterations;
            totals[k].2 += usize::from(ok);
            line += &format!(
                "  J = {:9.4} in {:3} iterations ({})",
                plan.objective,
                plan.result.iterations,
                plan.status().name()
            );
        }
        println!("{line}   [default | penalty tol 1e-4]");
    }
    for (k, name) in ["default", "penalty tol 1e-4"].iter().enumerate() {
        let (j, it, ok) = totals[k];
        println!("{name}: sum J = {j:.3}, {it} iterations, {ok}/30 converged");
        assert!(ok >= 27, "{name}: {ok}/30 converged");
    }
}
