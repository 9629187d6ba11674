//! The membrane terms of a closed triangulated surface (a blood cell), as in the OIF model of
//! ESPResSo: global area and volume constraints, E = k_A·(A − A₀)²/(2A₀) + k_V·(V − V₀)²/(2V₀),
//! local area, Σ k_a·(A_t − A_t₀)²/(2A_t₀) over the triangles t, and bending, Σ k_b·(φ − φ₀)²/2
//! over the hinges (`bending`), with A the surface area
//! and V the enclosed volume of the triangles, A₀ and V₀ their values at rest. The force on a node
//! is −∂E/∂r: −k_A·(A − A₀)/A₀·∂A/∂r − k_V·(V − V₀)/V₀·∂V/∂r, where a triangle (a, b, c) of unit
//! normal n̂ contributes ∂A/∂r_a = ½ n̂ × (r_c − r_b) (half the cross product with the opposite
//! edge) and ∂V/∂r_a = (r_b × r_c)/6. The forces couple every node of the surface. Their stiff
//! part, the Gauss–Newton term −k_A/A₀·∇A∇Aᵀ − k_V/V₀·∇V∇Vᵀ of the Jacobian, enters the implicit
//! step as two dense rank-one terms; the rest (ΔA·∇²A/A₀, ΔV·∇²V/V₀, small near the rest values)
//! is explicit, and a step whose area or volume strays from the linear prediction by more than
//! half its distance from the rest value is rejected. Each triangle's stiff part
//! −k_a/A_t₀·∇A_t∇A_tᵀ and each hinge's −k_b·∇φ∇φᵀ is one more rank-one term, of its three or
//! four corners.

use super::bending::{dihedral, hinges, wrapped, Hinge};
use super::{ForceInput, ForceOutput, ForceTerm};
use crate::dynamics::near::LowRank;
use crate::dynamics::StepLimit;
use glam::DVec3;

/// The constraints of one closed surface, on particles named by stable ids.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    /// Triangles, by stable particle ids, outward normal by the right-hand rule.
    pub triangles: Vec<[u32; 3]>,
    /// Area at rest A₀, m².
    pub rest_area_m2: f64,
    /// Volume at rest V₀, m³.
    pub rest_volume_m3: f64,
    /// Area stiffness k_A, N/m (0: no area constraint).
    pub area_stiffness_n_per_m: f64,
    /// Volume stiffness k_V, N/m² (0: no volume constraint).
    pub volume_stiffness_n_per_m2: f64,
    /// Local area stiffness k_a of each triangle, N/m (0: none).
    pub local_area_stiffness_n_per_m: f64,
    /// Rest area of each triangle, m² (empty without the local term).
    pub rest_triangle_areas_m2: Vec<f64>,
    /// Bending stiffness k_b of each hinge, J (0: no bending).
    pub bending_stiffness_j: f64,
    /// The hinges (empty without bending).
    pub hinges: Vec<Hinge>,
    /// The triangles' corners as particle indices, for the particles they were looked up for
    /// (`None`: a node has left the channel); refreshed by `add` when the particles change.
    corners: (IdsKey, Option<Corners>),
    /// Area (m²) and volume (m³) at the last evaluation, and their gradients ∂A/∂r (m) and
    /// ∂V/∂r (m²) per node of `Corners::nodes`.
    last: (f64, f64, Vec<DVec3>, Vec<DVec3>),
    /// Gradient ∂φ/∂r (rad/m) of each hinge's corners at the last evaluation (zero for a
    /// degenerate one).
    hinge_gradients: Vec<[DVec3; 4]>,
    /// Gradient ∂A_t/∂r (m) of each triangle's corners at the last evaluation (with the local
    /// area term only).
    triangle_gradients: Vec<[DVec3; 3]>,
}

/// The surface's triangles and nodes as particle indices.
#[derive(Clone, Debug, PartialEq)]
struct Corners {
    /// Corners of each triangle, as positions in `nodes`.
    triangles: Vec<[usize; 3]>,
    /// Corners of each hinge, as particle indices.
    hinges: Vec<[usize; 4]>,
    /// Particle index of each node, ascending.
    nodes: Vec<usize>,
}

/// Which particles a lookup of the corners was made for: their count and the largest stable
/// id. Particles leave (the count falls) or arrive with ids above every earlier one (the
/// largest id grows), so any change of the particles changes the key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct IdsKey(usize, u32);

impl IdsKey {
    /// No lookup yet.
    const NONE: IdsKey = IdsKey(usize::MAX, u32::MAX);

    /// The key of the sorted stable ids `ids`.
    fn of(ids: &[u32]) -> IdsKey {
        IdsKey(ids.len(), ids.last().copied().unwrap_or(0))
    }
}

/// Area and volume of the triangles of `corners` (three points each), m² and m³.
fn area_and_volume(corners: impl Iterator<Item = [DVec3; 3]>) -> (f64, f64) {
    corners.fold((0.0, 0.0), |(a, v), [p, q, r]| {
        (
            a + 0.5 * (q - p).cross(r - p).length(),
            v + p.dot(q.cross(r)) / 6.0,
        )
    })
}

impl Surface {
    /// The constraints on `triangles` (stable ids, outward by the right-hand rule) with rest
    /// area (m²) and volume (m³) and stiffnesses k_A (N/m) and k_V (N/m²).
    pub fn new(
        triangles: Vec<[u32; 3]>,
        rest_area_m2: f64,
        rest_volume_m3: f64,
        area_stiffness_n_per_m: f64,
        volume_stiffness_n_per_m2: f64,
    ) -> Surface {
        Surface {
            triangles,
            rest_area_m2,
            rest_volume_m3,
            area_stiffness_n_per_m,
            volume_stiffness_n_per_m2,
            local_area_stiffness_n_per_m: 0.0,
            rest_triangle_areas_m2: Vec::new(),
            bending_stiffness_j: 0.0,
            hinges: Vec::new(),
            corners: (IdsKey::NONE, None),
            last: (0.0, 0.0, Vec::new(), Vec::new()),
            hinge_gradients: Vec::new(),
            triangle_gradients: Vec::new(),
        }
    }

    /// The same surface with the local area term of stiffness `k_a` (N/m) per triangle, the
    /// rest areas those of the nodes at `rest` (m, indexed by id).
    pub fn with_local_area(mut self, k_a: f64, rest: &[DVec3]) -> Surface {
        self.local_area_stiffness_n_per_m = k_a;
        self.rest_triangle_areas_m2 = if k_a > 0.0 {
            self.triangles
                .iter()
                .map(|t| {
                    let [p, q, r] = t.map(|i| rest[i as usize]);
                    0.5 * (q - p).cross(r - p).length()
                })
                .collect()
        } else {
            Vec::new()
        };
        self
    }

    /// The same surface with bending of stiffness `k_b` (J) per hinge, the rest angles those of
    /// the nodes at `rest` (m, indexed by id); no hinges for `k_b` = 0.
    pub fn with_bending(mut self, k_b: f64, rest: &[DVec3]) -> Surface {
        self.bending_stiffness_j = k_b;
        self.hinges = if k_b > 0.0 {
            hinges(&self.triangles, rest)
        } else {
            Vec::new()
        };
        self.corners = (IdsKey::NONE, None);
        self
    }

    /// The same constraints with every id shifted by `first`.
    pub fn shifted(&self, first: u32) -> Surface {
        let moved = Surface::new(
            self.triangles
                .iter()
                .map(|t| t.map(|i| i + first))
                .collect(),
            self.rest_area_m2,
            self.rest_volume_m3,
            self.area_stiffness_n_per_m,
            self.volume_stiffness_n_per_m2,
        );
        Surface {
            local_area_stiffness_n_per_m: self.local_area_stiffness_n_per_m,
            rest_triangle_areas_m2: self.rest_triangle_areas_m2.clone(),
            bending_stiffness_j: self.bending_stiffness_j,
            hinges: self
                .hinges
                .iter()
                .map(|h| Hinge {
                    corners: h.corners.map(|i| i + first),
                    ..*h
                })
                .collect(),
            ..moved
        }
    }

    /// Looks the corners up again if the particles changed since the last time.
    fn refresh_corners(&mut self, ids: &[u32]) {
        if self.corners.0 != IdsKey::of(ids) {
            let found: Vec<[usize; 3]> = self.present(ids).collect();
            let whole = found.len() == self.triangles.len();
            let corners = whole.then(|| {
                let mut nodes: Vec<usize> = found.iter().flatten().copied().collect();
                nodes.sort_unstable();
                nodes.dedup();
                let at = |i: usize| nodes.binary_search(&i).expect("a corner is a node");
                let index = |id: u32| ids.binary_search(&id).expect("a hinge corner is a node");
                Corners {
                    triangles: found.iter().map(|t| t.map(at)).collect(),
                    hinges: self.hinges.iter().map(|h| h.corners.map(index)).collect(),
                    nodes,
                }
            });
            self.corners = (IdsKey::of(ids), corners);
        }
    }

    /// The three corners of every triangle whose nodes are all present in `ids` (sorted), as
    /// indices.
    fn present<'a>(&'a self, ids: &'a [u32]) -> impl Iterator<Item = [usize; 3]> + 'a {
        self.triangles.iter().filter_map(move |t| {
            let at = |id: u32| ids.binary_search(&id).ok();
            Some([at(t[0])?, at(t[1])?, at(t[2])?])
        })
    }

    /// Area (m²) and volume (m³) of the surface with its nodes at `pos` (stable ids `ids`).
    pub fn measure(&self, pos: &[DVec3], ids: &[u32]) -> (f64, f64) {
        area_and_volume(self.present(ids).map(|t| t.map(|i| pos[i])))
    }

    /// Energy of the constraints at `pos`, J.
    pub fn energy(&self, pos: &[DVec3], ids: &[u32]) -> f64 {
        let (a, v) = self.measure(pos, ids);
        let (da, dv) = (a - self.rest_area_m2, v - self.rest_volume_m3);
        let bending: f64 = self
            .hinges
            .iter()
            .filter_map(|h| {
                let at = |id: u32| ids.binary_search(&id).ok().map(|i| pos[i]);
                let corners = [
                    at(h.corners[0])?,
                    at(h.corners[1])?,
                    at(h.corners[2])?,
                    at(h.corners[3])?,
                ];
                let (phi, _) = dihedral(corners)?;
                Some(0.5 * self.bending_stiffness_j * wrapped(phi - h.rest_rad).powi(2))
            })
            .sum();
        let local: f64 = self
            .present(ids)
            .zip(&self.rest_triangle_areas_m2)
            .map(|(t, a0)| {
                let [p, q, r] = t.map(|i| pos[i]);
                let d = 0.5 * (q - p).cross(r - p).length() - a0;
                0.5 * self.local_area_stiffness_n_per_m * d * d / a0
            })
            .sum();
        0.5 * self.area_stiffness_n_per_m * da * da / self.rest_area_m2
            + 0.5 * self.volume_stiffness_n_per_m2 * dv * dv / self.rest_volume_m3
            + local
            + bending
    }

    /// Adds the constraint forces on the nodes at `pos` (stable ids `ids`) into `force` (N), and
    /// keeps the area, volume and their gradients for the Jacobian and the step limit.
    pub fn add_forces(&mut self, pos: &[DVec3], ids: &[u32], force: &mut [DVec3]) {
        self.refresh_corners(ids);
        // A surface whose node has left the channel no longer encloses anything.
        let Some(corners) = &self.corners.1 else {
            return;
        };
        let at = |t: &[usize; 3]| t.map(|k| pos[corners.nodes[k]]);
        let (grad_a, grad_v) = (&mut self.last.2, &mut self.last.3);
        for g in [&mut *grad_a, &mut *grad_v] {
            g.clear();
            g.resize(corners.nodes.len(), DVec3::ZERO);
        }
        self.triangle_gradients.clear();
        let local = self.local_area_stiffness_n_per_m;
        let any_triangle_term = [
            self.area_stiffness_n_per_m,
            self.volume_stiffness_n_per_m2,
            local,
        ]
        .iter()
        .any(|k| *k > 0.0);
        // Without a triangle term only the hinges act.
        let triangles: &[[usize; 3]] = if any_triangle_term {
            &corners.triangles
        } else {
            &[]
        };
        let (mut a, mut v) = (0.0, 0.0);
        for (m, t) in triangles.iter().enumerate() {
            let [p, q, r] = at(t);
            let twice = (q - p).cross(r - p);
            a += 0.5 * twice.length();
            v += p.dot(q.cross(r)) / 6.0;
            let n = twice / twice.length();
            // ∂A/∂p = ½ n̂ × (r − q) and cyclically; ∂V/∂p = (q × r)/6 and cyclically.
            let g = [
                0.5 * n.cross(r - q),
                0.5 * n.cross(p - r),
                0.5 * n.cross(q - p),
            ];
            for (j, (k, b, c)) in [(t[0], q, r), (t[1], r, p), (t[2], p, q)]
                .into_iter()
                .enumerate()
            {
                grad_a[k] += g[j];
                grad_v[k] += b.cross(c) / 6.0;
            }
            if local > 0.0 {
                let a0 = self.rest_triangle_areas_m2[m];
                let c = -local * (0.5 * twice.length() - a0) / a0;
                for (j, &k) in t.iter().enumerate() {
                    force[corners.nodes[k]] += c * g[j];
                }
                self.triangle_gradients.push(g);
            }
        }
        self.last.0 = a;
        self.last.1 = v;
        let ca = -self.area_stiffness_n_per_m * (a - self.rest_area_m2) / self.rest_area_m2;
        let cv = -self.volume_stiffness_n_per_m2 * (v - self.rest_volume_m3) / self.rest_volume_m3;
        for (k, &i) in corners.nodes.iter().enumerate() {
            force[i] += ca * grad_a[k] + cv * grad_v[k];
        }
        self.hinge_gradients.clear();
        for (h, c) in self.hinges.iter().zip(&corners.hinges) {
            let Some((phi, grad)) = dihedral(c.map(|i| pos[i])) else {
                self.hinge_gradients.push([DVec3::ZERO; 4]);
                continue;
            };
            let torque = -self.bending_stiffness_j * wrapped(phi - h.rest_rad);
            for (&i, g) in c.iter().zip(&grad) {
                force[i] += torque * *g;
            }
            self.hinge_gradients.push(grad);
        }
    }

    /// The stiff part of the Jacobian at the last `add_forces`: −k_A/A₀·∇A∇Aᵀ and
    /// −k_V/V₀·∇V∇Vᵀ, each constraint that is on as one rank-one term, −k_a/A_t₀·∇A_t∇A_tᵀ of each
    /// triangle, and −k_b·∇φ∇φᵀ of each hinge.
    pub fn add_stiff_part(&self, low_rank: &mut LowRank) {
        let Some(corners) = &self.corners.1 else {
            return;
        };
        for (k, rest, grad) in [
            (self.area_stiffness_n_per_m, self.rest_area_m2, &self.last.2),
            (
                self.volume_stiffness_n_per_m2,
                self.rest_volume_m3,
                &self.last.3,
            ),
        ] {
            if k > 0.0 {
                let u = corners.nodes.iter().zip(grad).map(|(&i, g)| (i as u32, *g));
                low_rank.push(k / rest, u);
            }
        }
        for (c, grad) in corners.hinges.iter().zip(&self.hinge_gradients) {
            let u = c.iter().zip(grad).map(|(&i, g)| (i as u32, *g));
            low_rank.push(self.bending_stiffness_j, u);
        }
        let rest = &self.rest_triangle_areas_m2;
        for ((t, grad), a0) in corners
            .triangles
            .iter()
            .zip(&self.triangle_gradients)
            .zip(rest)
        {
            let u = t
                .iter()
                .zip(grad)
                .map(|(&k, g)| (corners.nodes[k] as u32, *g));
            low_rank.push(self.local_area_stiffness_n_per_m / a0, u);
        }
    }
}

/// Largest departure of the area or the volume after a step from its linear prediction, as a
/// fraction of its distance from its rest value.
const MAX_NONLINEAR_FRACTION: f64 = 0.5;
/// Departures below this fraction of the rest value never limit a step.
const FLOOR_FRACTION: f64 = 1e-4;

impl ForceTerm for Surface {
    fn name(&self) -> &'static str {
        "surface"
    }

    fn add(&mut self, input: &ForceInput<'_>, out: &mut ForceOutput<'_>) {
        self.add_forces(input.pos, input.ids, out.force);
        self.add_stiff_part(out.low_rank);
    }

    /// The implicit step is linear in the area and the volume: a step may leave them at most
    /// half their distance from the rest value (or 1e-4 of the rest value) away from the linear
    /// prediction A + ∇A·Δ (V + ∇V·Δ), when their constraint is on. Reads the corners and
    /// gradients `add` computed in this evaluation.
    fn step_ratio(
        &self,
        pos: &[DVec3],
        ids: &[u32],
        delta: &[DVec3],
        _radius: &[f64],
        _settings: &super::DynamicsSettings,
    ) -> (f64, StepLimit) {
        let Some(corners) = self
            .corners
            .1
            .as_ref()
            .filter(|_| self.corners.0 == IdsKey::of(ids))
        else {
            return (0.0, StepLimit::MembraneLinearity);
        };
        let moved = |t: &[usize; 3]| t.map(|k| pos[corners.nodes[k]] + delta[corners.nodes[k]]);
        let (a1, v1) = area_and_volume(corners.triangles.iter().map(moved));
        let linear = |grad: &[DVec3]| -> f64 {
            corners
                .nodes
                .iter()
                .zip(grad)
                .map(|(&i, g)| g.dot(delta[i]))
                .sum()
        };
        let (a0, v0, grad_a, grad_v) = &self.last;
        let ratio = |on: bool, before: f64, change: f64, after: f64, rest: f64| {
            if !on {
                return 0.0;
            }
            let allowed =
                (MAX_NONLINEAR_FRACTION * (before - rest).abs()).max(FLOOR_FRACTION * rest);
            (after - before - change).abs() / allowed
        };
        let area_ratio = ratio(
            self.area_stiffness_n_per_m > 0.0,
            *a0,
            linear(grad_a),
            a1,
            self.rest_area_m2,
        );
        let volume_ratio = ratio(
            self.volume_stiffness_n_per_m2 > 0.0,
            *v0,
            linear(grad_v),
            v1,
            self.rest_volume_m3,
        );
        (area_ratio.max(volume_ratio), StepLimit::MembraneLinearity)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::{EvansFung, Mesh};

    fn cell(k_a: f64, k_v: f64, k_b: f64) -> (Surface, Vec<DVec3>, Vec<u32>) {
        cell_with_local(k_a, k_v, k_b, 0.0)
    }

    fn cell_with_local(
        k_a: f64,
        k_v: f64,
        k_b: f64,
        k_local: f64,
    ) -> (Surface, Vec<DVec3>, Vec<u32>) {
        let mesh = Mesh::evans_fung(&EvansFung::default(), 1e-6);
        let ids: Vec<u32> = (0..mesh.nodes.len() as u32).collect();
        let s = Surface::new(mesh.triangles.clone(), mesh.area(), mesh.volume(), k_a, k_v)
            .with_bending(k_b, &mesh.nodes)
            .with_local_area(k_local, &mesh.nodes);
        (s, mesh.nodes, ids)
    }

    /// The rest shape squeezed along z and stretched along x (area and volume both change).
    fn deformed(pos: &[DVec3]) -> Vec<DVec3> {
        pos.iter()
            .enumerate()
            .map(|(i, p)| DVec3::new(1.1 * p.x, p.y + 1e-8 * (i % 5) as f64, 0.8 * p.z))
            .collect()
    }

    #[test]
    fn the_rest_shape_feels_no_force_and_measures_its_mesh() {
        let (mut s, pos, ids) = cell(1e-5, 10.0, 2e-19);
        let (a, v) = s.measure(&pos, &ids);
        assert_eq!((a, v), (s.rest_area_m2, s.rest_volume_m3));
        let mut f = vec![DVec3::ZERO; pos.len()];
        s.add_forces(&pos, &ids, &mut f);
        assert!(f.iter().all(|x| *x == DVec3::ZERO));
    }

    #[test]
    fn forces_are_minus_the_energy_gradient_and_sum_to_no_force_or_torque() {
        for (k_a, k_v, k_b, k_local) in [
            (1e-5, 0.0, 0.0, 0.0),
            (0.0, 50.0, 0.0, 0.0),
            (0.0, 0.0, 2e-19, 0.0),
            (0.0, 0.0, 0.0, 1e-5),
            (2e-5, 30.0, 2e-19, 1e-5),
        ] {
            let (mut s, rest, ids) = cell_with_local(k_a, k_v, k_b, k_local);
            let pos = deformed(&rest);
            let mut f = vec![DVec3::ZERO; pos.len()];
            s.add_forces(&pos, &ids, &mut f);
            let scale = f.iter().map(|x| x.length()).fold(0.0, f64::max);
            assert!(scale > 0.0);
            let h = 1e-11;
            for i in [0, 7, pos.len() / 2, pos.len() - 1] {
                for c in 0..3 {
                    let (mut up, mut down) = (pos.clone(), pos.clone());
                    up[i][c] += h;
                    down[i][c] -= h;
                    let de = (s.energy(&up, &ids) - s.energy(&down, &ids)) / (2.0 * h);
                    assert!(
                        (-de - f[i][c]).abs() < 1e-5 * scale,
                        "node {i}, axis {c}: F {} vs −dE/dr {}",
                        f[i][c],
                        -de
                    );
                }
            }
            // Internal forces: no net force, no net torque.
            let net: DVec3 = f.iter().copied().sum();
            let torque: DVec3 = pos.iter().zip(&f).map(|(p, x)| p.cross(*x)).sum();
            assert!(net.length() < 1e-9 * scale, "{net}");
            assert!(torque.length() < 1e-9 * scale * 4e-6, "{torque}");
        }
    }

    #[test]
    fn the_stiff_part_is_the_force_derivative_at_rest() {
        // At the rest shape ΔA = ΔV = 0, so ∂F/∂r is exactly the rank-one Gauss–Newton part.
        let (mut s, pos, ids) = cell_with_local(2e-5, 30.0, 1e-16, 1e-5);
        let n = pos.len();
        let mut f = vec![DVec3::ZERO; n];
        s.add_forces(&pos, &ids, &mut f);
        let mut low_rank = LowRank::default();
        s.add_stiff_part(&mut low_rank);
        assert_eq!(
            low_rank.terms().count(),
            2 + s.hinges.len() + s.triangles.len()
        );
        assert!(!s.hinges.is_empty());
        let mut jac = crate::dynamics::near::Jacobian::default();
        jac.reset(n);
        jac.low_rank = low_rank;
        // A smooth direction that changes both the area and the volume.
        let v: Vec<DVec3> = pos
            .iter()
            .map(|p| DVec3::new(p.x, 0.3 * p.y, -p.z) * 1e5 + DVec3::new(0.0, 0.0, 0.1))
            .collect();
        let mut jv = vec![DVec3::ZERO; n];
        jac.apply(&v, &mut jv);
        let h = 1e-9;
        let force_at = |t: f64, s: &mut Surface| {
            let p: Vec<DVec3> = pos.iter().zip(&v).map(|(p, d)| *p + t * *d).collect();
            let mut f = vec![DVec3::ZERO; n];
            s.add_forces(&p, &ids, &mut f);
            f
        };
        let (up, down) = (force_at(h, &mut s), force_at(-h, &mut s));
        let scale = jv.iter().map(|x| x.length()).fold(0.0, f64::max);
        assert!(scale > 0.0);
        for i in 0..n {
            let fd = (up[i] - down[i]) / (2.0 * h);
            assert!(
                (fd - jv[i]).length() < 1e-6 * scale,
                "node {i}: J·v {} vs finite difference {fd}",
                jv[i]
            );
        }
    }

    #[test]
    fn a_squeezed_cell_is_pushed_back_towards_its_volume() {
        let (mut s, rest, ids) = cell(0.0, 50.0, 0.0);
        let pos: Vec<DVec3> = rest
            .iter()
            .map(|p| DVec3::new(p.x, p.y, 0.5 * p.z))
            .collect();
        let mut f = vec![DVec3::ZERO; pos.len()];
        s.add_forces(&pos, &ids, &mut f);
        // Volume lost: the upper face is pushed up, the lower one down.
        let up: f64 = pos
            .iter()
            .zip(&f)
            .filter(|(p, _)| p.z > 0.0)
            .map(|(_, x)| x.z)
            .sum();
        let down: f64 = pos
            .iter()
            .zip(&f)
            .filter(|(p, _)| p.z < 0.0)
            .map(|(_, x)| x.z)
            .sum();
        assert!(up > 0.0 && down < 0.0, "{up} {down}");
    }
}
