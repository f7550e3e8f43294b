//! A primal-dual interior-point method with a filter line search (after Wächter & Biegler's IPOPT).
//!
//! For `min f(x) s.t. c(x) = 0, l ≤ x ≤ u` it follows the barrier problems
//! `min φ_μ(x) = f(x) − μ Σ ln(x − l) − μ Σ ln(u − x) s.t. c(x) = 0` for a decreasing μ. A solve
//! ([`Ipm::solve_with`]) is:
//!
//! 0. Start ([`super::barrier`]): load the bounds (and the penalty diagonal `D` of a penalty solve),
//!    push `x` strictly inside the bounds, set the bound multipliers, evaluate `f, c, ∇f, J`.
//!
//! Then, at each iteration:
//!
//! 1. Residuals ([`super::residuals`]): the dual, primal and complementarity residuals and the scaled
//!    optimality error `E_0`.
//! 2. Termination ([`super::termination`]): converged, or a limit reached.
//! 3. Barrier update ([`super::barrier`]): decrease μ while the barrier problem's error `E_μ` is at
//!    most `κ_ε μ`, `μ ← max(μ_floor, min(κ μ, μ^θ))`; reset the filter when μ changed.
//! 4. Step computation with inertia correction ([`super::step`]): the Newton step on the
//!    primal-dual equations, with `Σ = Z_L/(x − l) + Z_U/(u − x)`,
//!    `[W + Σ + δw I, Jᵀ; J, −δc I − D] [dx; dλ] = −[∇φ_μ + Jᵀλ; c − Dλ]`, then
//!    `dz_L = μ/(x − l) − z_L − Σ_L dx`, `dz_U = μ/(u − x) − z_U + Σ_U dx`. The KKT matrix must have
//!    inertia `(n, m, 0)`; otherwise `δw` is raised (inertia correction), and `δc` is raised when it
//!    is singular. The factorisation exploits the stage structure ([`super::kkt`]); iterative
//!    refinement follows each solve. The fraction-to-the-boundary rule, `τ = max(τ_min, 1 − μ)`,
//!    gives the largest primal and dual step sizes.
//! 5. Line search and filter ([`super::linesearch`]): backtracking on `(θ = ‖c‖₁, φ_μ)` with the
//!    switching condition and Armijo's rule. There is no restoration phase: when no step is
//!    acceptable the filter is reset once, and then the solve ends [`SolverStatus::Stalled`].
//! 6. Take the step ([`super::step`]): `x, λ` by `α`, the bound multipliers by `α_z` (kept near
//!    `μ/s`); evaluate `∇f, J` at the new point; report the iteration to the [`Observer`].
//!
//! Every constant is a field of [`Settings`]. The memory ([`super::workspace`]) is allocated in
//! [`Ipm::new`] and reused by any number of solves of problems with the same patterns, from a given
//! primal (and dual) start; nothing in an iteration allocates.

use super::barrier::{self, Barrier};
use super::deadline::Deadline;
use super::info::{SolveInfo, SolverStatus};
use super::kkt::StructureError;
use super::linesearch::{self, Filter, Outcome, Start};
use super::problem::Nlp;
use super::residuals::{Residuals, Scaling};
use super::sensitivity::Prepared;
use super::settings::{Settings, SettingsError};
use super::step::{self, InertiaCorrection, Regularization, StepSizes};
use super::termination::{self, Stall};
use super::workspace::{finite, Workspace};
use std::time::Instant;

/// Bad input to the solver (as opposed to a solve that did not converge, which is a status).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolverError {
    /// An impossible setting.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// Patterns that do not fit the stage layout.
    #[error(transparent)]
    Structure(#[from] StructureError),
    /// A variable's lower bound is not below its upper bound, or a bound is NaN.
    #[error("variable {index}: bounds [{lower}, {upper}] are empty")]
    EmptyBounds {
        /// The variable.
        index: usize,
        /// Its lower bound.
        lower: f64,
        /// Its upper bound.
        upper: f64,
    },
    /// A starting vector of the wrong length.
    #[error("starting {what} has length {got}, the problem needs {expected}")]
    StartLength {
        /// Which vector.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length the problem needs.
        expected: usize,
    },
    /// A vector of the wrong length given to [`Ipm::feedback`].
    #[error("{what} has length {got}, the problem needs {expected}")]
    InputLength {
        /// Which vector.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length the problem needs.
        expected: usize,
    },
    /// A NaN or infinite entry in an input vector.
    #[error("{what} has a non-finite entry")]
    NonFinite {
        /// Which vector.
        what: &'static str,
    },
    /// [`Ipm::feedback`] without a successful [`Ipm::prepare_feedback`] since the last solve.
    #[error("no prepared factorisation: call prepare_feedback after the solve")]
    NotPrepared,
    /// The problem's size changed since the solver was built for it.
    #[error(
        "the problem has {got} variables and constraints, the solver was built for {expected}"
    )]
    ProblemSize {
        /// Variables plus constraints of the problem.
        got: usize,
        /// Variables plus constraints the solver was built for.
        expected: usize,
    },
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
    Penalty {
        /// The penalty weight, positive and finite.
        c4: f64,
    },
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
    /// The iteration's number (from 0 in each solve).
    pub iteration: usize,
    /// `f` after the step (the penalty term not included).
    pub objective: f64,
    /// `‖c − Dλ‖∞` before the step (as [`SolveInfo::primal_infeasibility`]).
    pub primal_infeasibility: f64,
    /// `‖∇f + Jᵀλ − z_L + z_U‖∞` before the step.
    pub dual_infeasibility: f64,
    /// The barrier parameter of the step.
    pub mu: f64,
    /// The primal regularisation `δw` of the step's KKT matrix.
    pub regularization: f64,
    /// The primal step size; 0 for an iteration whose line search failed and reset the filter.
    pub step: f64,
}

/// Interior-point solver: its workspace ([`super::workspace`]) and the start of the next solve.
#[derive(Debug)]
pub struct Ipm {
    pub(super) ws: Workspace,
    /// Whether the bound multipliers of the next start were given (else they start at `μ/s`).
    duals_given: bool,
    /// The barrier parameter at the end of the last solve (the feedback's μ).
    pub(super) last_mu: f64,
    /// The feedback's factorisation, while it belongs to the current point ([`super::sensitivity`]).
    pub(super) prepared: Option<Prepared>,
    /// The deadline every solve observes until it is cleared ([`super::deadline`]).
    deadline: Option<Deadline>,
}

impl Ipm {
    /// Allocates a solver for problems with `nlp`'s size, patterns and stage layout.
    pub fn new<P: Nlp + ?Sized>(nlp: &P) -> Result<Self, SolverError> {
        Ok(Self {
            ws: Workspace::new(nlp)?,
            duals_given: false,
            last_mu: Settings::default().mu_init,
            prepared: None,
            deadline: None,
        })
    }

    /// Sets the primal start (the multipliers start at zero and `μ/s`).
    pub fn set_start(&mut self, x: &[f64]) -> Result<(), SolverError> {
        if x.len() != self.ws.n {
            return Err(SolverError::StartLength {
                what: "primal point",
                got: x.len(),
                expected: self.ws.n,
            });
        }
        self.ws.x.copy_from_slice(x);
        self.ws.lambda.fill(0.0);
        self.duals_given = false;
        self.prepared = None;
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
        let ws = &mut self.ws;
        check("constraint multipliers", lambda.len(), ws.m)?;
        check("lower-bound multipliers", bound_duals.0.len(), ws.n)?;
        check("upper-bound multipliers", bound_duals.1.len(), ws.n)?;
        ws.lambda.copy_from_slice(lambda);
        ws.zl.copy_from_slice(bound_duals.0);
        ws.zu.copy_from_slice(bound_duals.1);
        self.duals_given = true;
        Ok(())
    }

    /// The current primal point (the solution after a solve).
    pub fn x(&self) -> &[f64] {
        &self.ws.x
    }

    /// The constraint multipliers.
    pub fn lambda(&self) -> &[f64] {
        &self.ws.lambda
    }

    /// The bound multipliers `(z_L, z_U)`.
    pub fn bound_duals(&self) -> (&[f64], &[f64]) {
        (&self.ws.zl, &self.ws.zu)
    }

    /// Sets (or clears) the deadline of every later solve ([`super::deadline`]): a solve ends
    /// `time_limit` before an iteration predicted to end after it.
    pub fn set_deadline(&mut self, deadline: Option<Deadline>) {
        self.deadline = deadline;
    }

    /// The deadline, with the iterations observed under it so far.
    pub fn deadline(&self) -> Option<&Deadline> {
        self.deadline.as_ref()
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

    /// Solves with the constraints hard or as a quadratic penalty ([`ConstraintMode`]): the phases of
    /// the module documentation.
    pub fn solve_with<P: Nlp + ?Sized>(
        &mut self,
        nlp: &mut P,
        settings: &Settings,
        mode: ConstraintMode,
        observer: &mut dyn Observer,
    ) -> Result<SolveInfo, SolverError> {
        settings.validate()?;
        self.prepared = None;
        let penalty = load(&mut self.ws, nlp, mode)?; // 0. start
        let start = Instant::now();
        let mut barrier = Barrier::new(settings);
        barrier::interior_start(&mut self.ws, settings, self.duals_given, barrier.mu);
        self.duals_given = false;
        let ws = &mut self.ws;
        let mut f = nlp.objective(&ws.x);
        nlp.constraints(&ws.x, &mut ws.c);
        ws.evaluate_derivatives(nlp);
        let mut info = SolveInfo {
            status: SolverStatus::NumericalFailure,
            iterations: 0,
            objective: f,
            primal_infeasibility: f64::NAN,
            dual_infeasibility: f64::NAN,
            mu: barrier.mu,
            time: start.elapsed(),
        };
        if !f.is_finite() || !finite(&ws.c) || !ws.derivatives_finite() {
            return Ok(info);
        }
        let theta0: f64 = ws.c.iter().map(|v| v.abs()).sum();
        ws.filter.start(theta0, settings);
        let scaling = Scaling::new(ws, settings);
        let mut inertia = InertiaCorrection::default();
        let mut stall = Stall::default();
        let mut iteration_start = start;
        for iter in 0..=settings.max_iterations {
            if let Some(d) = self.deadline.as_mut() {
                let now = Instant::now();
                if iter > 0 {
                    d.observe(now - iteration_start);
                }
                iteration_start = now;
            }
            let res = Residuals::evaluate(ws, &scaling); // 1. residuals
            info = progress(iter, f, &res, barrier.mu, start);
            let deadline = self.deadline.as_ref();
            if let Some(status) = termination::check(&res, iter, start, settings, deadline) {
                info.status = status; // 2. termination
                break;
            }
            // 3. barrier update (a new μ resets the filter)
            if barrier.update(&res, ws, settings) {
                ws.filter.reset();
            }
            let mu = barrier.mu;
            let record = |objective, regularization, step| IterationRecord {
                iteration: iter,
                objective,
                primal_infeasibility: res.primal_inf,
                dual_infeasibility: res.dual_inf,
                mu,
                regularization,
                step,
            };
            // 4. Newton step, 5. line search, 6. taking the step.
            let (reg, sizes) = match newton_step(ws, nlp, &barrier, &mut inertia, settings) {
                Ok(step) => step,
                Err(status) => {
                    info.status = status;
                    break;
                }
            };
            let from = Start {
                objective: f,
                mu,
                penalty,
                alpha_max: sizes.primal,
            };
            let outcome = linesearch::search(ws, nlp, &from, settings);
            let (alpha, objective) =
                match verdict(outcome, &mut ws.filter, &mut stall, &barrier, settings) {
                    Verdict::Step { alpha, objective } => (alpha, objective),
                    Verdict::Retry => {
                        observer.iteration(&record(f, reg.delta_w, 0.0));
                        continue;
                    }
                    Verdict::End(status) => {
                        info.status = status;
                        break;
                    }
                };
            step::take(ws, alpha, sizes.dual, mu, settings);
            f = objective;
            ws.evaluate_derivatives(nlp);
            observer.iteration(&record(f, reg.delta_w, alpha));
            if !ws.derivatives_finite() {
                info.status = SolverStatus::NumericalFailure;
                break;
            }
        }
        if penalty.is_some() {
            info.objective = f + linesearch::penalty_value(&ws.c, &ws.weights, penalty);
        }
        self.last_mu = barrier.mu;
        info.time = start.elapsed();
        if let Some(d) = self.deadline.as_mut() {
            d.solve_returned(Instant::now());
        }
        Ok(info)
    }
}

/// The solve's summary at the top of iteration `iter` (before the termination test).
fn progress(iter: usize, f: f64, res: &Residuals, mu: f64, start: Instant) -> SolveInfo {
    SolveInfo {
        status: SolverStatus::IterationLimit,
        iterations: iter,
        objective: f,
        primal_infeasibility: res.primal_inf,
        dual_infeasibility: res.dual_inf,
        mu,
        time: start.elapsed(),
    }
}

/// What the solve does after a line search.
enum Verdict {
    /// Take the step of size `alpha` to the trial point, where `f = objective`.
    Step { alpha: f64, objective: f64 },
    /// The filter was reset after a failed search: the iteration counts without a step.
    Retry,
    /// The solve ends.
    End(SolverStatus),
}

/// Judges the line search's `outcome`: a tiny step counts towards a stall, a failed search resets
/// the filter once.
fn verdict(
    outcome: Outcome,
    filter: &mut Filter,
    stall: &mut Stall,
    barrier: &Barrier,
    settings: &Settings,
) -> Verdict {
    match outcome {
        Outcome::Rejected if filter.rescue() => Verdict::Retry,
        Outcome::Rejected => Verdict::End(SolverStatus::Stalled),
        Outcome::Tiny { alpha, objective } => match stall.tiny(barrier, settings) {
            Some(status) => Verdict::End(status),
            None => Verdict::Step { alpha, objective },
        },
        Outcome::Accepted { alpha, objective } => {
            stall.moved();
            Verdict::Step { alpha, objective }
        }
    }
}

/// Loads the problem's bounds and constraint weights into `ws` and checks them; `Some(c4)` for a
/// penalty solve.
pub(super) fn load<P: Nlp + ?Sized>(
    ws: &mut Workspace,
    nlp: &mut P,
    mode: ConstraintMode,
) -> Result<Option<f64>, SolverError> {
    let (n, m) = (ws.n, ws.m);
    if nlp.num_variables() != n || nlp.num_constraints() != m {
        return Err(SolverError::ProblemSize {
            got: nlp.num_variables() + nlp.num_constraints(),
            expected: n + m,
        });
    }
    nlp.bounds(&mut ws.lower, &mut ws.upper);
    for i in 0..n {
        let (l, u) = (ws.lower[i], ws.upper[i]);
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
    nlp.constraint_weights(&mut ws.weights);
    for i in 0..m {
        ws.dpen[i] = match penalty {
            Some(c4) if ws.weights[i] > 0.0 => 1.0 / (2.0 * c4 * ws.weights[i]),
            _ => 0.0,
        };
    }
    Ok(penalty)
}

/// The Newton step at the iterate in `ws` (direction and largest step sizes), from a KKT matrix
/// with the right inertia; `Err` with the status that ends the solve.
fn newton_step<P: Nlp + ?Sized>(
    ws: &mut Workspace,
    nlp: &mut P,
    barrier: &Barrier,
    inertia: &mut InertiaCorrection,
    settings: &Settings,
) -> Result<(Regularization, StepSizes), SolverStatus> {
    let mu = barrier.mu;
    barrier::diagonal(ws);
    // The Lagrangian Hessian, only now that a step is needed (not at the converged point).
    nlp.hessian_values(&ws.x, 1.0, &ws.lambda, &mut ws.hess);
    if !finite(&ws.hess) {
        return Err(SolverStatus::NumericalFailure);
    }
    let reg = inertia.factorize(ws, mu, settings)?;
    step::direction(ws, mu, reg, settings)?;
    Ok((reg, step::bound_directions(ws, mu, barrier.tau(settings))))
}
