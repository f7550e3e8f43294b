//! The library side of each command-line job: scenario in, records and files out.
//!
//! * [`simulate`]: the exact plant alone under a constant input (`slipmpc simulate`);
//! * [`solve`]: the open-loop problem by the paper's scheme (`slipmpc solve`);
//! * [`run`]: the closed-loop MPC on the plant, the main job (`slipmpc run`);
//! * [`zoo`]: every robot of `scenarios/robots/` × floor × task, open and closed loop (`slipmpc zoo`).
//!
//! The binary only parses arguments and prints; everything it writes is written here, atomically.

pub mod run;
pub mod simulate;
pub mod solve;
pub mod zoo;

use crate::mpc::{
    ControllerSettings, MpcError, MpcSettings, PlanError, PlannerSettings, Predictor,
};
use crate::ocp::OcpConfig;
use crate::report::{write_csv, ReportError};
use crate::scenario::{Friction, Scenario, ScenarioError};
use crate::sim::{Event, SimError};
use std::path::Path;

/// Why a job could not complete (bad input or an unwritable output; a solve that did not converge
/// is reported as a status in the outputs, not as an error).
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error(transparent)]
    Plan(#[from] PlanError),
    #[error(transparent)]
    Mpc(#[from] MpcError),
    #[error(transparent)]
    Report(#[from] ReportError),
    #[error("plant: {0}")]
    Sim(#[from] SimError),
    /// A job option out of range.
    #[error("`{field}` = {value}: {reason}")]
    Invalid {
        /// The option.
        field: &'static str,
        /// Its value.
        value: String,
        /// Why it was rejected.
        reason: String,
    },
}

/// Writes a plant's mode changes as `events.csv` (`t`, `wheel` (1 or 2), `from`, `to`), the same
/// schema for `simulate` and `run`.
pub fn write_events(path: &Path, events: &[Event]) -> Result<(), ReportError> {
    let rows = events.iter().map(|e| {
        [
            format!("{}", e.t),
            e.wheel.to_string(),
            e.from.name().to_owned(),
            e.to.name().to_owned(),
        ]
    });
    write_csv(path, &["t", "wheel", "from", "to"], rows)
}

/// The full-horizon OCP of a scenario (the predictor's model: `[robot]`).
pub fn ocp_config(s: &Scenario) -> OcpConfig {
    OcpConfig {
        params: s.robot,
        horizon: s.task.horizon,
        intervals: s.task.intervals,
        initial_state: s.task.initial_state,
        target: s.task.target,
        free: s.task.free,
        terminal: s.cost.terminal,
        terminal_weights: s.cost.terminal_weights,
        motor: s.cost.motor,
        slip: s.cost.slip,
        friction_smoothing: s.cost.friction_smoothing,
    }
}

/// Planner settings of a scenario (`[cost]` penalty schedule and friction law).
pub fn planner_settings(s: &Scenario) -> PlannerSettings {
    let mut p = PlannerSettings::default();
    p.scheme.schedule = s.cost.penalty_schedule.clone();
    p.predictor = match (s.mpc.predictor, s.cost.friction) {
        (crate::scenario::PredictorKind::Rolling, _) => Predictor::Rolling,
        (_, Friction::Smooth) => Predictor::Smooth,
        (_, Friction::Complementarity) => Predictor::complementarity(),
    };
    p
}

/// Controller settings of a scenario (`[mpc]`, `[cost]`).
pub fn controller_settings(s: &Scenario) -> ControllerSettings {
    ControllerSettings {
        realization: s.mpc.realization,
        warm_start: s.mpc.warm_start,
        guard_ratio: s.mpc.guard_ratio,
        step_budget: s
            .mpc
            .step_budget_ms
            .map(|ms| std::time::Duration::from_secs_f64(ms * 1e-3)),
        planner: planner_settings(s),
        adapt_friction: s.mpc.adapt_friction,
        friction_margin: s.mpc.friction_margin,
        estimator: crate::mpc::friction::EstimatorSettings {
            // The estimator's slip threshold and bound margins follow the sensor noise on the
            // velocities (the largest σ of vx, vy, ω, w1, w2).
            velocity_noise: s.disturbance.noise[3..].iter().copied().fold(0.0, f64::max),
            ..Default::default()
        },
        horizon: s.mpc.horizon_for(&s.task),
        tracking: s
            .task
            .reference
            .clone()
            .map(|reference| crate::mpc::Tracking {
                reference,
                weights: s.cost.tracking_weights,
            }),
        ..ControllerSettings::default()
    }
}

/// Closed-loop settings of a scenario: the controller's, and the plant's disturbances.
pub fn mpc_settings(s: &Scenario) -> MpcSettings {
    MpcSettings {
        controller: controller_settings(s),
        disturbance: s.disturbance.clone(),
        duration: s.task.duration,
        ..MpcSettings::default()
    }
}

/// Median of a list (NaN for none).
pub(crate) fn median(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}
