//! Multiple time stepping of the overdamped integrator (`dynamics.stepping = "multi-rate"`,
//! docs/INTEGRATOR.md).
//!
//! One pair approaching anywhere holds a global step at its size. Here the whole system takes
//! an outer step Δ: one full evaluation (the magnet's field, mutual induction, the dipolar
//! solver, the drag), one implicit trial of Δ for every particle. Where near pairs (an
//! approach, an overlap, a wall contact) limit the trial, their particles, their near
//! neighbours, the chains of touching beads they belong to and every cell (whole) are joined
//! into clusters, and each cluster is advanced over Δ on its own in
//! inner steps: a small simulation of its members whose near field (their dipolar pair forces
//! and mutual induction among themselves, contacts, walls, the magnet's gradient, the drag, a
//! cell's membrane) is recomputed at every inner step, while what the particles outside it add
//! (their field at the members and their forces on them) is frozen at its value at the start
//! of Δ. Particles outside the clusters take the trial's displacement. The outer step is then
//! accepted only if every criterion of the global step control holds for the combined
//! displacements, except the pair criteria between two members of one cluster and the force
//! terms' own limits on its members, which its inner steps kept: the far field is frozen no
//! longer than the global step control allows a slow force to be.

use super::bodies::ContactLog;
use super::{DynamicsError, Simulation, StepLimit, Stepping};
use crate::constants::MU0_OVER_4PI;
use crate::dipole::{AutoSolver, DipoleSettings, DipoleSolver, PairSum};
use crate::union_find::{find, union};
use glam::DVec3;
use rayon::prelude::*;
use std::collections::HashMap;
use std::time::Instant;

/// A bead joins a cluster where one of its near pairs (or its wall contact) reaches this
/// fraction of its limit in the outer trial: below 1, so that the pairs left outside leave the
/// outer step room to grow.
pub const CLUSTER_THRESHOLD: f64 = 0.25;

/// What the near criteria limit in an outer trial.
#[derive(Debug)]
struct Limited {
    /// Each bead: limited, so a cluster's member.
    bead: Vec<bool>,
    /// Each watched pair: limited, so its beads are in one cluster.
    pair: Vec<bool>,
    /// Each bead's worst near-pair (or wall) step ratio.
    ratio: Vec<f64>,
}

/// Two beads touch, for the clusters, when their surface gap is below this fraction of the
/// sum of their radii.
const TOUCHING_GAP: f64 = 0.05;

/// A cluster advanced over an outer step.
#[derive(Debug)]
struct Advanced {
    /// Its members' positions at the end, m.
    pos: Vec<DVec3>,
    /// The inner steps it took.
    steps: u64,
    /// The contact logs of its cells at the end, by index into the state's bodies.
    logs: Vec<(usize, ContactLog)>,
}

/// The step ratio of an outer step's combined displacements and the contact logs of the
/// cells its clusters carried (to be kept if it is accepted).
type Combined = ((f64, StepLimit), Vec<(usize, ContactLog)>);

/// Marks a bead that belongs to no cluster.
const NO_CLUSTER: u32 = u32::MAX;

/// The clusters of an outer step: the members of each, and each bead's cluster.
#[derive(Debug, Default)]
struct Clusters {
    /// Each cluster's beads, in increasing index.
    members: Vec<Vec<usize>>,
    /// The worst near-pair step ratio of each cluster's beads in the trial.
    ratio: Vec<f64>,
    /// Each bead's cluster (index into `members`) or `NO_CLUSTER`.
    of: Vec<u32>,
}

impl Simulation {
    /// Whether multi-rate stepping can serve this simulation: a drag model of independent
    /// particles, no friction.
    fn multi_rate_applies(&self) -> bool {
        self.drag.name() == crate::hydro::Hydrodynamics::FreeDraining.name()
            && self.settings.friction_coefficient == 0.0
    }

    /// Whether some particles are not beads (a cell's).
    fn has_bodies(&self) -> bool {
        self.columns.bead.iter().any(|&b| !b)
    }

    /// The body of each species, for the clusters: a species of beads belongs to none
    /// (`NO_CLUSTER`); each cell's species (its nodes', its inner particle's) to the cell,
    /// named by its first species.
    fn body_of_species(&self) -> Vec<u32> {
        let mut body: Vec<u32> = (self.species.iter().enumerate())
            .map(|(k, s)| if s.bead { NO_CLUSTER } else { k as u32 })
            .collect();
        for record in self.state.bodies.iter().filter(|b| b.present()) {
            let first = record.first_species;
            for k in first..first + record.species {
                if let Some(b) = body.get_mut(k as usize) {
                    *b = first;
                }
            }
        }
        body
    }

    /// The links that join every particle of a body to its body's first particle, and the
    /// node and bead of every adhesive bond: a cell moves as one, and with what it holds.
    fn body_links(&self) -> Vec<(usize, usize)> {
        let body = self.body_of_species();
        let mut first = vec![usize::MAX; self.species.len()];
        let mut links = Vec::new();
        for (i, &k) in self.state.species_of.iter().enumerate() {
            let b = body[k as usize];
            if b == NO_CLUSTER {
                continue;
            }
            match first[b as usize] {
                usize::MAX => first[b as usize] = i,
                f => links.push((f, i)),
            }
        }
        let ids = &self.state.ids;
        links.extend(self.state.adhesion_bonds.iter().filter_map(|bond| {
            Some((
                ids.binary_search(&bond.node).ok()?,
                ids.binary_search(&bond.bead).ok()?,
            ))
        }));
        links
    }

    /// One accepted outer step of multi-rate stepping (a global step where it does not apply).
    pub(super) fn step_multirate(&mut self, t_limit: f64) -> Result<(), DynamicsError> {
        if !self.multi_rate_applies() {
            return self.step_overdamped(t_limit);
        }
        self.evaluate()?;
        let t0 = Instant::now();
        loop {
            let (dt, truncated) = self.next_dt(t_limit);
            let mut delta = std::mem::take(&mut self.delta);
            let trial = self.trial(dt, &mut delta);
            let near = matches!(
                trial.1,
                StepLimit::NeighbourApproach | StepLimit::BeadOverlap | StepLimit::WallOverlap
            ) || self.has_bodies();
            let mut limit = trial;
            if near && trial.0 > CLUSTER_THRESHOLD {
                let plain = delta.clone();
                if let Some((r, logs)) = self.advance_clusters(dt, &mut delta)? {
                    if r.0 <= 1.0 {
                        self.state.multi_rate_steps += 1;
                        for (k, log) in logs {
                            self.state.bodies[k].contact = log;
                        }
                        self.accept(delta, dt, truncated, t_limit, r);
                        break;
                    }
                    if trial.0 > 1.0 {
                        limit = r;
                    } else {
                        delta = plain;
                    }
                }
            }
            if limit.0 <= 1.0 {
                self.accept(delta, dt, truncated, t_limit, limit);
                break;
            }
            self.delta = delta;
            self.reject(dt, limit.0, limit.1)?;
        }
        self.remove_washed_out();
        self.times.integrate_s += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// What a near criterion limits in the trial `delta` (m): the pairs whose approach or
    /// overlap reaches `CLUSTER_THRESHOLD` of its limit (by index into the watched pairs),
    /// their particles, those that would sink into a wall and every particle of a cell (the
    /// stiff, fast part of the system: cells always take inner steps), and each particle's
    /// worst ratio.
    fn near_limited(&self, delta: &[DVec3]) -> Limited {
        let n = self.state.pos.len();
        let closing = self.closing.closing_pairs();
        let mut limited = Limited {
            bead: vec![false; n],
            pair: vec![false; self.pairs.len()],
            ratio: vec![0.0; n],
        };
        for (k, &(i, j)) in self.pairs.iter().enumerate() {
            let (iu, ju) = (i as usize, j as usize);
            let (approach, overlap) = self.pair_ratio(iu, ju, delta, &closing);
            let r = approach.max(overlap);
            limited.ratio[iu] = limited.ratio[iu].max(r);
            limited.ratio[ju] = limited.ratio[ju].max(r);
            limited.pair[k] = r > CLUSTER_THRESHOLD;
        }
        for (i, r) in limited.ratio.iter_mut().enumerate() {
            *r = r.max(self.wall_gate(i, delta));
        }
        let beads = &self.columns.bead;
        for ((b, r), &bead) in limited.bead.iter_mut().zip(&limited.ratio).zip(beads) {
            *b = *r > CLUSTER_THRESHOLD || !bead;
        }
        limited
    }

    /// The clusters of the `limited` beads with their near neighbours (closer than
    /// `dynamics.near_cutoff` radii) and every bead in contact with one of those through a
    /// line of touching beads (a chain moves as one), and the whole of every cell one of them
    /// belongs to with the beads it is bonded to: joined along their limited pairs, the pairs
    /// closer than that and the cells.
    fn clusters_of(&self, limited: &Limited) -> Clusters {
        let n = limited.bead.len();
        let (pos, radius) = (&self.state.pos, &self.columns.radius);
        let (near, columns) = (self.settings.near_cutoff, &self.columns);
        let close = |i: usize, j: usize| {
            (pos[i] - pos[j]).length_squared() < (near * columns.pair_scale(i, j)).powi(2)
        };
        let touching = |i: usize, j: usize| {
            (pos[i] - pos[j]).length() < (1.0 + TOUCHING_GAP) * (radius[i] + radius[j])
        };
        let mut seed = limited.bead.clone();
        let mut contact: Vec<usize> = (0..n).collect();
        for &(i, j) in &self.pairs {
            let (iu, ju) = (i as usize, j as usize);
            if (limited.bead[iu] || limited.bead[ju]) && close(iu, ju) {
                seed[iu] = true;
                seed[ju] = true;
            }
            if touching(iu, ju) {
                union(&mut contact, iu, ju);
            }
        }
        let bodies = self.body_links();
        for &(i, j) in &bodies {
            union(&mut contact, i, j);
        }
        let mut seeded = vec![false; n];
        for i in (0..n).filter(|&i| seed[i]) {
            seeded[find(&mut contact, i)] = true;
        }
        let member: Vec<bool> = (0..n).map(|i| seeded[find(&mut contact, i)]).collect();
        let mut parent: Vec<usize> = (0..n).collect();
        for (k, &(i, j)) in self.pairs.iter().enumerate() {
            let (iu, ju) = (i as usize, j as usize);
            if member[iu] && member[ju] && (limited.pair[k] || close(iu, ju)) {
                union(&mut parent, iu, ju);
            }
        }
        for &(i, j) in &bodies {
            union(&mut parent, i, j);
        }
        let mut clusters = Clusters {
            of: vec![NO_CLUSTER; n],
            ..Clusters::default()
        };
        let mut root_cluster = vec![NO_CLUSTER; n];
        for i in (0..n).filter(|&i| member[i]) {
            let root = find(&mut parent, i);
            if root_cluster[root] == NO_CLUSTER {
                root_cluster[root] = clusters.members.len() as u32;
                clusters.members.push(Vec::new());
                clusters.ratio.push(0.0);
            }
            let c = root_cluster[root] as usize;
            clusters.members[c].push(i);
            clusters.ratio[c] = clusters.ratio[c].max(limited.ratio[i]);
            clusters.of[i] = c as u32;
        }
        clusters
    }

    /// The overlap gate of particle `i` with a wall under the trial displacement `delta` (m).
    fn wall_gate(&self, i: usize, delta: &[DVec3]) -> f64 {
        let (a, p) = (self.columns.radius[i], self.state.pos[i]);
        let allowed = (self.settings.max_overlap * a).max(self.walls.overlap(a, p));
        super::beyond(self.walls.overlap(a, p + delta[i]), allowed)
    }

    /// Advances each cluster of the trial `delta` (m) over the outer step `dt` (s) in inner
    /// steps and writes its members' displacements into `delta`. Where a pair between a
    /// cluster and the rest then exceeds its limit, its beads join the clusters and they are
    /// advanced again (at most `CLUSTER_ROUNDS` times). Returns the step ratio of the combined
    /// displacements by every criterion except those the inner steps kept, with the cells'
    /// contact logs; `None` (and `delta` untouched) where the first round's one cluster holds
    /// every particle, so that the outer step is a global one.
    fn advance_clusters(
        &mut self,
        dt: f64,
        delta: &mut [DVec3],
    ) -> Result<Option<Combined>, DynamicsError> {
        const CLUSTER_ROUNDS: usize = 3;
        let mut limited = self.near_limited(delta);
        let mut worst = (0.0, StepLimit::None);
        let mut logs = Vec::new();
        // The end positions of each cluster advanced so far, by its members: a cluster that a
        // later round leaves as it was is not advanced again.
        let mut advanced: HashMap<Vec<usize>, Advanced> = HashMap::new();
        for round in 0..CLUSTER_ROUNDS {
            let clusters = self.clusters_of(&limited);
            let everything = |m: &Vec<usize>| m.len() == self.state.pos.len();
            if round == 0 && clusters.members.first().is_some_and(everything) {
                // One cluster of every particle: its inner steps would be the global step.
                return Ok(None);
            }
            if let Some(why) = self.advance_new_clusters(&clusters, &mut advanced, dt)? {
                return Ok(Some(((4.0, why), Vec::new())));
            }
            for members in &clusters.members {
                for (p, &i) in advanced[members].pos.iter().zip(members) {
                    delta[i] = *p - self.state.pos[i];
                }
            }
            logs = (clusters.members.iter())
                .flat_map(|members| advanced[members].logs.iter().cloned())
                .collect();
            let crossing;
            // Every criterion except the pairs inside one cluster and the force terms' own
            // limits on its members, which its inner steps kept.
            let of = &clusters.of;
            let kept: Vec<bool> = of.iter().map(|&c| c != NO_CLUSTER).collect();
            (worst, crossing) =
                self.ratio_except(delta, |i, j| of[i] != NO_CLUSTER && of[i] == of[j], &kept);
            if crossing.is_empty() || worst.0 <= 1.0 {
                break;
            }
            for k in crossing {
                let (i, j) = self.pairs[k];
                limited.pair[k] = true;
                limited.bead[i as usize] = true;
                limited.bead[j as usize] = true;
            }
        }
        Ok(Some((worst, logs)))
    }

    /// Advances the clusters of `clusters` not yet in `advanced` over the outer step `dt` (s),
    /// in parallel, and adds them there; the criterion that failed where one could not be.
    fn advance_new_clusters(
        &mut self,
        clusters: &Clusters,
        advanced: &mut HashMap<Vec<usize>, Advanced>,
        dt: f64,
    ) -> Result<Option<StepLimit>, DynamicsError> {
        let todo: Vec<usize> = (0..clusters.members.len())
            .filter(|&c| !advanced.contains_key(&clusters.members[c]))
            .collect();
        let results: Vec<_> = (todo.par_iter())
            .map(|&c| self.advance_cluster(&clusters.members[c], dt, clusters.ratio[c]))
            .collect();
        for (c, result) in todo.into_iter().zip(results) {
            match result? {
                Ok(done) => {
                    self.state.inner_steps += done.steps;
                    advanced.insert(clusters.members[c].clone(), done);
                }
                Err(why) => return Ok(Some(why)),
            }
        }
        Ok(None)
    }

    /// Advances the cluster `members` over the outer step `dt` (s) in inner steps (the first
    /// shrunk by the trial's `ratio`), logging the contacts of its cells after each: its end
    /// (positions, inner steps, the cells' contact logs), or the criterion that failed where
    /// the inner steps fell below `dynamics.dt_min_s`.
    fn advance_cluster(
        &self,
        members: &[usize],
        dt: f64,
        ratio: f64,
    ) -> Result<Result<Advanced, StepLimit>, DynamicsError> {
        let mut sub = self.cluster_simulation(members, dt, ratio)?;
        let t_end = self.state.time_s + dt;
        let carries = |b: &super::bodies::BodyRecord, ids: &[u32]| {
            b.present() && ids.binary_search(&b.first_id).is_ok()
        };
        let logged = (sub.state.bodies.iter()).any(|b| carries(b, &sub.state.ids));
        while sub.state.time_s < t_end {
            match sub.step(t_end) {
                Ok(()) => {}
                Err(DynamicsError::StepTooSmall { why, .. }) => return Ok(Err(why)),
                Err(e) => return Err(e),
            }
            if logged {
                sub.log_contacts();
            }
        }
        let logs = (sub.state.bodies.iter().enumerate())
            .filter(|(_, b)| carries(b, &sub.state.ids))
            .map(|(k, b)| (k, b.contact.clone()))
            .collect();
        Ok(Ok(Advanced {
            pos: sub.state.pos,
            steps: sub.state.steps,
            logs,
        }))
    }

    /// The simulation of a cluster's `members` at the start of an outer step of `dt` (s), whose
    /// trial exceeded its limits by `ratio`: the members with their stable ids and moments,
    /// the magnet, the flow, the walls, a copy of every force term (a term acts on the members
    /// it finds by id: a cell's bonds and membrane, the adhesive bonds among them, obstacles);
    /// the field of the other beads at each member (the evaluation's beads'
    /// field less the members' own) added to the magnet's; their force on each member (the
    /// evaluation's total less the cluster's own) as a constant force. Its first inner step is
    /// the outer one shrunk as a rejection would shrink it; none is longer than the outer one.
    fn cluster_simulation(
        &self,
        members: &[usize],
        dt: f64,
        ratio: f64,
    ) -> Result<Simulation, DynamicsError> {
        let s = &self.state;
        let pos: Vec<DVec3> = members.iter().map(|&i| s.pos[i]).collect();
        let moment: Vec<DVec3> = members.iter().map(|&i| s.moment[i]).collect();
        let species_of = members.iter().map(|&i| s.species_of[i]).collect();
        let mut settings = self.settings.clone();
        settings.stepping = Stepping::Global;
        settings.dt_max_s = dt;
        settings.dt_initial_s = (dt * (0.7 / ratio).clamp(0.05, 0.7)).max(settings.dt_min_s);
        let mut sub = Simulation::new(
            self.magnet.clone(),
            self.flow.clone(),
            self.walls,
            f64::INFINITY,
            self.species.clone(),
            species_of,
            DipoleSettings::default(),
            self.induction,
            settings,
            pos,
        );
        sub.state.time_s = s.time_s;
        sub.state.moment_time_s = s.time_s;
        sub.state.ids = members.iter().map(|&i| s.ids[i]).collect();
        sub.state.adhesion_bonds = (s.adhesion_bonds.iter())
            .filter(|b| sub.state.ids.binary_search(&b.node).is_ok())
            .copied()
            .collect();
        sub.terms = self.terms.clone();
        // The cells' records (without their tracks), for their contact logs.
        sub.state.bodies = s.bodies.iter().map(|b| b.without_track()).collect();
        sub.dipoles = AutoSolver::pinned(DipoleSolver::Pairs(PairSum::new(MU0_OVER_4PI)));
        sub.refresh_columns();
        sub.find_pairs();
        let mut own = Vec::new();
        let mut near = PairSum::new(MU0_OVER_4PI);
        near.set_pairs(&sub.pairs);
        near.field(&sub.state.pos, &moment, &mut own);
        sub.applied_extra = members
            .iter()
            .zip(&own)
            .map(|(&i, b)| self.eval.b_beads[i] - *b)
            .collect();
        sub.state.moment = moment;
        sub.evaluate()?;
        let frozen = members
            .iter()
            .enumerate()
            .map(|(k, &i)| (s.ids[i], self.eval.force[i] - sub.eval.force[k]))
            .collect();
        sub.terms
            .push(Box::new(super::forces::External { forces: frozen }));
        Ok(sub)
    }
}
