//! The multi-start solve: the best of several cold starts, its choice and its budget.

use slipmpc::mpc::multistart::{self, MultiStartSettings, StartKind};
use slipmpc::mpc::PlannerSettings;
use slipmpc::ocp::OcpConfig;
use slipmpc::solver::SolverStatus;
use std::time::Duration;

#[test]
fn task2_has_a_better_feasible_plan_than_the_papers_scheme_finds() {
    // MODEL.md §5: the paper scheme's 99.27 is not global; the independent implementation found a
    // feasible 62.206. 32 starts reach a feasible plan below 62.3 (a bang-bang torque start; the
    // paper's start is kept as candidate 0).
    let ps = PlannerSettings::default();
    let multi = MultiStartSettings {
        starts: 32,
        ..MultiStartSettings::default()
    };
    let m = multistart::solve(OcpConfig::paper_task2(), &ps, &multi).unwrap();
    let p = &m.plan;
    assert_eq!(p.status(), SolverStatus::Converged);
    assert!(p.max_defect <= ps.defect_tol, "{}", p.max_defect);
    assert!(p.objective < 62.3, "J = {}", p.objective);
    let paper = &m.candidates[0];
    assert_eq!(paper.start, StartKind::Paper);
    assert!(
        (paper.objective - 99.274912).abs() < 1e-5,
        "{}",
        paper.objective
    );
    // The terms add up to J, and the winner is the lowest converged candidate.
    let t = p.terms;
    assert!((t.terminal + t.motor + t.slip - p.objective).abs() < 1e-9);
    let lowest = m
        .candidates
        .iter()
        .filter(|c| c.status == Some(SolverStatus::Converged))
        .map(|c| c.objective)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(p.objective, lowest);
    assert_eq!(m.candidates[m.winner].objective, p.objective);
}

#[test]
fn a_tiny_budget_keeps_the_papers_start_and_says_it_was_hit() {
    // A budget far below one solve: the paper's start runs to the end (never cut), the others are
    // cut or skipped, and the result is the paper's plan.
    let ps = PlannerSettings::default();
    let multi = MultiStartSettings {
        starts: 8,
        budget: Some(Duration::from_micros(1)),
        ..MultiStartSettings::default()
    };
    let m = multistart::solve(OcpConfig::default(), &ps, &multi).unwrap();
    assert!(m.budget_hit);
    assert_eq!(m.winner, 0);
    assert!((m.plan.objective - 89.146829).abs() < 1e-5);
    assert!(m.candidates[1..]
        .iter()
        .all(|c| c.skipped || c.status != Some(SolverStatus::Converged)));
}

#[test]
fn bad_settings_are_errors_that_name_the_setting() {
    let ps = PlannerSettings::default();
    for (multi, field) in [
        (
            MultiStartSettings {
                starts: 0,
                ..Default::default()
            },
            "starts",
        ),
        (
            MultiStartSettings {
                budget: Some(Duration::ZERO),
                ..Default::default()
            },
            "starts_budget_ms",
        ),
    ] {
        let e = multistart::solve(OcpConfig::default(), &ps, &multi).unwrap_err();
        assert!(e.to_string().contains(field), "{e}");
    }
}

#[test]
fn the_brake_start_is_the_papers_first_attempt_and_is_not_run() {
    // The zero guess has α = 0: the brake start's solve would be the paper's scheme from the
    // paper's start, bit for bit, so the multi-start does not run it (its plan could never win).
    let ps = PlannerSettings::default();
    for cfg in [OcpConfig::default(), OcpConfig::paper_task2()] {
        let mut planner = slipmpc::mpc::Planner::new(cfg, &ps).unwrap();
        let zero = planner.transcription().zero_guess();
        let paper = planner
            .solve_scheme(&ps.scheme, &mut slipmpc::solver::Silent)
            .unwrap();
        let from = planner
            .solve_scheme_from(&ps.scheme, &zero, &[], &mut slipmpc::solver::Silent)
            .unwrap();
        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&paper.x), bits(&from.x));
        let multi = MultiStartSettings {
            starts: 8,
            ..MultiStartSettings::default()
        };
        let m = multistart::solve(cfg, &ps, &multi).unwrap();
        let brake = m
            .candidates
            .iter()
            .find(|c| c.start == StartKind::Brake)
            .unwrap();
        assert!(brake.duplicate && !brake.skipped && brake.status.is_none());
        assert!(!m.budget_hit);
        assert_eq!(m.candidates.iter().filter(|c| c.duplicate).count(), 1);
    }
}
