//! Exact O(N²) dipolar sum, open boundaries. Every unordered pair is computed once (Newton's
//! third law): the particles are cut into blocks, the upper triangle of block pairs is shared
//! among a fixed number of parallel tasks (rayon), each task adds the partner's share into its
//! own accumulator arrays, and the arrays are summed at the end in task order: the result does
//! not depend on the number of threads. The inner loop runs over `LANES` sources at a
//! time without branches, so that it vectorises.

use super::DipoleOutput;
use glam::DVec3;
use rayon::prelude::*;

/// Most particles per block; a block's 12 arrays (positions, moments, partner accumulators)
/// then take 24 KiB and stay in L1 while a target block sweeps over it.
const BLOCK: usize = 256;
/// Fewest particles per block (smaller systems get smaller blocks, so that every thread has
/// several block rows to work on).
const MIN_BLOCK: usize = 32;
/// Parallel tasks, a fixed number whatever the thread count: each task's rows, and the order in
/// which the tasks' partial sums are added, then depend only on the particles, so the result is
/// bit for bit the same on any number of threads (and there are tasks enough to balance the
/// load of up to 16 threads).
const TASKS: usize = 32;

/// Width of the per-lane accumulators: f64 sums cannot be reordered by the compiler, so the
/// inner loop keeps `LANES` independent partial sums that map onto SIMD registers.
const LANES: usize = 8;

/// Positions and moments as separate coordinate arrays.
#[derive(Clone, Debug, Default)]
struct Soa {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    mx: Vec<f64>,
    my: Vec<f64>,
    mz: Vec<f64>,
}

impl Soa {
    fn load(&mut self, pos: &[DVec3], mom: &[DVec3]) {
        for v in [
            &mut self.x,
            &mut self.y,
            &mut self.z,
            &mut self.mx,
            &mut self.my,
            &mut self.mz,
        ] {
            v.clear();
        }
        for (p, m) in pos.iter().zip(mom) {
            self.x.push(p.x);
            self.y.push(p.y);
            self.z.push(p.z);
            self.mx.push(m.x);
            self.my.push(m.y);
            self.mz.push(m.z);
        }
        // Pad to a multiple of LANES with far-away, moment-free sources: r² overflows to
        // infinity, so every term they contribute is exactly zero.
        while self.x.len() % LANES != 0 {
            for v in [&mut self.x, &mut self.y, &mut self.z] {
                v.push(1e200);
            }
            for v in [&mut self.mx, &mut self.my, &mut self.mz] {
                v.push(0.0);
            }
        }
    }

    /// Number of (padded) sources.
    fn len(&self) -> usize {
        self.x.len()
    }

    /// Position and moment of particle `i`.
    fn get(&self, i: usize) -> (DVec3, DVec3) {
        (
            DVec3::new(self.x[i], self.y[i], self.z[i]),
            DVec3::new(self.mx[i], self.my[i], self.mz[i]),
        )
    }
}

/// Per-task accumulators of field (and force) for every particle, summed after the sweep.
#[derive(Clone, Debug, Default)]
struct Partial {
    b: [Vec<f64>; 3],
    f: [Vec<f64>; 3],
    u: f64,
}

impl Partial {
    fn reset(&mut self, n: usize, with_force: bool) {
        for v in self
            .b
            .iter_mut()
            .chain(self.f.iter_mut().take(if with_force { 3 } else { 0 }))
        {
            v.clear();
            v.resize(n, 0.0);
        }
        self.u = 0.0;
    }
}

/// The exact direct sum (the reference solver), with prefactor k (µ0/4π in SI).
#[derive(Clone, Debug)]
pub struct DirectSum {
    /// Prefactor of every kernel: µ0/4π (SI) or 1 (reduced units).
    pub prefactor: f64,
    soa: Soa,
    partials: Vec<Partial>,
}

/// Sums of one target over a source range, one partial sum per lane.
#[derive(Clone, Copy, Default)]
struct Lanes {
    b: [[f64; LANES]; 3],
    f: [[f64; LANES]; 3],
    u: [f64; LANES],
}

impl Lanes {
    fn total(v: &[f64; LANES]) -> f64 {
        v.iter().sum()
    }
}

/// The pairs (target at `p` with moment `m`) × (sources `s[lo..hi]`, a multiple of `LANES`):
/// the field on the target, and with `FORCE` also the force and the energy. With `SYM` the
/// sources' share (their field from the target, and minus the force) goes into
/// `part[lo..hi]`; without it a source at the target's own position contributes nothing (the
/// diagonal block). One kernel for both: `FORCE` is a constant, so the field-only version
/// carries none of the force's arithmetic.
#[inline(always)]
fn pairs<const SYM: bool, const FORCE: bool>(
    s: &Soa,
    lo: usize,
    hi: usize,
    (p, m): (DVec3, DVec3),
    acc: &mut Lanes,
    part: &mut Partial,
) {
    let (mut bx, mut by, mut bz) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
    let (mut fx_, mut fy_, mut fz_) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
    let mut u = [0.0; LANES];
    for c in (lo..hi).step_by(LANES) {
        let r = c..c + LANES;
        let (xs, ys, zs) = (&s.x[r.clone()], &s.y[r.clone()], &s.z[r.clone()]);
        let (mxs, mys, mzs) = (&s.mx[r.clone()], &s.my[r.clone()], &s.mz[r.clone()]);
        // The partners' shares go to locals first: stores into `part` inside the lane loop
        // could alias the source arrays as far as the compiler knows, and would block SIMD.
        let mut jb = [[0.0; LANES]; 3];
        let mut jf = [[0.0; LANES]; 3];
        for l in 0..LANES {
            let (dx, dy, dz) = (p.x - xs[l], p.y - ys[l], p.z - zs[l]);
            let (mxj, myj, mzj) = (mxs[l], mys[l], mzs[l]);
            let r2 = dx * dx + dy * dy + dz * dz;
            let inv_r2 = if SYM || r2 > 0.0 { 1.0 / r2 } else { 0.0 };
            let inv_r = inv_r2.sqrt();
            let inv_r3 = inv_r * inv_r2;
            let a = 3.0 * inv_r3 * inv_r2;
            let mjr = mxj * dx + myj * dy + mzj * dz;
            let mir = m.x * dx + m.y * dy + m.z * dz;
            let t = a * mjr;
            bx[l] += t * dx - mxj * inv_r3;
            by[l] += t * dy - myj * inv_r3;
            bz[l] += t * dz - mzj * inv_r3;
            let ti = a * mir;
            jb[0][l] = ti * dx - m.x * inv_r3;
            jb[1][l] = ti * dy - m.y * inv_r3;
            jb[2][l] = ti * dz - m.z * inv_r3;
            if FORCE {
                let mimj = m.x * mxj + m.y * myj + m.z * mzj;
                let cc = mimj - 5.0 * mir * mjr * inv_r2;
                let fx = a * (mjr * m.x + mir * mxj + cc * dx);
                let fy = a * (mjr * m.y + mir * myj + cc * dy);
                let fz = a * (mjr * m.z + mir * mzj + cc * dz);
                fx_[l] += fx;
                fy_[l] += fy;
                fz_[l] += fz;
                u[l] += mimj * inv_r3 - mir * t;
                jf[0][l] = -fx;
                jf[1][l] = -fy;
                jf[2][l] = -fz;
            }
        }
        if SYM {
            add_lanes(&mut part.b, &jb, c);
            if FORCE {
                add_lanes(&mut part.f, &jf, c);
            }
        }
    }
    for l in 0..LANES {
        acc.b[0][l] += bx[l];
        acc.b[1][l] += by[l];
        acc.b[2][l] += bz[l];
        if FORCE {
            acc.f[0][l] += fx_[l];
            acc.f[1][l] += fy_[l];
            acc.f[2][l] += fz_[l];
            acc.u[l] += u[l];
        }
    }
}

/// Adds the lanes `src` of the three components into `dst[..][c..c + LANES]`.
#[inline(always)]
fn add_lanes(dst: &mut [Vec<f64>; 3], src: &[[f64; LANES]; 3], c: usize) {
    for (d, v) in dst.iter_mut().zip(src) {
        for (d, v) in d[c..c + LANES].iter_mut().zip(v) {
            *d += v;
        }
    }
}

/// The rows of blocks `[first, last)` of size `bs`: each target block against itself (ordered
/// pairs) and against every later block (each pair once), into `part`.
fn sweep_rows(s: &Soa, bs: usize, rows: (usize, usize), with_force: bool, part: &mut Partial) {
    let ns = s.len();
    let block = |b: usize| (b * bs, ((b + 1) * bs).min(ns));
    let nb = ns.div_ceil(bs);
    let mut energy = 0.0;
    for bi in rows.0..rows.1 {
        let (ilo, ihi) = block(bi);
        for i in ilo..ihi {
            let target = s.get(i);
            let mut acc = Lanes::default();
            if with_force {
                pairs::<false, true>(s, ilo, ihi, target, &mut acc, part);
                let mut own = Lanes::default();
                for bj in bi + 1..nb {
                    let (jlo, jhi) = block(bj);
                    pairs::<true, true>(s, jlo, jhi, target, &mut own, part);
                }
                // Ordered pairs of the diagonal block count half, each unordered pair once.
                energy += 0.5 * Lanes::total(&acc.u) + Lanes::total(&own.u);
                for a in 0..3 {
                    part.f[a][i] += Lanes::total(&acc.f[a]) + Lanes::total(&own.f[a]);
                    part.b[a][i] += Lanes::total(&acc.b[a]) + Lanes::total(&own.b[a]);
                }
            } else {
                pairs::<false, false>(s, ilo, ihi, target, &mut acc, part);
                for bj in bi + 1..nb {
                    let (jlo, jhi) = block(bj);
                    pairs::<true, false>(s, jlo, jhi, target, &mut acc, part);
                }
                for a in 0..3 {
                    part.b[a][i] += Lanes::total(&acc.b[a]);
                }
            }
        }
    }
    part.u = energy;
}

/// Splits the `nb` block rows into at most `tasks` ranges of about equal pair counts (row b
/// holds nb − b block pairs).
fn balanced_rows(nb: usize, tasks: usize) -> Vec<(usize, usize)> {
    let total = nb * (nb + 1) / 2;
    let mut ranges = Vec::with_capacity(tasks);
    let (mut first, mut done) = (0, 0);
    for b in 0..nb {
        done += nb - b;
        if done * tasks >= total * (ranges.len() + 1) || b + 1 == nb {
            ranges.push((first, b + 1));
            first = b + 1;
        }
    }
    ranges
}

impl DirectSum {
    /// A direct sum with prefactor `prefactor`.
    pub fn new(prefactor: f64) -> DirectSum {
        DirectSum {
            prefactor,
            soa: Soa::default(),
            partials: Vec::new(),
        }
    }

    /// Sweeps all pairs into the per-task partials; returns how many partials were used.
    fn sweep(&mut self, pos: &[DVec3], mom: &[DVec3], with_force: bool) -> usize {
        self.soa.load(pos, mom);
        let ns = self.soa.len();
        let tasks = TASKS;
        let bs = (ns / (2 * tasks))
            .next_multiple_of(LANES)
            .clamp(MIN_BLOCK, BLOCK);
        let rows = balanced_rows(ns.div_ceil(bs), tasks);
        if self.partials.len() < rows.len() {
            self.partials.resize(rows.len(), Partial::default());
        }
        let s = &self.soa;
        self.partials[..rows.len()]
            .par_iter_mut()
            .zip(&rows)
            .for_each(|(part, &r)| {
                part.reset(ns, with_force);
                sweep_rows(s, bs, r, with_force, part);
            });
        rows.len()
    }

    /// Σ over the used partials of component `a` of `pick` at particle `i`.
    fn total(parts: &[Partial], i: usize, pick: impl Fn(&Partial) -> &[Vec<f64>; 3]) -> DVec3 {
        let mut v = DVec3::ZERO;
        for p in parts {
            let c = pick(p);
            v += DVec3::new(c[0][i], c[1][i], c[2][i]);
        }
        v
    }

    /// Field, force, torque and energy of all pairs.
    pub fn compute(&mut self, pos: &[DVec3], mom: &[DVec3], out: &mut DipoleOutput) {
        let used = self.sweep(pos, mom, true);
        let (parts, k) = (&self.partials[..used], self.prefactor);
        out.reset(pos.len());
        out.field
            .par_iter_mut()
            .zip(&mut out.force)
            .zip(&mut out.torque)
            .enumerate()
            .for_each(|(i, ((b, f), t))| {
                *b = k * Self::total(parts, i, |p| &p.b);
                *f = k * Self::total(parts, i, |p| &p.f);
                *t = mom[i].cross(*b);
            });
        out.energy = k * parts.iter().map(|p| p.u).sum::<f64>();
    }

    /// Only the field of the other dipoles at each particle, T.
    pub fn field(&mut self, pos: &[DVec3], mom: &[DVec3], field: &mut Vec<DVec3>) {
        let used = self.sweep(pos, mom, false);
        let (parts, k) = (&self.partials[..used], self.prefactor);
        field.clear();
        field.resize(pos.len(), DVec3::ZERO);
        field
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, b)| *b = k * Self::total(parts, i, |p| &p.b));
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::super::{dipole_energy, dipole_field, dipole_force};
    use super::*;

    /// Seeded pseudo-random numbers in [0, 1) (SplitMix64), enough for test configurations.
    pub(crate) fn uniform(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *seed;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn random_config(n: usize, seed: u64) -> (Vec<DVec3>, Vec<DVec3>) {
        random_in(n, DVec3::splat(10.0), seed)
    }

    /// `n` seeded uniform positions in the box [0, lengths) and moments in [−½, ½)³.
    pub(crate) fn random_in(n: usize, lengths: DVec3, seed: u64) -> (Vec<DVec3>, Vec<DVec3>) {
        let mut s = seed;
        let mut r = || uniform(&mut s);
        let pos = (0..n)
            .map(|_| DVec3::new(r(), r(), r()) * lengths)
            .collect();
        let mom = (0..n)
            .map(|_| DVec3::new(r() - 0.5, r() - 0.5, r() - 0.5))
            .collect();
        (pos, mom)
    }

    #[test]
    fn the_result_is_bitwise_the_same_on_one_two_and_five_threads() {
        let (pos, mom) = random_config(2000, 11);
        let results: Vec<DipoleOutput> = [1, 2, 5]
            .iter()
            .map(|&threads| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let mut out = DipoleOutput::default();
                    DirectSum::new(1.0).compute(&pos, &mom, &mut out);
                    out
                })
            })
            .collect();
        for r in &results[1..] {
            assert_eq!(r.force, results[0].force);
            assert_eq!(r.field, results[0].field);
            assert_eq!(r.energy.to_bits(), results[0].energy.to_bits());
        }
    }

    #[test]
    fn matches_the_pair_kernels_and_conserves_momentum() {
        let (pos, mom) = random_config(1500, 3);
        let mut out = DipoleOutput::default();
        let mut d = DirectSum::new(1.0);
        d.compute(&pos, &mom, &mut out);
        let (mut f, mut u) = (DVec3::ZERO, 0.0);
        for i in [0usize, 777, 1499] {
            let (mut b, mut fi) = (DVec3::ZERO, DVec3::ZERO);
            for j in 0..pos.len() {
                if j != i {
                    b += dipole_field(1.0, pos[i] - pos[j], mom[j]);
                    fi += dipole_force(1.0, pos[i] - pos[j], mom[i], mom[j]);
                }
            }
            assert!((b - out.field[i]).length() < 1e-10 * b.length());
            assert!((fi - out.force[i]).length() < 1e-10 * fi.length());
            assert!((out.torque[i] - mom[i].cross(b)).length() < 1e-10 * b.length());
        }
        for i in 0..pos.len() {
            f += out.force[i];
            for j in 0..i {
                u += dipole_energy(1.0, pos[i] - pos[j], mom[i], mom[j]);
            }
        }
        let scale = out.force.iter().map(|v| v.length()).sum::<f64>();
        assert!(f.length() < 1e-12 * scale, "Newton's third law: {f}");
        assert!((u - out.energy).abs() < 1e-10 * u.abs());
        let mut field = Vec::new();
        d.field(&pos, &mom, &mut field);
        assert!(field
            .iter()
            .zip(&out.field)
            .all(|(a, b)| (*a - *b).length() <= 1e-14 * b.length()));
    }

    #[test]
    fn every_pair_is_counted_once_for_any_size() {
        for n in [2usize, 3, 9, 257, 700] {
            let (pos, mom) = random_config(n, n as u64);
            let mut out = DipoleOutput::default();
            let mut d = DirectSum::new(1.0);
            d.compute(&pos, &mom, &mut out);
            let mut field = Vec::new();
            d.field(&pos, &mom, &mut field);
            let mut u = 0.0;
            for i in 0..n {
                let (mut b, mut f) = (DVec3::ZERO, DVec3::ZERO);
                for j in (0..n).filter(|&j| j != i) {
                    b += dipole_field(1.0, pos[i] - pos[j], mom[j]);
                    f += dipole_force(1.0, pos[i] - pos[j], mom[i], mom[j]);
                    if j < i {
                        u += dipole_energy(1.0, pos[i] - pos[j], mom[i], mom[j]);
                    }
                }
                assert!((b - out.field[i]).length() < 1e-10 * b.length(), "{n} {i}");
                assert!((b - field[i]).length() < 1e-10 * b.length(), "{n} {i}");
                assert!((f - out.force[i]).length() < 1e-10 * f.length(), "{n} {i}");
            }
            assert!((u - out.energy).abs() < 1e-10 * u.abs(), "{n}");
        }
    }

    #[test]
    fn balanced_rows_cover_every_block_row_once() {
        for (nb, tasks) in [(1, 8), (7, 8), (40, 8), (40, 3), (391, 8)] {
            let r = balanced_rows(nb, tasks);
            assert!(r.len() <= tasks && r[0].0 == 0 && r.last().unwrap().1 == nb);
            assert!(r.windows(2).all(|w| w[0].1 == w[1].0 && w[0].0 < w[0].1));
        }
    }

    #[test]
    fn total_force_and_torque_balance_angular_momentum() {
        // Σ (r_i × F_i + τ_i) = 0 for a closed system of dipoles.
        let (pos, mom) = random_config(300, 11);
        let mut out = DipoleOutput::default();
        DirectSum::new(1.0).compute(&pos, &mom, &mut out);
        let l: DVec3 = (0..pos.len())
            .map(|i| pos[i].cross(out.force[i]) + out.torque[i])
            .sum();
        let scale: f64 = (0..pos.len()).map(|i| out.torque[i].length()).sum();
        assert!(l.length() < 1e-11 * scale, "{l}");
    }
}
