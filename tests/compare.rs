//! The comparison of the embedding with combinatorial search (issue 7), on task 1 with N = 4:
//! the relaxed optimum bounds the enumerated one from below, the rounded-and-re-solved objective
//! is at least the enumerated optimum, branch and bound finds it; sum-up rounding keeps its bound on
//! random signals and grids; bad input and the outputs.
//!
//! Every NLP is solved to a local optimum. At N = 4 on task 1 the relaxed local solve is below the
//! best schedule's; at larger N it is not (measured, see `slipmpc::compare`), which is why these
//! tests stay at N = 4.

use proptest::prelude::*;
use slipmpc::compare::*;
use slipmpc::ocp::smooth::AlphaBoundsError;
use slipmpc::ocp::{OcpConfig, SmoothTranscription, Transcription};
use slipmpc::solver::Nlp;

/// Relative solver tolerance for comparing objectives of different NLPs.
const TOL: f64 = 1e-6;

fn task1_n4() -> CompareConfig {
    CompareConfig {
        intervals: vec![4],
        threads: std::num::NonZeroUsize::new(2),
        ..CompareConfig::default()
    }
}

#[test]
fn task1_n4_bounds_and_optima() {
    let report = run_compare(&task1_n4()).unwrap();
    assert_eq!(report.rows.len(), 1);
    let row = &report.rows[0];
    assert!(report.note.contains("local"));
    let enumerated = row.enumeration.objective.expect("some schedule converged");
    assert_eq!(row.enumeration.nlps, 16);
    assert_eq!(row.reference, Some(enumerated));
    assert_eq!(row.reference_source, Some(ReferenceSource::Enumeration));
    let relaxed = row.relaxed.objective.expect("relaxed solve converged");
    assert!(
        relaxed <= enumerated * (1.0 + TOL),
        "relaxed {relaxed} > enumerated {enumerated}"
    );
    let sur = row.sur.objective.expect("SUR re-solve converged");
    assert!(
        sur >= enumerated * (1.0 - TOL),
        "SUR {sur} < enumerated {enumerated}"
    );
    let bnb = row
        .branch_and_bound
        .objective
        .expect("B&B found a schedule");
    assert!(
        (bnb - enumerated).abs() <= TOL * enumerated,
        "B&B {bnb} vs enumerated {enumerated}"
    );
    assert!(row.bnb.complete);
    assert!(row.branch_and_bound.nlps < row.enumeration.nlps);
    // The SUR schedule is binary and within its integral bound of the relaxed one.
    assert!(row.sur.schedule.iter().all(|&b| b == 0.0 || b == 1.0));
    let dev = row.sur_deviation.unwrap();
    assert!(dev <= row.sur_bound + 1e-12, "{dev} > {}", row.sur_bound);
    assert_eq!(row.sur_bound, 0.5 * 8.0 / 4.0);
    // Gaps: zero for the reference, negative for a lower bound.
    assert_eq!(row.enumeration.gap, Some(0.0));
    assert!(row.relaxed.gap.unwrap() <= TOL);
    // Counts add up.
    for o in row.outcomes() {
        assert_eq!(o.statuses.total(), o.nlps, "{:?}", o.method);
        assert!(o.wall_ms > 0.0);
    }
    assert!(row.unsolved_schedules < 16);
}

#[test]
fn outputs_are_written() {
    let mut cfg = task1_n4();
    cfg.intervals = vec![2, 3];
    cfg.max_enumeration_intervals = 2;
    let report = run_compare(&cfg).unwrap();
    // N = 3 is not enumerated: the reference comes from the complete branch and bound.
    let row = &report.rows[1];
    assert!(!row.enumeration.ran());
    assert!(row
        .enumeration
        .skipped
        .as_deref()
        .unwrap()
        .contains("max_enumeration_intervals"));
    assert_eq!(row.reference_source, Some(ReferenceSource::BranchAndBound));
    let dir = std::env::temp_dir().join(format!("slipmpc-compare-{}", std::process::id()));
    write_compare(&dir, &report).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("compare.json")).unwrap()).unwrap();
    assert_eq!(json["rows"].as_array().unwrap().len(), 2);
    assert!(json["note"].as_str().unwrap().contains("local"));
    let csv = std::fs::read_to_string(dir.join("compare.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), CSV_HEADER.join(","));
    assert_eq!(lines.count(), 8);
    let png = std::fs::read(dir.join("compare.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert!(format_table(&report).contains("skipped"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_configurations_are_errors() {
    let run = |f: &dyn Fn(&mut CompareConfig)| {
        let mut c = task1_n4();
        f(&mut c);
        run_compare(&c).unwrap_err()
    };
    assert!(matches!(
        run(&|c| c.intervals.clear()),
        CompareError::NoIntervals
    ));
    assert!(matches!(
        run(&|c| c.intervals = vec![4, 0]),
        CompareError::Config { intervals: 0, .. }
    ));
    assert!(matches!(
        run(&|c| c.bnb_relative_tolerance = f64::NAN),
        CompareError::Setting { .. }
    ));
    assert!(matches!(
        run(&|c| c.max_bnb_nodes = 0),
        CompareError::Setting { .. }
    ));
    assert!(matches!(
        run(&|c| c.planner.predictor = slipmpc::mpc::Predictor::complementarity()),
        CompareError::Setting {
            field: "planner.predictor",
            ..
        }
    ));
}

#[test]
fn alpha_bounds_override_and_validation() {
    let mut t = SmoothTranscription::new(OcpConfig {
        intervals: 3,
        ..OcpConfig::default()
    })
    .unwrap();
    let n = t.num_variables();
    let (mut lo, mut hi) = (vec![0.0; n], vec![0.0; n]);
    let (a, b) = fixed_alpha_bounds(true);
    t.set_alpha_bounds(1, a, b).unwrap();
    t.bounds(&mut lo, &mut hi);
    let o = t.layout().control(1);
    assert_eq!((lo[o], hi[o]), (1.0 - FIX_WIDTH, 1.0));
    assert_eq!((lo[0], hi[0]), (0.0, 1.0));
    assert_eq!(hi[o + 1], 30.0);
    assert_eq!(fixed_alpha_bounds(false), (0.0, FIX_WIDTH));
    assert!(matches!(
        t.set_alpha_bounds(3, 0.0, 1.0),
        Err(AlphaBoundsError::NoSuchInterval { .. })
    ));
    for (l, u) in [(0.5, 0.5), (-0.1, 1.0), (0.0, 1.5), (f64::NAN, 1.0)] {
        assert!(matches!(
            t.set_alpha_bounds(0, l, u),
            Err(AlphaBoundsError::Invalid { .. })
        ));
    }
    t.reset_alpha_bounds();
    assert!(t.alpha_bounds().iter().all(|&b| b == (0.0, 1.0)));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Sum-up rounding's running integral deviation stays within max h / 2 on random relaxed
    /// signals and random (non-uniform) grids, and its output is binary.
    #[test]
    fn sur_deviation_within_bound(
        pairs in prop::collection::vec((0.0f64..=1.0, 1e-3f64..10.0), 0..200),
        snap in prop::collection::vec(0u8..4, 200),
    ) {
        // Some values exactly 0, 1 or 1/2 (ties of the rounding rule).
        let alpha: Vec<f64> = pairs.iter().zip(&snap).map(|(&(a, _), &s)| match s {
            0 => 0.0, 1 => 1.0, 2 => 0.5, _ => a,
        }).collect();
        let widths: Vec<f64> = pairs.iter().map(|p| p.1).collect();
        let mut beta = vec![0.5; alpha.len()];
        sum_up_rounding(&alpha, &widths, &mut beta).unwrap();
        prop_assert!(beta.iter().all(|&b| b == 0.0 || b == 1.0));
        let dev = integral_deviation(&alpha, &widths, &beta).unwrap();
        let bound = deviation_bound(&widths) + sur::deviation_slack(&widths);
        prop_assert!(dev <= bound, "deviation {} > bound {}", dev, bound);
    }
}

/// The measurement of the closing note (release build, slow): `NS=4,6,8,10,12 OUT=dir cargo test
/// --release --test compare measure -- --ignored --nocapture`; `STARTS=resolve,enumeration,node`
/// (each `cold`, `warm`, `wtc` or `best`), `MAXE` / `MAXB` cap the enumeration and B&B, `FRESH=0`
/// reuses the solver memory.
#[test]
#[ignore]
fn measure() {
    let env = |k: &str, d: &str| std::env::var(k).unwrap_or_else(|_| d.to_string());
    let start = |x: &str| match x {
        "cold" => Start::Cold,
        "warm" => Start::Warm,
        "wtc" => Start::WarmThenCold,
        _ => Start::Best,
    };
    let s: Vec<Start> = env("STARTS", "wtc,cold,cold")
        .split(',')
        .map(start)
        .collect();
    let cfg = CompareConfig {
        intervals: env("NS", "4,6,8")
            .split(',')
            .map(|x| x.parse().unwrap())
            .collect(),
        resolve_start: s[0],
        enumeration_start: s[1],
        node_start: s[2],
        max_enumeration_intervals: env("MAXE", "14").parse().unwrap(),
        max_bnb_intervals: env("MAXB", "64").parse().unwrap(),
        fresh_solver: env("FRESH", "1") == "1",
        ..CompareConfig::default()
    };
    let report = run_compare_with(&cfg, &mut |row| {
        eprintln!(
            "N = {}: {:?}, SUR deviation {:?} (bound {}), unsolved schedules {}, relaxed from reference {:?}",
            row.intervals, row.bnb, row.sur_deviation, row.sur_bound, row.unsolved_schedules, row.relaxed_from_reference
        );
        for o in row.outcomes() {
            eprintln!("   {:<18} {:?}", o.method.name(), o.schedule.iter().map(|a| (a * 1e3).round() / 1e3).collect::<Vec<_>>());
        }
    })
    .unwrap();
    println!("{}", format_table(&report));
    write_compare(
        std::path::Path::new(&env("OUT", "/tmp/slipmpc-compare")),
        &report,
    )
    .unwrap();
}
