//! `[[cells]]`: red blood cells placed in the channel at the start of a run, each a body of
//! nodes and bonds (the model of `magbeads stretch`, docs/CELL.md).

use crate::cell::body::{CellBody, CellDrag, CellLaw};
use crate::cell::MeshKind;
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
    /// The cell as a body in a fluid of viscosity `viscosity` (Pa·s).
    pub fn body(&self, viscosity: f64) -> CellBody {
        CellBody::new(self, viscosity)
    }
}
