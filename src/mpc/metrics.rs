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
use crate::sim::ContactModes;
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
    /// First time each spin DOF rolls (s), a DOF rolling when every wheel on it rolls
    /// ([`crate::sim::ContactModes::per_dof`]; for the paper's robot its wheels 1 and 2); `None`
    /// for a DOF that never rolls.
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

/// The plant's contact modes through the run: the first sample's, then after each event in order
/// (`f` sees the modes and the time after every change, the first sample's time first).
fn replay_modes(run: &ClosedLoop, mut f: impl FnMut(f64, &ContactModes)) {
    let plant = &run.plant;
    let Some(first) = plant.samples().first() else {
        return;
    };
    let mut modes = first.contact_modes;
    f(first.t, &modes);
    for e in plant.events() {
        if (1..=modes.len()).contains(&e.wheel) {
            modes.set(e.wheel - 1, e.to);
            f(e.t, &modes);
        }
    }
}

/// First time each spin DOF rolls ([`LoopMetrics::first_rolling_time`]): the contact modes replayed
/// from the first sample through the plant's events, a DOF rolling once every wheel on it rolls.
/// At the start a rolling DOF counts from 0.
fn dof_first_rolling(run: &ClosedLoop) -> [Option<f64>; 2] {
    let robot = run.plant.robot();
    let mut out = [None; 2];
    let mut start = true;
    replay_modes(run, |t, modes| {
        let dof = modes.per_dof(robot);
        for (o, m) in out.iter_mut().zip(dof) {
            if o.is_none() && m == Mode::Rolling {
                *o = Some(if start { 0.0 } else { t });
            }
        }
        start = false;
    });
    out
}

/// First time each contact rolls (s), in the robot's contact order (`None` for one that never
/// rolls; a caster counts as rolling from the start): the contact modes replayed from the first
/// sample through the plant's events. At the start a rolling contact counts from 0.
pub fn contact_first_rolling(run: &ClosedLoop) -> Vec<Option<f64>> {
    let mut out: Vec<Option<f64>> = Vec::new();
    let mut start = true;
    replay_modes(run, |t, modes| {
        out.resize(modes.len(), None);
        for (o, &m) in out.iter_mut().zip(modes.as_slice()) {
            if o.is_none() && m == Mode::Rolling {
                *o = Some(if start { 0.0 } else { t });
            }
        }
        start = false;
    });
    out
}

impl LoopMetrics {
    /// The measures of `run`, with the target and the weights of `ocp` (the full-horizon problem).
    pub fn of(run: &ClosedLoop, ocp: &OcpConfig) -> Self {
        let plant = &run.plant;
        let final_error = ocp.terminal_error(&plant.state());
        let final_error_units = ocp.terminal_error_units(&plant.state());
        let first_rolling_time = dof_first_rolling(run);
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
