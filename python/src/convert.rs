//! Conversions between Rust values and Python objects, and the mapping of the library's errors to
//! Python exceptions.
//!
//! * JSON values (what the summaries serialise to) ⇄ Python `dict` / `list` / scalars;
//! * states: a float64 array (or any sequence) of `nx` finite numbers → `[f64; NX]`, with errors
//!   that name the expected length, the robot's state names and the component ([`Sizes`]);
//! * errors: bad input → `ValueError` carrying the Rust error's `Display` (the CLI's message);
//!   a missing or unreadable file → `OSError`; a plant that cannot continue → `RuntimeError`.

use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::Value;
use slipmpc::jobs::JobError;
use slipmpc::model::NX;
use slipmpc::scenario::layout::RobotSource;
use slipmpc::scenario::Scenario;
use slipmpc::scenario::InputError;
use slipmpc::sim::SimError;

/// A JSON value as a Python object (`null` → `None`; integers stay `int`).
pub fn json_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => PyFloat::new(py, n.as_f64().unwrap_or(f64::NAN)).into_any(),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| json_to_py(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// A serialisable Rust value as a Python object (through its JSON form).
pub fn to_py<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let value = serde_json::to_value(v).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    json_to_py(py, &value)
}

/// A Python object built of dicts (string keys), lists, tuples, strings, booleans and numbers as a
/// JSON value; `what` names the position in errors (e.g. `task.horizon`).
pub fn py_to_json(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Value> {
    if obj.is_none() {
        return Err(PyValueError::new_err(format!(
            "`{what}`: None has no TOML equivalent; leave the key out"
        )));
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if obj.is_instance_of::<PyInt>() {
        let i: i64 = obj.extract()?;
        return Ok(Value::from(i));
    }
    if obj.is_instance_of::<PyFloat>() {
        let f: f64 = obj.extract()?;
        return serde_json::Number::from_f64(f)
            .map(Value::Number)
            .ok_or_else(|| {
                PyValueError::new_err(format!("`{what}` = {f}: must be a finite number"))
            });
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.to_str()?.to_owned()));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut m = serde_json::Map::new();
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| PyTypeError::new_err(format!("`{what}`: keys must be strings")))?;
            let path = if what.is_empty() {
                key.clone()
            } else {
                format!("{what}.{key}")
            };
            m.insert(key, py_to_json(&v, &path)?);
        }
        return Ok(Value::Object(m));
    }
    if obj.is_instance_of::<PyList>()
        || obj.is_instance_of::<PyTuple>()
        || obj.hasattr("__array__")?
    {
        let items: Vec<Bound<'_, PyAny>> = obj.try_iter()?.collect::<PyResult<_>>()?;
        let values = items
            .iter()
            .enumerate()
            .map(|(i, x)| py_to_json(x, &format!("{what}[{i}]")))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(Value::Array(values));
    }
    if let Ok(f) = obj.extract::<f64>() {
        // numpy scalars and other float-like objects.
        return py_to_json(&PyFloat::new(obj.py(), f).into_any(), what);
    }
    Err(PyTypeError::new_err(format!(
        "`{what}`: cannot use a value of type {} in a scenario",
        obj.get_type().name()?
    )))
}

/// The sizes and names of a scenario's robot: its states, controls, motors and contacts (the
/// paper's robot keeps the names `x … w1 w2`, `alpha u1 u2`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Sizes {
    /// One per state component (`nx` of them).
    pub states: Vec<String>,
    /// One per control (`nu` of them): the brake channels' `alpha`, then the motors' torques.
    pub controls: Vec<String>,
    /// The motors (one torque each in a phase).
    pub motors: Vec<String>,
    /// The wheel contacts, in the robot's contact order.
    pub wheels: Vec<String>,
    /// Every contact (wheels and casters), in the robot's order.
    pub contacts: Vec<String>,
}

impl Sizes {
    /// The sizes of `scenario`'s robot (`[robot]`, its layout's names).
    pub fn of(scenario: &Scenario) -> Self {
        let r = &scenario.layout.model;
        let names = slipmpc::report::schema::ColumnNames::of(
            r,
            scenario.layout.source == RobotSource::TwoWheel,
        );
        let paper = scenario.layout.source == RobotSource::TwoWheel;
        let controls = if paper {
            let mut c = vec!["alpha".to_owned()];
            c.extend(names.torques.iter().cloned());
            c
        } else {
            r.control_names()
        };
        Self {
            states: names.states,
            controls,
            motors: r.motors.iter().map(|m| m.name.clone()).collect(),
            wheels: names
                .wheels
                .iter()
                .map(|&i| r.contacts[i].name.clone())
                .collect(),
            contacts: r.contacts.iter().map(|c| c.name.clone()).collect(),
        }
    }

    /// `nx`.
    pub fn nx(&self) -> usize {
        self.states.len()
    }

    /// `nu`.
    pub fn nu(&self) -> usize {
        self.controls.len()
    }

    /// A state: a float64 array or a sequence of `nx` finite numbers; `what` names it in errors.
    pub fn state(&self, obj: &Bound<'_, PyAny>, what: &str) -> PyResult<[f64; NX]> {
        let nx = self.nx();
        let expected = || format!("{nx} numbers ({})", self.states.join(" "));
        let mut z = [0.0; NX];
        if nx != NX {
            return Err(PyValueError::new_err(format!(
                "{what}: a robot of {nx} states is not supported yet (the package's states have {NX})"
            )));
        }
        if let Ok(a) = obj.cast::<PyArray1<f64>>() {
            // Fast path: no intermediate list.
            if a.len() != nx {
                return Err(self.length_err(what, a.len()));
            }
            let ro = a.try_readonly()?;
            match ro.as_slice() {
                Ok(s) => z.copy_from_slice(s),
                Err(_) => {
                    for (zi, v) in z.iter_mut().zip(ro.as_array().iter()) {
                        *zi = *v;
                    }
                }
            }
        } else {
            if obj.is_instance_of::<PyString>() {
                return Err(PyTypeError::new_err(format!(
                    "{what} must be {}, not a string",
                    expected()
                )));
            }
            let v: Vec<f64> = obj.extract().map_err(|_| {
                PyTypeError::new_err(format!(
                    "{what} must be a float64 array or a sequence of {}, got {}",
                    expected(),
                    obj.get_type()
                        .name()
                        .map(|n| n.to_string())
                        .unwrap_or_default()
                ))
            })?;
            if v.len() != nx {
                return Err(self.length_err(what, v.len()));
            }
            z.copy_from_slice(&v);
        }
        if let Some(i) = z.iter().position(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "{what}[{i}] ({}) = {} is not finite",
                self.states[i], z[i]
            )));
        }
        Ok(z)
    }

    fn length_err(&self, what: &str, n: usize) -> PyErr {
        PyValueError::new_err(format!(
            "{what} must have {} components ({}), got {n}",
            self.nx(),
            self.states.join(" ")
        ))
    }
}

/// A finite float argument.
pub fn finite(value: f64, what: &str) -> PyResult<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(PyValueError::new_err(format!(
            "{what} = {value} is not finite"
        )))
    }
}

/// A scenario error as the CLI reports it: `OSError` for a file that cannot be read, else
/// `ValueError`.
pub fn scenario_err(e: InputError) -> PyErr {
    match e {
        InputError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// A plant error: bad input or parameters → `ValueError`; a run that cannot continue (non-finite
/// state, step underflow, too many steps, Zeno behaviour) → `RuntimeError`.
pub fn sim_err(e: SimError) -> PyErr {
    match e {
        SimError::Params(_)
        | SimError::InvalidSettings { .. }
        | SimError::InvalidInput(_)
        | SimError::InvalidRobot { .. }
        | SimError::InvalidState { .. } => PyValueError::new_err(e.to_string()),
        _ => PyRuntimeError::new_err(format!("plant: {e}")),
    }
}

/// A job error: the scenario's, an option's or the problem's (bad input) → `ValueError`; an
/// unwritable output → `OSError`; the plant's or the loop's → `RuntimeError`. The message is the
/// CLI's.
pub fn job_err(e: JobError) -> PyErr {
    match e {
        JobError::Input(e) => scenario_err(e),
        JobError::Report(_) => PyOSError::new_err(e.to_string()),
        JobError::Sim(s) => sim_err(s),
        JobError::Mpc(_) => PyRuntimeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}
