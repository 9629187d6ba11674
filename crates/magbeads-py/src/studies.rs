//! `magbeads.stretch` and `magbeads.cell_on_chain`: the red cell's optical-tweezers stretch
//! test and a cell carried onto a chain, by the core's studies (the code of `magbeads
//! stretch` and `magbeads cell-on-chain`).

use crate::arrays::{numbers_out, vectors_out};
use crate::errors::{computation_error, scenario_error};
use crate::interrupt::interruptible;
use crate::scenario::Scenario;
use magbeads_core::cell::mills::mills2004;
use magbeads_core::scenario::{check_cell, CellSpec};
use magbeads_core::study::cell_chain::{self, CellChainSetup, ChainHold};
use magbeads_core::study::stretch::{
    residual, shear_modulus, stretch as stretch_curve, StretchTest, LINEAR_REGIME_N,
};
use magbeads_core::DVec3;
use numpy::ndarray::Array3;
use numpy::IntoPyArray;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The scenario's first cell (the default red cell without one), checked.
fn first_cell(s: &magbeads_core::scenario::Scenario) -> PyResult<CellSpec> {
    let spec = s.resolved_cells().first().cloned().unwrap_or_default();
    check_cell(&spec).map_err(|(key, msg)| scenario_error(format!("cells[0].{key}: {msg}")))?;
    Ok(spec)
}

/// The default forces of `magbeads stretch`: 0 to 200 pN in steps of 10 pN, N.
fn default_forces() -> Vec<f64> {
    (0..=20).map(|k| k as f64 * 10e-12).collect()
}

/// The optical-tweezers stretch test of the scenario's first cell (`magbeads stretch`): the
/// cell pulled by ±F at two patches and relaxed at each force of `forces_N` (N per patch;
/// default 0 to 200 pN by 10 pN).
///
/// Returns a dict: `force_N`, `axial_m`, `transverse_m`, `steps` as arrays; `shear_modulus_N_per_m`
/// (the small-strain fit up to 40 pN, or `None`); `residual_m` (rms distance from Mills et al.
/// 2004 over the measured forces in range, or `None`) and `residual_points`.
///
/// Example:
///     >>> r = magbeads.stretch(magbeads.Scenario.default(), forces_N=[0.0, 20e-12, 40e-12])
///     >>> bool(r["axial_m"][-1] > r["axial_m"][0])
///     True
#[pyfunction]
#[pyo3(signature = (scenario, forces_N = None, tolerance_m_per_s = 1e-7))]
#[allow(non_snake_case)]
pub fn stretch<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    forces_N: Option<Vec<f64>>,
    tolerance_m_per_s: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let spec = first_cell(&scenario.inner)?;
    let mut forces = forces_N.unwrap_or_else(default_forces);
    if let Some(f) = forces.iter().find(|f| !(**f >= 0.0 && **f <= 1e-9)) {
        return Err(PyValueError::new_err(format!(
            "forces_N: each force must lie in [0, 1e-9] N, got {f:e}"
        )));
    }
    if forces.is_empty() || forces.len() > 200 {
        return Err(PyValueError::new_err("forces_N: give 1 to 200 forces"));
    }
    if !(tolerance_m_per_s.is_finite() && tolerance_m_per_s > 0.0) {
        return Err(PyValueError::new_err(format!(
            "tolerance_m_per_s: must be a finite number > 0, got {tolerance_m_per_s}"
        )));
    }
    forces.sort_by(f64::total_cmp);
    forces.dedup();
    let test = StretchTest {
        tolerance_m_per_s,
        ..StretchTest::of(spec.model())
    };
    let points = interruptible(py, move || stretch_curve(&test, &forces, |_| {}))?
        .map_err(computation_error)?;
    let (fit, used) = residual(&points, &mills2004());
    let d = PyDict::new(py);
    let column = |f: fn(&magbeads_core::study::stretch::StretchPoint) -> f64| {
        numbers_out(py, points.iter().map(f).collect())
    };
    d.set_item("force_N", column(|p| p.force_n))?;
    d.set_item("axial_m", column(|p| p.axial_m))?;
    d.set_item("transverse_m", column(|p| p.transverse_m))?;
    d.set_item("steps", column(|p| p.steps as f64))?;
    d.set_item(
        "shear_modulus_N_per_m",
        shear_modulus(&points, LINEAR_REGIME_N),
    )?;
    d.set_item("residual_m", fit)?;
    d.set_item("residual_points", used)?;
    Ok(d)
}

/// A cell carried by the flow onto a chain (`magbeads cell-on-chain`): the scenario's first
/// cell released `upstream_m` before a chain of `chain_beads` beads, held `"fixed"` (the
/// paper's set-up) or `"free"` (by the magnet and its neighbours), sampled every
/// `sample_interval_s` until `duration_s` or until it has passed.
///
/// Returns a dict: `time_s`, `centre_m` (T, 3), `force_N` (T, beads, 3: the force of the cell
/// on each chain bead), `contacts`, `axial_m`, `transverse_m`, `chain_shift_m` per sample;
/// `passed`, `chain_y_m`, `bead_drag_N` (a chain bead's own drag, the scale of the forces),
/// `peak_gradient_N`, `beads_off_chain`, `final_positions_m`.
///
/// Example:
///     >>> r = magbeads.cell_on_chain(magbeads.Scenario.default(), duration_s=0.01)
///     >>> r["force_N"].shape[1]
///     10
#[pyfunction]
#[pyo3(signature = (scenario, hold = "fixed", chain_beads = 10, upstream_m = 20e-6,
    offset_x_m = 1e-6, duration_s = 0.3, sample_interval_s = 1e-4))]
#[allow(clippy::too_many_arguments)]
pub fn cell_on_chain<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    hold: &str,
    chain_beads: usize,
    upstream_m: f64,
    offset_x_m: f64,
    duration_s: f64,
    sample_interval_s: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let s = scenario.inner.clone();
    let spec = first_cell(&s)?;
    let hold = match hold {
        "fixed" => ChainHold::Fixed,
        "free" => ChainHold::Free,
        other => {
            return Err(PyValueError::new_err(format!(
                "hold: `{other}` is not \"fixed\" or \"free\""
            )))
        }
    };
    if !(1..=100).contains(&chain_beads) {
        return Err(PyValueError::new_err(format!(
            "chain_beads: 1 to 100, got {chain_beads}"
        )));
    }
    let setup = CellChainSetup {
        cell: spec.model(),
        hold,
        chain_beads,
        upstream_m,
        offset_x_m,
        normal: DVec3::from_array(spec.normal),
        duration_s,
        sample_interval_s,
    };
    setup
        .check_options(&s)
        .map_err(|(field, msg)| PyValueError::new_err(format!("{field}: {msg}")))?;
    cell_chain::check(&s, &setup).map_err(scenario_error)?;
    let r = interruptible(py, move || cell_chain::run(&s, &setup, |_, _| {}))?
        .map_err(computation_error)?;
    let d = PyDict::new(py);
    let samples = &r.samples;
    let series =
        |f: fn(&cell_chain::CellSample) -> f64| numbers_out(py, samples.iter().map(f).collect());
    d.set_item("time_s", series(|x| x.time_s))?;
    d.set_item("axial_m", series(|x| x.axial_m))?;
    d.set_item("transverse_m", series(|x| x.transverse_m))?;
    d.set_item("chain_shift_m", series(|x| x.chain_shift_m))?;
    d.set_item("contacts", series(|x| x.contacts as f64))?;
    let centres: Vec<DVec3> = samples.iter().map(|x| x.centre_m).collect();
    d.set_item("centre_m", vectors_out(py, &centres))?;
    let beads = samples.first().map_or(0, |x| x.force_n.len());
    let flat: Vec<f64> = samples
        .iter()
        .flat_map(|x| x.force_n.iter().flat_map(|f| f.to_array()))
        .collect();
    let forces =
        Array3::from_shape_vec((samples.len(), beads, 3), flat).map_err(computation_error)?;
    d.set_item("force_N", forces.into_pyarray(py))?;
    d.set_item("passed", r.passed)?;
    d.set_item("chain_y_m", r.chain_y_m)?;
    d.set_item("bead_drag_N", r.bead_drag_n)?;
    d.set_item("peak_gradient_N", r.peak_gradient_n)?;
    d.set_item("beads_off_chain", r.beads_off_chain)?;
    d.set_item("final_positions_m", vectors_out(py, &r.final_positions_m))?;
    Ok(d)
}
