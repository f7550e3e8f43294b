//! Exact derivatives of the transcriptions (smooth, complementarity, pulse) against finite differences at random points, and the
//! sanity of their sparsity patterns.

mod common;

use proptest::prelude::*;
use slipmpc::ocp::{
    BrakePoint, ComplementarityTranscription, OcpConfig, PulseTranscription, SmoothTranscription,
};
use slipmpc::solver::Nlp;
use std::collections::HashSet;

/// The tests' generator (`tests/common`), so that one proptest seed gives one whole random point.
struct Rng(common::Rng);

impl Rng {
    fn new(seed: u64) -> Self {
        Self(common::Rng(seed))
    }
    fn next(&mut self) -> f64 {
        self.0.next()
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0.range(lo, hi)
    }
    fn state(&mut self) -> [f64; 8] {
        let mut z: [f64; 8] = std::array::from_fn(|_| self.uniform(-2.0, 2.0));
        // Wheel speeds on both sides of the brake saturation |w| = 3.
        z[6] = self.uniform(-4.5, 4.5);
        z[7] = self.uniform(-4.5, 4.5);
        z
    }
}

/// A random configuration of `intervals` intervals: random boundary data, weights and free mask.
fn random_config(rng: &mut Rng, intervals: usize) -> OcpConfig {
    let mut cfg = OcpConfig {
        intervals,
        horizon: rng.uniform(0.5, 4.0),
        ..OcpConfig::default()
    };
    cfg.initial_state = rng.state();
    cfg.target = rng.state();
    cfg.free = std::array::from_fn(|_| rng.next() < 0.25);
    cfg.terminal = rng.uniform(1.0, 1e4);
    cfg.motor = [rng.uniform(0.1, 1.0), rng.uniform(0.1, 1.0)];
    cfg.slip = rng.uniform(0.1, 2.0);
    cfg.friction_smoothing = rng.uniform(1e-3, 0.5);
    cfg.params.mu_dynamic = rng.uniform(0.2, 0.7);
    cfg.params.mu_static = 0.7;
    cfg
}

/// A random point: controls inside their bounds, nodes random; `algebraic` extra variables per
/// interval filled by `alg`.
fn random_point(
    rng: &mut Rng,
    intervals: usize,
    alg: &dyn Fn(&mut Rng, usize) -> f64,
    n_alg: usize,
) -> Vec<f64> {
    let mut x = Vec::new();
    for _ in 0..intervals {
        x.extend([
            rng.uniform(0.05, 0.95),
            rng.uniform(-25.0, 25.0),
            rng.uniform(-25.0, 25.0),
        ]);
        for k in 0..n_alg {
            x.push(alg(rng, k));
        }
        x.extend(rng.state());
    }
    x
}

/// Fourth-order central difference of `g` along coordinate `i`.
fn fd<F: FnMut(&[f64]) -> Vec<f64>>(x: &[f64], i: usize, mut g: F) -> Vec<f64> {
    let d = 1e-4;
    let mut at = |t: f64| {
        let mut y = x.to_vec();
        y[i] += t;
        g(&y)
    };
    let (m2, m1, p1, p2) = (at(-2.0 * d), at(-d), at(d), at(2.0 * d));
    (0..m1.len())
        .map(|k| (m2[k] - 8.0 * m1[k] + 8.0 * p1[k] - p2[k]) / (12.0 * d))
        .collect()
}

/// `|exact − approx| ≤ 1e-6 max(|exact|, |approx|, 1) + noise`, where `noise` bounds the rounding error
/// of the stencil (about `3e-12 |g|` for values of size `|g|`).
fn close(exact: f64, approx: f64, noise: f64, what: &str) -> Result<(), TestCaseError> {
    let tol = 1e-6 * exact.abs().max(approx.abs()).max(1.0) + noise;
    prop_assert!(
        (exact - approx).abs() <= tol,
        "{what}: exact {exact} vs finite difference {approx}"
    );
    Ok(())
}

/// The rounding noise of a finite difference of values of size `scale`.
fn noise(values: &[f64]) -> f64 {
    1e-11 * values.iter().fold(0.0, |m: f64, v| m.max(v.abs()))
}

fn dense_jacobian(nlp: &mut dyn Nlp, x: &[f64]) -> Vec<Vec<f64>> {
    let pattern = nlp.jacobian_pattern();
    let mut values = vec![0.0; pattern.len()];
    nlp.jacobian_values(x, &mut values);
    let mut jac = vec![vec![0.0; nlp.num_variables()]; nlp.num_constraints()];
    for (&(r, c), v) in pattern.iter().zip(&values) {
        jac[r][c] += v;
    }
    jac
}

/// `σ ∇f + Jᵀ λ`.
fn lagrangian_gradient(nlp: &mut dyn Nlp, x: &[f64], sigma: f64, lambda: &[f64]) -> Vec<f64> {
    let mut g = vec![0.0; nlp.num_variables()];
    nlp.gradient(x, &mut g);
    g.iter_mut().for_each(|v| *v *= sigma);
    for (r, row) in dense_jacobian(nlp, x).iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            g[c] += lambda[r] * v;
        }
    }
    g
}

/// Gradient, Jacobian and Lagrangian Hessian against finite differences; patterns in range,
/// lower-triangular, without duplicates and covering every nonzero of the finite differences.
fn check_derivatives(
    nlp: &mut dyn Nlp,
    x: &[f64],
    sigma: f64,
    lambda: &[f64],
) -> Result<(), TestCaseError> {
    let (n, m) = (nlp.num_variables(), nlp.num_constraints());
    prop_assert_eq!(x.len(), n);

    let jp = nlp.jacobian_pattern();
    let hp = nlp.hessian_pattern();
    prop_assert!(
        jp.iter().all(|&(r, c)| r < m && c < n),
        "Jacobian pattern out of range"
    );
    prop_assert!(
        hp.iter().all(|&(r, c)| r < n && c <= r),
        "Hessian pattern not lower-triangular"
    );
    let jset: HashSet<_> = jp.iter().copied().collect();
    let hset: HashSet<_> = hp.iter().copied().collect();
    prop_assert_eq!(jset.len(), jp.len(), "duplicate Jacobian entries");
    prop_assert_eq!(hset.len(), hp.len(), "duplicate Hessian entries");
    prop_assert!(
        (0..n).all(|i| hset.contains(&(i, i))),
        "Hessian pattern lacks a diagonal entry"
    );

    let mut grad = vec![0.0; n];
    nlp.gradient(x, &mut grad);
    let jac = dense_jacobian(nlp, x);
    let mut hv = vec![0.0; hp.len()];
    nlp.hessian_values(x, sigma, lambda, &mut hv);
    let mut hess = vec![vec![0.0; n]; n];
    for (&(r, c), v) in hp.iter().zip(&hv) {
        hess[r][c] += v;
    }

    let f_noise = noise(&[nlp.objective(x)]);
    let mut c0 = vec![0.0; m];
    nlp.constraints(x, &mut c0);
    let c_noise = noise(&c0);
    let g_noise = noise(&lagrangian_gradient(nlp, x, sigma, lambda));
    for i in 0..n {
        let df = fd(x, i, |y| vec![nlp.objective(y)]);
        close(grad[i], df[0], f_noise, &format!("∂f/∂x{i}"))?;
        let dc = fd(x, i, |y| {
            let mut c = vec![0.0; m];
            nlp.constraints(y, &mut c);
            c
        });
        for r in 0..m {
            close(jac[r][i], dc[r], c_noise, &format!("∂c{r}/∂x{i}"))?;
            if dc[r].abs() > 1e-9 {
                prop_assert!(
                    jset.contains(&(r, i)),
                    "Jacobian pattern misses ({r}, {i}) = {}",
                    dc[r]
                );
            }
        }
        let dg = fd(x, i, |y| lagrangian_gradient(nlp, y, sigma, lambda));
        // Column i of the Hessian; compare the lower triangle (r ≥ i) with the stored entries.
        for r in i..n {
            close(hess[r][i], dg[r], g_noise, &format!("∂²L/∂x{r}∂x{i}"))?;
            if dg[r].abs() > 1e-7 {
                prop_assert!(
                    hset.contains(&(r, i)),
                    "Hessian pattern misses ({r}, {i}) = {}",
                    dg[r]
                );
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn smooth_derivatives_match_finite_differences(seed in 1u64.., intervals in 1usize..=4) {
        let mut rng = Rng::new(seed);
        let cfg = random_config(&mut rng, intervals);
        let mut nlp = SmoothTranscription::new(cfg).unwrap();
        let x = random_point(&mut rng, intervals, &|_, _| 0.0, 0);
        let lambda: Vec<f64> = (0..nlp.num_constraints()).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let sigma = rng.uniform(0.1, 2.0);
        check_derivatives(&mut nlp, &x, sigma, &lambda)?;
    }

    #[test]
    fn complementarity_derivatives_match_finite_differences(seed in 1u64.., intervals in 1usize..=3) {
        let mut rng = Rng::new(seed);
        let cfg = random_config(&mut rng, intervals);
        let tau = rng.uniform(0.0, 1e-2);
        let mut nlp = ComplementarityTranscription::new(cfg, tau).unwrap();
        // Per wheel [F_x, F_y, s, q, p].
        let alg = |rng: &mut Rng, k: usize| match k % 5 {
            0 | 1 => rng.uniform(-6.0, 6.0),
            2 => rng.uniform(0.0, 1.0),
            3 => rng.uniform(0.0, 40.0),
            _ => rng.uniform(0.0, 1e-2),
        };
        let x = random_point(&mut rng, intervals, &alg, 10);
        let lambda: Vec<f64> = (0..nlp.num_constraints()).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let sigma = rng.uniform(0.1, 2.0);
        check_derivatives(&mut nlp, &x, sigma, &lambda)?;
    }

    #[test]
    fn pulse_derivatives_match_finite_differences(seed in 1u64.., intervals in 1usize..=3) {
        // Soft to shorted-winding brakes (brake time constant I_s/K_b from 0.4 s to 8 ms), wheel
        // speeds on both sides of the brake's saturation.
        let mut rng = Rng::new(seed);
        let mut cfg = random_config(&mut rng, intervals);
        cfg.params.brake_gain = 10f64.powf(rng.uniform(1.0, 2.7));
        cfg.params.torque_limit = 3.0 * cfg.params.brake_gain;
        let mut nlp = PulseTranscription::new(cfg).unwrap();
        // The switch node z_a of each interval.
        let alg = |rng: &mut Rng, k: usize| if k >= 6 { rng.uniform(-4.5, 4.5) } else { rng.uniform(-2.0, 2.0) };
        let x = random_point(&mut rng, intervals, &alg, 8);
        let lambda: Vec<f64> = (0..nlp.num_constraints()).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let sigma = rng.uniform(0.1, 2.0);
        check_derivatives(&mut nlp, &x, sigma, &lambda)?;
    }

    #[test]
    fn fitted_brake_point_derivatives_match_finite_differences(seed in 1u64.., intervals in 1usize..=3) {
        // The blend with the brake at the fitted point (ocp::stiff_brake): soft to shorted-winding
        // brakes (x = h (1 − α) K_b / I_s from ~0.1 to ~100 on both sides of the series switch at
        // 0.1), wheel speeds on both sides of the brake's saturation.
        let mut rng = Rng::new(seed);
        let mut cfg = random_config(&mut rng, intervals);
        cfg.params.brake_gain = 10f64.powf(rng.uniform(-0.5, 2.7));
        cfg.params.torque_limit = 3.0 * cfg.params.brake_gain;
        let mut nlp = SmoothTranscription::with_brake_point(cfg, BrakePoint::Fitted).unwrap();
        let x = random_point(&mut rng, intervals, &|_, _| 0.0, 0);
        let lambda: Vec<f64> = (0..nlp.num_constraints()).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let sigma = rng.uniform(0.1, 2.0);
        check_derivatives(&mut nlp, &x, sigma, &lambda)?;
    }
}
