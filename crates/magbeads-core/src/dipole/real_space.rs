//! The erfc-screened real-space part of a P3M evaluation in a periodic box: the pairs within
//! the cut-off r_c, each once, through the cluster pair list of [`super::clusters`] (or all
//! pairs by minimum image in boxes where that list does not apply: shorter than two cut-offs,
//! or too few columns).

#![allow(clippy::needless_range_loop)] // the sweeps index several coordinate arrays by one slot

use super::clusters::{ClusterPairs, CLUSTER};
use super::pair_kernel::PairConsts;
use super::real_space_mixed::{MixedKernel, MixedSlots};
use super::special::screened;
use super::DipoleOutput;
use super::RealKernel;
use glam::DVec3;
use rayon::prelude::*;

/// The erfc-screened real-space part of a P3M evaluation in a periodic box.
pub(crate) struct RealSpace {
    /// Box lengths.
    pub lengths: DVec3,
    /// Cut-off.
    pub r_cut: f64,
    /// Skin of the cluster pair list (0: rebuilt whenever a position changes).
    pub skin: f64,
    /// Splitting parameter.
    pub alpha: f64,
    /// Prefactor.
    pub prefactor: f64,
    /// Pair kernel: erfc and precision.
    pub kernel: RealKernel,
}

impl RealSpace {
    /// Adds the erfc-screened pair terms within the cut-off (periodic cluster pair list, or all
    /// pairs by minimum image in boxes where that list does not apply). `scratch` keeps the pair
    /// list and the per-task partial sums between evaluations.
    pub(crate) fn compute(
        &self,
        pos: &[DVec3],
        mom: &[DVec3],
        out: &mut DipoleOutput,
        scratch: &mut RealScratch,
    ) {
        if ClusterPairs::applies(self.lengths, self.r_cut + self.skin, pos.len()) {
            self.real_space_clusters(pos, mom, out, scratch);
        } else {
            self.real_space_small(pos, mom, out);
        }
    }

    /// (box lengths, cut-off, α, prefactor, kernel).
    fn parameters(&self) -> (DVec3, f64, f64, f64, RealKernel) {
        (
            self.lengths,
            self.r_cut,
            self.alpha,
            self.prefactor,
            self.kernel,
        )
    }

    /// Real space where the cluster pair list does not apply: all pairs, minimum image.
    fn real_space_small(&self, pos: &[DVec3], mom: &[DVec3], out: &mut DipoleOutput) {
        let (l, rc, alpha, k, kernel) = self.parameters();
        let fast = kernel != RealKernel::Exact;
        out.field
            .par_iter_mut()
            .zip(out.force.par_iter_mut())
            .enumerate()
            .for_each(|(i, (bi, fi))| {
                let (mi, ri) = (mom[i], pos[i]);
                let (mut b, mut f) = (DVec3::ZERO, DVec3::ZERO);
                for j in 0..pos.len() {
                    let mut r = ri - pos[j];
                    r -= l * (r / l).round();
                    let d2 = r.length_squared();
                    if j == i || d2 >= rc * rc {
                        continue;
                    }
                    let (b1, b2, b3) = screened(alpha, d2.sqrt(), fast);
                    let mj = mom[j];
                    let (mir, mjr) = (mi.dot(r), mj.dot(r));
                    b += -mj * b1 + r * (mjr * b2);
                    f += (mi.dot(mj) * r + mi * mjr + mj * mir) * b2 - r * (mir * mjr * b3);
                }
                *bi += k * b;
                *fi += k * f;
            });
    }

    /// Real space over the cluster pair list: each listed cluster pair as one tile of
    /// CLUSTER × CLUSTER lanes (masked beyond the cut-off), in f64 or, with
    /// [`RealKernel::Mixed`], in the f32 tiles of [`super::real_space_mixed`].
    fn real_space_clusters(
        &self,
        pos: &[DVec3],
        mom: &[DVec3],
        out: &mut DipoleOutput,
        scratch: &mut RealScratch,
    ) {
        let (l, rc, alpha, k, kernel) = self.parameters();
        scratch.clusters.update(pos, mom, l, rc, self.skin);
        let list = &scratch.clusters;
        if kernel == RealKernel::Mixed {
            scratch.mixed.update(list, mom, rc);
            let tiles = MixedKernel::new(&scratch.mixed, list, alpha);
            let (kb, kf) = scratch.mixed.units();
            sweep(list, &mut scratch.partials, |ci, part| {
                tiles.cluster(ci, part)
            });
            // Rounding can only overflow f32 for pairs nearer than ~1e-6 cut-offs: then the
            // evaluation is repeated in f64.
            if scratch.partials.iter().flatten().all(|v| v.is_finite()) {
                scatter(
                    list,
                    &scratch.partials,
                    &mut scratch.sums,
                    k * kb,
                    k * kf,
                    out,
                );
                return;
            }
        }
        let tiles = Kernel {
            rc2: rc * rc,
            pair: PairConsts::new(alpha, |x| x),
            list,
        };
        if kernel == RealKernel::Exact {
            sweep(list, &mut scratch.partials, |ci, part| {
                tiles.cluster::<false>(ci, part)
            });
        } else {
            sweep(list, &mut scratch.partials, |ci, part| {
                tiles.cluster::<true>(ci, part)
            });
        }
        scatter(list, &scratch.partials, &mut scratch.sums, k, k, out);
    }
}

/// Runs `cluster(ci, part)` for every cluster in parallel tasks over contiguous cluster ranges
/// with about equal numbers of listed pairs; each task adds into its own partial sums
/// (6 × CLUSTER values per cluster), kept in `partials`.
fn sweep<F>(list: &ClusterPairs, partials: &mut Vec<Vec<f64>>, cluster: F)
where
    F: Fn(usize, &mut [f64]) + Sync,
{
    let nc = list.clusters();
    let tasks = (rayon::current_num_threads() * TASKS_PER_THREAD).min(nc.max(1));
    let pairs = list.partners.len();
    let bounds: Vec<usize> = (0..=tasks)
        .map(|t| {
            list.start
                .partition_point(|&s| s < pairs * t / tasks)
                .min(nc)
        })
        .collect();
    partials.resize(tasks, Vec::new());
    partials.truncate(tasks);
    partials.par_iter_mut().enumerate().for_each(|(t, part)| {
        part.clear();
        part.resize(6 * nc * CLUSTER, 0.0);
        for ci in bounds[t]..bounds[t + 1] {
            cluster(ci, part);
        }
    });
}

/// Adds the tasks' partial sums to the particles' field (× `kb`) and force (× `kf`): first
/// summed per slot in slot order (sequential reads of every partial), then read once per
/// particle.
fn scatter(
    list: &ClusterPairs,
    partials: &[Vec<f64>],
    sums: &mut Vec<[f64; 6]>,
    kb: f64,
    kf: f64,
    out: &mut DipoleOutput,
) {
    sums.resize(list.soa[0].len(), [0.0; 6]);
    sums.par_chunks_mut(CLUSTER)
        .enumerate()
        .for_each(|(c, dst)| {
            for (lane, v) in dst.iter_mut().enumerate() {
                let at = 6 * CLUSTER * c + lane;
                *v = [0.0; 6];
                for p in partials {
                    for a in 0..6 {
                        v[a] += p[at + a * CLUSTER];
                    }
                }
            }
        });
    let sums = &*sums;
    out.field
        .par_iter_mut()
        .zip(out.force.par_iter_mut())
        .enumerate()
        .for_each(|(i, (b, f))| {
            let v = sums[list.slot_of[i]];
            *b += kb * DVec3::new(v[0], v[1], v[2]);
            *f += kf * DVec3::new(v[3], v[4], v[5]);
        });
}

/// Scratch of the real-space sum kept between evaluations: the cluster pair list, its f32
/// layout, the per-task partial sums and their per-slot totals.
#[derive(Default)]
pub(crate) struct RealScratch {
    clusters: ClusterPairs,
    mixed: MixedSlots,
    partials: Vec<Vec<f64>>,
    sums: Vec<[f64; 6]>,
}

/// Parallel tasks per thread of the real-space sweep.
const TASKS_PER_THREAD: usize = 2;

/// One cluster's lanes: x, y, z (image-shifted), mx, my, mz.
type Lanes = [[f64; CLUSTER]; 6];

/// The lanes of cluster `c`, its positions shifted by `shift`.
#[inline(always)]
fn load(soa: &[Vec<f64>; 6], c: usize, shift: DVec3) -> Lanes {
    let r = c * CLUSTER..(c + 1) * CLUSTER;
    let mut v = [[0.0; CLUSTER]; 6];
    for a in 0..6 {
        v[a].copy_from_slice(&soa[a][r.clone()]);
    }
    for lane in 0..CLUSTER {
        v[0][lane] += shift.x;
        v[1][lane] += shift.y;
        v[2][lane] += shift.z;
    }
    v
}

/// The erfc-screened pair kernel on cluster tiles (f64).
struct Kernel<'a> {
    rc2: f64,
    pair: PairConsts<f64>,
    list: &'a ClusterPairs,
}

impl Kernel<'_> {
    /// Adds to `part` (6 × CLUSTER values per cluster: field x, y, z, then force x, y, z, each
    /// over the cluster's slots) all pair terms of cluster `ci` with its listed partners, for
    /// both sides of each pair; the targets' sums stay in lanes until the cluster is done, the
    /// partners' shares are added once per tile.
    fn cluster<const FAST: bool>(&self, ci: usize, part: &mut [f64]) {
        let list = self.list;
        let own = load(&list.soa, ci, DVec3::ZERO);
        let mut acc = [[[0.0f64; CLUSTER]; 6]; CLUSTER];
        for &(cj, sh) in &list.partners[list.start[ci]..list.start[ci + 1]] {
            let cj = cj as usize;
            let shift = list.shifts[sh as usize];
            let other = load(&list.soa, cj, shift);
            let [lo, hi] = list.bounds[cj];
            let bbox = [lo + shift, hi + shift];
            let share = if cj == ci && sh == 13 {
                self.tile::<FAST, true>(&own, &other, bbox, &mut acc)
            } else {
                self.tile::<FAST, false>(&own, &other, bbox, &mut acc)
            };
            let dst = &mut part[6 * CLUSTER * cj..6 * CLUSTER * (cj + 1)];
            for a in 0..6 {
                for lane in 0..CLUSTER {
                    dst[a * CLUSTER + lane] += share[a][lane];
                }
            }
        }
        let dst = &mut part[6 * CLUSTER * ci..6 * CLUSTER * (ci + 1)];
        for (i, sums) in acc.iter().enumerate() {
            for a in 0..6 {
                dst[a * CLUSTER + i] += sums[a].iter().sum::<f64>();
            }
        }
    }

    /// Adds to `acc[i]` (per lane) the field (0–2) and force (3–5) on each target i of `own`
    /// from the sources of `other` within the cut-off (with `DIAG`, `other` is `own` and only
    /// sources after the target count) and returns the sources' field from the targets and
    /// minus the pair forces, per source lane. Targets farther than the cut-off from the
    /// sources' bounding box `bbox` are skipped. `FAST` selects the Abramowitz–Stegun erfc,
    /// which keeps the lane loop free of calls so that it vectorises.
    #[inline(always)]
    fn tile<const FAST: bool, const DIAG: bool>(
        &self,
        own: &Lanes,
        other: &Lanes,
        bbox: [DVec3; 2],
        acc: &mut [[[f64; CLUSTER]; 6]; CLUSTER],
    ) -> Lanes {
        let rc2 = self.rc2;
        let [jx, jy, jz, jmx, jmy, jmz] = other;
        let mut share = [[0.0f64; CLUSTER]; 6];
        for i in 0..CLUSTER {
            let (xi, yi, zi) = (own[0][i], own[1][i], own[2][i]);
            let p = DVec3::new(xi, yi, zi);
            if (bbox[0] - p)
                .max(p - bbox[1])
                .max(DVec3::ZERO)
                .length_squared()
                >= rc2
            {
                continue;
            }
            let (mix, miy, miz) = (own[3][i], own[4][i], own[5][i]);
            let a = &mut acc[i];
            for lane in 0..CLUSTER {
                let r = [xi - jx[lane], yi - jy[lane], zi - jz[lane]];
                let r2 = r[0].mul_add(r[0], r[1].mul_add(r[1], r[2] * r[2]));
                let inside = r2 < rc2 && r2 > 0.0 && (!DIAG || lane > i);
                let mj = [jmx[lane], jmy[lane], jmz[lane]];
                let mi = [mix, miy, miz];
                self.pair
                    .add::<FAST, CLUSTER>(lane, r, r2, inside, mi, mj, a, &mut share);
            }
        }
        share
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Uniform particles (seed `seed`) plus six dense chains (clusters that span much of the box
    /// height) and one particle outside the box, in a 23 × 19 × 17 box, lengths × `unit`.
    fn uniform_and_chains(unit: f64, seed: u64) -> (Vec<DVec3>, Vec<DVec3>, DVec3) {
        let lengths = DVec3::new(23.0, 19.0, 17.0) * unit;
        let (mut pos, mut mom) = super::super::direct::tests::random_in(1500, lengths, seed);
        for c in 0..6 {
            for k in 0..14 {
                let p = DVec3::new(3.0 * c as f64 + 0.3, 2.0 + 2.5 * c as f64, k as f64 + 0.5);
                pos.push(p * unit);
                mom.push(DVec3::new(0.0, 0.1, 1.0));
            }
        }
        pos[7] += DVec3::new(-23.0, 38.0, 17.0) * unit;
        (pos, mom, lengths)
    }

    /// Relative rms differences (field, force) between the cluster path and the all-pairs
    /// path, for `mom` and then, reusing the list, for the moments rotated and halved.
    fn cluster_vs_all_pairs(rs: &RealSpace, pos: &[DVec3], mom: &[DVec3]) -> Vec<(f64, f64)> {
        assert!(ClusterPairs::applies(rs.lengths, rs.r_cut, pos.len()));
        let mut scratch = RealScratch::default();
        let rotated: Vec<DVec3> = mom
            .iter()
            .map(|m| DVec3::new(m.y, m.z, m.x) * 0.5)
            .collect();
        [mom, &rotated]
            .into_iter()
            .map(|mom| {
                let n = pos.len();
                let (mut a, mut b) = (DipoleOutput::default(), DipoleOutput::default());
                a.reset(n);
                b.reset(n);
                rs.compute(pos, mom, &mut a, &mut scratch);
                rs.real_space_small(pos, mom, &mut b);
                (
                    super::super::rel_rms(&a.field, &b.field),
                    super::super::rel_rms(&a.force, &b.force),
                )
            })
            .collect()
    }

    /// The cluster pair list against all pairs by minimum image, on uniform particles and
    /// dense chains, with positions outside the box and a second call that reuses the list
    /// with new moments.
    #[test]
    fn cluster_pairs_match_all_pairs_by_minimum_image() {
        let (pos, mom, lengths) = uniform_and_chains(1.0, 3);
        for kernel in [RealKernel::Exact, RealKernel::Fast] {
            let rs = RealSpace {
                lengths,
                r_cut: 5.1,
                skin: 0.0,
                alpha: 0.6,
                prefactor: 1.3,
                kernel,
            };
            for (round, (err_b, err_f)) in cluster_vs_all_pairs(&rs, &pos, &mom)
                .into_iter()
                .enumerate()
            {
                assert!(
                    err_b < 1e-12 && err_f < 1e-12,
                    "{kernel:?} {round}: {err_b} {err_f}"
                );
            }
        }
    }

    /// A list with a skin, refreshed as the particles move (across the box's faces too),
    /// equals a fresh build and the sums of all pairs by minimum image at every step, to
    /// rounding in f64 and within the f32 tiles' bound (1e-5) in the mixed kernel. It is
    /// rebuilt only once a particle has moved more than half the skin from where the list
    /// was built.
    #[test]
    fn a_skin_list_follows_moving_particles_and_equals_a_fresh_build() {
        let (mut pos, mom, lengths) = uniform_and_chains(1.0, 5);
        for kernel in [RealKernel::Exact, RealKernel::Mixed] {
            let skinned = RealSpace {
                lengths,
                r_cut: 5.1,
                skin: 0.8,
                alpha: 0.6,
                prefactor: 1.3,
                kernel,
            };
            let fresh = RealSpace {
                skin: 0.0,
                ..skinned
            };
            let mut scratch = RealScratch::default();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
            let mut builds = Vec::new();
            for step in 0..8 {
                // Each step carries every particle by 0.18 (across the box's faces) and moves
                // it by up to 0.02 per component: the skin's half (0.4) is passed every few
                // steps, and no two particles come much nearer than they were.
                for p in pos.iter_mut() {
                    let noise =
                        DVec3::new(rng.gen(), rng.gen(), rng.gen()) * 0.04 - DVec3::splat(0.02);
                    *p += DVec3::new(0.13, -0.07, 0.11) + noise;
                }
                let generation = scratch.clusters.generation - scratch.clusters.refreshes;
                let [mut a, mut b, mut c] = [0; 3].map(|_| DipoleOutput::default());
                for o in [&mut a, &mut b, &mut c] {
                    o.reset(pos.len());
                }
                skinned.compute(&pos, &mom, &mut a, &mut scratch);
                fresh.compute(&pos, &mom, &mut b, &mut RealScratch::default());
                builds.push(scratch.clusters.generation - scratch.clusters.refreshes != generation);
                let error = |x: &DipoleOutput, y: &DipoleOutput| {
                    let field = super::super::rel_rms(&x.field, &y.field);
                    field.max(super::super::rel_rms(&x.force, &y.force))
                };
                skinned.real_space_small(&pos, &mom, &mut c);
                let (vs_fresh, vs_all) = (error(&a, &b), error(&a, &c));
                if kernel == RealKernel::Exact {
                    assert!(
                        vs_fresh < 1e-12 && vs_all < 1e-12,
                        "step {step}: {vs_fresh} {vs_all}"
                    );
                } else {
                    // The f32 tiles' rounding depends on the clusters' centres and extents,
                    // which the refreshes move: the kernel's own bound.
                    assert!(vs_all < 1e-5, "step {step}: {vs_all}");
                }
            }
            let rebuilds = builds.iter().filter(|b| **b).count();
            assert!(builds[0] && (2..=5).contains(&rebuilds), "{builds:?}");
        }
    }

    /// The f32 tiles against the f64 kernel in SI units (lengths of µm, moments of 1e-12 A·m²,
    /// whose r⁻⁷ would overflow f32), on the same kinds of configuration: the rounding stays
    /// below 1e-5 of the rms field and force.
    #[test]
    fn mixed_precision_tiles_match_f64_in_si_units() {
        let unit = 2e-6;
        let (pos, mut mom, lengths) = uniform_and_chains(unit, 5);
        mom.iter_mut().for_each(|m| *m *= 3e-12);
        let rs = RealSpace {
            lengths,
            r_cut: 5.1 * unit,
            skin: 0.0,
            alpha: 0.6 / unit,
            prefactor: 1e-7,
            kernel: RealKernel::Mixed,
        };
        for (round, (err_b, err_f)) in cluster_vs_all_pairs(&rs, &pos, &mom)
            .into_iter()
            .enumerate()
        {
            eprintln!("mixed round {round}: field {err_b:.2e} force {err_f:.2e}");
            assert!(err_b < 1e-5 && err_f < 1e-5, "{round}: {err_b} {err_f}");
            assert!(err_f > 0.0, "the f32 path was not taken");
        }
    }

    /// Two particles 1e-7 apart (2e-8 cut-offs: r⁻⁷ overflows f32): the mixed path falls back
    /// to f64 and gives the f64 result.
    #[test]
    fn mixed_precision_falls_back_to_f64_when_f32_overflows() {
        let lengths = DVec3::new(23.0, 19.0, 17.0);
        let (mut pos, mom) = super::super::direct::tests::random_in(1500, lengths, 9);
        pos[1] = pos[0] + DVec3::new(1e-7, 0.0, 0.0);
        let solve = |kernel| {
            let rs = RealSpace {
                lengths,
                r_cut: 5.1,
                skin: 0.0,
                alpha: 0.6,
                prefactor: 1.0,
                kernel,
            };
            let mut out = DipoleOutput::default();
            out.reset(pos.len());
            rs.compute(&pos, &mom, &mut out, &mut RealScratch::default());
            out
        };
        let (mixed, exact) = (solve(RealKernel::Mixed), solve(RealKernel::Fast));
        assert!(mixed.force.iter().all(|f| f.is_finite()));
        let err = super::super::rel_rms(&mixed.force, &exact.force);
        assert!(err < 1e-12, "{err}");
    }
}
