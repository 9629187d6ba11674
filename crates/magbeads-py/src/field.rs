//! `magbeads.field`: the magnet's flux density and its gradient at points.

use crate::arrays::{matrices_out, vectors, vectors_out};
use crate::errors::computation_error;
use crate::interrupt::interruptible;
use crate::scenario::Scenario;
use magbeads_core::DMat3;
use numpy::{PyArray2, PyArray3};
use pyo3::prelude::*;
use rayon::prelude::*;

/// The flux density B (T) of the scenario's magnet (pole sheets plus the bias) and its
/// gradient (T/m) at `points` (m, shape (N, 3) or (3,)).
///
/// Returns `(B, grad)`: B of shape (N, 3) and grad of shape (N, 3, 3) with
/// `grad[n, k, l] = ∂B_k/∂x_l` at point n. A point on a sheet's edge, where the field is
/// singular, raises `ComputationError`.
///
/// Example:
///     >>> s = magbeads.Scenario.default()
///     >>> B, grad = magbeads.field(s, [[0.0, 1e-3, 0.0]])
///     >>> B.shape, grad.shape
///     ((1, 3), (1, 3, 3))
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn field<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    points: &Bound<'py, PyAny>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray3<f64>>)> {
    let points = vectors(points, "points", true)?;
    let magnet = scenario.inner.magnet();
    let samples = interruptible(py, move || {
        points
            .par_iter()
            .map(|p| magnet.field(*p).map(|f| (f.b, f.grad)))
            .collect::<Result<Vec<_>, _>>()
    })?
    .map_err(computation_error)?;
    let b: Vec<_> = samples.iter().map(|s| s.0).collect();
    let grad: Vec<DMat3> = samples.iter().map(|s| s.1).collect();
    Ok((vectors_out(py, &b), matrices_out(py, &grad)))
}
