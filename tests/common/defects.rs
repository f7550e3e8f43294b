//! Helpers of the predictor-against-plant tests (`tests/pulse.rs`, `tests/stiff_blend.rs`): a
//! transcription's defects solved for its states with the controls fixed (the prediction of a
//! given control sequence), and the distance of two states in the robot's units.

use slipmpc::model::{Params, Units, NX};
use slipmpc::ocp::OcpConfig;
use slipmpc::ocp::Transcription;

/// Solves the defects of `t` (with `intervals` intervals) for every non-control variable, the
/// controls of interval `j` fixed to `controls(j)` (robot units), from the guess `x` (robot units);
/// Newton's method with a dense LU. Returns the solution.
pub fn solve_states(t: &mut dyn Transcription, mut x: Vec<f64>) -> Vec<f64> {
    let n = t.num_variables();
    let m = t.num_constraints();
    let layout = *t.layout();
    let is_control = |i: usize| {
        (0..layout.intervals()).any(|j| (layout.control(j)..layout.control(j) + 3).contains(&i))
    };
    let unknowns: Vec<usize> = (0..n).filter(|&i| !is_control(i)).collect();
    assert_eq!(unknowns.len(), m, "square system");
    let pattern = t.jacobian_pattern();
    let mut values = vec![0.0; pattern.len()];
    let mut c = vec![0.0; m];
    for _ in 0..50 {
        t.constraints(&x, &mut c);
        let norm = c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if norm < 1e-13 {
            return x;
        }
        t.jacobian_values(&x, &mut values);
        let mut a = vec![vec![0.0; m]; m];
        for (&(r, col), v) in pattern.iter().zip(&values) {
            if let Some(k) = unknowns.iter().position(|&u| u == col) {
                a[r][k] += v;
            }
        }
        let dx = lu_solve(a, c.iter().map(|v| -v).collect());
        // Backtracking on ‖c‖∞ (the smooth friction law is stiff near zero slip).
        let mut step = 1.0;
        let mut trial = x.clone();
        for _ in 0..40 {
            for (k, &i) in unknowns.iter().enumerate() {
                trial[i] = x[i] + step * dx[k];
            }
            t.constraints(&trial, &mut c);
            if c.iter().fold(0.0f64, |a, v| a.max(v.abs())) < (1.0 - 1e-4 * step) * norm {
                break;
            }
            step *= 0.5;
        }
        x.copy_from_slice(&trial);
    }
    t.constraints(&x, &mut c);
    let norm = c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(norm < 1e-9, "Newton did not converge: defect {norm:e}");
    x
}

pub fn lu_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
            .unwrap();
        a.swap(k, p);
        b.swap(k, p);
        for i in k + 1..n {
            let f = a[i][k] / a[k][k];
            if f != 0.0 {
                let (top, rest) = a.split_at_mut(i);
                for (x, y) in rest[0][k..].iter_mut().zip(&top[k][k..]) {
                    *x -= f * y;
                }
                b[i] -= f * b[k];
            }
        }
    }
    for k in (0..n).rev() {
        let s: f64 = (k + 1..n).map(|j| a[k][j] * b[j]).sum();
        b[k] = (b[k] - s) / a[k][k];
    }
    b
}

/// One interval of length `h` from `z0` with `(α, u1, u2)` (SI) as the predictor `t` sees it: the
/// states at the interval's end (SI), every state variable started at `z0`.
pub fn predict(
    mut t: Box<dyn Transcription>,
    z0: &[f64; NX],
    controls: &[[f64; 3]],
) -> Vec<[f64; NX]> {
    let units = t.scaling().units;
    t.set_initial_state(z0);
    let layout = *t.layout();
    let z0u = units.state_to_unit(z0);
    let cu = units.control();
    let mut x = vec![0.0; t.num_variables()];
    for (j, c) in controls.iter().enumerate().take(layout.intervals()) {
        let o = layout.control(j);
        for k in 0..3 {
            x[o + k] = c[k] / cu[k];
        }
        // Every state of the interval (algebraic block too, for the pulse form) from z0.
        for i in o + 3..o + layout.stride() {
            x[i] = z0u[(i - o - 3) % NX];
        }
    }
    let x = solve_states(t.as_mut(), x);
    t.unpack(&x).0
}

/// ∞-norm of `a − b` in the robot's units.
pub fn dist(units: &Units, a: &[f64; NX], b: &[f64; NX]) -> f64 {
    let (a, b) = (units.state_to_unit(a), units.state_to_unit(b));
    (0..NX).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
}

/// The one-interval problem of length `h` from `z0` with the default friction smoothing of the
/// robot's units (1e-3 `ℓ/τ`).
pub fn one_interval_config(p: Params, h: f64, z0: &[f64; NX]) -> OcpConfig {
    OcpConfig {
        params: p,
        horizon: h,
        intervals: 1,
        initial_state: *z0,
        friction_smoothing: 1e-3 * Units::of(&p).velocity(),
        ..OcpConfig::default()
    }
}
