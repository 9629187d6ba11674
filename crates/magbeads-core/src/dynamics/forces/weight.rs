//! Gravity and buoyancy: the buoyant weight of each particle's species.

use super::{ForceInput, ForceOutput, ForceTerm};

/// The buoyant weight (ρ_p − ρ_f)·V·g of each particle's species, N.
#[derive(Clone, Copy, Debug, Default)]
pub struct Weight;

impl ForceTerm for Weight {
    fn name(&self) -> &'static str {
        "weight"
    }

    fn add(&mut self, input: &ForceInput<'_>, out: &mut ForceOutput<'_>) {
        for (f, k) in out.force.iter_mut().zip(input.species_of) {
            *f += input.species[*k as usize].weight_n;
        }
    }
}
