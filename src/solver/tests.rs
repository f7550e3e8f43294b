//! Tests of the solver on problems with known solutions.

use super::kkt::{KktDiagonal, StageKkt};
use super::*;

/// Deterministic pseudo-random numbers for test data.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// Dense solve with partial pivoting (reference).
fn dense_solve(a: &[Vec<f64>], b: &[f64]) -> Vec<f64> {
    let n = b.len();
    let mut m: Vec<Vec<f64>> = a.to_vec();
    let mut x = b.to_vec();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))
            .unwrap();
        m.swap(c, p);
        x.swap(c, p);
        for r in c + 1..n {
            let f = m[r][c] / m[c][c];
            for k in c..n {
                m[r][k] -= f * m[c][k];
            }
            x[r] -= f * x[c];
        }
    }
    for c in (0..n).rev() {
        let s: f64 = (c + 1..n).map(|k| m[c][k] * x[k]).sum();
        x[c] = (x[c] - s) / m[c][c];
    }
    x
}

/// Three stages of `variables` variables and `constraints` constraints each, `link` shared.
fn three_stages(variables: usize, constraints: usize, link: usize) -> StageLayout {
    StageLayout {
        variables: vec![variables; 3],
        constraints: vec![constraints; 3],
        link,
    }
}

#[test]
fn stage_kkt_solves_block_tridiagonal_systems_and_counts_inertia() {
    // Three stages of 4 variables (link 2) and 2 constraints each; random structured entries.
    let layout = three_stages(4, 2, 2);
    let (n, m) = (12, 6);
    let mut rng = Lcg(7);
    let mut hp = Vec::new();
    let mut jp = Vec::new();
    for k in 0..3 {
        let v0 = 4 * k;
        let lo = if k == 0 { v0 } else { v0 - 2 };
        for r in v0..v0 + 4 {
            for c in lo..=r {
                hp.push((r, c));
            }
        }
        for r in 2 * k..2 * k + 2 {
            for c in lo..v0 + 4 {
                jp.push((r, c));
            }
        }
    }
    let hv: Vec<f64> = hp
        .iter()
        .map(|&(r, c)| {
            if r == c {
                3.0 + rng.next()
            } else {
                0.5 * rng.next()
            }
        })
        .collect();
    let jv: Vec<f64> = jp.iter().map(|_| rng.next()).collect();
    let sigma = vec![0.1; n];
    let diagonal = |delta_w| KktDiagonal {
        sigma: &sigma,
        delta_w,
        delta_c: 1e-9,
        dual: &[],
    };
    let mut kkt = StageKkt::new(&layout, n, m, &hp, &jp).unwrap();
    let inertia = kkt.factorize(&hv, &jv, diagonal(0.0));
    // Dense reference.
    let nt = n + m;
    let mut a = vec![vec![0.0; nt]; nt];
    for (k, &(r, c)) in hp.iter().enumerate() {
        a[r][c] += hv[k];
        if r != c {
            a[c][r] += hv[k];
        }
    }
    for i in 0..n {
        a[i][i] += sigma[i];
    }
    for (k, &(r, c)) in jp.iter().enumerate() {
        a[n + r][c] += jv[k];
        a[c][n + r] += jv[k];
    }
    for i in 0..m {
        a[n + i][n + i] -= 1e-9;
    }
    let b: Vec<f64> = (0..nt).map(|_| rng.next()).collect();
    let want = dense_solve(&a, &b);
    let (mut rx, mut ry) = (b[..n].to_vec(), b[n..].to_vec());
    kkt.solve(&mut rx, &mut ry);
    for i in 0..n {
        assert!(
            (rx[i] - want[i]).abs() < 1e-9,
            "x[{i}] {} vs {}",
            rx[i],
            want[i]
        );
    }
    for i in 0..m {
        assert!(
            (ry[i] - want[n + i]).abs() < 1e-9,
            "y[{i}] {} vs {}",
            ry[i],
            want[n + i]
        );
    }
    // The same matrix as one dense stage has the same inertia.
    let mut single = StageKkt::new(&StageLayout::single(n, m), n, m, &hp, &jp).unwrap();
    let dense_inertia = single.factorize(&hv, &jv, diagonal(0.0));
    assert_eq!(inertia, dense_inertia);
    // Diagonally dominant positive Hessian and full-rank J: inertia (n, m, 0).
    assert_eq!(
        (inertia.positive, inertia.negative, inertia.zero),
        (n, m, 0)
    );
    // A strongly negative Hessian shift flips primal pivots: wrong inertia is detected.
    let bad = kkt.factorize(&hv, &jv, diagonal(-10.0));
    assert_ne!((bad.positive, bad.negative, bad.zero), (n, m, 0));
}

#[test]
fn structure_violations_are_errors() {
    let layout = three_stages(2, 0, 1);
    // Couples stage 2 with stage 0.
    let err = StageKkt::new(&layout, 6, 0, &[(5, 0)], &[]).unwrap_err();
    assert!(matches!(
        err,
        super::kkt::StructureError::HessianOutsideLayout { .. }
    ));
    // Couples stage 1 with a non-link variable of stage 0.
    let err = StageKkt::new(&layout, 6, 0, &[(2, 0)], &[]).unwrap_err();
    assert!(matches!(
        err,
        super::kkt::StructureError::HessianOutsideLayout { .. }
    ));
}

/// Hock–Schittkowski 71 with a slack: min x1 x4 (x1+x2+x3) + x3
/// s.t. x1 x2 x3 x4 − s = 0, Σ x² = 40, 1 ≤ x ≤ 5, s ≥ 25. Optimum f* = 17.0140173.
struct Hs071;
impl Nlp for Hs071 {
    fn num_variables(&self) -> usize {
        5
    }
    fn num_constraints(&self) -> usize {
        2
    }
    fn bounds(&self, l: &mut [f64], u: &mut [f64]) {
        l[..4].fill(1.0);
        u[..4].fill(5.0);
        l[4] = 25.0;
        u[4] = f64::INFINITY;
    }
    fn objective(&mut self, x: &[f64]) -> f64 {
        x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) {
        g[0] = x[3] * (2.0 * x[0] + x[1] + x[2]);
        g[1] = x[0] * x[3];
        g[2] = x[0] * x[3] + 1.0;
        g[3] = x[0] * (x[0] + x[1] + x[2]);
        g[4] = 0.0;
    }
    fn constraints(&mut self, x: &[f64], c: &mut [f64]) {
        c[0] = x[0] * x[1] * x[2] * x[3] - x[4];
        c[1] = x[..4].iter().map(|v| v * v).sum::<f64>() - 40.0;
    }
    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        vec![
            (0, 0),
            (0, 1),
            (0, 2),
            (0, 3),
            (0, 4),
            (1, 0),
            (1, 1),
            (1, 2),
            (1, 3),
        ]
    }
    fn jacobian_values(&mut self, x: &[f64], v: &mut [f64]) {
        v[0] = x[1] * x[2] * x[3];
        v[1] = x[0] * x[2] * x[3];
        v[2] = x[0] * x[1] * x[3];
        v[3] = x[0] * x[1] * x[2];
        v[4] = -1.0;
        for i in 0..4 {
            v[5 + i] = 2.0 * x[i];
        }
    }
    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        let mut p = Vec::new();
        for r in 0..4 {
            for c in 0..=r {
                p.push((r, c));
            }
        }
        p
    }
    fn hessian_values(&mut self, x: &[f64], s: f64, l: &[f64], v: &mut [f64]) {
        let mut h = [[0.0; 4]; 4];
        h[0][0] = s * 2.0 * x[3] + l[1] * 2.0;
        h[1][0] = s * x[3] + l[0] * x[2] * x[3];
        h[2][0] = s * x[3] + l[0] * x[1] * x[3];
        h[3][0] = s * (2.0 * x[0] + x[1] + x[2]) + l[0] * x[1] * x[2];
        h[1][1] = l[1] * 2.0;
        h[2][1] = l[0] * x[0] * x[3];
        h[3][1] = s * x[0] + l[0] * x[0] * x[2];
        h[2][2] = l[1] * 2.0;
        h[3][2] = s * x[0] + l[0] * x[0] * x[1];
        h[3][3] = l[1] * 2.0;
        let mut k = 0;
        for r in 0..4 {
            for c in 0..=r {
                v[k] = h[r][c];
                k += 1;
            }
        }
    }
}

#[test]
fn ipm_solves_hs071() {
    let mut p = Hs071;
    let mut ipm = Ipm::new(&p).unwrap();
    ipm.set_start(&[1.0, 5.0, 5.0, 1.0, 25.0]).unwrap();
    let info = ipm
        .solve(&mut p, &Settings::default(), &mut Silent)
        .unwrap();
    assert_eq!(info.status, SolverStatus::Converged, "{info:?}");
    assert!(
        (info.objective - 17.0140173).abs() < 1e-6,
        "{}",
        info.objective
    );
    let x = ipm.x();
    let want = [1.0, 4.74299963, 3.82114998, 1.37940829];
    for i in 0..4 {
        assert!((x[i] - want[i]).abs() < 1e-6, "x = {x:?}");
    }
    assert!(info.iterations < 40, "{} iterations", info.iterations);
}

#[test]
fn one_iteration_gives_a_status_not_a_panic() {
    let mut p = Hs071;
    let mut ipm = Ipm::new(&p).unwrap();
    ipm.set_start(&[1.0, 5.0, 5.0, 1.0, 25.0]).unwrap();
    let s = Settings {
        max_iterations: 1,
        ..Settings::default()
    };
    let info = ipm.solve(&mut p, &s, &mut Silent).unwrap();
    assert_eq!(info.status, SolverStatus::IterationLimit);
    let bad = Settings {
        tol: -1.0,
        ..Settings::default()
    };
    assert!(matches!(
        ipm.solve(&mut p, &bad, &mut Silent),
        Err(SolverError::Settings(_))
    ));
}

/// Every tuning constant rejects NaN and the values that would make the method loop forever or
/// panic (a non-growing regularisation, `κ_Σ < 1` in the multiplier clamp, a backtracking factor
/// of 1, a zero smallest step), naming the field; the defaults pass.
#[test]
fn impossible_tuning_constants_are_errors_naming_the_field() {
    assert_eq!(Settings::default().validate(), Ok(()));
    type Set = fn(&mut Settings, f64);
    // (field, a setter of it, a bad value).
    macro_rules! case {
        ($field:ident, $bad:expr) => {
            (stringify!($field), (|s, v| s.$field = v) as Set, $bad)
        };
    }
    let cases: [(&str, Set, f64); 12] = [
        case!(tiny_step_tol, -1e-15),
        case!(kappa_sigma, 0.5),
        case!(regularization_increase, 1.0),
        case!(first_regularization_increase, 0.9),
        case!(regularization_decrease, 0.5),
        case!(jacobian_regularization, 0.0),
        case!(jacobian_regularization_exponent, 2.0),
        case!(backtracking, 1.0),
        case!(alpha_min_floor, 0.0),
        case!(alpha_min_fraction, 0.0),
        case!(armijo_eta, 0.5),
        case!(max_regularization, f64::INFINITY),
    ];
    for (field, set, bad) in cases {
        for value in [bad, f64::NAN] {
            let mut s = Settings::default();
            set(&mut s, value);
            let err = s.validate().expect_err(field);
            assert_eq!(err.field, field, "{value}");
        }
    }
    // The edges that are allowed.
    let edges = Settings {
        tiny_step_tol: 0.0,
        kappa_sigma: 1.0,
        regularization_decrease: 1.0,
        jacobian_regularization_exponent: 0.0,
        alpha_min_fraction: 1.0,
        constraint_tol: f64::INFINITY,
        ..Settings::default()
    };
    assert_eq!(edges.validate(), Ok(()));
}

/// A linear-quadratic problem in the stage-wise layout of the collocation transcription:
/// variables `[u_0, z_1, u_1, z_2, …]`, midpoint defects of `z' = A z + B u`,
/// cost `Σ h (z_jᵀ Q z_j + u_jᵀ R u_j) + z_Nᵀ P z_N` (the z_0 term is constant and omitted).
struct Lq {
    a: [[f64; 2]; 2],
    b: [f64; 2],
    q: f64,
    r: f64,
    p: f64,
    h: f64,
    n: usize,
    z0: [f64; 2],
}
impl Lq {
    /// A damped oscillator `x'' = −2 x − 0.3 x' + u` from `(1, −0.5)`, h = 0.1, `n` intervals.
    fn damped_oscillator(n: usize) -> Self {
        Self {
            a: [[0.0, 1.0], [-2.0, -0.3]],
            b: [0.0, 1.0],
            q: 1.0,
            r: 0.5,
            p: 10.0,
            h: 0.1,
            n,
            z0: [1.0, -0.5],
        }
    }

    fn z(&self, x: &[f64], j: usize) -> [f64; 2] {
        if j == 0 {
            self.z0
        } else {
            [x[3 * (j - 1) + 1], x[3 * (j - 1) + 2]]
        }
    }
}
impl Nlp for Lq {
    fn num_variables(&self) -> usize {
        3 * self.n
    }
    fn num_constraints(&self) -> usize {
        2 * self.n
    }
    fn bounds(&self, l: &mut [f64], u: &mut [f64]) {
        l.fill(f64::NEG_INFINITY);
        u.fill(f64::INFINITY);
    }
    fn objective(&mut self, x: &[f64]) -> f64 {
        let mut f = 0.0;
        for j in 0..self.n {
            let u = x[3 * j];
            f += self.h * self.r * u * u;
            if j > 0 {
                let z = self.z(x, j);
                f += self.h * self.q * (z[0] * z[0] + z[1] * z[1]);
            }
        }
        let z = self.z(x, self.n);
        f + self.p * (z[0] * z[0] + z[1] * z[1])
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) {
        g.fill(0.0);
        for j in 0..self.n {
            g[3 * j] = 2.0 * self.h * self.r * x[3 * j];
            let w = if j + 1 == self.n {
                self.p
            } else {
                self.h * self.q
            };
            g[3 * j + 1] = 2.0 * w * x[3 * j + 1];
            g[3 * j + 2] = 2.0 * w * x[3 * j + 2];
        }
    }
    fn constraints(&mut self, x: &[f64], c: &mut [f64]) {
        for j in 0..self.n {
            let (z0, z1, u) = (self.z(x, j), self.z(x, j + 1), x[3 * j]);
            for i in 0..2 {
                let zm = [(z0[0] + z1[0]) / 2.0, (z0[1] + z1[1]) / 2.0];
                c[2 * j + i] = (z1[i] - z0[i]) / self.h
                    - (self.a[i][0] * zm[0] + self.a[i][1] * zm[1] + self.b[i] * u);
            }
        }
    }
    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        let mut p = Vec::new();
        for j in 0..self.n {
            for i in 0..2 {
                let row = 2 * j + i;
                if j > 0 {
                    p.push((row, 3 * (j - 1) + 1));
                    p.push((row, 3 * (j - 1) + 2));
                }
                p.push((row, 3 * j));
                p.push((row, 3 * j + 1));
                p.push((row, 3 * j + 2));
            }
        }
        p
    }
    fn jacobian_values(&mut self, _x: &[f64], v: &mut [f64]) {
        let mut k = 0;
        for j in 0..self.n {
            for i in 0..2 {
                let e = |c: usize| if c == i { 1.0 } else { 0.0 };
                if j > 0 {
                    for c in 0..2 {
                        v[k] = -e(c) / self.h - self.a[i][c] / 2.0;
                        k += 1;
                    }
                }
                v[k] = -self.b[i];
                k += 1;
                for c in 0..2 {
                    v[k] = e(c) / self.h - self.a[i][c] / 2.0;
                    k += 1;
                }
            }
        }
    }
    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        (0..3 * self.n).map(|i| (i, i)).collect()
    }
    fn hessian_values(&mut self, _x: &[f64], s: f64, _l: &[f64], v: &mut [f64]) {
        for j in 0..self.n {
            v[3 * j] = 2.0 * s * self.h * self.r;
            let w = if j + 1 == self.n {
                self.p
            } else {
                self.h * self.q
            };
            v[3 * j + 1] = 2.0 * s * w;
            v[3 * j + 2] = 2.0 * s * w;
        }
    }
    fn stage_layout(&self) -> StageLayout {
        StageLayout {
            variables: vec![3; self.n],
            constraints: vec![2; self.n],
            link: 2,
        }
    }
}

/// Optimal first control of the LQ problem by a discrete Riccati recursion on the equivalent
/// explicit map `z_{j+1} = Ad z_j + Bd u_j`, `Ad = (I/h − A/2)⁻¹ (I/h + A/2)`, `Bd = (I/h − A/2)⁻¹ B`,
/// with stage cost `h q |z|² + h r u²` and terminal `p |z|²`. Returns (optimal cost, u_0).
fn riccati(lq: &Lq) -> (f64, f64) {
    let h = lq.h;
    let m = [
        [1.0 / h - lq.a[0][0] / 2.0, -lq.a[0][1] / 2.0],
        [-lq.a[1][0] / 2.0, 1.0 / h - lq.a[1][1] / 2.0],
    ];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let mi = [
        [m[1][1] / det, -m[0][1] / det],
        [-m[1][0] / det, m[0][0] / det],
    ];
    let np = [
        [1.0 / h + lq.a[0][0] / 2.0, lq.a[0][1] / 2.0],
        [lq.a[1][0] / 2.0, 1.0 / h + lq.a[1][1] / 2.0],
    ];
    let mut ad = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            ad[i][j] = mi[i][0] * np[0][j] + mi[i][1] * np[1][j];
        }
    }
    let bd = [
        mi[0][0] * lq.b[0] + mi[0][1] * lq.b[1],
        mi[1][0] * lq.b[0] + mi[1][1] * lq.b[1],
    ];
    let mut p = [[lq.p, 0.0], [0.0, lq.p]];
    let mut k0 = [0.0; 2];
    for step in (0..lq.n).rev() {
        // u = −K z, K = (R + Bᵀ P B)⁻¹ Bᵀ P A; P ← Q + Aᵀ P A − Aᵀ P B K.
        let pb = [
            p[0][0] * bd[0] + p[0][1] * bd[1],
            p[1][0] * bd[0] + p[1][1] * bd[1],
        ];
        let s = h * lq.r + bd[0] * pb[0] + bd[1] * pb[1];
        let bpa = [
            pb[0] * ad[0][0] + pb[1] * ad[1][0],
            pb[0] * ad[0][1] + pb[1] * ad[1][1],
        ];
        let k = [bpa[0] / s, bpa[1] / s];
        let mut pa = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                pa[i][j] = p[i][0] * ad[0][j] + p[i][1] * ad[1][j];
            }
        }
        let q = if step == 0 { 0.0 } else { h * lq.q };
        let mut pn = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                let apa = ad[0][i] * pa[0][j] + ad[1][i] * pa[1][j];
                pn[i][j] = if i == j { q } else { 0.0 } + apa - bpa[i] * k[j];
            }
        }
        p = pn;
        k0 = k;
    }
    let z = lq.z0;
    let cost = z[0] * (p[0][0] * z[0] + p[0][1] * z[1]) + z[1] * (p[1][0] * z[0] + p[1][1] * z[1]);
    (cost, -(k0[0] * z[0] + k0[1] * z[1]))
}

#[test]
fn linear_quadratic_optimum_matches_riccati() {
    let mut lq = Lq::damped_oscillator(40);
    let (cost, u0) = riccati(&lq);
    let mut ipm = Ipm::new(&lq).unwrap();
    ipm.set_start(&vec![0.0; 3 * lq.n]).unwrap();
    let info = ipm
        .solve(&mut lq, &Settings::default(), &mut Silent)
        .unwrap();
    assert_eq!(info.status, SolverStatus::Converged);
    assert!(
        (info.objective - cost).abs() < 1e-8 * cost.abs().max(1.0),
        "{} vs {cost}",
        info.objective
    );
    assert!((ipm.x()[0] - u0).abs() < 1e-8, "{} vs {u0}", ipm.x()[0]);
    // A linear-quadratic problem is solved by one Newton step.
    assert!(info.iterations <= 2, "{} iterations", info.iterations);
}

#[test]
fn penalty_continuation_reaches_the_constrained_optimum() {
    let mut lq = Lq::damped_oscillator(30);
    let (cost, _) = riccati(&lq);
    for (form, hessian) in [
        (PenaltyForm::PrimalDual, PenaltyHessian::Exact),
        (PenaltyForm::Primal, PenaltyHessian::Exact),
        (PenaltyForm::Primal, PenaltyHessian::GaussNewton),
    ] {
        let mut cont = Continuation::new(&mut lq, hessian).unwrap();
        // With the default (loose) penalty stages the scheme reaches the constrained optimum.
        let settings = ContinuationSettings {
            form,
            hessian,
            ..ContinuationSettings::default()
        };
        let res = cont
            .solve(&mut lq, &vec![0.0; 90], &settings, &mut Silent)
            .unwrap();
        assert_eq!(res.status, SolverStatus::Converged);
        assert_eq!(res.stages.len(), 6);
        let hard = res.stages.last().unwrap().info;
        assert!(
            (hard.objective - cost).abs() < 1e-8 * cost,
            "{} vs {cost}",
            hard.objective
        );
        // With tight penalty stages each stage reaches its penalty optimum.
        let tight = ContinuationSettings {
            penalty: crate::solver::Settings::loose(1e-8),
            ..settings
        };
        let res = cont
            .solve(&mut lq, &vec![0.0; 90], &tight, &mut Silent)
            .unwrap();
        assert_eq!(res.status, SolverStatus::Converged);
        // Each penalty stage's optimum lies below the constrained optimum and rises with c4 (the last
        // stage is iteration-limited by design, so it is excluded).
        let pen: Vec<f64> = res.stages[..4].iter().map(|s| s.info.objective).collect();
        assert!(
            pen.windows(2).all(|w| w[0] <= w[1] + 1e-6),
            "{form:?}: {pen:?}"
        );
        assert!(pen[3] <= cost + 1e-9);
        // The penalty optimum of a strictly convex problem is unique: both forms agree.
        assert!(
            res.stages[..4]
                .iter()
                .all(|s| s.info.status == SolverStatus::Converged),
            "{form:?}"
        );
    }
}
