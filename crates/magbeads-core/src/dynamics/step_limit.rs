//! What limited or rejected a step of the overdamped integrator: one name per criterion of the
//! step control (docs/INTEGRATOR.md), written as the keys of `step_limiters` and
//! `step_rejections` in checkpoints and summaries.

use std::fmt;

/// A criterion of the step control.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StepLimit {
    /// Nothing limited the step (none taken yet).
    None,
    /// Two neighbours approached each other by more than their allowed fraction of the gap.
    NeighbourApproach,
    /// Two particles would overlap beyond `dynamics.max_overlap`.
    BeadOverlap,
    /// A particle moved more than `dynamics.max_displacement_m`.
    AbsoluteDisplacement,
    /// A particle would sink into a wall beyond `dynamics.max_overlap`.
    WallOverlap,
    /// A particle approached or entered a fixed obstacle (a held chain bead).
    ObstacleApproach,
    /// An adhesive bond's length changed by more than `dynamics.max_relative_displacement`.
    BondStretch,
    /// A membrane's area or volume left its linear prediction by too much.
    MembraneLinearity,
    /// A particle moved too far relative to the median particle.
    MedianDeviation,
    /// The implicit matrix was not positive definite.
    IndefiniteMatrix,
    /// The step reached `dynamics.dt_max_s`.
    MaxStep,
    /// The fixed step of the inertial integrator.
    InertialStep,
    /// Every step of the last 20 000 was within 10 times `dynamics.dt_min_s`.
    Stalled,
}

impl StepLimit {
    /// The criterion's name in outputs.
    pub fn name(self) -> &'static str {
        match self {
            StepLimit::None => "none",
            StepLimit::NeighbourApproach => "neighbour approach",
            StepLimit::BeadOverlap => "bead overlap",
            StepLimit::AbsoluteDisplacement => "absolute displacement",
            StepLimit::WallOverlap => "wall overlap",
            StepLimit::ObstacleApproach => "obstacle approach",
            StepLimit::BondStretch => "adhesive bond stretch",
            StepLimit::MembraneLinearity => "membrane linearity",
            StepLimit::MedianDeviation => "deviation from the median bead",
            StepLimit::IndefiniteMatrix => "indefinite implicit matrix",
            StepLimit::MaxStep => "dt_max_s",
            StepLimit::InertialStep => "inertial_dt_s",
            StepLimit::Stalled => {
                "stalled: every step of the last 20 000 was within 10 times dynamics.dt_min_s"
            }
        }
    }
}

impl fmt::Display for StepLimit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}
