//! The overdamped integrator: one linearly implicit (Rosenbrock–Euler) step
//! (I − dt/ζ·J) Δ = dt·v with the contacts that close during it, and the step control that
//! accepts, rejects and sizes it by the criteria of [`StepLimit`] (docs/INTEGRATOR.md).

use super::{beyond, friction, implicit, DynamicsError, Simulation, StepLimit};
use glam::DVec3;
use std::collections::HashSet;
use std::time::Instant;

/// Keeps in `worst` the larger of it and (`ratio`, `why`); the earlier one on a tie.
fn take_worse(worst: &mut (f64, StepLimit), ratio: f64, why: StepLimit) {
    if ratio > worst.0 {
        *worst = (ratio, why);
    }
}

/// The step ratio of a pair whose only force is its contact, centres `centres` apart (m),
/// moving by `relative` (m) against each other, touching at `contact` (m): its approach, and
/// its opening where it is closed, against `limit` (m); its slide across the line of centres
/// against `max_sliding` of their distance (the turn of the contact's normal). A gap that opens
/// changes no force and sets no limit.
fn contact_ratio(
    centres: DVec3,
    relative: DVec3,
    contact: f64,
    limit: f64,
    max_sliding: f64,
) -> f64 {
    let d = centres.length();
    let normal = centres / d;
    let along = relative.dot(normal);
    let slide = (relative - along * normal).length();
    let normal_move = if d < contact {
        along.abs()
    } else {
        (-along).max(0.0)
    };
    (normal_move / limit).max(slide / (max_sliding * d.max(contact)))
}

impl Simulation {
    /// How far a trial displacement `delta` goes beyond the step criteria: the largest ratio of
    /// a displacement to its limit (≤ 1 accepts), and which criterion it was.
    fn step_ratio(&mut self, delta: &[DVec3]) -> (f64, StepLimit) {
        self.ratio_except(delta, |_, _| false, &[]).0
    }

    /// The step ratio of `delta` (m) by every criterion, leaving out the watched pairs (i, j)
    /// for which `skip(i, j)` holds and the force terms' own limits on the particles marked
    /// in `kept` (empty: none), and the indices (into the watched pairs) of the other pairs
    /// beyond their limits.
    pub(super) fn ratio_except(
        &mut self,
        delta: &[DVec3],
        skip: impl Fn(usize, usize) -> bool,
        kept: &[bool],
    ) -> ((f64, StepLimit), Vec<usize>) {
        let closing = self.closing.closing_pairs();
        let mut worst = (0.0f64, StepLimit::None);
        let mut beyond = Vec::new();
        for (k, &(i, j)) in self.pairs.iter().enumerate() {
            let (iu, ju) = (i as usize, j as usize);
            if skip(iu, ju) {
                continue;
            }
            let (approach, overlap) = self.pair_ratio(iu, ju, delta, &closing);
            take_worse(&mut worst, approach, StepLimit::NeighbourApproach);
            take_worse(&mut worst, overlap, StepLimit::BeadOverlap);
            if approach.max(overlap) > 1.0 {
                beyond.push(k);
            }
        }
        let particles = self.particle_ratio(delta, kept);
        take_worse(&mut worst, particles.0, particles.1);
        (worst, beyond)
    }

    /// The step ratios of the pair (i, j) under the trial displacement `delta` (m), `closing`
    /// being the pairs whose contact closes in this step: its approach (or, for a pair without
    /// a dipolar force, its slide), and its overlap as a gate.
    pub(super) fn pair_ratio(
        &self,
        iu: usize,
        ju: usize,
        delta: &[DVec3],
        closing: &HashSet<(u32, u32)>,
    ) -> (f64, f64) {
        let (radius, magnetic) = (&self.columns.radius, &self.columns.magnetic);
        let (s, set) = (&self.state, &self.settings);
        let d = (s.pos[iu] - s.pos[ju]).length();
        // Lengths in units of the smaller radius; contact at the sum of the radii.
        let (a, contact) = (radius[iu].min(radius[ju]), radius[iu] + radius[ju]);
        // A pair whose contact closes in this step (solved with its spring) may close the
        // whole gap; others a fraction of it, so that a collision is approached and seen.
        let limit = if closing.contains(&(iu as u32, ju as u32)) {
            d - contact + (set.max_overlap + set.max_relative_displacement) * a
        } else {
            set.max_gap_closure * (d - contact)
        }
        .max(set.max_relative_displacement * a);
        let relative = delta[iu] - delta[ju];
        let approach = if magnetic[iu] && magnetic[ju] {
            // The dipolar force of the pair turns with its line of centres.
            relative.length() / limit
        } else {
            let centres = s.pos[iu] - s.pos[ju];
            contact_ratio(centres, relative, contact, limit, set.max_sliding)
        };
        // An overlap may not grow beyond the limit (or beyond what it already was). A gate,
        // not a measure of the step: an overlap held by a steady force is the same at every
        // dt, and as a ratio it would hold the step at its size however small.
        let overlap = contact - (s.pos[iu] + delta[iu] - s.pos[ju] - delta[ju]).length();
        let gate = beyond(overlap, (set.max_overlap * a).max(contact - d));
        (approach, gate)
    }

    /// The step ratio of the criteria of single particles under the trial displacement
    /// `delta` (m): absolute displacement, overlap with a wall, the force terms' own limits
    /// (judged as if the particles marked in `kept`, whose own steps kept them, stood still)
    /// and the motion relative to the median particle; the largest, and which criterion it was.
    pub(super) fn particle_ratio(&mut self, delta: &[DVec3], kept: &[bool]) -> (f64, StepLimit) {
        let radius = &self.columns.radius;
        let (s, set) = (&self.state, &self.settings);
        let mut worst = (0.0f64, StepLimit::None);
        for ((p, d), &a) in s.pos.iter().zip(delta).zip(radius) {
            let displacement = d.length() / set.max_displacement_m;
            take_worse(&mut worst, displacement, StepLimit::AbsoluteDisplacement);
            let allowed = (set.max_overlap * a).max(self.walls.overlap(a, *p));
            let wall = beyond(self.walls.overlap(a, *p + *d), allowed);
            take_worse(&mut worst, wall, StepLimit::WallOverlap);
        }
        let still: Vec<DVec3>;
        let term_delta = if kept.is_empty() {
            delta
        } else {
            still = (delta.iter().zip(kept))
                .map(|(d, &k)| if k { DVec3::ZERO } else { *d })
                .collect();
            &still
        };
        for term in &self.terms {
            let (ratio, why) = term.step_ratio(&s.pos, &s.ids, term_delta, radius, set);
            take_worse(&mut worst, ratio, why);
        }
        // Motion relative to the median bead (componentwise median of the displacements).
        if !delta.is_empty() {
            let mut median = DVec3::ZERO;
            for c in 0..3 {
                self.scratch.clear();
                self.scratch.extend(delta.iter().map(|d| d[c]));
                let mid = self.scratch.len() / 2;
                median[c] = *self.scratch.select_nth_unstable_by(mid, f64::total_cmp).1;
            }
            for (d, &a) in delta.iter().zip(radius) {
                let deviation = (*d - median).length() / (set.max_deviation * a);
                take_worse(&mut worst, deviation, StepLimit::MedianDeviation);
            }
        }
        worst
    }

    /// One accepted step of the overdamped, linearly implicit integrator.
    pub(super) fn step_overdamped(&mut self, t_limit: f64) -> Result<(), DynamicsError> {
        self.evaluate()?;
        let t0 = Instant::now();
        loop {
            let (dt, truncated) = self.next_dt(t_limit);
            let mut delta = std::mem::take(&mut self.delta);
            let (ratio, why) = self.trial(dt, &mut delta);
            if ratio <= 1.0 {
                self.accept(delta, dt, truncated, t_limit, (ratio, why));
                break;
            }
            self.delta = delta;
            self.reject(dt, ratio, why)?;
        }
        self.remove_washed_out();
        self.times.integrate_s += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// The step to try next (s), at most up to `t_limit` (s), and whether `t_limit` cut it.
    pub(super) fn next_dt(&self, t_limit: f64) -> (f64, bool) {
        let remaining = t_limit - self.state.time_s;
        let dt = self.state.dt_s.min(remaining);
        (dt, dt < self.state.dt_s)
    }

    /// Solves a trial step of `dt` (s) into `delta` (m) and returns its step ratio and what
    /// set it (an indefinite matrix rejects it with ratio 4).
    pub(super) fn trial(&mut self, dt: f64, delta: &mut Vec<DVec3>) -> (f64, StepLimit) {
        match self.solve_with_closing_contacts(dt, delta) {
            Ok(it) => {
                self.state.cg_iterations += it as u64;
                self.step_ratio(delta)
            }
            Err(_) => (4.0, StepLimit::IndefiniteMatrix),
        }
    }

    /// Takes the displacements `delta` (m) of a step of `dt` (s) (`truncated`: cut at
    /// `t_limit`, s) whose step ratio and limiter were `limit`, and proposes the next step.
    pub(super) fn accept(
        &mut self,
        delta: Vec<DVec3>,
        dt: f64,
        truncated: bool,
        t_limit: f64,
        (ratio, why): (f64, StepLimit),
    ) {
        let s = &mut self.state;
        for (p, d) in s.pos.iter_mut().zip(&delta) {
            *p += *d;
        }
        friction::advance(&self.contacts, &delta, &mut s.tangential_springs);
        s.time_s = if truncated { t_limit } else { s.time_s + dt };
        s.steps += 1;
        s.dt_range_s = [s.dt_range_s[0].min(dt), s.dt_range_s[1].max(dt)];
        let grow = (0.8 / ratio.max(1e-3)).clamp(0.2, 2.0);
        let proposal = (dt * grow).clamp(self.settings.dt_min_s, self.settings.dt_max_s);
        s.dt_s = if truncated {
            s.dt_s.max(proposal)
        } else {
            proposal
        };
        self.limiter = if s.dt_s >= self.settings.dt_max_s {
            StepLimit::MaxStep
        } else {
            why
        };
        *s.step_limiters
            .entry(self.limiter.name().to_string())
            .or_default() += 1;
        self.delta = delta;
    }

    /// Counts a rejected trial of `dt` (s) whose step ratio `ratio` criterion `why` set, and
    /// shrinks the step; fails when it falls below `dynamics.dt_min_s`.
    pub(super) fn reject(
        &mut self,
        dt: f64,
        ratio: f64,
        why: StepLimit,
    ) -> Result<(), DynamicsError> {
        self.state.rejected += 1;
        *self
            .state
            .step_rejections
            .entry(why.name().to_string())
            .or_default() += 1;
        self.state.dt_s = dt * (0.7 / ratio).clamp(0.05, 0.7);
        if self.state.dt_s < self.settings.dt_min_s {
            return Err(DynamicsError::StepTooSmall {
                dt_min: self.settings.dt_min_s,
                time: self.state.time_s,
                why,
            });
        }
        Ok(())
    }

    /// Solves the implicit system for the displacements of a step of `dt` (s) into `delta`,
    /// with the contacts that close during the step (an active set, at most
    /// `CLOSING_ITERATIONS` solves). Returns the CG iterations used.
    fn solve_with_closing_contacts(
        &mut self,
        dt: f64,
        delta: &mut Vec<DVec3>,
    ) -> Result<usize, implicit::NotPositiveDefinite> {
        const CLOSING_ITERATIONS: usize = 4;
        self.mobility.clear();
        self.mobility
            .extend(self.columns.friction.iter().map(|zeta| dt / zeta));
        let c = &self.mobility;
        self.closing.start(&self.jac);
        // The last trial's displacements, rescaled to this dt, start the iterative solver.
        delta.clear();
        if self.state.last_delta_dt_s > 0.0 {
            let scale = dt / self.state.last_delta_dt_s;
            delta.extend(self.state.last_delta.iter().map(|d| *d * scale));
        }
        let mut iterations = 0;
        for _ in 0..CLOSING_ITERATIONS {
            self.rhs.clear();
            self.rhs.extend(self.eval.velocity.iter().map(|v| *v * dt));
            let pos = &self.state.pos;
            self.closing.apply(
                pos,
                &self.columns,
                &self.walls,
                c,
                &mut self.jac,
                &mut self.rhs,
            );
            friction::apply(&self.contacts, &mut self.jac, 1.0, c, &mut self.rhs);
            let solved =
                implicit::solve_blocks(&self.jac, c, &self.rhs, delta, &mut self.cg, 1e-10, 500);
            friction::apply(&self.contacts, &mut self.jac, -1.0, c, &mut self.rhs);
            match solved {
                Ok(it) => iterations += it,
                Err(e) => {
                    self.closing.restore(&mut self.jac);
                    return Err(e);
                }
            }
            let closing =
                self.closing
                    .update(pos, delta, &self.pairs, &self.walls, &self.columns.radius);
            let mu = self.settings.friction_coefficient;
            let sliding = friction::update(&mut self.contacts, delta, mu);
            if !closing && !sliding {
                break;
            }
        }
        self.closing.restore(&mut self.jac);
        self.state.last_delta.clear();
        self.state.last_delta.extend_from_slice(delta);
        self.state.last_delta_dt_s = dt;
        Ok(iterations)
    }
}

#[cfg(test)]
mod tests {
    use super::contact_ratio;
    use glam::DVec3;

    #[test]
    fn a_contact_pair_is_limited_by_its_approach_its_closed_opening_and_its_slide() {
        // Centres 2 µm apart along x, touching at 1.5 µm: a gap of 0.5 µm; limit 10 nm.
        let (centres, contact, limit, sliding) = (DVec3::new(2e-6, 0.0, 0.0), 1.5e-6, 1e-8, 0.05);
        let ratio = |relative: DVec3, contact: f64| {
            contact_ratio(centres, relative, contact, limit, sliding)
        };
        // Opening a gap sets no limit; approaching by half the limit is half of it.
        assert_eq!(ratio(DVec3::new(1e-6, 0.0, 0.0), contact), 0.0);
        assert!((ratio(DVec3::new(-5e-9, 0.0, 0.0), contact) - 0.5).abs() < 1e-12);
        // A closed contact (touching at 2.1 µm) is limited when it opens too.
        assert!((ratio(DVec3::new(1e-8, 0.0, 0.0), 2.1e-6) - 1.0).abs() < 1e-12);
        // Sliding across the line by 0.05 of the distance (0.1 µm) is the limit.
        assert!((ratio(DVec3::new(0.0, 1e-7, 0.0), contact) - 1.0).abs() < 1e-12);
    }
}
