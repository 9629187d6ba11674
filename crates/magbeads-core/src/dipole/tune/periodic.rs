//! The planners of the periodic [`P3m`]: the cheapest parameters that meet a target rms force
//! error, by the a priori estimates, the cost model and (from 2000 particles) timing, and the
//! same checked against a reference P3M tuned 30× tighter.

use super::{candidates, Tuned};
use crate::dipole::p3m::{P3m, P3mParams};
use crate::dipole::{rel_rms, DipoleOutput, RealKernel};
use glam::DVec3;

impl P3m {
    /// Tunes a solver for a target rms force error `accuracy` relative to the rms force of the
    /// configuration (`pos`, `mom`): the rms force is first estimated from a coarse evaluation
    /// (`P3m::rms_force`), then the candidates of [`candidates`] that meet
    /// `accuracy`·F_rms by the a priori estimate are ranked by cost and the cheapest few timed.
    /// Returns the solver and its estimated relative rms force error.
    pub fn tuned(
        prefactor: f64,
        lengths: DVec3,
        pos: &[DVec3],
        mom: &[DVec3],
        accuracy: f64,
    ) -> (P3m, f64) {
        let f_rms = P3m::rms_force(lengths, pos, mom);
        P3m::tuned_for(prefactor, lengths, pos, mom, accuracy, f_rms, true)
    }

    /// The rms force (prefactor 1) of the configuration from a coarse P3M at 1e-2 of the crude
    /// magnitude scale m²/n · (n/V)^{4/3}, or that scale where no candidate exists.
    fn rms_force(lengths: DVec3, pos: &[DVec3], mom: &[DVec3]) -> f64 {
        let n = pos.len();
        let m2: f64 = mom.iter().map(|m| m.length_squared()).sum();
        let volume = lengths.x * lengths.y * lengths.z;
        let crude = m2 / n as f64 * (n as f64 / volume).powf(4.0 / 3.0);
        match candidates(1e-2 * crude, m2, n, lengths).first() {
            Some(t) => {
                let mut out = DipoleOutput::default();
                let mut coarse = P3m::new(1.0, lengths, t.params);
                coarse.kernel = RealKernel::Mixed;
                coarse.compute(pos, mom, &mut out);
                (out.force.iter().map(|f| f.length_squared()).sum::<f64>() / n as f64).sqrt()
            }
            None => crude,
        }
    }

    /// [`P3m::tuned`] for a known rms force `f_rms` (prefactor 1); `timed` times the cheapest
    /// candidates (from 2000 particles), otherwise the cost model alone decides.
    fn tuned_for(
        prefactor: f64,
        lengths: DVec3,
        pos: &[DVec3],
        mom: &[DVec3],
        accuracy: f64,
        f_rms: f64,
        timed: bool,
    ) -> (P3m, f64) {
        let n = pos.len();
        let m2: f64 = mom.iter().map(|m| m.length_squared()).sum();
        let target = accuracy * f_rms;
        let mut best = candidates(target, m2, n, lengths);
        // Time the cheapest candidate of each cut-off (at most 5, and only those the cost model
        // puts within 3× of the cheapest) and keep the fastest.
        if timed && n >= 2000 && best.len() > 1 {
            let mut seen: Vec<f64> = Vec::new();
            let mut timings: Vec<(f64, Tuned)> = Vec::new();
            let mut out = DipoleOutput::default();
            let cheapest = best[0].cost;
            for t in &best {
                if seen.iter().any(|rc| (rc - t.params.r_cut).abs() < 1e-12)
                    || seen.len() >= 5
                    || t.cost > 3.0 * cheapest
                {
                    continue;
                }
                seen.push(t.params.r_cut);
                let mut solver = P3m::new(1.0, lengths, t.params);
                solver.kernel = RealKernel::for_accuracy(accuracy);
                let start = std::time::Instant::now();
                solver.compute(pos, mom, &mut out);
                timings.push((start.elapsed().as_secs_f64(), *t));
            }
            timings.sort_by(|a, b| a.0.total_cmp(&b.0));
            best = timings.into_iter().map(|(_, t)| t).collect();
        }
        let t = best.first().copied().unwrap_or(Tuned {
            params: P3mParams {
                mesh: [64, 64, 64],
                order: 7,
                alpha: 3.5 / (0.5 * lengths.min_element()),
                r_cut: 0.5 * lengths.min_element(),
            },
            estimated_error: f64::NAN,
            cost: 0.0,
        });
        let mut solver = P3m::new(prefactor, lengths, t.params);
        solver.kernel = RealKernel::for_accuracy(accuracy);
        (solver, t.estimated_error / f_rms)
    }

    /// [`P3m::tuned`], then checked: the forces are compared with a reference P3M tuned 30×
    /// tighter; while the measured error exceeds `accuracy`, the target is tightened by the
    /// excess (× 1.3) and the solver re-tuned (at most 4 rounds). Inhomogeneous (chained)
    /// systems are where the a priori estimate is too optimistic. Returns the solver, its a
    /// priori estimate and the error measured against the reference (both relative).
    pub fn tuned_checked(
        prefactor: f64,
        lengths: DVec3,
        pos: &[DVec3],
        mom: &[DVec3],
        accuracy: f64,
    ) -> (P3m, f64, f64) {
        let f_rms = P3m::rms_force(lengths, pos, mom);
        let reference = P3m::reference_forces(1.0, lengths, pos, mom, accuracy, f_rms);
        let mut target = accuracy;
        let mut out = DipoleOutput::default();
        let mut last = None;
        for _ in 0..4 {
            let (mut solver, estimate) =
                P3m::tuned_for(1.0, lengths, pos, mom, target, f_rms, true);
            solver.compute(pos, mom, &mut out);
            let measured = rel_rms(&out.force, &reference);
            // The reference itself errs by up to accuracy/30: keep 5 % of margin.
            let done = measured <= 0.95 * accuracy;
            last = Some((solver.params, estimate, measured));
            if done {
                break;
            }
            target *= 0.95 * accuracy / measured / 1.3;
        }
        let (params, estimate, measured) = last.expect("at least one round");
        let mut solver = P3m::new(prefactor, lengths, params);
        solver.kernel = RealKernel::for_accuracy(target);
        (solver, estimate, measured)
    }

    /// This solver's relative rms force error on (`pos`, `mom`) against a reference P3M tuned
    /// 30× tighter than `accuracy`, as [`P3m::tuned_checked`] measures it: for a plan reused
    /// without tuning.
    pub fn measured_error(&mut self, pos: &[DVec3], mom: &[DVec3], accuracy: f64) -> f64 {
        let f_rms = P3m::rms_force(self.lengths, pos, mom);
        let reference =
            P3m::reference_forces(self.prefactor, self.lengths, pos, mom, accuracy, f_rms);
        let mut out = DipoleOutput::default();
        self.compute(pos, mom, &mut out);
        rel_rms(&out.force, &reference)
    }

    /// Forces of a reference P3M tuned 30× tighter than `accuracy` by the cost model alone
    /// (its speed does not matter), for the rms force `f_rms` (prefactor 1).
    fn reference_forces(
        prefactor: f64,
        lengths: DVec3,
        pos: &[DVec3],
        mom: &[DVec3],
        accuracy: f64,
        f_rms: f64,
    ) -> Vec<DVec3> {
        let (mut reference, _) =
            P3m::tuned_for(prefactor, lengths, pos, mom, accuracy / 30.0, f_rms, false);
        let mut out = DipoleOutput::default();
        reference.compute(pos, mom, &mut out);
        out.force
    }
}
