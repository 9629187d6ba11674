//! The cell model of `stretch` and `cell-on-chain`: the scenario's first `[[cells]]` entry (or
//! the default cell) with each option of [`CellModelArgs`] overriding its constant, checked with
//! the option named.

use crate::cli::{CellLaw, CellModelArgs, MeshChoice};
use crate::input::bad;
use magbeads_core::cell::model::CellLaw as CoreLaw;
use magbeads_core::cell::MeshKind;
use magbeads_core::scenario::{CellSpec, Scenario, CELL_SPACING_RANGE_M};

/// The first cell of `scenario` (the default cell without one) with the overrides of `args`.
pub fn cell_spec(args: &CellModelArgs, scenario: &Scenario) -> anyhow::Result<CellSpec> {
    let cell = scenario.cells.first().cloned().unwrap_or_default();
    let spec = CellSpec {
        law: match args.law {
            Some(CellLaw::Paper) => CoreLaw::Paper,
            Some(CellLaw::LinearQuadratic) => CoreLaw::LinearQuadratic,
            None => cell.law,
        },
        ks_scale: args.ks_scale.unwrap_or(cell.ks_scale),
        k1_n_per_m: args.k1.unwrap_or(cell.k1_n_per_m),
        spacing_m: args.spacing.unwrap_or(cell.spacing_m),
        mesh: match args.mesh {
            Some(MeshChoice::Triangles) => MeshKind::Triangles,
            Some(MeshChoice::Grid) => MeshKind::Grid,
            None => cell.mesh,
        },
        area_stiffness_n_per_m: args.area_stiffness.unwrap_or(cell.area_stiffness_n_per_m),
        volume_stiffness_n_per_m2: args
            .volume_stiffness
            .unwrap_or(cell.volume_stiffness_n_per_m2),
        bending_stiffness_j: args.bending_stiffness.unwrap_or(cell.bending_stiffness_j),
        local_area_stiffness_n_per_m: args
            .local_area_stiffness
            .unwrap_or(cell.local_area_stiffness_n_per_m),
        ..cell
    };
    for (flag, v) in [
        ("--area-stiffness", spec.area_stiffness_n_per_m),
        ("--volume-stiffness", spec.volume_stiffness_n_per_m2),
        ("--bending-stiffness", spec.bending_stiffness_j),
        ("--local-area-stiffness", spec.local_area_stiffness_n_per_m),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(bad(format!("{flag} must be a finite number >= 0, got {v}")));
        }
    }
    if !(spec.ks_scale.is_finite() && spec.ks_scale > 0.0) {
        return Err(bad(format!(
            "--ks-scale must be a finite number > 0, got {}",
            spec.ks_scale
        )));
    }
    if spec.law == CoreLaw::LinearQuadratic
        && !(spec.k1_n_per_m.is_finite() && spec.k1_n_per_m > 0.0)
    {
        return Err(bad(format!(
            "--k1 must be a finite number > 0, got {}",
            spec.k1_n_per_m
        )));
    }
    let (lo, hi) = CELL_SPACING_RANGE_M;
    if !(lo..=hi).contains(&spec.spacing_m) {
        return Err(bad(format!(
            "--spacing must lie in [{lo:e}, {hi:e}] m (about 2400 to 20 nodes), got {}",
            spec.spacing_m
        )));
    }
    Ok(spec)
}

/// The name of a law in outputs.
pub fn law_name(law: CoreLaw) -> &'static str {
    match law {
        CoreLaw::Paper => "paper",
        CoreLaw::LinearQuadratic => "linear-quadratic",
    }
}
