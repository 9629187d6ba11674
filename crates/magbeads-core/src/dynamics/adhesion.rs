//! Adhesive dynamics (Hammer & Apte 1992) of receptor–ligand bonds between a cell's membrane
//! nodes and antibody-coated beads: a free node within `reach_m` of a bead's surface binds at
//! the rate k_on; a bond is a spring of `bond_stiffness_N_per_m` about `rest_length_m` (surface
//! to surface) that pulls and does not push, and breaks at the force-dependent rate of Bell
//! (1978), k_off(F) = k_off,0·exp(F/F_β). [`update_bonds`] advances the bonds over the time
//! since its last call (after each step of a run): one pass of length dt breaks a bond with
//! probability 1 − e^{−k_off(F)·dt} and forms one with probability 1 − e^{−k_on·dt}, each with
//! its own draw from a generator seeded by the scenario's seed and the step count, so the
//! kinetics are exact for any step length at a fixed force and a resumed run draws what the
//! uninterrupted one drew. The bonds' forces are the [`crate::dynamics::forces::Adhesion`] term.

use super::Simulation;
use rand::Rng;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

/// The constants of a cell type's adhesion to the beads.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdhesionSpec {
    /// Binding rate of a free node within reach, 1/s.
    pub on_rate_per_s: f64,
    /// Largest distance of a node's surface from a bead's surface at which it binds, m.
    pub reach_m: f64,
    /// Stiffness of a bond, N/m.
    #[serde(rename = "bond_stiffness_N_per_m")]
    pub bond_stiffness_n_per_m: f64,
    /// Rest length of a bond (surface to surface), m.
    pub rest_length_m: f64,
    /// Unstressed breaking rate k_off,0, 1/s.
    pub off_rate_per_s: f64,
    /// Bell's force scale F_β = k_B·T/x_β, N.
    #[serde(rename = "bell_force_N")]
    pub bell_force_n: f64,
}

/// One adhesive bond between a membrane node and a bead, by their stable ids.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct AdhesionBond {
    /// Stable id of the node.
    pub node: u32,
    /// Stable id of the bead.
    pub bead: u32,
}

/// Salt of the kinetics' random draws (xor-ed with the seed and the step count).
const SALT: u64 = 0xad4e_5107_0000_0000;

impl AdhesionSpec {
    /// Tension of a bond stretched to the surface-to-surface distance `gap` (m), N (0 when
    /// compressed: a bond pulls, it does not push).
    pub fn tension(&self, gap: f64) -> f64 {
        (self.bond_stiffness_n_per_m * (gap - self.rest_length_m)).max(0.0)
    }

    /// Bell's breaking rate under the tension `force` (N), 1/s.
    pub fn off_rate(&self, force: f64) -> f64 {
        self.off_rate_per_s * (force.max(0.0) / self.bell_force_n).exp()
    }

    /// Whether a free node at the surface distance `gap` (m) binds in a step of `dt` (s).
    pub fn binds(&self, gap: f64, dt: f64, rng: &mut impl Rng) -> bool {
        gap <= self.reach_m && rng.gen::<f64>() < -(-self.on_rate_per_s * dt).exp_m1()
    }

    /// Whether a bond under the tension `force` (N) breaks in a step of `dt` (s).
    pub fn breaks(&self, force: f64, dt: f64, rng: &mut impl Rng) -> bool {
        rng.gen::<f64>() < -(-self.off_rate(force) * dt).exp_m1()
    }
}

/// The adhesion constants of particle `i` of `sim`, if its species binds.
fn spec_of(sim: &Simulation, i: usize) -> Option<AdhesionSpec> {
    sim.species[sim.state.species_of[i] as usize].adhesion
}

/// Surface-to-surface distance of particles `i` and `j` of `sim`, m.
fn gap(sim: &Simulation, i: usize, j: usize) -> f64 {
    (sim.state.pos[j] - sim.state.pos[i]).length() - sim.radius_of(i) - sim.radius_of(j)
}

/// Advances the adhesive bonds of `sim` over the time since the last call: breaks bonds by
/// Bell's rate at their present tension (and drops those whose node or bead has left), then
/// lets every adhesive node bind each bead within its reach that it is not bound to; the draws
/// come from `seed` and the step count. Updates each joined body's bond counts.
pub fn update_bonds(sim: &mut Simulation, seed: u64) {
    let dt = sim.state.time_s - sim.state.adhesion_time_s;
    sim.state.adhesion_time_s = sim.state.time_s;
    let adhesive = (0..sim.state.pos.len()).any(|i| spec_of(sim, i).is_some());
    if dt <= 0.0 || (!adhesive && sim.state.adhesion_bonds.is_empty()) {
        return;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ SALT ^ sim.state.steps);
    let kept = surviving_bonds(sim, dt, &mut rng);
    let formed = new_bonds(sim, &kept, dt, &mut rng);
    let mut bonds = kept;
    bonds.extend_from_slice(&formed);
    bonds.sort_unstable();
    sim.state.adhesion_bonds = bonds;
    count_per_body(sim, &formed);
}

/// The bonds of `sim` that hold through a pass of `dt` (s): both ends present, not broken.
fn surviving_bonds(sim: &Simulation, dt: f64, rng: &mut impl Rng) -> Vec<AdhesionBond> {
    let ids = &sim.state.ids;
    let index = |id: u32| ids.binary_search(&id).ok();
    (sim.state.adhesion_bonds.iter().copied())
        .filter(|b| {
            let (Some(i), Some(j)) = (index(b.node), index(b.bead)) else {
                return false;
            };
            let Some(spec) = spec_of(sim, i) else {
                return false;
            };
            !spec.breaks(spec.tension(gap(sim, i, j)), dt, rng)
        })
        .collect()
}

/// The bonds formed in a pass of `dt` (s): each adhesive node draws for every bead within its
/// reach to which `kept` has no bond, the beads found in the simulation's neighbour pairs (the
/// watch cut-off, many radii beyond a bond's reach), in pair order.
fn new_bonds(
    sim: &Simulation,
    kept: &[AdhesionBond],
    dt: f64,
    rng: &mut impl Rng,
) -> Vec<AdhesionBond> {
    let is_bead = |i: usize| sim.species[sim.state.species_of[i] as usize].bead;
    let mut formed = Vec::new();
    // Pairs of the last evaluation; none beyond the particles present (i < j in each pair).
    let n = sim.state.pos.len() as u32;
    for &(i, j) in sim.pairs.iter().filter(|p| p.1 < n) {
        for (n, b) in [(i as usize, j as usize), (j as usize, i as usize)] {
            let Some(spec) = spec_of(sim, n).filter(|_| is_bead(b)) else {
                continue;
            };
            let (node, bead) = (sim.state.ids[n], sim.state.ids[b]);
            let bond = AdhesionBond { node, bead };
            if kept.binary_search(&bond).is_err() && spec.binds(gap(sim, n, b), dt, rng) {
                formed.push(bond);
            }
        }
    }
    formed
}

/// Adds the newly `formed` bonds to their bodies' totals and sets each present body's count of
/// bonds now.
fn count_per_body(sim: &mut Simulation, formed: &[AdhesionBond]) {
    let bonds = &sim.state.adhesion_bonds;
    for body in sim.state.bodies.iter_mut().filter(|b| b.present()) {
        let ids = body.first_id..body.first_id + body.particles;
        let from = bonds.partition_point(|b| b.node < ids.start);
        let to = bonds.partition_point(|b| b.node < ids.end);
        body.bonds = (to - from) as u32;
        body.bonds_formed += formed.iter().filter(|b| ids.contains(&b.node)).count() as u32;
    }
}

/// Typical antibody–antigen constants for tests (Hammer & Apte 1992's ranges): k_on 10/s,
/// reach 50 nm, 1e-3 N/m springs, 20 nm rest length, k_off 0.5/s, F_β 4 pN.
#[cfg(test)]
pub(crate) fn test_spec() -> AdhesionSpec {
    AdhesionSpec {
        on_rate_per_s: 10.0,
        reach_m: 50e-9,
        bond_stiffness_n_per_m: 1e-3,
        rest_length_m: 20e-9,
        off_rate_per_s: 0.5,
        bell_force_n: 4e-12,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn spec() -> AdhesionSpec {
        test_spec()
    }

    #[test]
    fn under_a_constant_force_a_bond_lives_an_exponential_time_of_bells_mean() {
        // 20 000 bonds at F = 8 pN, stepped at 1 ms: the mean lifetime 1/(k_off·e^{F/F_β}) =
        // 0.271 s within 4.4 standard errors (false alarm 1e-5), and the fraction alive past
        // the mean e^{-1} within 4.4 of its binomial sd.
        let (a, force, dt, n) = (spec(), 8e-12, 1e-3, 20_000);
        let mean = 1.0 / a.off_rate(force);
        assert!((mean - 1.0 / (0.5 * 2f64.exp())).abs() < 1e-12);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let lifetimes: Vec<f64> = (0..n)
            .map(|_| {
                let mut t = 0.0;
                while !a.breaks(force, dt, &mut rng) {
                    t += dt;
                }
                t + dt
            })
            .collect();
        // The step puts each lifetime at the end of its step: a geometric law whose mean is
        // dt / (1 − e^{−k·dt}), within dt/2 of 1/k.
        let k = a.off_rate(force);
        let expect = dt / -(-k * dt).exp_m1();
        let got = lifetimes.iter().sum::<f64>() / n as f64;
        let se = mean / (n as f64).sqrt();
        assert!(
            (got - expect).abs() < 4.4 * se,
            "{got} against {expect} ± {se}"
        );
        let alive = lifetimes.iter().filter(|&&t| t > mean).count() as f64 / n as f64;
        let e = (-1f64).exp();
        let sd = (e * (1.0 - e) / n as f64).sqrt();
        assert!((alive - e).abs() < 4.4 * sd + dt / mean, "{alive}");
        // Without force: the unstressed rate.
        assert_eq!(a.off_rate(0.0), 0.5);
    }

    #[test]
    fn at_a_fixed_distance_the_bound_fraction_after_t_is_one_minus_e_to_the_minus_kon_t() {
        let (a, dt, n) = (spec(), 2e-3_f64, 20_000);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        for t in [0.02, 0.1, 0.3] {
            let steps = (t / dt).round() as usize;
            let bound = (0..n)
                .filter(|_| (0..steps).any(|_| a.binds(30e-9, dt, &mut rng)))
                .count() as f64
                / n as f64;
            let p = 1.0 - (-a.on_rate_per_s * t).exp();
            let sd = (p * (1.0 - p) / n as f64).sqrt();
            assert!((bound - p).abs() < 4.4 * sd, "t = {t}: {bound} against {p}");
        }
        // Out of reach: never.
        assert!(!(0..1000).any(|_| a.binds(60e-9, 1.0, &mut rng)));
    }

    #[test]
    fn a_bond_pulls_when_stretched_and_not_when_compressed() {
        let a = spec();
        assert!((a.tension(30e-9) - 1e-3 * 10e-9).abs() < 1e-24);
        assert_eq!(a.tension(10e-9), 0.0);
    }
}
