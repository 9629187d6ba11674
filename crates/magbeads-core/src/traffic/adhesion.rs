//! Adhesive dynamics (Hammer & Apte 1992) of receptor–ligand bonds between a cell's membrane
//! nodes and antibody-coated beads: a free node within `reach_m` of a bead's surface binds at
//! the rate k_on; a bond is a linear spring of `bond_stiffness_N_per_m` about `rest_length_m`
//! and breaks at the force-dependent rate of Bell (1978), k_off(F) = k_off,0·exp(F/F_β). One
//! step of length dt forms a bond with probability 1 − e^{−k_on·dt} and breaks one with
//! probability 1 − e^{−k_off(F)·dt}, each with its own draw from a generator the caller seeds
//! (from the scenario's seed and the step), so the kinetics are exact for any step length at a
//! fixed force. Not yet a force term of a run: the kinetics and their statistics.

use rand::Rng;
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Typical antibody–antigen constants (Hammer & Apte 1992's ranges): k_on 10/s, reach
    /// 50 nm, 1e-3 N/m springs, k_off 0.5/s, F_β 4 pN.
    fn spec() -> AdhesionSpec {
        AdhesionSpec {
            on_rate_per_s: 10.0,
            reach_m: 50e-9,
            bond_stiffness_n_per_m: 1e-3,
            rest_length_m: 20e-9,
            off_rate_per_s: 0.5,
            bell_force_n: 4e-12,
        }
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
