//! Model predictive control: the open-loop [`planner`] and the shrinking-horizon [`closed_loop`].

pub mod closed_loop;
pub mod planner;

pub use closed_loop::{
    realize, run, ClosedLoop, ClosedLoopProblem, MpcError, MpcSettings, Realization, StepObserver, StepRecord,
};
pub use planner::{Plan, PlanError, Planner, PlannerSettings, Predictor};
