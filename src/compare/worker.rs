//! One NLP with part (or all) of the brake schedule fixed: the smooth transcription, the solver
//! memory of the paper's scheme and a guess buffer, reused for every solve of one horizon length.
//!
//! This is what [`Planner`](crate::mpc::Planner) holds, with the concrete
//! [`SmoothTranscription`] instead of a boxed transcription so that the bounds of `α` can be set;
//! the solves are those of [`Planner::solve_cold`](crate::mpc::Planner::solve_cold) and
//! [`Planner::solve_warm`](crate::mpc::Planner::solve_warm) with the smooth predictor.

use crate::ocp::Transcription;
use serde::Serialize;

use super::{CompareError, Start, FIX_WIDTH};
use crate::mpc::{PlanError, PlannerSettings};
use crate::ocp::{OcpConfig, SmoothTranscription};
use crate::solver::{Continuation, ContinuationResult, Nlp, Silent, SolverStatus};

/// How many solves ended with each [`SolverStatus`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct StatusTally {
    /// Solves that met the tolerances.
    pub converged: usize,
    /// Solves stopped by the iteration limit.
    pub iteration_limit: usize,
    /// Solves stopped by the time limit.
    pub time_limit: usize,
    /// Solves that stopped making progress.
    pub stalled: usize,
    /// Solves that hit a non-finite value or an unfixable KKT matrix.
    pub numerical_failure: usize,
}

impl StatusTally {
    /// Counts one solve.
    pub fn add(&mut self, status: SolverStatus) {
        match status {
            SolverStatus::Converged => self.converged += 1,
            SolverStatus::IterationLimit => self.iteration_limit += 1,
            SolverStatus::TimeLimit => self.time_limit += 1,
            SolverStatus::Stalled => self.stalled += 1,
            SolverStatus::NumericalFailure => self.numerical_failure += 1,
        }
    }

    /// Adds another tally to this one.
    pub fn merge(&mut self, other: &StatusTally) {
        self.converged += other.converged;
        self.iteration_limit += other.iteration_limit;
        self.time_limit += other.time_limit;
        self.stalled += other.stalled;
        self.numerical_failure += other.numerical_failure;
    }

    /// Number of solves counted.
    pub fn total(&self) -> usize {
        self.converged + self.failed()
    }

    /// Number of solves that did not converge.
    pub fn failed(&self) -> usize {
        self.iteration_limit + self.time_limit + self.stalled + self.numerical_failure
    }
}

/// The bounds `[a − δ, a + δ] ∩ [0, 1]` that fix `α` to the binary value `a` (`δ` = [`FIX_WIDTH`]).
pub fn fixed_alpha_bounds(on: bool) -> (f64, f64) {
    if on {
        (1.0 - FIX_WIDTH, 1.0)
    } else {
        (0.0, FIX_WIDTH)
    }
}

/// A partial brake schedule as two bit masks over the intervals (interval `j` is bit `j`): the
/// fixed intervals and, among them, those fixed to `α = 1` (motor); free intervals keep `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct Schedule {
    pub fixed: u64,
    pub ones: u64,
}

impl Schedule {
    /// Every interval fixed, `α_j = bit j of ones`.
    pub fn complete(intervals: usize, ones: u64) -> Self {
        let fixed = all_bits(intervals);
        Self {
            fixed,
            ones: ones & fixed,
        }
    }

    pub fn is_fixed(&self, j: usize) -> bool {
        self.fixed >> j & 1 == 1
    }

    pub fn is_on(&self, j: usize) -> bool {
        self.ones >> j & 1 == 1
    }

    /// This schedule with interval `j` also fixed, to `on`.
    pub fn with(&self, j: usize, on: bool) -> Self {
        let bit = 1u64 << j;
        Self {
            fixed: self.fixed | bit,
            ones: if on {
                self.ones | bit
            } else {
                self.ones & !bit
            },
        }
    }
}

/// The mask of the first `n ≤ 64` bits.
pub(crate) fn all_bits(n: usize) -> u64 {
    if n >= 64 {
        u64::MAX
    } else {
        (1u64 << n) - 1
    }
}

/// What one NLP solve gave.
#[derive(Debug, Clone)]
pub(crate) struct Plan {
    /// The solver's last point.
    pub x: Vec<f64>,
    /// The objective `J` there (no penalty term).
    pub objective: f64,
    /// How the solve ended (the hard stage's status).
    pub status: SolverStatus,
    /// Iterations over all stages.
    pub iterations: usize,
}

impl Plan {
    pub fn status(&self) -> SolverStatus {
        self.status
    }
}

/// The result of one attempt (one or two NLP solves, depending on the [`Start`]).
#[derive(Debug)]
pub(crate) struct Attempt {
    /// The plan kept: the better converged one, or the last one tried if none converged.
    pub plan: Plan,
    /// NLPs solved.
    pub nlps: usize,
    /// Their statuses.
    pub statuses: StatusTally,
    /// Solver iterations over all of them.
    pub iterations: usize,
}

impl Attempt {
    pub fn converged(&self) -> bool {
        self.plan.status() == SolverStatus::Converged
    }
}

/// The transcription and solver memory for one horizon length, and a guess buffer.
#[derive(Debug)]
pub(crate) struct Worker {
    transcription: SmoothTranscription,
    scheme: Continuation,
    guess: Vec<f64>,
    zero: Vec<f64>,
    /// Rebuild the solver memory before every solve (see [`CompareConfig::fresh_solver`]).
    fresh: bool,
    hessian: crate::solver::PenaltyHessian,
}

impl Worker {
    pub fn new(
        ocp: OcpConfig,
        settings: &PlannerSettings,
        fresh: bool,
    ) -> Result<Self, CompareError> {
        let mut transcription = SmoothTranscription::new(ocp).map_err(PlanError::from)?;
        let hessian = settings.scheme.hessian;
        let scheme = Continuation::new(&mut transcription, hessian).map_err(PlanError::from)?;
        let zero = transcription.zero_guess();
        Ok(Self {
            transcription,
            scheme,
            guess: zero.clone(),
            zero,
            fresh,
            hessian,
        })
    }

    /// Rebuilds the solver memory if asked to (before a solve).
    fn refresh(&mut self) -> Result<(), CompareError> {
        if self.fresh {
            self.scheme = Continuation::new(&mut self.transcription, self.hessian)
                .map_err(PlanError::from)?;
        }
        Ok(())
    }

    pub fn intervals(&self) -> usize {
        self.transcription.config().intervals
    }

    /// The problem (its `α` bounds aside).
    pub fn ocp(&self) -> &OcpConfig {
        self.transcription.config()
    }

    /// Offset of `α_j` in the NLP vector.
    pub fn alpha_offset(&self, j: usize) -> usize {
        self.transcription.layout().control(j)
    }

    /// The solve's outcome at the solver's last point.
    fn finish(&mut self, result: ContinuationResult) -> Plan {
        let x = self.scheme.x().to_vec();
        Plan {
            objective: self.transcription.objective(&x),
            x,
            status: result.status,
            iterations: result.iterations,
        }
    }

    /// The paper's cold scheme from the zero guess.
    fn solve_cold(&mut self, settings: &PlannerSettings) -> Result<Plan, CompareError> {
        self.refresh()?;
        let result = self
            .scheme
            .solve(
                &mut self.transcription,
                &self.zero,
                &settings.scheme,
                &mut Silent,
            )
            .map_err(PlanError::from)?;
        Ok(self.finish(result))
    }

    /// The hard stage alone from the guess buffer.
    fn solve_warm(&mut self, settings: &PlannerSettings) -> Result<Plan, CompareError> {
        self.refresh()?;
        let result = self
            .scheme
            .solve_hard(
                &mut self.transcription,
                &self.guess,
                None,
                &settings.warm,
                &mut Silent,
            )
            .map_err(PlanError::from)?;
        Ok(self.finish(result))
    }

    /// The relaxed values `α_j` of a solution `x` into `out` (one per interval).
    pub fn alphas(&self, x: &[f64], out: &mut [f64]) {
        for (j, a) in out.iter_mut().enumerate() {
            *a = x[self.alpha_offset(j)];
        }
    }

    /// Sets the bounds of every `α_j` from `schedule`.
    fn apply(&mut self, schedule: Schedule) -> Result<(), CompareError> {
        for j in 0..self.intervals() {
            let (lo, hi) = if schedule.is_fixed(j) {
                fixed_alpha_bounds(schedule.is_on(j))
            } else {
                (0.0, 1.0)
            };
            self.transcription.set_alpha_bounds(j, lo, hi)?;
        }
        Ok(())
    }

    /// Solves the NLP of `schedule` (fixed entries tight, free ones `[0, 1]`) by `start`; `base` is
    /// the warm guess (its fixed `α` are replaced by the schedule's values). Without a base, or a
    /// base of the wrong length, a warm start falls back to the cold scheme.
    pub fn solve(
        &mut self,
        schedule: Schedule,
        start: Start,
        base: Option<&[f64]>,
        settings: &PlannerSettings,
    ) -> Result<Attempt, CompareError> {
        self.apply(schedule)?;
        let base = base.filter(|b| b.len() == self.guess.len());
        let start = if base.is_none() { Start::Cold } else { start };
        let mut statuses = StatusTally::default();
        let mut iterations = 0;
        let mut nlps = 0;
        let mut count = |plan: &Plan| {
            statuses.add(plan.status());
            iterations += plan.iterations;
            nlps += 1;
        };
        let warm = match (start, base) {
            (Start::Warm | Start::WarmThenCold | Start::Best, Some(base)) => {
                self.guess.copy_from_slice(base);
                for j in 0..self.intervals() {
                    if schedule.is_fixed(j) {
                        let o = self.alpha_offset(j);
                        self.guess[o] = if schedule.is_on(j) { 1.0 } else { 0.0 };
                    }
                }
                let plan = self.solve_warm(settings)?;
                count(&plan);
                Some(plan)
            }
            _ => None,
        };
        let need_cold = match start {
            Start::Cold | Start::Best => true,
            Start::Warm => false,
            Start::WarmThenCold => !warm
                .as_ref()
                .is_some_and(|p| p.status() == SolverStatus::Converged),
        };
        let cold = if need_cold {
            let plan = self.solve_cold(settings)?;
            count(&plan);
            Some(plan)
        } else {
            None
        };
        let plan = match (warm, cold) {
            (Some(w), Some(c)) => better(w, c),
            (Some(p), None) | (None, Some(p)) => p,
            // Unreachable by construction (a cold solve runs whenever no warm one did); solve cold.
            (None, None) => {
                let plan = self.solve_cold(settings)?;
                count(&plan);
                plan
            }
        };
        Ok(Attempt {
            plan,
            nlps,
            statuses,
            iterations,
        })
    }
}

/// The better of two plans: a converged one over one that is not, then the lower objective; if
/// neither converged, the second (the cold scheme's, in [`Worker::solve`]).
fn better(a: Plan, b: Plan) -> Plan {
    let ok = |p: &Plan| p.status() == SolverStatus::Converged && p.objective.is_finite();
    match (ok(&a), ok(&b)) {
        (true, true) if a.objective < b.objective => a,
        (true, false) => a,
        _ => b,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With a fresh solver per NLP, the same solve gives the same result whatever came before.
    #[test]
    fn fresh_solves_repeat() {
        let s = PlannerSettings::default();
        let ocp = OcpConfig {
            intervals: 12,
            ..OcpConfig::default()
        };
        let mut w = Worker::new(ocp, &s, true).unwrap();
        let a = w.solve(Schedule::default(), Start::Cold, None, &s).unwrap();
        let _ = w
            .solve(Schedule::complete(12, 0b101), Start::Cold, None, &s)
            .unwrap();
        let b = w.solve(Schedule::default(), Start::Cold, None, &s).unwrap();
        let c = w.solve(Schedule::default(), Start::Cold, None, &s).unwrap();
        assert_eq!(a.plan.objective, b.plan.objective);
        assert_eq!(a.plan.objective, c.plan.objective);
        assert_eq!(a.iterations, c.iterations);
    }

    /// A reused solver (no rebuild) carries nothing between solves either: the same cold and warm
    /// solves, bit for bit, whatever came before (task 1, N = 12, where a reused solver used to
    /// alternate between two local optima).
    #[test]
    fn reused_solves_repeat() {
        let s = PlannerSettings::default();
        let ocp = OcpConfig {
            intervals: 12,
            ..OcpConfig::default()
        };
        let bits = |p: &Plan| p.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let mut w = Worker::new(ocp, &s, false).unwrap();
        let a = w.solve(Schedule::default(), Start::Cold, None, &s).unwrap();
        let fixed = Schedule::complete(12, 0b1010_0110_1101);
        let wa = w.solve(fixed, Start::Warm, Some(&a.plan.x), &s).unwrap();
        let b = w.solve(Schedule::default(), Start::Cold, None, &s).unwrap();
        let wb = w.solve(fixed, Start::Warm, Some(&a.plan.x), &s).unwrap();
        assert_eq!(bits(&a.plan), bits(&b.plan));
        assert_eq!(a.iterations, b.iterations);
        assert_eq!(bits(&wa.plan), bits(&wb.plan));
        let mut fresh = Worker::new(ocp, &s, true).unwrap();
        let f = fresh
            .solve(Schedule::default(), Start::Cold, None, &s)
            .unwrap();
        assert_eq!(bits(&a.plan), bits(&f.plan));
    }
}
