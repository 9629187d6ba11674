//! Bodies that join and leave a running simulation (cells that arrive at an inflow plane and
//! leave past an outflow plane): their particles get stable ids above every earlier one, their
//! species are appended to the table, their bonds and membrane terms live in one
//! [`BodyTerms`] term (`forces/body_terms.rs`), and [`BodyRecord`]s in the state say which particles and species each
//! one holds. A departing body leaves no particle, bond, membrane term or species behind.

use super::forces::{BodyTerms, ForceTerm};
use super::particles::{Body, Particles};
use super::Simulation;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// One body that joined the simulation while it ran.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodyRecord {
    /// Its number among the bodies that joined, from 0.
    pub id: u32,
    /// What it is (a cell type's name).
    pub kind: String,
    /// Stable id of its first particle; its particles have the ids that follow.
    pub first_id: u32,
    /// How many particles it has.
    pub particles: u32,
    /// Index of its first species in the table while it is there (it has `species` of them).
    pub first_species: u32,
    /// How many species it has (its nodes', its inner particle's).
    pub species: u32,
    /// The axis it joined with (a cell's disc normal), for rebuilding it on resume.
    pub axis: [f64; 3],
    /// When it joined, s.
    pub joined_s: f64,
    /// When it left, s (`None` while it is there).
    pub left_s: Option<f64>,
    /// Its centre (mean of its particles) over time: (time s, x, y, z m).
    pub track: Vec<[f64; 4]>,
    /// Its contacts with beads and its deformation so far.
    #[serde(default)]
    pub contact: ContactLog,
    /// Adhesive bonds of its nodes to beads now.
    #[serde(default)]
    pub bonds: u32,
    /// Adhesive bonds its nodes formed so far.
    #[serde(default)]
    pub bonds_formed: u32,
}

/// A joined body's contacts with beads and its deformation, as seen after each step.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactLog {
    /// Times it came into contact with a bead (a step after one without).
    pub episodes: u32,
    /// Total time in contact with a bead, s (the steps that ended in contact).
    pub time_s: f64,
    /// Largest contact force of one of its particles on one bead, N.
    pub largest_force_n: f64,
    /// Largest relative stretch: the largest distance of a particle from its centre over
    /// that distance when it joined, less 1.
    pub largest_stretch: f64,
    /// Whether it touched a bead after the last step.
    pub touching: bool,
    /// Time of the last look, s.
    pub seen_s: f64,
    /// Largest distance of a particle from its centre when it joined, m.
    pub reach_m: f64,
    /// Stable ids of the beads it touched, sorted.
    #[serde(default)]
    pub beads_touched: Vec<u32>,
}

impl BodyRecord {
    /// Whether it is in the simulation.
    pub fn present(&self) -> bool {
        self.left_s.is_none()
    }

    /// A copy without its track (for a simulation that logs its contacts only).
    pub fn without_track(&self) -> BodyRecord {
        BodyRecord {
            id: self.id,
            kind: self.kind.clone(),
            first_id: self.first_id,
            particles: self.particles,
            first_species: self.first_species,
            species: self.species,
            axis: self.axis,
            joined_s: self.joined_s,
            left_s: self.left_s,
            track: Vec::new(),
            contact: self.contact.clone(),
            bonds: self.bonds,
            bonds_formed: self.bonds_formed,
        }
    }
}

/// The beads' array at a moment (when the first cell arrives), to judge later what the cells
/// did to it (`traffic::health`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArraySnapshot {
    /// When, s.
    pub time_s: f64,
    /// Beads washed out by then.
    pub washed_out: usize,
    /// Chains then.
    pub chains: usize,
    /// Mean surface gap between neighbouring chains then, m (`None` with fewer than two).
    pub mean_gap_m: Option<f64>,
    /// The beads' front and back (least and largest y), m.
    pub front_back_y_m: [f64; 2],
    /// The beads' stable ids and positions (m) then.
    pub beads: Vec<(u32, DVec3)>,
}

/// Largest distance of `nodes` (m) from their mean, m.
fn reach(nodes: &[DVec3]) -> f64 {
    let c = nodes.iter().copied().sum::<DVec3>() / nodes.len().max(1) as f64;
    nodes.iter().map(|p| (*p - c).length()).fold(0.0, f64::max)
}

/// The force terms of `body` with its particles from stable id `first` on.
fn terms_of(body: &dyn Body, first: u32) -> Vec<Box<dyn ForceTerm>> {
    let mut particles = Particles {
        pos: vec![DVec3::ZERO; first as usize],
        ..Particles::default()
    };
    particles.add_body(body);
    particles.body_terms()
}

impl Simulation {
    /// The term of the joined bodies, added after the others the first time.
    fn body_terms(&mut self) -> &mut BodyTerms {
        let at = self
            .terms
            .iter_mut()
            .position(|t| t.as_body_terms().is_some());
        let at = at.unwrap_or_else(|| {
            self.terms.push(Box::new(BodyTerms::default()));
            self.terms.len() - 1
        });
        self.terms[at]
            .as_body_terms()
            .expect("the term found is the BodyTerms")
    }

    /// Adds `body` (of kind `kind`) at the current time: its species at the end of the table,
    /// its particles with stable ids above every earlier one (moments zero, at rest), its bonds
    /// and membrane terms. Returns its record (also kept in the state).
    pub fn join(&mut self, body: &dyn Body, kind: &str) -> BodyRecord {
        let first_id = self
            .state
            .next_id
            .max(self.state.ids.last().map_or(0, |i| i + 1));
        let record = self.joined_record(body, kind, first_id);
        self.state.bodies.push(record.clone());
        self.attach(body, &record);
        let n = record.particles;
        let s = &mut self.state;
        s.ids.extend(first_id..first_id + n);
        s.pos.extend_from_slice(body.nodes());
        s.pos.extend(body.inner().map(|(_, p)| p));
        s.species_of.extend(std::iter::repeat_n(
            record.first_species,
            body.nodes().len(),
        ));
        if body.inner().is_some() {
            s.species_of.push(record.first_species + 1);
        }
        s.moment.resize(s.pos.len(), DVec3::ZERO);
        if !s.velocity.is_empty() {
            s.velocity.resize(s.pos.len(), DVec3::ZERO);
        }
        s.next_id = first_id + n;
        self.particles_changed();
        record
    }

    /// The record of `body` joining now with its first particle at `first_id`.
    fn joined_record(&self, body: &dyn Body, kind: &str, first_id: u32) -> BodyRecord {
        let inner = u32::from(body.inner().is_some());
        BodyRecord {
            id: self.state.bodies.len() as u32,
            kind: kind.into(),
            first_id,
            particles: body.nodes().len() as u32 + inner,
            first_species: self.species.len() as u32,
            species: 1 + inner,
            axis: [0.0, 1.0, 0.0],
            joined_s: self.state.time_s,
            left_s: None,
            track: Vec::new(),
            contact: ContactLog {
                seen_s: self.state.time_s,
                reach_m: reach(body.nodes()),
                ..ContactLog::default()
            },
            bonds: 0,
            bonds_formed: 0,
        }
    }

    /// The species and force terms of `body` as `record` says (what a resumed run rebuilds of
    /// the bodies present).
    pub fn attach(&mut self, body: &dyn Body, record: &BodyRecord) {
        self.species.push(body.species().clone());
        if let Some((inner, _)) = body.inner() {
            self.species.push(inner.clone());
        }
        let terms = terms_of(body, record.first_id);
        let first = record.first_id;
        let bonds = body
            .bonds()
            .iter()
            .map(|b| (b.a + first, b.b + first))
            .collect();
        let all = self.body_terms();
        all.by_body.insert(record.id, terms);
        all.bond_ids.insert(record.id, bonds);
    }

    /// The bonds of the bodies present that joined, as pairs of stable ids.
    pub fn joined_bond_ids(&mut self) -> Vec<(u32, u32)> {
        (self.terms.iter_mut())
            .find_map(|t| t.as_body_terms())
            .map(|t| t.bond_ids.values().flatten().copied().collect())
            .unwrap_or_default()
    }

    /// For each particle, the number of the joined body it belongs to (−1: none).
    pub fn joined_body_of(&self) -> Vec<i32> {
        let mut out = vec![-1; self.state.ids.len()];
        for b in self.state.bodies.iter().filter(|b| b.present()) {
            out[self.indices_of(b)].fill(b.id as i32);
        }
        out
    }

    /// Removes body `id` at the current time: its particles, its terms and its species (the
    /// species after them move down).
    pub fn leave(&mut self, id: u32) {
        let Some(at) = self
            .state
            .bodies
            .iter()
            .position(|b| b.id == id && b.present())
        else {
            return;
        };
        let record = self.state.bodies[at].clone();
        let ids = record.first_id..record.first_id + record.particles;
        let keep: Vec<bool> = self.state.ids.iter().map(|i| !ids.contains(i)).collect();
        self.state.retain_particles(&keep);
        let (lo, n) = (record.first_species, record.species);
        self.species.drain(lo as usize..(lo + n) as usize);
        for k in &mut self.state.species_of {
            if *k >= lo + n {
                *k -= n;
            }
        }
        for b in self
            .state
            .bodies
            .iter_mut()
            .filter(|b| b.first_species > lo)
        {
            b.first_species -= n;
        }
        self.state.bodies[at].left_s = Some(self.state.time_s);
        let all = self.body_terms();
        all.by_body.remove(&id);
        all.bond_ids.remove(&id);
        self.particles_changed();
    }

    /// Updates the contact logs of the joined bodies present from the pairs of the last
    /// evaluation: contact with a bead, its force, the body's stretch.
    pub fn log_contacts(&mut self) {
        if !self.state.bodies.iter().any(|b| b.present()) {
            return;
        }
        let owner = self.joined_body_of();
        let n = self.state.bodies.len();
        let (mut touching, mut force) = (vec![false; n], vec![0.0f64; n]);
        let mut touched: Vec<(usize, u32)> = Vec::new();
        for &(i, j) in &self.pairs {
            let (i, j) = (i as usize, j as usize);
            for (cell, bead) in [(i, j), (j, i)] {
                let bead_species = &self.species[self.state.species_of[bead] as usize];
                if owner[cell] < 0 || owner[bead] >= 0 || !bead_species.bead {
                    continue;
                }
                let cell_species = &self.species[self.state.species_of[cell] as usize];
                let gap = (self.state.pos[cell] - self.state.pos[bead]).length()
                    - self.radius_of(cell)
                    - self.radius_of(bead);
                if gap < 0.0 {
                    let k = super::species::pair_stiffness(
                        cell_species.contact_stiffness_n_per_m,
                        bead_species.contact_stiffness_n_per_m,
                    );
                    let b = owner[cell] as usize;
                    touching[b] = true;
                    force[b] = force[b].max(-gap * k);
                    touched.push((b, self.state.ids[bead]));
                }
            }
        }
        let t = self.state.time_s;
        for k in 0..n {
            let b = &self.state.bodies[k];
            if !b.present() {
                continue;
            }
            let stretch = self
                .particles_of(b)
                .map_or(0.0, |p| reach(p) / b.contact.reach_m - 1.0);
            let log = &mut self.state.bodies[k].contact;
            log.episodes += u32::from(touching[k] && !log.touching);
            if touching[k] {
                log.time_s += t - log.seen_s;
            }
            log.touching = touching[k];
            log.largest_force_n = log.largest_force_n.max(force[k]);
            log.largest_stretch = log.largest_stretch.max(stretch);
            log.seen_s = t;
            let new = touched.iter().filter(|(b, _)| *b == k).map(|(_, id)| *id);
            log.beads_touched.extend(new);
            log.beads_touched.sort_unstable();
            log.beads_touched.dedup();
        }
    }

    /// The indices of body `record`'s particles present (its ids are consecutive and the
    /// state's ids sorted).
    fn indices_of(&self, record: &BodyRecord) -> std::ops::Range<usize> {
        let ids = &self.state.ids;
        let start = ids.partition_point(|&i| i < record.first_id);
        start..ids.partition_point(|&i| i < record.first_id + record.particles)
    }

    /// The positions of body `record`'s particles present, if any is.
    fn particles_of(&self, record: &BodyRecord) -> Option<&[DVec3]> {
        let range = self.indices_of(record);
        (!range.is_empty()).then(|| &self.state.pos[range])
    }

    /// Centre of body `record` (mean of its particles present), m; `None` when none is.
    pub fn centre_of(&self, record: &BodyRecord) -> Option<DVec3> {
        self.particles_of(record)
            .map(|p| p.iter().copied().sum::<DVec3>() / p.len() as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::forces::Bond;
    use crate::dynamics::particles::tests::Pair;
    use crate::dynamics::species::Species;

    #[test]
    fn a_body_that_joins_and_leaves_leaves_nothing_behind() {
        let s = crate::scenario::Scenario::default();
        let bead = s.bead_species();
        let mut sim = s.simulation_of(
            vec![bead.clone()],
            vec![0, 0],
            vec![DVec3::new(-5e-6, 0.0, 0.0), DVec3::new(5e-6, 0.0, 0.0)],
        );
        let node = Species {
            name: "node".into(),
            bead: false,
            adhesion: None,
            touches_own_kind: false,
            law: crate::moment::MomentLaw::non_magnetic(),
            ..bead
        };
        let pair = |y: f64| Pair {
            species: node.clone(),
            nodes: vec![DVec3::new(0.0, y, 0.0), DVec3::new(0.0, y + 2.5e-6, 0.0)],
            bonds: vec![Bond {
                a: 0,
                b: 1,
                rest_m: 2.8e-6,
                k1_n_per_m: 1e-3,
                ks_n_per_m2: 0.0,
            }],
        };
        let before = (sim.species.len(), sim.terms.len());
        let a = sim.join(&pair(-20e-6), "pair");
        let b = sim.join(&pair(20e-6), "pair");
        assert_eq!((a.first_id, b.first_id), (2, 4));
        assert_eq!(sim.state.ids, vec![0, 1, 2, 3, 4, 5]);
        assert_eq!(sim.state.species_of, vec![0, 0, 1, 1, 2, 2]);
        assert_eq!(sim.species.len(), before.0 + 2);
        // The bonds act: a compressed pair pushes apart.
        sim.evaluate().unwrap();
        assert!(sim.eval.force[2].y < 0.0 && sim.eval.force[3].y > 0.0);
        sim.leave(a.id);
        assert_eq!(sim.state.ids, vec![0, 1, 4, 5]);
        assert_eq!(sim.state.species_of, vec![0, 0, 1, 1]);
        assert_eq!(sim.species.len(), before.0 + 1);
        assert_eq!(sim.state.bodies[1].first_species, 1);
        assert!(sim.state.bodies[0].left_s.is_some() && sim.state.bodies[1].present());
        sim.leave(b.id);
        assert_eq!(sim.state.ids, vec![0, 1]);
        assert_eq!(sim.species.len(), before.0);
        assert!(sim.body_terms().by_body.is_empty());
        // A later body takes new ids, never a departed one's.
        let c = sim.join(&pair(0.0), "pair");
        assert_eq!(c.first_id, 6);
        sim.evaluate().unwrap();
        assert!(sim.eval.force[2].y < 0.0);
        let centre = sim.centre_of(&c).unwrap();
        assert!((centre.y - 1.25e-6).abs() < 1e-18);
        assert_eq!(sim.joined_bond_ids(), vec![(6, 7)]);
        assert_eq!(sim.joined_body_of(), vec![-1, -1, 2, 2]);
        // Its contacts with beads: none; then one overlapping bead 0 by 0.5 µm.
        sim.log_contacts();
        assert_eq!(sim.state.bodies[2].contact.episodes, 0);
        let mut touching = pair(0.0);
        touching.nodes[0] = DVec3::new(-3.5e-6, 0.0, 0.0);
        let d = sim.join(&touching, "pair");
        sim.evaluate().unwrap();
        sim.log_contacts();
        let log = &sim.state.bodies[d.id as usize].contact;
        let k = s.dynamics.contact_stiffness_n_per_m;
        assert_eq!((log.episodes, log.touching), (1, true));
        assert!(
            (log.largest_force_n / (k * 0.5e-6) - 1.0).abs() < 1e-9,
            "{log:?}"
        );
        assert_eq!(sim.state.bodies[2].contact.episodes, 0);
    }
}
