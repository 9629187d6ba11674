//! `[[cells]]`: cells placed in the channel at the start of a run, each a body of nodes and
//! bonds (the model of `magbeads stretch`, docs/CELL.md); `[[cell_types]]`: named cell models
//! that a cell (or an inflow) refers to, besides the presets of [`super::presets`].

use crate::cell::body::CellBody;
use crate::cell::model::{CellDrag, CellLaw, CellModel};
use crate::cell::{CellShape, EvansFung, MeshKind};
use crate::dynamics::adhesion::AdhesionSpec;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The resting shape of a cell type.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShapeKind {
    /// The red cell's biconcave disc (Evans–Fung), 7.82 µm unless `diameter_m` says otherwise.
    #[default]
    EvansFung,
    /// A spherical capsule of `diameter_m` (a white or a tumour cell).
    Sphere,
}

/// One cell of a scenario (`[[cells]]`), or one cell type (`[[cell_types]]`: a name and the
/// constants, no position).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CellSpec {
    /// `[[cell_types]]` only: the name that cells and inflows refer to.
    #[serde(skip_serializing_if = "String::is_empty")]
    pub name: String,
    /// `[[cells]]` only: the cell type whose constants this cell takes (a name of
    /// `[[cell_types]]` or a preset: "rbc", "wbc", "ctc"); "" = the constants of this entry.
    #[serde(skip_serializing_if = "String::is_empty")]
    pub cell_type: String,
    /// Centre of the cell at the start, m.
    pub center_m: [f64; 3],
    /// Unit normal of the disc plane at the start (default along the flow, +y).
    pub normal: [f64; 3],
    /// Resting shape: "evans-fung" (the red cell's disc) or "sphere".
    pub shape: ShapeKind,
    /// Diameter, m: the sphere's (required) or the disc's (default 7.82 µm).
    pub diameter_m: Option<f64>,
    /// Diameter of a nucleus at the centre, m (0 = none; spheres only): one stiff particle
    /// that the membrane nodes cannot pass.
    pub nucleus_diameter_m: f64,
    /// Spring law: "paper" (F = ks·δ|δ|) or "linear-quadratic" (F = k1·δ + ks·δ|δ|).
    pub law: CellLaw,
    /// Factor on the paper's zone constants ks = 500, 400, 300, 200 N/m².
    pub ks_scale: f64,
    /// Linear constant k1 of `linear-quadratic`, N/m (unused by `paper`).
    #[serde(rename = "k1_N_per_m")]
    pub k1_n_per_m: f64,
    /// Node spacing of the mesh, m (node radius: half of it).
    pub spacing_m: f64,
    /// Drag of the nodes: "spheroid" (the whole cell drags as the oblate spheroid of its size in
    /// its starting orientation) or "per-node" (6πη·r per node, the paper's).
    pub drag: CellDrag,
    /// The mesh: "triangles" (a triangulation) or "grid" (the paper's orthogonal grid).
    pub mesh: MeshKind,
    /// Contact stiffness of the nodes, N/m.
    #[serde(rename = "node_stiffness_N_per_m")]
    pub node_stiffness_n_per_m: f64,
    /// Global area constraint k_A, N/m (0: none): E = k_A·(A − A0)²/(2·A0).
    #[serde(rename = "area_stiffness_N_per_m")]
    pub area_stiffness_n_per_m: f64,
    /// Global volume constraint k_V, N/m² (0: none): E = k_V·(V − V0)²/(2·V0).
    #[serde(rename = "volume_stiffness_N_per_m2")]
    pub volume_stiffness_n_per_m2: f64,
    /// Bending stiffness k_b of each hinge of the mesh, J (0: none): E = k_b·(φ − φ0)²/2.
    #[serde(rename = "bending_stiffness_J")]
    pub bending_stiffness_j: f64,
    /// Local area stiffness k_a of each triangle, N/m (0: none): E = k_a·(A_t − A_t0)²/(2·A_t0).
    #[serde(rename = "local_area_stiffness_N_per_m")]
    pub local_area_stiffness_n_per_m: f64,
    /// Adhesion of the membrane nodes to the (antibody-coated) beads: `{ on_rate_per_s,
    /// reach_m, bond_stiffness_N_per_m, rest_length_m, off_rate_per_s, bell_force_N }`; none
    /// by default (red cells carry no antigen).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adhesion: Option<AdhesionSpec>,
}

impl Default for CellSpec {
    fn default() -> Self {
        CellSpec {
            name: String::new(),
            cell_type: String::new(),
            center_m: [0.0, 0.0, 0.0],
            normal: [0.0, 1.0, 0.0],
            shape: ShapeKind::EvansFung,
            diameter_m: None,
            nucleus_diameter_m: 0.0,
            law: CellLaw::Paper,
            ks_scale: 1.0,
            k1_n_per_m: 5.8e-6,
            spacing_m: 0.5e-6,
            drag: CellDrag::Spheroid,
            mesh: MeshKind::Triangles,
            node_stiffness_n_per_m: 0.05,
            area_stiffness_n_per_m: 0.0,
            volume_stiffness_n_per_m2: 0.0,
            bending_stiffness_j: 0.0,
            local_area_stiffness_n_per_m: 0.0,
            adhesion: None,
        }
    }
}

/// Finest and coarsest node spacing of a cell, m (about 2400 and 20 nodes).
pub const CELL_SPACING_RANGE_M: (f64, f64) = (0.25e-6, 2e-6);

impl CellSpec {
    /// The resting shape of the entry (a sphere without a diameter has diameter 0, which
    /// validation refuses).
    pub fn cell_shape(&self) -> CellShape {
        match self.shape {
            ShapeKind::EvansFung => {
                let disc = EvansFung::default();
                CellShape::EvansFung(EvansFung {
                    diameter_m: self.diameter_m.unwrap_or(disc.diameter_m),
                    ..disc
                })
            }
            ShapeKind::Sphere => CellShape::Sphere {
                diameter_m: self.diameter_m.unwrap_or(0.0),
            },
        }
    }

    /// The cell model of the entry (shape, nucleus, law, constants, spacing, mesh, membrane
    /// terms, drag, node stiffness; not where it starts).
    pub fn model(&self) -> CellModel {
        CellModel {
            shape: self.cell_shape(),
            nucleus_diameter_m: self.nucleus_diameter_m,
            area_stiffness_n_per_m: self.area_stiffness_n_per_m,
            volume_stiffness_n_per_m2: self.volume_stiffness_n_per_m2,
            bending_stiffness_j: self.bending_stiffness_j,
            local_area_stiffness_n_per_m: self.local_area_stiffness_n_per_m,
            mesh: self.mesh,
            drag: self.drag,
            node_stiffness_n_per_m: self.node_stiffness_n_per_m,
            adhesion: self.adhesion,
            ..CellModel::with_law(self.law, self.ks_scale, self.k1_n_per_m, self.spacing_m)
        }
    }

    /// This entry with the constants of cell type `kind` (its name in `cell_type`): what a
    /// cell that names a type is.
    pub fn of_type(&self, kind: &CellSpec) -> CellSpec {
        CellSpec {
            name: String::new(),
            cell_type: kind.name.clone(),
            center_m: self.center_m,
            normal: self.normal,
            ..kind.clone()
        }
    }

    /// The first key of this entry's model constants (not `name`, `cell_type`, `center_m`,
    /// `normal`) whose value differs from the default, if any: what a cell that names a type
    /// must not set.
    pub fn first_model_key_set(&self) -> Option<String> {
        let plain = CellSpec {
            name: self.name.clone(),
            cell_type: self.cell_type.clone(),
            center_m: self.center_m,
            normal: self.normal,
            ..CellSpec::default()
        };
        let table = |c: &CellSpec| toml::Table::try_from(c).unwrap_or_default();
        let (mine, default) = (table(self), table(&plain));
        mine.keys()
            .chain(default.keys())
            .find(|k| mine.get(*k) != default.get(*k))
            .cloned()
    }

    /// The cell at its start (centre and normal of the entry) in a fluid of viscosity
    /// `viscosity` (Pa·s).
    pub fn body(&self, viscosity: f64) -> CellBody {
        CellBody::new(
            &self.model(),
            DVec3::from_array(self.center_m),
            DVec3::from_array(self.normal),
            viscosity,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cell_pressed_onto_a_wall_stays_in_the_channel() {
        // A coarse cell lying flat 1 µm below the top wall (z = +10 µm), every node pushed up:
        // 2e-9 N in all, four times its spheroid drag at the mean flow speed.
        let s = crate::scenario::Scenario {
            cells: vec![CellSpec {
                center_m: [0.0, 0.0, 7.5e-6],
                normal: [0.0, 0.0, 1.0],
                spacing_m: 1e-6,
                ..CellSpec::default()
            }],
            ..Default::default()
        };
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
    fn a_tumour_cell_pushed_across_the_flow_carries_its_nucleus() {
        // The ctc preset with 1 nN across the flow on its membrane's nodes alone: the nodes
        // reach the nucleus and push it along, so the whole cell drifts at F over the friction
        // of nodes and nucleus together, the nucleus inside.
        let s = crate::scenario::Scenario {
            cells: vec![CellSpec {
                cell_type: "ctc".into(),
                center_m: [-8e-6, -20e-6, 0.0],
                ..CellSpec::default()
            }],
            ..Default::default()
        };
        s.validate().unwrap();
        let mut sim = s.simulation(Vec::new());
        let n = sim.state.pos.len();
        let nucleus = n - 1;
        let kinds = (sim.state.species_of[0], sim.state.species_of[nucleus]);
        assert_eq!(sim.species[kinds.1 as usize].name, "nucleus");
        let push = 1e-9;
        let per_node = DVec3::new(push / nucleus as f64, 0.0, 0.0);
        sim.terms.push(Box::new(crate::dynamics::forces::External {
            forces: (0..nucleus as u32).map(|i| (i, per_node)).collect(),
        }));
        let friction = sim.species[kinds.0 as usize].friction_n_s_per_m * nucleus as f64
            + sim.species[kinds.1 as usize].friction_n_s_per_m;
        let centroid = |p: &[DVec3]| p[..nucleus].iter().copied().sum::<DVec3>() / nucleus as f64;
        let mut run_to = |t: f64| {
            while sim.state.time_s < t {
                sim.step(t).unwrap();
            }
            (centroid(&sim.state.pos), sim.state.pos[nucleus])
        };
        let (start, _) = run_to(6e-3);
        let (end, at) = run_to(12e-3);
        let speed = (end.x - start.x) / 6e-3;
        assert!(
            (speed / (push / friction) - 1.0).abs() < 0.02,
            "{speed:e} m/s against {:e}",
            push / friction
        );
        // Contact between the nucleus and its nearest nodes (measured 1.80 µm off the centre,
        // nested a little between nodes); a nucleus through the membrane would be far beyond.
        let room = 6e-6 - 0.5e-6 - 3.75e-6;
        let offset = (at - end).length();
        assert!(
            offset < room + 0.1e-6,
            "nucleus {offset:e} m off the centre"
        );
        assert!(
            end.x - at.x > 0.5 * room,
            "the nodes push it: {:e}",
            end.x - at.x
        );
    }
}
