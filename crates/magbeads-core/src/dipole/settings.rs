//! Settings of the dipolar solver of dynamic runs: which solver, its target accuracy and when it
//! is re-tuned (the scenario's `[dipoles]` table).

use serde::{Deserialize, Serialize};

/// Which dipolar solver a dynamic run uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum SolverChoice {
    /// Exact direct sum below [`super::auto::P3M_MIN_BEADS`] beads, open-boundary P3M above.
    #[default]
    Auto,
    /// Exact O(N²) direct sum.
    Direct,
    /// Open-boundary P3M tuned to `dipoles.accuracy`.
    P3m,
}

/// Dipolar solver settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DipoleSettings {
    /// Solver.
    pub solver: SolverChoice,
    /// Target rms force error of P3M relative to the rms dipolar force.
    pub accuracy: f64,
    /// Re-tune P3M when the bead count or an extent of the bounding box changes by this fraction.
    pub retune: f64,
}

impl Default for DipoleSettings {
    fn default() -> Self {
        DipoleSettings {
            solver: SolverChoice::Auto,
            accuracy: 1e-4,
            retune: 0.2,
        }
    }
}
