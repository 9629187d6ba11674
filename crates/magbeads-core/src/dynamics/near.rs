//! Near-field terms of a step: bead–bead and bead–wall contacts (linear repulsive springs) and
//! the sparse Jacobian ∂F/∂r of the stiff near-field forces (contacts and the dipolar forces of
//! close pairs at fixed moments), used by the implicit integrator.

use crate::dipole::dipole_force;
use glam::{DMat3, DVec3};

/// Channel walls: planes x = ±half_width and z = ±half_height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Walls {
    /// Half-width of the channel (x), m.
    pub half_width: f64,
    /// Half-height of the channel (z), m.
    pub half_height: f64,
}

/// The sparse Jacobian J = ∂F/∂r: one symmetric 3×3 block per pair (∂F_i/∂r_i of the pair
/// force, so that ∂F_i/∂r_j = −K and ∂F_j/∂r_j = K), one diagonal block per bead (walls), and
/// dense low-rank parts of global constraints.
#[derive(Clone, Debug, Default)]
pub struct Jacobian {
    /// (i, j, K) per pair, N/m.
    pub pairs: Vec<(u32, u32, DMat3)>,
    /// Per-bead diagonal blocks, N/m.
    pub diagonal: Vec<DMat3>,
    /// Low-rank parts −Σ_k w_k·u_k·u_kᵀ.
    pub low_rank: LowRank,
}

/// Dense low-rank parts of a Jacobian, −Σ_k w_k·u_k·u_kᵀ with w_k ≥ 0: the stiff direction of a
/// global constraint (a cell's area or volume), u_k its gradient over the particles it couples.
/// Stored flat, so that refilling it each evaluation allocates nothing once it has grown.
#[derive(Clone, Debug, Default)]
pub struct LowRank {
    /// Per term: the weight w_k (N/m per unit |u_k|²) and its range in `entries`.
    terms: Vec<(f64, std::ops::Range<usize>)>,
    /// (particle index, component of u_k) of every term, in term order.
    entries: Vec<(u32, DVec3)>,
}

impl LowRank {
    /// Forgets every term.
    pub fn clear(&mut self) {
        self.terms.clear();
        self.entries.clear();
    }

    /// Adds the term −w·u·uᵀ, u given as (particle index, component) pairs (each index once).
    pub fn push(&mut self, weight: f64, u: impl IntoIterator<Item = (u32, DVec3)>) {
        let start = self.entries.len();
        self.entries.extend(u);
        self.terms.push((weight, start..self.entries.len()));
    }

    /// The terms: weight and the components of u.
    pub fn terms(&self) -> impl Iterator<Item = (f64, &[(u32, DVec3)])> + '_ {
        self.terms
            .iter()
            .map(|(w, r)| (*w, &self.entries[r.clone()]))
    }
}

/// The outer product a·bᵀ.
pub fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

impl Jacobian {
    /// Clears to `n` beads and no pairs.
    pub fn reset(&mut self, n: usize) {
        self.pairs.clear();
        self.diagonal.clear();
        self.diagonal.resize(n, DMat3::ZERO);
        self.low_rank.clear();
    }

    /// y = J·w.
    pub fn apply(&self, w: &[DVec3], y: &mut [DVec3]) {
        for (i, (yi, d)) in y.iter_mut().zip(&self.diagonal).enumerate() {
            *yi = *d * w[i];
        }
        for &(i, j, k) in &self.pairs {
            let d = k * (w[i as usize] - w[j as usize]);
            y[i as usize] += d;
            y[j as usize] -= d;
        }
        for (weight, u) in self.low_rank.terms() {
            let s: f64 = u.iter().map(|(i, ui)| ui.dot(w[*i as usize])).sum();
            for (i, ui) in u {
                y[*i as usize] -= weight * s * *ui;
            }
        }
    }

    /// The 3×3 diagonal blocks ∂F_i/∂r_i of J, per bead (walls plus every pair of the bead), N/m.
    pub fn diagonal_blocks(&self, out: &mut Vec<DMat3>) {
        out.clear();
        out.extend_from_slice(&self.diagonal);
        for &(i, j, k) in &self.pairs {
            out[i as usize] += k;
            out[j as usize] += k;
        }
        for (weight, u) in self.low_rank.terms() {
            for (i, ui) in u {
                out[*i as usize] -= weight * outer(*ui, *ui);
            }
        }
    }
}

/// Contact spring force on bead i from bead j (r = r_i − r_j, contact distance `d0`), N.
pub fn contact_force(k: f64, r: DVec3, d0: f64) -> DVec3 {
    let d = r.length();
    if d >= d0 || d == 0.0 {
        return DVec3::ZERO;
    }
    k * (d0 - d) * r / d
}

/// Jacobian block ∂F_i/∂r_i of the normal contact spring (tangential geometric term left out), N/m.
pub fn contact_block(k: f64, r: DVec3) -> DMat3 {
    let n = r.normalize();
    -k * DMat3::from_cols(n * n.x, n * n.y, n * n.z)
}

/// Jacobian block ∂F_i/∂r_i of the dipolar pair force at fixed moments, by central differences
/// of the closed-form pair force, symmetrised, N/m.
pub fn dipole_block(prefactor: f64, r: DVec3, mi: DVec3, mj: DVec3) -> DMat3 {
    let h = 1e-5 * r.length();
    let mut cols = [DVec3::ZERO; 3];
    for (a, col) in cols.iter_mut().enumerate() {
        let mut e = DVec3::ZERO;
        e[a] = h;
        *col = (dipole_force(prefactor, r + e, mi, mj) - dipole_force(prefactor, r - e, mi, mj))
            / (2.0 * h);
    }
    let m = DMat3::from_cols(cols[0], cols[1], cols[2]);
    0.5 * (m + m.transpose())
}

/// The stable part of a symmetric pair block: K with its positive eigenvalues set to zero, N/m.
///
/// A pair block K enters J as [[K, −K], [−K, K]], which is negative semi-definite exactly when
/// K is. A positive eigenvalue of K is a locally unstable mode (two beads attracting each other
/// ever more strongly as they approach); treating it implicitly makes (I − dt/ζ·J) indefinite
/// once dt exceeds the mode's growth time, so the integrator keeps it explicit instead.
pub fn stable_part(k: DMat3) -> DMat3 {
    // −K positive semi-definite ⇔ all principal minors of −K ≥ 0 (checked via the leading
    // ones with a small margin; the eigen-decomposition below handles every other case).
    let m = -k;
    let minor2 = m.x_axis.x * m.y_axis.y - m.y_axis.x * m.x_axis.y;
    if m.x_axis.x > 0.0 && minor2 > 0.0 && m.determinant() > 0.0 {
        return k;
    }
    let a = nalgebra::Matrix3::from_fn(|r, c| k.col(c)[r]);
    let eig = nalgebra::SymmetricEigen::new(a);
    let mut out = DMat3::ZERO;
    for (l, v) in eig.eigenvalues.iter().zip(eig.eigenvectors.column_iter()) {
        if *l < 0.0 {
            let v = DVec3::new(v[0], v[1], v[2]);
            out += *l * DMat3::from_cols(v * v.x, v * v.y, v * v.z);
        }
    }
    out
}

impl Walls {
    /// Wall force on a bead of radius `a` at `r`, and its (diagonal) Jacobian block.
    pub fn force(&self, k: f64, a: f64, r: DVec3) -> (DVec3, DMat3) {
        let mut f = DVec3::ZERO;
        let mut jac = DMat3::ZERO;
        for (_, n, overlap) in self.contacts(a, r) {
            f += k * overlap * n;
            jac -= k * DMat3::from_cols(n * n.x, n * n.y, n * n.z);
        }
        (f, jac)
    }

    /// The walls a bead of radius `a` at `r` touches: wall index (0: x = +w/2, 1: x = −w/2,
    /// 2: z = +h/2, 3: z = −h/2), unit normal from the wall into the channel, overlap (m).
    pub fn contacts(&self, a: f64, r: DVec3) -> impl Iterator<Item = (u32, DVec3, f64)> {
        let (hw, hh) = (self.half_width, self.half_height);
        [
            (0, -DVec3::X, r.x + a - hw),
            (1, DVec3::X, -hw - (r.x - a)),
            (2, -DVec3::Z, r.z + a - hh),
            (3, DVec3::Z, -hh - (r.z - a)),
        ]
        .into_iter()
        .filter(|c| c.2 > 0.0)
    }

    /// Largest penetration of a bead of radius `a` at `r` into a wall, m (0 if none).
    pub fn overlap(&self, a: f64, r: DVec3) -> f64 {
        let ox = (r.x.abs() + a - self.half_width).max(0.0);
        let oz = (r.z.abs() + a - self.half_height).max(0.0);
        ox.max(oz)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∂F_i/∂r_i of the dipolar pair force F = 3k/r⁵·[(m_i·r)m_j + (m_j·r)m_i + (m_i·m_j)r
    /// − 5(m_i·r)(m_j·r)r/r²], differentiated by hand (not by differences of `dipole_force`).
    fn closed_form_dipole_block(k: f64, r: DVec3, mi: DVec3, mj: DVec3) -> DMat3 {
        let (a, b, c) = (mi.dot(r), mj.dot(r), mi.dot(mj));
        let d2 = r.length_squared();
        let (r5, r7, r9) = (d2.powf(-2.5), d2.powf(-3.5), d2.powf(-4.5));
        let mut cols = [DVec3::ZERO; 3];
        for (bi, col) in cols.iter_mut().enumerate() {
            let mut e = DVec3::ZERO;
            e[bi] = 1.0;
            let t1 = -5.0 * r7 * r[bi] * (a * mj + b * mi + c * r);
            let t2 = r5 * (mi[bi] * mj + mj[bi] * mi + c * e);
            let t3 = -5.0
                * (-7.0 * r9 * r[bi] * a * b * r
                    + r7 * (mi[bi] * b * r + a * mj[bi] * r + a * b * e));
            *col = 3.0 * k * (t1 + t2 + t3);
        }
        DMat3::from_cols(cols[0], cols[1], cols[2])
    }

    #[test]
    fn blocks_match_the_closed_form_pair_jacobian() {
        // Moments of beads (1e-12 A·m²), touching and at a few radii, general orientations.
        let cases = [
            (
                DVec3::new(0.1e-12, 0.0, 1.2e-12),
                DVec3::new(0.0, 0.2e-12, 1.1e-12),
                DVec3::new(0.4e-6, -0.3e-6, 2.1e-6),
            ),
            (
                DVec3::new(0.0, 0.0, 1.4e-12),
                DVec3::new(0.0, 0.0, 1.4e-12),
                DVec3::new(0.0, 0.0, 2e-6),
            ),
            (
                DVec3::new(0.7e-12, -0.5e-12, 0.2e-12),
                DVec3::new(-0.3e-12, 0.9e-12, 0.4e-12),
                DVec3::new(-3.1e-6, 1.2e-6, 0.8e-6),
            ),
        ];
        for (mi, mj, r) in cases {
            let k = dipole_block(1e-7, r, mi, mj);
            let exact = closed_form_dipole_block(1e-7, r, mi, mj);
            let exact = 0.5 * (exact + exact.transpose());
            let scale = exact.col(0).length() + exact.col(1).length() + exact.col(2).length();
            for a in 0..3 {
                assert!(
                    (k.col(a) - exact.col(a)).length() < 1e-6 * scale,
                    "column {a}: {} vs {}",
                    k.col(a),
                    exact.col(a)
                );
            }
        }
        let rc = DVec3::new(0.0, 0.0, 1.99e-6);
        let kc = contact_block(100.0, rc);
        let fd = (contact_force(100.0, rc + DVec3::new(0.0, 0.0, 1e-10), 2e-6)
            - contact_force(100.0, rc - DVec3::new(0.0, 0.0, 1e-10), 2e-6))
            / 2e-10;
        assert!((fd.z - kc.z_axis.z).abs() < 1e-6);
    }

    #[test]
    fn the_stable_part_keeps_only_negative_modes() {
        // Two beads along the field attract more strongly as they approach: the axial mode is
        // unstable (positive), the lateral ones are restoring (negative).
        let m = DVec3::new(0.0, 0.0, 1.2e-12);
        let k = dipole_block(1e-7, DVec3::new(0.0, 0.0, 2.5e-6), m, m);
        assert!(k.z_axis.z > 0.0 && k.x_axis.x < 0.0);
        let s = stable_part(k);
        assert!(s.z_axis.z.abs() < 1e-12 * k.z_axis.z);
        assert!((s.x_axis.x - k.x_axis.x).abs() < 1e-12 * k.x_axis.x.abs());
        // A contact spring dominates: the block is stable and comes back unchanged.
        let kc = k + contact_block(100.0, DVec3::new(0.0, 0.0, 2.5e-6));
        assert_eq!(stable_part(kc), kc);
        // A rotated unstable block: K − stable part is positive semi-definite, stable part NSD.
        let r = DMat3::from_rotation_y(0.7) * DMat3::from_rotation_x(0.3);
        let kr = r * k * r.transpose();
        let (sr, rest) = (stable_part(kr), kr - stable_part(kr));
        for v in [
            DVec3::X,
            DVec3::Y,
            DVec3::Z,
            DVec3::ONE,
            DVec3::new(1.0, -2.0, 0.5),
        ] {
            assert!(v.dot(sr * v) <= 1e-20 && v.dot(rest * v) >= -1e-20);
        }
    }

    #[test]
    fn walls_push_beads_back_inside() {
        let w = Walls {
            half_width: 25e-6,
            half_height: 10e-6,
        };
        let (f, j) = w.force(10.0, 1e-6, DVec3::new(24.5e-6, 0.0, -9.2e-6));
        assert!(f.x < 0.0 && f.z > 0.0 && f.y == 0.0);
        assert!(j.x_axis.x < 0.0 && j.z_axis.z < 0.0);
        assert!((w.overlap(1e-6, DVec3::new(24.5e-6, 0.0, 0.0)) - 0.5e-6).abs() < 1e-15);
        assert_eq!(w.force(10.0, 1e-6, DVec3::ZERO).0, DVec3::ZERO);
    }
}
