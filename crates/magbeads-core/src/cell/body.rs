//! A red blood cell as a body of the particle model: the nodes of its mesh placed at a centre
//! with a disc normal, their species (radius half the spacing, non-magnetic, the cell's drag
//! shared among them) and the bonds of its edges. Built from a scenario's `[[cells]]` entry.

use super::drag::{equivalent_spheroid, oblate_spheroid_friction};
use super::EvansFung;
use crate::dynamics::forces::{Bond, Surface};
use crate::dynamics::species::Species;
use crate::moment::MomentLaw;
use crate::scenario::CellSpec;
use crate::study::stretch::{cell_bonds, surface_of, StretchModel};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Spring law of a cell's bonds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CellLaw {
    /// The paper's F = ks·δ|δ| (no stiffness at rest).
    Paper,
    /// F = k1·δ + ks·δ|δ| (a finite small-strain modulus).
    LinearQuadratic,
}

/// Drag of a cell's nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CellDrag {
    /// Per-node friction scaled so that the whole cell's drag in a uniform flow along y equals
    /// the closed-form Stokes drag of the oblate spheroid of the cell's diameter and volume, in
    /// the cell's starting orientation.
    Spheroid,
    /// Plain Stokes drag 6πη·r_n of each node (the paper's model; far more than a real cell's).
    PerNode,
}

/// The paper's quadratic constants of the four zones from the centre to the rim, N/m².
pub const PAPER_KS_N_PER_M2: [f64; 4] = [500.0, 400.0, 300.0, 200.0];
/// Bending stiffness of the membrane model of docs/CELL.md, J per hinge: k_b = 2κ/√3 for a red
/// cell's bending modulus κ ≈ 2e-19 J.
pub const MEMBRANE_BENDING_J: f64 = 2.3e-19;
/// Factor on the paper's zone constants of the membrane model: the scale `magbeads stretch
/// --bending-stiffness 2.3e-19 --calibrate` fits to the data of Mills et al. (2004) on the
/// 0.5 µm triangulation (docs/CELL.md).
pub const MEMBRANE_KS_SCALE: f64 = 0.4421;
/// Density of a red blood cell, kg/m³ (for the nodes' mass; the inertial integrator only).
const CELL_DENSITY_KG_PER_M3: f64 = 1.1e3;

/// A placed cell.
#[derive(Clone, Debug, PartialEq)]
pub struct CellBody {
    /// Node positions, m.
    pub nodes: Vec<DVec3>,
    /// The species of its nodes.
    pub species: Species,
    /// Its bonds, between node indices 0..nodes.len().
    pub bonds: Vec<Bond>,
    /// Its membrane terms: global area and volume constraints and bending (triangles by node
    /// index), if any is on.
    pub surface: Option<Surface>,
    /// Resting volume of the mesh, m³.
    pub volume_m3: f64,
}

/// Friction of one of `n` nodes (N·s/m) so that together they drag as the oblate spheroid of
/// diameter `diameter` (m) and volume `volume` (m³) moving along y with its disc normal `normal`
/// (broadside for a normal along y, edgewise across it; in between by the projection), in a fluid
/// of viscosity `viscosity` (Pa·s).
pub fn spheroid_node_friction(
    viscosity: f64,
    diameter: f64,
    volume: f64,
    normal: DVec3,
    n: usize,
) -> f64 {
    let (a, b) = equivalent_spheroid(diameter, volume);
    let (broad, edge) = oblate_spheroid_friction(viscosity, a, b);
    let c = normal.normalize().dot(DVec3::Y);
    (broad * c * c + edge * (1.0 - c * c)) / n as f64
}

/// The model of `magbeads stretch` for a law, a factor on the paper's zone constants, k1
/// (N/m, unused by `paper`) and a node spacing (m).
pub fn model_of(law: CellLaw, ks_scale: f64, k1: f64, spacing: f64) -> StretchModel {
    StretchModel {
        spacing_m: spacing,
        ks_n_per_m2: PAPER_KS_N_PER_M2.map(|k| k * ks_scale),
        k1_n_per_m: match law {
            CellLaw::Paper => 0.0,
            CellLaw::LinearQuadratic => k1,
        },
        ..StretchModel::default()
    }
}

/// The elastic model of the cell of `spec` (law, constants, spacing, membrane terms), with the
/// stretch test's other settings at their defaults.
pub fn model_of_spec(spec: &CellSpec) -> StretchModel {
    StretchModel {
        area_stiffness_n_per_m: spec.area_stiffness_n_per_m,
        volume_stiffness_n_per_m2: spec.volume_stiffness_n_per_m2,
        bending_stiffness_j: spec.bending_stiffness_j,
        local_area_stiffness_n_per_m: spec.local_area_stiffness_n_per_m,
        mesh: spec.mesh,
        ..model_of(spec.law, spec.ks_scale, spec.k1_n_per_m, spec.spacing_m)
    }
}

impl CellBody {
    /// The cell of `spec` in a fluid of viscosity `viscosity` (Pa·s).
    pub fn new(spec: &CellSpec, viscosity: f64) -> CellBody {
        let shape = EvansFung::default();
        let model = model_of_spec(spec);
        let mesh = model.build_mesh();
        let normal = DVec3::from_array(spec.normal);
        let n = mesh.nodes.len();
        let radius = 0.5 * spec.spacing_m;
        let volume = mesh.volume();
        let friction = match spec.drag {
            CellDrag::PerNode => 6.0 * std::f64::consts::PI * viscosity * radius,
            CellDrag::Spheroid => {
                spheroid_node_friction(viscosity, shape.diameter_m, volume, normal, n)
            }
        };
        CellBody {
            nodes: mesh.placed(DVec3::from_array(spec.center_m), normal.normalize()),
            species: Species {
                name: "cell node".into(),
                radius_m: radius,
                law: MomentLaw::non_magnetic(),
                friction_n_s_per_m: friction,
                mass_kg: CELL_DENSITY_KG_PER_M3 * volume / n as f64,
                weight_n: DVec3::ZERO,
                contact_stiffness_n_per_m: spec.node_stiffness_n_per_m,
                touches_own_kind: false,
                bead: false,
            },
            bonds: cell_bonds(&mesh, &model),
            surface: surface_of(&mesh, &model, 0),
            volume_m3: volume,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cell_pressed_onto_a_wall_stays_in_the_channel() {
        // A coarse cell lying flat 1 µm below the top wall (z = +10 µm), every node pushed up:
        // 2e-9 N in all, four times its spheroid drag at the mean flow speed.
        let mut s = crate::scenario::Scenario::default();
        s.cells = vec![CellSpec {
            center_m: [0.0, 0.0, 7.5e-6],
            normal: [0.0, 0.0, 1.0],
            spacing_m: 1e-6,
            ..CellSpec::default()
        }];
        let mut sim = s.simulation(Vec::new());
        let n = sim.state.pos.len();
        let push = DVec3::new(0.0, 0.0, 2e-9 / n as f64);
        sim.terms.push(Box::new(crate::dynamics::forces::External {
            forces: (0..n as u32).map(|i| (i, push)).collect(),
        }));
        let top = 0.5 * s.channel.height_m;
        let r = 0.5e-6;
        while sim.state.time_s < 5e-3 {
            sim.step(f64::INFINITY).unwrap();
            let deepest = sim
                .state
                .pos
                .iter()
                .map(|p| p.z + r - top)
                .fold(f64::MIN, f64::max);
            assert!(
                deepest <= 1.001 * s.dynamics.max_overlap * r,
                "a node {deepest:e} m into the wall at t = {:e} s",
                sim.state.time_s
            );
        }
        // It did reach the wall: the nodes nearest it touch it.
        let nearest = sim
            .state
            .pos
            .iter()
            .map(|p| top - p.z)
            .fold(f64::MAX, f64::min);
        assert!(
            nearest < 1.001 * r,
            "nearest node {nearest:e} m from the wall"
        );
    }

    #[test]
    fn a_cell_body_is_the_stretch_tests_mesh_placed_and_its_drag_the_spheroids() {
        let spec = CellSpec {
            center_m: [1e-6, -20e-6, 0.5e-6],
            ..CellSpec::default()
        };
        let eta = 0.015;
        let body = CellBody::new(&spec, eta);
        let n = body.nodes.len();
        assert!((550..700).contains(&n), "{n} nodes");
        let centre = body.nodes.iter().copied().sum::<DVec3>() / n as f64;
        assert!(
            (centre - DVec3::new(1e-6, -20e-6, 0.5e-6)).length() < 1e-9,
            "{centre}"
        );
        // Normal along y: the disc's thin direction is y.
        let extent = |f: fn(&DVec3) -> f64| {
            let v: Vec<f64> = body.nodes.iter().map(f).collect();
            v.iter().copied().fold(f64::MIN, f64::max) - v.iter().copied().fold(f64::MAX, f64::min)
        };
        assert!(extent(|p| p.y) < 3e-6 && extent(|p| p.x) > 7e-6);
        // The whole cell's friction is the broadside spheroid's.
        let (a, b) = equivalent_spheroid(7.82e-6, body.volume_m3);
        let (broad, _) = oblate_spheroid_friction(eta, a, b);
        let total = body.species.friction_n_s_per_m * n as f64;
        assert!((total / broad - 1.0).abs() < 1e-12);
        // The paper's law: no linear part; zone constants 500..200 N/m².
        assert!(body.bonds.iter().all(|b| b.k1_n_per_m == 0.0));
        assert!(body.bonds.iter().any(|b| b.ks_n_per_m2 == 500.0));
        assert!(body.bonds.iter().any(|b| b.ks_n_per_m2 == 200.0));
        let per_node = CellBody::new(
            &CellSpec {
                drag: CellDrag::PerNode,
                law: CellLaw::LinearQuadratic,
                ..spec
            },
            eta,
        );
        let r = 0.25e-6;
        assert!(
            (per_node.species.friction_n_s_per_m / (6.0 * std::f64::consts::PI * eta * r) - 1.0)
                .abs()
                < 1e-12
        );
        assert!(per_node.bonds.iter().all(|b| b.k1_n_per_m == 5.8e-6));
    }
}
