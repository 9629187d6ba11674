//! The cell model: resting shape, mesh, spring law and zone constants, membrane terms, drag and
//! node contact stiffness — everything that makes a cell, whatever study puts it where. Its
//! bonds and membrane terms are built from its mesh here, and [`super::body::CellBody`] places
//! it among the particles.

use super::drag::{equivalent_spheroid, oblate_spheroid_friction};
use super::{CellShape, Mesh, MeshKind};
use crate::dynamics::forces::{Bond, Surface};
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
pub const CELL_DENSITY_KG_PER_M3: f64 = 1.1e3;

/// A cell: its shape and mesh, the law and constants of its bonds, its membrane terms, the drag
/// of its nodes and their contact stiffness.
#[derive(Clone, Debug, PartialEq)]
pub struct CellModel {
    /// Resting shape.
    pub shape: CellShape,
    /// Diameter of the nucleus, m (0: none): one stiff particle at the cell's centre that the
    /// membrane nodes cannot pass (it touches them through the ordinary contacts).
    pub nucleus_diameter_m: f64,
    /// Node spacing of the mesh, m (node radius: half of it).
    pub spacing_m: f64,
    /// The mesh: a triangulation or the paper's orthogonal grid.
    pub mesh: MeshKind,
    /// Quadratic spring constants k_s of the four concentric zones from the centre to the rim
    /// (by the distance of a bond's midpoint from the axis, in quarters of the rim radius),
    /// N/m² (the paper: [`PAPER_KS_N_PER_M2`]).
    pub ks_n_per_m2: [f64; 4],
    /// Linear spring constant k₁ of every bond, N/m (0: the paper's law).
    pub k1_n_per_m: f64,
    /// Global area constraint k_A, N/m (0: none; `dynamics::forces::Surface`).
    pub area_stiffness_n_per_m: f64,
    /// Global volume constraint k_V, N/m² (0: none).
    pub volume_stiffness_n_per_m2: f64,
    /// Bending stiffness k_b of each mesh edge, J (0: none).
    pub bending_stiffness_j: f64,
    /// Local area stiffness k_a of each triangle, N/m (0: none).
    pub local_area_stiffness_n_per_m: f64,
    /// Drag of the nodes.
    pub drag: CellDrag,
    /// Contact stiffness of the nodes against beads, walls and other cells, N/m.
    pub node_stiffness_n_per_m: f64,
    /// How the membrane nodes bind to the beads (antigen on the cell), if they do.
    pub adhesion: Option<crate::dynamics::adhesion::AdhesionSpec>,
}

impl Default for CellModel {
    /// The paper's cell: zone constants 500…200 N/m², quadratic law, no membrane terms, on the
    /// 0.5 µm triangulation, with the spheroid's drag and 0.05 N/m node contacts.
    fn default() -> Self {
        CellModel {
            shape: CellShape::default(),
            nucleus_diameter_m: 0.0,
            spacing_m: 0.5e-6,
            mesh: MeshKind::Triangles,
            ks_n_per_m2: PAPER_KS_N_PER_M2,
            k1_n_per_m: 0.0,
            area_stiffness_n_per_m: 0.0,
            volume_stiffness_n_per_m2: 0.0,
            bending_stiffness_j: 0.0,
            local_area_stiffness_n_per_m: 0.0,
            drag: CellDrag::Spheroid,
            node_stiffness_n_per_m: 0.05,
            adhesion: None,
        }
    }
}

impl CellModel {
    /// The paper's cell with `law`, the zone constants times `ks_scale`, k1 (N/m, unused by
    /// `paper`) and a node spacing (m).
    pub fn with_law(law: CellLaw, ks_scale: f64, k1: f64, spacing: f64) -> CellModel {
        CellModel {
            spacing_m: spacing,
            ks_n_per_m2: PAPER_KS_N_PER_M2.map(|k| k * ks_scale),
            k1_n_per_m: match law {
                CellLaw::Paper => 0.0,
                CellLaw::LinearQuadratic => k1,
            },
            ..CellModel::default()
        }
    }

    /// The membrane model of docs/CELL.md at `spacing` (m): bending [`MEMBRANE_BENDING_J`] and
    /// the paper's constants times [`MEMBRANE_KS_SCALE`].
    pub fn membrane(spacing: f64) -> CellModel {
        CellModel {
            bending_stiffness_j: MEMBRANE_BENDING_J,
            ..CellModel::with_law(CellLaw::Paper, MEMBRANE_KS_SCALE, 0.0, spacing)
        }
    }

    /// The mesh of the shape at the spacing, centred at the origin with its axis along z.
    pub fn build_mesh(&self) -> Mesh {
        Mesh::of(self.mesh, &self.shape, self.spacing_m)
    }

    /// Radius of a node, m: half the spacing.
    pub fn node_radius_m(&self) -> f64 {
        0.5 * self.spacing_m
    }

    /// The bonds of the mesh edges at their rest lengths, with the zone constants: on the disc
    /// by the distance of a bond's midpoint from the axis, on a sphere the first zone's
    /// constant for every bond (a sphere has one zone).
    pub fn bonds(&self, mesh: &Mesh) -> Vec<Bond> {
        let rim = self.shape.radius();
        let zoned = matches!(self.shape, CellShape::EvansFung(_));
        mesh.edges
            .iter()
            .map(|&(i, j)| {
                let (p, q) = (mesh.nodes[i as usize], mesh.nodes[j as usize]);
                let mid = 0.5 * (p + q);
                let zone = if zoned {
                    ((mid.truncate().length() / rim * 4.0) as usize).min(3)
                } else {
                    0
                };
                Bond {
                    a: i,
                    b: j,
                    rest_m: (p - q).length(),
                    k1_n_per_m: self.k1_n_per_m,
                    ks_n_per_m2: self.ks_n_per_m2[zone],
                }
            })
            .collect()
    }

    /// The membrane terms on `mesh` (global area and volume, local area, bending) for node
    /// indices 0…; `None` when every one of their stiffnesses is zero.
    pub fn surface(&self, mesh: &Mesh) -> Option<Surface> {
        let on = [
            self.area_stiffness_n_per_m,
            self.volume_stiffness_n_per_m2,
            self.bending_stiffness_j,
            self.local_area_stiffness_n_per_m,
        ]
        .iter()
        .any(|k| *k > 0.0);
        on.then(|| {
            Surface::new(
                mesh.triangles.clone(),
                mesh.area(),
                mesh.volume(),
                self.area_stiffness_n_per_m,
                self.volume_stiffness_n_per_m2,
            )
            .with_bending(self.bending_stiffness_j, &mesh.nodes)
            .with_local_area(self.local_area_stiffness_n_per_m, &mesh.nodes)
        })
    }

    /// Radius of the nucleus, m (0: none).
    pub fn nucleus_radius_m(&self) -> f64 {
        0.5 * self.nucleus_diameter_m
    }

    /// Friction (N·s/m) of one node of `mesh` and of the nucleus (0 without one) in a fluid of
    /// viscosity `viscosity` (Pa·s) for a cell whose disc normal is `normal`. `per-node`: the
    /// Stokes friction 6πη·r of each particle. `spheroid`: the Stokes friction of the oblate
    /// spheroid of the cell's diameter and mesh volume (a sphere's for a spherical cell) shared
    /// among the nodes and the nucleus in proportion to their radii.
    pub fn frictions(&self, mesh: &Mesh, viscosity: f64, normal: DVec3) -> (f64, f64) {
        let (node, nucleus) = (self.node_radius_m(), self.nucleus_radius_m());
        match self.drag {
            CellDrag::PerNode => {
                let stokes = 6.0 * std::f64::consts::PI * viscosity;
                (stokes * node, stokes * nucleus)
            }
            CellDrag::Spheroid => {
                let d = self.shape.diameter_m();
                let total = spheroid_node_friction(viscosity, d, mesh.volume(), normal, 1);
                let per_radius = total / (mesh.nodes.len() as f64 * node + nucleus);
                (per_radius * node, per_radius * nucleus)
            }
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_zone_has_bonds_at_their_rest_lengths() {
        let model = CellModel::default();
        let mesh = model.build_mesh();
        let bonds = model.bonds(&mesh);
        for k in model.ks_n_per_m2 {
            assert!(bonds.iter().any(|b| b.ks_n_per_m2 == k));
        }
        assert!(bonds.iter().all(|b| b.rest_m > 0.0));
        assert_eq!(bonds.len(), mesh.edges.len());
        assert!(model.surface(&mesh).is_none());
        assert!(CellModel::membrane(0.5e-6).surface(&mesh).is_some());
    }

    /// Energy density (J/m²) of a flat triangular lattice of spacing `a` (m) of bonds `bond`
    /// under the pure shear x → (1 + ε)x, y → (1 − ε)y: the six bonds of one node, each shared
    /// with its neighbour, over the area √3a²/2 of a node.
    fn shear_energy_density(bond: Bond, a: f64, eps: f64) -> f64 {
        let strain = |v: DVec3| DVec3::new((1.0 + eps) * v.x, (1.0 - eps) * v.y, 0.0);
        let six: f64 = (0..6)
            .map(|k| {
                let t = k as f64 * std::f64::consts::FRAC_PI_3;
                let edge = a * DVec3::new(t.cos(), t.sin(), 0.0);
                0.5 * bond.energy(strain(edge).length())
            })
            .sum();
        six / (3f64.sqrt() / 2.0 * a * a)
    }

    #[test]
    fn linear_springs_on_a_triangular_sheet_give_the_shear_modulus_root3_k_over_4() {
        // 2-D elasticity: pure shear of strain ε stores W = 2µε² per area.
        let (k, a) = (5.8e-6, 0.5e-6);
        let linear = Bond {
            a: 0,
            b: 1,
            rest_m: a,
            k1_n_per_m: k,
            ks_n_per_m2: 0.0,
        };
        for eps in [1e-3, 1e-4] {
            let mu = shear_energy_density(linear, a, eps) / (2.0 * eps * eps);
            let expect = 3f64.sqrt() * k / 4.0;
            assert!(
                (mu / expect - 1.0).abs() < 5.0 * eps,
                "{eps}: {mu:e} vs {expect:e}"
            );
        }
        // The paper's quadratic law has no modulus at rest: W/(2ε²) vanishes with ε.
        let quadratic = Bond {
            k1_n_per_m: 0.0,
            ks_n_per_m2: 500.0,
            ..linear
        };
        let mu = |eps: f64| shear_energy_density(quadratic, a, eps) / (2.0 * eps * eps);
        assert!(mu(1e-4) < 0.11 * mu(1e-3) && mu(1e-3) > 0.0);
    }

    /// A strip of a triangulated cylinder of radius `r` (m) along z, or the same strip
    /// unrolled flat (`flat`): `across` nodes per ring π/60 of arc apart, `rings` rings a height
    /// √3/2 of the arc spacing apart, every other ring turned by half a step; the triangles
    /// between rings, consistently oriented.
    fn strip(r: f64, across: u32, rings: u32, flat: bool) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let step = std::f64::consts::PI / 60.0;
        let h = 3f64.sqrt() / 2.0 * r * step;
        let node = |ring: u32, k: u32| ring * across + k;
        let mut pos = Vec::new();
        for ring in 0..rings {
            for k in 0..across {
                let t = (k as f64 + 0.5 * (ring % 2) as f64) * step;
                let z = ring as f64 * h;
                pos.push(if flat {
                    DVec3::new(r * t, 0.0, z)
                } else {
                    DVec3::new(r * t.cos(), r * t.sin(), z)
                });
            }
        }
        let mut triangles = Vec::new();
        for ring in 0..rings - 1 {
            for k in 0..across - 1 {
                let (a, b) = (node(ring, k), node(ring, k + 1));
                let (c, d) = (node(ring + 1, k), node(ring + 1, k + 1));
                if ring % 2 == 0 {
                    triangles.extend([[a, b, c], [b, d, c]]);
                } else {
                    triangles.extend([[a, d, c], [a, b, d]]);
                }
            }
        }
        (pos, triangles)
    }

    #[test]
    fn hinges_on_a_cylinder_bend_with_the_helfrich_modulus_root3_kb_over_2() {
        // Helfrich: a cylinder of radius R stores κ/(2R²) per area. Strips of the cylinder whose
        // rest shape is the flat strip; the energy's edge and end parts cancel in the double
        // difference over two widths and two lengths, which leaves the area term alone.
        let (r, k_b) = (5e-6, 2.3e-19);
        let energy = |across: u32, rings: u32| {
            let (pos, triangles) = strip(r, across, rings, false);
            let (flat, _) = strip(r, across, rings, true);
            let ids: Vec<u32> = (0..pos.len() as u32).collect();
            let surface = Surface::new(triangles, 1.0, 1.0, 0.0, 0.0).with_bending(k_b, &flat);
            surface.energy(&pos, &ids)
        };
        let area_term = energy(40, 40) - energy(20, 40) - energy(40, 20) + energy(20, 20);
        let a = r * std::f64::consts::PI / 60.0;
        let area = 20.0 * a * 20.0 * 3f64.sqrt() / 2.0 * a;
        let kappa = 3f64.sqrt() / 2.0 * k_b;
        let expect = kappa / (2.0 * r * r);
        let got = area_term / area;
        assert!(
            (got / expect - 1.0).abs() < 1e-3,
            "{got:e} J/m² vs {expect:e} J/m²"
        );
    }
}
