//! The magnet's gradient force (m·∇)B on each induced moment.

use super::{ForceInput, ForceOutput, ForceTerm};

/// Gradient force of the applied field, N.
#[derive(Clone, Copy, Debug, Default)]
pub struct Gradient;

impl ForceTerm for Gradient {
    fn name(&self) -> &'static str {
        "gradient"
    }

    fn add(&mut self, input: &ForceInput<'_>, out: &mut ForceOutput<'_>) {
        for ((f, s), m) in out.force.iter_mut().zip(input.samples).zip(input.moment) {
            *f += s.gradient_force(*m);
        }
    }
}
