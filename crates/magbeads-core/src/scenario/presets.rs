//! The preset cell types `rbc`, `wbc` and `ctc`: the constants and where each comes from
//! (docs/CELL.md, "Cell types"). A scenario's `[[cell_types]]` lists them by default, and a
//! cell or an inflow may name them even where a scenario's own list leaves them out.

use super::cells::{CellSpec, ShapeKind};
use crate::cell::model::{CellLaw, MEMBRANE_BENDING_J, MEMBRANE_KS_SCALE};
use crate::dynamics::adhesion::AdhesionSpec;

/// Thermal energy k_B·T at 310 K, J (the unit of HemoCell's bending constants).
pub const KT_310_J: f64 = 4.28e-21;

/// A spherical capsule meshed at 1 µm: diameter and nucleus (m), linear springs k₁ (N/m),
/// hinges k_b (J) and a volume constraint k_V (N/m²). The presets' constants follow from an
/// apparent Young's modulus E (Pa) and a Helfrich modulus κ (J), rounded to two digits: the
/// membrane's 2-D Young's modulus Y = E·R (a capsule of radius R then resists a small uniform
/// strain as a solid sphere of modulus E does), springs k₁ = √3·Y/2 (µ = √3·k₁/4, Y = 8µ/3 on
/// the triangulation), hinges k_b = 2κ/√3, and k_V = 10·E: the content ten times stiffer
/// against a uniform dilation than the membrane (3E).
fn capsule(name: &str, diameter: f64, nucleus: f64, k1: f64, k_b: f64, k_v: f64) -> CellSpec {
    CellSpec {
        name: name.into(),
        shape: ShapeKind::Sphere,
        diameter_m: Some(diameter),
        nucleus_diameter_m: nucleus,
        law: CellLaw::LinearQuadratic,
        ks_scale: 0.0,
        k1_n_per_m: k1,
        spacing_m: 1e-6,
        bending_stiffness_j: k_b,
        volume_stiffness_n_per_m2: k_v,
        ..CellSpec::default()
    }
}

/// The preset cell types, in the order `rbc`, `wbc`, `ctc`.
pub fn presets() -> Vec<CellSpec> {
    vec![
        // The membrane model calibrated against Mills et al. (2004) (docs/CELL.md).
        CellSpec {
            name: "rbc".into(),
            ks_scale: MEMBRANE_KS_SCALE,
            bending_stiffness_j: MEMBRANE_BENDING_J,
            ..CellSpec::default()
        },
        // A neutrophil: 10 µm (10–12 µm), nucleus 0.6 of the cell (HemoCell's WBC: core 2.5 of
        // 4 µm), E = 300 Pa (an assumption: softer than tumour cells), κ = 200 kT (HemoCell).
        capsule("wbc", 10e-6, 6e-6, 1.3e-3, 9.9e-19, 3e3),
        // A patient CTC: 12 µm (medians 10–13 µm, Coumans et al. 2013, Mendelaar et al. 2021),
        // nucleus 0.6 of the cell, E = 500 Pa (HeLa 387 Pa, MCF-7 about 1 kPa), κ = 800 kT;
        // EpCAM on its membrane binds the beads' antibodies ([`ctc_adhesion`]).
        CellSpec {
            adhesion: Some(ctc_adhesion()),
            ..capsule("ctc", 12e-6, 7.5e-6, 2.6e-3, 3.95e-18, 5e3)
        },
    ]
}

/// The `ctc` preset's antibody–antigen bonds (docs/CELL.md, "Adhesion"): springs of 5e-3 N/m
/// (5 dyn/cm) and 20 nm rest length as in Hammer & Apte's adhesive dynamics (1992), a reach of
/// 50 nm, Bell's force scale k_B·T/x_β = 43 pN for x_β = 0.1 nm (x_β a fraction of a nm for
/// antibody–antigen bonds), and rates k_on = 10/s, k_off,0 = 0.1/s that are assumptions of the
/// order those models use, not a measurement of one antibody.
pub fn ctc_adhesion() -> AdhesionSpec {
    AdhesionSpec {
        on_rate_per_s: 10.0,
        reach_m: 50e-9,
        bond_stiffness_n_per_m: 5e-3,
        rest_length_m: 20e-9,
        off_rate_per_s: 0.1,
        bell_force_n: 43e-12,
    }
}

/// The preset named `name`, if there is one.
pub fn preset(name: &str) -> Option<CellSpec> {
    presets().into_iter().find(|c| c.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_capsules_constants_follow_from_their_modulus() {
        // (name, E in Pa, κ in kT)
        for (name, young, kt) in [("wbc", 300.0, 200.0), ("ctc", 500.0, 800.0)] {
            let c = preset(name).unwrap();
            let radius = c.cell_shape().radius();
            let y = young * radius;
            let near = |got: f64, want: f64| (got / want - 1.0).abs() < 5e-3;
            assert!(near(c.k1_n_per_m, 3f64.sqrt() / 2.0 * y), "{name} k1");
            let kappa = kt * KT_310_J;
            assert!(
                near(c.bending_stiffness_j, 2.0 * kappa / 3f64.sqrt()),
                "{name} k_b"
            );
            assert!(
                near(c.volume_stiffness_n_per_m2, 10.0 * young),
                "{name} k_V"
            );
            assert!(c.nucleus_diameter_m < c.cell_shape().diameter_m());
        }
        assert_eq!(preset("ctc").unwrap().cell_shape().diameter_m(), 12e-6);
        assert!(preset("rbc").unwrap().model().shape.thickness_m() < 3e-6);
        assert!(preset("platelet").is_none());
    }

    #[test]
    fn only_the_tumour_cell_binds_and_its_force_scale_is_kt_over_a_tenth_of_a_nm() {
        assert!(
            preset("rbc").unwrap().adhesion.is_none(),
            "red cells: no antigen"
        );
        assert!(
            preset("wbc").unwrap().adhesion.is_none(),
            "white cells: no EpCAM"
        );
        let a = preset("ctc").unwrap().adhesion.unwrap();
        assert!((a.bell_force_n / (KT_310_J / 0.1e-9) - 1.0).abs() < 5e-3);
        // The preset's bond model reaches the preset's cell node model: its node spacing is
        // far larger than the reach, so binding needs contact.
        assert!(a.reach_m < preset("ctc").unwrap().spacing_m);
    }
}
