//! A cell placed among the particles: the nodes of its model's mesh at a centre with a disc
//! normal, their species (radius half the spacing, non-magnetic, the model's drag shared among
//! them, its contact stiffness; they do not touch each other: their bonds hold them apart), the
//! bonds of its edges and its membrane terms. The one way a study or a scenario puts a cell in a
//! simulation ([`crate::dynamics::particles::Particles::add_body`]).

use super::model::{CellModel, CELL_DENSITY_KG_PER_M3};
use crate::dynamics::forces::{Bond, Surface};
use crate::dynamics::particles::Body;
use crate::dynamics::species::Species;
use crate::moment::MomentLaw;
use glam::DVec3;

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

impl CellBody {
    /// The cell of `model` centred at `centre` (m) with its disc normal along `normal`, in a
    /// fluid of viscosity `viscosity` (Pa·s).
    pub fn new(model: &CellModel, centre: DVec3, normal: DVec3, viscosity: f64) -> CellBody {
        let mesh = model.build_mesh();
        let n = mesh.nodes.len();
        let volume = mesh.volume();
        CellBody {
            nodes: mesh.placed(centre, normal.normalize()),
            species: Species {
                name: "cell node".into(),
                radius_m: model.node_radius_m(),
                law: MomentLaw::non_magnetic(),
                friction_n_s_per_m: model.node_friction(&mesh, viscosity, normal),
                mass_kg: CELL_DENSITY_KG_PER_M3 * volume / n as f64,
                weight_n: DVec3::ZERO,
                contact_stiffness_n_per_m: model.node_stiffness_n_per_m,
                touches_own_kind: false,
                bead: false,
            },
            bonds: model.bonds(&mesh),
            surface: model.surface(&mesh),
            volume_m3: volume,
        }
    }
}

impl Body for CellBody {
    fn species(&self) -> &Species {
        &self.species
    }
    fn nodes(&self) -> &[DVec3] {
        &self.nodes
    }
    fn bonds(&self) -> &[Bond] {
        &self.bonds
    }
    fn surface(&self) -> Option<&Surface> {
        self.surface.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::drag::{equivalent_spheroid, oblate_spheroid_friction};
    use crate::cell::model::CellDrag;

    #[test]
    fn a_cell_body_is_the_models_mesh_placed_and_its_drag_the_spheroids() {
        let centre = DVec3::new(1e-6, -20e-6, 0.5e-6);
        let eta = 0.015;
        let model = CellModel::default();
        let body = CellBody::new(&model, centre, DVec3::Y, eta);
        let n = body.nodes.len();
        assert!((550..700).contains(&n), "{n} nodes");
        let mean = body.nodes.iter().copied().sum::<DVec3>() / n as f64;
        assert!((mean - centre).length() < 1e-9, "{mean}");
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
        assert!(!body.species.touches_own_kind && !body.species.is_magnetic());
        assert_eq!(body.species.contact_stiffness_n_per_m, 0.05);
        // The paper's law: no linear part; zone constants 500..200 N/m².
        assert!(body.bonds.iter().all(|b| b.k1_n_per_m == 0.0));
        assert!(body.bonds.iter().any(|b| b.ks_n_per_m2 == 500.0));
        assert!(body.bonds.iter().any(|b| b.ks_n_per_m2 == 200.0));
        let per_node = CellModel {
            drag: CellDrag::PerNode,
            ..CellModel::with_law(
                crate::cell::model::CellLaw::LinearQuadratic,
                1.0,
                5.8e-6,
                0.5e-6,
            )
        };
        let per_node = CellBody::new(&per_node, centre, DVec3::Y, eta);
        let r = 0.25e-6;
        assert!(
            (per_node.species.friction_n_s_per_m / (6.0 * std::f64::consts::PI * eta * r) - 1.0)
                .abs()
                < 1e-12
        );
        assert!(per_node.bonds.iter().all(|b| b.k1_n_per_m == 5.8e-6));
    }
}
