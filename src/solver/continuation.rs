//! The paper's numerical scheme (Sec. IV-B): quadratic-penalty stages of increasing `c4`, each
//! warm-starting the next, then the hard-constrained solve from the last penalty solution.
//!
//! Penalty stages are warm starts and are solved loosely; convergence is judged on the hard stage only.
//! Between stages the primal point and the bound multipliers are carried over; the hard stage starts
//! from the multipliers the penalty solution implies, `λ_i = 2 c4 w_i c_i(x)`.

use super::deadline::Deadline;
use super::info::{SolveInfo, SolverStatus};
use super::ipm::{ConstraintMode, Ipm, Observer, SolverError};
use super::penalty::PenaltyAdapter;
#[allow(unused_imports)]
use super::penalty::PenaltyNlp;
use super::problem::Nlp;
use super::settings::{PenaltyHessian, Settings};
use serde::Serialize;
use std::time::{Duration, Instant};

/// Which stage of the scheme.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum StageLabel {
    /// A penalty stage with weight `c4`.
    Penalty(f64),
    /// The hard-constrained stage.
    Hard,
}

/// The outcome of one stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StageReport {
    /// Which stage.
    pub label: StageLabel,
    /// Its solve.
    pub info: SolveInfo,
}

/// The outcome of the whole scheme.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContinuationResult {
    /// The hard stage's status (the scheme's status).
    pub status: SolverStatus,
    /// Per-stage reports, in order.
    pub stages: Vec<StageReport>,
    /// Iterations over all stages.
    pub iterations: usize,
    /// Wall-clock time of the whole scheme.
    #[serde(skip)]
    pub time: Duration,
}

/// Default tolerance of the penalty stages (scaled optimality error; the barrier of a penalty stage
/// then stops at `μ = tol/10 = 1e-2`).
///
/// Each penalty solution only warm-starts the next stage, so tracking the penalty path loosely is
/// enough. Measured (`slipmpc solve`, and 30 cold solves from initial states of tasks 1 and 2
/// perturbed by up to 30 %, `cargo test --release --test ocp_solve perturbed -- --ignored`): with 1e-1 instead of 1e-4 the scheme needs 28 instead of
/// 121 iterations on task 1 and 39 instead of 157 on task 2, reaching the same optima (89.146829,
/// 99.274911); over the 30 perturbed starts it used 1102 instead of 2933 iterations, reached an equal
/// or lower objective from every start (sum of objectives 4245.8 instead of 4249.9), and converged in all
/// (1e-4: one stalled). In the closed loops of both paper tasks every step's plan is the same.
const PENALTY_TOL: f64 = 1e-1;

/// Settings of the scheme.
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuationSettings {
    /// Penalty weights `c4`, increasing. Default `[1, 10, 100, 1e3, 1e4]` (the paper's).
    pub schedule: Vec<f64>,
    /// Settings of each penalty stage. Default: [`Settings::loose`] with tolerance 1e-1 (a warm start
    /// for the next stage, no more; see `PENALTY_TOL`), 200 iterations.
    pub penalty: Settings,
    /// Settings of the hard stage. Default: [`Settings::default`].
    pub hard: Settings,
    /// Iteration limit of the last (stiffest) penalty stage, whose solution only warm-starts the hard
    /// stage. Default 30: the `c4 = 1e4` stage is ill-conditioned (MODEL.md §3) and the hard stage
    /// finishes from its partial solution in a few iterations; cutting the middle stages instead
    /// leads the scheme into worse local optima (measured with penalty tolerance 1e-4: task 1 J 90.6–92.2
    /// instead of 89.15).
    pub last_stage_max_iterations: usize,
    /// Initial barrier parameter of every stage after the first. Default 0.1 (measured on task 1 and
    /// six perturbed starts, penalty tolerance 1e-4: smaller values keep the iterates near the previous stage's active set and
    /// more often end in worse local optima).
    pub warm_mu: f64,
    /// How the penalty stages are solved. Default primal-dual.
    pub form: PenaltyForm,
    /// Hessian of the penalty stages in [`PenaltyForm::Primal`]. Default exact (Gauss–Newton
    /// converges slowly at low `c4`).
    pub hessian: PenaltyHessian,
}

/// Formulation of the penalty stages; both minimise the same penalty function.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PenaltyForm {
    /// Newton steps on `f + c4 Σ w c²` with the constraint multipliers as extra unknowns
    /// ([`ConstraintMode::Penalty`]): the same KKT structure as the hard stage, no `c4 JᵀJ` term.
    #[default]
    PrimalDual,
    /// Newton steps on `f + c4 Σ w c²` as a bound-constrained problem ([`PenaltyNlp`]), with the
    /// Hessian `∇²f + 2 c4 (Jᵀ W J + Σ w c ∇²c)`.
    Primal,
}

impl Default for ContinuationSettings {
    fn default() -> Self {
        Self {
            schedule: vec![1.0, 10.0, 100.0, 1e3, 1e4],
            penalty: Settings {
                max_iterations: 200,
                ..Settings::loose(PENALTY_TOL)
            },
            hard: Settings::default(),
            last_stage_max_iterations: 30,
            warm_mu: 0.1,
            form: PenaltyForm::PrimalDual,
            hessian: PenaltyHessian::Exact,
        }
    }
}

/// Solver memory for the scheme on problems of one pattern (allocated once, reused).
#[derive(Debug)]
pub struct Continuation {
    /// The primal penalty form's adapter and solver, built on first use (the default primal-dual
    /// form solves every stage with `ipm`).
    primal: Option<(PenaltyAdapter, Ipm)>,
    hessian: PenaltyHessian,
    /// The solver on the problem's own pattern: the hard stage, and in the primal-dual form
    /// ([`PenaltyForm::PrimalDual`]) every penalty stage too.
    ipm: Ipm,
    lambda: Vec<f64>,
    zl: Vec<f64>,
    zu: Vec<f64>,
}

impl Continuation {
    /// Allocates for problems with `nlp`'s patterns.
    pub fn new<P: Nlp + ?Sized>(nlp: &mut P, hessian: PenaltyHessian) -> Result<Self, SolverError> {
        let ipm = Ipm::new(nlp)?;
        let (n, m) = (nlp.num_variables(), nlp.num_constraints());
        Ok(Self {
            primal: None,
            hessian,
            ipm,
            lambda: vec![0.0; m],
            zl: vec![0.0; n],
            zu: vec![0.0; n],
        })
    }

    /// The solution of the last scheme (or hard solve).
    pub fn x(&self) -> &[f64] {
        self.ipm.x()
    }

    /// Constraint multipliers of the last hard solve.
    pub fn lambda(&self) -> &[f64] {
        self.ipm.lambda()
    }

    /// Bound multipliers of the last hard solve.
    pub fn bound_duals(&self) -> (&[f64], &[f64]) {
        self.ipm.bound_duals()
    }

    /// The solver of the hard stage, holding the last hard solve's point.
    pub fn solver(&self) -> &Ipm {
        &self.ipm
    }

    /// The solver of the hard stage, holding the last hard solve's point (for its advanced-step
    /// feedback, [`super::sensitivity`]).
    pub fn solver_mut(&mut self) -> &mut Ipm {
        &mut self.ipm
    }

    /// Sets (or clears) the deadline of every later solve of either solver ([`Ipm::set_deadline`]).
    pub fn set_deadline(&mut self, deadline: Option<Deadline>) {
        self.ipm.set_deadline(deadline);
        if let Some((_, ipm)) = self.primal.as_mut() {
            ipm.set_deadline(deadline);
        }
    }

    /// The deadline, with what both solvers observed under it.
    pub fn deadline(&self) -> Option<Deadline> {
        let mut d = *self.ipm.deadline()?;
        if let Some(other) = self.primal.as_ref().and_then(|(_, ipm)| ipm.deadline()) {
            d.merge(other);
        }
        Some(d)
    }

    /// Runs the full scheme from `x0`: every penalty stage of the schedule, then the hard stage.
    pub fn solve<P: Nlp + ?Sized>(
        &mut self,
        nlp: &mut P,
        x0: &[f64],
        settings: &ContinuationSettings,
        observer: &mut dyn Observer,
    ) -> Result<ContinuationResult, SolverError> {
        if settings.form == PenaltyForm::PrimalDual {
            return self.solve_primal_dual(nlp, x0, settings, observer);
        }
        let start = Instant::now();
        let mut stages = Vec::with_capacity(settings.schedule.len() + 1);
        if self.primal.is_none() {
            let mut adapter = PenaltyAdapter::new(nlp, self.hessian);
            let mut ipm = Ipm::new(&adapter.view(nlp))?;
            ipm.set_deadline(self.ipm.deadline().copied());
            self.primal = Some((adapter, ipm));
        }
        let Some((adapter, penalty_ipm)) = self.primal.as_mut() else {
            unreachable!("built above")
        };
        penalty_ipm.set_start(x0)?;
        adapter.hessian = settings.hessian;
        for (k, &c4) in settings.schedule.iter().enumerate() {
            if !(c4.is_finite() && c4 > 0.0) {
                return Err(SolverError::Settings(super::settings::SettingsError {
                    field: "penalty_schedule",
                    value: c4,
                    reason: "every penalty weight must be positive and finite",
                }));
            }
            adapter.c4 = c4;
            let mut stage_settings = settings.penalty.clone();
            if k + 1 == settings.schedule.len() {
                stage_settings.max_iterations = stage_settings
                    .max_iterations
                    .min(settings.last_stage_max_iterations.max(1));
            }
            if k > 0 {
                stage_settings.mu_init = settings.warm_mu;
                stage_settings.bound_push = stage_settings.bound_push.min(1e-6);
                let (zl, zu) = penalty_ipm.bound_duals();
                self.zl.copy_from_slice(zl);
                self.zu.copy_from_slice(zu);
                let x = penalty_ipm.x().to_vec();
                penalty_ipm.set_primal_dual_start(&x, &[], (&self.zl, &self.zu))?;
            }
            let mut view = adapter.view(nlp);
            let info = penalty_ipm.solve(&mut view, &stage_settings, observer)?;
            // Refresh the constraint values at the solution for the multiplier estimate.
            let x = penalty_ipm.x().to_vec();
            let _ = view.objective(&x);
            stages.push(StageReport {
                label: StageLabel::Penalty(c4),
                info,
            });
        }
        let x = penalty_ipm.x().to_vec();
        if settings.schedule.is_empty() {
            self.ipm.set_start(x0)?;
        } else {
            adapter.implied_multipliers(&mut self.lambda);
            let (zl, zu) = penalty_ipm.bound_duals();
            self.zl.copy_from_slice(zl);
            self.zu.copy_from_slice(zu);
            self.ipm
                .set_primal_dual_start(&x, &self.lambda, (&self.zl, &self.zu))?;
        }
        let mut hard = settings.hard.clone();
        if !settings.schedule.is_empty() {
            hard.mu_init = settings.warm_mu;
            hard.bound_push = hard.bound_push.min(1e-6);
        }
        let info = self.ipm.solve(nlp, &hard, observer)?;
        stages.push(StageReport {
            label: StageLabel::Hard,
            info,
        });
        Ok(ContinuationResult {
            status: info.status,
            iterations: stages.iter().map(|s| s.info.iterations).sum(),
            stages,
            time: start.elapsed(),
        })
    }

    fn solve_primal_dual<P: Nlp + ?Sized>(
        &mut self,
        nlp: &mut P,
        x0: &[f64],
        settings: &ContinuationSettings,
        observer: &mut dyn Observer,
    ) -> Result<ContinuationResult, SolverError> {
        let start = Instant::now();
        let mut stages = Vec::with_capacity(settings.schedule.len() + 1);
        self.ipm.set_start(x0)?;
        let count = settings.schedule.len();
        for k in 0..=count {
            let (mode, label, mut stage_settings) = if k < count {
                let c4 = settings.schedule[k];
                let mut s = settings.penalty.clone();
                if k + 1 == count {
                    s.max_iterations = s
                        .max_iterations
                        .min(settings.last_stage_max_iterations.max(1));
                }
                (ConstraintMode::Penalty { c4 }, StageLabel::Penalty(c4), s)
            } else {
                (
                    ConstraintMode::Hard,
                    StageLabel::Hard,
                    settings.hard.clone(),
                )
            };
            if k > 0 {
                stage_settings.mu_init = settings.warm_mu;
                stage_settings.bound_push = stage_settings.bound_push.min(1e-6);
                self.lambda.copy_from_slice(self.ipm.lambda());
                let (zl, zu) = self.ipm.bound_duals();
                self.zl.copy_from_slice(zl);
                self.zu.copy_from_slice(zu);
                let x = self.ipm.x().to_vec();
                self.ipm
                    .set_primal_dual_start(&x, &self.lambda, (&self.zl, &self.zu))?;
            }
            let info = self.ipm.solve_with(nlp, &stage_settings, mode, observer)?;
            stages.push(StageReport { label, info });
        }
        let status = stages
            .last()
            .map(|s| s.info.status)
            .unwrap_or(SolverStatus::NumericalFailure);
        Ok(ContinuationResult {
            status,
            iterations: stages.iter().map(|s| s.info.iterations).sum(),
            stages,
            time: start.elapsed(),
        })
    }

    /// Runs only the hard stage from a primal(-dual) warm start (an MPC step).
    pub fn solve_hard<P: Nlp + ?Sized>(
        &mut self,
        nlp: &mut P,
        x0: &[f64],
        duals: Option<(&[f64], &[f64], &[f64])>,
        settings: &Settings,
        observer: &mut dyn Observer,
    ) -> Result<ContinuationResult, SolverError> {
        let mut result = ContinuationResult {
            status: SolverStatus::NumericalFailure,
            stages: Vec::with_capacity(1),
            iterations: 0,
            time: Duration::ZERO,
        };
        self.solve_hard_into(nlp, x0, duals, settings, observer, &mut result)?;
        Ok(result)
    }

    /// [`solve_hard`](Self::solve_hard) into an existing report, whose stage list is reused: once
    /// it has held one stage, a warm solve allocates nothing.
    pub fn solve_hard_into<P: Nlp + ?Sized>(
        &mut self,
        nlp: &mut P,
        x0: &[f64],
        duals: Option<(&[f64], &[f64], &[f64])>,
        settings: &Settings,
        observer: &mut dyn Observer,
        result: &mut ContinuationResult,
    ) -> Result<(), SolverError> {
        let start = Instant::now();
        match duals {
            Some((l, zl, zu)) => self.ipm.set_primal_dual_start(x0, l, (zl, zu))?,
            None => self.ipm.set_start(x0)?,
        }
        let info = self.ipm.solve(nlp, settings, observer)?;
        result.status = info.status;
        result.iterations = info.iterations;
        result.stages.clear();
        result.stages.push(StageReport {
            label: StageLabel::Hard,
            info,
        });
        result.time = start.elapsed();
        Ok(())
    }
}
