//! Classic Ewald sum for dipoles in a periodic box with tin-foil surroundings (the reference for
//! the periodic mode; O(N^{3/2}) at best, meant for small N).
//!
//! Splitting (physics.md §4.1), prefactor k: real space with B_1 = [erfc(αr) + 2αr/√π e^{−α²r²}]/r³,
//! B_2 = [3 erfc(αr) + 2αr/√π (3 + 2α²r²) e^{−α²r²}]/r⁵, B_3 = [5 B_2 + 8α⁵/√π e^{−α²r²}]/r²;
//! reciprocal U_k = (2π/V) Σ_{k≠0} e^{−k²/4α²}/k² |Σ_j (m_j·k) e^{ik·r_j}|²; self −2α³/(3√π) Σ m².

use super::DipoleOutput;
use glam::DVec3;
use num_complex::Complex64;
use rayon::prelude::*;
use std::f64::consts::PI;

/// Ewald sum with explicit parameters.
#[derive(Clone, Debug)]
pub struct Ewald {
    /// Prefactor µ0/4π (SI) or 1 (reduced).
    pub prefactor: f64,
    /// Box lengths, m.
    pub lengths: DVec3,
    /// Splitting parameter α, 1/m.
    pub alpha: f64,
    /// Real-space cut-off, m.
    pub r_cut: f64,
    /// Reciprocal cut-off |k| < k_cut, 1/m.
    pub k_cut: f64,
}

impl Ewald {
    /// Parameters for truncation errors of about e^{−`eps`} in both sums (eps = 30 → ~1e-13),
    /// with the real-space cut-off at half the shortest box side.
    pub fn with_exponent(prefactor: f64, lengths: DVec3, eps: f64) -> Ewald {
        let r_cut = 0.5 * lengths.min_element();
        let alpha = eps.sqrt() / r_cut;
        Ewald {
            prefactor,
            lengths,
            alpha,
            r_cut,
            k_cut: 2.0 * alpha * eps.sqrt(),
        }
    }

    /// Parameters for reports.
    pub fn parameters(&self) -> Vec<(String, f64)> {
        vec![
            ("alpha".into(), self.alpha),
            ("r_cut".into(), self.r_cut),
            ("k_cut".into(), self.k_cut),
        ]
    }

    /// Field, force, torque and energy in the periodic box.
    pub fn compute(&mut self, pos: &[DVec3], mom: &[DVec3], out: &mut DipoleOutput) {
        let n = pos.len();
        out.reset(n);
        let real = self.real_space(pos, mom);
        let (recip, u_k, self_coef) = self.reciprocal(pos, mom);
        let k = self.prefactor;
        let mut u = u_k - 0.5 * self_coef * mom.iter().map(|m| m.length_squared()).sum::<f64>();
        for i in 0..n {
            out.field[i] = k * (real[i].0 + recip[i].0);
            out.force[i] = k * (real[i].1 + recip[i].1);
            out.torque[i] = mom[i].cross(out.field[i]);
            u += real[i].2;
        }
        out.energy = k * u;
    }

    /// The screened real-space sum over every image within the cut-off: per particle the
    /// field, force and half its pair energy (without the prefactor).
    fn real_space(&self, pos: &[DVec3], mom: &[DVec3]) -> Vec<(DVec3, DVec3, f64)> {
        let n = pos.len();
        let (alpha, rc, l) = (self.alpha, self.r_cut, self.lengths);
        let shells = [
            (rc / l.x).ceil() as i64,
            (rc / l.y).ceil() as i64,
            (rc / l.z).ceil() as i64,
        ];
        (0..n)
            .into_par_iter()
            .map(|i| {
                let (mut b, mut f, mut u) = (DVec3::ZERO, DVec3::ZERO, 0.0);
                let mi = mom[i];
                for j in 0..n {
                    let mj = mom[j];
                    let d0 = pos[i] - pos[j];
                    let d0 = d0 - l * (d0 / l).round();
                    for sx in -shells[0]..=shells[0] {
                        for sy in -shells[1]..=shells[1] {
                            for sz in -shells[2]..=shells[2] {
                                let r = d0 + l * DVec3::new(sx as f64, sy as f64, sz as f64);
                                let d = r.length();
                                if d >= rc || d == 0.0 {
                                    continue;
                                }
                                let (b1, b2, b3) = super::special::screened(alpha, d, false);
                                let (mir, mjr) = (mi.dot(r), mj.dot(r));
                                b += -mj * b1 + r * (mjr * b2);
                                f += (mi.dot(mj) * r + mi * mjr + mj * mir) * b2
                                    - r * (mir * mjr * b3);
                                u += mi.dot(mj) * b1 - mir * mjr * b2;
                            }
                        }
                    }
                }
                (b, f, 0.5 * u)
            })
            .collect()
    }

    /// The wave vectors within the cut-off over half of k-space (k and −k contribute
    /// equally), each with its weight exp(−k²/4α²)/k².
    fn k_vectors(&self) -> Vec<(DVec3, f64)> {
        let (alpha, l) = (self.alpha, self.lengths);
        let two_pi = 2.0 * PI;
        let nmax = [
            (self.k_cut * l.x / two_pi).floor() as i64,
            (self.k_cut * l.y / two_pi).floor() as i64,
            (self.k_cut * l.z / two_pi).floor() as i64,
        ];
        let mut kvecs = Vec::new();
        for nx in 0..=nmax[0] {
            for ny in -nmax[1]..=nmax[1] {
                for nz in -nmax[2]..=nmax[2] {
                    let half = nx > 0 || ny > 0 || (ny == 0 && nz > 0);
                    if !half {
                        continue;
                    }
                    let k = two_pi * DVec3::new(nx as f64 / l.x, ny as f64 / l.y, nz as f64 / l.z);
                    let k2 = k.length_squared();
                    if k2 < self.k_cut * self.k_cut {
                        kvecs.push((k, (-k2 / (4.0 * alpha * alpha)).exp() / k2));
                    }
                }
            }
        }
        kvecs
    }

    /// The reciprocal-space sum: per particle the field (with the self term) and force, the
    /// reciprocal energy, and the self-term coefficient (without the prefactor).
    fn reciprocal(&self, pos: &[DVec3], mom: &[DVec3]) -> (Vec<(DVec3, DVec3)>, f64, f64) {
        let (n, alpha, l) = (pos.len(), self.alpha, self.lengths);
        let kvecs = self.k_vectors();
        let volume = l.x * l.y * l.z;
        let structure: Vec<Complex64> = kvecs
            .par_iter()
            .map(|(k, _)| {
                (0..n)
                    .map(|j| Complex64::from_polar(mom[j].dot(*k), k.dot(pos[j])))
                    .sum()
            })
            .collect();
        let u_k: f64 = kvecs
            .iter()
            .zip(&structure)
            .map(|((_, g), s)| 2.0 * g * s.norm_sqr())
            .sum::<f64>()
            * 2.0
            * PI
            / volume;
        let self_coef = 4.0 * alpha.powi(3) / (3.0 * PI.sqrt());
        let recip = (0..n)
            .into_par_iter()
            .map(|i| {
                let (mut b, mut f) = (DVec3::ZERO, DVec3::ZERO);
                for ((k, g), s) in kvecs.iter().zip(&structure) {
                    let phase = Complex64::from_polar(1.0, k.dot(pos[i])) * s.conj();
                    b -= *k * (2.0 * g * phase.re);
                    f += *k * (2.0 * g * mom[i].dot(*k) * phase.im);
                }
                (
                    b * (4.0 * PI / volume) + self_coef * mom[i],
                    f * (4.0 * PI / volume),
                )
            })
            .collect();
        (recip, u_k, self_coef)
    }
}
