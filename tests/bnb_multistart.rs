//! Branch and bound with multi-start relaxations at its nodes (`CompareConfig::bnb_starts`), on
//! task 1 where the enumeration is exact over schedules (N = 4, 6): at N = 4 it reaches the
//! enumeration's best schedule; at N = 6 the paper scheme's root bound is only local, the
//! multi-start lowers it, and branch and bound ends on a binary schedule below the enumeration's
//! best (whose one cold solve per schedule is a local solve too). And the bounded multi-start
//! itself: `α` stays in the node's bounds, and it is never above the single bounded solve.

use slipmpc::compare::*;
use slipmpc::mpc::multistart::{self, MultiStartError, MultiStartSettings};
use slipmpc::mpc::{Planner, PlannerSettings};
use slipmpc::ocp::OcpConfig;
use slipmpc::solver::{Silent, SolverStatus};

/// Relative solver tolerance for comparing objectives of different NLPs.
const TOL: f64 = 1e-6;

fn task1(n: usize, bnb_starts: usize) -> CompareConfig {
    CompareConfig {
        intervals: vec![n],
        threads: std::num::NonZeroUsize::new(2),
        relaxed_starts: 1,
        bnb_starts,
        ..CompareConfig::default()
    }
}

#[test]
fn at_n4_multistart_nodes_reach_the_enumerations_best_schedule() {
    let row = &run_compare(&task1(4, 8)).unwrap().rows[0];
    let enumerated = row.enumeration.objective.unwrap();
    let bnb = row.branch_and_bound.objective.unwrap();
    assert!(
        (bnb - enumerated).abs() <= TOL * enumerated,
        "{bnb} vs {enumerated}"
    );
    assert_eq!(row.branch_and_bound.schedule, row.enumeration.schedule);
    assert!(row.bnb.complete);
    let m = row.bnb_multistart.as_ref().unwrap();
    assert_eq!(m.starts, 8);
    // Each node solve is the single solve and 8 starts, or 7 where the brake start is the zero
    // guess (nothing fixed on: a duplicate of the paper's start, not run).
    let nodes = row.bnb.nodes;
    let nlps = row.branch_and_bound.nlps;
    assert!(
        (8 * nodes..9 * nodes).contains(&nlps),
        "{nlps} NLPs, {nodes} nodes"
    );
}

#[test]
fn at_n6_multistart_nodes_lower_a_local_bound_and_beat_the_enumeration() {
    let single = &run_compare(&task1(6, 1)).unwrap().rows[0];
    assert!(single.bnb_multistart.is_none());
    let row = &run_compare(&task1(6, 32)).unwrap().rows[0];
    let enumerated = row.enumeration.objective.unwrap();
    let bnb = row.branch_and_bound.objective.unwrap();
    let bnb_single = single.branch_and_bound.objective.unwrap();
    // The single-solve branch and bound stops at the paper scheme's (binary) root, above the
    // enumeration's best (measured 1306.09 against 1142.53).
    assert!(bnb_single > enumerated * (1.0 + TOL));
    // Multi-start nodes: a binary schedule below the best of the enumeration's single cold solves
    // (measured 776.46).
    assert!(bnb < enumerated * (1.0 - TOL), "{bnb} vs {enumerated}");
    assert!(row
        .branch_and_bound
        .schedule
        .iter()
        .all(|a| *a == 0.0 || *a == 1.0));
    let m = row.bnb_multistart.as_ref().unwrap();
    let root = m.improved.first().expect("the root's bound was lowered");
    assert_eq!(root.schedule, "------");
    assert_eq!(root.depth, 0);
    assert_eq!(m.root_bound, Some(root.multistart));
    for node in &m.improved {
        assert_eq!(node.schedule.len(), 6);
        let fixed = node.schedule.chars().filter(|c| *c != '-').count();
        assert_eq!(fixed, node.depth, "{node:?}");
        assert!(
            node.single
                .is_none_or(|j| node.multistart < j * (1.0 - TOL)),
            "{node:?}"
        );
    }
    // A child below its parent's bound proves that bound local: the schedule found lies below
    // the root's multi-start bound (measured 942.44), so even that bound was only local.
    assert!(
        bnb < root.multistart * (1.0 - TOL),
        "{bnb} vs {}",
        root.multistart
    );
    assert!(row.bnb.below_parent >= 1, "{:?}", row.bnb);
}

#[test]
fn a_bounded_multistart_keeps_alpha_in_the_bounds_and_never_loses_to_the_single_solve() {
    let ocp = OcpConfig {
        intervals: 6,
        ..OcpConfig::default()
    };
    let ps = PlannerSettings::default();
    // Interval 1 fixed to the brake, interval 4 to the motor, interval 2 half-open.
    let mut bounds = vec![(0.0, 1.0); 6];
    bounds[1] = fixed_alpha_bounds(false);
    bounds[4] = fixed_alpha_bounds(true);
    bounds[2] = (0.25, 1.0);
    let mut planner = Planner::new(ocp, &ps).unwrap();
    for (j, &(lo, hi)) in bounds.iter().enumerate() {
        planner
            .transcription_mut()
            .set_alpha_bounds(j, lo, hi)
            .unwrap();
    }
    let cold = planner.solve_cold(&ps, &mut Silent).unwrap();
    let multi = MultiStartSettings {
        starts: 16,
        ..MultiStartSettings::default()
    };
    let m = multistart::solve_bounded(ocp, &ps, &multi, &bounds).unwrap();
    // Start 0 is the single bounded solve, bit for bit.
    assert_eq!(
        m.candidates[0].objective.to_bits(),
        cold.objective.to_bits()
    );
    assert_eq!(m.plan.status(), SolverStatus::Converged);
    assert!(m.plan.objective <= cold.objective);
    let layout = *planner.transcription().layout();
    for (j, &(lo, hi)) in bounds.iter().enumerate() {
        let a = m.plan.x[layout.control(j)];
        assert!(a >= lo && a <= hi, "α_{j} = {a} outside [{lo}, {hi}]");
    }
    // Bounds of the wrong length or out of [0, 1] are errors, not panics.
    let e = multistart::solve_bounded(ocp, &ps, &multi, &bounds[..3]).unwrap_err();
    assert!(matches!(e, MultiStartError::AlphaBounds(_)), "{e}");
    let mut bad = bounds.clone();
    bad[0] = (0.5, 0.5);
    let e = multistart::solve_bounded(ocp, &ps, &multi, &bad).unwrap_err();
    assert!(e.to_string().contains("bounds"), "{e}");
}

#[test]
fn zero_bnb_starts_is_a_setting_error() {
    let e = run_compare(&task1(4, 0)).unwrap_err();
    assert!(e.to_string().contains("bnb_starts"), "{e}");
}
