//! A primal-dual interior-point method with a filter line search (after Wächter & Biegler's IPOPT).
//!
//! For `min f(x) s.t. c(x) = 0, l ≤ x ≤ u` it follows the barrier problems
//! `min φ_μ(x) = f(x) − μ Σ ln(x − l) − μ Σ ln(u − x) s.t. c(x) = 0` for a decreasing μ:
//!
//! 1. Newton step on the primal-dual equations: with `Σ = Z_L/(x − l) + Z_U/(u − x)`,
//!    `[W + Σ + δw I, Jᵀ; J, −δc I] [dx; dλ] = −[∇φ_μ + Jᵀλ; c]`, then
//!    `dz_L = μ/(x − l) − z_L − Σ_L dx`, `dz_U = μ/(u − x) − z_U + Σ_U dx`.
//!    The KKT matrix must have inertia `(n, m, 0)`; otherwise `δw` is raised (inertia correction),
//!    and `δc` is raised when it is singular. The factorisation exploits the stage structure
//!    ([`super::kkt`]); up to two steps of iterative refinement follow each solve.
//! 2. Fraction-to-the-boundary rule `τ = max(0.99, 1 − μ)` for primal and dual step sizes.
//! 3. Filter line search on `(θ = ‖c‖₁, φ_μ)` with the switching condition and Armijo rule; the
//!    filter is reset when μ changes. There is no restoration phase: when no step is acceptable the
//!    filter is reset once, and then the solve ends [`SolverStatus::Stalled`].
//! 4. μ decreases (`μ ← max(μ_min, min(κ μ, μ^θ))`) once the barrier problem's error is below `10 μ`.
//!
//! The solver object holds all memory (allocated in [`Ipm::new`]) and can be reused for any number of
//! solves of problems with the same patterns, from a given primal (and dual) start.

use super::info::{SolveInfo, SolverStatus};
use super::kkt::{KktDiagonal, StageKkt, StructureError};
use super::problem::Nlp;
use super::settings::{Settings, SettingsError};
use std::time::Instant;

/// Bad input to the solver (as opposed to a solve that did not converge, which is a status).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolverError {
    #[error(transparent)]
    Settings(#[from] SettingsError),
    #[error(transparent)]
    Structure(#[from] StructureError),
    /// A variable's lower bound is not below its upper bound, or a bound is NaN.
    #[error("variable {index}: bounds [{lower}, {upper}] are empty")]
    EmptyBounds {
        index: usize,
        lower: f64,
        upper: f64,
    },
    /// A starting vector of the wrong length.
    #[error("starting {what} has length {got}, the problem needs {expected}")]
    StartLength {
        what: &'static str,
        got: usize,
        expected: usize,
    },
    /// The problem's size changed since the solver was built for it.
    #[error(
        "the problem has {got} variables and constraints, the solver was built for {expected}"
    )]
    ProblemSize { got: usize, expected: usize },
}

/// How the equality constraints enter a solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ConstraintMode {
    /// `c(x) = 0` exactly.
    Hard,
    /// The quadratic penalty `c4 Σ w_i c_i²` instead, in primal-dual form: the multipliers are kept
    /// as variables with `c(x) − D λ = 0`, `D = diag(1/(2 c4 w_i))`, so the Newton step is that of the
    /// penalty function with the Lagrangian Hessian at the current `λ`, and the KKT matrix stays well
    /// conditioned as `c4` grows (no `c4 JᵀJ` term). The line search is Armijo's on the barrier
    /// penalty function `f + c4 Σ w c² − μ Σ ln s`.
    Penalty { c4: f64 },
}

/// Observer of the iterations (logging, plotting): the solver itself never prints.
pub trait Observer {
    /// Called once per iteration with its summary.
    fn iteration(&mut self, _it: &IterationRecord) {}
}

/// The observer that ignores everything.
#[derive(Debug, Default, Clone, Copy)]
pub struct Silent;
impl Observer for Silent {}

/// One iteration's summary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterationRecord {
    pub iteration: usize,
    pub objective: f64,
    pub primal_infeasibility: f64,
    pub dual_infeasibility: f64,
    pub mu: f64,
    pub regularization: f64,
    pub step: f64,
}

/// Interior-point solver with its workspace.
#[derive(Debug)]
pub struct Ipm {
    n: usize,
    m: usize,
    /// The patterns as `u32` pairs (half the memory traffic of the per-iteration pattern loops).
    hess_pattern: Vec<(u32, u32)>,
    jac_pattern: Vec<(u32, u32)>,
    kkt: StageKkt,
    lower: Vec<f64>,
    upper: Vec<f64>,
    x: Vec<f64>,
    lambda: Vec<f64>,
    zl: Vec<f64>,
    zu: Vec<f64>,
    duals_given: bool,
    grad: Vec<f64>,
    c: Vec<f64>,
    jac: Vec<f64>,
    hess: Vec<f64>,
    sigma: Vec<f64>,
    rx: Vec<f64>,
    ry: Vec<f64>,
    dx: Vec<f64>,
    dl: Vec<f64>,
    ex: Vec<f64>,
    ey: Vec<f64>,
    kx: Vec<f64>,
    ky: Vec<f64>,
    dzl: Vec<f64>,
    dzu: Vec<f64>,
    xt: Vec<f64>,
    ct: Vec<f64>,
    dual_res: Vec<f64>,
    /// `Jᵀλ` at the current iterate (shared by the dual residual and the right-hand side).
    jtl: Vec<f64>,
    filter: Vec<(f64, f64)>,
    last_delta_w: f64,
    weights: Vec<f64>,
    dpen: Vec<f64>,
}

impl Ipm {
    /// Allocates a solver for problems with `nlp`'s size, patterns and stage layout.
    pub fn new<P: Nlp + ?Sized>(nlp: &P) -> Result<Self, SolverError> {
        let n = nlp.num_variables();
        let m = nlp.num_constraints();
        let hess_pattern = nlp.hessian_pattern();
        let jac_pattern = nlp.jacobian_pattern();
        let kkt = StageKkt::new(&nlp.stage_layout(), n, m, &hess_pattern, &jac_pattern)?;
        // StageKkt::new checked every index against n and m.
        let narrow =
            |what: &'static str, p: Vec<(usize, usize)>| -> Result<Vec<(u32, u32)>, SolverError> {
                p.into_iter()
                    .map(|(r, c)| match (u32::try_from(r), u32::try_from(c)) {
                        (Ok(r), Ok(c)) => Ok((r, c)),
                        _ => Err(SolverError::Structure(StructureError::OutOfRange {
                            what,
                            row: r,
                            col: c,
                        })),
                    })
                    .collect()
            };
        let hess_pattern = narrow("Hessian", hess_pattern)?;
        let jac_pattern = narrow("Jacobian", jac_pattern)?;
        let v = |k: usize| vec![0.0; k];
        Ok(Self {
            n,
            m,
            hess: v(hess_pattern.len()),
            jac: v(jac_pattern.len()),
            hess_pattern,
            jac_pattern,
            kkt,
            lower: v(n),
            upper: v(n),
            x: v(n),
            lambda: v(m),
            zl: v(n),
            zu: v(n),
            duals_given: false,
            grad: v(n),
            c: v(m),
            sigma: v(n),
            rx: v(n),
            ry: v(m),
            dx: v(n),
            dl: v(m),
            ex: v(n),
            ey: v(m),
            kx: v(n),
            ky: v(m),
            dzl: v(n),
            dzu: v(n),
            xt: v(n),
            ct: v(m),
            dual_res: v(n),
            jtl: v(n),
            filter: Vec::with_capacity(256),
            last_delta_w: 0.0,
            weights: v(m),
            dpen: v(m),
        })
    }

    /// Sets the primal start (the multipliers start at zero and `μ/s`).
    pub fn set_start(&mut self, x: &[f64]) -> Result<(), SolverError> {
        if x.len() != self.n {
            return Err(SolverError::StartLength {
                what: "primal point",
                got: x.len(),
                expected: self.n,
            });
        }
        self.x.copy_from_slice(x);
        self.lambda.fill(0.0);
        self.duals_given = false;
        Ok(())
    }

    /// Sets a primal-dual start: `x`, the constraint multipliers `λ` and the bound multipliers.
    pub fn set_primal_dual_start(
        &mut self,
        x: &[f64],
        lambda: &[f64],
        bound_duals: (&[f64], &[f64]),
    ) -> Result<(), SolverError> {
        self.set_start(x)?;
        let check = |what, got: usize, expected| {
            if got != expected {
                Err(SolverError::StartLength {
                    what,
                    got,
                    expected,
                })
            } else {
                Ok(())
            }
        };
        check("constraint multipliers", lambda.len(), self.m)?;
        check("lower-bound multipliers", bound_duals.0.len(), self.n)?;
        check("upper-bound multipliers", bound_duals.1.len(), self.n)?;
        self.lambda.copy_from_slice(lambda);
        self.zl.copy_from_slice(bound_duals.0);
        self.zu.copy_from_slice(bound_duals.1);
        self.duals_given = true;
        Ok(())
    }

    /// The current primal point (the solution after a solve).
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// The constraint multipliers.
    pub fn lambda(&self) -> &[f64] {
        &self.lambda
    }

    /// The bound multipliers `(z_L, z_U)`.
    pub fn bound_duals(&self) -> (&[f64], &[f64]) {
        (&self.zl, &self.zu)
    }

    fn has_l(&self, i: usize) -> bool {
        self.lower[i].is_finite()
    }
    fn has_u(&self, i: usize) -> bool {
        self.upper[i].is_finite()
    }

    /// Component `i` of the barrier gradient `∇φ_μ = ∇f − μ/(x − l) + μ/(u − x)` at the iterate.
    #[inline]
    fn barrier_gradient(&self, i: usize, mu: f64) -> f64 {
        let mut g = self.grad[i];
        if self.has_l(i) {
            g -= mu / (self.x[i] - self.lower[i]);
        }
        if self.has_u(i) {
            g += mu / (self.upper[i] - self.x[i]);
        }
        g
    }

    /// Barrier objective at `x`, given `f(x)`.
    fn barrier(&self, f: f64, x: &[f64], mu: f64) -> f64 {
        let mut b = 0.0;
        for i in 0..self.n {
            if self.has_l(i) {
                b += (x[i] - self.lower[i]).ln();
            }
            if self.has_u(i) {
                b += (self.upper[i] - x[i]).ln();
            }
        }
        f - mu * b
    }

    /// `out = K v` with the unfactored KKT matrix.
    fn kkt_product(&mut self, vx: &[f64], vy: &[f64], delta_w: f64, delta_c: f64) {
        let (kx, ky) = (&mut self.kx, &mut self.ky);
        for i in 0..self.n {
            kx[i] = (self.sigma[i] + delta_w) * vx[i];
        }
        for (&(r, c), &h) in self.hess_pattern.iter().zip(&self.hess) {
            let (r, c) = (r as usize, c as usize);
            kx[r] += h * vx[c];
            if r != c {
                kx[c] += h * vx[r];
            }
        }
        for i in 0..self.m {
            ky[i] = -(delta_c + self.dpen[i]) * vy[i];
        }
        for (&(r, c), &a) in self.jac_pattern.iter().zip(&self.jac) {
            let (r, c) = (r as usize, c as usize);
            kx[c] += a * vy[r];
            ky[r] += a * vx[c];
        }
    }

    /// Solves the nonlinear program from the current start.
    pub fn solve<P: Nlp + ?Sized>(
        &mut self,
        nlp: &mut P,
        settings: &Settings,
        observer: &mut dyn Observer,
    ) -> Result<SolveInfo, SolverError> {
        self.solve_with(nlp, settings, ConstraintMode::Hard, observer)
    }

    /// Solves with the constraints hard or as a quadratic penalty ([`ConstraintMode`]).
    pub fn solve_with<P: Nlp + ?Sized>(
        &mut self,
        nlp: &mut P,
        settings: &Settings,
        mode: ConstraintMode,
        observer: &mut dyn Observer,
    ) -> Result<SolveInfo, SolverError> {
        settings.validate()?;
        let (n, m) = (self.n, self.m);
        if nlp.num_variables() != n || nlp.num_constraints() != m {
            return Err(SolverError::ProblemSize {
                got: nlp.num_variables() + nlp.num_constraints(),
                expected: n + m,
            });
        }
        let start = Instant::now();
        nlp.bounds(&mut self.lower, &mut self.upper);
        for i in 0..n {
            let (l, u) = (self.lower[i], self.upper[i]);
            if l.is_nan() || u.is_nan() || l >= u {
                return Err(SolverError::EmptyBounds {
                    index: i,
                    lower: l,
                    upper: u,
                });
            }
        }
        let penalty = match mode {
            ConstraintMode::Hard => None,
            ConstraintMode::Penalty { c4 } => {
                if !(c4.is_finite() && c4 > 0.0) {
                    return Err(SolverError::Settings(SettingsError {
                        field: "c4",
                        value: c4,
                        reason: "the penalty weight must be positive and finite",
                    }));
                }
                Some(c4)
            }
        };
        nlp.constraint_weights(&mut self.weights);
        for i in 0..m {
            self.dpen[i] = match penalty {
                Some(c4) if self.weights[i] > 0.0 => 1.0 / (2.0 * c4 * self.weights[i]),
                _ => 0.0,
            };
        }
        let mut mu = settings.mu_init;
        let mu_floor = settings
            .mu_min
            .max(settings.tol.min(settings.complementarity_tol) / 10.0);
        // Push the start strictly inside the bounds.
        for i in 0..n {
            let (l, u) = (self.lower[i], self.upper[i]);
            let x = &mut self.x[i];
            if !x.is_finite() {
                *x = 0.0;
            }
            let width = u - l;
            if l.is_finite() {
                let p = (settings.bound_push * l.abs().max(1.0)).min(settings.bound_push * width);
                *x = x.max(l + p);
            }
            if u.is_finite() {
                let p = (settings.bound_push * u.abs().max(1.0)).min(settings.bound_push * width);
                *x = x.min(u - p);
            }
        }
        if !self.duals_given {
            for i in 0..n {
                self.zl[i] = if self.has_l(i) {
                    mu / (self.x[i] - self.lower[i])
                } else {
                    0.0
                };
                self.zu[i] = if self.has_u(i) {
                    mu / (self.upper[i] - self.x[i])
                } else {
                    0.0
                };
            }
        } else {
            for i in 0..n {
                self.zl[i] = if self.has_l(i) {
                    self.zl[i].max(1e-12 * mu)
                } else {
                    0.0
                };
                self.zu[i] = if self.has_u(i) {
                    self.zu[i].max(1e-12 * mu)
                } else {
                    0.0
                };
            }
        }
        self.duals_given = false;
        let mut f = nlp.objective(&self.x);
        nlp.constraints(&self.x, &mut self.c);
        nlp.gradient(&self.x, &mut self.grad);
        nlp.jacobian_values(&self.x, &mut self.jac);
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let mut info = SolveInfo {
            status: SolverStatus::NumericalFailure,
            iterations: 0,
            objective: f,
            primal_infeasibility: f64::NAN,
            dual_infeasibility: f64::NAN,
            mu,
            time: start.elapsed(),
        };
        if !f.is_finite() || !finite(&self.c) || !finite(&self.grad) || !finite(&self.jac) {
            return Ok(info);
        }
        let theta0: f64 = self.c.iter().map(|v| v.abs()).sum();
        let theta_max = 1e4 * theta0.max(1.0);
        let theta_min = 1e-4 * theta0.max(1.0);
        self.filter.clear();
        self.last_delta_w = 0.0;
        let mut stall = 0usize;
        let mut filter_reset_used = false;
        let (gamma_theta, gamma_phi, eta, s_theta, s_phi, delta_sw): (
            f64,
            f64,
            f64,
            f64,
            f64,
            f64,
        ) = (1e-5, 1e-5, 1e-4, 1.1, 2.3, 1.0);
        let n_bounds =
            (0..n).filter(|&i| self.has_l(i)).count() + (0..n).filter(|&i| self.has_u(i)).count();
        let s_max: f64 = 100.0;

        for iter in 0..=settings.max_iterations {
            // Dual residual ∇f + Jᵀλ − z_L + z_U.
            self.jtl.fill(0.0);
            for (&(r, c), &a) in self.jac_pattern.iter().zip(&self.jac) {
                self.jtl[c as usize] += a * self.lambda[r as usize];
            }
            for i in 0..n {
                self.dual_res[i] = self.grad[i] + self.jtl[i] - self.zl[i] + self.zu[i];
            }
            let dual_inf = self.dual_res.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            let primal_inf = (0..m).fold(0.0_f64, |a, i| {
                a.max((self.c[i] - self.dpen[i] * self.lambda[i]).abs())
            });
            let z_sum: f64 = self.zl.iter().chain(&self.zu).map(|v| v.abs()).sum();
            let l_sum: f64 = self.lambda.iter().map(|v| v.abs()).sum();
            let s_d = (s_max.max((l_sum + z_sum) / ((m + n_bounds).max(1) as f64))) / s_max;
            let s_c = (s_max.max(z_sum / (n_bounds.max(1) as f64))) / s_max;
            let compl = |mu: f64| {
                let mut e = 0.0_f64;
                for i in 0..n {
                    if self.lower[i].is_finite() {
                        e = e.max(((self.x[i] - self.lower[i]) * self.zl[i] - mu).abs());
                    }
                    if self.upper[i].is_finite() {
                        e = e.max(((self.upper[i] - self.x[i]) * self.zu[i] - mu).abs());
                    }
                }
                e
            };
            let compl0 = compl(0.0);
            let err0 = (dual_inf / s_d).max(primal_inf).max(compl0 / s_c);
            info = SolveInfo {
                status: SolverStatus::IterationLimit,
                iterations: iter,
                objective: f,
                primal_infeasibility: primal_inf,
                dual_infeasibility: dual_inf,
                mu,
                time: start.elapsed(),
            };
            if err0 <= settings.tol
                && primal_inf <= settings.constraint_tol
                && dual_inf <= settings.dual_tol
                && compl0 <= settings.complementarity_tol
            {
                info.status = SolverStatus::Converged;
                break;
            }
            if iter == settings.max_iterations {
                break;
            }
            if let Some(limit) = settings.time_limit {
                if start.elapsed() >= limit {
                    info.status = SolverStatus::TimeLimit;
                    break;
                }
            }
            // Barrier update.
            loop {
                let err_mu = (dual_inf / s_d).max(primal_inf).max(compl(mu) / s_c);
                if err_mu > 10.0 * mu || mu <= mu_floor {
                    break;
                }
                mu = mu_floor.max(
                    (settings.mu_linear_decrease * mu).min(mu.powf(settings.mu_superlinear_power)),
                );
                self.filter.clear();
                filter_reset_used = false;
            }
            let tau = (1.0 - mu).max(0.99);
            for i in 0..n {
                let mut s = 0.0;
                if self.has_l(i) {
                    s += self.zl[i] / (self.x[i] - self.lower[i]);
                }
                if self.has_u(i) {
                    s += self.zu[i] / (self.upper[i] - self.x[i]);
                }
                self.sigma[i] = s;
            }
            // The Lagrangian Hessian, only now that a step is needed (not at the converged point).
            nlp.hessian_values(&self.x, 1.0, &self.lambda, &mut self.hess);
            if !finite(&self.hess) {
                info.status = SolverStatus::NumericalFailure;
                break;
            }
            // Factorise with inertia correction.
            let mut delta_w = 0.0;
            let mut delta_c = 0.0;
            let mut failed = false;
            self.kkt.assemble(&self.hess, &self.jac);
            loop {
                let inertia = self.kkt.refactorize(KktDiagonal {
                    sigma: &self.sigma,
                    delta_w,
                    delta_c,
                    dual: &self.dpen,
                });
                if inertia.positive == n && inertia.negative == m && inertia.zero == 0 {
                    break;
                }
                if inertia.zero > 0 && m > 0 && delta_c == 0.0 {
                    delta_c = 1e-8 * mu.powf(0.25);
                    continue;
                }
                delta_w = if delta_w == 0.0 {
                    if self.last_delta_w == 0.0 {
                        settings.first_regularization
                    } else {
                        (self.last_delta_w / 3.0).max(1e-20)
                    }
                } else if self.last_delta_w == 0.0 {
                    delta_w * 100.0
                } else {
                    delta_w * 8.0
                };
                if delta_w > settings.max_regularization {
                    failed = true;
                    break;
                }
            }
            if failed {
                info.status = SolverStatus::NumericalFailure;
                break;
            }
            if delta_w > 0.0 {
                self.last_delta_w = delta_w;
            }
            // Right-hand side: −(∇φ_μ + Jᵀλ), −c.
            for i in 0..n {
                self.rx[i] = -self.barrier_gradient(i, mu) - self.jtl[i];
            }
            for i in 0..m {
                self.ry[i] = -(self.c[i] - self.dpen[i] * self.lambda[i]);
            }
            self.dx.copy_from_slice(&self.rx);
            self.dl.copy_from_slice(&self.ry);
            self.kkt.solve(&mut self.dx, &mut self.dl);
            for _ in 0..settings.refinement_steps {
                let (dx, dl) = (std::mem::take(&mut self.dx), std::mem::take(&mut self.dl));
                self.kkt_product(&dx, &dl, delta_w, delta_c);
                self.dx = dx;
                self.dl = dl;
                let mut res = 0.0_f64;
                let mut scale = 0.0_f64;
                for i in 0..n {
                    self.ex[i] = self.rx[i] - self.kx[i];
                    res = res.max(self.ex[i].abs());
                    scale = scale.max(self.rx[i].abs());
                }
                for i in 0..m {
                    self.ey[i] = self.ry[i] - self.ky[i];
                    res = res.max(self.ey[i].abs());
                    scale = scale.max(self.ry[i].abs());
                }
                if res <= settings.refinement_tol * scale.max(1.0) {
                    break;
                }
                self.kkt.solve(&mut self.ex, &mut self.ey);
                for i in 0..n {
                    self.dx[i] += self.ex[i];
                }
                for i in 0..m {
                    self.dl[i] += self.ey[i];
                }
            }
            if !finite(&self.dx) || !finite(&self.dl) {
                info.status = SolverStatus::NumericalFailure;
                break;
            }
            // Bound multiplier steps and fraction to the boundary.
            let mut alpha_max = 1.0_f64;
            let mut alpha_z = 1.0_f64;
            for i in 0..n {
                if self.has_l(i) {
                    let s = self.x[i] - self.lower[i];
                    self.dzl[i] = mu / s - self.zl[i] - self.zl[i] / s * self.dx[i];
                    if self.dx[i] < 0.0 {
                        alpha_max = alpha_max.min(-tau * s / self.dx[i]);
                    }
                    if self.dzl[i] < 0.0 {
                        alpha_z = alpha_z.min(-tau * self.zl[i] / self.dzl[i]);
                    }
                } else {
                    self.dzl[i] = 0.0;
                }
                if self.has_u(i) {
                    let s = self.upper[i] - self.x[i];
                    self.dzu[i] = mu / s - self.zu[i] + self.zu[i] / s * self.dx[i];
                    if self.dx[i] > 0.0 {
                        alpha_max = alpha_max.min(tau * s / self.dx[i]);
                    }
                    if self.dzu[i] < 0.0 {
                        alpha_z = alpha_z.min(-tau * self.zu[i] / self.dzu[i]);
                    }
                } else {
                    self.dzu[i] = 0.0;
                }
            }
            // Filter line search.
            let pen_of = |c: &[f64], w: &[f64]| -> f64 {
                match penalty {
                    Some(c4) => c4 * c.iter().zip(w).map(|(c, w)| w * c * c).sum::<f64>(),
                    None => 0.0,
                }
            };
            let theta: f64 = if penalty.is_some() {
                0.0
            } else {
                self.c.iter().map(|v| v.abs()).sum()
            };
            let phi = self.barrier(f, &self.x, mu) + pen_of(&self.c, &self.weights);
            let mut gphi_dx = 0.0;
            for i in 0..n {
                gphi_dx += self.barrier_gradient(i, mu) * self.dx[i];
            }
            if let Some(c4) = penalty {
                // + 2 c4 (Jᵀ W c)·dx
                for (&(r, col), &a) in self.jac_pattern.iter().zip(&self.jac) {
                    let (r, col) = (r as usize, col as usize);
                    gphi_dx += 2.0 * c4 * self.weights[r] * self.c[r] * a * self.dx[col];
                }
            }
            let tiny_step = (0..n).all(|i| self.dx[i].abs() <= 1e-15 * (1.0 + self.x[i].abs()));
            let alpha_min = if gphi_dx < 0.0 {
                let a = (-gamma_phi * theta / gphi_dx)
                    .min(delta_sw * theta.powf(s_theta) / (-gphi_dx).powf(s_phi));
                (0.05 * gamma_theta.min(a)).max(1e-14)
            } else {
                0.05 * gamma_theta
            };
            let mut alpha = alpha_max;
            let mut f_t;
            let accepted = loop {
                for i in 0..n {
                    self.xt[i] = self.x[i] + alpha * self.dx[i];
                }
                f_t = nlp.objective(&self.xt);
                nlp.constraints(&self.xt, &mut self.ct);
                if tiny_step {
                    break true;
                }
                if f_t.is_finite() && finite(&self.ct) {
                    let theta_t: f64 = if penalty.is_some() {
                        0.0
                    } else {
                        self.ct.iter().map(|v| v.abs()).sum()
                    };
                    let phi_t = self.barrier(f_t, &self.xt, mu) + pen_of(&self.ct, &self.weights);
                    let in_filter = self
                        .filter
                        .iter()
                        .any(|&(th, ph)| theta_t >= th && phi_t >= ph);
                    if phi_t.is_finite() && theta_t <= theta_max && !in_filter {
                        let switching = gphi_dx < 0.0
                            && alpha * (-gphi_dx).powf(s_phi) > delta_sw * theta.powf(s_theta);
                        if theta <= theta_min && switching {
                            if phi_t <= phi + eta * alpha * gphi_dx {
                                break true;
                            }
                        } else if (theta > 0.0 && theta_t <= (1.0 - gamma_theta) * theta)
                            || phi_t <= phi - gamma_phi * theta
                        {
                            self.filter
                                .push(((1.0 - gamma_theta) * theta, phi - gamma_phi * theta));
                            break true;
                        }
                    }
                }
                alpha *= 0.5;
                if alpha < alpha_min {
                    break false;
                }
            };
            if !accepted {
                if !filter_reset_used && !self.filter.is_empty() {
                    self.filter.clear();
                    filter_reset_used = true;
                    observer.iteration(&IterationRecord {
                        iteration: iter,
                        objective: f,
                        primal_infeasibility: primal_inf,
                        dual_infeasibility: dual_inf,
                        mu,
                        regularization: delta_w,
                        step: 0.0,
                    });
                    continue;
                }
                info.status = SolverStatus::Stalled;
                break;
            }
            if tiny_step {
                stall += 1;
                if stall >= settings.stall_iterations && mu <= mu_floor {
                    info.status = SolverStatus::Stalled;
                    break;
                }
            } else {
                stall = 0;
            }
            // Accept.
            std::mem::swap(&mut self.x, &mut self.xt);
            std::mem::swap(&mut self.c, &mut self.ct);
            f = f_t;
            for i in 0..m {
                self.lambda[i] += alpha * self.dl[i];
            }
            let kappa_sigma = 1e10;
            for i in 0..n {
                if self.has_l(i) {
                    let s = self.x[i] - self.lower[i];
                    let z = self.zl[i] + alpha_z * self.dzl[i];
                    self.zl[i] = z.clamp(mu / (kappa_sigma * s), kappa_sigma * mu / s);
                }
                if self.has_u(i) {
                    let s = self.upper[i] - self.x[i];
                    let z = self.zu[i] + alpha_z * self.dzu[i];
                    self.zu[i] = z.clamp(mu / (kappa_sigma * s), kappa_sigma * mu / s);
                }
            }
            nlp.gradient(&self.x, &mut self.grad);
            nlp.jacobian_values(&self.x, &mut self.jac);
            observer.iteration(&IterationRecord {
                iteration: iter,
                objective: f,
                primal_infeasibility: primal_inf,
                dual_infeasibility: dual_inf,
                mu,
                regularization: delta_w,
                step: alpha,
            });
            if !finite(&self.grad) || !finite(&self.jac) {
                info.status = SolverStatus::NumericalFailure;
                break;
            }
        }
        if let Some(c4) = penalty {
            info.objective = f + c4
                * self
                    .c
                    .iter()
                    .zip(&self.weights)
                    .map(|(c, w)| w * c * c)
                    .sum::<f64>();
        }
        info.time = start.elapsed();
        Ok(info)
    }
}
