//! The force terms of an evaluation, one small type each, run by `Simulation::evaluate` in the
//! order of the simulation's list: [`standard_terms`] (gradient of the magnet, dipolar, walls
//! with their Coulomb friction, weight, dipolar stiffness, contacts with their friction, the
//! adhesive bonds of cells to beads), then
//! what a set-up adds (a body's bonds and membrane terms, prescribed forces, obstacles). Each adds its forces (N) into the per-particle sum
//! and, if it is stiff, its 3×3 Jacobian blocks ∂F/∂r (N/m) for the implicit step: per-particle
//! diagonal blocks, and per-pair blocks collected in a [`PairBlocks`] list that is merged into
//! the Jacobian in pair order after the last term. A new term is one more type and one more
//! entry in the list; no other term changes.

mod adhesion;
mod bending;
mod body_terms;
mod bonds;
mod contacts;
mod dipolar;
mod external;
mod gradient;
mod obstacles;
mod surface;
mod walls;
mod weight;

pub use adhesion::Adhesion;
pub use bending::Hinge;
pub use body_terms::BodyTerms;
pub use bonds::{Bond, Bonds};
pub use contacts::Contacts;
pub use dipolar::{Dipolar, DipolarStiffness};
pub use external::External;
pub use gradient::Gradient;
pub use obstacles::Obstacles;
pub use surface::Surface;
pub use walls::WallContacts;
pub use weight::Weight;

use super::friction::{Contact, Spring};
use super::near::{self, Jacobian, LowRank, Walls};
use super::species::Species;
use super::{DynamicsSettings, StepLimit};
use crate::dipole::DipoleOutput;
use crate::field::FieldSample;
use glam::{DMat3, DVec3};

/// What a force term reads: the particles, the fields and moments of this evaluation, the
/// neighbour pairs, and the settings.
pub struct ForceInput<'a> {
    /// Particle centres, m.
    pub pos: &'a [DVec3],
    /// Stable particle ids.
    pub ids: &'a [u32],
    /// Moments, A·m².
    pub moment: &'a [DVec3],
    /// Applied field and gradient at each particle.
    pub samples: &'a [FieldSample],
    /// Dipolar field, force and torque of the particles on each other.
    pub dipoles: &'a DipoleOutput,
    /// Pairs (i < j) within the watch cut-off, sorted.
    pub pairs: &'a [(u32, u32)],
    /// Channel walls.
    pub walls: &'a Walls,
    /// Species of each particle (index into `species`).
    pub species_of: &'a [u32],
    /// The species table.
    pub species: &'a [Species],
    /// Radius of each particle, m.
    pub radius: &'a [f64],
    /// Friction coefficient ζ of each particle, N·s/m.
    pub friction: &'a [f64],
    /// Contact stiffness of each particle, N/m.
    pub stiffness: &'a [f64],
    /// The step the implicit solve will try, s.
    pub dt: f64,
    /// Integrator and contact settings.
    pub settings: &'a DynamicsSettings,
    /// Tangential springs of the frictional contacts after the last step, sorted by key.
    pub springs: &'a [Spring],
    /// Adhesive bonds between cell nodes and beads, sorted.
    pub adhesion_bonds: &'a [super::adhesion::AdhesionBond],
}

/// Where a force term writes.
pub struct ForceOutput<'a> {
    /// Force on each particle, N (summed over the terms).
    pub force: &'a mut [DVec3],
    /// Diagonal Jacobian blocks ∂F_i/∂r_i of one-particle terms (walls), N/m.
    pub diagonal: &'a mut [DMat3],
    /// Pair Jacobian blocks.
    pub blocks: &'a mut PairBlocks,
    /// Frictional contacts (walls and pairs), for the friction active set of the step.
    pub contacts: &'a mut Vec<Contact>,
    /// Dense low-rank Jacobian parts of global constraints.
    pub low_rank: &'a mut LowRank,
}

/// What a term that holds fixed bodies (obstacles) records of the particles' push on them at
/// the last evaluation, for its caller.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Reaction {
    /// Force of the particles on each of the term's bodies, N.
    pub force_n: Vec<DVec3>,
    /// Particles touching one of them.
    pub touching: usize,
}

/// A copy of a force term behind a box (every term is `Clone`; a cluster's own simulation in
/// multi-rate stepping takes a copy of each).
pub trait CloneTerm {
    /// A boxed copy of this term.
    fn clone_term(&self) -> Box<dyn ForceTerm>;
}

impl<T: ForceTerm + Clone + 'static> CloneTerm for T {
    fn clone_term(&self) -> Box<dyn ForceTerm> {
        Box::new(self.clone())
    }
}

impl Clone for Box<dyn ForceTerm> {
    fn clone(&self) -> Self {
        self.clone_term()
    }
}

/// One physical force of the model.
pub trait ForceTerm: CloneTerm + Send + Sync + std::fmt::Debug {
    /// Short name, for timers and messages.
    fn name(&self) -> &'static str;
    /// Adds this term's forces and stiff Jacobian blocks at the state of `input`.
    fn add(&mut self, input: &ForceInput<'_>, out: &mut ForceOutput<'_>);
    /// For a term with limits of its own (contacts outside the pair list, explicit global
    /// forces): the largest ratio of the trial displacements `delta` (m) of particles at `pos`
    /// (m, stable ids `ids`) of radii `radius` (m) to the term's step limits (≤ 1 accepts), by
    /// the criteria of `settings`, and which criterion it is; 0 by default.
    fn step_ratio(
        &self,
        _pos: &[DVec3],
        _ids: &[u32],
        _delta: &[DVec3],
        _radius: &[f64],
        _settings: &DynamicsSettings,
    ) -> (f64, StepLimit) {
        (0.0, StepLimit::None)
    }
    /// The push of the particles on the term's fixed bodies at the last evaluation, for a term
    /// that has such bodies; `None` by default.
    fn reaction(&self) -> Option<&Reaction> {
        None
    }
    /// The term of the bodies that joined a running simulation, if this is it.
    fn as_body_terms(&mut self) -> Option<&mut BodyTerms> {
        None
    }
}

/// The terms of a suspension, in this order; a body with bonds appends a [`Bonds`] term.
pub fn standard_terms() -> Vec<Box<dyn ForceTerm>> {
    vec![
        Box::new(Gradient),
        Box::new(Dipolar),
        Box::new(WallContacts),
        Box::new(Weight),
        Box::new(DipolarStiffness::default()),
        Box::new(Contacts),
        Box::new(Adhesion::default()),
    ]
}

/// One contribution to the Jacobian block of a pair.
#[derive(Clone, Copy, Debug)]
struct PairEntry {
    i: u32,
    j: u32,
    /// Order of arrival, so that contributions to a block are summed in term order.
    seq: u32,
    /// Part of the block whose stable (positive semi-definite) part is taken, or added as is.
    projected: bool,
    block: DMat3,
}

/// Jacobian blocks of pairs as the terms add them, merged per pair after the last term: the
/// stable part of the sum of the projected contributions plus the other contributions (the
/// tangential springs of friction, which a sliding contact must be able to take out again).
#[derive(Clone, Debug, Default)]
pub struct PairBlocks {
    entries: Vec<PairEntry>,
}

impl PairBlocks {
    /// Forgets every block.
    pub fn clear(&mut self) {
        self.entries.clear();
    }

    fn push(&mut self, i: u32, j: u32, projected: bool, block: DMat3) {
        let seq = self.entries.len() as u32;
        self.entries.push(PairEntry {
            i,
            j,
            seq,
            projected,
            block,
        });
    }

    /// Adds `block` = ∂F_i/∂r_i of a pair force (i < j), whose stable part enters the Jacobian.
    pub fn add(&mut self, i: u32, j: u32, block: DMat3) {
        self.push(i, j, true, block);
    }

    /// Adds `block` to the pair's Jacobian block as it is (outside the stable part).
    pub fn add_unprojected(&mut self, i: u32, j: u32, block: DMat3) {
        self.push(i, j, false, block);
    }

    /// Merges the blocks into `jac.pairs` in (i, j) order, and points each pair contact of
    /// `contacts` at its block there.
    pub fn assemble(&mut self, jac: &mut Jacobian, contacts: &mut [Contact]) {
        self.entries.sort_unstable_by_key(|e| (e.i, e.j, e.seq));
        let mut k = 0;
        while k < self.entries.len() {
            let (i, j) = (self.entries[k].i, self.entries[k].j);
            let (mut raw, mut extra): (Option<DMat3>, DMat3) = (None, DMat3::ZERO);
            while k < self.entries.len() && (self.entries[k].i, self.entries[k].j) == (i, j) {
                let e = &self.entries[k];
                if e.projected {
                    raw = Some(raw.map_or(e.block, |r| r + e.block));
                } else {
                    extra += e.block;
                }
                k += 1;
            }
            let block = raw.map_or(extra, |r| near::stable_part(r) + extra);
            jac.pairs.push((i, j, block));
        }
        for c in contacts.iter_mut() {
            if let Some(j) = c.j {
                let key = (c.i as u32, j as u32);
                c.block = jac
                    .pairs
                    .binary_search_by(|p| (p.0, p.1).cmp(&key))
                    .expect("a pair contact adds a block");
            }
        }
    }
}
