//! A run's outputs, read and checked for the run page: `summary.json` and `trajectory.csv`
//! (required), `events.csv`, `plans.csv` and `reference.csv` (each drawn when present).
//!
//! Geometry comes from `summary.json`: the contacts of its `layout` (schema 2: each wheel drawn
//! at its position with its radius and heading, each caster as a circle), else two wheels at
//! `y = ∓half_track` of radius `wheel_radius` from its `plant` (schema 1, the paper's robot).
//! Series go to the page column by column; non-finite numbers become `null`.

use super::input::{input_err, read_json, CsvTable};
use crate::report::ReportError;
use serde::Serialize;
use std::path::Path;

/// The robot's geometry (m): its contacts (for the paper's robot, wheels at body
/// `y = ∓half_track`, each `2 wheel_radius` long).
#[derive(Debug, Clone, Serialize)]
pub struct Geometry {
    /// `L`: half the wheel track (m).
    pub half_track: f64,
    /// `r`: the wheel radius (m).
    pub wheel_radius: f64,
    /// The contacts, in the robot's order.
    pub contacts: Vec<ContactShape>,
}

/// One contact as the top view draws it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactShape {
    /// Its name.
    pub name: String,
    /// A caster (a circle; load, no tangential force) rather than a wheel (a rectangle).
    pub caster: bool,
    /// `(a, b)` from the CoM, body frame (m).
    pub position: [f64; 2],
    /// The wheel's radius (m; casters: 0, drawn schematically).
    pub radius: f64,
    /// The wheel plane's heading (rad).
    pub heading: f64,
    /// Index of the wheel's spin DOF (its state `w1`, `w2`, …).
    pub dof: usize,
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
    let (half_track, wheel_radius) = (field("half_track")?, field("wheel_radius")?);
    let contacts = match summary.get("layout") {
        Some(layout) => layout_contacts(path, layout)?,
        None => [(-half_track, "1", 0), (half_track, "2", 1)]
            .map(|(b, name, dof)| ContactShape {
                name: name.to_owned(),
                caster: false,
                position: [0.0, b],
                radius: wheel_radius,
                heading: 0.0,
                dof,
            })
            .to_vec(),
    };
    Ok(Geometry {
        half_track,
        wheel_radius,
        contacts,
    })
}

/// The contacts of `summary.json`'s `layout` (the `slipmpc robot` document).
fn layout_contacts(
    path: &Path,
    layout: &serde_json::Value,
) -> Result<Vec<ContactShape>, ReportError> {
    let bad = |what: String, v: &serde_json::Value| {
        input_err(
            path,
            format!("`layout.{what}` = {v}: not a contact of `slipmpc robot`"),
        )
    };
    let dofs: Vec<&str> = layout["dofs"]
        .as_array()
        .map(|d| d.iter().filter_map(|x| x["name"].as_str()).collect())
        .unwrap_or_default();
    let contacts = layout["contacts"]
        .as_array()
        .ok_or_else(|| bad("contacts".into(), &layout["contacts"]))?;
    let number = |c: &serde_json::Value, i: usize, key: &str| -> Result<f64, ReportError> {
        c[key]
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| bad(format!("contacts[{i}].{key}"), &c[key]))
    };
    let mut out = Vec::with_capacity(contacts.len());
    for (i, c) in contacts.iter().enumerate() {
        let caster = match c["kind"].as_str() {
            Some("wheel") => false,
            Some("caster") => true,
            _ => return Err(bad(format!("contacts[{i}].kind"), &c["kind"])),
        };
        let position = match c["position"].as_array().map(|p| p.as_slice()) {
            Some([a, b]) => match (a.as_f64(), b.as_f64()) {
                (Some(a), Some(b)) if a.is_finite() && b.is_finite() => [a, b],
                _ => return Err(bad(format!("contacts[{i}].position"), &c["position"])),
            },
            _ => return Err(bad(format!("contacts[{i}].position"), &c["position"])),
        };
        let (radius, heading, dof) = if caster {
            (0.0, 0.0, 0)
        } else {
            let dof = c["dof"]
                .as_str()
                .and_then(|d| dofs.iter().position(|x| *x == d))
                .ok_or_else(|| bad(format!("contacts[{i}].dof"), &c["dof"]))?;
            let radius = number(c, i, "radius")?;
            if radius <= 0.0 {
                return Err(bad(format!("contacts[{i}].radius"), &c["radius"]));
            }
            (radius, number(c, i, "heading")?, dof)
        };
        out.push(ContactShape {
            name: c["name"].as_str().unwrap_or_default().to_owned(),
            caster,
            position,
            radius,
            heading,
            dof,
        });
    }
    Ok(out)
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
