//! Initial placement: random, non-overlapping bead centres in a box, from a seed.

use glam::DVec3;
use rand::{Rng, SeedableRng};

/// The box is too full for random sequential placement.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("could place only {placed} of {wanted} beads without overlap: the bead density is too high for random placement")]
pub struct PlacementError {
    /// Beads placed before giving up.
    pub placed: usize,
    /// Beads asked for.
    pub wanted: usize,
}

/// One centre per radius in `radii` (m), uniformly at random in [lo + a, hi − a] (so that
/// each bead lies inside the box), pairwise at least the sum of their radii apart, in the
/// order of `radii`; reproducible from `seed`.
pub fn random(
    radii: &[f64],
    lo: DVec3,
    hi: DVec3,
    seed: u64,
) -> Result<Vec<DVec3>, PlacementError> {
    random_around(radii, lo, hi, seed, &[])
}

/// As [`random`], with every bead also clear of the fixed spheres `around` (centre, radius in
/// m): none closer to one than the sum of the radii.
pub fn random_around(
    radii: &[f64],
    lo: DVec3,
    hi: DVec3,
    seed: u64,
    around: &[(DVec3, f64)],
) -> Result<Vec<DVec3>, PlacementError> {
    let n = radii.len();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let a = radii.iter().copied().fold(0.0, f64::max);
    let (lo, hi) = (lo + DVec3::splat(a), hi - DVec3::splat(a));
    let mut grid = PlacementGrid::new(lo, hi, a, n, around);
    let mut out: Vec<DVec3> = Vec::with_capacity(n);
    let mut attempts = 0usize;
    while out.len() < n {
        attempts += 1;
        if attempts > 2000 * n + 10_000 {
            return Err(PlacementError {
                placed: out.len(),
                wanted: n,
            });
        }
        let ai = radii[out.len()];
        // The box of this bead: [lo + ai, hi − ai] of the box given (the grid spans the
        // largest bead's, which holds every centre within a cell of its edge).
        let room = DVec3::splat(a - ai);
        let (l, h) = (lo - room, hi + room);
        let p = DVec3::new(
            rng.gen_range(l.x..=h.x),
            rng.gen_range(l.y..=h.y),
            rng.gen_range(l.z..=h.z),
        );
        if grid.is_free(p, ai, &out, radii, around) {
            grid.insert(p, out.len() as u32);
            out.push(p);
        }
    }
    Ok(out)
}

/// The placed beads and the fixed spheres by grid cell.
struct PlacementGrid {
    lo: DVec3,
    /// Cell side, m.
    cell: f64,
    dims: [usize; 3],
    /// Indices of the placed beads per cell.
    beads: Vec<Vec<u32>>,
    /// Indices of the fixed spheres per cell (beyond the box: in its edge cells).
    fixed: Vec<Vec<u32>>,
}

impl PlacementGrid {
    /// The grid of the box `[lo, hi]` (m) for `n` beads of largest radius `a` (m) among the
    /// spheres `around`: cells at least one largest diameter wide (so that the 27 around a
    /// point hold every bead that could overlap it), and no more cells than about 8 per bead.
    fn new(lo: DVec3, hi: DVec3, a: f64, n: usize, around: &[(DVec3, f64)]) -> PlacementGrid {
        let fixed_r = around.iter().map(|f| f.1).fold(0.0, f64::max);
        let cell = (2.0 * a)
            .max(a + fixed_r)
            .max(((hi - lo).element_product() / (8.0 * n.max(1) as f64)).cbrt());
        let d = ((hi - lo) / cell).ceil().max(DVec3::ONE);
        let dims = [d.x as usize, d.y as usize, d.z as usize];
        let count = dims[0] * dims[1] * dims[2];
        let mut grid = PlacementGrid {
            lo,
            cell,
            dims,
            beads: vec![Vec::new(); count],
            fixed: vec![Vec::new(); count],
        };
        for (k, f) in around.iter().enumerate() {
            let at = grid.flat(grid.index(f.0));
            grid.fixed[at].push(k as u32);
        }
        grid
    }

    /// Cell of point `p` (clamped into the grid).
    fn index(&self, p: DVec3) -> [usize; 3] {
        let q = (p - self.lo) / self.cell;
        [
            (q.x as usize).min(self.dims[0] - 1),
            (q.y as usize).min(self.dims[1] - 1),
            (q.z as usize).min(self.dims[2] - 1),
        ]
    }

    /// Flat index of cell `[i, j, k]`.
    fn flat(&self, [i, j, k]: [usize; 3]) -> usize {
        (i * self.dims[1] + j) * self.dims[2] + k
    }

    /// Records bead `q` at `p`.
    fn insert(&mut self, p: DVec3, q: u32) {
        let at = self.flat(self.index(p));
        self.beads[at].push(q);
    }

    /// Whether a bead of radius `ai` (m) at `p` is clear of the placed beads `out` (radii
    /// `radii`) and of the spheres `around`.
    fn is_free(
        &self,
        p: DVec3,
        ai: f64,
        out: &[DVec3],
        radii: &[f64],
        around: &[(DVec3, f64)],
    ) -> bool {
        let [i, j, k] = self.index(p);
        let [nx, ny, nz] = self.dims;
        for a_ in i.saturating_sub(1)..=(i + 1).min(nx - 1) {
            for b_ in j.saturating_sub(1)..=(j + 1).min(ny - 1) {
                for c_ in k.saturating_sub(1)..=(k + 1).min(nz - 1) {
                    let at = self.flat([a_, b_, c_]);
                    for &q in &self.beads[at] {
                        let contact = radii[q as usize] + ai;
                        if (out[q as usize] - p).length_squared() < contact * contact {
                            return false;
                        }
                    }
                    for &q in &self.fixed[at] {
                        let (c, r) = around[q as usize];
                        if (c - p).length_squared() < (r + ai) * (r + ai) {
                            return false;
                        }
                    }
                }
            }
        }
        true
    }
}

/// `n` unit vectors uniformly distributed on the sphere, reproducible from `seed` (a stream
/// independent of [`random`]'s for the same seed).
pub fn random_unit_vectors(n: usize, seed: u64) -> Vec<DVec3> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x9e37_79b9_7f4a_7c15);
    (0..n)
        .map(|_| {
            let z: f64 = rng.gen_range(-1.0..=1.0);
            let phi: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            let s = (1.0 - z * z).max(0.0).sqrt();
            DVec3::new(s * phi.cos(), s * phi.sin(), z)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_overlaps_inside_the_box_and_reproducible() {
        let (lo, hi) = (
            DVec3::new(-25e-6, -50e-6, -10e-6),
            DVec3::new(25e-6, 50e-6, 10e-6),
        );
        let r = [1e-6; 700];
        let a = random(&r, lo, hi, 7).unwrap();
        assert_eq!(a, random(&r, lo, hi, 7).unwrap());
        assert_ne!(a, random(&r, lo, hi, 8).unwrap());
        for (i, p) in a.iter().enumerate() {
            assert!(
                p.cmpge(lo + DVec3::splat(1e-6)).all() && p.cmple(hi - DVec3::splat(1e-6)).all()
            );
            for q in &a[..i] {
                assert!((*p - *q).length() >= 2e-6);
            }
        }
        assert!(random(&[1e-6; 10_000], lo, hi, 1).is_err());
    }

    #[test]
    fn beads_of_several_radii_keep_apart_by_the_sum_and_inside_by_their_own() {
        let (lo, hi) = (DVec3::splat(-10e-6), DVec3::splat(10e-6));
        let r: Vec<f64> = (0..90).map(|k| [0.5e-6, 1e-6, 2e-6][k % 3]).collect();
        let p = random(&r, lo, hi, 3).unwrap();
        for i in 0..p.len() {
            let a = DVec3::splat(r[i]);
            assert!(p[i].cmpge(lo + a).all() && p[i].cmple(hi - a).all(), "{i}");
            for j in 0..i {
                assert!((p[i] - p[j]).length() >= r[i] + r[j], "{i} {j}");
            }
        }
        // The small beads reach closer to the walls than the large ones can.
        let reach = |k: usize| {
            (k..p.len())
                .step_by(3)
                .map(|i| p[i].abs().max_element())
                .fold(0.0, f64::max)
        };
        assert!(
            reach(0) > 9e-6 && reach(2) <= 8e-6,
            "{} {}",
            reach(0),
            reach(2)
        );
    }

    #[test]
    fn beads_keep_clear_of_fixed_spheres() {
        let (lo, hi) = (DVec3::splat(-10e-6), DVec3::splat(10e-6));
        let around: Vec<(DVec3, f64)> = (0..40)
            .map(|k| (DVec3::new(-10e-6 + 0.5e-6 * k as f64, 0.0, 0.0), 0.25e-6))
            .collect();
        let r = [1e-6; 200];
        let p = random_around(&r, lo, hi, 5, &around).unwrap();
        let closest = p
            .iter()
            .flat_map(|q| around.iter().map(move |f| (*q - f.0).length()))
            .fold(f64::INFINITY, f64::min);
        assert!(closest >= 1.25e-6, "{closest:e}");
        // Without them the same seed puts some bead within reach of the row.
        let free = random(&r, lo, hi, 5).unwrap();
        assert!(free
            .iter()
            .any(|q| around.iter().any(|f| (*q - f.0).length() < 1.25e-6)));
    }

    #[test]
    fn unit_vectors_are_unit_and_isotropic() {
        let v = random_unit_vectors(20_000, 3);
        assert!(v.iter().all(|u| (u.length() - 1.0).abs() < 1e-12));
        let mean = v.iter().copied().sum::<DVec3>() / v.len() as f64;
        // Isotropy: the mean of n unit vectors has rms 1/sqrt(n) = 0.007 per component.
        assert!(mean.abs().max_element() < 0.03, "{mean}");
        let zz = v.iter().map(|u| u.z * u.z).sum::<f64>() / v.len() as f64;
        assert!((zz - 1.0 / 3.0).abs() < 0.01, "{zz}");
    }
}
