//! Model predictive control: the open-loop [`planner`] and the shrinking-horizon [`closed_loop`].

pub mod closed_loop;
pub mod disturbance;
pub mod planner;

pub use closed_loop::{
    realize, run, ClosedLoop, ClosedLoopProblem, MpcError, MpcSettings, Realization, StepObserver, StepRecord,
};
pub use closed_loop::{FaultCounts, Faults, StatusCounts};
pub use disturbance::{Disturbance, DisturbanceLog, Push};
pub use planner::{Plan, PlanError, Planner, PlannerSettings, Predictor};
