//! Stage 4 (part) — hydrodynamics: the fluid velocity each particle sees and its friction
//! coefficient, from which the integrator takes the drag ζ(u − v).
//!
//! Two models, chosen by `fluid.hydrodynamics` (docs/HYDRODYNAMICS.md):
//! - [`FreeDraining`] (the paper's): every particle feels the undisturbed flow at its centre with
//!   its species' friction (6πηa for a bead), as if no other particle were there.
//! - [`posts::PostDrag`] (`"brinkman"`): the depth-averaged flow of the slit around the chains
//!   that span its height, each such chain a post with the drag of Tsay & Weinbaum (1991)
//!   ([`brinkman`]); beads of a post share its drag by the flow profile at their height, every
//!   other particle feels the disturbed flow at its centre.
//! - [`rpy_slit::RpySlit`] (`"rpy-slit"`): every bead's friction raised by both plates, and
//!   the flow that the other beads' forces drive at its centre by their pair mobility between
//!   the plates (the two plates' Rotne–Prager–Blake grand mobilities weighted by height):
//!   v = u + M·F.

pub mod brinkman;
pub mod posts;
#[cfg(test)]
mod reference_tests;
pub mod rpy;
pub mod rpy_slit;
pub mod stokes_reference;

use crate::fluid::Flow;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Which hydrodynamic model sets the particles' drag.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Hydrodynamics {
    /// Each particle in the undisturbed flow with its own Stokes friction (the paper).
    #[default]
    FreeDraining,
    /// Depth-averaged Brinkman flow around the chains that span the channel's height.
    Brinkman,
    /// Beads coupled by their mobility between the two plates (RPY with the plates' images).
    RpySlit,
}

impl Hydrodynamics {
    /// Name as written in a scenario.
    pub fn name(self) -> &'static str {
        match self {
            Hydrodynamics::FreeDraining => "free-draining",
            Hydrodynamics::Brinkman => "brinkman",
            Hydrodynamics::RpySlit => "rpy-slit",
        }
    }
}

/// What a drag model reads: the particles and their last step.
pub struct DragInput<'a> {
    /// Particle centres, m.
    pub pos: &'a [DVec3],
    /// Whether each particle is a bead (a cell's node is not).
    pub bead: &'a [bool],
    /// Radius of each particle, m.
    pub radius: &'a [f64],
    /// Pairs of particles within the watch cut-off (indices).
    pub pairs: &'a [(u32, u32)],
    /// Displacements of the last step attempt, m (empty at the start).
    pub last_delta: &'a [DVec3],
    /// Its step, s (0 at the start).
    pub last_dt_s: f64,
    /// The undisturbed flow.
    pub flow: &'a Flow,
}

/// A model of the drag: the fluid velocity at each particle and its friction coefficient.
pub trait DragModel: Send + Sync + std::fmt::Debug {
    /// The model's name as written in a scenario.
    fn name(&self) -> &'static str;
    /// Fills `fluid` (m/s) with the velocity each particle of `input` sees, and changes
    /// `friction` (N·s/m, the species' values on entry) where the model sets another.
    fn apply(&mut self, input: &DragInput<'_>, fluid: &mut Vec<DVec3>, friction: &mut [f64]);

    /// Adds to `fluid` (m/s, as [`DragModel::apply`] left it) the flow that the particles'
    /// forces drive at each other, `force` (N) being each one's force besides the drag at this
    /// state (what it exerts on the fluid), `friction` (N·s/m) the model's. Called once the
    /// forces of an evaluation are summed, before the velocities; models of independent
    /// particles add nothing.
    fn couple(
        &mut self,
        _input: &DragInput<'_>,
        _force: &[DVec3],
        _friction: &[f64],
        _fluid: &mut [DVec3],
    ) {
    }

    /// The drag (N) on each particle of `input` held at rest, `friction` (N·s/m) the species'
    /// values on entry: ζ_i·u_i of [`DragModel::apply`], unless the model couples the particles.
    fn held_drag(&mut self, input: &DragInput<'_>, friction: &mut [f64]) -> Vec<DVec3> {
        let mut fluid = Vec::new();
        self.apply(input, &mut fluid, friction);
        fluid
            .iter()
            .zip(friction.iter())
            .map(|(u, z)| *u * *z)
            .collect()
    }
}

/// The paper's model: the undisturbed flow at each centre, the species' friction.
#[derive(Clone, Copy, Debug, Default)]
pub struct FreeDraining;

impl DragModel for FreeDraining {
    fn name(&self) -> &'static str {
        Hydrodynamics::FreeDraining.name()
    }

    fn apply(&mut self, input: &DragInput<'_>, fluid: &mut Vec<DVec3>, _friction: &mut [f64]) {
        fluid.clear();
        fluid.extend(input.pos.iter().map(|p| input.flow.velocity(*p)));
    }
}

/// The drag model of `which` for a channel of height `height_m` (m) and fluid of viscosity
/// `viscosity` (Pa·s).
pub fn model(which: Hydrodynamics, viscosity: f64, height_m: f64) -> Box<dyn DragModel> {
    match which {
        Hydrodynamics::FreeDraining => Box::new(FreeDraining),
        Hydrodynamics::Brinkman => Box::new(posts::PostDrag::new(brinkman::Brinkman::new(
            viscosity, height_m,
        ))),
        Hydrodynamics::RpySlit => Box::new(rpy_slit::RpySlit::new(viscosity, height_m)),
    }
}
