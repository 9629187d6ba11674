//! The particles of a simulation as they are built: the species table, each particle's species
//! and position, and the bonds and membrane terms of the bodies among them. Every simulation —
//! a scenario's run, the stretch test, a cell on a chain — is put together here, so a body's
//! particles and the stable-id shift of its bonds exist once.

use super::forces::{Bond, Bonds, ForceTerm, Surface};
use super::species::Species;
use glam::DVec3;

/// A bonded body: particles of one species held together by bonds and membrane terms (a cell),
/// and perhaps one inner particle of its own species (a cell's nucleus).
pub trait Body {
    /// The species of its particles.
    fn species(&self) -> &Species;
    /// Its particles' positions, m.
    fn nodes(&self) -> &[DVec3];
    /// Its bonds, between its own particle indices 0…nodes().len().
    fn bonds(&self) -> &[Bond];
    /// Its membrane terms over its own particle indices, if any.
    fn surface(&self) -> Option<&Surface>;
    /// Its inner particle, if any: species and position (m); not bonded, held by contacts.
    fn inner(&self) -> Option<(&Species, DVec3)> {
        None
    }
}

/// Particles under construction, in the order they will have in the simulation (stable ids
/// 0, 1, … in that order).
#[derive(Clone, Debug, Default)]
pub struct Particles {
    /// The species table.
    pub species: Vec<Species>,
    /// Each particle's index into `species`.
    pub species_of: Vec<u32>,
    /// Each particle's position, m.
    pub pos: Vec<DVec3>,
    /// The bonds of all bodies, between stable particle ids.
    pub bonds: Vec<Bond>,
    /// The membrane terms of the bodies, over stable particle ids.
    pub surfaces: Vec<Surface>,
}

impl Particles {
    /// Adds a species and returns its index.
    pub fn add_species(&mut self, species: Species) -> u32 {
        self.species.push(species);
        (self.species.len() - 1) as u32
    }

    /// Adds particles of species `species` (an index into the table) at `pos` (m).
    pub fn add(&mut self, species: u32, pos: impl IntoIterator<Item = DVec3>) {
        self.pos.extend(pos);
        self.species_of.resize(self.pos.len(), species);
    }

    /// Adds a body: its species, its particles after those already there, and its bonds and
    /// membrane terms shifted to their stable ids, then its inner particle (species and
    /// particle after the nodes). Returns the id of its first particle.
    pub fn add_body(&mut self, body: &dyn Body) -> u32 {
        let first = self.pos.len() as u32;
        let kind = self.add_species(body.species().clone());
        self.add(kind, body.nodes().iter().copied());
        self.bonds.extend(body.bonds().iter().map(|b| Bond {
            a: b.a + first,
            b: b.b + first,
            ..*b
        }));
        if let Some(s) = body.surface() {
            self.surfaces.push(s.shifted(first));
        }
        if let Some((species, at)) = body.inner() {
            let kind = self.add_species(species.clone());
            self.add(kind, [at]);
        }
        first
    }

    /// The force terms of the bodies: one [`Bonds`] term for all bonds (none without bonds),
    /// then each body's membrane terms.
    pub fn body_terms(&self) -> Vec<Box<dyn ForceTerm>> {
        let mut terms: Vec<Box<dyn ForceTerm>> = Vec::new();
        if !self.bonds.is_empty() {
            terms.push(Box::new(Bonds {
                list: self.bonds.clone(),
            }));
        }
        for s in &self.surfaces {
            terms.push(Box::new(s.clone()));
        }
        terms
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A body of a few particles and their bonds, for tests.
    pub(crate) struct Pair {
        pub(crate) species: Species,
        pub(crate) nodes: Vec<DVec3>,
        pub(crate) bonds: Vec<Bond>,
    }

    impl Body for Pair {
        fn species(&self) -> &Species {
            &self.species
        }
        fn nodes(&self) -> &[DVec3] {
            &self.nodes
        }
        fn bonds(&self) -> &[Bond] {
            &self.bonds
        }
        fn surface(&self) -> Option<&Surface> {
            None
        }
    }

    fn species(name: &str) -> Species {
        Species {
            name: name.into(),
            radius_m: 1e-6,
            law: crate::moment::MomentLaw::non_magnetic(),
            friction_n_s_per_m: 1e-8,
            mass_kg: 1e-15,
            weight_n: DVec3::ZERO,
            contact_stiffness_n_per_m: 1.0,
            touches_own_kind: true,
            bead: false,
            adhesion: None,
        }
    }

    #[test]
    fn a_body_after_other_particles_gets_its_species_and_shifted_bonds() {
        let mut p = Particles::default();
        let bead = p.add_species(species("bead"));
        p.add(bead, [DVec3::ZERO, DVec3::X, DVec3::Y]);
        let body = Pair {
            species: species("node"),
            nodes: vec![DVec3::Z, 2.0 * DVec3::Z],
            bonds: vec![Bond {
                a: 0,
                b: 1,
                rest_m: 1.0,
                k1_n_per_m: 1.0,
                ks_n_per_m2: 0.0,
            }],
        };
        assert_eq!(p.add_body(&body), 3);
        assert_eq!(p.species_of, vec![0, 0, 0, 1, 1]);
        assert_eq!(p.species[1].name, "node");
        assert_eq!((p.bonds[0].a, p.bonds[0].b), (3, 4));
        assert_eq!(p.pos[4], 2.0 * DVec3::Z);
        assert_eq!(p.body_terms().len(), 1);
        assert!(Particles::default().body_terms().is_empty());
    }
}
