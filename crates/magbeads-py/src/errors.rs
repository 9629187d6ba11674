//! The binding's exceptions: a bad scenario or argument value, and a computation that failed.

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::PyErr;

create_exception!(
    magbeads,
    ScenarioError,
    PyValueError,
    "A scenario (or a value set into one) that magbeads refuses: the message names the file or \
     `--set`, the line and the key, as the command line does."
);
create_exception!(
    magbeads,
    ComputationError,
    PyRuntimeError,
    "A computation that could not go on (a step below the smallest allowed, a field outside \
     the magnet's domain, a non-finite force): the message says where and why."
);

/// A [`ScenarioError`] with `message`.
pub fn scenario_error(message: impl std::fmt::Display) -> PyErr {
    ScenarioError::new_err(message.to_string())
}

/// A [`ComputationError`] with `message`.
pub fn computation_error(message: impl std::fmt::Display) -> PyErr {
    ComputationError::new_err(message.to_string())
}

/// The exception of an error of the command line's code: a [`ScenarioError`] for bad input
/// (what exits 2 there), else a [`ComputationError`]; the message as the command line prints it.
pub fn command_line_error(e: anyhow::Error) -> PyErr {
    if e.downcast_ref::<magbeads::InputError>().is_some() {
        scenario_error(format!("{e:#}"))
    } else {
        computation_error(format!("{e:#}"))
    }
}
