//! A closed triangulated mesh of the Evans–Fung surface: rings of nodes at equal arc-length
//! steps along the profile from each face's centre to the shared rim, as many nodes per ring as
//! its circumference holds at the node spacing (alternate rings turned by half a step), and the
//! strip between two neighbouring rings triangulated by walking both rings in angle. The edges
//! of the triangles are the springs of the cell (`docs/CELL.md`: a triangulation, not the
//! paper's orthogonal grid). Also a triangulated sphere (a subdivided icosahedron), for
//! spherical capsules.

use super::shape::{CellShape, EvansFung};
use glam::DVec3;
use std::collections::BTreeSet;

/// Which mesh models the cell's membrane.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MeshKind {
    /// A triangulation: a spring on every side of every triangle ([`Mesh::evans_fung`]).
    #[default]
    Triangles,
    /// The paper's orthogonal grid: springs on rings and meridians ([`Mesh::evans_fung_grid`]).
    Grid,
}

/// Nodes, triangles and edges of a closed surface.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    /// Node positions, m, in the cell's frame (axis along z, centre at the origin).
    pub nodes: Vec<DVec3>,
    /// Triangles (node indices), outward normal by the right-hand rule.
    pub triangles: Vec<[u32; 3]>,
    /// Edges (i < j), each once, sorted.
    pub edges: Vec<(u32, u32)>,
}

/// Samples of the upper half-profile per arc-length step, for the arc-length table.
const PROFILE_SAMPLES: usize = 4000;

/// The upper half-profile sampled finely in its parameter, with the arc length at each sample.
fn arc_table(shape: &EvansFung) -> (Vec<(f64, f64)>, Vec<f64>) {
    let n = PROFILE_SAMPLES;
    let pts: Vec<(f64, f64)> = (0..=n)
        .map(|k| shape.profile(0.5 * std::f64::consts::PI * k as f64 / n as f64))
        .collect();
    let mut s = vec![0.0];
    for w in pts.windows(2) {
        let (dr, dz) = (w[1].0 - w[0].0, w[1].1 - w[0].1);
        s.push(s.last().unwrap() + (dr * dr + dz * dz).sqrt());
    }
    (pts, s)
}

/// Arc length of the upper half-profile from the centre to the rim, m.
pub fn profile_length(shape: &EvansFung) -> f64 {
    *arc_table(shape).1.last().unwrap()
}

/// Points (r, z) of the upper half-profile at `rings + 1` equal arc-length steps from the
/// centre (r = 0) to the rim (z = 0).
fn rings_along_profile(shape: &EvansFung, rings: usize) -> Vec<(f64, f64)> {
    let (pts, s) = arc_table(shape);
    let total = *s.last().unwrap();
    (0..=rings)
        .map(|k| {
            let target = total * k as f64 / rings as f64;
            let i = s.partition_point(|&x| x < target).clamp(1, pts.len() - 1);
            let f = (target - s[i - 1]) / (s[i] - s[i - 1]);
            let (a, b) = (pts[i - 1], pts[i]);
            (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1))
        })
        .collect()
}

/// Triangles of the strip between ring `a` (node indices in angle order, angles `ta`) and
/// ring `b` (further from the face's centre), walking both in angle. Their winding gives a
/// normal along −z (outward on the lower face); `flip` reverses it (the upper face).
fn stitch(a: &[(u32, f64)], b: &[(u32, f64)], flip: bool, out: &mut Vec<[u32; 3]>) {
    let tau = std::f64::consts::TAU;
    let (na, nb) = (a.len(), b.len());
    let (mut i, mut j) = (0usize, 0usize);
    // Angles unwrapped so that each ring's walk runs over one full turn.
    let angle =
        |ring: &[(u32, f64)], k: usize| ring[k % ring.len()].1 + tau * (k / ring.len()) as f64;
    while i < na || j < nb {
        let advance_a = j >= nb || (i < na && angle(a, i + 1) <= angle(b, j + 1));
        let tri = if advance_a {
            let t = [a[i % na].0, a[(i + 1) % na].0, b[j % nb].0];
            i += 1;
            t
        } else {
            let t = [a[i % na].0, b[(j + 1) % nb].0, b[j % nb].0];
            j += 1;
            t
        };
        if tri[0] != tri[1] && tri[1] != tri[2] && tri[0] != tri[2] {
            out.push(if flip { [tri[0], tri[2], tri[1]] } else { tri });
        }
    }
}

impl Mesh {
    /// The cell's shape as a mesh of `kind` at node spacing about `spacing` (m); a sphere is
    /// always triangulated (the grid is the paper's mesh of the disc).
    pub fn of(kind: MeshKind, shape: &CellShape, spacing: f64) -> Mesh {
        match (shape, kind) {
            (CellShape::EvansFung(disc), MeshKind::Triangles) => Mesh::evans_fung(disc, spacing),
            (CellShape::EvansFung(disc), MeshKind::Grid) => Mesh::evans_fung_grid(disc, spacing),
            (CellShape::Sphere { diameter_m }, _) => Mesh::sphere(0.5 * diameter_m, spacing),
        }
    }

    /// The Evans–Fung surface meshed at node spacing about `spacing` (m).
    pub fn evans_fung(shape: &EvansFung, spacing: f64) -> Mesh {
        let rings = (profile_length(shape) / spacing).round().max(2.0) as usize;
        let profile = rings_along_profile(shape, rings);
        let mut nodes = Vec::new();
        // Ring k of the upper face (k = 0 the centre node, k = rings the rim), then the lower
        // face's rings k = rings − 1 … 0, sharing the rim.
        // An even number of nodes per ring, and the rim ring unturned: the mesh is then
        // symmetric under x → −x and y → −y, with nodes at (±R, 0, 0).
        let ring_of = |r: f64, z: f64, phase: f64, nodes: &mut Vec<DVec3>| -> Vec<(u32, f64)> {
            let count = 2 * ((std::f64::consts::PI * r / spacing).round() as usize).max(3);
            let count = if r == 0.0 { 1 } else { count };
            (0..count)
                .map(|m| {
                    let t = (m as f64 + phase) * std::f64::consts::TAU / count as f64;
                    nodes.push(DVec3::new(r * t.cos(), r * t.sin(), z));
                    ((nodes.len() - 1) as u32, t)
                })
                .collect()
        };
        let phase = |k: usize| if (rings - k) % 2 == 0 { 0.0 } else { 0.5 };
        let upper: Vec<Vec<(u32, f64)>> = (0..=rings)
            .map(|k| ring_of(profile[k].0, profile[k].1, phase(k), &mut nodes))
            .collect();
        let lower: Vec<Vec<(u32, f64)>> = (0..rings)
            .map(|k| ring_of(profile[k].0, -profile[k].1, phase(k), &mut nodes))
            .collect();
        let mut triangles = Vec::new();
        for k in 0..rings {
            stitch(&upper[k], &upper[k + 1], true, &mut triangles);
            let below = if k + 1 == rings {
                &upper[rings]
            } else {
                &lower[k + 1]
            };
            stitch(&lower[k], below, false, &mut triangles);
        }
        let mut edges = BTreeSet::new();
        for t in &triangles {
            for (p, q) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                edges.insert((p.min(q), p.max(q)));
            }
        }
        Mesh {
            nodes,
            triangles,
            edges: edges.into_iter().collect(),
        }
    }

    /// The paper's orthogonal grid on the Evans–Fung surface at node spacing about `spacing`
    /// (m): the same rings as [`Mesh::evans_fung`], each with the same number of nodes on the
    /// same meridians (as many as the rim holds at the spacing, an even number, so that nodes
    /// sit at (±R, 0, 0)), and a centre node on each face. The edges (the springs) run along
    /// the rings and the meridians, with spokes from each centre; the triangles (for the
    /// membrane terms, the area and the volume) split each quad of the grid along a diagonal
    /// that carries no spring.
    pub fn evans_fung_grid(shape: &EvansFung, spacing: f64) -> Mesh {
        let rings = (profile_length(shape) / spacing).round().max(2.0) as usize;
        let profile = rings_along_profile(shape, rings);
        let m = 2 * ((std::f64::consts::PI * shape.radius() / spacing).round() as usize).max(3);
        let mut nodes = Vec::new();
        let ring_at = |r: f64, z: f64, nodes: &mut Vec<DVec3>| -> Vec<u32> {
            let count = if r == 0.0 { 1 } else { m };
            (0..count)
                .map(|a| {
                    let t = a as f64 * std::f64::consts::TAU / m as f64;
                    nodes.push(DVec3::new(r * t.cos(), r * t.sin(), z));
                    (nodes.len() - 1) as u32
                })
                .collect()
        };
        // Rings 0 (centre) … rings (rim) of the upper face, then those of the lower face
        // sharing the rim.
        let upper: Vec<Vec<u32>> = (0..=rings)
            .map(|k| ring_at(profile[k].0, profile[k].1, &mut nodes))
            .collect();
        let mut lower: Vec<Vec<u32>> = (0..rings)
            .map(|k| ring_at(profile[k].0, -profile[k].1, &mut nodes))
            .collect();
        lower.push(upper[rings].clone());
        let mut triangles = Vec::new();
        let mut edges = BTreeSet::new();
        let mut edge = |p: u32, q: u32| {
            edges.insert((p.min(q), p.max(q)));
        };
        for (face, flip) in [(&upper, false), (&lower, true)] {
            for k in 0..rings {
                let (inner, outer) = (&face[k], &face[k + 1]);
                for a in 0..m {
                    let b = (a + 1) % m;
                    let (i0, i1) = (inner[a % inner.len()], inner[b % inner.len()]);
                    let (o0, o1) = (outer[a], outer[b]);
                    edge(o0, o1);
                    edge(i0, o0);
                    // Radial × tangential is outward on the upper face.
                    let mut add = |t: [u32; 3]| {
                        if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
                            triangles.push(if flip { [t[0], t[2], t[1]] } else { t });
                        }
                    };
                    add([i0, o0, o1]);
                    add([i0, o1, i1]);
                }
            }
        }
        Mesh {
            nodes,
            triangles,
            edges: edges.into_iter().collect(),
        }
    }

    /// Surface area, m².
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.nodes[i as usize]);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    /// Enclosed volume (divergence theorem over the oriented triangles), m³.
    pub fn volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.nodes[i as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    /// A sphere of `radius` (m) triangulated at node spacing about `spacing` (m): an
    /// icosahedron whose faces are cut into n² triangles (n the edge length over the spacing,
    /// rounded up), every node projected onto the sphere. The building block of a spherical
    /// capsule (a white or a tumour cell).
    pub fn sphere(radius: f64, spacing: f64) -> Mesh {
        let (corners, faces) = icosahedron();
        let edge = (corners[0] - corners[faces[0][1] as usize]).length() * radius;
        let n = (edge / spacing).ceil().max(1.0) as u32;
        // A node is a weighted sum of the corners (weights summing to n); the weights, keyed by
        // corner, name it whichever face it is reached from, so shared nodes are made once.
        let mut index: std::collections::BTreeMap<Vec<(u32, u32)>, u32> = Default::default();
        let mut nodes = Vec::new();
        let mut node = |weights: [(u32, u32); 3]| -> u32 {
            let mut key: Vec<(u32, u32)> = weights.into_iter().filter(|w| w.1 > 0).collect();
            key.sort_unstable();
            *index.entry(key).or_insert_with(|| {
                let p: DVec3 = weights
                    .iter()
                    .map(|&(c, w)| corners[c as usize] * w as f64)
                    .sum();
                nodes.push(p.normalize() * radius);
                nodes.len() as u32 - 1
            })
        };
        let mut triangles = Vec::new();
        for [a, b, c] in faces {
            // Grid point (i, j): i steps towards b, j towards c.
            let mut at = |i: u32, j: u32| node([(a, n - i - j), (b, i), (c, j)]);
            for i in 0..n {
                for j in 0..n - i {
                    let (p, q, r) = (at(i, j), at(i + 1, j), at(i, j + 1));
                    triangles.push([p, q, r]);
                    if i + j + 1 < n {
                        let s = at(i + 1, j + 1);
                        triangles.push([q, s, r]);
                    }
                }
            }
        }
        let mut edges = BTreeSet::new();
        for t in &triangles {
            for k in 0..3 {
                let (u, v) = (t[k], t[(k + 1) % 3]);
                edges.insert((u.min(v), u.max(v)));
            }
        }
        Mesh {
            nodes,
            triangles,
            edges: edges.into_iter().collect(),
        }
    }

    /// The nodes turned so that the disc's axis points along the unit vector `normal` and
    /// moved to `centre` (m).
    pub fn placed(&self, centre: DVec3, normal: DVec3) -> Vec<DVec3> {
        let rotation = glam::DQuat::from_rotation_arc(DVec3::Z, normal);
        self.nodes.iter().map(|p| centre + rotation * *p).collect()
    }
}

/// The unit icosahedron: its 12 corners and its 20 faces, wound outward.
fn icosahedron() -> ([DVec3; 12], [[u32; 3]; 20]) {
    let g = 0.5 * (1.0 + 5f64.sqrt());
    let c = [
        (-1.0, g, 0.0),
        (1.0, g, 0.0),
        (-1.0, -g, 0.0),
        (1.0, -g, 0.0),
        (0.0, -1.0, g),
        (0.0, 1.0, g),
        (0.0, -1.0, -g),
        (0.0, 1.0, -g),
        (g, 0.0, -1.0),
        (g, 0.0, 1.0),
        (-g, 0.0, -1.0),
        (-g, 0.0, 1.0),
    ]
    .map(|(x, y, z)| DVec3::new(x, y, z).normalize());
    let faces = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    (c, faces)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    #[test]
    fn the_sphere_mesh_is_closed_outward_and_converges_to_the_sphere() {
        let r = 6e-6;
        for spacing in [2e-6, 1e-6, 0.5e-6] {
            let m = Mesh::sphere(r, spacing);
            // Closed: every edge in exactly two triangles, once in each direction.
            let mut directed: HashMap<(u32, u32), usize> = HashMap::new();
            for t in &m.triangles {
                for k in 0..3 {
                    *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
                }
            }
            assert!(
                directed.values().all(|&c| c == 1),
                "an edge repeats its direction"
            );
            assert!(directed
                .keys()
                .all(|&(u, v)| directed.contains_key(&(v, u))));
            // Euler: V − E + F = 2; every node on the sphere.
            let (v, e, f) = (m.nodes.len(), m.edges.len(), m.triangles.len());
            assert_eq!(v + f, e + 2, "V {v}, E {e}, F {f}");
            assert!(m.nodes.iter().all(|p| (p.length() - r).abs() < 1e-12 * r));
            // Outward (positive volume), area and volume approach 4πr² and 4πr³/3 from below
            // as the spacing falls (the inscribed polyhedron's error goes as spacing²).
            let (area, volume) = (m.area(), m.volume());
            let (a0, v0) = (
                4.0 * std::f64::consts::PI * r * r,
                4.0 / 3.0 * std::f64::consts::PI * r.powi(3),
            );
            let bound = 0.5 * (spacing / r).powi(2);
            assert!(
                area < a0 && (a0 - area) / a0 < bound,
                "{spacing}: area {area:e}"
            );
            assert!(volume > 0.0 && volume < v0 && (v0 - volume) / v0 < 1.5 * bound);
            // Edge lengths near the spacing.
            let mean: f64 = m
                .edges
                .iter()
                .map(|&(u, w)| (m.nodes[u as usize] - m.nodes[w as usize]).length())
                .sum::<f64>()
                / e as f64;
            assert!(
                mean < 1.2 * spacing && mean > 0.6 * spacing,
                "{spacing}: mean edge {mean:e}"
            );
        }
    }

    /// ∫₀^{π/2} f(t) dt by composite Simpson on `n` (even) intervals.
    fn simpson(f: impl Fn(f64) -> f64, n: usize) -> f64 {
        let h = 0.5 * std::f64::consts::PI / n as f64;
        let mut s = f(0.0) + f(0.5 * std::f64::consts::PI);
        for k in 1..n {
            s += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    }

    /// Volume and area of the surface of revolution by quadrature in the profile parameter t
    /// (r = R sin t): V = 2∫2πr z dr, A = 2∫2πr √(r'² + z'²) dt, derivatives by differences.
    fn integrals(shape: &EvansFung) -> (f64, f64) {
        let big_r = shape.radius();
        let volume = 2.0
            * simpson(
                |t| {
                    let r = big_r * t.sin();
                    std::f64::consts::TAU * r * shape.half_thickness(r) * big_r * t.cos()
                },
                20_000,
            );
        let area = 2.0
            * simpson(
                |t| {
                    let h = 1e-7;
                    let (a, b) = (shape.profile((t - h).max(0.0)), shape.profile(t + h));
                    let dt = t + h - (t - h).max(0.0);
                    let speed = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt() / dt;
                    std::f64::consts::TAU * big_r * t.sin() * speed
                },
                20_000,
            );
        (volume, area)
    }

    #[test]
    fn the_evans_fung_integrals_are_the_published_ones() {
        let (v, a) = integrals(&EvansFung::default());
        // physics.md §6.1: 94.10 µm³ and 134.09 µm²; the paper: 94 µm³ and 135 µm².
        assert!((v * 1e18 - 94.10).abs() < 0.02, "volume {} µm³", v * 1e18);
        assert!((a * 1e12 - 134.09).abs() < 0.05, "area {} µm²", a * 1e12);
        let s = EvansFung::default();
        assert!((2.0 * s.half_thickness(0.0) - 0.810e-6).abs() < 1e-9);
    }

    #[test]
    fn the_mesh_holds_the_area_and_volume_of_the_shape() {
        let shape = EvansFung::default();
        let (v, a) = integrals(&shape);
        let mesh = Mesh::evans_fung(&shape, 0.5e-6);
        let n = mesh.nodes.len();
        println!(
            "{n} nodes, {} edges, {} triangles; area {:.3} µm² (integral {:.3}), volume {:.3} µm³ (integral {:.3})",
            mesh.edges.len(),
            mesh.triangles.len(),
            mesh.area() * 1e12,
            a * 1e12,
            mesh.volume() * 1e18,
            v * 1e18
        );
        assert!((550..=700).contains(&n), "{n} nodes");
        assert!(
            (mesh.area() / a - 1.0).abs() < 0.02,
            "area {:e} vs {a:e}",
            mesh.area()
        );
        assert!(
            (mesh.volume() / v - 1.0).abs() < 0.02,
            "volume {:e} vs {v:e}",
            mesh.volume()
        );
    }

    #[test]
    fn the_mesh_is_closed_and_its_edges_are_about_one_spacing() {
        let mesh = Mesh::evans_fung(&EvansFung::default(), 0.5e-6);
        let mut uses: HashMap<(u32, u32), usize> = HashMap::new();
        for t in &mesh.triangles {
            for (p, q) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *uses.entry((p.min(q), p.max(q))).or_default() += 1;
            }
        }
        assert!(
            uses.values().all(|&u| u == 2),
            "every edge in two triangles"
        );
        assert_eq!(uses.len(), mesh.edges.len());
        // Euler characteristic of a sphere: V − E + F = 2.
        let (v, e, f) = (mesh.nodes.len(), mesh.edges.len(), mesh.triangles.len());
        assert_eq!(v as i64 - e as i64 + f as i64, 2);
        let lengths: Vec<f64> = mesh
            .edges
            .iter()
            .map(|&(i, j)| (mesh.nodes[i as usize] - mesh.nodes[j as usize]).length())
            .collect();
        let mean = lengths.iter().sum::<f64>() / lengths.len() as f64;
        assert!((mean / 0.5e-6 - 1.0).abs() < 0.25, "mean edge {mean:e}");
        assert!(lengths.iter().all(|&l| l > 0.2e-6 && l < 1.2e-6));
        assert!(mesh.volume() > 0.0, "outward orientation");
    }

    #[test]
    fn the_orthogonal_grid_is_closed_holds_the_shape_and_has_springs_on_rings_and_meridians() {
        let shape = EvansFung::default();
        let (v, a) = integrals(&shape);
        let grid = Mesh::evans_fung_grid(&shape, 0.5e-6);
        let (n, e, f) = (grid.nodes.len(), grid.edges.len(), grid.triangles.len());
        println!(
            "grid: {n} nodes, {e} springs, {f} triangles; area {:.3} µm², volume {:.3} µm³",
            grid.area() * 1e12,
            grid.volume() * 1e18
        );
        assert!((500..=1000).contains(&n), "{n} nodes");
        let coarser = Mesh::evans_fung_grid(&shape, 0.65e-6).nodes.len();
        println!("grid at 0.65 µm: {coarser} nodes");
        assert!((grid.area() / a - 1.0).abs() < 0.02);
        assert!((grid.volume() / v - 1.0).abs() < 0.02);
        // The triangles close the surface (each edge in two, V − E_t + F = 2) ...
        let mut uses: HashMap<(u32, u32), usize> = HashMap::new();
        for t in &grid.triangles {
            for (p, q) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *uses.entry((p.min(q), p.max(q))).or_default() += 1;
            }
        }
        assert!(uses.values().all(|&u| u == 2));
        assert_eq!(n as i64 - uses.len() as i64 + f as i64, 2);
        // ... and the springs are the grid's lines only: every node but the two centres has
        // four (two along its ring, two along its meridian), and no diagonal is a spring.
        let mut degree = vec![0usize; n];
        for &(i, j) in &grid.edges {
            degree[i as usize] += 1;
            degree[j as usize] += 1;
            assert!(
                uses.contains_key(&(i, j)),
                "a spring is a side of a triangle"
            );
        }
        let m = degree[0];
        assert!(m % 2 == 0 && m >= 6, "centre with {m} spokes");
        assert_eq!(degree.iter().filter(|&&d| d != 4).count(), 2);
        // Triangles: two per quad and one per spoke pair of the centre fans (2m).
        assert_eq!(e + (f - 2 * m) / 2, uses.len(), "one diagonal per quad");
        assert!(grid.volume() > 0.0);
        // Nodes at (±R, 0, 0) for the stretch test's patches.
        for x in [-shape.radius(), shape.radius()] {
            assert!(grid
                .nodes
                .iter()
                .any(|p| (*p - DVec3::new(x, 0.0, 0.0)).length() < 1e-12));
        }
    }

    #[test]
    fn placing_turns_the_axis_onto_the_normal() {
        let mesh = Mesh::evans_fung(&EvansFung::default(), 0.5e-6);
        let centre = DVec3::new(0.0, -20e-6, 0.0);
        let placed = mesh.placed(centre, DVec3::Y);
        let half_thickness = placed
            .iter()
            .map(|p| (p.y - centre.y).abs())
            .fold(0.0, f64::max);
        // Maximum thickness 2.566 µm (physics.md §6.1) along the flow.
        assert!(
            (2.0 * half_thickness - 2.566e-6).abs() < 0.05e-6,
            "{half_thickness:e}"
        );
        let rim = placed
            .iter()
            .map(|p| (p.x * p.x + p.z * p.z).sqrt())
            .fold(0.0, f64::max);
        assert!((rim - 3.91e-6).abs() < 1e-9);
    }
}
