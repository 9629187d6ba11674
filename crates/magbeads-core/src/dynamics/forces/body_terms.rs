//! The force terms of the bodies that joined a running simulation, kept by body so that a
//! departing body takes its bonds and membrane terms with it ([`crate::dynamics::bodies`]).

use super::{ForceInput, ForceOutput, ForceTerm};
use crate::dynamics::{DynamicsSettings, StepLimit};
use glam::DVec3;
use std::collections::BTreeMap;

/// The bonds and membrane terms of the bodies that joined, by body number.
#[derive(Clone, Debug, Default)]
pub struct BodyTerms {
    /// The terms of each body present.
    pub by_body: BTreeMap<u32, Vec<Box<dyn ForceTerm>>>,
    /// The bonds of each body present as pairs of stable ids (for drawing).
    pub bond_ids: BTreeMap<u32, Vec<(u32, u32)>>,
}

impl ForceTerm for BodyTerms {
    fn name(&self) -> &'static str {
        "joined bodies"
    }

    fn add(&mut self, input: &ForceInput<'_>, out: &mut ForceOutput<'_>) {
        for term in self.by_body.values_mut().flatten() {
            term.add(input, out);
        }
    }

    fn step_ratio(
        &self,
        pos: &[DVec3],
        ids: &[u32],
        delta: &[DVec3],
        radius: &[f64],
        settings: &DynamicsSettings,
    ) -> (f64, StepLimit) {
        self.by_body
            .values()
            .flatten()
            .map(|t| t.step_ratio(pos, ids, delta, radius, settings))
            .fold((0.0, StepLimit::None), |a, b| if b.0 > a.0 { b } else { a })
    }

    fn as_body_terms(&mut self) -> Option<&mut BodyTerms> {
        Some(self)
    }
}
