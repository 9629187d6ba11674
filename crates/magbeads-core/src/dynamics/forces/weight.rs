//! Gravity and buoyancy: the buoyant weight of a bead.

use super::{ForceInput, ForceOutput, ForceTerm};
use glam::DVec3;

/// A constant force on every particle, N (the buoyant weight (ρ_b − ρ_f)·V·g along −z).
#[derive(Clone, Copy, Debug)]
pub struct Weight(pub DVec3);

impl ForceTerm for Weight {
    fn name(&self) -> &'static str {
        "weight"
    }

    fn add(&mut self, _input: &ForceInput<'_>, out: &mut ForceOutput<'_>) {
        for f in out.force.iter_mut() {
            *f += self.0;
        }
    }
}
