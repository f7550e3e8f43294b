//! Output of a plant run: `trajectory.csv`, `events.csv` and `summary.json`, each written atomically
//! (to `name.tmp` in the same folder, then renamed), so a reader never sees a half-written file.

use super::{Event, Plant, Quadratures, Sample};
use crate::model::{Mode, NX, STATE_NAMES};
use serde::Serialize;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically: first to `path` + `.tmp` in the same folder, then renames.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

/// The CSV text of a trajectory: `t`, the 8 states, `mode1`, `mode2`, `u1`, `u2`, `brake` (0/1).
pub fn trajectory_csv(samples: &[Sample]) -> String {
    let mut out = String::with_capacity(160 * (samples.len() + 1));
    out.push('t');
    for n in STATE_NAMES {
        out.push(',');
        out.push_str(n);
    }
    out.push_str(",mode1,mode2,u1,u2,brake\n");
    for s in samples {
        out.push_str(&format!("{}", s.t));
        for v in s.z.iter().take(NX) {
            out.push_str(&format!(",{v}"));
        }
        out.push_str(&format!(
            ",{},{},{},{},{}\n",
            s.modes[0].name(),
            s.modes[1].name(),
            s.torque[0],
            s.torque[1],
            u8::from(s.brake_on)
        ));
    }
    out
}

/// The CSV text of an event log: `t`, `wheel` (1 or 2), `from`, `to`.
pub fn events_csv(events: &[Event]) -> String {
    let mut out = String::from("t,wheel,from,to\n");
    for e in events {
        out.push_str(&format!(
            "{},{},{},{}\n",
            e.t,
            e.wheel,
            e.from.name(),
            e.to.name()
        ));
    }
    out
}

/// An event as it appears in `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct EventRecord {
    /// Time (s).
    pub t: f64,
    /// Wheel 1 or 2.
    pub wheel: usize,
    /// `"rolling"` or `"sliding"`.
    pub from: &'static str,
    /// `"rolling"` or `"sliding"`.
    pub to: &'static str,
}

impl From<&Event> for EventRecord {
    fn from(e: &Event) -> Self {
        Self {
            t: e.t,
            wheel: e.wheel,
            from: e.from.name(),
            to: e.to.name(),
        }
    }
}

/// Contents of `summary.json` for a plant run.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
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
    /// Final modes of wheels 1 and 2.
    pub final_modes: [&'static str; 2],
    /// Mode changes.
    pub events: Vec<EventRecord>,
    /// `ΔKE − (W_torque + W_friction)` (minus external jumps) (J).
    pub energy_residual: f64,
    /// Kinetic energy at the start and at the end (J).
    pub kinetic_energy: [f64; 2],
    /// Running integrals.
    pub quadratures: Quadratures,
    /// Accepted and rejected integration steps, vector-field evaluations.
    pub steps: StepCounts,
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

impl Summary {
    /// Summarises a plant's run so far.
    pub fn of(plant: &Plant, scenario: &str, input: &str) -> Self {
        let (st, restarts) = plant.stats();
        let modes: [Mode; 2] = plant.modes();
        Self {
            scenario: scenario.to_owned(),
            input: input.to_owned(),
            final_time: plant.time(),
            state_names: STATE_NAMES,
            final_state: plant.state(),
            final_modes: modes.map(Mode::name),
            events: plant.events().iter().map(EventRecord::from).collect(),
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

/// Writes `trajectory.csv`, `events.csv` and `summary.json` of `plant` into `dir` (created if needed).
pub fn write_run(dir: &Path, plant: &Plant, summary: &Summary) -> io::Result<()> {
    std::fs::create_dir_all(dir)?;
    write_atomic(
        &dir.join("trajectory.csv"),
        trajectory_csv(plant.samples()).as_bytes(),
    )?;
    write_atomic(
        &dir.join("events.csv"),
        events_csv(plant.events()).as_bytes(),
    )?;
    let mut json = serde_json::to_string_pretty(summary).map_err(io::Error::other)?;
    json.push('\n');
    write_atomic(&dir.join("summary.json"), json.as_bytes())
}
