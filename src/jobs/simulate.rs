//! `slipmpc simulate`: the exact plant alone, from the scenario's initial state with the `[plant]`
//! parameters, under constant motor torques or the regenerative brake for a given time, for any
//! wheel layout (the paper's keys, a `[[robot.wheel]]` list, a URDF; `u1`, `u2` and `mode1`,
//! `mode2` are then the two spin DOFs: a side's mode is `rolling` iff all its wheels roll, and the
//! events name the contact, numbered in the robot's order); written to
//! `simulation.csv` (t, the 8 states, each wheel's mode, the applied torques, the brake flag),
//! `events.csv` (t, wheel, from, to) and `simulation.json` ([`SimulationSummary`], last).

use super::{write_events, EventRecord, JobError};
use crate::model::{Mode, NX, STATE_NAMES};
use crate::report::{create_output_dir, write_csv, write_json};
use crate::scenario::Scenario;
use crate::sim::{Phase, Plant, Quadratures, Sample, Settings};
use serde::Serialize;
use std::path::Path;

/// The constant input of a simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Input {
    /// Motor torques of wheels 1 and 2 (N m), each within the plant's `±torque_limit`.
    Torque([f64; 2]),
    /// The regenerative brake (`u_i = −K_b clip(w_i, ±u_max/K_b)`).
    Brake,
    /// Fast PWM of the torques and the brake with `duty` at the scenario's `[mpc] pwm_hz`
    /// ([`Phase::fast_pwm`]), integrated as `[plant] fast_pwm` says.
    FastPwm {
        /// Motor torques while driving (N m).
        torque: [f64; 2],
        /// Share of each period driving, in `[0, 1]`.
        duty: f64,
    },
}

impl Input {
    /// As in `simulation.json`: `"torque U1,U2"` or `"brake"`.
    pub fn describe(self) -> String {
        match self {
            Self::Torque(u) => format!("torque {},{}", u[0], u[1]),
            Self::Brake => "brake".to_owned(),
            Self::FastPwm { torque: u, duty } => {
                format!("fast_pwm torque {},{} duty {duty}", u[0], u[1])
            }
        }
    }
}

/// Integration work.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct StepCounts {
    /// Accepted steps.
    pub accepted: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Vector-field evaluations.
    pub evaluations: u64,
    /// Restarts triggered by witnesses.
    pub restarts: u64,
}

/// The contents of `simulation.json`.
#[derive(Debug, Clone, Serialize)]
pub struct SimulationSummary {
    /// Scenario name.
    pub scenario: String,
    /// Description of the input (e.g. `"torque 0,0"` or `"brake"`).
    pub input: String,
    /// Final time (s).
    pub final_time: f64,
    /// Names of the state components, in the order of `final_state`.
    pub state_names: [&'static str; NX],
    /// Final state.
    pub final_state: [f64; NX],
    /// Modes of wheels 1 and 2 at the start.
    pub initial_modes: [&'static str; 2],
    /// Final modes of wheels 1 and 2.
    pub final_modes: [&'static str; 2],
    /// Mode changes.
    pub events: Vec<EventRecord>,
    /// Mode changes inside the pulses of a pulsed fast PWM (`[plant] fast_pwm = "pulsed"`), counted
    /// apart from `events` ([`Plant::pulse_mode_changes`]).
    pub pulse_mode_changes: u64,
    /// `ΔKE − (W_torque + W_friction)` (minus external jumps) (J).
    pub energy_residual: f64,
    /// Kinetic energy at the start and at the end (J).
    pub kinetic_energy: [f64; 2],
    /// Running integrals.
    pub quadratures: Quadratures,
    /// Accepted and rejected integration steps, vector-field evaluations.
    pub steps: StepCounts,
}

impl SimulationSummary {
    /// Summarises a plant's run so far.
    pub fn of(plant: &Plant, scenario: &str, input: &str) -> Self {
        let (st, restarts) = plant.stats();
        let initial: [Mode; 2] = plant.samples().first().map_or(plant.modes(), |s| s.modes);
        Self {
            scenario: scenario.to_owned(),
            input: input.to_owned(),
            final_time: plant.time(),
            state_names: STATE_NAMES,
            final_state: plant.state(),
            initial_modes: initial.map(Mode::name),
            final_modes: plant.modes().map(Mode::name),
            events: plant.events().iter().map(EventRecord::from).collect(),
            pulse_mode_changes: plant.pulse_mode_changes(),
            energy_residual: plant.energy_residual(),
            kinetic_energy: [plant.initial_kinetic_energy(), plant.kinetic_energy()],
            quadratures: plant.quadratures(),
            steps: StepCounts {
                accepted: st.accepted,
                rejected: st.rejected,
                evaluations: st.evaluations,
                restarts,
            },
        }
    }
}

/// Simulates the scenario's plant under `input` for `duration` seconds and writes
/// `simulation.csv`, `events.csv` and `simulation.json` (last) under `out`.
pub fn simulate(
    scenario: &Scenario,
    input: Input,
    duration: f64,
    out: &Path,
) -> Result<SimulationSummary, JobError> {
    // The plant integrates any wheel set (`sim`): no two-wheel requirement here.
    let params = scenario.plant;
    let check = |u: [f64; 2]| match u.iter().find(|x| x.abs() > params.torque_limit) {
        Some(x) => Err(JobError::Invalid {
            field: "torque",
            value: x.to_string(),
            reason: format!("exceeds the plant's torque_limit {}", params.torque_limit),
        }),
        None => Ok(()),
    };
    let phase = match input {
        Input::Torque(u) => {
            check(u)?;
            Phase::motor(duration, u)
        }
        Input::Brake => Phase::brake(duration),
        Input::FastPwm { torque, duty } => {
            check(torque)?;
            if !(0.0..=1.0).contains(&duty) {
                return Err(JobError::Invalid {
                    field: "duty",
                    value: duty.to_string(),
                    reason: "must lie in [0, 1]".into(),
                });
            }
            Phase::fast_pwm(duration, torque, duty, scenario.mpc.pwm_hz)
        }
    };
    create_output_dir(out)?;
    let settings = Settings {
        fast_pwm: scenario.plant_pwm,
        ..Settings::default()
    };
    let mut plant = Plant::new(params, scenario.task.initial_state, settings)?;
    plant.advance(&phase)?;
    let summary = SimulationSummary::of(&plant, &scenario.name, &input.describe());
    write_trajectory(&out.join("simulation.csv"), plant.samples())?;
    write_events(&out.join("events.csv"), plant.events())?;
    write_json(&out.join("simulation.json"), &summary)?;
    Ok(summary)
}

/// `simulation.csv`: `t`, the 8 states, `mode1`, `mode2`, `u1`, `u2`, `brake` (0/1).
fn write_trajectory(path: &Path, samples: &[Sample]) -> Result<(), JobError> {
    let mut header: Vec<&str> = vec!["t"];
    header.extend(STATE_NAMES);
    header.extend(["mode1", "mode2", "u1", "u2", "brake"]);
    let rows = samples.iter().map(|s| {
        let mut row: Vec<String> = vec![format!("{}", s.t)];
        row.extend(s.z.iter().map(|v| format!("{v}")));
        row.extend([s.modes[0].name().to_owned(), s.modes[1].name().to_owned()]);
        row.extend([format!("{}", s.torque[0]), format!("{}", s.torque[1])]);
        row.push(u8::from(s.brake_on).to_string());
        row
    });
    Ok(write_csv(path, &header, rows)?)
}
