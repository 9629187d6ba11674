//! `magbeads.equilibrium`: the single-bead equilibrium position y0 against χ and bias, the
//! drift time, the washout, the smallest holding bias, and the force curves.

use crate::arrays::numbers_out;
use crate::errors::{computation_error, scenario_error};
use crate::interrupt::interruptible;
use crate::scenario::Scenario;
use magbeads_core::study::equilibrium::{
    holding_bias, solve, EquilibriumResult, MAX_HOLDING_BIAS_T,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;

/// One row as a dict: the columns of `magbeads equilibrium` and the force curve.
fn row<'py>(
    py: Python<'py>,
    r: &EquilibriumResult,
    holding: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("chi", r.chi)?;
    d.set_item("bias_T", r.bias_t)?;
    d.set_item("y0_m", r.y0_m)?;
    d.set_item("washed_out", r.y0_m.is_none())?;
    d.set_item("drift_time_s", r.drift_time_s)?;
    d.set_item("holding_bias_T", holding)?;
    let curve = PyDict::new(py);
    curve.set_item("y_m", numbers_out(py, r.curve.y_m.clone()))?;
    curve.set_item(
        "gradient_force_N",
        numbers_out(py, r.curve.gradient_force_n.clone()),
    )?;
    curve.set_item("drag_N", numbers_out(py, r.curve.drag_n.clone()))?;
    d.set_item("curve", curve)?;
    Ok(d)
}

/// The single-bead equilibrium study (`magbeads equilibrium`) for every pair of `chi` and
/// `bias_T` (T, along +z); either list defaults to the scenario's `equilibrium` table.
///
/// Returns a list of dicts, one per (χ, bias): `chi`, `bias_T`, `y0_m` (`None` when washed
/// out), `washed_out`, `drift_time_s`, `holding_bias_T` (the smallest bias that holds a bead
/// of that χ, up to 10 T, or `None`) and `curve` (`y_m`, `gradient_force_N`, `drag_N` as
/// arrays).
///
/// Example:
///     >>> rows = magbeads.equilibrium(magbeads.Scenario.default(), chi=[0.4], bias_T=[0.0, 0.5])
///     >>> [round(r["y0_m"] * 1e3, 2) for r in rows]   # y0 in mm: the bias holds the bead upstream
///     [3.03, 2.31]
#[pyfunction]
#[pyo3(signature = (scenario, chi = None, bias_T = None))]
#[allow(non_snake_case)]
pub fn equilibrium<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    chi: Option<Vec<f64>>,
    bias_T: Option<Vec<f64>>,
) -> PyResult<Bound<'py, PyList>> {
    let s = scenario.inner.clone();
    let chis = chi.unwrap_or_else(|| s.equilibrium.susceptibilities.clone());
    let biases = bias_T.unwrap_or_else(|| s.equilibrium.bias_t.clone());
    for (name, values) in [("chi", &chis), ("bias_T", &biases)] {
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(scenario_error(format!(
                "{name}: {v} is not a finite number"
            )));
        }
        if values.is_empty() {
            return Err(scenario_error(format!("{name}: give at least one value")));
        }
    }
    s.check_equilibrium_limits(chis.len() * biases.len())
        .map_err(|(key, msg)| scenario_error(format!("{key}: {msg}")))?;
    let (results, holding) = interruptible(py, move || {
        let cases: Vec<(f64, f64)> = chis
            .iter()
            .flat_map(|&c| biases.iter().map(move |&b| (c, b)))
            .collect();
        let results: Result<Vec<_>, _> = cases.par_iter().map(|&(c, b)| solve(&s, c, b)).collect();
        let holding: Result<Vec<_>, _> = chis
            .par_iter()
            .map(|&c| holding_bias(&s, c, MAX_HOLDING_BIAS_T).map(|h| (c, h)))
            .collect();
        (results, holding)
    })?;
    let results = results.map_err(computation_error)?;
    let holding = holding.map_err(computation_error)?;
    let rows = PyList::empty(py);
    for r in &results {
        let h = holding
            .iter()
            .find(|(c, _)| *c == r.chi)
            .and_then(|(_, h)| *h);
        rows.append(row(py, r, h)?)?;
    }
    Ok(rows)
}
