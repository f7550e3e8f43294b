//! When a solve ends, checked at the top of every iteration and after every line search.
//!
//! * [`SolverStatus::Converged`]: the optimality error `E_0` ([`super::residuals`]) is at most
//!   [`Settings::tol`] and the unscaled residuals meet their absolute tolerances
//!   ([`Settings::constraint_tol`], [`Settings::dual_tol`], [`Settings::complementarity_tol`]);
//! * [`SolverStatus::IterationLimit`], [`SolverStatus::TimeLimit`]: the limits of [`Settings`], and
//!   a shared [`Deadline`] that the next iteration is predicted to overrun ([`super::deadline`]);
//! * [`SolverStatus::Stalled`]: [`Settings::stall_iterations`] tiny steps in a row
//!   ([`Settings::tiny_step_tol`]) once μ is at its floor (or a line search that fails twice, see
//!   [`super::linesearch`]).

use super::barrier::Barrier;
use super::deadline::Deadline;
use super::info::SolverStatus;
use super::residuals::Residuals;
use super::settings::Settings;
use std::time::Instant;

/// The status that ends the solve before iteration `iter`'s step, if any.
pub(super) fn check(
    res: &Residuals,
    iter: usize,
    start: Instant,
    settings: &Settings,
    deadline: Option<&Deadline>,
) -> Option<SolverStatus> {
    if res.error() <= settings.tol
        && res.primal_inf <= settings.constraint_tol
        && res.dual_inf <= settings.dual_tol
        && res.compl0 <= settings.complementarity_tol
    {
        return Some(SolverStatus::Converged);
    }
    if iter == settings.max_iterations {
        return Some(SolverStatus::IterationLimit);
    }
    let out_of_time = settings
        .time_limit
        .is_some_and(|limit| start.elapsed() >= limit)
        || deadline.is_some_and(|d| d.passed(Instant::now()));
    out_of_time.then_some(SolverStatus::TimeLimit)
}

/// The count of tiny steps in a row.
#[derive(Debug, Default)]
pub(super) struct Stall {
    count: usize,
}

impl Stall {
    /// Counts a tiny step; `Some(Stalled)` when the solve has stopped moving.
    pub fn tiny(&mut self, barrier: &Barrier, settings: &Settings) -> Option<SolverStatus> {
        self.count += 1;
        (self.count >= settings.stall_iterations && barrier.at_floor())
            .then_some(SolverStatus::Stalled)
    }

    /// Counts a step that moved the iterate.
    pub fn moved(&mut self) {
        self.count = 0;
    }
}
