//! Prescribed forces on named particles (the optical tweezers pulling a cell's rim patches).

use super::{ForceInput, ForceOutput, ForceTerm};
use glam::DVec3;

/// A constant force (N) on each listed particle (by stable id).
#[derive(Clone, Debug, Default)]
pub struct External {
    /// (stable id, force in N).
    pub forces: Vec<(u32, DVec3)>,
}

impl ForceTerm for External {
    fn name(&self) -> &'static str {
        "external"
    }

    fn add(&mut self, input: &ForceInput<'_>, out: &mut ForceOutput<'_>) {
        for &(id, f) in &self.forces {
            if let Ok(i) = input.ids.binary_search(&id) {
                out.force[i] += f;
            }
        }
    }
}
