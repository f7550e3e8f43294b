//! What a finished closed loop achieved on the plant, measured on the plant's log (not on the
//! plans):
//!
//! * the **final error** `|z(T) − z_f|` over the non-free components of the OCP's target;
//! * the **first roll** of each wheel: 0 for a wheel rolling at the start, else the time of its
//!   first event into rolling (`None`: it never rolls);
//! * the **motor energy** `∫ u1² + u2² dt` over the motor phases;
//! * the **closed-loop cost**, Eq. 25 on the plant trajectory with continuous-time integrals:
//!   `c0 |z(T) − z_f|² + c1 ∫u1² + c2 ∫u2² + c3 ∫ slip`;
//! * the per-step solve times (median, maximum), fallbacks and cold steps.
//!
//! A run succeeds when its final error in the robot's own units is within the task's tolerance
//! ([`LoopMetrics::success`]; for the paper's robot, whose units are 1, the SI error).

use super::ClosedLoop;
use crate::model::Mode;
use crate::ocp::OcpConfig;
use serde::Serialize;

/// Median and maximum of the per-step solve times (ms).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SolveTimes {
    /// Median (ms, or the quantity's unit) (NaN for no steps).
    pub median: f64,
    /// Maximum (NaN for no steps).
    pub max: f64,
}

impl SolveTimes {
    /// Median and maximum of `times` (NaN for none).
    pub fn of(times: &[f64]) -> Self {
        Self {
            median: median(times),
            max: times.iter().copied().fold(f64::NAN, f64::max),
        }
    }
}

/// Median of a list (NaN for none; the mean of the two middle values for an even count).
pub fn median(values: &[f64]) -> f64 {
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

/// The measures of the [module docs](self) for one closed loop.
#[derive(Debug, Clone, Copy)]
pub struct LoopMetrics {
    /// `|z(T) − z_f|` over the non-free components (SI).
    pub final_error: f64,
    /// The same in the robot's own units (`|(z(T) − z_f)/s|`, [`crate::model::distance_in_units`]):
    /// what [`LoopMetrics::success`] judges.
    pub final_error_units: f64,
    /// First time each wheel rolls (s) (`None` for a wheel that never rolls).
    pub first_rolling_time: [Option<f64>; 2],
    /// `∫ u1² + u2² dt` over the motor phases on the plant.
    pub motor_energy: f64,
    /// Eq. 25 on the plant trajectory, integrals in continuous time.
    pub closed_loop_cost: f64,
    /// Per-step solve times.
    pub solve_ms: SolveTimes,
    /// Steps that applied the shifted previous plan.
    pub fallbacks: usize,
    /// Steps that ran the cold scheme.
    pub cold_steps: usize,
}

impl LoopMetrics {
    /// The measures of `run`, with the target and the weights of `ocp` (the full-horizon problem).
    pub fn of(run: &ClosedLoop, ocp: &OcpConfig) -> Self {
        let plant = &run.plant;
        let final_error = ocp.terminal_error(&plant.state());
        let final_error_units = ocp.terminal_error_units(&plant.state());
        let initial_modes = plant
            .samples()
            .first()
            .map_or([Mode::Sliding; 2], |s| s.modes);
        let first_rolling_time = std::array::from_fn(|w| {
            if initial_modes[w] == Mode::Rolling {
                Some(0.0)
            } else {
                plant
                    .events()
                    .iter()
                    .find(|e| e.wheel == w + 1 && e.to == Mode::Rolling)
                    .map(|e| e.t)
            }
        });
        let q = plant.quadratures();
        let closed_loop_cost = ocp.terminal * final_error * final_error
            + ocp.motor[0] * q.motor_effort[0]
            + ocp.motor[1] * q.motor_effort[1]
            + ocp.slip * q.slip;
        let times: Vec<f64> = run.steps.iter().map(|s| s.solve_ms).collect();
        Self {
            final_error,
            final_error_units,
            first_rolling_time,
            motor_energy: q.motor_effort[0] + q.motor_effort[1],
            closed_loop_cost,
            solve_ms: SolveTimes::of(&times),
            fallbacks: run.steps.iter().filter(|s| s.fallback).count(),
            cold_steps: run.steps.iter().filter(|s| s.cold).count(),
        }
    }

    /// The final error **in the robot's units** is within `tolerance` (`[task] tolerance`, in
    /// robot units; for the paper's robot the SI error, every unit being 1).
    pub fn success(&self, tolerance: f64) -> bool {
        self.final_error_units <= tolerance
    }
}
