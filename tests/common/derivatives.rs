//! Exact derivatives of an NLP against finite differences: the gradient, the constraint
//! Jacobian and the Lagrangian Hessian, and the sanity of the sparsity patterns (in range,
//! lower-triangular, no duplicates, the whole diagonal, covering every nonzero the finite
//! differences see). Panics with the entry on a mismatch (proptest reports it as a failure).

use slipmpc::solver::Nlp;
use std::collections::HashSet;

/// Fourth-order central difference of `g` along coordinate `i`, at steps `d` and `d/2`. An entry
/// whose two estimates disagree beyond their truncation and rounding error has a kink of `g`
/// (the brake's saturation, a `max`) inside its stencil, where no finite difference estimates a
/// derivative: it is returned as NaN and skipped by the comparisons.
fn fd<F: FnMut(&[f64]) -> Vec<f64>>(x: &[f64], i: usize, mut g: F) -> Vec<f64> {
    let mut at = |t: f64| {
        let mut y = x.to_vec();
        y[i] += t;
        g(&y)
    };
    let mut stencil = |d: f64| {
        let (m2, m1, p1, p2) = (at(-2.0 * d), at(-d), at(d), at(2.0 * d));
        let scale = m2.iter().chain(&p2).fold(0.0_f64, |m, v| m.max(v.abs()));
        let est: Vec<f64> = (0..m1.len())
            .map(|k| (m2[k] - 8.0 * m1[k] + 8.0 * p1[k] - p2[k]) / (12.0 * d))
            .collect();
        (est, scale)
    };
    let (d, half) = (1e-4, 5e-5);
    let ((a, scale), (b, _)) = (stencil(d), stencil(half));
    a.iter()
        .zip(&b)
        .map(|(&a, &b)| {
            // Rounding of the d/2 stencil: ~1e-16 |g| / (d/2) per value, a few values.
            let tol = 1e-7 * a.abs().max(b.abs()).max(1.0) + 1e-10 * scale;
            if (a - b).abs() <= tol {
                a
            } else {
                f64::NAN
            }
        })
        .collect()
}

/// Entries skipped for a kink in their stencil, and entries compared (a point on kinks
/// everywhere would check nothing).
#[derive(Default)]
struct Skipped {
    kinks: usize,
    compared: usize,
}

/// `|exact − approx| ≤ 1e-6 max(|exact|, |approx|, 1) + noise`, where `noise` bounds the rounding error
/// of the stencil (about `3e-12 |g|` for values of size `|g|`).
fn close(exact: f64, approx: f64, noise: f64, what: &str, skipped: &mut Skipped) {
    if approx.is_nan() {
        skipped.kinks += 1;
        return;
    }
    skipped.compared += 1;
    let tol = 1e-6 * exact.abs().max(approx.abs()).max(1.0) + noise;
    assert!(
        (exact - approx).abs() <= tol,
        "{what}: exact {exact} vs finite difference {approx}"
    );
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
pub fn check_derivatives(nlp: &mut dyn Nlp, x: &[f64], sigma: f64, lambda: &[f64]) {
    let (n, m) = (nlp.num_variables(), nlp.num_constraints());
    assert_eq!(x.len(), n);

    let jp = nlp.jacobian_pattern();
    let hp = nlp.hessian_pattern();
    assert!(
        jp.iter().all(|&(r, c)| r < m && c < n),
        "Jacobian pattern out of range"
    );
    assert!(
        hp.iter().all(|&(r, c)| r < n && c <= r),
        "Hessian pattern not lower-triangular"
    );
    let jset: HashSet<_> = jp.iter().copied().collect();
    let hset: HashSet<_> = hp.iter().copied().collect();
    assert_eq!(jset.len(), jp.len(), "duplicate Jacobian entries");
    assert_eq!(hset.len(), hp.len(), "duplicate Hessian entries");
    assert!(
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
    let mut skipped = Skipped::default();
    for i in 0..n {
        let df = fd(x, i, |y| vec![nlp.objective(y)]);
        close(grad[i], df[0], f_noise, &format!("∂f/∂x{i}"), &mut skipped);
        let dc = fd(x, i, |y| {
            let mut c = vec![0.0; m];
            nlp.constraints(y, &mut c);
            c
        });
        for r in 0..m {
            close(
                jac[r][i],
                dc[r],
                c_noise,
                &format!("∂c{r}/∂x{i}"),
                &mut skipped,
            );
            if dc[r].abs() > 1e-9 + 10.0 * c_noise {
                assert!(
                    jset.contains(&(r, i)),
                    "Jacobian pattern misses ({r}, {i}) = {}",
                    dc[r]
                );
            }
        }
        let dg = fd(x, i, |y| lagrangian_gradient(nlp, y, sigma, lambda));
        // Column i of the Hessian; compare the lower triangle (r ≥ i) with the stored entries.
        for r in i..n {
            close(
                hess[r][i],
                dg[r],
                g_noise,
                &format!("∂²L/∂x{r}∂x{i}"),
                &mut skipped,
            );
            if dg[r].abs() > 1e-7 + 10.0 * g_noise {
                assert!(
                    hset.contains(&(r, i)),
                    "Hessian pattern misses ({r}, {i}) = {}",
                    dg[r]
                );
            }
        }
    }
    assert!(
        skipped.kinks * 50 <= skipped.compared,
        "{} of {} entries have a kink in their stencil: the point checks too little",
        skipped.kinks,
        skipped.compared + skipped.kinks
    );
}
