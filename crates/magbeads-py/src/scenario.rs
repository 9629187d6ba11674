//! `magbeads.Scenario`: a resolved scenario, loaded and changed by the command line's rules.

use crate::errors::scenario_error;
use magbeads_core::scenario::limits::memory_limit_bytes;
use magbeads_core::scenario::{self, DEFAULT_TOML};
use pyo3::exceptions::{PyKeyError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// A scenario: the chip, the beads, the flow, the run. Every value is resolved (the defaults
/// written out) and in SI units; the keys are those of `magbeads scenario --print-default`.
///
/// Example:
///     >>> import magbeads
///     >>> s = magbeads.Scenario.default()
///     >>> s.set("channel.width_m", 1e-3)
///     >>> s["channel.width_m"]
///     0.001
#[pyclass(module = "magbeads")]
#[derive(Clone)]
pub struct Scenario {
    /// The validated scenario.
    pub inner: scenario::Scenario,
    /// Where it came from, for messages.
    origin: String,
}

impl Scenario {
    /// The binding's wrapper of a resolved scenario.
    pub fn wrap(inner: scenario::Scenario) -> Scenario {
        Scenario {
            inner,
            origin: "simulation".into(),
        }
    }

    /// The scenario of `text` from `origin`, validated.
    fn parse(text: &str, origin: &str, overrides: &[String]) -> PyResult<Scenario> {
        let inner = scenario::load(text, origin, overrides).map_err(scenario_error)?;
        Ok(Scenario {
            inner,
            origin: origin.to_string(),
        })
    }
}

/// A Python value as the right-hand side of `--set KEY=VALUE`: a string as it is (the command
/// line's rule: a TOML value if it parses as one, else a string), numbers, booleans, lists,
/// tuples and dicts as TOML literals.
fn toml_literal(value: &Bound<'_, PyAny>) -> PyResult<String> {
    if value.is_instance_of::<PyBool>() {
        return Ok(value.extract::<bool>()?.to_string());
    }
    if value.is_instance_of::<PyInt>() {
        return Ok(value.extract::<i64>()?.to_string());
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(format!("{:e}", value.extract::<f64>()?));
    }
    if value.is_instance_of::<PyString>() {
        return value.extract::<String>();
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items: PyResult<Vec<String>> = value.try_iter()?.map(|v| quoted(&v?)).collect();
        return Ok(format!("[{}]", items?.join(", ")));
    }
    if let Ok(d) = value.downcast::<PyDict>() {
        let items: PyResult<Vec<String>> = d
            .iter()
            .map(|(k, v)| Ok(format!("{} = {}", k.extract::<String>()?, quoted(&v)?)))
            .collect();
        return Ok(format!("{{ {} }}", items?.join(", ")));
    }
    if let Ok(f) = value.extract::<f64>() {
        return Ok(format!("{f:e}"));
    }
    Err(PyTypeError::new_err(format!(
        "value: a {} cannot be a scenario value (use a number, bool, str, list or dict)",
        value.get_type().name()?
    )))
}

/// A value inside a list or dict: strings quoted, the rest as [`toml_literal`].
fn quoted(value: &Bound<'_, PyAny>) -> PyResult<String> {
    if value.is_instance_of::<PyString>() {
        let s: String = value.extract()?;
        return Ok(toml::Value::String(s).to_string());
    }
    toml_literal(value)
}

/// The JSON value at dotted `key` (`a.b`, `a[1].b`, `a.1`) inside `root`.
fn lookup<'a>(root: &'a serde_json::Value, key: &str) -> Option<&'a serde_json::Value> {
    let normal = key.replace('[', ".").replace(']', "");
    normal
        .split('.')
        .filter(|p| !p.is_empty())
        .try_fold(root, |v, part| match part.parse::<usize>() {
            Ok(i) => v.get(i),
            Err(_) => v.get(part),
        })
}

/// A JSON value as a Python object (through the json module, so that types are Python's own).
fn to_python<'py>(py: Python<'py>, value: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?
        .call_method1("loads", (value.to_string(),))
}

#[pymethods]
impl Scenario {
    /// The built-in default scenario: the canonical chip of the paper.
    ///
    /// Example:
    ///     >>> magbeads.Scenario.default()["beads.susceptibility"]
    ///     0.4
    #[staticmethod]
    fn default() -> PyResult<Scenario> {
        Scenario::parse(DEFAULT_TOML, "built-in default scenario", &[])
    }

    /// The scenario file at `path` (TOML); a bad file raises `ScenarioError` naming the file,
    /// the line and the key.
    ///
    /// Example:
    ///     >>> s = magbeads.Scenario.load("studies/quick/filter_chip.toml")  # doctest: +SKIP
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Scenario> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(&path)
            .map_err(|e| scenario_error(format!("{origin}: cannot read the scenario: {e}")))?;
        Scenario::parse(&text, &origin, &[])
    }

    /// The scenario of TOML `text`; keys that are missing take their defaults.
    ///
    /// Example:
    ///     >>> s = magbeads.Scenario.from_toml("seed = 7")
    ///     >>> s["seed"]
    ///     7
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<string>"))]
    fn from_toml(text: &str, origin: &str) -> PyResult<Scenario> {
        Scenario::parse(text, origin, &[])
    }

    /// Sets `key` (dotted, as `--set KEY=VALUE`: `fluid.profile`, `run.phases[1].bias_T`) to
    /// `value` and validates the result; on error nothing changes. A string is read as the
    /// command line reads it (a TOML value if it parses as one, else a string).
    ///
    /// Example:
    ///     >>> s = magbeads.Scenario.default()
    ///     >>> s.set("fluid.profile", "poiseuille")
    ///     >>> s.set("run.box_y_m", [-250e-6, 250e-6])
    ///     >>> s["run.box_y_m"]
    ///     [-0.00025, 0.00025]
    fn set(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let set = format!("{key}={}", toml_literal(value)?);
        let text = self.inner.to_toml();
        let changed = scenario::load(&text, &self.origin, &[set]).map_err(scenario_error)?;
        self.inner = changed;
        Ok(())
    }

    /// The resolved scenario as TOML (every key written out), loadable by `magbeads run
    /// --scenario`.
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// The resolved scenario as nested dicts and lists.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let value = serde_json::to_value(&self.inner).map_err(scenario_error)?;
        to_python(py, &value)
    }

    /// Checks a dynamic run of this scenario against the resource limits (bead count, frames,
    /// steps, memory against what this machine has free); returns the estimate as a dict
    /// (`beads`, `frames`, `min_steps`, `memory_bytes`) or raises `ScenarioError` naming the key.
    fn check<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let e = self
            .inner
            .check_run_limits(None, memory_limit_bytes())
            .map_err(|(key, msg)| scenario_error(format!("{key}: {msg}")))?;
        let d = PyDict::new(py);
        d.set_item("beads", e.beads)?;
        d.set_item("frames", e.frames)?;
        d.set_item("min_steps", e.min_steps)?;
        d.set_item("memory_bytes", e.memory_bytes)?;
        Ok(d)
    }

    /// The resolved value at dotted `key` (`channel.width_m`, `run.phases[0].duration_s`).
    fn __getitem__<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let value = serde_json::to_value(&self.inner).map_err(scenario_error)?;
        match lookup(&value, key) {
            Some(v) => to_python(py, v),
            None => Err(PyKeyError::new_err(format!("{key}: no such scenario key"))),
        }
    }

    /// The seed of every random choice of the scenario.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(origin={:?}, seed={}, beads={})",
            self.origin,
            self.inner.seed,
            self.inner.bead_count()
        )
    }
}
