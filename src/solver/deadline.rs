//! A wall-clock deadline shared by several solves (a controller step's budget), with a prediction
//! of how long the next iteration takes.
//!
//! A deadline tested only at the top of each iteration lets the last iteration run past it by its
//! whole duration: an iteration with inertia corrections and a long line search costs several
//! times a plain one. So a solve under a [`Deadline`] ends [`super::SolverStatus::TimeLimit`] at
//! the top of an iteration once
//!
//! ```text
//! now + T̂ ≥ at,      T̂ = max(carried, longest iteration observed since the deadline was set)
//! ```
//!
//! i.e. it starts no iteration that, were it as long as the longest seen, would end after `at`.
//! `carried` is the caller's prediction before any iteration of its own (a controller passes the
//! longest iteration of its previous step); an iteration is timed from the top of one iteration to
//! the top of the next, so it includes the line search, the inertia correction and the iterate's
//! derivatives. The solver also records when its last solve under the deadline returned
//! ([`Deadline::returned`]), so the caller can measure the work that follows the solves and set
//! `at` that much before its own end.
//!
//! The prediction is an estimate, not a bound: the first iteration of a run has no history, and an
//! iteration that is longer than every earlier one (or pre-empted by the operating system) still
//! overshoots by the difference.

use std::time::{Duration, Instant};

/// A shared deadline and the prediction of an iteration's duration (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Deadline {
    /// The instant by which every solve under this deadline must have returned.
    pub at: Instant,
    /// The prediction of an iteration's duration before any is observed.
    pub carried: Duration,
    longest: Duration,
    returned: Option<Instant>,
}

impl Deadline {
    /// A deadline at `at` whose first iteration is predicted to take `carried`.
    pub fn new(at: Instant, carried: Duration) -> Self {
        Self {
            at,
            carried,
            longest: Duration::ZERO,
            returned: None,
        }
    }

    /// The predicted duration of the next iteration: the longer of `carried` and the longest one
    /// observed under this deadline.
    pub fn iteration(&self) -> Duration {
        self.carried.max(self.longest)
    }

    /// The longest iteration observed under this deadline (zero before any).
    pub fn longest_observed(&self) -> Duration {
        self.longest
    }

    /// Whether an iteration starting at `now` is predicted to end after [`Deadline::at`].
    pub fn passed(&self, now: Instant) -> bool {
        now + self.iteration() >= self.at
    }

    /// When the last solve under this deadline returned (`None` before any).
    pub fn returned(&self) -> Option<Instant> {
        self.returned
    }

    /// Records an iteration's duration.
    pub(super) fn observe(&mut self, iteration: Duration) {
        self.longest = self.longest.max(iteration);
    }

    /// Records the end of a solve.
    pub(super) fn solve_returned(&mut self, at: Instant) {
        self.returned = Some(at);
    }

    /// Merges what another solver observed under the same deadline (a second solver of the same
    /// problem).
    pub(super) fn merge(&mut self, other: &Deadline) {
        self.longest = self.longest.max(other.longest);
        self.returned = self.returned.max(other.returned);
    }
}
