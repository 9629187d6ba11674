//! `[[cells]]`: red blood cells placed in the channel at the start of a run, each a body of
//! nodes and bonds (the model of `magbeads stretch`, docs/CELL.md).

use crate::cell::body::CellBody;
use crate::cell::model::{CellDrag, CellLaw, CellModel};
use crate::cell::MeshKind;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// One red blood cell of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CellSpec {
    /// Centre of the cell at the start, m.
    pub center_m: [f64; 3],
    /// Unit normal of the disc plane at the start (default along the flow, +y).
    pub normal: [f64; 3],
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
}

impl Default for CellSpec {
    fn default() -> Self {
        CellSpec {
            center_m: [0.0, 0.0, 0.0],
            normal: [0.0, 1.0, 0.0],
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
        }
    }
}

/// Finest and coarsest node spacing of a cell, m (about 2400 and 20 nodes).
pub const CELL_SPACING_RANGE_M: (f64, f64) = (0.25e-6, 2e-6);

impl CellSpec {
    /// The cell model of the entry (law, constants, spacing, mesh, membrane terms, drag, node
    /// stiffness; not where it starts).
    pub fn model(&self) -> CellModel {
        CellModel {
            area_stiffness_n_per_m: self.area_stiffness_n_per_m,
            volume_stiffness_n_per_m2: self.volume_stiffness_n_per_m2,
            bending_stiffness_j: self.bending_stiffness_j,
            local_area_stiffness_n_per_m: self.local_area_stiffness_n_per_m,
            mesh: self.mesh,
            drag: self.drag,
            node_stiffness_n_per_m: self.node_stiffness_n_per_m,
            ..CellModel::with_law(self.law, self.ks_scale, self.k1_n_per_m, self.spacing_m)
        }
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
}
