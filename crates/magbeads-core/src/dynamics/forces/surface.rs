//! Global area and volume constraints of a closed triangulated surface (a blood cell), as in the
//! OIF model of ESPResSo: E = k_A·(A − A₀)²/(2A₀) + k_V·(V − V₀)²/(2V₀), with A the surface area
//! and V the enclosed volume of the triangles, A₀ and V₀ their values at rest. The force on a node
//! is −∂E/∂r: −k_A·(A − A₀)/A₀·∂A/∂r − k_V·(V − V₀)/V₀·∂V/∂r, where a triangle (a, b, c) of unit
//! normal n̂ contributes ∂A/∂r_a = ½ n̂ × (r_c − r_b) (half the cross product with the opposite
//! edge) and ∂V/∂r_a = (r_b × r_c)/6. The forces couple every node of the surface, so they are
//! explicit (no Jacobian blocks); the step control bounds them.

use super::{ForceInput, ForceOutput, ForceTerm};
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
    /// The triangles' corners as particle indices, for the particle count they were looked up
    /// at (`None`: a node has left the channel); refreshed by `add` when the count changes.
    corners: (usize, Option<Vec<[usize; 3]>>),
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
            corners: (usize::MAX, None),
        }
    }

    /// The same constraints with every id shifted by `first`.
    pub fn shifted(&self, first: u32) -> Surface {
        Surface::new(
            self.triangles
                .iter()
                .map(|t| t.map(|i| i + first))
                .collect(),
            self.rest_area_m2,
            self.rest_volume_m3,
            self.area_stiffness_n_per_m,
            self.volume_stiffness_n_per_m2,
        )
    }

    /// Looks the corners up again if the particle count changed since the last time.
    fn refresh_corners(&mut self, ids: &[u32]) {
        if self.corners.0 != ids.len() {
            let found: Vec<[usize; 3]> = self.present(ids).collect();
            let whole = found.len() == self.triangles.len();
            self.corners = (ids.len(), whole.then_some(found));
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
        0.5 * self.area_stiffness_n_per_m * da * da / self.rest_area_m2
            + 0.5 * self.volume_stiffness_n_per_m2 * dv * dv / self.rest_volume_m3
    }

    /// Adds the constraint forces on the nodes at `pos` (stable ids `ids`) into `force` (N).
    pub fn add_forces(&mut self, pos: &[DVec3], ids: &[u32], force: &mut [DVec3]) {
        self.refresh_corners(ids);
        // A surface whose node has left the channel no longer encloses anything.
        let Some(corners) = &self.corners.1 else {
            return;
        };
        let (a, v) = area_and_volume(corners.iter().map(|t| t.map(|i| pos[i])));
        let ca = -self.area_stiffness_n_per_m * (a - self.rest_area_m2) / self.rest_area_m2;
        let cv = -self.volume_stiffness_n_per_m2 * (v - self.rest_volume_m3) / self.rest_volume_m3;
        for t in corners {
            let [p, q, r] = t.map(|i| pos[i]);
            let twice = (q - p).cross(r - p);
            let n = twice / twice.length();
            // ∂A/∂p = ½ n̂ × (r − q) and cyclically; ∂V/∂p = (q × r)/6 and cyclically.
            for (i, b, c) in [(t[0], q, r), (t[1], r, p), (t[2], p, q)] {
                force[i] += ca * 0.5 * n.cross(c - b) + cv * b.cross(c) / 6.0;
            }
        }
    }
}

/// Largest change of the area or the volume in one step, as a fraction of its distance from its
/// rest value (an explicit restoring force that removes more than this per step overshoots).
const MAX_STEP_FRACTION: f64 = 0.5;
/// Changes below this fraction of the rest value never limit a step.
const FLOOR_FRACTION: f64 = 1e-4;

impl ForceTerm for Surface {
    fn name(&self) -> &'static str {
        "surface"
    }

    fn add(&mut self, input: &ForceInput<'_>, out: &mut ForceOutput<'_>) {
        self.add_forces(input.pos, input.ids, out.force);
    }

    /// The forces are explicit: a step may change the area (volume) by at most half its
    /// distance from the rest value, or by 1e-4 of the rest value, when its constraint is on.
    /// Reads the corners `add` looked up in this evaluation.
    fn step_ratio(
        &self,
        pos: &[DVec3],
        ids: &[u32],
        delta: &[DVec3],
        _radius: &[f64],
        _settings: &super::DynamicsSettings,
    ) -> f64 {
        let Some(corners) = self
            .corners
            .1
            .as_ref()
            .filter(|_| self.corners.0 == ids.len())
        else {
            return 0.0;
        };
        let (a0, v0) = area_and_volume(corners.iter().map(|t| t.map(|i| pos[i])));
        let (a1, v1) = area_and_volume(corners.iter().map(|t| t.map(|i| pos[i] + delta[i])));
        let ratio = |on: bool, before: f64, after: f64, rest: f64| {
            if !on {
                return 0.0;
            }
            let allowed = (MAX_STEP_FRACTION * (before - rest).abs()).max(FLOOR_FRACTION * rest);
            (after - before).abs() / allowed
        };
        ratio(self.area_stiffness_n_per_m > 0.0, a0, a1, self.rest_area_m2).max(ratio(
            self.volume_stiffness_n_per_m2 > 0.0,
            v0,
            v1,
            self.rest_volume_m3,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::{EvansFung, Mesh};

    fn cell(k_a: f64, k_v: f64) -> (Surface, Vec<DVec3>, Vec<u32>) {
        let mesh = Mesh::evans_fung(&EvansFung::default(), 1e-6);
        let ids: Vec<u32> = (0..mesh.nodes.len() as u32).collect();
        let s = Surface::new(mesh.triangles.clone(), mesh.area(), mesh.volume(), k_a, k_v);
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
        let (mut s, pos, ids) = cell(1e-5, 10.0);
        let (a, v) = s.measure(&pos, &ids);
        assert_eq!((a, v), (s.rest_area_m2, s.rest_volume_m3));
        let mut f = vec![DVec3::ZERO; pos.len()];
        s.add_forces(&pos, &ids, &mut f);
        assert!(f.iter().all(|x| *x == DVec3::ZERO));
    }

    #[test]
    fn forces_are_minus_the_energy_gradient_and_sum_to_no_force_or_torque() {
        for (k_a, k_v) in [(1e-5, 0.0), (0.0, 50.0), (2e-5, 30.0)] {
            let (mut s, rest, ids) = cell(k_a, k_v);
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
    fn a_squeezed_cell_is_pushed_back_towards_its_volume() {
        let (mut s, rest, ids) = cell(0.0, 50.0);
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
