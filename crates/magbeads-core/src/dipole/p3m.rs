//! Dipolar P3M for a periodic box (Cerdà et al. 2008 style, ik-differentiation, tin-foil
//! boundary): the Ewald splitting of [`super::Ewald`] with the reciprocal sum done on a mesh.
//!
//! Pipeline per evaluation: assign the three moment components to the mesh with cardinal
//! B-splines of order p → real-to-complex FFTs → multiply by the influence function and −k(k·M̂)
//! (field) and −i k_b k_a (k·M̂) (field gradient) → 9 inverse FFTs → interpolate field and
//! gradient back with the same splines → add the erfc-screened real-space pairs (cell list)
//! and the self-field 4α³/(3√π)·m_i. Force = (m·∇)B, torque = m × B, energy = −½ Σ m·B.
//!
//! Influence function: G(k) Ũ²(k) / [Σ_m Ũ²(k + 2πm/h)]² with G = 4π e^{−k²/4α²}/k² and
//! Ũ = Π sinc(k_d h_d/2)^p: the Ewald kernel deconvolved for assignment and interpolation with
//! the alias sums of the denominator (the principal term of the optimal influence function).

#![allow(clippy::needless_range_loop)] // mesh loops index several arrays by the same (i, j, k)

use super::DipoleOutput;
use glam::DVec3;
use num_complex::Complex64;
use rayon::prelude::*;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};
use std::f64::consts::PI;
use std::sync::Arc;

/// Mesh, assignment order, splitting and cut-off of a P3M evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct P3mParams {
    /// Mesh points per direction.
    pub mesh: [usize; 3],
    /// Assignment order p (1–7).
    pub order: usize,
    /// Splitting parameter α, 1/length.
    pub alpha: f64,
    /// Real-space cut-off, length.
    pub r_cut: f64,
}

/// FFT plans for the three axes.
struct Plans {
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    fy: Arc<dyn Fft<f64>>,
    iy: Arc<dyn Fft<f64>>,
    fx: Arc<dyn Fft<f64>>,
    ix: Arc<dyn Fft<f64>>,
}

/// A planned periodic dipolar P3M solver.
pub struct P3m {
    /// Prefactor µ0/4π (SI) or 1 (reduced).
    pub prefactor: f64,
    /// Box lengths.
    pub lengths: DVec3,
    /// Parameters.
    pub params: P3mParams,
    influence: Vec<f64>,
    kx: Vec<f64>,
    ky: Vec<f64>,
    kz: Vec<f64>,
    plans: Plans,
    real: Vec<Vec<f64>>,
    spec: Vec<Vec<Complex64>>,
    scalar: Vec<Complex64>,
}

impl std::fmt::Debug for P3m {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("P3m")
            .field("params", &self.params)
            .field("lengths", &self.lengths)
            .finish()
    }
}

impl Clone for P3m {
    fn clone(&self) -> Self {
        P3m::new(self.prefactor, self.lengths, self.params)
    }
}

/// Cardinal B-spline weights of order `p` (1–7) for the mesh coordinate `u`: writes the p
/// weights of the nodes first, first + 1, … into `w` and returns `first`. The weight of node n
/// is M_p(u − n + p/2), M_p the cardinal B-spline on [0, p], computed by the Cox–de Boor
/// recursion v_q[j] = [(f + j) v_{q−1}[j] + (q − f − j) v_{q−1}[j − 1]]/(q − 1), v_q[j] = M_q(f + j).
#[inline]
fn weights(u: f64, p: usize, w: &mut [f64; 8]) -> i64 {
    let x = u - 0.5 * p as f64;
    let fl = x.floor();
    let f = x - fl;
    let mut v = [0.0; 8];
    v[0] = 1.0;
    for q in 2..=p {
        for j in (0..q).rev() {
            let a = if j + 1 < q {
                (f + j as f64) * v[j]
            } else {
                0.0
            };
            let b = if j >= 1 {
                (q as f64 - f - j as f64) * v[j - 1]
            } else {
                0.0
            };
            v[j] = (a + b) / (q - 1) as f64;
        }
    }
    for k in 0..p {
        w[k] = v[p - 1 - k];
    }
    fl as i64 + 1
}

/// sinc(x) = sin(x)/x.
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-12 {
        1.0
    } else {
        x.sin() / x
    }
}

/// Wave numbers of a mesh axis of `m` points over `l`, in FFT order; `half` gives 0..m/2.
fn wave_numbers(m: usize, l: f64, half: bool) -> Vec<f64> {
    let count = if half { m / 2 + 1 } else { m };
    (0..count)
        .map(|i| {
            let n = if i <= m / 2 {
                i as f64
            } else {
                i as f64 - m as f64
            };
            2.0 * PI * n / l
        })
        .collect()
}

/// Ũ(k)² and the alias sum Σ_m Ũ²(k + 2πm/h) along one axis for every mode of `k`.
fn axis_factors(k: &[f64], h: f64, p: usize) -> (Vec<f64>, Vec<f64>) {
    let mut u2 = Vec::with_capacity(k.len());
    let mut alias = Vec::with_capacity(k.len());
    for &kk in k {
        let u = sinc(0.5 * kk * h).powi(p as i32);
        u2.push(u * u);
        let mut s = 0.0;
        for m in -12i32..=12 {
            let km = kk + 2.0 * PI * m as f64 / h;
            s += sinc(0.5 * km * h).powi(2 * p as i32);
        }
        alias.push(s);
    }
    (u2, alias)
}

/// Real-space kernels B_1, B_2, B_3 of the erfc-screened dipole interaction at distance r.
#[inline]
pub(crate) fn screened(alpha: f64, r: f64) -> (f64, f64, f64) {
    let (r2, ar) = (r * r, alpha * r);
    let e = (-ar * ar).exp();
    let c = 2.0 / PI.sqrt();
    let erfc = libm::erfc(ar);
    let b1 = (erfc + c * ar * e) / (r2 * r);
    let b2 = (3.0 * erfc + c * ar * (3.0 + 2.0 * ar * ar) * e) / (r2 * r2 * r);
    let b3 = (5.0 * b2 + 4.0 * c * alpha.powi(5) * e) / r2;
    (b1, b2, b3)
}

impl P3m {
    /// Plans a solver for box `lengths` with `params`.
    pub fn new(prefactor: f64, lengths: DVec3, params: P3mParams) -> P3m {
        let [mx, my, mz] = params.mesh;
        let kx = wave_numbers(mx, lengths.x, false);
        let ky = wave_numbers(my, lengths.y, false);
        let kz = wave_numbers(mz, lengths.z, true);
        let h = [
            lengths.x / mx as f64,
            lengths.y / my as f64,
            lengths.z / mz as f64,
        ];
        let p = params.order;
        let (ux, ax) = axis_factors(&kx, h[0], p);
        let (uy, ay) = axis_factors(&ky, h[1], p);
        let (uz, az) = axis_factors(&kz, h[2], p);
        let mzh = mz / 2 + 1;
        let volume = lengths.x * lengths.y * lengths.z;
        let a2 = params.alpha * params.alpha;
        let mut influence = vec![0.0; mx * my * mzh];
        for i in 0..mx {
            for j in 0..my {
                for l in 0..mzh {
                    let k2 = kx[i] * kx[i] + ky[j] * ky[j] + kz[l] * kz[l];
                    if k2 == 0.0 {
                        continue;
                    }
                    let g = 4.0 * PI * (-k2 / (4.0 * a2)).exp() / k2;
                    let num = ux[i] * uy[j] * uz[l];
                    let den = ax[i] * ay[j] * az[l];
                    influence[(i * my + j) * mzh + l] = prefactor / volume * g * num / (den * den);
                }
            }
        }
        let mut rp = RealFftPlanner::<f64>::new();
        let mut cp = FftPlanner::<f64>::new();
        let plans = Plans {
            r2c: rp.plan_fft_forward(mz),
            c2r: rp.plan_fft_inverse(mz),
            fy: cp.plan_fft_forward(my),
            iy: cp.plan_fft_inverse(my),
            fx: cp.plan_fft_forward(mx),
            ix: cp.plan_fft_inverse(mx),
        };
        // Nyquist modes carry no derivative.
        let zero_nyquist = |k: &mut Vec<f64>, m: usize| {
            if m % 2 == 0 && m / 2 < k.len() {
                k[m / 2] = 0.0;
            }
        };
        let (mut kx, mut ky, mut kz) = (kx, ky, kz);
        zero_nyquist(&mut kx, mx);
        zero_nyquist(&mut ky, my);
        zero_nyquist(&mut kz, mz);
        P3m {
            prefactor,
            lengths,
            params,
            influence,
            kx,
            ky,
            kz,
            plans,
            real: vec![vec![0.0; mx * my * mz]; 9],
            spec: vec![vec![Complex64::new(0.0, 0.0); mx * my * mzh]; 9],
            scalar: Vec::new(),
        }
    }

    /// Tunes a solver for a target rms force error `accuracy` relative to the rms force of the
    /// configuration (`pos`, `mom`): the rms force is first estimated from the real-space sum
    /// of a coarse evaluation, then the cheapest candidate of [`super::tune::candidates`] that meets
    /// `accuracy`·F_rms by the a priori estimate is planned. Returns the solver and its
    /// estimated relative rms force error.
    pub fn tuned(
        prefactor: f64,
        lengths: DVec3,
        pos: &[DVec3],
        mom: &[DVec3],
        accuracy: f64,
    ) -> (P3m, f64) {
        let n = pos.len();
        let m2: f64 = mom.iter().map(|m| m.length_squared()).sum();
        // Rms force from a coarse P3M at 1e-2 of the crude magnitude scale.
        let volume = lengths.x * lengths.y * lengths.z;
        let crude = m2 / n as f64 * (n as f64 / volume).powf(4.0 / 3.0);
        let coarse = super::tune::candidates(1e-2 * crude, m2, n, lengths);
        let f_rms = match coarse.first() {
            Some(t) => {
                let mut out = DipoleOutput::default();
                P3m::new(1.0, lengths, t.params).compute(pos, mom, &mut out);
                (out.force.iter().map(|f| f.length_squared()).sum::<f64>() / n as f64).sqrt()
            }
            None => crude,
        };
        let target = accuracy * f_rms;
        let best = super::tune::candidates(target, m2, n, lengths);
        let t = best.first().copied().unwrap_or(super::tune::Tuned {
            params: P3mParams {
                mesh: [64, 64, 64],
                order: 7,
                alpha: 3.5 / (0.5 * lengths.min_element()),
                r_cut: 0.5 * lengths.min_element(),
            },
            estimated_error: f64::NAN,
            cost: 0.0,
        });
        (
            P3m::new(prefactor, lengths, t.params),
            t.estimated_error / f_rms,
        )
    }

    /// [`P3m::tuned`], then checked: the forces are compared with a reference P3M tuned 30×
    /// tighter; while the measured error exceeds `accuracy`, the target is tightened by the
    /// excess (× 1.3) and the solver re-tuned (at most 4 rounds). Inhomogeneous (chained)
    /// systems are where the a priori estimate is too optimistic. Returns the solver, its a
    /// priori estimate and the error measured against the reference (both relative).
    pub fn tuned_checked(
        prefactor: f64,
        lengths: DVec3,
        pos: &[DVec3],
        mom: &[DVec3],
        accuracy: f64,
    ) -> (P3m, f64, f64) {
        let mut reference_out = DipoleOutput::default();
        let (mut reference, _) = P3m::tuned(1.0, lengths, pos, mom, accuracy / 30.0);
        reference.compute(pos, mom, &mut reference_out);
        let mut target = accuracy;
        let mut out = DipoleOutput::default();
        let mut last = None;
        for _ in 0..4 {
            let (mut solver, estimate) = P3m::tuned(1.0, lengths, pos, mom, target);
            solver.compute(pos, mom, &mut out);
            let num: f64 = out
                .force
                .iter()
                .zip(&reference_out.force)
                .map(|(a, b)| (*a - *b).length_squared())
                .sum();
            let den: f64 = reference_out.force.iter().map(|b| b.length_squared()).sum();
            let measured = (num / den).sqrt();
            let done = measured <= accuracy;
            last = Some((solver.params, estimate, measured));
            if done {
                break;
            }
            target *= accuracy / measured / 1.3;
        }
        let (params, estimate, measured) = last.expect("at least one round");
        (P3m::new(prefactor, lengths, params), estimate, measured)
    }

    /// Parameters for reports.
    pub fn parameters(&self) -> Vec<(String, f64)> {
        let p = &self.params;
        vec![
            ("mesh_x".into(), p.mesh[0] as f64),
            ("mesh_y".into(), p.mesh[1] as f64),
            ("mesh_z".into(), p.mesh[2] as f64),
            ("order".into(), p.order as f64),
            ("alpha".into(), p.alpha),
            ("r_cut".into(), p.r_cut),
        ]
    }

    /// Forward 3-D FFT of `real` into `spec` (r2c along z, then y, then x).
    fn forward(plans: &Plans, mesh: [usize; 3], real: &mut [f64], spec: &mut [Complex64]) {
        let [mx, my, mz] = mesh;
        let mzh = mz / 2 + 1;
        real.par_chunks_mut(mz)
            .zip(spec.par_chunks_mut(mzh))
            .for_each(|(r, s)| {
                plans.r2c.process(r, s).expect("sizes match the plan");
            });
        Self::complex_passes(plans, mesh, spec, true);
    }

    /// The y and x passes (forward) or x and y passes (inverse) of the complex part.
    fn complex_passes(plans: &Plans, mesh: [usize; 3], spec: &mut [Complex64], forward: bool) {
        let [mx, my, mz] = mesh;
        let mzh = mz / 2 + 1;
        let (fy, fx) = if forward {
            (&plans.fy, &plans.fx)
        } else {
            (&plans.iy, &plans.ix)
        };
        let ypass = |spec: &mut [Complex64]| {
            spec.par_chunks_mut(my * mzh).for_each(|plane| {
                let mut line = vec![Complex64::new(0.0, 0.0); my];
                for l in 0..mzh {
                    for j in 0..my {
                        line[j] = plane[j * mzh + l];
                    }
                    fy.process(&mut line);
                    for j in 0..my {
                        plane[j * mzh + l] = line[j];
                    }
                }
            });
        };
        let xpass = |spec: &mut [Complex64]| {
            let stride = my * mzh;
            let cols: Vec<usize> = (0..stride).collect();
            let ptr = SharedSlice(spec.as_mut_ptr(), spec.len());
            cols.par_chunks(64.max(stride / 64)).for_each(|chunk| {
                let mut line = vec![Complex64::new(0.0, 0.0); mx];
                for &c in chunk {
                    for i in 0..mx {
                        line[i] = unsafe { ptr.get(i * stride + c) };
                    }
                    fx.process(&mut line);
                    for i in 0..mx {
                        unsafe { ptr.set(i * stride + c, line[i]) };
                    }
                }
            });
        };
        if forward {
            ypass(spec);
            xpass(spec);
        } else {
            xpass(spec);
            ypass(spec);
        }
    }

    /// Inverse 3-D FFT of `spec` into `real` (unnormalised).
    fn inverse(plans: &Plans, mesh: [usize; 3], spec: &mut [Complex64], real: &mut [f64]) {
        let mz = mesh[2];
        let mzh = mz / 2 + 1;
        Self::complex_passes(plans, mesh, spec, false);
        real.par_chunks_mut(mz)
            .zip(spec.par_chunks_mut(mzh))
            .for_each(|(r, s)| {
                // The c2r transform needs real DC and Nyquist inputs; they are real up to rounding.
                s[0].im = 0.0;
                if mz % 2 == 0 {
                    s[mzh - 1].im = 0.0;
                }
                plans.c2r.process(s, r).expect("sizes match the plan");
            });
    }

    /// Field, force, torque and energy in the periodic box.
    pub fn compute(&mut self, pos: &[DVec3], mom: &[DVec3], out: &mut DipoleOutput) {
        let n = pos.len();
        out.reset(n);
        let mesh = self.params.mesh;
        let [mx, my, mz] = mesh;
        let mzh = mz / 2 + 1;
        let p = self.params.order;
        let l = self.lengths;
        let inv_h = DVec3::new(mx as f64 / l.x, my as f64 / l.y, mz as f64 / l.z);
        // Assignment (serial: scattered writes).
        for r in self.real.iter_mut().take(3) {
            r.iter_mut().for_each(|v| *v = 0.0);
        }
        let (mut wx, mut wy, mut wz) = ([0.0; 8], [0.0; 8], [0.0; 8]);
        let wrap = |i: i64, m: usize| i.rem_euclid(m as i64) as usize;
        for (r, m) in pos.iter().zip(mom) {
            let u = *r * inv_h;
            let (bx, by, bz) = (
                weights(u.x, p, &mut wx),
                weights(u.y, p, &mut wy),
                weights(u.z, p, &mut wz),
            );
            for a in 0..p {
                let ia = wrap(bx + a as i64, mx);
                for b in 0..p {
                    let jb = wrap(by + b as i64, my);
                    let wab = wx[a] * wy[b];
                    let row = (ia * my + jb) * mz;
                    for c in 0..p {
                        let kc = wrap(bz + c as i64, mz);
                        let w = wab * wz[c];
                        self.real[0][row + kc] += w * m.x;
                        self.real[1][row + kc] += w * m.y;
                        self.real[2][row + kc] += w * m.z;
                    }
                }
            }
        }
        for a in 0..3 {
            let (real, spec) = (&mut self.real[a], &mut self.spec[a]);
            Self::forward(&self.plans, mesh, real, spec);
        }
        // k-space products: s = G (k·M̂); field −k_a s (channels 0–2, replacing M̂);
        // gradient −i k_a k_b s (channels 3–8: xx, xy, xz, yy, yz, zz).
        let (kx, ky, kz, g) = (&self.kx, &self.ky, &self.kz, &self.influence);
        self.scalar.resize(mx * my * mzh, Complex64::new(0.0, 0.0));
        for i in 0..mx {
            for j in 0..my {
                for q in 0..mzh {
                    let idx = (i * my + j) * mzh + q;
                    let kdm = self.spec[0][idx] * kx[i]
                        + self.spec[1][idx] * ky[j]
                        + self.spec[2][idx] * kz[q];
                    self.scalar[idx] = kdm * g[idx];
                }
            }
        }
        const PAIRS: [(usize, usize); 6] = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];
        for (ch, spec) in self.spec.iter_mut().enumerate() {
            for i in 0..mx {
                for j in 0..my {
                    for q in 0..mzh {
                        let idx = (i * my + j) * mzh + q;
                        let k = [kx[i], ky[j], kz[q]];
                        let sc = self.scalar[idx];
                        spec[idx] = if ch < 3 {
                            -sc * k[ch]
                        } else {
                            let (a, b) = PAIRS[ch - 3];
                            Complex64::new(0.0, -1.0) * sc * (k[a] * k[b])
                        };
                    }
                }
            }
        }
        for (real, spec) in self.real.iter_mut().zip(self.spec.iter_mut()) {
            Self::inverse(&self.plans, mesh, spec, real);
        }
        // Back-interpolation of 9 channels; the inverse FFT's 1/N is inside the influence function.
        let real = &self.real;
        let alpha = self.params.alpha;
        let self_coef = 4.0 * alpha.powi(3) / (3.0 * PI.sqrt()) * self.prefactor;
        out.field
            .par_iter_mut()
            .zip(out.force.par_iter_mut())
            .enumerate()
            .for_each(|(i, (b, f))| {
                let (mut wx, mut wy, mut wz) = ([0.0; 8], [0.0; 8], [0.0; 8]);
                let u = pos[i] * inv_h;
                let (bx, by, bz) = (
                    weights(u.x, p, &mut wx),
                    weights(u.y, p, &mut wy),
                    weights(u.z, p, &mut wz),
                );
                let mut acc = [0.0; 9];
                for a in 0..p {
                    let ia = wrap(bx + a as i64, mx);
                    for bb in 0..p {
                        let jb = wrap(by + bb as i64, my);
                        let wab = wx[a] * wy[bb];
                        let row = (ia * my + jb) * mz;
                        for c in 0..p {
                            let idx = row + wrap(bz + c as i64, mz);
                            let w = wab * wz[c];
                            for (ch, acc_ch) in acc.iter_mut().enumerate() {
                                *acc_ch += w * real[ch][idx];
                            }
                        }
                    }
                }
                let m = mom[i];
                *b = DVec3::new(acc[0], acc[1], acc[2]) + self_coef * m;
                let (gxx, gxy, gxz, gyy, gyz, gzz) =
                    (acc[3], acc[4], acc[5], acc[6], acc[7], acc[8]);
                *f = DVec3::new(
                    gxx * m.x + gxy * m.y + gxz * m.z,
                    gxy * m.x + gyy * m.y + gyz * m.z,
                    gxz * m.x + gyz * m.y + gzz * m.z,
                );
            });
        self.real_space(pos, mom, out);
        let mut energy = 0.0;
        for i in 0..n {
            out.torque[i] = mom[i].cross(out.field[i]);
            energy -= 0.5 * mom[i].dot(out.field[i]);
        }
        out.energy = energy;
    }

    /// Adds the erfc-screened pair terms within the cut-off (minimum image, periodic cell list).
    fn real_space(&self, pos: &[DVec3], mom: &[DVec3], out: &mut DipoleOutput) {
        let (l, rc, alpha, k) = (
            self.lengths,
            self.params.r_cut,
            self.params.alpha,
            self.prefactor,
        );
        let cells = [
            (l.x / rc).floor().max(1.0) as usize,
            (l.y / rc).floor().max(1.0) as usize,
            (l.z / rc).floor().max(1.0) as usize,
        ];
        let ncell = cells[0] * cells[1] * cells[2];
        let cell_of = |r: DVec3| -> [usize; 3] {
            let q = (r / l).fract_gl();
            [
                ((q.x * cells[0] as f64) as usize).min(cells[0] - 1),
                ((q.y * cells[1] as f64) as usize).min(cells[1] - 1),
                ((q.z * cells[2] as f64) as usize).min(cells[2] - 1),
            ]
        };
        let mut start = vec![0usize; ncell + 1];
        let ids: Vec<usize> = pos
            .iter()
            .map(|r| {
                let c = cell_of(*r);
                (c[0] * cells[1] + c[1]) * cells[2] + c[2]
            })
            .collect();
        for &c in &ids {
            start[c + 1] += 1;
        }
        for c in 0..ncell {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; pos.len()];
        for (i, &c) in ids.iter().enumerate() {
            order[fill[c]] = i as u32;
            fill[c] += 1;
        }
        // Neighbour cell offsets, without duplicates when a direction has fewer than 3 cells.
        let offsets = |nc: usize| -> Vec<i64> {
            if nc >= 3 {
                vec![-1, 0, 1]
            } else {
                (0..nc as i64).collect()
            }
        };
        let (ox, oy, oz) = (offsets(cells[0]), offsets(cells[1]), offsets(cells[2]));
        let rc2 = rc * rc;
        out.field
            .par_iter_mut()
            .zip(out.force.par_iter_mut())
            .enumerate()
            .for_each(|(i, (bi, fi))| {
                let c = cell_of(pos[i]);
                let (mi, ri) = (mom[i], pos[i]);
                let (mut b, mut f) = (DVec3::ZERO, DVec3::ZERO);
                for &dx in &ox {
                    for &dy in &oy {
                        for &dz in &oz {
                            let cx = if cells[0] >= 3 {
                                (c[0] as i64 + dx).rem_euclid(cells[0] as i64) as usize
                            } else {
                                dx as usize
                            };
                            let cy = if cells[1] >= 3 {
                                (c[1] as i64 + dy).rem_euclid(cells[1] as i64) as usize
                            } else {
                                dy as usize
                            };
                            let cz = if cells[2] >= 3 {
                                (c[2] as i64 + dz).rem_euclid(cells[2] as i64) as usize
                            } else {
                                dz as usize
                            };
                            let id = (cx * cells[1] + cy) * cells[2] + cz;
                            for &j in &order[start[id]..start[id + 1]] {
                                let j = j as usize;
                                if j == i {
                                    continue;
                                }
                                let mut r = ri - pos[j];
                                r -= l * (r / l).round();
                                let d2 = r.length_squared();
                                if d2 >= rc2 {
                                    continue;
                                }
                                let (b1, b2, b3) = screened(alpha, d2.sqrt());
                                let mj = mom[j];
                                let (mir, mjr) = (mi.dot(r), mj.dot(r));
                                b += -mj * b1 + r * (mjr * b2);
                                f += (mi.dot(mj) * r + mi * mjr + mj * mir) * b2
                                    - r * (mir * mjr * b3);
                            }
                        }
                    }
                }
                *bi += k * b;
                *fi += k * f;
            });
    }
}

/// A raw slice shared between rayon tasks that touch disjoint elements.
#[derive(Clone, Copy)]
struct SharedSlice(*mut Complex64, usize);
unsafe impl Send for SharedSlice {}
unsafe impl Sync for SharedSlice {}
impl SharedSlice {
    /// # Safety
    /// `i` is in bounds and no other task touches element `i` concurrently.
    unsafe fn get(&self, i: usize) -> Complex64 {
        debug_assert!(i < self.1);
        *self.0.add(i)
    }
    /// # Safety
    /// As for `get`.
    unsafe fn set(&self, i: usize, v: Complex64) {
        debug_assert!(i < self.1);
        *self.0.add(i) = v;
    }
}

#[cfg(test)]
mod tests {
    use super::super::testdata::*;
    use super::super::{DipoleOutput, Ewald};
    use super::*;

    #[test]
    fn spline_weights_sum_to_one_and_are_centred() {
        for p in 1..=7 {
            for &u in &[3.0, 3.25, 3.5, 3.99, 4.5001] {
                let mut w = [0.0; 8];
                let first = weights(u, p, &mut w);
                let s: f64 = w[..p].iter().sum();
                assert!((s - 1.0).abs() < 1e-12, "p {p} u {u}: sum {s}");
                let mean: f64 = (0..p).map(|k| w[k] * (first + k as i64) as f64).sum();
                assert!(
                    (mean - u).abs() < 1e-12 || p == 1,
                    "p {p} u {u}: centre {mean}"
                );
            }
        }
    }

    /// Chains of touching dipoles along z at random positions in the box (inhomogeneous).
    fn chains(lengths: DVec3, count: usize, len: usize, seed: u64) -> (Vec<DVec3>, Vec<DVec3>) {
        let mut s = seed;
        let mut r = || super::super::direct::tests::uniform(&mut s);
        let (mut pos, mut mom) = (Vec::new(), Vec::new());
        for _ in 0..count {
            let base = DVec3::new(
                r() * lengths.x,
                r() * lengths.y,
                r() * (lengths.z - len as f64),
            );
            for k in 0..len {
                pos.push(base + DVec3::new(0.0, 0.0, k as f64 + 0.5));
                mom.push(DVec3::new(0.05 * (r() - 0.5), 0.05 * (r() - 0.5), 1.0));
            }
        }
        (pos, mom)
    }

    #[test]
    fn tuned_error_meets_three_targets_on_random_and_chained_systems() {
        let (rpos, rmom) = config("slab80.csv");
        let rl = box_lengths("slab80.csv");
        let cl = DVec3::new(14.0, 14.0, 12.0);
        let (cpos, cmom) = chains(cl, 30, 6, 99);
        for (name, pos, mom, l) in [("random", &rpos, &rmom, rl), ("chains", &cpos, &cmom, cl)] {
            let mut reference = DipoleOutput::default();
            Ewald::with_exponent(1.0, l, 30.0).compute(pos, mom, &mut reference);
            for acc in [1e-3, 1e-4, 1e-5] {
                // The a priori estimate of the plain tuning is within a factor 3 of the truth.
                let (mut p3m, estimate) = P3m::tuned(1.0, l, pos, mom, acc);
                let mut out = DipoleOutput::default();
                p3m.compute(pos, mom, &mut out);
                let measured = rel_rms(&out.force, &reference.force);
                println!("{name}: target {acc:e} estimate {estimate:.3e} measured {measured:.3e} params {:?}", p3m.params);
                assert!(
                    measured / estimate < 3.0 && estimate / measured < 3.0,
                    "{name}: estimate {estimate:e} vs measured {measured:e}"
                );
                // The checked tuning meets the target against the exact Ewald sum.
                let (mut checked, _, self_measured) = P3m::tuned_checked(1.0, l, pos, mom, acc);
                checked.compute(pos, mom, &mut out);
                let measured = rel_rms(&out.force, &reference.force);
                println!("{name}: checked: measured {measured:.3e} (self-check {self_measured:.3e}) params {:?}", checked.params);
                assert!(
                    measured < acc,
                    "{name}: target {acc:e}, measured {measured:e}"
                );
            }
        }
    }

    #[test]
    fn matches_ewald_on_the_reference_configurations() {
        for (name, mesh) in [("random60", [32, 32, 32]), ("slab80", [64, 64, 24])] {
            let csv = format!("{name}.csv");
            let (pos, mom) = config(&csv);
            let l = box_lengths(&csv);
            let mut reference = DipoleOutput::default();
            Ewald::with_exponent(1.0, l, 30.0).compute(&pos, &mom, &mut reference);
            let rc = 0.49 * l.min_element();
            let alpha = 3.6 / rc;
            let mut p3m = P3m::new(
                1.0,
                l,
                P3mParams {
                    mesh,
                    order: 6,
                    alpha,
                    r_cut: rc,
                },
            );
            let mut out = DipoleOutput::default();
            p3m.compute(&pos, &mom, &mut out);
            let (ef, et, eb) = (
                rel_rms(&out.force, &reference.force),
                rel_rms(&out.torque, &reference.torque),
                rel_rms(&out.field, &reference.field),
            );
            assert!(
                ef < 1e-4 && et < 1e-4 && eb < 1e-4,
                "{name}: force {ef:e} torque {et:e} field {eb:e}"
            );
            assert!((out.energy - reference.energy).abs() < 1e-4 * reference.energy.abs().max(1.0));
        }
    }
}
