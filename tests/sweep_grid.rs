//! Grid sweeps (issue 17): `[grid]` sets its keys to the cartesian product of their values (run
//! `i` at point `i mod G`, every point equally often, the other draws unchanged); the `grid` block
//! of `sweep.json` agrees with an independent grouping of `runs.csv` by the grid values;
//! `grid.png` is drawn; bad grids name their key.

mod common;

use common::root;
use slipmpc::scenario::InputError;
use slipmpc::sweep::{self, SweepOptions, SweepSpec};
use std::collections::BTreeMap;
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    common::tmp("grid", name)
}

fn spec_from(body: &str, name: &str) -> Result<SweepSpec, InputError> {
    let d = tmp(name);
    let base = root().join("sweeps/ci-short-disturbed.toml");
    let path = d.join("grid-sweep.toml");
    let text = format!("scenario = {:?}\n{body}\n", base.to_str().unwrap());
    std::fs::write(&path, text).unwrap();
    SweepSpec::load(&path)
}

#[test]
fn the_grid_is_a_cartesian_product_and_leaves_other_draws_alone() {
    let spec = SweepSpec::load(root().join("sweeps/grid-mu-theta.toml")).unwrap();
    let g = spec.grid.as_ref().unwrap();
    assert_eq!((g.points(), spec.runs), (25, 50));
    let mut count: BTreeMap<(u64, u64), usize> = BTreeMap::new();
    for i in 0..spec.runs {
        let p = spec.run_params(i);
        // Axes in key order: mu_dynamic (slowest), then theta.
        let point = i % 25;
        assert_eq!(p.mu_dynamic, g.axes[0].values[point / 5]);
        assert_eq!(p.initial_state[2], g.axes[1].values[point % 5]);
        // μ_s keeps the base plant's offset; the untouched states keep the base scenario's.
        let base = &spec.base;
        let offset = base.plant.mu_static - base.plant.mu_dynamic;
        assert!((p.mu_static - p.mu_dynamic - offset).abs() < 1e-12);
        assert_eq!(p.initial_state[..2], base.task.initial_state[..2]);
        *count
            .entry((p.mu_dynamic.to_bits(), p.initial_state[2].to_bits()))
            .or_default() += 1;
    }
    assert_eq!(count.len(), 25);
    assert!(count.values().all(|&n| n == 2));
    // The drawn wheel speeds differ between the two runs of a point: other draws are untouched.
    let (a, b) = (spec.run_params(3), spec.run_params(28));
    assert_eq!(a.mu_dynamic, b.mu_dynamic);
    assert_ne!(a.initial_state[6], b.initial_state[6]);
    // Without the grid, the same seed gives the same wheel speeds: the grid shifts no draw.
    let text = std::fs::read_to_string(root().join("sweeps/grid-mu-theta.toml")).unwrap();
    let plain = text
        .replace("[grid]", "")
        .replace("mu_dynamic = [0.3, 0.4, 0.5, 0.6, 0.7]", "")
        .replace("theta = [-1.5, -0.75, 0.0, 0.75, 1.5]", "");
    let plain = SweepSpec::from_toml(&plain, &root().join("sweeps/plain.toml")).unwrap();
    assert_eq!(plain.run_params(28).initial_state[6], b.initial_state[6]);
}

#[test]
fn the_grid_block_and_heat_map_agree_with_the_rows() {
    let spec = spec_from(
        "runs = 12\nseed = 4\n[grid]\nmu_dynamic = [0.3, 0.6]\ntheta = [-1.5, 0.0, 1.5]\n\
         [initial]\nrange = { w1 = [-1.0, 1.0] }",
        "run",
    )
    .unwrap();
    let out = tmp("run-out");
    let s = sweep::sweep(&spec, &SweepOptions::default(), &out, &|_| {}).unwrap();
    let grid = s.grid.as_ref().expect("grid block");
    assert_eq!(grid.cells.len(), 6);
    // Group runs.csv by the grid values themselves (not by run index).
    let rows = sweep::read_rows(&out.join("runs.csv")).unwrap();
    for cell in &grid.cells {
        let mine: Vec<&sweep::RunRow> = rows
            .iter()
            .filter(|r| r.mu_dynamic == cell.values[0] && r.theta == cell.values[1])
            .collect();
        assert_eq!(mine.len(), 2);
        assert_eq!(cell.runs, 2);
        assert_eq!(cell.successes, mine.iter().filter(|r| r.success).count());
        let mut e: Vec<f64> = mine.iter().filter_map(|r| r.final_error).collect();
        e.sort_by(f64::total_cmp);
        match (cell.final_error_median, e.as_slice()) {
            (None, []) => {}
            (Some(m), [a]) => assert_eq!(m, *a),
            (Some(m), [a, b]) => assert!((m - (a + b) / 2.0).abs() <= 1e-15 * b, "{m} {a} {b}"),
            other => panic!("{other:?}"),
        }
        assert_eq!(cell.final_error_max, e.last().copied());
    }
    let total: usize = grid.cells.iter().map(|c| c.successes).sum();
    assert_eq!(total, s.successes);
    let png = std::fs::read(out.join("grid.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // The merge of the (single) folder reproduces the block and the figure.
    let merged = out.join("merged");
    let m = sweep::merge(std::slice::from_ref(&out), &merged).unwrap();
    assert_eq!(m.grid, s.grid);
    assert!(merged.join("grid.png").exists());
}

#[test]
fn bad_grids_name_their_key() {
    for (body, key) in [
        ("[grid]\nzeta = [1.0]", "grid.zeta"),
        ("[grid]\ntheta = [0.5, 0.1]", "grid.theta"),
        ("[grid]\ntheta = []", "grid.theta"),
        ("[grid]\nmu_dynamic = [0.0, 0.5]", "grid.mu_dynamic"),
        (
            "[grid]\nmu_static_offset = [-0.1, 0.1]",
            "grid.mu_static_offset",
        ),
        ("[grid]\nx = [0.0]\ny = [1.0]\ntheta = [0.0]", "grid"),
        ("runs = 5\n[grid]\ntheta = [0.0, 0.5]", "runs"),
        (
            "[grid]\nmu_dynamic = [0.5]\n[friction]\nmu_dynamic = [0.4, 0.6]",
            "grid.mu_dynamic",
        ),
        (
            "[grid]\ntheta = [0.5]\n[initial]\naround = { theta = 0.1 }",
            "grid.theta",
        ),
        (
            "[grid]\nx = [0.5]\n[initial]\nposition_radius = 0.1",
            "grid.x",
        ),
        ("seed = 1", "runs"),
    ] {
        match spec_from(body, "bad") {
            Err(InputError::Invalid { key: k, path, .. }) => {
                assert_eq!(k, key, "{body}");
                assert!(path.ends_with("grid-sweep.toml"));
            }
            other => panic!("{body}: {other:?}"),
        }
    }
    // Without `runs`, a grid runs each point once.
    let s = spec_from("[grid]\ntheta = [0.0, 0.5, 1.0]", "default").unwrap();
    assert_eq!(s.runs, 3);
}
