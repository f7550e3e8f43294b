//! Monte Carlo sweeps (issue 6): the CI sweep (`sweeps/ci.toml`, 6 short runs with friction
//! mismatch, noise and pushes) succeeds; its outputs do not depend on the number of jobs; shards
//! merge into exactly the files of the unsharded sweep (timings aside); a run that errors is a
//! failed row and never stops the sweep; bad sweep files name file, key and value.

mod common;

use common::{csv_without_timings, json_without_timings, root};
use slipmpc::scenario::InputError;
use slipmpc::sweep::{self, Shard, SweepOptions, SweepSpec};
use std::path::PathBuf;
use std::process::Command;

fn ci() -> SweepSpec {
    SweepSpec::load(root().join("sweeps/ci.toml")).unwrap()
}

fn tmp(name: &str) -> PathBuf {
    common::tmp("sweep", name)
}

fn bin(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_slipmpc"))
        .current_dir(root())
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn the_ci_sweep_succeeds_and_does_not_depend_on_jobs() {
    let spec = ci();
    assert_eq!(spec.runs, 6);
    let go = |jobs| {
        let options = SweepOptions {
            jobs: std::num::NonZeroUsize::new(jobs).unwrap(),
            shard: Shard::ALL,
            resume: false,
        };
        sweep::run_sweep(&spec, &options, &|_| {}).unwrap()
    };
    let (a, b) = (go(1), go(2));
    let strip = |rows: &[sweep::RunRow]| {
        rows.iter()
            .map(|r| sweep::RunRow {
                solve_ms_median: None,
                solve_ms_max: None,
                wall_ms: 0.0,
                ..r.clone()
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(strip(&a.rows), strip(&b.rows));
    let idx: Vec<usize> = a.rows.iter().map(|r| r.index).collect();
    assert_eq!(idx, (0..6).collect::<Vec<_>>());
    for r in &a.rows {
        assert!(r.success, "{r:?}");
        assert!(r.error.is_empty());
        assert!(r.push_time.is_some() && (0.6..=0.8).contains(&(r.mu_static - r.mu_dynamic + 0.6)));
    }
    // Parameters depend on (seed, index) only: each run differs from the others.
    assert_ne!(a.rows[0].x, a.rows[1].x);
    assert_ne!(a.rows[0].noise_seed, a.rows[1].noise_seed);
}

#[test]
fn shards_merge_into_the_unsharded_outputs() {
    let d = tmp("shards");
    let (full, s0, s1, merged) = (d.join("full"), d.join("s0"), d.join("s1"), d.join("merged"));
    let p = |p: &PathBuf| p.to_str().unwrap().to_owned();
    bin(&["sweep", "sweeps/ci.toml", "--out", &p(&full), "--jobs", "2"]);
    bin(&[
        "sweep",
        "sweeps/ci.toml",
        "--out",
        &p(&s0),
        "--jobs",
        "1",
        "--shard",
        "0/2",
    ]);
    bin(&[
        "sweep",
        "sweeps/ci.toml",
        "--out",
        &p(&s1),
        "--jobs",
        "1",
        "--shard",
        "1/2",
        "--quiet",
    ]);
    // A shard holds its slice only.
    let rows0 = sweep::read_rows(&s0.join("runs.csv")).unwrap();
    assert_eq!(
        rows0.iter().map(|r| r.index).collect::<Vec<_>>(),
        vec![0, 2, 4]
    );
    bin(&["merge", &p(&s1), &p(&s0), "--out", &p(&merged)]);
    assert_eq!(csv_without_timings(&merged), csv_without_timings(&full));
    assert_eq!(json_without_timings(&merged), json_without_timings(&full));
    for dir in [&full, &merged] {
        assert!(dir.join("sweep.png").exists());
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(full.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(json["success_rate"], 1.0);
    assert_eq!(json["runs_done"], 6);
    assert!(json["final_error"]["median"].as_f64().unwrap() < 0.1);
    // Merging an incomplete set is refused.
    let err = sweep::merge(std::slice::from_ref(&s0), &d.join("bad")).unwrap_err();
    assert!(err.to_string().contains("missing"), "{err}");
    let err = sweep::merge(&[s0.clone(), s0.clone(), s1], &d.join("bad")).unwrap_err();
    assert!(err.to_string().contains("more than one"), "{err}");
}

#[test]
fn a_run_that_errors_is_a_failed_row() {
    let d = tmp("errors");
    let base = root().join("sweeps/ci-short.toml");
    // Wheel speeds of 1e200 rad/s: the plant's energy overflows and it stops with an error.
    let text = format!(
        "scenario = {:?}\nruns = 3\nseed = 1\n[initial]\nrange = {{ w1 = [0.0, 1e200] }}\n",
        base.to_str().unwrap()
    );
    std::fs::write(d.join("overflow.toml"), text).unwrap();
    let spec = SweepSpec::load(d.join("overflow.toml")).unwrap();
    let s = sweep::sweep(&spec, &SweepOptions::default(), &d.join("out"), &|_| {}).unwrap();
    assert_eq!(s.runs_done, 3);
    assert_eq!(s.successes, 0);
    assert_eq!(s.failures.len(), 3);
    assert!(s.errors >= 1, "{s:?}");
    let rows = sweep::read_rows(&d.join("out/runs.csv")).unwrap();
    assert!(rows
        .iter()
        .any(|r| !r.error.is_empty() && r.final_error.is_none()));
    let json = std::fs::read_to_string(d.join("out/sweep.json")).unwrap();
    assert!(!json.contains("NaN"), "{json}");
}

fn sweep_error(body: &str) -> InputError {
    let d = tmp("bad-files");
    let base = root().join("sweeps/ci-short.toml");
    let text = format!("scenario = {:?}\n{body}\n", base.to_str().unwrap());
    let path = d.join("bad-sweep.toml");
    std::fs::write(&path, text).unwrap();
    SweepSpec::load(&path).unwrap_err()
}

#[test]
fn bad_sweep_files_name_the_key() {
    for (body, key) in [
        ("runs = 0", "runs"),
        ("runs = 2\nseed = -1", "seed"),
        (
            "runs = 2\n[initial]\nposition_radius = -1.0",
            "initial.position_radius",
        ),
        (
            "runs = 2\n[initial]\naround = { zeta = 0.5 }",
            "initial.around.zeta",
        ),
        (
            "runs = 2\n[initial]\nrange = { w1 = [2.0, 1.0] }",
            "initial.range.w1",
        ),
        (
            "runs = 2\n[friction]\nmu_dynamic = [0.0, 0.5]",
            "friction.mu_dynamic",
        ),
        (
            "runs = 2\n[friction]\nmu_static_offset = -0.1",
            "friction.mu_static_offset",
        ),
        (
            "runs = 2\n[disturbance]\npush_time = [1.0, 9.0]\npush_lateral = [0.0, 1.0]",
            "disturbance.push_time",
        ),
        (
            "runs = 2\n[disturbance]\npush_lateral = [0.0, 1.0]",
            "disturbance.push_time",
        ),
    ] {
        match sweep_error(body) {
            InputError::Invalid { key: k, path, .. } => {
                assert_eq!(k, key, "{body}");
                assert!(path.ends_with("bad-sweep.toml"));
            }
            other => panic!("{body}: {other}"),
        }
    }
    match sweep_error("runs = 2\nrunz = 3") {
        e @ InputError::Parse { .. } => assert!(e.to_string().contains("runz"), "{e}"),
        other => panic!("{other}"),
    }
    assert!(matches!(
        sweep_error("runs = 2\nscenario2 = 1"),
        InputError::Parse { .. }
    ));
    assert!(Shard::parse("2/2").is_err() && Shard::parse("x").is_err());
    assert_eq!(Shard::parse("1/3").unwrap().indices(8), vec![1, 4, 7]);
}
