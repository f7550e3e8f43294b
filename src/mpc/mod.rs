//! Model predictive control: the open-loop [`planner`] and the shrinking-horizon [`closed_loop`].

pub mod closed_loop;
pub mod disturbance;
pub mod friction;
pub mod planner;

pub use closed_loop::{
    realize, run, snap_alpha, ClosedLoop, ClosedLoopProblem, FaultCounts, Faults, FrictionRecord,
    MpcError, MpcSettings, Realization, StatusCounts, StepObserver, StepRecord,
};
pub use disturbance::{Disturbance, DisturbanceLog, Push};
pub use planner::{Plan, PlanError, Planner, PlannerSettings, Predictor, WarmStart};
