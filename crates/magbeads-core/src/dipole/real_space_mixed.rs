//! Mixed-precision tiles of the real-space sum over the cluster pair list of
//! [`super::clusters`]: the pair kernel runs in f32, two targets against the four sources of a
//! cluster in one 8-lane vector (the 2×N layout of GROMACS' nbnxm kernels), and the sums across
//! tiles are kept in f64.
//!
//! Three choices keep the f32 rounding at the level of the distance itself (relative ~1e-7):
//! - lengths are in units of the cut-off and moments in units of the largest |m| component, so
//!   that r⁻⁷ stays far inside the f32 range also in SI units;
//! - positions enter as f32 offsets from their cluster's centre, and the centres' difference
//!   (with the image shift) is taken in f64 once per cluster pair, so no absolute coordinate is
//!   ever rounded to f32;
//! - exp and erfc are f32 approximations of about f32 precision (the erfc of Abramowitz &
//!   Stegun 7.1.26, absolute error 1.5e-7, the same as the f64 "fast" kernel).
//!
//! The a priori error estimate does not include this rounding; the tests bound it against the
//! f64 kernel, and [`super::RealKernel::for_accuracy`] uses these tiles only for targets well
//! above it.

#![allow(clippy::needless_range_loop)] // the lane loops index several arrays by one lane

use super::clusters::{ClusterPairs, CLUSTER};
use glam::DVec3;
use std::f64::consts::PI;

/// Targets per lane loop.
const TPV: usize = 2;

/// f32 lanes of one lane loop: TPV targets × the CLUSTER sources of a cluster.
const W: usize = TPV * CLUSTER;

/// One value per lane.
type Lane = [f32; W];

/// One cluster in f32: offsets from its centre (x, y, z) and moments (mx, my, mz), scaled.
type Cluster32 = [[f32; CLUSTER]; 6];

/// Offset of padding slots from their cluster's centre, in cut-offs: far beyond the cut-off
/// from every real particle, and finite so that zero-weighted lanes stay finite.
const PAD: f32 = 1e6;

/// The f32 layout of a cluster pair list: per slot the scaled offsets from the cluster centre
/// and the scaled moments, per cluster its centre and half extent.
#[derive(Default)]
pub(crate) struct MixedSlots {
    /// The list generation the offsets were built for.
    generation: u64,
    /// Length unit (the cut-off the list was built for).
    length: f64,
    /// Moment unit (largest |m| component of the last update).
    moment: f64,
    /// Per cluster, its slots' offsets x, y, z in units of `length` and moments in units of
    /// `moment` (one contiguous block per cluster).
    lanes: Vec<Cluster32>,
    /// Centre of each cluster's bounding box (folded coordinates).
    centre: Vec<DVec3>,
    /// Half extent of each cluster's bounding box in units of `length`.
    extent: Vec<[f32; 3]>,
}

impl MixedSlots {
    /// Makes the layout current for `list` (offsets rebuilt after each list build) and writes
    /// the scaled moments `mom`.
    pub fn update(&mut self, list: &ClusterPairs, mom: &[DVec3], rc: f64) {
        if self.generation != list.generation || self.length != rc {
            self.build(list, rc);
        }
        let big = mom
            .iter()
            .map(|m| m.abs().max_element())
            .fold(0.0f64, f64::max);
        self.moment = if big > 0.0 { big } else { 1.0 };
        let inv = 1.0 / self.moment;
        for (i, m) in mom.iter().enumerate() {
            let s = list.slot_of[i];
            let (c, lane) = (s / CLUSTER, s % CLUSTER);
            let block = &mut self.lanes[c];
            block[3][lane] = (m.x * inv) as f32;
            block[4][lane] = (m.y * inv) as f32;
            block[5][lane] = (m.z * inv) as f32;
        }
    }

    fn build(&mut self, list: &ClusterPairs, rc: f64) {
        self.lanes.clear();
        self.lanes.resize(list.clusters(), [[0.0; CLUSTER]; 6]);
        self.centre.clear();
        self.extent.clear();
        let inv = 1.0 / rc;
        for (c, [lo, hi]) in list.bounds.iter().enumerate() {
            let centre = 0.5 * (*lo + *hi);
            let half = 0.5 * (*hi - *lo) * inv;
            self.centre.push(centre);
            self.extent
                .push([half.x as f32, half.y as f32, half.z as f32]);
            for (lane, s) in (c * CLUSTER..(c + 1) * CLUSTER).enumerate() {
                let p = DVec3::new(list.soa[0][s], list.soa[1][s], list.soa[2][s]);
                // Padding slots lie outside their cluster's bounding box.
                let inside = p.cmpge(*lo).all() && p.cmple(*hi).all();
                let d = (p - centre) * inv;
                for a in 0..3 {
                    self.lanes[c][a][lane] = if inside { d[a] as f32 } else { PAD };
                }
            }
        }
        self.generation = list.generation;
        self.length = rc;
    }

    /// Scale factors that turn the scaled sums into field and force: M/L³ and M²/L⁴.
    pub fn units(&self) -> (f64, f64) {
        let (m, l) = (self.moment, self.length);
        (m / (l * l * l), m * m / (l * l * l * l))
    }
}

/// The f32 pair kernel on cluster tiles, in the units of [`MixedSlots`].
pub(crate) struct MixedKernel<'a> {
    slots: &'a MixedSlots,
    list: &'a ClusterPairs,
    /// α in units of the cut-off.
    alpha: f32,
    /// 2/√π, 4α³/√π, 8α⁵/√π (scaled α).
    consts: [f32; 3],
}

impl<'a> MixedKernel<'a> {
    /// The kernel for splitting parameter `alpha` (1/length) on the current layout.
    pub fn new(slots: &'a MixedSlots, list: &'a ClusterPairs, alpha: f64) -> Self {
        let a = alpha * slots.length;
        let c2 = 2.0 / PI.sqrt();
        MixedKernel {
            slots,
            list,
            alpha: a as f32,
            consts: [
                c2 as f32,
                (2.0 * c2 * a.powi(3)) as f32,
                (4.0 * c2 * a.powi(5)) as f32,
            ],
        }
    }

    /// Adds to `part` (6 × CLUSTER values per cluster: field x, y, z, then force x, y, z, each
    /// over the cluster's slots; scaled units) all pair terms of cluster `ci` with its listed
    /// partners, for both sides of each pair.
    pub fn cluster(&self, ci: usize, part: &mut [f64]) {
        let (list, slots) = (self.list, self.slots);
        let own = slots.lanes[ci];
        let inv_l = 1.0 / slots.length;
        let mut acc = [[[0.0f32; W]; 6]; CLUSTER / TPV];
        for &(cj, sh) in &list.partners[list.start[ci]..list.start[ci + 1]] {
            let cj = cj as usize;
            // Centre of the source cluster's image seen from the target cluster's centre.
            let d = (slots.centre[cj] + list.shifts[sh as usize] - slots.centre[ci]) * inv_l;
            let d = [d.x as f32, d.y as f32, d.z as f32];
            let mut other = slots.lanes[cj];
            for a in 0..3 {
                for lane in 0..CLUSTER {
                    other[a][lane] += d[a];
                }
            }
            let ext = slots.extent[cj];
            let bbox = [0, 1, 2].map(|a| [d[a] - ext[a], d[a] + ext[a]]);
            let share = if cj == ci && sh == 13 {
                self.tile::<true>(&own, &other, bbox, &mut acc)
            } else {
                self.tile::<false>(&own, &other, bbox, &mut acc)
            };
            let dst = &mut part[6 * CLUSTER * cj..6 * CLUSTER * (cj + 1)];
            for a in 0..6 {
                for lane in 0..CLUSTER {
                    let s: f32 = (0..TPV).map(|t| share[a][lane + t * CLUSTER]).sum();
                    dst[a * CLUSTER + lane] += s as f64;
                }
            }
        }
        let dst = &mut part[6 * CLUSTER * ci..6 * CLUSTER * (ci + 1)];
        for (p, sums) in acc.iter().enumerate() {
            for a in 0..6 {
                for (t, lanes) in sums[a].chunks_exact(CLUSTER).enumerate() {
                    dst[a * CLUSTER + TPV * p + t] += lanes.iter().sum::<f32>() as f64;
                }
            }
        }
    }

    /// Adds to `acc[p]` the field (0–2) and force (3–5) on the targets 2p (lanes 0–3) and
    /// 2p + 1 (lanes 4–7) of `own` from the sources of `other` (positions in `own`'s frame)
    /// within the cut-off (with `DIAG`, `other` is `own` and only sources after the target
    /// count) and returns the sources' field from the targets and minus the pair forces, per
    /// lane (source lane % CLUSTER). Target pairs farther than the cut-off from the sources'
    /// bounding box `bbox` (per axis lower, upper) are skipped.
    #[inline(always)]
    fn tile<const DIAG: bool>(
        &self,
        own: &Cluster32,
        other: &Cluster32,
        bbox: [[f32; 2]; 3],
        acc: &mut [[Lane; 6]; CLUSTER / TPV],
    ) -> [Lane; 6] {
        let [c2, a3, a5] = self.consts;
        let alpha = self.alpha;
        let src: [Lane; 6] =
            std::array::from_fn(|a| std::array::from_fn(|l| other[a][l % CLUSTER]));
        let mut share = [[0.0f32; W]; 6];
        // Squared distance of each target from the sources' bounding box, in lanes.
        let mut gap2 = [0.0f32; CLUSTER];
        for a in 0..3 {
            for t in 0..CLUSTER {
                let x = own[a][t];
                let (below, above) = (bbox[a][0] - x, x - bbox[a][1]);
                let g = if below > above { below } else { above };
                let g = if g > 0.0 { g } else { 0.0 };
                gap2[t] = g.mul_add(g, gap2[t]);
            }
        }
        for p in 0..CLUSTER / TPV {
            // A margin for the rounding of the f32 box against the f64 pair list.
            if (0..TPV).all(|t| gap2[TPV * p + t] >= 1.0 + 1e-5) {
                continue;
            }
            let tgt: [Lane; 6] =
                std::array::from_fn(|a| std::array::from_fn(|l| own[a][TPV * p + l / CLUSTER]));
            // Target pairs near the box but with no source within the cut-off skip the kernel
            // after this cheap distance pass.
            let mut any = false;
            for lane in 0..W {
                let r2 = (0..3)
                    .map(|a| (tgt[a][lane] - src[a][lane]) * (tgt[a][lane] - src[a][lane]))
                    .sum::<f32>();
                any |= r2 < 1.0;
            }
            if !any {
                continue;
            }
            let a = &mut acc[p];
            for lane in 0..W {
                let (rx, ry, rz) = (
                    tgt[0][lane] - src[0][lane],
                    tgt[1][lane] - src[1][lane],
                    tgt[2][lane] - src[2][lane],
                );
                let (mix, miy, miz) = (tgt[3][lane], tgt[4][lane], tgt[5][lane]);
                let (mjx, mjy, mjz) = (src[3][lane], src[4][lane], src[5][lane]);
                let r2 = rx.mul_add(rx, ry.mul_add(ry, rz * rz));
                let later = !DIAG || lane % CLUSTER > TPV * p + lane / CLUSTER;
                let inside = r2 < 1.0 && r2 > 0.0 && later;
                // Outside lanes compute at unit distance and are weighted by zero.
                let r2 = if inside { r2 } else { 1.0 };
                let w = if inside { 1.0 } else { 0.0 };
                let d = r2.sqrt();
                let ar = alpha * d;
                let e = exp_neg32(-ar * ar);
                // One division for both 1/d and the Abramowitz–Stegun t = 1/(1 + p·αd).
                let q = ERFC_P32.mul_add(ar, 1.0);
                let inv = 1.0 / (d * q);
                let inv_d = inv * q;
                let erfc = erfc_as_t32(inv * d, e);
                let (e, erfc) = (w * e, w * erfc);
                let inv_r2 = inv_d * inv_d;
                let b1 = (c2 * ar).mul_add(e, erfc) * (inv_r2 * inv_d);
                let b2 = 3.0f32.mul_add(b1, a3 * e) * inv_r2;
                let b3 = 5.0f32.mul_add(b2, a5 * e) * inv_r2;
                let mjr = mjx.mul_add(rx, mjy.mul_add(ry, mjz * rz));
                let mir = mix.mul_add(rx, miy.mul_add(ry, miz * rz));
                let mimj = mix.mul_add(mjx, miy.mul_add(mjy, miz * mjz));
                let (mjr_b2, mir_b2) = (mjr * b2, mir * b2);
                a[0][lane] = (-mjx).mul_add(b1, rx.mul_add(mjr_b2, a[0][lane]));
                a[1][lane] = (-mjy).mul_add(b1, ry.mul_add(mjr_b2, a[1][lane]));
                a[2][lane] = (-mjz).mul_add(b1, rz.mul_add(mjr_b2, a[2][lane]));
                share[0][lane] = (-mix).mul_add(b1, rx.mul_add(mir_b2, share[0][lane]));
                share[1][lane] = (-miy).mul_add(b1, ry.mul_add(mir_b2, share[1][lane]));
                share[2][lane] = (-miz).mul_add(b1, rz.mul_add(mir_b2, share[2][lane]));
                let sr = b2.mul_add(mimj, -(mir * mjr) * b3);
                let fx = rx.mul_add(sr, b2 * mix.mul_add(mjr, mjx * mir));
                let fy = ry.mul_add(sr, b2 * miy.mul_add(mjr, mjy * mir));
                let fz = rz.mul_add(sr, b2 * miz.mul_add(mjr, mjz * mir));
                a[3][lane] += fx;
                a[4][lane] += fy;
                a[5][lane] += fz;
                share[3][lane] -= fx;
                share[4][lane] -= fy;
                share[5][lane] -= fz;
            }
        }
        share
    }
}

/// The constant p of Abramowitz & Stegun 7.1.26 in f32.
const ERFC_P32: f32 = 0.327_591_1;

/// Abramowitz & Stegun 7.1.26 in f32 from t = 1/(1 + p x) and e^{−x²}.
#[inline(always)]
fn erfc_as_t32(t: f32, exp_mx2: f32) -> f32 {
    let p = 1.061_405_4f32.mul_add(t, -1.453_152);
    let p = p.mul_add(t, 1.421_413_7);
    let p = p.mul_add(t, -0.284_496_72);
    let p = p.mul_add(t, 0.254_829_6);
    t * p * exp_mx2
}

/// e^x for x ≤ 0 in f32 (relative error about 1e-7; clamped below at −87), written without
/// calls or float-to-integer casts so that lane loops vectorise.
#[inline(always)]
pub(crate) fn exp_neg32(x: f32) -> f32 {
    // ln 2 split so that n·LN2_HI is exact for the n that occur.
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    let x = x.max(-87.0);
    let n = (x * std::f32::consts::LOG2_E).round_ties_even();
    let r = n.mul_add(-LN2_LO, n.mul_add(-LN2_HI, x));
    let mut p = 1.0f32 / 5040.0;
    for c in [
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = p.mul_add(r, c);
    }
    // 2^n from the bits of n + 127 + 2^23, whose low bits hold n + 127.
    let biased = (n + (127.0 + 8_388_608.0)).to_bits();
    p * f32::from_bits(biased << 23)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f32_exp_is_accurate_to_f32_precision() {
        let mut worst = 0.0f64;
        for k in 0..4000 {
            // The exact exponential of the f32 argument itself.
            let x = (-30.0 * k as f64 / 4000.0) as f32 as f64;
            let a = exp_neg32(x as f32) as f64;
            worst = worst.max((a - x.exp()).abs() / x.exp());
        }
        assert!(worst < 3e-7, "worst relative error {worst}");
    }

    #[test]
    fn f32_erfc_matches_the_f64_approximation() {
        for k in 1..400 {
            let x = 4.0 * k as f64 / 400.0;
            let e = (-x * x).exp();
            let t = 1.0 / (1.0 + super::super::p3m::ERFC_P * x);
            let a = erfc_as_t32(t as f32, e as f32) as f64;
            let b = super::super::p3m::erfc_as_t(t, e);
            assert!((a - b).abs() <= 1e-6 * b, "{x}: {a} vs {b}");
        }
    }
}
