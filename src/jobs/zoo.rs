//! `slipmpc zoo`: every robot of a folder of robot scenarios (`scenarios/robots/`) on three floors and
//! two tasks, open loop and closed loop, in one table (`zoo.csv`, `zoo.json`, `zoo.png`).
//!
//! # The cases
//!
//! Each robot file is a scenario; the zoo keeps its `[robot]` (and `[cost]`, `[mpc]`) and replaces
//! the floor and the task:
//!
//! * **floors** ([`FLOORS`]): dry `μ_s/μ_d = 0.8/0.7`, wet `0.4/0.3`, icy `0.15/0.1`, known to the
//!   predictor (the plant is the model robot on that floor);
//! * **tasks** ([`ZooTask`]), the paper's two tasks in the robot's own units (length `ℓ`, time `τ`,
//!   [`crate::model::units`]), with the horizon stretched by `sqrt(0.6/μ_d)`: a robot on ice has
//!   `sqrt(6)` times as long as on the paper's floor, since the time to change a velocity by grip
//!   alone grows as `1/sqrt(μ_d)` at equal distance (equal `v²/(μ_d g ℓ)`).
//!   *point* (park from a wheel spin): from `(0, 4ℓ)` heading 1 rad, the body at rest and both
//!   wheels spinning at `1/τ`, to the origin; *line*: from `(0, ℓ)` heading 1 rad with the wheels at
//!   `−1/τ, −2/τ`, onto the line `y = 0` heading along it at `ℓ/τ` with both wheels rolling, `x`
//!   free.
//!
//! # What a row says
//!
//! The open-loop solve from the task's start (status, iterations, wall time of the cold scheme,
//! largest defect in SI rate units), and the closed loop: success (the final error **in the
//! robot's units** at most 0.05, the paper's tolerance meaning the same on every robot), that error
//! and its SI value, when both wheels first rolled, fallbacks, and the solve time per step (median
//! over all steps, median over the warm steps, largest). Each case's run outputs are kept under
//! `<out>/<case>/` (`out` in the row), so that reports can link them.

use super::run::{run_closed_loop, summarize, write_run, RunOptions};
use super::{ocp_config, planner_settings, JobError};
use crate::model::{Units, NX};
use crate::mpc::metrics::median;
use crate::mpc::Planner;
use crate::report::{
    create_output_dir, write_csv_records, write_json, write_zoo_plot, ZooPlotData, ZooPoint,
};
use crate::scenario::{InputError, Scenario, Task, DEFAULT_BAND, DEFAULT_MIN_IN_BAND};
use crate::solver::{Silent, SolverStatus};
use rayon::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A floor of the zoo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Floor {
    /// Name, as in the table.
    pub name: &'static str,
    /// Static friction coefficient.
    pub mu_static: f64,
    /// Dynamic friction coefficient.
    pub mu_dynamic: f64,
}

/// The zoo's floors: dry, wet, icy.
pub const FLOORS: [Floor; 3] = [
    Floor {
        name: "dry",
        mu_static: 0.8,
        mu_dynamic: 0.7,
    },
    Floor {
        name: "wet",
        mu_static: 0.4,
        mu_dynamic: 0.3,
    },
    Floor {
        name: "icy",
        mu_static: 0.15,
        mu_dynamic: 0.1,
    },
];

/// A task of the zoo (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ZooTask {
    /// The paper's task 1: park at the origin from a wheel spin.
    Point,
    /// The paper's task 2: onto the line `y = 0` at speed `ℓ/τ`.
    Line,
}

impl ZooTask {
    /// Both tasks.
    pub const ALL: [ZooTask; 2] = [ZooTask::Point, ZooTask::Line];

    /// Name, as in the table.
    pub fn name(self) -> &'static str {
        match self {
            ZooTask::Point => "point",
            ZooTask::Line => "line",
        }
    }

    /// The task for a robot (its units) on a floor of dynamic friction `mu_dynamic`.
    pub fn task(self, units: &Units, wheel_radius: f64, mu_dynamic: f64) -> Task {
        let (l, w, v) = (units.length, units.rate(), units.velocity());
        let horizon = 8.0 * units.time * (0.6 / mu_dynamic).sqrt();
        let point = Task {
            initial_state: [0.0, 4.0 * l, 1.0, 0.0, 0.0, 0.0, w, w],
            target: [0.0; NX],
            free: [false; NX],
            horizon,
            intervals: 80,
            tolerance: 0.05,
            reference_source: None,
            reference: None,
            duration: None,
            band: DEFAULT_BAND,
            min_in_band: DEFAULT_MIN_IN_BAND,
        };
        match self {
            ZooTask::Point => point,
            ZooTask::Line => {
                let mut free = [false; NX];
                free[0] = true;
                let roll = -v / wheel_radius;
                Task {
                    initial_state: [0.0, l, 1.0, 0.0, 0.0, 0.0, -w, -2.0 * w],
                    target: [0.0, 0.0, 0.0, v, 0.0, 0.0, roll, roll],
                    free,
                    intervals: 50,
                    ..point
                }
            }
        }
    }
}

/// One case of the zoo: a robot on a floor with a task.
#[derive(Debug, Clone)]
pub struct ZooCase {
    /// The robot's name (its file's stem).
    pub robot: String,
    /// The floor.
    pub floor: Floor,
    /// The task.
    pub task: ZooTask,
    /// The scenario of the case.
    pub scenario: Scenario,
}

impl ZooCase {
    /// The case's name, `<robot>-<floor>-<task>` (its output folder).
    pub fn name(&self) -> String {
        format!("{}-{}-{}", self.robot, self.floor.name, self.task.name())
    }
}

/// One row of `zoo.csv` / `zoo.json`.
#[derive(Debug, Clone, Serialize)]
pub struct ZooRow {
    /// The robot (its file's stem).
    pub robot: String,
    /// The floor's name ([`FLOORS`]).
    pub floor: &'static str,
    /// `point` or `line`.
    pub task: &'static str,
    /// The floor's static friction coefficient.
    pub mu_static: f64,
    /// The floor's dynamic friction coefficient.
    pub mu_dynamic: f64,
    /// Open loop: the hard stage of the cold scheme (with its rescues) converged.
    pub converged: bool,
    /// Open loop: iterations of the cold scheme (all attempts).
    pub open_iterations: usize,
    /// Open loop: wall time of the cold scheme (ms).
    pub cold_ms: f64,
    /// Open loop: largest midpoint defect in SI rate units.
    pub open_max_defect: f64,
    /// Closed loop: final error in the robot's units at most 0.05.
    pub success: bool,
    /// Closed loop: `|z(T) − z_f|` in the robot's units.
    pub final_error: f64,
    /// Closed loop: the same in SI.
    pub final_error_si: f64,
    /// Closed loop: the later of the two wheels' first rolling times (s); `null` if one never rolled.
    pub first_roll: Option<f64>,
    /// Closed loop: steps that applied the fallback plan.
    pub fallbacks: usize,
    /// Closed loop: steps that ran more than the warm solve.
    pub cold_steps: usize,
    /// Closed loop: median solve time per step over all steps (ms).
    pub solve_ms_median: f64,
    /// Closed loop: median over the warm steps (ms).
    pub warm_ms_median: f64,
    /// Closed loop: largest solve time of a step (ms).
    pub solve_ms_max: f64,
    /// The case's run outputs, relative to `zoo.json`'s folder.
    pub out: String,
}

/// Options of the zoo.
#[derive(Debug, Clone)]
pub struct ZooOptions {
    /// The folder of robot scenarios. Default `scenarios/robots`.
    pub robots: PathBuf,
    /// Only robots whose name contains one of these (all when empty).
    pub only: Vec<String>,
    /// Parallel cases (1 keeps the timings clean). Default 1.
    pub jobs: std::num::NonZeroUsize,
    /// Figures of each case's closed loop. Default false.
    pub plots: bool,
}

impl Default for ZooOptions {
    fn default() -> Self {
        Self {
            robots: PathBuf::from("scenarios/robots"),
            only: Vec::new(),
            jobs: std::num::NonZeroUsize::MIN,
            plots: false,
        }
    }
}

/// The robot scenarios of a folder, by name, sorted.
pub fn load_robots(dir: &Path) -> Result<Vec<(String, Scenario)>, JobError> {
    let io = InputError::io("robot folder", dir);
    let mut robots = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        if path.extension().is_some_and(|e| e == "toml") {
            let name = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let scenario = Scenario::load(&path)?;
            scenario.require_two_wheeler("zoo")?;
            robots.push((name, scenario));
        }
    }
    if robots.is_empty() {
        return Err(InputError::Io {
            what: "robot folder",
            path: dir.to_owned(),
            source: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "no robot scenarios (*.toml)",
            ),
        }
        .into());
    }
    robots.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(robots)
}

/// Every case: each robot × floor × task.
pub fn cases(robots: &[(String, Scenario)]) -> Vec<ZooCase> {
    let mut out = Vec::new();
    for (robot, base) in robots {
        for floor in FLOORS {
            for task in ZooTask::ALL {
                let mut s = base.clone();
                s.robot.mu_static = floor.mu_static;
                s.robot.mu_dynamic = floor.mu_dynamic;
                s.plant = s.robot;
                let units = Units::of(&s.robot);
                s.task = task.task(&units, s.robot.wheel_radius, floor.mu_dynamic);
                let case = ZooCase {
                    robot: robot.clone(),
                    floor,
                    task,
                    scenario: s,
                };
                let mut case = case;
                case.scenario.name = case.name();
                out.push(case);
            }
        }
    }
    out
}

/// Runs one case: the open-loop solve, the closed loop, its outputs under `out/<case>/`.
pub fn run_case(case: &ZooCase, out: &Path, plots: bool) -> Result<ZooRow, JobError> {
    let s = &case.scenario;
    let settings = planner_settings(s);
    let mut planner = Planner::new(ocp_config(s), &settings)?;
    let t0 = Instant::now();
    let plan = planner.solve_cold(&settings, &mut Silent)?;
    let cold_ms = t0.elapsed().as_secs_f64() * 1e3;
    let closed = run_closed_loop(s, &mut Silent)?;
    let summary = summarize(s, &closed);
    let dir = out.join(case.name());
    write_run(s, &closed, &summary, &dir, RunOptions { plots })?;
    let units = Units::of(&s.robot);
    let z = units.state_to_unit(&summary.final_state);
    let zf = units.state_to_unit(&s.task.target);
    let final_error = (0..NX)
        .filter(|&i| !s.task.free[i])
        .map(|i| (z[i] - zf[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    let all: Vec<f64> = closed.steps.iter().map(|r| r.solve_ms).collect();
    let warm: Vec<f64> = closed
        .steps
        .iter()
        .filter(|r| !r.cold)
        .map(|r| r.solve_ms)
        .collect();
    let [a, b] = summary.first_rolling_time;
    Ok(ZooRow {
        robot: case.robot.clone(),
        floor: case.floor.name,
        task: case.task.name(),
        mu_static: case.floor.mu_static,
        mu_dynamic: case.floor.mu_dynamic,
        converged: plan.status() == SolverStatus::Converged,
        open_iterations: plan.result.iterations,
        cold_ms,
        open_max_defect: plan.max_defect,
        success: final_error <= 0.05,
        final_error,
        final_error_si: summary.final_error,
        first_roll: a.zip(b).map(|(a, b)| a.max(b)),
        fallbacks: summary.fallbacks,
        cold_steps: summary.cold_steps,
        solve_ms_median: median(&all),
        warm_ms_median: median(&warm),
        solve_ms_max: all.iter().copied().fold(0.0, f64::max),
        out: case.name(),
    })
}

/// Receives each finished case (progress reporting); the zoo itself never prints.
pub trait ZooObserver: Sync {
    /// Does nothing.
    fn case_done(&self, _row: &ZooRow, _done: usize, _total: usize) {}
}

impl ZooObserver for Silent {}

/// Runs every case of the robots in `options.robots` and writes `zoo.csv`, `zoo.json` (last) and
/// `zoo.png` into `out`.
pub fn zoo(
    options: &ZooOptions,
    out: &Path,
    observer: &dyn ZooObserver,
) -> Result<Vec<ZooRow>, JobError> {
    let mut robots = load_robots(&options.robots)?;
    if !options.only.is_empty() {
        robots.retain(|(name, _)| options.only.iter().any(|o| name.contains(o.as_str())));
    }
    let cases = cases(&robots);
    create_output_dir(out)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.jobs.get())
        .build()
        .map_err(|e| JobError::Invalid {
            field: "jobs",
            value: options.jobs.to_string(),
            reason: e.to_string(),
        })?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let rows: Result<Vec<ZooRow>, JobError> = pool.install(|| {
        cases
            .par_iter()
            .map(|c| {
                let row = run_case(c, out, options.plots)?;
                let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                observer.case_done(&row, n, cases.len());
                Ok(row)
            })
            .collect()
    });
    let rows = rows?;
    write_csv_records(&out.join("zoo.csv"), &rows)?;
    write_zoo_plot(&out.join("zoo.png"), &plot_data(&rows))?;
    write_json(&out.join("zoo.json"), &ZooJson { rows: &rows })?;
    Ok(rows)
}

/// What `zoo.png` shows of the rows.
fn plot_data(rows: &[ZooRow]) -> ZooPlotData {
    ZooPlotData {
        points: rows
            .iter()
            .map(|r| ZooPoint {
                robot: r.robot.clone(),
                case: format!("{} {}", r.floor, r.task),
                cold_ms: r.cold_ms,
                warm_ms: r.warm_ms_median,
                max_ms: r.solve_ms_max,
                success: r.success && r.converged && r.fallbacks == 0,
            })
            .collect(),
    }
}

/// The document `zoo.json`.
#[derive(Serialize)]
struct ZooJson<'a> {
    rows: &'a [ZooRow],
}

/// The rows as a fixed-width table, a header line first and a tally last.
pub fn format_table(rows: &[ZooRow]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<20} {:<4} {:<5} {:>4} {:>5} {:>8} {:>9} {:>4} {:>9} {:>6} {:>4} {:>8} {:>8} {:>8}",
        "robot",
        "floor",
        "task",
        "conv",
        "iters",
        "cold ms",
        "defect",
        "ok",
        "error",
        "roll s",
        "fall",
        "step med",
        "warm med",
        "step max"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:<20} {:<5} {:<5} {:>4} {:>5} {:>8.1} {:>9.1e} {:>4} {:>9.2e} {:>6} {:>4} {:>8.2} {:>8.2} {:>8.1}",
            r.robot,
            r.floor,
            r.task,
            if r.converged { "yes" } else { "NO" },
            r.open_iterations,
            r.cold_ms,
            r.open_max_defect,
            if r.success { "yes" } else { "NO" },
            r.final_error,
            r.first_roll.map_or("never".into(), |t| format!("{t:.3}")),
            r.fallbacks,
            r.solve_ms_median,
            r.warm_ms_median,
            r.solve_ms_max
        );
    }
    let good = rows.iter().filter(|r| r.converged).count();
    let ok = rows
        .iter()
        .filter(|r| r.success && r.fallbacks == 0)
        .count();
    let _ = writeln!(
        s,
        "open loop converged: {good}/{n}; closed loop succeeded without fallback: {ok}/{n}",
        n = rows.len()
    );
    s
}
