//! A general nonlinear-programming solver that knows nothing of robots.
//!
//! * [`problem`]: the [`Nlp`] trait and the [`StageLayout`] that the linear algebra exploits;
//! * [`settings`], [`info`]: settings with documented defaults, the [`SolverStatus`] of a solve;
//! * [`kkt`]: the block-tridiagonal KKT factorisation (cost linear in the number of stages);
//! * [`ipm`]: the primal-dual interior-point method with a filter line search, in phases:
//!   [`residuals`] and [`termination`], [`barrier`] (start and μ update), [`step`] (the Newton step
//!   with inertia correction), [`linesearch`] (the filter), all memory in [`workspace`];
//! * [`penalty`]: the quadratic-penalty reformulation `f + c4 Σ w_i c_i²` of a constrained problem;
//! * [`sensitivity`]: the advanced-step feedback: the first-order correction of a solution for a
//!   parameter change, one back-substitution on the factorisation prepared at the solution;
//! * [`deadline`]: a wall-clock deadline shared by several solves, with an iteration-time prediction;
//! * [`continuation`]: the paper's scheme: penalty stages of increasing `c4`, then a hard solve;
//! * [`reweighted`]: the same problem with its penalty weights rescaled row by row (another
//!   continuation path, the same hard-stage minimisers).

pub mod barrier;
pub mod continuation;
pub mod deadline;
pub mod dense;
pub mod info;
pub mod ipm;
pub mod kkt;
pub mod linesearch;
pub mod penalty;
pub mod problem;
pub mod residuals;
pub mod reweighted;
pub mod sensitivity;
pub mod settings;
pub mod step;
pub mod termination;
pub mod workspace;

pub use continuation::{
    Continuation, ContinuationResult, ContinuationSettings, PenaltyForm, StageLabel, StageReport,
};
pub use deadline::Deadline;
pub use info::{SolveInfo, SolverStatus};
pub use ipm::{ConstraintMode, Ipm, IterationRecord, Observer, Silent, SolverError};
pub use penalty::{PenaltyAdapter, PenaltyNlp};
pub use problem::{Nlp, StageLayout};
pub use reweighted::RowWeighted;
pub use sensitivity::{FeedbackInfo, FeedbackPoint, ParameterStep, Preparation};
pub use settings::{PenaltyHessian, Settings, SettingsError};
#[cfg(test)]
mod tests;
