//! Particle species: what each particle is. A species has a radius, a magnetic material (or
//! none), a Stokes friction coefficient, a mass, a buoyant weight and a contact stiffness;
//! every particle carries the index of its species. Beads are one species; the nodes of a
//! blood cell are another. The per-particle columns the force terms and the integrator read
//! are refreshed from the species at every evaluation.

use crate::moment::MomentLaw;
use glam::DVec3;

/// One kind of particle.
#[derive(Clone, Debug, PartialEq)]
pub struct Species {
    /// Name, for outputs.
    pub name: String,
    /// Radius, m.
    pub radius_m: f64,
    /// Induced-moment law (a zero susceptibility for a non-magnetic species).
    pub law: MomentLaw,
    /// Stokes friction coefficient ζ (force per velocity relative to the fluid), N·s/m.
    pub friction_n_s_per_m: f64,
    /// Mass, kg (read by the inertial integrator only).
    pub mass_kg: f64,
    /// Buoyant weight, N (zero without gravity).
    pub weight_n: DVec3,
    /// Normal stiffness of its contacts, N/m.
    pub contact_stiffness_n_per_m: f64,
    /// Whether two particles of this species touch (false for the nodes of a cell, which
    /// its bonds hold apart: such pairs leave the pair list, so no contact, closing contact or
    /// overlap criterion sees them).
    pub touches_own_kind: bool,
    /// Whether these particles are beads (counted and reported as beads by the observables;
    /// false for the nodes of a cell).
    pub bead: bool,
    /// How these particles bind to beads (a cell's membrane nodes with antigen), if they do.
    pub adhesion: Option<super::adhesion::AdhesionSpec>,
}

impl Species {
    /// Whether the particles of this species carry an induced moment.
    pub fn is_magnetic(&self) -> bool {
        self.law.chi > 0.0
    }
}

/// Contact stiffness of two particles of stiffness `ki` and `kj` (N/m): the harmonic mean,
/// `ki` itself when both are equal.
pub fn pair_stiffness(ki: f64, kj: f64) -> f64 {
    if ki == kj {
        ki
    } else {
        2.0 * ki * kj / (ki + kj)
    }
}

/// Per-particle columns of the species' properties (structure of arrays).
#[derive(Clone, Debug, Default)]
pub struct Columns {
    /// Radius, m.
    pub radius: Vec<f64>,
    /// Friction coefficient ζ, N·s/m.
    pub friction: Vec<f64>,
    /// Contact stiffness, N/m.
    pub stiffness: Vec<f64>,
    /// Mass, kg.
    pub mass: Vec<f64>,
    /// Whether the particle carries an induced moment.
    pub magnetic: Vec<bool>,
    /// Whether the particle is a bead (not a cell's node).
    pub bead: Vec<bool>,
    /// Largest radius, m.
    pub max_radius: f64,
    /// Largest radius of a bead species, m (`max_radius` where there is none).
    pub bead_radius: f64,
}

impl Columns {
    /// Fills the columns for particles of species `species_of` (indices into `species`).
    pub fn refresh(&mut self, species: &[Species], species_of: &[u32]) {
        let of = |k: &u32| &species[*k as usize];
        self.radius.clear();
        self.radius
            .extend(species_of.iter().map(|k| of(k).radius_m));
        self.friction.clear();
        self.friction
            .extend(species_of.iter().map(|k| of(k).friction_n_s_per_m));
        self.stiffness.clear();
        self.stiffness
            .extend(species_of.iter().map(|k| of(k).contact_stiffness_n_per_m));
        self.mass.clear();
        self.mass.extend(species_of.iter().map(|k| of(k).mass_kg));
        self.magnetic.clear();
        self.magnetic
            .extend(species_of.iter().map(|k| of(k).is_magnetic()));
        self.bead.clear();
        self.bead.extend(species_of.iter().map(|k| of(k).bead));
        self.max_radius = species.iter().map(|s| s.radius_m).fold(0.0, f64::max);
        self.bead_radius = (species.iter().filter(|s| s.bead))
            .map(|s| s.radius_m)
            .fold(0.0, f64::max);
        if self.bead_radius == 0.0 {
            self.bead_radius = self.max_radius;
        }
    }

    /// The length a pair's cut-offs are counted in, m: the larger of the two radii, at least
    /// the largest bead's (so that a large particle such as a nucleus widens the cut-offs of
    /// its own pairs only).
    pub fn pair_scale(&self, i: usize, j: usize) -> f64 {
        self.radius[i].max(self.radius[j]).max(self.bead_radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::moment::Saturation;

    fn species(radius: f64, k: f64) -> Species {
        Species {
            name: "s".into(),
            radius_m: radius,
            law: MomentLaw::sphere(radius, 0.0, 1.0, Saturation::Clip, false),
            friction_n_s_per_m: 1e-7,
            mass_kg: 1e-15,
            weight_n: DVec3::ZERO,
            contact_stiffness_n_per_m: k,
            touches_own_kind: true,
            bead: true,
            adhesion: None,
        }
    }

    #[test]
    fn columns_follow_each_particles_species() {
        let table = [species(1e-6, 100.0), species(0.25e-6, 20.0)];
        let mut c = Columns::default();
        c.refresh(&table, &[1, 0, 1]);
        assert_eq!(c.radius, vec![0.25e-6, 1e-6, 0.25e-6]);
        assert_eq!(c.stiffness, vec![20.0, 100.0, 20.0]);
        assert_eq!(c.max_radius, 1e-6);
        assert!(!table[0].is_magnetic());
    }

    #[test]
    fn a_pair_counts_its_cut_offs_in_its_larger_radius_at_least_a_beads() {
        // Beads of 1 µm, cell nodes of 0.25 µm, a nucleus of 3.75 µm (neither a bead).
        let cell = |radius| Species {
            bead: false,
            ..species(radius, 20.0)
        };
        let table = [species(1e-6, 100.0), cell(0.25e-6), cell(3.75e-6)];
        let mut c = Columns::default();
        c.refresh(&table, &[0, 1, 1, 2]);
        assert_eq!((c.max_radius, c.bead_radius), (3.75e-6, 1e-6));
        assert_eq!(c.pair_scale(0, 1), 1e-6);
        assert_eq!(c.pair_scale(1, 2), 1e-6);
        assert_eq!(c.pair_scale(1, 3), 3.75e-6);
        assert_eq!(c.pair_scale(0, 3), 3.75e-6);
        // Without beads the largest radius counts.
        c.refresh(&table[1..], &[0, 1]);
        assert_eq!(c.pair_scale(0, 0), 3.75e-6);
    }

    #[test]
    fn pair_stiffness_is_the_harmonic_mean() {
        assert_eq!(pair_stiffness(100.0, 100.0), 100.0);
        // 2·100·25/125 = 40 (two springs in series, doubled).
        assert!((pair_stiffness(100.0, 25.0) - 40.0).abs() < 1e-12);
    }
}
