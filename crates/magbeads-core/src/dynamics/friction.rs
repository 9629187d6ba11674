//! Optional Coulomb friction at bead–bead and bead–wall contacts (Cundall–Strack springs with
//! an active set of sliding contacts). Every contact carries an elastic tangential displacement
//! s (m). A sticking contact is a tangential spring, force −k_t·s on the bead (the reaction on
//! its partner), implicit in the step like the normal spring. A sliding contact has the force
//! −µF_n·t̂ along its sliding direction t̂ and no tangential stiffness. Which contacts slide is
//! found per step like the contacts that close (`closing.rs`): solve, then a sticking contact
//! whose spring would exceed µF_n/k_t starts to slide along the spring, and a sliding contact
//! that would move against its direction sticks, and solve again. Between steps s follows the
//! tangential relative displacement of the contact. k_t is the normal contact stiffness. Beads
//! have no rotational degree of freedom in this model, so a frictional contact cannot roll.

use super::near::Jacobian;
use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

/// Partner key of a bead's contact with wall `w` (0: x = +w/2, 1: x = −w/2, 2: z = +h/2,
/// 3: z = −h/2): `WALL_KEY + w`, above every bead id.
pub const WALL_KEY: u32 = u32::MAX - 3;

/// The tangential spring of one contact, kept between steps.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spring {
    /// Bead id and partner (a bead id above it, or `WALL_KEY + w` for wall w).
    pub key: (u32, u32),
    /// Elastic tangential displacement of the bead relative to its partner, m.
    pub s: DVec3,
}

/// A frictional contact of the current evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Index of the bead.
    pub i: usize,
    /// Index of the partner bead (`None` for a wall).
    pub j: Option<usize>,
    /// Where its tangential block sits: index into `Jacobian::pairs` (bead pairs) or the bead
    /// (walls, the diagonal block).
    pub block: usize,
    /// Spring key.
    pub key: (u32, u32),
    /// Unit normal pointing from the partner to the bead.
    pub n: DVec3,
    /// Tangential spring (m), projected on the tangent plane and at most µF_n/k_t long.
    pub s: DVec3,
    /// Normal contact force, N.
    pub normal_force: f64,
    /// Tangential spring stiffness k_t (the contact's normal stiffness), N/m.
    pub kt: f64,
    /// Sliding now (force −µF_n·ŝ, no stiffness), or sticking (force −k_t·s, stiffness).
    pub sliding: bool,
    /// Whether it was sliding when the forces and the Jacobian were evaluated.
    pub sliding_at_evaluation: bool,
    /// Its spring then, m.
    pub s_at_evaluation: DVec3,
}

impl Contact {
    /// A contact with its spring `s0` from the last step: projected, capped at µF_n/k_t, and
    /// sliding if the cap was reached.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        i: usize,
        j: Option<usize>,
        block: usize,
        key: (u32, u32),
        n: DVec3,
        s0: DVec3,
        normal_force: f64,
        kt: f64,
        mu: f64,
    ) -> Contact {
        let s = s0 - s0.dot(n) * n;
        let cap = mu * normal_force.max(0.0) / kt;
        let len = s.length();
        let sliding = len > cap;
        let s = if sliding { s * (cap / len) } else { s };
        Contact {
            i,
            j,
            block,
            key,
            n,
            s,
            normal_force,
            kt,
            sliding,
            sliding_at_evaluation: sliding,
            s_at_evaluation: s,
        }
    }

    /// Tangential force on the bead at the start of the step, N (−k_t·s: a sliding spring sits
    /// at the cap, so this is −µF_n·ŝ).
    pub fn force(&self) -> DVec3 {
        -self.kt * self.s
    }

    /// Relative displacement of the bead against its partner in a step `delta`, tangential part.
    fn tangential(&self, delta: &[DVec3]) -> DVec3 {
        let rel = delta[self.i] - self.j.map_or(DVec3::ZERO, |j| delta[j]);
        rel - rel.dot(self.n) * self.n
    }
}

/// The spring of `key` in the sorted list `springs`, zero if the contact is new.
pub fn spring_of(springs: &[Spring], key: (u32, u32)) -> DVec3 {
    springs
        .binary_search_by(|p| p.key.cmp(&key))
        .map(|k| springs[k].s)
        .unwrap_or(DVec3::ZERO)
}

/// Jacobian block ∂F/∂r of a sticking tangential spring: −k_t (I − n nᵀ), N/m.
pub fn tangential_block(kt: f64, n: DVec3) -> DMat3 {
    -kt * (DMat3::IDENTITY - DMat3::from_cols(n * n.x, n * n.y, n * n.z))
}

/// Adds (`sign` = 1) or removes (−1) the tangential block of contact `c` in `jac`.
fn add_block(jac: &mut Jacobian, c: &Contact, sign: f64) {
    let b = sign * tangential_block(c.kt, c.n);
    match c.j {
        Some(_) => jac.pairs[c.block].2 += b,
        None => jac.diagonal[c.block] += b,
    }
}

/// Brings `jac` (evaluated with each contact's `sliding_at_evaluation`) to the current sliding
/// state (`sign` = 1), or back (`sign` = −1). With `sign` = 1 it also adds to `rhs` (m) the
/// change of the contacts' forces since the evaluation times each particle's mobility
/// `c[i]` = dt/ζ_i (m/N).
pub fn apply(contacts: &[Contact], jac: &mut Jacobian, sign: f64, c: &[f64], rhs: &mut [DVec3]) {
    for ct in contacts
        .iter()
        .filter(|ct| ct.sliding != ct.sliding_at_evaluation || ct.s != ct.s_at_evaluation)
    {
        if ct.sliding != ct.sliding_at_evaluation {
            add_block(jac, ct, if ct.sliding { -sign } else { sign });
        }
        if sign > 0.0 {
            let ds = ct.s_at_evaluation - ct.s;
            rhs[ct.i] += c[ct.i] * ct.kt * ds;
            if let Some(j) = ct.j {
                rhs[j] -= c[j] * ct.kt * ds;
            }
        }
    }
}

/// Updates the sliding state after a trial step `delta`: a sticking contact whose spring would
/// pass µF_n/k_t slides along it; a sliding contact moving against its direction sticks, its
/// spring at the cap. Returns whether any contact changed.
pub fn update(contacts: &mut [Contact], delta: &[DVec3], mu: f64) -> bool {
    let mut changed = false;
    for c in contacts.iter_mut() {
        let t = c.tangential(delta);
        let cap = mu * c.normal_force.max(0.0) / c.kt;
        if !c.sliding {
            let trial = c.s + t;
            if trial.length() > cap * (1.0 + 1e-9) {
                c.sliding = true;
                c.s = trial.normalize_or_zero() * cap;
                changed = true;
            }
        } else if t.dot(c.s) < 0.0 {
            c.sliding = false;
            changed = true;
        }
    }
    changed
}

/// The springs after an accepted step `delta` (m): each contact's spring plus the tangential
/// relative displacement, sorted by key (the cap is applied at the next evaluation).
pub fn advance(contacts: &[Contact], delta: &[DVec3], springs: &mut Vec<Spring>) {
    springs.clear();
    springs.extend(contacts.iter().map(|c| Spring {
        key: c.key,
        s: c.s + c.tangential(delta),
    }));
    springs.sort_by_key(|p| p.key);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_contact_sticks_below_the_cap_and_slides_at_it() {
        let (kt, fnorm, mu) = (100.0, 1e-7, 0.5);
        // Below the cap µF_n/k_t = 5e-10 m: the spring force, tangential only.
        let c = Contact::new(
            0,
            None,
            0,
            (0, WALL_KEY),
            DVec3::Z,
            DVec3::new(3e-10, 0.0, 7e-10),
            fnorm,
            kt,
            mu,
        );
        assert!(!c.sliding);
        assert_eq!(c.s, DVec3::new(3e-10, 0.0, 0.0));
        assert!((c.force() - DVec3::new(-3e-8, 0.0, 0.0)).length() < 1e-20);
        // Above it: the force is µF_n against the spring, which is shortened to the cap.
        let c = Contact::new(
            0,
            None,
            0,
            (0, WALL_KEY),
            DVec3::Z,
            DVec3::new(0.0, -2e-9, 0.0),
            fnorm,
            kt,
            mu,
        );
        assert!(c.sliding);
        assert!((c.force().length() - mu * fnorm).abs() < 1e-20 && c.force().y > 0.0);
        // A sticking contact pushed past the cap starts to slide; one pushed back sticks.
        let mut cs = [Contact::new(
            0,
            None,
            0,
            (0, WALL_KEY),
            DVec3::Z,
            DVec3::new(4e-10, 0.0, 0.0),
            fnorm,
            kt,
            mu,
        )];
        assert!(!update(&mut cs, &[DVec3::new(0.5e-10, 0.0, 0.0)], mu));
        assert!(update(&mut cs, &[DVec3::new(2e-10, 0.0, 0.0)], mu));
        assert!(cs[0].sliding && (cs[0].s.x - 5e-10).abs() < 1e-22);
        assert!(update(&mut cs, &[DVec3::new(-1e-10, 0.0, 0.0)], mu));
        assert!(!cs[0].sliding);
    }

    #[test]
    fn the_block_is_the_derivative_of_the_spring_force_and_springs_advance() {
        let n = DVec3::new(1.0, 2.0, -0.5).normalize();
        let (kt, s0) = (80.0, DVec3::new(1e-10, -2e-10, 0.0));
        let force = |d: DVec3| Contact::new(0, None, 0, (0, 1), n, s0 + d, 1.0, kt, 1.0).force();
        let k = tangential_block(kt, n);
        for a in 0..3 {
            let mut e = DVec3::ZERO;
            e[a] = 1e-12;
            let fd = (force(e) - force(-e)) / 2e-12;
            assert!((fd - k.col(a)).length() < 1e-6 * kt, "{fd} vs {}", k.col(a));
        }
        let contacts = [
            Contact::new(
                1,
                Some(0),
                0,
                (5, 9),
                DVec3::Z,
                DVec3::new(1e-10, 0.0, 0.0),
                1.0,
                kt,
                1.0,
            ),
            Contact::new(
                0,
                None,
                0,
                (2, WALL_KEY + 3),
                DVec3::Z,
                DVec3::ZERO,
                1.0,
                kt,
                1.0,
            ),
        ];
        let delta = [DVec3::new(0.0, 1e-9, 1e-9), DVec3::new(2e-9, 1e-9, 5e-9)];
        let mut springs = Vec::new();
        advance(&contacts, &delta, &mut springs);
        assert_eq!(springs[0].key, (2, WALL_KEY + 3));
        assert_eq!(springs[0].s, DVec3::new(0.0, 1e-9, 0.0));
        assert!((springs[1].s - DVec3::new(2.1e-9, 0.0, 0.0)).length() < 1e-24);
        assert_eq!(spring_of(&springs, (5, 9)), springs[1].s);
        assert_eq!(spring_of(&springs, (5, 8)), DVec3::ZERO);
    }
}
