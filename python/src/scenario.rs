//! `slipmpc.Scenario`: a validated scenario file (the Rust [`slipmpc::scenario::Scenario`]).
//!
//! Loaded from a file, from TOML text or from a nested dict shaped like the file (what `tomllib`
//! returns), always through the same parser and validation as the CLI, so an invalid value raises
//! `ValueError` with the CLI's message (file, dotted key, value, reason). The tables are readable
//! as dicts of the validated values (SI units; `[cost]` defaults resolved for the robot).

use crate::convert::{py_to_json, scenario_err, to_py, Sizes};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use slipmpc::scenario::Scenario;
use std::path::{Path, PathBuf};

/// A validated scenario: the robot, the task, the cost, the real plant, the closed loop's settings
/// and the disturbances.
///
/// Build it with `Scenario.load(path)`, `Scenario.from_toml(text)` or `Scenario.from_dict(d)`.
/// Invalid input raises `ValueError` naming the key and the value, as the `slipmpc` CLI does.
#[pyclass(name = "Scenario", module = "slipmpc", frozen)]
#[derive(Clone)]
pub struct PyScenario {
    pub inner: Scenario,
    /// The robot's sizes and names.
    pub sizes: Sizes,
}

impl PyScenario {
    /// The scenario `loaded`, or its error as the CLI reports it.
    fn of(loaded: Result<Scenario, slipmpc::scenario::InputError>) -> PyResult<Self> {
        let inner = loaded.map_err(scenario_err)?;
        Ok(Self {
            sizes: Sizes::of(&inner),
            inner,
        })
    }
}

#[pymethods]
impl PyScenario {
    /// Reads and validates a scenario file (TOML).
    ///
    /// Raises `OSError` if the file cannot be read and `ValueError` if it is invalid.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Self::of(Scenario::load(&path))
    }

    /// Parses and validates scenario text (TOML). `path` names the text in error messages and
    /// gives the default name (its stem) when the text has no `name` key.
    #[staticmethod]
    #[pyo3(signature = (text, path = "scenario.toml"))]
    fn from_toml(text: &str, path: &str) -> PyResult<Self> {
        Self::of(Scenario::from_toml(text, Path::new(path)))
    }

    /// Validates a scenario given as a nested dict shaped like the file, e.g. what
    /// `tomllib.load` returns, possibly edited: `d["mpc"] = {"adapt_friction": True}`.
    #[staticmethod]
    #[pyo3(signature = (table, path = "scenario.toml"))]
    fn from_dict(table: &Bound<'_, PyDict>, path: &str) -> PyResult<Self> {
        let json = py_to_json(table.as_any(), "")?;
        let value = toml::Value::try_from(json)
            .map_err(|e| PyValueError::new_err(format!("{path}: {e}")))?;
        let text =
            toml::to_string(&value).map_err(|e| PyValueError::new_err(format!("{path}: {e}")))?;
        Self::from_toml(&text, path)
    }

    /// The scenario's name (a folder name).
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// The file it came from (or the `path` given to `from_toml` / `from_dict`).
    #[getter]
    fn source(&self) -> String {
        self.inner.source.display().to_string()
    }

    /// The robot's state names (`nx` of them): `x y theta vx vy omega` and a spin rate per spin
    /// DOF (the paper's robot: `w1 w2`; a wheel set: `w_<dof>`).
    #[getter]
    fn state_names(&self) -> Vec<String> {
        self.sizes.states.clone()
    }

    /// The robot's control names (`nu` of them): the brake channels' duty, then the motors'
    /// torques (the paper's robot: `alpha u1 u2`; a wheel set: `alpha_<brake> u_<motor>…`).
    #[getter]
    fn control_names(&self) -> Vec<String> {
        self.sizes.controls.clone()
    }

    /// The names of the robot's wheel contacts, in its contact order (the paper's: `1`, `2`).
    #[getter]
    fn wheel_names(&self) -> Vec<String> {
        self.sizes.wheels.clone()
    }

    /// The names of every contact (wheels and casters), in the robot's order.
    #[getter]
    fn contact_names(&self) -> Vec<String> {
        self.sizes.contacts.clone()
    }

    /// The number of states.
    #[getter]
    fn nx(&self) -> usize {
        self.sizes.nx()
    }

    /// The number of controls.
    #[getter]
    fn nu(&self) -> usize {
        self.sizes.nu()
    }

    /// The plant's robot as `slipmpc robot` describes it (`robot.json`'s dict: mass, yaw inertia,
    /// CoM, contacts with names, positions, radii, headings, static loads, spin DOFs, motors,
    /// brakes, floor), `[robot]` overridden by `[plant]`.
    #[getter]
    fn layout<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let layout = slipmpc::jobs::robot::plant_layout(&self.inner);
        to_py(py, &slipmpc::jobs::robot::describe(&layout))
    }

    /// `[robot]`: the model the controller plans with (dict, SI).
    #[getter]
    fn robot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.robot)
    }

    /// The real robot the plant simulates: `[robot]` overridden by `[plant]` (dict, SI).
    #[getter]
    fn plant<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.plant)
    }

    /// `[task]`: initial_state, target, free (8 booleans), horizon, intervals, tolerance.
    #[getter]
    fn task<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.task)
    }

    /// `[cost]`, with the defaults resolved for the robot (SI).
    #[getter]
    fn cost<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.cost)
    }

    /// `[mpc]`: realization, warm_start, guard_ratio, adapt_friction, friction_margin.
    #[getter]
    fn mpc<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.mpc)
    }

    /// `[disturbance]`: seed, noise, push, patch.
    #[getter]
    fn disturbance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.disturbance)
    }

    /// The controller's interval `h = T / N` (s).
    #[getter]
    fn step(&self) -> f64 {
        self.inner.task.step()
    }

    /// `|z − z_f|` over the task's non-free components (SI).
    fn terminal_error(&self, state: &Bound<'_, PyAny>) -> PyResult<f64> {
        let z = self.sizes.state(state, "state")?;
        Ok(self.inner.task.terminal_error(&z))
    }

    /// The same in the robot's own units, `|(z − z_f)/s|` (the success measure: `tolerance`
    /// bounds it; equal to `terminal_error` for the paper's robot).
    fn terminal_error_units(&self, state: &Bound<'_, PyAny>) -> PyResult<f64> {
        let z = self.sizes.state(state, "state")?;
        Ok(self.inner.task.terminal_error_units(&z, &self.inner.robot))
    }

    /// The whole validated scenario as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner)
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, source={:?})",
            self.inner.name,
            self.inner.source.display().to_string()
        )
    }
}
