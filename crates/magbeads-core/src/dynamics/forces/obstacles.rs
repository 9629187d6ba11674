//! Fixed spheres (a chain held in place): a linear repulsive spring between each particle and
//! each sphere it overlaps, as the contacts between particles, and the reaction on each sphere
//! recorded for the caller (the force the particles put on it).

use super::Reaction;
use super::{ForceInput, ForceOutput, ForceTerm};
use crate::dynamics::near;
use crate::dynamics::species::pair_stiffness;
use crate::dynamics::{DynamicsSettings, StepLimit};
use glam::DVec3;

/// Spheres fixed in space and the forces on them of the last evaluation.
#[derive(Clone, Debug, Default)]
pub struct Obstacles {
    /// Centres, m.
    pub centres: Vec<DVec3>,
    /// Radius of every sphere, m.
    pub radius_m: f64,
    /// Contact stiffness of the spheres, N/m (combined with a particle's as between particles).
    pub stiffness_n_per_m: f64,
    /// Force of the particles on each sphere and the particles touching one, at the last
    /// evaluation (read through [`ForceTerm::reaction`]).
    pub last: Reaction,
}

impl ForceTerm for Obstacles {
    fn name(&self) -> &'static str {
        "obstacles"
    }

    fn add(&mut self, input: &ForceInput<'_>, out: &mut ForceOutput<'_>) {
        let mut reaction = vec![DVec3::ZERO; self.centres.len()];
        let mut touching = 0;
        for (i, &p) in input.pos.iter().enumerate() {
            let contact = input.radius[i] + self.radius_m;
            let mut touched = false;
            for (s, &c) in self.centres.iter().enumerate() {
                let r = p - c;
                if r.length_squared() >= contact * contact {
                    continue;
                }
                let k = pair_stiffness(input.stiffness[i], self.stiffness_n_per_m);
                let f = near::contact_force(k, r, contact);
                out.force[i] += f;
                out.diagonal[i] += near::contact_block(k, r);
                reaction[s] -= f;
                touched = true;
            }
            touching += usize::from(touched);
        }
        self.last = Reaction {
            force_n: reaction,
            touching,
        };
    }

    fn reaction(&self) -> Option<&Reaction> {
        Some(&self.last)
    }

    /// As between particles: a particle may close a fraction of its gap to a sphere per step
    /// (or a fraction of its radius), and an overlap may not grow beyond the contact model's
    /// limit (or beyond what it already was).
    fn step_ratio(
        &self,
        pos: &[DVec3],
        _ids: &[u32],
        delta: &[DVec3],
        radius: &[f64],
        settings: &DynamicsSettings,
    ) -> (f64, StepLimit) {
        let mut worst = 0.0f64;
        for (i, (&p, &d)) in pos.iter().zip(delta).enumerate() {
            let a = radius[i];
            let contact = a + self.radius_m;
            let reach = contact + d.length() + settings.max_gap_closure.max(1.0) * contact;
            for &c in &self.centres {
                let dist = (p - c).length();
                if dist > reach {
                    continue;
                }
                let gap = dist - contact;
                let limit =
                    (settings.max_gap_closure * gap).max(settings.max_relative_displacement * a);
                let approach = (dist - (p + d - c).length()).max(0.0);
                worst = worst.max(approach / limit);
                // A gate, as for bead pairs: a steady overlap under the limit sets no step.
                let overlap = contact - (p + d - c).length();
                worst = worst.max(crate::dynamics::beyond(
                    overlap,
                    (settings.max_overlap * a).max(-gap),
                ));
            }
        }
        (worst, StepLimit::ObstacleApproach)
    }
}
