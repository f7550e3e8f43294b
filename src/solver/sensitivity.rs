//! Parametric sensitivity of an interior-point solution: the advanced-step feedback.
//!
//! For a problem `min f(x; p) s.t. c(x; p) = 0, l ≤ x ≤ u` whose parameter `p` (e.g. a measured
//! initial state) changes by `Δp` after it was solved, the solution `(x, λ, z_L, z_U)` of the
//! barrier problem moves, to first order, along the solution of the *same* KKT system the
//! interior-point method factorises (Fiacco's sensitivity theorem; Zavala & Biegler's advanced-step
//! NMPC, 2009). Differentiating the barrier KKT conditions
//!
//! ```text
//! ∇f + Jᵀλ − z_L + z_U = 0,     c = 0,     (x − l) z_L = μ,     (u − x) z_U = μ
//! ```
//!
//! with respect to `p` and eliminating the bound multipliers (`dz_L = −Σ_L dx`, `dz_U = Σ_U dx`,
//! `Σ_L = Z_L/(x − l)`, `Σ_U = Z_U/(u − x)`) gives
//!
//! ```text
//! [W + Σ + δw I   Jᵀ] [dx]   [r_x]      r_x = −∇_p(∇_x L) Δp   (L = f + λᵀc)
//! [J              0 ] [dλ] = [r_c],     r_c = −∂c/∂p Δp
//! ```
//!
//! the Newton matrix of the last iteration, evaluated at the solution. The caller, who knows how
//! `p` enters, supplies the right-hand side ([`ParameterStep`]); the solver knows no parameter.
//!
//! **Two forms.** A preparation after a solve ([`Ipm::prepare_feedback`]) takes the solve's
//! iterate as the solution and its feedback is the *tangential predictor* above: the caller's
//! right-hand side only, and `dz_L = −Σ_L dx`, `dz_U = Σ_U dx`. Whatever residual the iterate still
//! has (a solve capped at a few iterations) is left to the next solve, whose line search globalises
//! its steps; an unglobalised Newton step from such an iterate can leave the region where the
//! linearisation holds, and a controller that keeps the corrected point as its next start then
//! drifts (measured: a real-time iteration with 3 capped iterations per sample on a 50 Hz
//! figure-eight needed 25 cold restarts with the Newton form and none with this one, at
//! `rti_iterations = 5`).
//!
//! A preparation at a given point ([`Ipm::prepare_feedback_at`]) takes the *Newton form*: the step
//! solved is the full Newton step of the barrier problem at the prepared `μ` for the new parameter,
//! the prepared point's own residual added to the caller's,
//!
//! ```text
//! rhs_x = −(∇φ_μ + Jᵀλ) + r_x,    rhs_c = −c + r_c,    dz_L = μ/s_L − z_L − Σ_L dx,   dz_U = μ/s_U − z_U + Σ_U dx
//! ```
//!
//! (`∇φ_μ` the barrier gradient). At a solution of the barrier problem the residual vanishes (to
//! the solve's tolerance) and this is the sensitivity step above; from any other interior point
//! ([`Ipm::prepare_feedback_at`], e.g. a shifted plan) it is one Newton iteration towards the
//! solution for the new parameter, which is what a real-time iteration does once per sample
//! (Diehl's RTI; the error squares from one such step to the next, `tests/sensitivity.rs`).
//!
//! * Preparation ([`Ipm::prepare_feedback`]), after a solve and before the parameter is known:
//!   the derivatives, the Lagrangian Hessian and `Σ` at the solution, and the factorisation, with the
//!   inertia correction of [`super::step`] (a converged point with second-order sufficiency needs
//!   `δw = 0`). The solve's last factorisation belongs to the iterate *before* the final step, so it
//!   is recomputed here.
//! * Feedback ([`Ipm::feedback`]), once `Δp` is known: ONE back-substitution on that factorisation
//!   (no refinement, no refactorisation, no allocation), then `dz_L = −Σ_L dx`, `dz_U = Σ_U dx`,
//!   then the fraction-to-the-boundary safeguard, per component with `τ = τ_min`: a bound slack
//!   `s_i` shrinks at most to `(1 − τ) s_i` and a bound multiplier `z_i` at most to `(1 − τ) z_i`;
//!   the constraint multipliers take the full step. The corrected point is kept beside the prepared
//!   solution (which is unchanged, so one preparation serves any number of feedbacks).
//!
//! The barrier parameter does not move in the feedback: the step linearises the complementarity
//! products `s_i z_i` of the prepared solution, i.e. the central path at the prepared solve's final
//! μ. Bounds stay strictly satisfied. An active bound stays active to first order (its `Σ_i` is
//! large, so `dx_i` is small), and an inactive one cannot become active within one feedback: a
//! change of the active set is the next converged solve's business. The safeguard clips per
//! component rather than shortening the whole step: at a converged point the active bounds' slacks
//! are `O(μ)`, and the tiny `dx_i` that the linearisation gives them would otherwise cut the step
//! of every other variable; `τ` is `τ_min` and not the solve's `1 − μ`, which at the final μ lets a
//! slack shrink to rounding. A clipped component's own constraint rows hold to `O(|dx_i|)` only,
//! which is `O(μ |Δp|)` at an active bound; [`FeedbackInfo`] counts the clipped components.

use super::barrier;
use super::ipm::{Ipm, SolverError};
use super::problem::Nlp;
use super::settings::Settings;
use super::step::InertiaCorrection;
use super::workspace::{finite, Workspace};

/// The right-hand side of a parametric sensitivity step: `r_x = −∇_p(∇_x L) Δp` (length `n`) and
/// `r_c = −∂c/∂p Δp` (length `m`), in the problem's own (scaled) variables and rows.
#[derive(Debug, Clone, Copy)]
pub struct ParameterStep<'a> {
    /// `r_x`, the change of the Lagrangian gradient, negated.
    pub primal: &'a [f64],
    /// `r_c`, the change of the constraint values, negated.
    pub constraints: &'a [f64],
}

/// The outcome of [`Ipm::prepare_feedback`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Preparation {
    /// The KKT matrix at the solution is factorised with inertia `(n, m, 0)`.
    Ready {
        /// The primal regularisation the inertia correction needed (0 at a strict local minimum).
        delta_w: f64,
        /// The barrier parameter of the prepared solution (that of the last solve).
        mu: f64,
    },
    /// Non-finite derivatives at the point, or no regularisation gave the right inertia: no
    /// feedback is possible from this point.
    Failed,
}

/// What one feedback step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedbackInfo {
    /// Primal components the fraction to the boundary clipped.
    pub clipped: usize,
    /// Bound multipliers the fraction to the boundary clipped.
    pub clipped_duals: usize,
    /// `‖dx‖∞` of the sensitivity step before clipping.
    pub step_norm: f64,
}

/// The point a feedback produced: the corrected primal-dual point.
#[derive(Debug, Clone, Copy)]
pub struct FeedbackPoint<'a> {
    /// The corrected primal point.
    pub x: &'a [f64],
    /// The corrected constraint multipliers.
    pub lambda: &'a [f64],
    /// The corrected bound multipliers `(z_L, z_U)`.
    pub bound_duals: (&'a [f64], &'a [f64]),
}

/// Which step a feedback takes (module docs, "Two forms").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Form {
    /// The sensitivity step for the parameter change only.
    Tangent,
    /// The Newton step of the barrier problem, the point's own residual included.
    Newton,
}

/// The prepared factorisation's data that the feedback needs.
#[derive(Debug, Clone, Copy)]
pub(super) struct Prepared {
    /// The step the feedback takes.
    form: Form,
    /// Fraction-to-the-boundary parameter `τ` of the feedback.
    tau: f64,
    /// The barrier parameter of the step.
    mu: f64,
}

impl Ipm {
    /// Prepares the feedback at the current point, taken as the solution of the last solve
    /// (converged, or the iterate a capped solve ended at): evaluates `∇f, J, ∇²L, Σ` there and
    /// factorises the KKT matrix at the last solve's barrier parameter; the feedback is the
    /// tangential predictor (module docs, "Two forms"). Any later solve or start discards the
    /// preparation.
    pub fn prepare_feedback<P: Nlp + ?Sized>(
        &mut self,
        nlp: &mut P,
        settings: &Settings,
    ) -> Result<Preparation, SolverError> {
        self.prepare(nlp, settings, self.last_mu, Form::Tangent)
    }

    /// The barrier parameter at the end of the last solve.
    pub fn last_barrier_parameter(&self) -> f64 {
        self.last_mu
    }

    /// [`Ipm::prepare_feedback`] at the barrier parameter `mu`, from the current point, which need
    /// not be a solution: any primal-dual point strictly inside its bounds with positive bound
    /// multipliers (a start set by [`Ipm::set_primal_dual_start`], e.g. a shifted plan). The
    /// feedback is then the Newton step of the barrier problem at `mu` for the new parameter (a
    /// real-time iteration; module docs).
    pub fn prepare_feedback_at<P: Nlp + ?Sized>(
        &mut self,
        nlp: &mut P,
        settings: &Settings,
        mu: f64,
    ) -> Result<Preparation, SolverError> {
        self.prepare(nlp, settings, mu, Form::Newton)
    }

    /// The derivatives and the factorisation at the current point for a feedback of `form`.
    fn prepare<P: Nlp + ?Sized>(
        &mut self,
        nlp: &mut P,
        settings: &Settings,
        mu: f64,
        form: Form,
    ) -> Result<Preparation, SolverError> {
        settings.validate()?;
        self.prepared = None;
        let ws = &mut self.ws;
        super::ipm::load(ws, nlp, super::ipm::ConstraintMode::Hard)?;
        if !(mu.is_finite() && mu > 0.0 && strictly_interior(ws)) {
            return Ok(Preparation::Failed);
        }
        ws.evaluate_derivatives(nlp);
        nlp.constraints(&ws.x, &mut ws.c);
        barrier::diagonal(ws);
        nlp.hessian_values(&ws.x, 1.0, &ws.lambda, &mut ws.hess);
        if !ws.derivatives_finite() || !finite(&ws.hess) || !finite(&ws.sigma) || !finite(&ws.c) {
            return Ok(Preparation::Failed);
        }
        if form == Form::Newton {
            residual(ws, mu);
        }
        let Ok(reg) = InertiaCorrection::default().factorize(ws, mu, settings) else {
            return Ok(Preparation::Failed);
        };
        let tau = settings.tau_min;
        ws.fb_x.copy_from_slice(&ws.x);
        ws.fb_lambda.copy_from_slice(&ws.lambda);
        ws.fb_zl.copy_from_slice(&ws.zl);
        ws.fb_zu.copy_from_slice(&ws.zu);
        self.prepared = Some(Prepared { form, tau, mu });
        Ok(Preparation::Ready {
            delta_w: reg.delta_w,
            mu,
        })
    }

    /// The feedback for a parameter change: one back-substitution with `rhs` on the prepared
    /// factorisation, the bound multipliers' step, the fraction to the boundary (module docs). The
    /// corrected point is [`Ipm::feedback_point`]. Does not allocate.
    pub fn feedback(&mut self, rhs: ParameterStep<'_>) -> Result<FeedbackInfo, SolverError> {
        let prepared = self.prepared.ok_or(SolverError::NotPrepared)?;
        let ws = &mut self.ws;
        for (what, got, expected) in [
            ("primal right-hand side", rhs.primal.len(), ws.n),
            ("constraint right-hand side", rhs.constraints.len(), ws.m),
        ] {
            if got != expected {
                return Err(SolverError::InputLength {
                    what,
                    got,
                    expected,
                });
            }
        }
        if !finite(rhs.primal) || !finite(rhs.constraints) {
            return Err(SolverError::NonFinite {
                what: "sensitivity right-hand side",
            });
        }
        ws.dx.copy_from_slice(rhs.primal);
        ws.dl.copy_from_slice(rhs.constraints);
        if prepared.form == Form::Newton {
            // The prepared point's own residual (module docs).
            for (d, r) in ws.dx.iter_mut().zip(&ws.rx) {
                *d += r;
            }
            for (d, r) in ws.dl.iter_mut().zip(&ws.ry) {
                *d += r;
            }
        }
        ws.kkt.solve(&mut ws.dx, &mut ws.dl);
        let step_norm = ws.dx.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let (clipped, clipped_duals) = apply(ws, &prepared);
        Ok(FeedbackInfo {
            clipped,
            clipped_duals,
            step_norm,
        })
    }

    /// The point of the last [`Ipm::feedback`] (the prepared solution before any feedback).
    pub fn feedback_point(&self) -> FeedbackPoint<'_> {
        let ws = &self.ws;
        FeedbackPoint {
            x: &ws.fb_x,
            lambda: &ws.fb_lambda,
            bound_duals: (&ws.fb_zl, &ws.fb_zu),
        }
    }
}

/// Whether every bounded component of the point lies strictly inside its bounds with a positive
/// multiplier.
fn strictly_interior(ws: &Workspace) -> bool {
    (0..ws.n).all(|i| {
        (!ws.has_l(i) || (ws.x[i] > ws.lower[i] && ws.zl[i] > 0.0))
            && (!ws.has_u(i) || (ws.x[i] < ws.upper[i] && ws.zu[i] > 0.0))
    })
}

/// The Newton right-hand side of the barrier problem at `mu` at the point in `ws` (Newton form
/// only), kept in `ws.rx`, `ws.ry` for the feedbacks (no solve overwrites them while the
/// preparation lasts): `r_x = −(∇φ_μ + Jᵀλ)`, `r_c = −c`.
fn residual(ws: &mut Workspace, mu: f64) {
    ws.jtl.fill(0.0);
    for (&(r, c), &a) in ws.jac_pattern.iter().zip(&ws.jac) {
        ws.jtl[c as usize] += a * ws.lambda[r as usize];
    }
    for i in 0..ws.n {
        ws.rx[i] = -barrier::gradient(ws, i, mu) - ws.jtl[i];
    }
    for i in 0..ws.m {
        ws.ry[i] = -ws.c[i];
    }
}

/// The corrected point into the feedback vectors: `x + dx` with each bound slack kept at least
/// `(1 − τ)` of itself, `λ + dλ`, and `z + dz` (`dz_L = r_L − Σ_L dx`, `dz_U = r_U + Σ_U dx`, from
/// the clipped `dx`, with the complementarity residuals `r = μ/s − z` in the Newton form and 0 in
/// the tangent form) likewise kept at least `(1 − τ) z`; the numbers of clipped primal and dual
/// components.
fn apply(ws: &mut Workspace, prepared: &Prepared) -> (usize, usize) {
    let (tau, mu) = (prepared.tau, prepared.mu);
    let residual = |s: f64, z: f64| match prepared.form {
        Form::Tangent => 0.0,
        Form::Newton => mu / s - z,
    };
    let keep = 1.0 - tau;
    let (mut clipped, mut clipped_duals) = (0, 0);
    let mut clip_dual = |z: f64, dz: f64| {
        if dz < -tau * z {
            clipped_duals += 1;
            keep * z
        } else {
            z + dz
        }
    };
    for i in 0..ws.n {
        let x = ws.x[i];
        let mut t = x + ws.dx[i];
        if ws.has_l(i) {
            let floor = ws.lower[i] + keep * (x - ws.lower[i]);
            if t < floor {
                t = floor;
                clipped += 1;
            }
        }
        if ws.has_u(i) {
            let ceiling = ws.upper[i] - keep * (ws.upper[i] - x);
            if t > ceiling {
                t = ceiling;
                clipped += 1;
            }
        }
        let dx = t - x;
        ws.fb_x[i] = t;
        ws.fb_zl[i] = match ws.has_l(i) {
            true => {
                let (s, z) = (x - ws.lower[i], ws.zl[i]);
                clip_dual(z, residual(s, z) - z / s * dx)
            }
            false => 0.0,
        };
        ws.fb_zu[i] = match ws.has_u(i) {
            true => {
                let (s, z) = (ws.upper[i] - x, ws.zu[i]);
                clip_dual(z, residual(s, z) + z / s * dx)
            }
            false => 0.0,
        };
    }
    for i in 0..ws.m {
        ws.fb_lambda[i] = ws.lambda[i] + ws.dl[i];
    }
    (clipped, clipped_duals)
}
