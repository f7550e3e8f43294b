//! `slipmpc.Scenario`: a validated scenario file (the Rust [`slipmpc::scenario::Scenario`]).
//!
//! Loaded from a file, from TOML text or from a nested dict shaped like the file (what `tomllib`
//! returns), always through the same parser and validation as the CLI, so an invalid value raises
//! `ValueError` with the CLI's message (file, dotted key, value, reason). The tables are readable
//! as dicts of the validated values (SI units; `[cost]` defaults resolved for the robot).

use crate::convert::{py_to_json, scenario_err, to_py};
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
}

#[pymethods]
impl PyScenario {
    /// Reads and validates a scenario file (TOML).
    ///
    /// Raises `OSError` if the file cannot be read and `ValueError` if it is invalid.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Ok(Self {
            inner: two_wheeler(Scenario::load(&path))?,
        })
    }

    /// Parses and validates scenario text (TOML). `path` names the text in error messages and
    /// gives the default name (its stem) when the text has no `name` key.
    #[staticmethod]
    #[pyo3(signature = (text, path = "scenario.toml"))]
    fn from_toml(text: &str, path: &str) -> PyResult<Self> {
        Ok(Self {
            inner: two_wheeler(Scenario::from_toml(text, Path::new(path)))?,
        })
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
        let z = crate::convert::state_from(state, "state")?;
        Ok(self.inner.task.terminal_error(&z))
    }

    /// The same in the robot's own units, `|(z − z_f)/s|` (the success measure: `tolerance`
    /// bounds it; equal to `terminal_error` for the paper's robot).
    fn terminal_error_units(&self, state: &Bound<'_, PyAny>) -> PyResult<f64> {
        let z = crate::convert::state_from(state, "state")?;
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

/// A loaded scenario whose robot the package supports: the paper's two-wheel `[robot]` keys
/// (a wheel list or a URDF is refused with a `ValueError` naming the layout, until the plant
/// and the optimiser are generalised).
fn two_wheeler(loaded: Result<Scenario, slipmpc::scenario::InputError>) -> PyResult<Scenario> {
    let scenario = loaded.map_err(scenario_err)?;
    scenario
        .require_two_wheeler("the Python package")
        .map_err(scenario_err)?;
    Ok(scenario)
}
