//! Accuracy, not knobs: a priori rms force error estimates of dipolar P3M and the choice of
//! mesh, assignment order, splitting and cut-off for the least time at a target accuracy.
//!
//! Estimates (physics.md §4.3; ESPResSo `dp3m.cpp`, Wang & Holm 2001 and Cerdà et al. 2008),
//! written for a box of volume V, N dipoles and M² = Σ m_i² (prefactor 1):
//! real space ΔF_r = M² e^{−α²r_c²}/√(N V α⁴ r_c⁹) · √(13/6 C² + 2/15 D² − 13/15 C D),
//! C = 4α⁴r_c⁴ + 6α²r_c² + 3, D = 8α⁶r_c⁶ + 20α⁴r_c⁴ + 30α²r_c² + 15;
//! k space ΔF_k = 4π M²/(3V) · √(Σ_{k≠0} k² e^{−k²/2α²} [1 − (Ũ²(k)/Σ_m Ũ²(k_m))²] / N),
//! the sum over the central Brillouin zone of the mesh. Both assume a homogeneous system: the
//! spot check against the exact sum is how the run knows.

mod open;
mod periodic;

use super::fft3::fft_size;
use super::p3m::P3mParams;
use super::special::{alias_sum, sinc};
use glam::DVec3;
use std::f64::consts::PI;

/// Real-space rms force error estimate (absolute, prefactor 1).
pub fn real_space_error(m2: f64, n: usize, volume: f64, alpha: f64, rc: f64) -> f64 {
    let (a2r2, ar) = (alpha * alpha * rc * rc, alpha * rc);
    let c = 4.0 * ar.powi(4) + 6.0 * a2r2 + 3.0;
    let d = 8.0 * ar.powi(6) + 20.0 * ar.powi(4) + 30.0 * a2r2 + 15.0;
    let root = (13.0 / 6.0 * c * c + 2.0 / 15.0 * d * d - 13.0 / 15.0 * c * d)
        .max(0.0)
        .sqrt();
    m2 * (-a2r2).exp() / (n as f64 * volume * alpha.powi(4) * rc.powi(9)).sqrt() * root
}

/// Per-axis tables of the k-space sum over the mesh's central Brillouin zone, at each zone
/// wave number k: k itself, e^{−k²/2α²}, Ũ²/ΣŨ² (ratio), and over all its aliases
/// k_m = k + 2πm/h the sums Σ_m e^{−k_m²/2α²} and Σ_m k_m² e^{−k_m²/2α²}.
struct AxisTables {
    k: Vec<f64>,
    e: Vec<f64>,
    ratio: Vec<f64>,
    e_aliased: Vec<f64>,
    k2e_aliased: Vec<f64>,
}

/// Most aliases on each side counted in [`AxisTables`] (fewer where they weigh nothing):
/// beyond them e^{−k_m²/2α²} is negligible wherever the mesh resolves α at all.
const ALIASES: i32 = 12;

fn axis_tables(m: usize, l: f64, p: usize, alpha: f64) -> AxisTables {
    let h = l / m as f64;
    let gauss = |k: f64| (-k * k / (2.0 * alpha * alpha)).exp();
    let mut t = AxisTables {
        k: Vec::new(),
        e: Vec::new(),
        ratio: Vec::new(),
        e_aliased: Vec::new(),
        k2e_aliased: Vec::new(),
    };
    for i in 0..m {
        let n = if i <= m / 2 {
            i as f64
        } else {
            i as f64 - m as f64
        };
        let kk = 2.0 * PI * n / l;
        let u2 = sinc(0.5 * kk * h).powi(2 * p as i32);
        // |k_m| ≥ (2|m| − 1)π/h: aliases stop counting once that bound weighs below 1e-16.
        let counted = (1..=ALIASES)
            .take_while(|&a| gauss((2 * a - 1) as f64 * PI / h) > 1e-16)
            .count() as i32;
        let images = (-counted..=counted).map(|a| kk + 2.0 * PI * a as f64 / h);
        t.k.push(kk);
        t.e.push(gauss(kk));
        t.ratio.push(u2 / alias_sum(kk, h, p));
        t.e_aliased.push(images.clone().map(gauss).sum());
        t.k2e_aliased
            .push(images.map(|km| km * km * gauss(km)).sum());
    }
    t
}

/// k-space rms force error estimate (absolute, prefactor 1). The field's spectrum counts at
/// every wave number, beyond the mesh's Brillouin zone too: a mesh too coarse for the
/// splitting (α·h large, as a thin slab's few cells across a wide box give) misses that
/// part, and the estimate says so (a sum over the zone alone would not).
pub fn kspace_error(
    m2: f64,
    n: usize,
    lengths: DVec3,
    mesh: [usize; 3],
    order: usize,
    alpha: f64,
) -> f64 {
    let t: Vec<_> = (0..3)
        .map(|d| axis_tables(mesh[d], lengths[d], order, alpha))
        .collect();
    // Σ over the zone of f(axis 0) · f(axis 1) · f(axis 2), each factor summed over its axis.
    let sum = |f: &dyn Fn(&AxisTables, usize) -> f64| -> [f64; 3] {
        let mut out = [0.0; 3];
        for (d, o) in out.iter_mut().enumerate() {
            *o = (0..mesh[d]).map(|i| f(&t[d], i)).sum();
        }
        out
    };
    // Σ_k Σ_m |k_m|² E(k_m): the field's whole spectrum (the k = 0 mode adds 0).
    let e = sum(&|t, i| t.e_aliased[i]);
    let k2e = sum(&|t, i| t.k2e_aliased[i]);
    let full = k2e[0] * e[1] * e[2] + e[0] * k2e[1] * e[2] + e[0] * e[1] * k2e[2];
    // Σ_k k² E(k) (Ũ²/ΣŨ²)²: what the mesh with its optimal influence function captures.
    let er2 = sum(&|t, i| t.e[i] * t.ratio[i].powi(2));
    let k2er2 = sum(&|t, i| t.k[i].powi(2) * t.e[i] * t.ratio[i].powi(2));
    let aliased =
        k2er2[0] * er2[1] * er2[2] + er2[0] * k2er2[1] * er2[2] + er2[0] * er2[1] * k2er2[2];
    let volume = lengths.x * lengths.y * lengths.z;
    4.0 * PI * m2 / (3.0 * volume) * ((full - aliased).max(0.0) / n as f64).sqrt()
}

/// The splitting α at which the real-space error equals `target` for cut-off `rc` (bisection).
pub fn alpha_for(target: f64, m2: f64, n: usize, volume: f64, rc: f64) -> f64 {
    let (mut lo, mut hi) = (1e-3 / rc, 20.0 / rc);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if real_space_error(m2, n, volume, mid, rc) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// A tuned parameter set with its estimates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tuned {
    /// Parameters.
    pub params: P3mParams,
    /// Estimated absolute rms force error (prefactor 1).
    pub estimated_error: f64,
    /// Model cost of one evaluation (arbitrary units, for ranking).
    pub cost: f64,
}

/// Weight of the FFT term of [`model_cost`] for the periodic mesh.
pub const PERIODIC_FFT_WEIGHT: f64 = 60.0;

/// Model cost of one P3M evaluation (arbitrary units, for ranking candidates): `pairs`
/// real-space sources per particle, assignment and interpolation of order `order`, and FFTs of
/// `fft_cells` mesh points weighted by `fft_weight` (per point and log2 of the size).
pub fn model_cost(n: usize, pairs: f64, order: usize, fft_cells: f64, fft_weight: f64) -> f64 {
    40.0 * n as f64 * pairs
        + 12.0 * n as f64 * order.pow(3) as f64
        + fft_weight * fft_cells * fft_cells.log2()
}

/// Candidates (best first) for an absolute rms force error `target` (prefactor 1) of `n`
/// dipoles with Σ m² = `m2` in a periodic box.
pub fn candidates(target: f64, m2: f64, n: usize, lengths: DVec3) -> Vec<Tuned> {
    candidates_up_to(target, m2, n, lengths, 0.5 * lengths.min_element())
}

/// As [`candidates`], with real-space cut-offs up to `rc_max` (open boundaries have no images,
/// so the cut-off is not bounded by the box).
pub fn candidates_up_to(target: f64, m2: f64, n: usize, lengths: DVec3, rc_max: f64) -> Vec<Tuned> {
    let volume = lengths.x * lengths.y * lengths.z;
    let spacing = (volume / n as f64).cbrt();
    let density = n as f64 / volume;
    let mut out = Vec::new();
    let mut cutoffs: Vec<f64> = [1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0]
        .iter()
        .map(|f| f * spacing)
        .filter(|rc| *rc < rc_max)
        .collect();
    cutoffs.push(rc_max);
    for rc in cutoffs {
        let alpha = alpha_for(target / 2f64.sqrt(), m2, n, volume, rc);
        let er = real_space_error(m2, n, volume, alpha, rc);
        for order in 3..=7usize {
            // Mesh spacing from coarse to fine until the total error is met.
            let mut h = 4.0 / alpha;
            for _ in 0..60 {
                let mesh = [0, 1, 2].map(|d| fft_size((lengths[d] / h).ceil() as usize));
                let ek = kspace_error(m2, n, lengths, mesh, order, alpha);
                let total = (er * er + ek * ek).sqrt();
                let cells = (mesh[0] * mesh[1] * mesh[2]) as f64;
                if total <= target {
                    // Sources per particle; beyond 0.4 of the shortest box side the cell list
                    // no longer applies and real space visits all pairs (scalar, ~3× dearer).
                    let pairs = if rc <= 0.4 * lengths.min_element() {
                        density * 4.0 / 3.0 * PI * rc.powi(3)
                    } else {
                        3.0 * n as f64
                    };
                    let cost = model_cost(n, pairs, order, cells, PERIODIC_FFT_WEIGHT);
                    out.push(Tuned {
                        params: P3mParams {
                            mesh,
                            order,
                            alpha,
                            r_cut: rc,
                        },
                        estimated_error: total,
                        cost,
                    });
                    break;
                }
                if cells > 3e7 {
                    break;
                }
                h *= 0.93;
            }
        }
    }
    out.sort_by(|a, b| a.cost.total_cmp(&b.cost));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_the_published_parameter_trends() {
        // physics.md §4.4 (N = 1000 unit dipoles, L = 10): target 1e-4 with r_c = 3 needs α ≈ 1.2.
        let a = alpha_for(1e-4 / 2f64.sqrt(), 1000.0, 1000, 1000.0, 3.0);
        assert!((a - 1.207).abs() < 0.1, "{a}");
        // Higher order needs a coarser mesh at the same α.
        let l = DVec3::splat(10.0);
        let e4 = kspace_error(1000.0, 1000, l, [40, 40, 40], 4, 1.073);
        let e7 = kspace_error(1000.0, 1000, l, [40, 40, 40], 7, 1.073);
        assert!(e7 < e4);
        assert_eq!(fft_size(49), 50);
        assert_eq!(fft_size(97), 100);
    }

    #[test]
    fn minimum_meshes_match_the_independent_table() {
        // physics.md §4.4 (computed there by an independent script from the same ESPResSo
        // formulas): N = 1000 unit dipoles in L = 10; the smallest even mesh at which the
        // combined estimate √(real² + k-space²) reaches the target, for cao 3 to 7 (None: not
        // within 128).
        let table: [(f64, f64, f64, [Option<usize>; 5]); 5] = [
            (
                1e-3,
                3.0,
                1.073,
                [Some(74), Some(40), Some(30), Some(26), Some(24)],
            ),
            (
                1e-4,
                2.5,
                1.477,
                [None, Some(112), Some(70), Some(54), Some(46)],
            ),
            (
                1e-4,
                3.0,
                1.207,
                [None, Some(82), Some(52), Some(42), Some(36)],
            ),
            (
                1e-4,
                4.0,
                0.875,
                [Some(108), Some(50), Some(34), Some(28), Some(24)],
            ),
            (
                1e-5,
                4.0,
                0.966,
                [None, Some(100), Some(58), Some(42), Some(34)],
            ),
        ];
        let l = DVec3::splat(10.0);
        for (target, rc, alpha, meshes) in table {
            let real = real_space_error(1000.0, 1000, 1000.0, alpha, rc);
            for (cao, want) in (3..=7).zip(meshes) {
                let got = (2..=64).map(|h| 2 * h).find(|&m| {
                    let k = kspace_error(1000.0, 1000, l, [m, m, m], cao, alpha);
                    (real * real + k * k).sqrt() <= target
                });
                assert_eq!(got, want, "target {target:e}, r_c {rc}, cao {cao}");
            }
        }
    }
}
