//! A run's outputs, read and checked for the run page: `summary.json` and `trajectory.csv`
//! (required), `events.csv`, `plans.csv` and `reference.csv` (each drawn when present).
//!
//! Geometry comes from `summary.json`'s `plant` (`half_track`, `wheel_radius`). Series go to the
//! page column by column; non-finite numbers become `null`.

use super::input::{input_err, read_json, CsvTable};
use crate::report::ReportError;
use serde::Serialize;
use std::path::Path;

/// The robot's geometry (m): wheels at body `y = ±half_track`, each `2 wheel_radius` long.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Geometry {
    /// `L`: half the wheel track (m).
    pub half_track: f64,
    /// `r`: the wheel radius (m).
    pub wheel_radius: f64,
}

/// `trajectory.csv` by columns; modes as 1 (rolling) / 0 (sliding), the brake as 1 (on) / 0.
#[derive(Debug, Clone, Serialize)]
pub struct Trajectory {
    /// Time (s).
    pub t: Vec<f64>,
    /// `x` (m).
    pub x: Vec<f64>,
    /// `y` (m).
    pub y: Vec<f64>,
    /// `θ` (rad).
    pub theta: Vec<f64>,
    /// `vx` (m/s).
    pub vx: Vec<f64>,
    /// `vy` (m/s).
    pub vy: Vec<f64>,
    /// `ω` (rad/s).
    pub omega: Vec<f64>,
    /// `w1` (rad/s).
    pub w1: Vec<f64>,
    /// `w2` (rad/s).
    pub w2: Vec<f64>,
    /// Wheel 1's mode: 1 rolling, 0 sliding.
    pub mode1: Vec<u8>,
    /// Wheel 2's mode: 1 rolling, 0 sliding.
    pub mode2: Vec<u8>,
    /// Motor torque of wheel 1 (N m).
    pub u1: Vec<f64>,
    /// Motor torque of wheel 2 (N m).
    pub u2: Vec<f64>,
    /// The step's relaxed brake input (absent in plant-only outputs).
    pub alpha: Option<Vec<f64>>,
    /// The brake: 1 on, 0 off.
    pub brake: Vec<u8>,
}

/// One line of `events.csv`.
#[derive(Debug, Clone, Serialize)]
pub struct Event {
    /// Time (s).
    pub t: f64,
    /// Wheel 1 or 2.
    pub wheel: u8,
    /// The mode before.
    pub from: String,
    /// The mode after.
    pub to: String,
}

/// The predicted poses of one MPC step (`plans.csv` rows with this `k`, ordered by node `j`).
#[derive(Debug, Clone, Serialize)]
pub struct Plan {
    /// The MPC step.
    pub k: usize,
    /// The step's start (s): the plan is in force from here to the next plan's start.
    pub t: f64,
    /// Predicted `x` per node (m).
    pub x: Vec<f64>,
    /// Predicted `y` per node (m).
    pub y: Vec<f64>,
    /// Predicted `θ` per node (rad).
    pub theta: Vec<f64>,
}

/// `reference.csv` of a tracking run.
#[derive(Debug, Clone, Serialize)]
pub struct Reference {
    /// Time (s).
    pub t: Vec<f64>,
    /// Reference `x` (m).
    pub x: Vec<f64>,
    /// Reference `y` (m).
    pub y: Vec<f64>,
    /// Reference `θ` (rad).
    pub theta: Vec<f64>,
}

/// Everything the run page shows besides the summary (which is inlined as written).
#[derive(Debug, Clone, Serialize)]
pub struct RunPage {
    /// The page's title (the scenario).
    pub title: String,
    /// The robot's size, to scale.
    pub geometry: Geometry,
    /// The plant's log.
    pub trajectory: Trajectory,
    /// Mode changes.
    pub events: Vec<Event>,
    /// Each step's plan (`plans.csv`), when present.
    pub plans: Option<Vec<Plan>>,
    /// The tracking reference (`reference.csv`), when present.
    pub reference: Option<Reference>,
}

/// A run's outputs as read from its folder.
pub struct RunInput {
    /// What the page shows.
    pub page: RunPage,
    /// `summary.json` as written (inlined verbatim, so its key order is kept).
    pub summary_json: String,
}

fn mode_code(s: &str) -> Option<u8> {
    match s {
        "rolling" => Some(1),
        "sliding" => Some(0),
        _ => None,
    }
}

fn flag_code(s: &str) -> Option<u8> {
    match s {
        "1" | "true" => Some(1),
        "0" | "false" => Some(0),
        _ => None,
    }
}

/// Checks that `t` is finite and non-decreasing (`what` names the column for the error).
fn check_times(table: &CsvTable, t: &[f64], what: &str) -> Result<(), ReportError> {
    for i in 0..t.len() {
        if !t[i].is_finite() {
            return Err(table.value_err(i, what, "is not a finite time"));
        }
        if i > 0 && t[i] < t[i - 1] {
            return Err(table.value_err(i, what, "is earlier than the line before"));
        }
    }
    Ok(())
}

/// The values of column `name`, each finite (a pose the page must draw).
fn finite(table: &CsvTable, name: &str) -> Result<Vec<f64>, ReportError> {
    let v = table.numbers(name)?;
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(table.value_err(i, name, "is not finite")),
        None => Ok(v),
    }
}

/// Reads `trajectory.csv`.
pub fn read_trajectory(path: &Path) -> Result<Trajectory, ReportError> {
    let table = CsvTable::read(path)?;
    if table.rows.is_empty() {
        return Err(input_err(path, "no samples"));
    }
    let t = table.numbers("t")?;
    check_times(&table, &t, "t")?;
    let alpha = match table.column("alpha") {
        Ok(_) => Some(table.numbers("alpha")?),
        Err(_) => None,
    };
    Ok(Trajectory {
        t,
        x: finite(&table, "x")?,
        y: finite(&table, "y")?,
        theta: finite(&table, "theta")?,
        vx: table.numbers("vx")?,
        vy: table.numbers("vy")?,
        omega: table.numbers("omega")?,
        w1: table.numbers("w1")?,
        w2: table.numbers("w2")?,
        mode1: table.coded("mode1", "`rolling` or `sliding`", mode_code)?,
        mode2: table.coded("mode2", "`rolling` or `sliding`", mode_code)?,
        u1: table.numbers("u1")?,
        u2: table.numbers("u2")?,
        alpha,
        brake: table.coded("brake", "0 or 1", flag_code)?,
    })
}

/// Reads `events.csv`.
fn read_events(path: &Path) -> Result<Vec<Event>, ReportError> {
    let table = CsvTable::read(path)?;
    let t = table.numbers("t")?;
    let wheel = table.coded("wheel", "1 or 2", |s| {
        s.parse::<u8>().ok().filter(|w| (1..=2).contains(w))
    })?;
    let text = |name: &str| -> Result<Vec<String>, ReportError> {
        table.coded(name, "a mode", |s| mode_code(s).map(|_| s.to_owned()))
    };
    let (from, to) = (text("from")?, text("to")?);
    Ok((0..t.len())
        .map(|i| Event {
            t: t[i],
            wheel: wheel[i],
            from: from[i].clone(),
            to: to[i].clone(),
        })
        .collect())
}

/// Reads `plans.csv` (`k, t, j, x, y, theta`), grouped by step and ordered by step start and node.
fn read_plans(path: &Path) -> Result<Vec<Plan>, ReportError> {
    let table = CsvTable::read(path)?;
    let k = table.coded("k", "a step index", |s| s.parse::<usize>().ok())?;
    let (t, j) = (table.numbers("t")?, table.numbers("j")?);
    let (x, y, theta) = (
        table.numbers("x")?,
        table.numbers("y")?,
        table.numbers("theta")?,
    );
    let mut order: Vec<usize> = (0..k.len()).collect();
    order.sort_by(|&a, &b| t[a].total_cmp(&t[b]).then(j[a].total_cmp(&j[b])));
    let mut plans: Vec<Plan> = Vec::new();
    for i in order {
        if !t[i].is_finite() {
            return Err(table.value_err(i, "t", "is not a finite time"));
        }
        match plans.last_mut() {
            Some(p) if p.k == k[i] => {}
            Some(p) if p.t == t[i] => {
                return Err(table.value_err(i, "k", "starts at the time of another step"));
            }
            _ => plans.push(Plan {
                k: k[i],
                t: t[i],
                x: Vec::new(),
                y: Vec::new(),
                theta: Vec::new(),
            }),
        }
        let p = plans.last_mut().expect("pushed above");
        p.x.push(x[i]);
        p.y.push(y[i]);
        p.theta.push(theta[i]);
    }
    Ok(plans)
}

/// Reads `reference.csv` (`t, x, y, theta`).
fn read_reference(path: &Path) -> Result<Reference, ReportError> {
    let table = CsvTable::read(path)?;
    if table.rows.is_empty() {
        return Err(input_err(path, "no samples"));
    }
    let t = table.numbers("t")?;
    check_times(&table, &t, "t")?;
    Ok(Reference {
        t,
        x: table.numbers("x")?,
        y: table.numbers("y")?,
        theta: table.numbers("theta")?,
    })
}

/// The geometry from `summary.json`'s `plant`.
fn geometry(path: &Path, summary: &serde_json::Value) -> Result<Geometry, ReportError> {
    let field = |name: &str| -> Result<f64, ReportError> {
        let v = &summary["plant"][name];
        match v.as_f64() {
            Some(x) if x.is_finite() && x > 0.0 => Ok(x),
            Some(_) => Err(input_err(
                path,
                format!("`plant.{name}` = {v} is not positive"),
            )),
            None => Err(input_err(
                path,
                format!(
                    "no number `plant.{name}` (the robot's geometry; written by `slipmpc run` \
                     since the report exists: run again)"
                ),
            )),
        }
    };
    Ok(Geometry {
        half_track: field("half_track")?,
        wheel_radius: field("wheel_radius")?,
    })
}

/// Reads `path` with `read` if the file exists.
fn optional<T>(
    path: &Path,
    read: impl Fn(&Path) -> Result<T, ReportError>,
) -> Result<Option<T>, ReportError> {
    if path.exists() {
        read(path).map(Some)
    } else {
        Ok(None)
    }
}

/// Reads the outputs of a run in `dir`.
pub fn read_run(dir: &Path) -> Result<RunInput, ReportError> {
    let summary_path = dir.join("summary.json");
    let (summary_json, summary) = read_json(&summary_path)?;
    let geometry = geometry(&summary_path, &summary)?;
    let trajectory = read_trajectory(&dir.join("trajectory.csv"))?;
    let title = summary["scenario"]
        .as_str()
        .map(str::to_owned)
        .unwrap_or_else(|| dir.display().to_string());
    let page = RunPage {
        title,
        geometry,
        trajectory,
        events: optional(&dir.join("events.csv"), read_events)?.unwrap_or_default(),
        plans: optional(&dir.join("plans.csv"), read_plans)?,
        reference: optional(&dir.join("reference.csv"), read_reference)?,
    };
    Ok(RunInput { page, summary_json })
}

/// Whether `dir` holds a run's outputs (a `summary.json` and a `trajectory.csv`).
pub fn has_run_outputs(dir: &Path) -> bool {
    dir.join("summary.json").is_file() && dir.join("trajectory.csv").is_file()
}
