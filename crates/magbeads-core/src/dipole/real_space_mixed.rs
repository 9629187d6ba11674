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
use super::pair_kernel::PairConsts;
use glam::DVec3;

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
    /// The pair constants with α in units of the cut-off.
    pair: PairConsts<f32>,
}

impl<'a> MixedKernel<'a> {
    /// The kernel for splitting parameter `alpha` (1/length) on the current layout.
    pub fn new(slots: &'a MixedSlots, list: &'a ClusterPairs, alpha: f64) -> Self {
        MixedKernel {
            slots,
            list,
            pair: PairConsts::new(alpha * slots.length, |x| x as f32),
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
                let r: [f32; 3] = std::array::from_fn(|c| tgt[c][lane] - src[c][lane]);
                let r2 = r[0].mul_add(r[0], r[1].mul_add(r[1], r[2] * r[2]));
                let later = !DIAG || lane % CLUSTER > TPV * p + lane / CLUSTER;
                let inside = r2 < 1.0 && r2 > 0.0 && later;
                let mi = std::array::from_fn(|c| tgt[3 + c][lane]);
                let mj = std::array::from_fn(|c| src[3 + c][lane]);
                self.pair
                    .add::<true, W>(lane, r, r2, inside, mi, mj, a, &mut share);
            }
        }
        share
    }
}
