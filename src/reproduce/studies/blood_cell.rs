//! The blood cell: the stretch test against Mills et al. and the force of a cell on a chain.

use super::*;

/// The blood cell: the stretch test against Mills et al. and the force of a cell on a chain.
pub fn blood_cell(r: &Runner) -> anyhow::Result<Section> {
    let forces: &[&str] = match r.level {
        Level::Full => &["--quiet"],
        Level::Quick => &["--quiet", "--forces", "0:200e-12:20e-12"],
        Level::Smoke => &["--quiet", "--forces", "0,40e-12", "--spacing", "1.2e-6"],
    };
    let mut claims = paper_model_claims(r, forces)?;
    claims.push(membrane_claim(r, forces)?);
    claims.push(cell_force_claim(r)?);
    let figures = vec![
        figure("stretch/stretch.png", "Axial and transverse diameter (µm) against the stretching force (pN): the model (paper's constants) against the data of Mills et al. 2004 and its band."),
        figure("stretch_membrane/stretch.png", "The same test with bending (2.3e-19 J per hinge) and the paper's constants scaled by the calibrated factor."),
        figure("cell_on_chain/force.png", "Force of the cell on the chain beads (log10 N, 1 ms means) against time (ms), node drag scaled to the spheroid, fixed chain; black: the bead's drag and its peak gradient force."),
    ];
    Ok(Section {
        title: "Blood cell".into(),
        text: "`magbeads stretch`: the Evans–Fung cell, triangulated, pulled at two rim patches with ±F and relaxed at each force; the transverse diameter gives the shear modulus. `magbeads cell-on-chain`: the same cell carried by the flow onto a fixed chain of 10 beads at y0, with the node drag scaled to the oblate spheroid's (the paper's 6πη·r per node is 40 times more; that run is not in the report, docs/CELL.md).".into(),
        figures,
        tables: Vec::new(),
        claims,
        wall_s: 0.0,
    })
}

/// The stretch test with the paper's constants: shear modulus and distance from the data.
fn paper_model_claims(r: &Runner, forces: &[&str]) -> anyhow::Result<Vec<Claim>> {
    let summary = summary_of_run(r, "stretch", "stretch", forces)?;
    let mu = summary["mu_N_per_m"].as_f64();
    let residual = summary["residual_m"].as_f64();
    Ok(vec![
        Claim {
            claim: "The cell model has the shear modulus of Hénon et al. (D_T = D0 − F/(2πµ))".into(),
            paper: "µ = 2.5 ± 0.4 µN/m".into(),
            magbeads: mu.map_or("—".into(), |m| format!("µ = {:.2} µN/m (paper's spring constants)", m * 1e6)),
            verdict: claims::shear_modulus(mu),
            why: "Tolerance: within Hénon's ±0.4 µN/m. The paper's law F = k_s·δ|δ| has no stiffness at rest and its k_s carry no units (docs/PHYSICS.md §8.8, §8.9); docs/CELL.md gives the calibrated constants.".into(),
        },
        Claim {
            claim: "The model follows the optical-tweezers stretch data".into(),
            paper: "Mills et al. 2004 (0–193 pN)".into(),
            magbeads: residual.map_or("—".into(), |d| format!("rms distance from the data {:.2} µm", d * 1e6)),
            verdict: claims::stretch_residual(residual),
            why: "Tolerance: the rms distance of axial and transverse diameters from the data is at most 0.5 µm. The paper's model (no bending) folds across the force and collapses transversally, to one of several equilibria (docs/CELL.md); the membrane model below adds bending.".into(),
        },
    ])
}

/// The stretch test of the membrane model with bending.
fn membrane_claim(r: &Runner, forces: &[&str]) -> anyhow::Result<Claim> {
    // The membrane model of docs/CELL.md: bending κ ≈ 2e-19 J (k_b = 2κ/√3) and the paper's
    // constants times the scale `stretch --calibrate` fits with it.
    let (bending, scale) = (
        MEMBRANE_BENDING_J.to_string(),
        MEMBRANE_KS_SCALE.to_string(),
    );
    let membrane_args: Vec<&str> = [
        forces,
        &["--bending-stiffness", &bending, "--ks-scale", &scale],
    ]
    .concat();
    let membrane = summary_of_run(r, "stretch", "stretch_membrane", &membrane_args)?;
    let (mu_b, residual_b) = (
        membrane["mu_N_per_m"].as_f64(),
        membrane["residual_m"].as_f64(),
    );
    Ok(Claim {
        claim: "A membrane model with bending follows the stretch data".into(),
        paper: "— (the paper has no bending)".into(),
        magbeads: match (residual_b, mu_b) {
            (Some(d), Some(m)) => format!("rms distance {:.2} µm, µ = {:.2} µN/m (bending {MEMBRANE_BENDING_J:e} J, constants × {MEMBRANE_KS_SCALE})", d * 1e6, m * 1e6),
            _ => "—".into(),
        },
        verdict: claims::stretch_residual(residual_b),
        why: "Same tolerance as above (0.5 µm rms). Bending keeps the pulled disc from folding across the force; the stiffness scale is the one `stretch --bending-stiffness 2.3e-19 --calibrate` fits. The data's own spread is about ±1 µm (docs/PHYSICS.md §6.3).".into(),
    })
}

/// The force of a cell carried onto a fixed chain, against the bead's drag.
fn cell_force_claim(r: &Runner) -> anyhow::Result<Claim> {
    // The spheroid drag only: with the paper's per-node drag (40 times more) the cell pressed
    // on the chain advances by ever smaller steps (docs/CELL.md), too slow for a report.
    let short: &[&str] = match r.level {
        Level::Full | Level::Quick => &["--quiet"],
        Level::Smoke => &["--quiet", "--upstream-m", "5.5e-6", "--duration-s", "0.004"],
    };
    let chain = summary_of_run(r, "cell-on-chain", "cell_on_chain", short)?;
    let (ratio, force) = (
        chain["peak_force_over_drag"].as_f64(),
        chain["peak_force_N"].as_f64(),
    );
    Ok(Claim {
        claim: "The force of a cell on a chain bead is 1000 times smaller than the drag or the gradient force".into(),
        paper: "1/1000 of the bead drag (1.3e-10 N)".into(),
        magbeads: match (ratio, force) {
            (Some(q), Some(f)) => format!("spheroid drag: largest {f:.2e} N per bead = {q:.2} × the drag"),
            _ => "—".into(),
        },
        verdict: claims::cell_force_ratio(ratio),
        why: "Tolerance: a ratio of at most 2e-3. The cell pressed on a fixed chain by the flow pushes it with about its whole drag (spheroid: 4.5e-10 N for the cell), shared by the few beads it touches, so the force per bead is of the order of a bead's drag, not a thousandth of it; the paper does not say how it averaged or which force it compared.".into(),
    })
}
