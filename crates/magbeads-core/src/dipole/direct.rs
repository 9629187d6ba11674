//! Exact O(N²) dipolar sum, open boundaries: parallel over particles (rayon), cache-blocked over
//! sources, structure-of-arrays inner loop without branches so that it vectorises.

use super::DipoleOutput;
use glam::DVec3;
use rayon::prelude::*;

/// Targets per parallel task.
const TARGET_CHUNK: usize = 64;
/// Sources per cache block (6 arrays × 1024 × 8 B = 48 KiB).
const SOURCE_BLOCK: usize = 1024;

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
}

/// The exact direct sum (the reference solver), with prefactor k (µ0/4π in SI).
#[derive(Clone, Debug)]
pub struct DirectSum {
    /// Prefactor of every kernel: µ0/4π (SI) or 1 (reduced units).
    pub prefactor: f64,
    soa: Soa,
}

/// Width of the per-lane accumulators: f64 sums cannot be reordered by the compiler, so the
/// inner loop keeps `LANES` independent partial sums that map onto SIMD registers.
const LANES: usize = 8;

/// Accumulated field, force and pair energy at one target.
#[derive(Clone, Copy, Default)]
struct Acc {
    b: [f64; 3],
    f: [f64; 3],
    u: f64,
}

/// Sums the sources `s[lo..hi]` (hi − lo a multiple of `LANES`) onto the target at `p` with
/// moment `m` (field, force, energy).
#[inline(always)]
fn accumulate_all(s: &Soa, lo: usize, hi: usize, p: DVec3, m: DVec3, acc: &mut Acc) {
    let mut bx = [0.0; LANES];
    let mut by = [0.0; LANES];
    let mut bz = [0.0; LANES];
    let mut fx = [0.0; LANES];
    let mut fy = [0.0; LANES];
    let mut fz = [0.0; LANES];
    let mut u = [0.0; LANES];
    for c in (lo..hi).step_by(LANES) {
        let xs = &s.x[c..c + LANES];
        let ys = &s.y[c..c + LANES];
        let zs = &s.z[c..c + LANES];
        let mxs = &s.mx[c..c + LANES];
        let mys = &s.my[c..c + LANES];
        let mzs = &s.mz[c..c + LANES];
        for l in 0..LANES {
            let (dx, dy, dz) = (p.x - xs[l], p.y - ys[l], p.z - zs[l]);
            let (mxj, myj, mzj) = (mxs[l], mys[l], mzs[l]);
            let r2 = dx * dx + dy * dy + dz * dz;
            let inv_r2 = if r2 > 0.0 { 1.0 / r2 } else { 0.0 };
            let inv_r = inv_r2.sqrt();
            let inv_r3 = inv_r * inv_r2;
            let inv_r5 = inv_r3 * inv_r2;
            let mjr = mxj * dx + myj * dy + mzj * dz;
            let mir = m.x * dx + m.y * dy + m.z * dz;
            let mimj = m.x * mxj + m.y * myj + m.z * mzj;
            let t = 3.0 * mjr * inv_r5;
            bx[l] += t * dx - mxj * inv_r3;
            by[l] += t * dy - myj * inv_r3;
            bz[l] += t * dz - mzj * inv_r3;
            let a = 3.0 * inv_r5;
            let cc = mimj - 5.0 * mir * mjr * inv_r2;
            fx[l] += a * (mjr * m.x + mir * mxj + cc * dx);
            fy[l] += a * (mjr * m.y + mir * myj + cc * dy);
            fz[l] += a * (mjr * m.z + mir * mzj + cc * dz);
            u[l] += mimj * inv_r3 - mir * t;
        }
    }
    acc.b[0] += bx.iter().sum::<f64>();
    acc.b[1] += by.iter().sum::<f64>();
    acc.b[2] += bz.iter().sum::<f64>();
    acc.f[0] += fx.iter().sum::<f64>();
    acc.f[1] += fy.iter().sum::<f64>();
    acc.f[2] += fz.iter().sum::<f64>();
    acc.u += u.iter().sum::<f64>();
}

/// Sums only the field of the sources `s[lo..hi]` (a multiple of `LANES`) at `p`.
#[inline(always)]
fn accumulate_field(s: &Soa, lo: usize, hi: usize, p: DVec3, b: &mut [f64; 3]) {
    let mut bx = [0.0; LANES];
    let mut by = [0.0; LANES];
    let mut bz = [0.0; LANES];
    for c in (lo..hi).step_by(LANES) {
        let xs = &s.x[c..c + LANES];
        let ys = &s.y[c..c + LANES];
        let zs = &s.z[c..c + LANES];
        let mxs = &s.mx[c..c + LANES];
        let mys = &s.my[c..c + LANES];
        let mzs = &s.mz[c..c + LANES];
        for l in 0..LANES {
            let (dx, dy, dz) = (p.x - xs[l], p.y - ys[l], p.z - zs[l]);
            let r2 = dx * dx + dy * dy + dz * dz;
            let inv_r2 = if r2 > 0.0 { 1.0 / r2 } else { 0.0 };
            let inv_r = inv_r2.sqrt();
            let inv_r3 = inv_r * inv_r2;
            let t = 3.0 * (mxs[l] * dx + mys[l] * dy + mzs[l] * dz) * inv_r3 * inv_r2;
            bx[l] += t * dx - mxs[l] * inv_r3;
            by[l] += t * dy - mys[l] * inv_r3;
            bz[l] += t * dz - mzs[l] * inv_r3;
        }
    }
    b[0] += bx.iter().sum::<f64>();
    b[1] += by.iter().sum::<f64>();
    b[2] += bz.iter().sum::<f64>();
}

impl DirectSum {
    /// A direct sum with prefactor `prefactor`.
    pub fn new(prefactor: f64) -> DirectSum {
        DirectSum {
            prefactor,
            soa: Soa::default(),
        }
    }

    /// Field, force, torque and energy of all pairs.
    pub fn compute(&mut self, pos: &[DVec3], mom: &[DVec3], out: &mut DipoleOutput) {
        let n = pos.len();
        self.soa.load(pos, mom);
        out.reset(n);
        let (s, k) = (&self.soa, self.prefactor);
        let ns = self.soa.len();
        let energy: f64 = out
            .field
            .par_chunks_mut(TARGET_CHUNK)
            .zip(out.force.par_chunks_mut(TARGET_CHUNK))
            .zip(out.torque.par_chunks_mut(TARGET_CHUNK))
            .enumerate()
            .map(|(c, ((fb, ff), ft))| {
                let i0 = c * TARGET_CHUNK;
                let mut acc = [Acc::default(); TARGET_CHUNK];
                for lo in (0..ns).step_by(SOURCE_BLOCK) {
                    let hi = (lo + SOURCE_BLOCK).min(ns);
                    for (t, a) in acc.iter_mut().enumerate().take(fb.len()) {
                        accumulate_all(s, lo, hi, pos[i0 + t], mom[i0 + t], a);
                    }
                }
                let mut u = 0.0;
                for t in 0..fb.len() {
                    let a = &acc[t];
                    fb[t] = k * DVec3::from_array(a.b);
                    ff[t] = k * DVec3::from_array(a.f);
                    ft[t] = mom[i0 + t].cross(fb[t]);
                    u += a.u;
                }
                u
            })
            .sum();
        out.energy = 0.5 * k * energy;
    }

    /// Only the field of the other dipoles at each particle, T.
    pub fn field(&mut self, pos: &[DVec3], mom: &[DVec3], field: &mut Vec<DVec3>) {
        let n = pos.len();
        self.soa.load(pos, mom);
        field.clear();
        field.resize(n, DVec3::ZERO);
        let (s, k, ns) = (&self.soa, self.prefactor, self.soa.len());
        field
            .par_chunks_mut(TARGET_CHUNK)
            .enumerate()
            .for_each(|(c, fb)| {
                let i0 = c * TARGET_CHUNK;
                let mut acc = [[0.0; 3]; TARGET_CHUNK];
                for lo in (0..ns).step_by(SOURCE_BLOCK) {
                    let hi = (lo + SOURCE_BLOCK).min(ns);
                    for (t, a) in acc.iter_mut().enumerate().take(fb.len()) {
                        accumulate_field(s, lo, hi, pos[i0 + t], a);
                    }
                }
                for t in 0..fb.len() {
                    fb[t] = k * DVec3::from_array(acc[t]);
                }
            });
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
        let mut s = seed;
        let mut r = || uniform(&mut s);
        let pos = (0..n).map(|_| DVec3::new(r(), r(), r()) * 10.0).collect();
        let mom = (0..n)
            .map(|_| DVec3::new(r() - 0.5, r() - 0.5, r() - 0.5))
            .collect();
        (pos, mom)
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
