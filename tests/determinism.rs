//! A solve's result does not depend on the planner's history nor on the number of threads.
//!
//! What a [`Planner`] carries between solves, and what a cold solve does with it: the transcription
//! holds the problem data (`z_0`, parameters, α bounds, tracking, τ: explicit inputs, set by the
//! caller); the solver holds its iterate, multipliers and workspace, which a cold start
//! overwrites (`Ipm::set_start` zeroes `λ`, the bound multipliers restart at `μ/s`), and the
//! inertia correction's last `δw`, the filter and the stall counter, which every solve starts
//! afresh. A deadline (and its observed iteration times) is carried only while the caller keeps it
//! set. So two cold solves of one problem on one planner are bit-identical, and equal to a fresh
//! planner's, whatever was solved in between; the multi-start's starts run on planners of their own
//! and are collected in start order, so its result does not depend on the rayon pool.

use slipmpc::jobs::zoo::{cases, load_robots};
use slipmpc::mpc::multistart::{self, MultiStartSettings};
use slipmpc::mpc::{Planner, PlannerSettings};
use slipmpc::ocp::OcpConfig;
use slipmpc::scenario::{settings, Scenario};
use slipmpc::solver::Silent;
use std::path::PathBuf;

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn burger() -> Scenario {
    Scenario::load(root().join("scenarios/robots/turtlebot3-burger.toml")).unwrap()
}

#[test]
fn repeated_cold_solves_on_one_planner_are_bit_identical_to_a_fresh_planners() {
    // The Burger's own file (where the history was seen), then its zoo cases, including the
    // Waffle's wet line, whose paper scheme stalls and whose rescue converges: a rescue's solves
    // leave the most state behind.
    let robots = load_robots(&root().join("scenarios/robots")).unwrap();
    let mut scenarios = vec![burger()];
    scenarios.extend(
        cases(&robots)
            .into_iter()
            .filter(|c| c.robot.starts_with("turtlebot3"))
            .map(|c| c.scenario),
    );
    for s in &scenarios {
        let cfg = settings::ocp_config(s);
        let ps = settings::planner_settings(s);
        let mut planner = Planner::new(cfg, &ps).unwrap();
        let a = planner.solve_cold(&ps, &mut Silent).unwrap();
        let b = planner.solve_cold(&ps, &mut Silent).unwrap();
        let fresh = Planner::new(cfg, &ps)
            .unwrap()
            .solve_cold(&ps, &mut Silent)
            .unwrap();
        assert_eq!(bits(&a.x), bits(&b.x), "{}: repeated cold solve", s.name);
        assert_eq!(bits(&a.x), bits(&fresh.x), "{}: fresh planner", s.name);
        assert_eq!(a.result.iterations, fresh.result.iterations, "{}", s.name);
    }
}

#[test]
fn a_cold_solve_after_warm_solves_and_other_problems_equals_a_fresh_one() {
    // History of an MPC step: a cold plan, a warm plan from another initial state, the feedback
    // prepared there, the initial state set back; then a cold solve.
    let s = burger();
    let cfg = settings::ocp_config(&s);
    let ps = settings::planner_settings(&s);
    let mut planner = Planner::new(cfg, &ps).unwrap();
    let first = planner.solve_cold(&ps, &mut Silent).unwrap();
    let mut z = cfg.initial_state;
    z[1] *= 1.2;
    z[6] *= 0.7;
    planner.transcription_mut().set_initial_state(&z);
    let warm = planner
        .solve_warm_start(&first.shifted(cfg.intervals), &ps, &mut Silent)
        .unwrap();
    let _ = planner.prepare_feedback(&ps).unwrap();
    let _ = planner.solve_cold(&ps, &mut Silent).unwrap();
    assert!(warm.objective.is_finite());
    planner
        .transcription_mut()
        .set_initial_state(&cfg.initial_state);
    let again = planner.solve_cold(&ps, &mut Silent).unwrap();
    assert_eq!(bits(&again.x), bits(&first.x));
    assert_eq!(again.result.iterations, first.result.iterations);
}

#[test]
fn single_start_multistart_is_the_papers_cold_solve_bit_for_bit() {
    for cfg in [OcpConfig::default(), OcpConfig::paper_task2()] {
        let ps = PlannerSettings::default();
        let cold = Planner::new(cfg, &ps)
            .unwrap()
            .solve_cold(&ps, &mut Silent)
            .unwrap();
        let m = multistart::solve(cfg, &ps, &MultiStartSettings::default()).unwrap();
        assert_eq!(m.candidates.len(), 1);
        assert_eq!(bits(&m.plan.x), bits(&cold.x));
        assert_eq!(m.plan.result.iterations, cold.result.iterations);
    }
}

#[test]
fn multistart_does_not_depend_on_the_number_of_threads() {
    // Task 2 with 8 starts, and the Burger, on pools of 1 and 2 threads: every start's plan and the
    // choice identical to the bit (without a budget nothing depends on timing).
    let s = burger();
    for (cfg, ps) in [
        (OcpConfig::paper_task2(), PlannerSettings::default()),
        (settings::ocp_config(&s), settings::planner_settings(&s)),
    ] {
        let multi = MultiStartSettings {
            starts: 8,
            ..MultiStartSettings::default()
        };
        let on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| multistart::solve(cfg, &ps, &multi).unwrap())
        };
        let (one, two) = (on(1), on(2));
        assert_eq!(one.winner, two.winner);
        assert_eq!(bits(&one.plan.x), bits(&two.plan.x));
        assert!(!one.budget_hit && !two.budget_hit);
        for (a, b) in one.candidates.iter().zip(&two.candidates) {
            assert_eq!(a.objective.to_bits(), b.objective.to_bits(), "{}", a.name);
            assert_eq!(a.iterations, b.iterations, "{}", a.name);
        }
        // Never worse than the paper's start, which is start 0.
        assert!(one.plan.objective <= one.candidates[0].objective);
    }
}
