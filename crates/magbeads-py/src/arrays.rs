//! numpy arrays in and out: (N, 3) float64 vectors and (N, 3, 3) gradients, in SI units.
//! Inputs of another dtype or memory layout are converted; a wrong shape or a value that is
//! not finite is refused with a `ValueError` naming the argument.

use magbeads_core::{DMat3, DVec3};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// The argument `name` as a C-contiguous float64 numpy array (converted if it is not one).
fn as_float_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let np = obj.py().import("numpy")?;
    let converted = np
        .call_method1("ascontiguousarray", (obj, "float64"))
        .map_err(|e| PyValueError::new_err(format!("{name}: not an array of numbers ({e})")))?;
    Ok(converted.downcast_into::<PyArrayDyn<f64>>()?)
}

/// The argument `name` as N vectors: an array of shape (N, 3), or (3,) for one vector when
/// `single` allows it. Every entry must be finite.
pub fn vectors(obj: &Bound<'_, PyAny>, name: &str, single: bool) -> PyResult<Vec<DVec3>> {
    let array = as_float_array(obj, name)?;
    let shape = array.shape().to_vec();
    let ok = (shape.len() == 2 && shape[1] == 3) || (single && shape == [3]);
    if !ok {
        let wanted = if single { "(N, 3) or (3,)" } else { "(N, 3)" };
        return Err(PyValueError::new_err(format!(
            "{name}: wanted shape {wanted}, got {}",
            shape_text(&shape)
        )));
    }
    let values = array.readonly();
    let flat = values.as_slice()?;
    if let Some(k) = flat.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name}: row {} holds {} (every entry must be finite)",
            k / 3,
            flat[k]
        )));
    }
    Ok(flat
        .chunks_exact(3)
        .map(|c| DVec3::new(c[0], c[1], c[2]))
        .collect())
}

/// A shape as Python writes it: `(5,)`, `(4, 2)`.
fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Vectors as a new (N, 3) float64 array.
pub fn vectors_out<'py>(py: Python<'py>, v: &[DVec3]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = v.iter().flat_map(|p| p.to_array()).collect();
    Array2::from_shape_vec((v.len(), 3), flat)
        .expect("three components per vector")
        .into_pyarray(py)
}

/// 3×3 matrices as a new (N, 3, 3) float64 array, element [n, k, l] = row k, column l.
pub fn matrices_out<'py>(py: Python<'py>, m: &[DMat3]) -> Bound<'py, PyArray3<f64>> {
    let flat: Vec<f64> = m
        .iter()
        .flat_map(|g| {
            let t = g.transpose().to_cols_array();
            t.into_iter()
        })
        .collect();
    Array3::from_shape_vec((m.len(), 3, 3), flat)
        .expect("nine entries per matrix")
        .into_pyarray(py)
}

/// Numbers as a new 1-D float64 array.
pub fn numbers_out<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, numpy::PyArray1<f64>> {
    v.into_pyarray(py)
}
