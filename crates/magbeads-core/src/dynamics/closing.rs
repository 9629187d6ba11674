//! Contacts that close during a step (an active set). A pair that is apart at the start of a
//! step but would overlap at its end gets its contact spring in the implicit system, linearised
//! at the start and extended beyond the touching distance: the step is then backward Euler with
//! the spring active at the end, so a collision ends at the spring's force balance instead of
//! overshooting into an overlap. The set is found by iterating solve → predict → solve until it
//! no longer changes.

use super::near::{Jacobian, Walls};
use super::species::{pair_stiffness, Columns};
use glam::{DMat3, DVec3};

/// A contact open at the start of a step and predicted closed at its end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Closing {
    /// Beads i and j.
    Pair(u32, u32),
    /// Bead i and the wall normal to `axis` (0 = x, 2 = z) on the side `sign` (±1).
    Wall(u32, usize, f64),
}

/// The closing contacts of a step and what they changed in the Jacobian.
#[derive(Clone, Debug, Default)]
pub struct ClosingSet {
    /// Current set.
    pub set: Vec<Closing>,
    /// Next prediction (scratch).
    next: Vec<Closing>,
    /// Pair blocks of the Jacobian before the set was added.
    base_pairs: usize,
    /// Diagonal blocks changed by walls, with their values before.
    saved_diagonal: Vec<(u32, DMat3)>,
}

/// Penetration of a bead of radius `a` at `r` into the wall (`axis`, `sign`), m (negative: apart).
fn wall_penetration(walls: &Walls, a: f64, r: DVec3, axis: usize, sign: f64) -> f64 {
    let half = if axis == 0 {
        walls.half_width
    } else {
        walls.half_height
    };
    sign * r[axis] + a - half
}

impl ClosingSet {
    /// Forgets the set (call at the start of a step, before the first solve).
    pub fn start(&mut self, jac: &Jacobian) {
        self.set.clear();
        self.base_pairs = jac.pairs.len();
        self.saved_diagonal.clear();
    }

    /// Predicts the contacts open at `pos` and closed at `pos + delta` (pairs from `pairs`,
    /// contact at the sum of the `radius` of both, m) and returns whether that differs from the
    /// current set; if so the prediction becomes the current set.
    pub fn update(
        &mut self,
        pos: &[DVec3],
        delta: &[DVec3],
        pairs: &[(u32, u32)],
        walls: &Walls,
        radius: &[f64],
    ) -> bool {
        self.next.clear();
        for &(i, j) in pairs {
            let (iu, ju) = (i as usize, j as usize);
            let contact = radius[iu] + radius[ju];
            let contact2 = contact * contact;
            let r = pos[iu] - pos[ju];
            if r.length_squared() >= contact2
                && (r + delta[iu] - delta[ju]).length_squared() < contact2
            {
                self.next.push(Closing::Pair(i, j));
            }
        }
        for (i, (p, d)) in pos.iter().zip(delta).enumerate() {
            let a = radius[i];
            for axis in [0, 2] {
                for sign in [1.0, -1.0] {
                    if wall_penetration(walls, a, *p, axis, sign) <= 0.0
                        && wall_penetration(walls, a, *p + *d, axis, sign) > 0.0
                    {
                        self.next.push(Closing::Wall(i as u32, axis, sign));
                    }
                }
            }
        }
        if self.next == self.set {
            return false;
        }
        std::mem::swap(&mut self.set, &mut self.next);
        true
    }

    /// Puts the springs of the current set into `jac` (replacing an earlier set) and adds
    /// each particle's mobility `c[i]` = dt/ζ_i (m/N) times their extended forces at `pos` to
    /// `rhs`; radii and contact stiffnesses from `columns`.
    pub fn apply(
        &mut self,
        pos: &[DVec3],
        columns: &Columns,
        walls: &Walls,
        c: &[f64],
        jac: &mut Jacobian,
        rhs: &mut [DVec3],
    ) {
        self.restore(jac);
        let (radius, stiffness) = (&columns.radius, &columns.stiffness);
        for &contact in &self.set {
            match contact {
                Closing::Pair(i, j) => {
                    let (iu, ju) = (i as usize, j as usize);
                    let k = pair_stiffness(stiffness[iu], stiffness[ju]);
                    let r = pos[iu] - pos[ju];
                    let d = r.length();
                    let f = k * (radius[iu] + radius[ju] - d) * r / d;
                    rhs[iu] += c[iu] * f;
                    rhs[ju] -= c[ju] * f;
                    jac.pairs.push((i, j, super::near::contact_block(k, r)));
                }
                Closing::Wall(i, axis, sign) => {
                    let iu = i as usize;
                    let k = stiffness[iu];
                    let over = wall_penetration(walls, radius[iu], pos[iu], axis, sign);
                    rhs[iu][axis] -= c[iu] * sign * k * over;
                    self.saved_diagonal.push((i, jac.diagonal[iu]));
                    let mut e = DVec3::ZERO;
                    e[axis] = k;
                    jac.diagonal[iu] -= DMat3::from_diagonal(e);
                }
            }
        }
    }

    /// The bead pairs of the current set.
    pub fn closing_pairs(&self) -> std::collections::HashSet<(u32, u32)> {
        self.set
            .iter()
            .filter_map(|c| match c {
                Closing::Pair(i, j) => Some((*i, *j)),
                Closing::Wall(..) => None,
            })
            .collect()
    }

    /// Takes the springs of the set out of `jac` again.
    pub fn restore(&mut self, jac: &mut Jacobian) {
        jac.pairs.truncate(self.base_pairs);
        for &(i, d) in self.saved_diagonal.iter().rev() {
            jac.diagonal[i as usize] = d;
        }
        self.saved_diagonal.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::implicit::{solve_blocks, CgWorkspace};

    /// Solve → predict → solve until the closing set stops changing (at most 4 solves), as a
    /// step does; `free` are the displacements without springs (v·dt), `c` = dt/ζ, for beads
    /// of radius `a` and stiffness `k`.
    fn solve_with_set(
        pos: &[DVec3],
        free: &[DVec3],
        pairs: &[(u32, u32)],
        (walls, a, k, c): (&Walls, f64, f64, f64),
        jac: &mut Jacobian,
        set: &mut ClosingSet,
    ) -> Vec<DVec3> {
        let n = pos.len();
        let columns = Columns {
            radius: vec![a; n],
            stiffness: vec![k; n],
            ..Columns::default()
        };
        let c = vec![c; n];
        set.start(jac);
        let (mut delta, mut ws) = (Vec::new(), CgWorkspace::default());
        for _ in 0..4 {
            let mut rhs = free.to_vec();
            set.apply(pos, &columns, walls, &c, jac, &mut rhs);
            solve_blocks(jac, &c, &rhs, &mut delta, &mut ws, 1e-12, 100).unwrap();
            if !set.update(pos, &delta, pairs, walls, &columns.radius) {
                break;
            }
        }
        delta
    }

    #[test]
    fn a_head_on_collision_ends_at_the_springs_balance() {
        // Two beads 2.2a apart pushed together by ±f, with a step that would close the gap and
        // overlap them by 0.1a without the spring.
        let (a, k, zeta, dt) = (1e-6, 100.0, 1e-8, 1.5e-7);
        let f = 1e-8;
        let pos = [
            DVec3::new(0.0, 0.0, -1.1 * a),
            DVec3::new(0.0, 0.0, 1.1 * a),
        ];
        let walls = Walls {
            half_width: 1.0,
            half_height: 1.0,
        };
        let v = [
            DVec3::new(0.0, 0.0, f / zeta),
            DVec3::new(0.0, 0.0, -f / zeta),
        ];
        let mut jac = Jacobian::default();
        jac.reset(2);
        let mut set = ClosingSet::default();
        let free: Vec<DVec3> = v.iter().map(|x| *x * dt).collect();
        let delta = solve_with_set(
            &pos,
            &free,
            &[(0, 1)],
            (&walls, a, k, dt / zeta),
            &mut jac,
            &mut set,
        );
        assert_eq!(set.set, vec![Closing::Pair(0, 1)]);
        let d = (pos[1] + delta[1] - pos[0] - delta[0]).length();
        // Backward Euler with the spring active at the end: each bead moves Δ with
        // 2Δ = 0.2a + o and ζΔ = dt(f − k o), o the end overlap.
        let o = (2.0 * dt * f / zeta - 0.2 * a) / (1.0 + 2.0 * dt * k / zeta);
        assert!(
            ((2.0 * a - d) - o).abs() < 1e-6 * o.abs(),
            "{} vs {o}",
            2.0 * a - d
        );
        assert!(o > 0.0 && o < 1.01 * f / k);
        set.restore(&mut jac);
        assert!(jac.pairs.is_empty());
    }

    #[test]
    fn a_bead_driven_into_a_wall_stops_at_it() {
        let (a, k, zeta, dt) = (1e-6, 100.0, 1e-8, 1e-6);
        let walls = Walls {
            half_width: 25e-6,
            half_height: 10e-6,
        };
        let pos = [DVec3::new(0.0, 0.0, 8.5e-6)];
        let f = 1e-8;
        let mut jac = Jacobian::default();
        jac.reset(1);
        let mut set = ClosingSet::default();
        let free = [DVec3::new(0.0, 0.0, f / zeta * dt)];
        let delta = solve_with_set(
            &pos,
            &free,
            &[],
            (&walls, a, k, dt / zeta),
            &mut jac,
            &mut set,
        );
        // Free motion would be 1 µm, 0.5 µm past the wall; with the spring the bead stops at
        // overlap (dt f/ζ − 0.5 µm)/(1 + dt k/ζ).
        let over = walls.overlap(a, pos[0] + delta[0]);
        let expected = (dt * f / zeta - 0.5e-6) / (1.0 + dt * k / zeta);
        assert!(
            (over - expected).abs() < 1e-6 * expected,
            "{over} vs {expected}"
        );
        set.restore(&mut jac);
        assert_eq!(jac.diagonal[0], DMat3::ZERO);
    }
}
