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

/// `n` centres uniformly at random in [lo + a, hi − a] (so that beads of radius `a` (m) lie
/// inside the box), pairwise at least 2a apart; reproducible from `seed`.
pub fn random(
    n: usize,
    lo: DVec3,
    hi: DVec3,
    a: f64,
    seed: u64,
) -> Result<Vec<DVec3>, PlacementError> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (lo, hi) = (lo + DVec3::splat(a), hi - DVec3::splat(a));
    // Cells at least one diameter wide (so that the 27 around a point hold every bead that
    // could overlap it), and no more cells than about 8 per bead.
    let cell = (2.0 * a).max(((hi - lo).element_product() / (8.0 * n.max(1) as f64)).cbrt());
    let dims = ((hi - lo) / cell).ceil().max(DVec3::ONE);
    let (nx, ny, nz) = (dims.x as usize, dims.y as usize, dims.z as usize);
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); nx * ny * nz];
    let index = |p: DVec3| {
        let q = (p - lo) / cell;
        [
            (q.x as usize).min(nx - 1),
            (q.y as usize).min(ny - 1),
            (q.z as usize).min(nz - 1),
        ]
    };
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
        let p = DVec3::new(
            rng.gen_range(lo.x..=hi.x),
            rng.gen_range(lo.y..=hi.y),
            rng.gen_range(lo.z..=hi.z),
        );
        let [i, j, k] = index(p);
        let mut free = true;
        'scan: for a_ in i.saturating_sub(1)..=(i + 1).min(nx - 1) {
            for b_ in j.saturating_sub(1)..=(j + 1).min(ny - 1) {
                for c_ in k.saturating_sub(1)..=(k + 1).min(nz - 1) {
                    for &q in &grid[(a_ * ny + b_) * nz + c_] {
                        if (out[q as usize] - p).length_squared() < 4.0 * a * a {
                            free = false;
                            break 'scan;
                        }
                    }
                }
            }
        }
        if free {
            grid[(i * ny + j) * nz + k].push(out.len() as u32);
            out.push(p);
        }
    }
    Ok(out)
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
        let a = random(700, lo, hi, 1e-6, 7).unwrap();
        assert_eq!(a, random(700, lo, hi, 1e-6, 7).unwrap());
        assert_ne!(a, random(700, lo, hi, 1e-6, 8).unwrap());
        for (i, p) in a.iter().enumerate() {
            assert!(
                p.cmpge(lo + DVec3::splat(1e-6)).all() && p.cmple(hi - DVec3::splat(1e-6)).all()
            );
            for q in &a[..i] {
                assert!((*p - *q).length() >= 2e-6);
            }
        }
        assert!(random(10_000, lo, hi, 1e-6, 1).is_err());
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
