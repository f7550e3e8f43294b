//! `[plant] robot = "file.toml"`: the plant simulates another robot than the controller's model.
//!
//! The controller plans with `[robot]`; the plant integrates the robot of the named file (a robot
//! or scenario file: its `[robot]` table, any of the three ways to give a robot, e.g.
//! `scenarios/robots/wheelset/husky.toml`), on the scenario's floor. So a controller built on the
//! two-wheel equivalent (`scenarios/robots/husky.toml`) can drive the four-wheel skid-steer.
//!
//! The algorithm:
//! 1. the path is relative to the scenario's folder; the file is read and its `[robot]` table
//!    parsed as a scenario's ([`super::layout::parse`]);
//! 2. its sizes must be the controller's: `nx` and `nu` of its model against `[robot]`'s, else an
//!    error naming `plant.robot`, the file and both sizes;
//! 3. the floor: `[plant] mu_static` / `mu_dynamic` when given, else `[robot]`'s (the floor is
//!    the scenario's, not the robot file's); no other `[plant]` key may be given with `robot`
//!    (the robot itself is the file's).

use super::input::{self, InputError, Invalid};
use super::layout::{self, RobotLayout};
use crate::model::Params;
use std::path::Path;

/// The `[plant]` keys that may accompany `robot`.
const FLOOR_KEYS: [&str; 2] = ["mu_static", "mu_dynamic"];

/// The plant's parameters and layout for `[plant] robot = file` (module docs). `model` is the
/// controller's (`[robot]`'s parameters and layout), `plant_table` the rest of `[plant]`,
/// `scenario` the scenario file (errors name it or the robot file).
pub fn load(
    file: &toml::Value,
    plant_table: &toml::Table,
    model: (&Params, &RobotLayout),
    scenario: &Path,
) -> Result<(Params, RobotLayout), InputError> {
    let bad = |value: String, reason: String| Invalid::new("plant.robot", value, reason);
    let Some(name) = file.as_str() else {
        return Err(
            bad(file.to_string(), "a robot file's path (a string)".into()).into_error(scenario),
        );
    };
    if let Some((k, v)) = plant_table
        .iter()
        .find(|(k, _)| !FLOOR_KEYS.contains(&k.as_str()))
    {
        return Err(Invalid::new(
            format!("plant.{k}"),
            v,
            "with `[plant] robot` [plant] may set mu_static and mu_dynamic only (the plant's \
             robot is the file's)",
        )
        .into_error(scenario));
    }
    let path = scenario.parent().unwrap_or(Path::new("")).join(name);
    let text = input::read("plant robot file", &path)?;
    let mut table: toml::Table = input::parse_toml(&text, &path)?;
    let Some(toml::Value::Table(robot)) = table.remove("robot") else {
        return Err(
            bad(name.to_owned(), "the file has no [robot] table".into()).into_error(scenario)
        );
    };
    let (params, mut plant) = layout::parse(robot, &path)?;
    plant.model.name = input::default_name(&path);
    let (want, got) = (model.1.model.clone(), &plant.model);
    if (got.nx(), got.nu()) != (want.nx(), want.nu()) {
        return Err(bad(
            format!("{name} (nx = {}, nu = {})", got.nx(), got.nu()),
            format!(
                "the plant's robot must have the controller's sizes (nx = {}, nu = {})",
                want.nx(),
                want.nu()
            ),
        )
        .into_error(scenario));
    }
    let mu = |key: &str, default: f64| -> Result<f64, InputError> {
        match plant_table.get(key) {
            None => Ok(default),
            Some(v) => v
                .as_float()
                .or(v.as_integer().map(|i| i as f64))
                .ok_or_else(|| {
                    Invalid::new(format!("plant.{key}"), v, "a number").into_error(scenario)
                }),
        }
    };
    let plant_params = Params {
        mu_static: mu("mu_static", model.0.mu_static)?,
        mu_dynamic: mu("mu_dynamic", model.0.mu_dynamic)?,
        ..params
    };
    plant_params
        .validate()
        .map_err(|e| Invalid::new("plant.robot", name, e.to_string()).into_error(scenario))?;
    Ok((plant_params, plant))
}
