//! A cell placed among the particles: the nodes of its model's mesh at a centre with a disc
//! normal, their species (radius half the spacing, non-magnetic, the model's drag shared among
//! them, its contact stiffness; they do not touch each other: their bonds hold them apart), the
//! bonds of its edges and its membrane terms, and its nucleus if it has one (a particle of its
//! own species at the centre, touching the nodes). The one way a study or a scenario puts a cell in a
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
    /// The nucleus: its species and position (m), if the model has one.
    pub nucleus: Option<(Species, DVec3)>,
    /// The unit axis it was placed with (the disc's normal).
    pub axis: DVec3,
}

impl CellBody {
    /// The cell of `model` centred at `centre` (m) with its disc normal along `normal`, in a
    /// fluid of viscosity `viscosity` (Pa·s).
    pub fn new(model: &CellModel, centre: DVec3, normal: DVec3, viscosity: f64) -> CellBody {
        let mesh = model.build_mesh();
        let n = mesh.nodes.len();
        let volume = mesh.volume();
        let (node_friction, nucleus_friction) = model.frictions(&mesh, viscosity, normal);
        let r_nucleus = model.nucleus_radius_m();
        let nucleus_volume = crate::constants::sphere_volume(r_nucleus);
        let particle = |name: &str, radius_m, friction, mass_kg| Species {
            name: String::from(name),
            radius_m,
            law: MomentLaw::non_magnetic(),
            friction_n_s_per_m: friction,
            mass_kg,
            weight_n: DVec3::ZERO,
            contact_stiffness_n_per_m: model.node_stiffness_n_per_m,
            touches_own_kind: false,
            bead: false,
            adhesion: None,
        };
        let node_mass = CELL_DENSITY_KG_PER_M3 * (volume - nucleus_volume) / n as f64;
        let nucleus_mass = CELL_DENSITY_KG_PER_M3 * nucleus_volume;
        CellBody {
            nodes: mesh.placed(centre, normal.normalize()),
            species: Species {
                adhesion: model.adhesion,
                ..particle("cell node", model.node_radius_m(), node_friction, node_mass)
            },
            bonds: model.bonds(&mesh),
            surface: model.surface(&mesh),
            volume_m3: volume,
            axis: normal.normalize(),
            nucleus: (r_nucleus > 0.0).then(|| {
                let nucleus = particle("nucleus", r_nucleus, nucleus_friction, nucleus_mass);
                (nucleus, centre)
            }),
        }
    }
}

impl CellBody {
    /// Moves the whole cell (nodes and nucleus) by `by` (m).
    pub fn translate(&mut self, by: DVec3) {
        self.nodes.iter_mut().for_each(|p| *p += by);
        if let Some((_, p)) = self.nucleus.as_mut() {
            *p += by;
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
    fn inner(&self) -> Option<(&Species, DVec3)> {
        self.nucleus.as_ref().map(|(s, p)| (s, *p))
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

    #[test]
    fn a_spherical_cell_shares_the_spheres_drag_with_its_nucleus() {
        let eta = 0.015;
        let model = CellModel {
            shape: crate::cell::CellShape::Sphere { diameter_m: 12e-6 },
            nucleus_diameter_m: 7.5e-6,
            ..CellModel::with_law(
                crate::cell::model::CellLaw::LinearQuadratic,
                0.0,
                2.6e-3,
                1e-6,
            )
        };
        let centre = DVec3::new(0.0, -30e-6, 1e-6);
        let body = CellBody::new(&model, centre, DVec3::Y, eta);
        let n = body.nodes.len() as f64;
        let (nucleus, at) = body.nucleus.clone().expect("a nucleus");
        assert_eq!(
            (at, nucleus.radius_m, nucleus.name.as_str()),
            (centre, 3.75e-6, "nucleus")
        );
        // Every node on the sphere, the nucleus clear of them.
        for p in &body.nodes {
            let r = (*p - centre).length();
            assert!((r - 6e-6).abs() < 1e-12, "{r:e}");
            assert!(r - body.species.radius_m > nucleus.radius_m);
        }
        // The whole cell's friction: the Stokes drag of the (inscribed) sphere, shared by radius.
        let total = body.species.friction_n_s_per_m * n + nucleus.friction_n_s_per_m;
        let (a, b) = equivalent_spheroid(12e-6, body.volume_m3);
        let (broad, edge) = oblate_spheroid_friction(eta, a, b);
        assert!((total / broad - 1.0).abs() < 1e-12);
        assert!(
            (edge / broad - 1.0).abs() < 0.01,
            "nearly a sphere: {edge:e} {broad:e}"
        );
        let stokes = 6.0 * std::f64::consts::PI * eta * 6e-6;
        assert!(
            (total / stokes - 1.0).abs() < 0.02,
            "{total:e} vs {stokes:e}"
        );
        let ratio = nucleus.friction_n_s_per_m / body.species.friction_n_s_per_m;
        assert!((ratio - 3.75 / 0.5).abs() < 1e-9, "{ratio}");
        // One bond constant on a sphere: the first zone's.
        assert!(body
            .bonds
            .iter()
            .all(|b| b.ks_n_per_m2 == 0.0 && b.k1_n_per_m == 2.6e-3));
    }
}
