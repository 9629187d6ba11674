//! The cell model of `stretch` and `cell-on-chain`: the scenario's first `[[cells]]` entry (or
//! the default cell) with each option of [`CellModelArgs`] written into it, checked by the
//! scenario's own check of a cell (`scenario::check_cell`) with the option named.

use crate::cli::CellModelArgs;
use crate::input::bad;
use magbeads_core::cell::model::CellLaw as CoreLaw;
use magbeads_core::scenario::{check_cell, CellSpec, Scenario};

/// The first cell of `scenario` (the default cell without one) with the overrides of `args`.
pub fn cell_spec(args: &CellModelArgs, scenario: &Scenario) -> anyhow::Result<CellSpec> {
    let cell = scenario
        .resolved_cells()
        .first()
        .cloned()
        .unwrap_or_default();
    let spec = CellSpec {
        law: args.law.unwrap_or(cell.law),
        ks_scale: args.ks_scale.unwrap_or(cell.ks_scale),
        k1_n_per_m: args.k1.unwrap_or(cell.k1_n_per_m),
        spacing_m: args.spacing.unwrap_or(cell.spacing_m),
        mesh: args.mesh.unwrap_or(cell.mesh),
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
    // The scenario's own check of a cell, with the option that set a constant named instead
    // of its key.
    check_cell(&spec).map_err(|(key, msg)| {
        let flag = match key.as_str() {
            "ks_scale" => "--ks-scale",
            "k1_N_per_m" => "--k1",
            "spacing_m" => "--spacing",
            "area_stiffness_N_per_m" => "--area-stiffness",
            "volume_stiffness_N_per_m2" => "--volume-stiffness",
            "bending_stiffness_J" => "--bending-stiffness",
            "local_area_stiffness_N_per_m" => "--local-area-stiffness",
            _ => return bad(format!("cells[0].{key}: {msg}")),
        };
        bad(format!("{flag} {msg}"))
    })?;
    Ok(spec)
}

/// The name of a law in outputs.
pub fn law_name(law: CoreLaw) -> &'static str {
    match law {
        CoreLaw::Paper => "paper",
        CoreLaw::LinearQuadratic => "linear-quadratic",
    }
}
