//! Stage 4 — forces and integration: overdamped bead dynamics in physical time.
//!
//! Each step runs the stages in a fixed order, each with a timer: neighbours (Verlet list) →
//! fields (magnet + bias at every bead) → moments (mutual induction) → forces (the list of
//! [`forces::ForceTerm`]s: gradient, dipolar through the [`crate::dipole::DipoleSolver`], walls, optional
//! gravity, contacts) → drag (the velocity u + F/ζ) → integrate.
//!
//! Integrator (design note in `docs/INTEGRATOR.md`): inertialess v = u + F/ζ, advanced by a
//! linearly implicit (Rosenbrock–Euler) step (I − dt/ζ·J) Δ = dt·v, where J is the sparse Jacobian
//! of the stiff near field (contact springs, walls, and the dipolar forces, at fixed moments, of
//! the pairs in contact or stiff enough to matter at the proposed step); the rest is explicit.
//! The step size is
//! controlled by how fast the configuration changes — relative displacements of neighbours, the
//! motion relative to the median bead, the overlap — never by the common drift of the array.

pub mod adhesion;
pub mod bodies;
pub mod closing;
mod cluster;
pub mod forces;
pub mod friction;
pub mod implicit;
mod inertial;
pub mod magnetic;
pub mod multirate;
pub mod near;
pub mod neighbors;
mod overdamped;
pub mod particles;
pub mod placement;
#[cfg(test)]
mod sliding_tests;
mod sparse_cluster;
pub mod species;
mod step_limit;
#[cfg(test)]
mod tests;

use crate::dipole::{AutoSolver, DipoleOutput, DipoleSettings};
use crate::field::{FieldError, FieldSample, Magnet};
use crate::fluid::Flow;
use crate::moment::{Materials, MomentLaw};
use crate::mutual::{self, InductionError, InductionReport, InductionSettings};
use glam::DVec3;
use near::{Jacobian, Walls};
use serde::{Deserialize, Serialize};
use std::time::Instant;
pub use step_limit::StepLimit;

/// Settings of the integrator and the contact model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DynamicsSettings {
    /// Largest change per step of the distance vector of two neighbours, in bead radii.
    pub max_relative_displacement: f64,
    /// Largest fraction of the surface gap two beads may close in a step without touching.
    pub max_gap_closure: f64,
    /// Largest tangential slide per step of two neighbours without a dipolar force between
    /// them (a cell's node past a bead, nodes of two cells), as a fraction of their centre
    /// distance: the angle (rad) by which their line of centres may turn. Their approach is
    /// limited as any pair's.
    pub max_sliding: f64,
    /// Largest displacement per step of any bead relative to the median bead, in bead radii.
    pub max_deviation: f64,
    /// Largest absolute displacement per step, m (set by the mm scale of the magnet's field).
    pub max_displacement_m: f64,
    /// First step, s.
    pub dt_initial_s: f64,
    /// Smallest step before the run fails, s.
    pub dt_min_s: f64,
    /// Largest step, s.
    pub dt_max_s: f64,
    /// Normal stiffness of bead–bead and bead–wall contacts, N/m.
    #[serde(rename = "contact_stiffness_N_per_m")]
    pub contact_stiffness_n_per_m: f64,
    /// Largest allowed overlap after a step, in bead radii (a larger one rejects the step).
    pub max_overlap: f64,
    /// Pairs closer than this many radii are iterated together in mutual induction, between
    /// full field evaluations.
    pub near_cutoff: f64,
    /// Pairs closer than this many radii are watched for collisions.
    pub watch_cutoff: f64,
    /// Coulomb friction coefficient µ of bead–bead and bead–wall contacts (0: frictionless);
    /// the tangential spring stiffness is `contact_stiffness_N_per_m`.
    pub friction_coefficient: f64,
    /// Gravity and buoyancy along −z.
    pub gravity: bool,
    /// Which integrator advances the beads.
    pub integrator: Integrator,
    /// Fixed step of the inertial integrator, s (0: automatic, a tenth of the contact
    /// oscillation time √(m/k)).
    pub inertial_dt_s: f64,
    /// Yade-style local damping λ of the inertial integrator (0 ≤ λ < 1): each force component
    /// is reduced by λ|F| against the bead's velocity.
    pub local_damping: f64,
    /// One step for all particles, or multiple time stepping of the overdamped integrator.
    pub stepping: Stepping,
}

/// How the overdamped integrator shares its step among the particles.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Stepping {
    /// One step for all particles, set by the most limited one (the default).
    #[default]
    Global,
    /// An outer step for the whole system with the far field frozen over it; the clusters of
    /// particles whose near pairs limit it, and every cell, take inner steps of their own
    /// ([`multirate`]).
    MultiRate,
}

/// How the beads are advanced in time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Inertialess v = u + F/ζ, linearly implicit with adaptive steps (the default).
    #[default]
    Overdamped,
    /// Newton's equations with Stokes drag, leapfrog (velocity Verlet) with fixed steps of
    /// nanoseconds: for comparison with the overdamped model on short runs.
    Inertial,
}

impl Default for DynamicsSettings {
    fn default() -> Self {
        DynamicsSettings {
            max_relative_displacement: 0.02,
            max_gap_closure: 0.5,
            max_sliding: 0.05,
            max_deviation: 4.0,
            max_displacement_m: 20e-6,
            dt_initial_s: 1e-8,
            dt_min_s: 1e-13,
            dt_max_s: 0.02,
            contact_stiffness_n_per_m: 100.0,
            max_overlap: 0.01,
            near_cutoff: 4.0,
            watch_cutoff: 10.0,
            friction_coefficient: 0.0,
            gravity: false,
            integrator: Integrator::Overdamped,
            inertial_dt_s: 0.0,
            local_damping: 0.0,
            stepping: Stepping::Global,
        }
    }
}

/// The dynamic state: everything a checkpoint must hold to continue bit for bit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Simulated time, s.
    pub time_s: f64,
    /// Proposed next step, s.
    pub dt_s: f64,
    /// Stable particle ids (index at placement).
    pub ids: Vec<u32>,
    /// Species of each particle (index into `Simulation::species`).
    #[serde(default, rename = "species")]
    pub species_of: Vec<u32>,
    /// Particle centres (beads and cell nodes), m.
    pub pos: Vec<DVec3>,
    /// Particle moments, A·m² (zero for non-magnetic species; the warm start of the next
    /// mutual-induction solve).
    pub moment: Vec<DVec3>,
    /// Beads (particles of a bead species) that left through an open end so far.
    pub washed_out: usize,
    /// Accepted steps.
    pub steps: u64,
    /// Rejected step attempts.
    pub rejected: u64,
    /// Smallest and largest accepted step, s.
    pub dt_range_s: [f64; 2],
    /// Total mutual-induction iterations.
    pub induction_iterations: u64,
    /// Total conjugate-gradient iterations.
    pub cg_iterations: u64,
    /// Accepted outer steps in which clusters took inner steps (multi-rate stepping).
    #[serde(default)]
    pub multi_rate_steps: u64,
    /// Inner steps the clusters took, summed over the clusters (multi-rate stepping; also
    /// those of outer steps that were then rejected).
    #[serde(default)]
    pub inner_steps: u64,
    /// How many accepted steps each step criterion limited.
    #[serde(default)]
    pub step_limiters: std::collections::BTreeMap<String, u64>,
    /// How many rejected step attempts each criterion caused.
    #[serde(default)]
    pub step_rejections: std::collections::BTreeMap<String, u64>,
    /// Displacements of the last step attempt, m (the iterative solver's starting guess).
    #[serde(default)]
    pub last_delta: Vec<DVec3>,
    /// Step size of `last_delta`, s.
    #[serde(default)]
    pub last_delta_dt_s: f64,
    /// Bead velocities of the inertial integrator half a step back, m/s (empty otherwise).
    #[serde(default)]
    pub velocity: Vec<DVec3>,
    /// Tangential springs of the frictional contacts after the last step, sorted by key.
    #[serde(default)]
    pub tangential_springs: Vec<friction::Spring>,
    /// Rate of change of the moments between the last two solves, A·m²/s (warm start).
    #[serde(default)]
    pub moment_rate: Vec<DVec3>,
    /// Time of the last moment solve, s.
    #[serde(default)]
    pub moment_time_s: f64,
    /// Stable id the next particle to join gets (0: above the largest present).
    #[serde(default)]
    pub next_id: u32,
    /// The bodies that joined while the run went on, present or gone ([`bodies`]).
    #[serde(default)]
    pub bodies: Vec<bodies::BodyRecord>,
    /// The inflow and outflow planes of arriving cells, y in m, once fixed (at the first
    /// arrival).
    #[serde(default)]
    pub traffic_planes_y_m: Option<[f64; 2]>,
    /// The beads' array when the first cell arrived.
    #[serde(default)]
    pub array_at_first_arrival: Option<bodies::ArraySnapshot>,
    /// Adhesive bonds between cell nodes and beads, sorted.
    #[serde(default)]
    pub adhesion_bonds: Vec<adhesion::AdhesionBond>,
    /// Time of the last update of the adhesive bonds, s.
    #[serde(default)]
    pub adhesion_time_s: f64,
    /// Every tuning of P3M so far, with its measured errors (none while the direct sum runs).
    #[serde(default)]
    pub dipole_tunings: Vec<crate::dipole::auto::TuningRecord>,
    /// The open P3M solver as it stands (`None` with the direct sum), in checkpoints only:
    /// written by [`Simulation::checkpoint_state`], taken out again when a run resumes
    /// ([`crate::dipole::auto::AutoSolver::restore`]).
    #[serde(default)]
    pub dipole_solver: Option<crate::dipole::auto::SavedSolver>,
}

impl State {
    /// The state of particles at `pos` (m) of species `species_of` at time 0, with the first
    /// step `dt_s` (s): stable ids 0..n, zero moments, nothing counted yet.
    fn initial(species_of: Vec<u32>, pos: Vec<DVec3>, dt_s: f64) -> State {
        let n = pos.len();
        assert_eq!(species_of.len(), n, "one species per particle");
        State {
            time_s: 0.0,
            dt_s,
            ids: (0..n as u32).collect(),
            species_of,
            pos,
            moment: vec![DVec3::ZERO; n],
            washed_out: 0,
            steps: 0,
            rejected: 0,
            dt_range_s: [f64::INFINITY, 0.0],
            induction_iterations: 0,
            cg_iterations: 0,
            multi_rate_steps: 0,
            inner_steps: 0,
            step_limiters: Default::default(),
            step_rejections: Default::default(),
            last_delta: Vec::new(),
            last_delta_dt_s: 0.0,
            velocity: Vec::new(),
            tangential_springs: Vec::new(),
            moment_rate: Vec::new(),
            moment_time_s: 0.0,
            next_id: n as u32,
            bodies: Vec::new(),
            traffic_planes_y_m: None,
            array_at_first_arrival: None,
            adhesion_bonds: Vec::new(),
            adhesion_time_s: 0.0,
            dipole_tunings: Vec::new(),
            dipole_solver: None,
        }
    }
    /// Keeps the particles whose entry of `keep` is true, in order, with their moments, ids,
    /// species and velocities; forgets what the last step attempt knew of the others (its
    /// displacements, the moments' rate of change).
    pub(crate) fn retain_particles(&mut self, keep: &[bool]) {
        let mut it = keep.iter();
        self.pos.retain(|_| *it.next().unwrap());
        let mut it = keep.iter();
        self.moment.retain(|_| *it.next().unwrap());
        let mut it = keep.iter();
        self.ids.retain(|_| *it.next().unwrap());
        let mut it = keep.iter();
        self.species_of.retain(|_| *it.next().unwrap());
        if self.velocity.len() == keep.len() {
            let mut it = keep.iter();
            self.velocity.retain(|_| *it.next().unwrap());
        }
        self.last_delta.clear();
        self.last_delta_dt_s = 0.0;
        self.moment_rate.clear();
    }
}

/// Wall-clock seconds spent in each stage.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StageTimes {
    /// Choosing the dipolar solver, tuning P3M and checking it against the direct sum.
    pub dipole_tuning_s: f64,
    /// Cell list.
    pub neighbors_s: f64,
    /// The drag model (fluid velocity and friction at each particle).
    pub drag_s: f64,
    /// Magnet field at the beads.
    pub fields_s: f64,
    /// Mutual induction (with the dipolar forces of its last full evaluation).
    pub moments_s: f64,
    /// Dipolar forces when mutual induction did not compute them, the other forces, Jacobian.
    pub forces_s: f64,
    /// Linear solves and step control.
    pub integrate_s: f64,
}

/// Why a run cannot go on.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DynamicsError {
    /// A bead reached a singular point of the magnet's field.
    #[error(transparent)]
    Field(#[from] FieldError),
    /// Mutual induction diverged.
    #[error(transparent)]
    Induction(#[from] InductionError),
    /// A force or velocity came out non-finite (coincident beads, or an overflow).
    #[error("the {what} of bead {bead} is not finite at t = {time:e} s (coincident beads or an overflow of the field)")]
    NonFinite {
        /// Which quantity.
        what: &'static str,
        /// Stable id of the bead.
        bead: u32,
        /// Time, s.
        time: f64,
    },
    /// The step size fell below its minimum.
    #[error("the time step fell below dt_min_s = {dt_min:e} s at t = {time:e} s ({why})")]
    StepTooSmall {
        /// Minimum step, s.
        dt_min: f64,
        /// Time, s.
        time: f64,
        /// Which criterion kept failing.
        why: StepLimit,
    },
}

/// A limit as a gate for the step control: `value / allowed` where the value exceeds what is
/// allowed (the step is rejected), and 0 where it does not (the limit then does not set the step).
pub(crate) fn beyond(value: f64, allowed: f64) -> f64 {
    if value > allowed {
        value / allowed
    } else {
        0.0
    }
}

/// Per-bead results of the last force evaluation.
#[derive(Clone, Debug, Default)]
pub struct Evaluation {
    /// Magnet field samples.
    pub samples: Vec<FieldSample>,
    /// Applied field at each bead, T.
    pub b_ext: Vec<DVec3>,
    /// Beads' field at each bead, T.
    pub b_beads: Vec<DVec3>,
    /// Dipolar solver output.
    pub dipoles: DipoleOutput,
    /// Total force except drag, N.
    pub force: Vec<DVec3>,
    /// Fluid velocity each particle sees (the drag model's), m/s.
    pub fluid: Vec<DVec3>,
    /// Velocity u + F/ζ, m/s.
    pub velocity: Vec<DVec3>,
    /// Last mutual-induction report.
    pub induction: InductionReport,
}

/// Everything a step needs besides the state.
pub struct Simulation {
    /// Magnet with the current phase's bias.
    pub magnet: Magnet,
    /// Flow.
    pub flow: Flow,
    /// The drag model: the fluid velocity each particle sees and its friction.
    pub drag: Box<dyn crate::hydro::DragModel>,
    /// Channel walls.
    pub walls: Walls,
    /// Half length of the channel (open ends at y = ±half_length), m.
    pub half_length: f64,
    /// The species of the particles (`State::species` indexes this table).
    pub species: Vec<species::Species>,
    /// The force terms, run in this order by [`Simulation::evaluate`].
    pub terms: Vec<Box<dyn forces::ForceTerm>>,
    /// The dipolar solver, chosen and tuned from its settings at every evaluation.
    pub dipoles: AutoSolver,
    /// Mutual induction settings.
    pub induction: InductionSettings,
    /// Integrator settings.
    pub settings: DynamicsSettings,
    /// The dynamic state.
    pub state: State,
    /// Timers.
    pub times: StageTimes,
    /// Last evaluation.
    pub eval: Evaluation,
    /// Pairs within the watch cut-off of the last evaluation.
    pub pairs: Vec<(u32, u32)>,
    /// The step criterion that limited the last accepted step.
    pub limiter: StepLimit,
    verlet: neighbors::VerletList,
    columns: species::Columns,
    laws: Vec<MomentLaw>,
    mobility: Vec<f64>,
    jac: Jacobian,
    pair_blocks: forces::PairBlocks,
    rhs: Vec<DVec3>,
    delta: Vec<DVec3>,
    cg: implicit::CgWorkspace,
    closing: closing::ClosingSet,
    contacts: Vec<friction::Contact>,
    near_pairs: Vec<(u32, u32)>,
    moment_before: Vec<DVec3>,
    induction_ws: mutual::InductionWorkspace,
    magnetic: magnetic::MagneticSubset,
    /// Per-bead scratch: displacement components in the step control.
    scratch: Vec<f64>,
    /// A field added to the magnet's at each particle, T (empty: none): the frozen field of
    /// the beads outside a cluster that takes inner steps.
    applied_extra: Vec<DVec3>,
}

/// The [`forces::ForceInput`] of simulation `$sim` at state `$s` with evaluation `$e` (a macro,
/// so that it borrows the fields it reads and leaves the force terms free to borrow mutably).
macro_rules! force_input {
    ($sim:expr, $s:expr, $e:expr) => {
        forces::ForceInput {
            pos: &$s.pos,
            ids: &$s.ids,
            moment: &$s.moment,
            samples: &$e.samples,
            dipoles: &$e.dipoles,
            pairs: &$sim.pairs,
            walls: &$sim.walls,
            species_of: &$s.species_of,
            species: &$sim.species,
            radius: &$sim.columns.radius,
            friction: &$sim.columns.friction,
            stiffness: &$sim.columns.stiffness,
            dt: $s.dt_s,
            settings: &$sim.settings,
            springs: &$s.tangential_springs,
            adhesion_bonds: &$s.adhesion_bonds,
        }
    };
}

/// The drag model's input at the simulation's state.
macro_rules! drag_input {
    ($sim:expr) => {
        crate::hydro::DragInput {
            pos: &$sim.state.pos,
            bead: &$sim.columns.bead,
            radius: &$sim.columns.radius,
            pairs: &$sim.pairs,
            last_delta: &$sim.state.last_delta,
            last_dt_s: $sim.state.last_delta_dt_s,
            flow: &$sim.flow,
        }
    };
}

impl Simulation {
    /// A simulation of particles at `pos` (m) of species `species_of` (indices into `species`) at
    /// time 0.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        magnet: Magnet,
        flow: Flow,
        walls: Walls,
        half_length: f64,
        species: Vec<species::Species>,
        species_of: Vec<u32>,
        dipoles: DipoleSettings,
        induction: InductionSettings,
        settings: DynamicsSettings,
        pos: Vec<DVec3>,
    ) -> Simulation {
        let state = State::initial(species_of, pos, settings.dt_initial_s);
        Simulation {
            magnet,
            flow,
            drag: Box::new(crate::hydro::FreeDraining),
            walls,
            half_length,
            species,
            terms: forces::standard_terms(),
            dipoles: AutoSolver::new(dipoles),
            induction,
            settings,
            state,
            times: StageTimes::default(),
            eval: Evaluation::default(),
            pairs: Vec::new(),
            limiter: StepLimit::None,
            verlet: neighbors::VerletList::default(),
            columns: species::Columns::default(),
            laws: Vec::new(),
            mobility: Vec::new(),
            jac: Jacobian::default(),
            pair_blocks: forces::PairBlocks::default(),
            rhs: Vec::new(),
            delta: Vec::new(),
            cg: implicit::CgWorkspace::default(),
            closing: closing::ClosingSet::default(),
            contacts: Vec::new(),
            near_pairs: Vec::new(),
            moment_before: Vec::new(),
            induction_ws: mutual::InductionWorkspace::default(),
            magnetic: magnetic::MagneticSubset::default(),
            scratch: Vec::new(),
            applied_extra: Vec::new(),
        }
    }

    /// Radius of particle `i`, m.
    pub fn radius_of(&self, i: usize) -> f64 {
        self.species[self.state.species_of[i] as usize].radius_m
    }

    /// Drag on particle `i` at the last evaluation, N: ζ_i·(u_i − v_i) with the drag model's
    /// fluid velocity and friction.
    pub fn drag_on(&self, i: usize) -> DVec3 {
        (self.eval.fluid[i] - self.eval.velocity[i]) * self.columns.friction[i]
    }

    /// Refreshes the per-particle columns and the moment laws from the species table.
    fn refresh_columns(&mut self) {
        self.columns.refresh(&self.species, &self.state.species_of);
        self.laws.clear();
        self.laws.extend(self.species.iter().map(|s| s.law));
    }

    /// Chooses the dipolar solver and (re-)tunes it when the system changed (see
    /// [`AutoSolver::update`]), with the moments of the applied field to tune P3M on.
    fn choose_solver(&mut self) {
        let (magnet, laws, s) = (&self.magnet, &self.laws, &self.state);
        let sub = &mut self.magnetic;
        let (pos, species_of) = if sub.active {
            sub.gather_positions(&s.pos);
            (&sub.pos, &sub.species_of)
        } else {
            (&s.pos, &s.species_of)
        };
        let applied_moments = || {
            let materials = Materials { laws, species_of };
            pos.iter()
                .enumerate()
                .map(|(i, p)| {
                    magnet
                        .field(*p)
                        .map(|f| materials.moment(i, f.b))
                        .unwrap_or(DVec3::ZERO)
                })
                .collect()
        };
        self.dipoles
            .update(pos, self.columns.max_radius, applied_moments);
    }

    /// The state as a checkpoint keeps it: with the dipolar solver as it stands, so that a
    /// resumed run goes on with it.
    pub fn checkpoint_state(&self) -> State {
        let mut state = self.state.clone();
        state.dipole_solver = self.dipoles.saved();
        state
    }

    /// Evaluates fields, moments, forces, velocities and the near-field Jacobian at the current
    /// state, stage by stage, each under its timer.
    pub fn evaluate(&mut self) -> Result<(), DynamicsError> {
        self.refresh_columns();
        self.magnetic.refresh(&self.species, &self.state.species_of);
        let tuning = Instant::now();
        let tunings_before = self.dipoles.report.tunings;
        self.choose_solver();
        let tuning_s = tuning.elapsed().as_secs_f64();
        self.times.dipole_tuning_s += tuning_s;
        let r = &self.dipoles.report;
        if r.tunings != tunings_before && r.name != "direct" {
            let sub = &self.magnetic;
            let beads = if sub.active {
                sub.index.len()
            } else {
                self.state.pos.len()
            };
            let record = r.record(self.state.time_s, beads, tuning_s);
            self.state.dipole_tunings.push(record);
        }
        let t0 = Instant::now();
        self.find_pairs();
        if let crate::dipole::DipoleSolver::Pairs(sum) = &mut self.dipoles.solver {
            // The solver sees the magnetic particles alone where some are not.
            if self.magnetic.active {
                sum.set_pairs_from(self.magnetic.compact_pairs(&self.pairs));
            } else {
                sum.set_pairs(&self.pairs);
            }
        }
        let t_drag = Instant::now();
        self.apply_drag();
        self.times.drag_s += t_drag.elapsed().as_secs_f64();
        let t1 = Instant::now();
        self.sample_fields()?;
        let t2 = Instant::now();
        self.solve_moments()?;
        let t3 = Instant::now();
        self.sum_forces();
        let t_couple = Instant::now();
        self.couple_drag();
        let coupling = t_couple.elapsed().as_secs_f64();
        self.times.drag_s += coupling;
        self.velocities()?;
        let t4 = Instant::now();
        self.times.neighbors_s += (t_drag - t0).as_secs_f64();
        self.times.fields_s += (t2 - t1).as_secs_f64();
        self.times.moments_s += (t3 - t2).as_secs_f64();
        self.times.forces_s += (t4 - t3).as_secs_f64() - coupling;
        Ok(())
    }

    /// The pairs within the watch cut-off (`watch_cutoff` times the pair's
    /// [`species::Columns::pair_scale`]), without the pairs of a species that does not touch
    /// its own kind.
    fn find_pairs(&mut self) {
        let (a, c) = (self.columns.max_radius, &self.columns);
        let s = &self.state;
        let watch = self.settings.watch_cutoff;
        self.verlet.pairs(&s.pos, watch * a, &mut self.pairs);
        if c.bead_radius < a {
            let pos = &s.pos;
            self.pairs.retain(|&(i, j)| {
                let (i, j) = (i as usize, j as usize);
                (pos[i] - pos[j]).length_squared() < (watch * c.pair_scale(i, j)).powi(2)
            });
        }
        if self.species.iter().any(|k| !k.touches_own_kind) {
            let (species_of, species) = (&s.species_of, &self.species);
            self.pairs.retain(|&(i, j)| {
                let (ki, kj) = (species_of[i as usize], species_of[j as usize]);
                ki != kj || species[ki as usize].touches_own_kind
            });
        }
    }

    /// The drag model's fluid velocity at every particle, and its friction where it sets one.
    fn apply_drag(&mut self) {
        let input = drag_input!(self);
        self.drag
            .apply(&input, &mut self.eval.fluid, &mut self.columns.friction);
    }

    /// The flow the particles' forces drive at each other, by the drag model.
    fn couple_drag(&mut self) {
        let input = drag_input!(self);
        let e = &mut self.eval;
        self.drag
            .couple(&input, &e.force, &self.columns.friction, &mut e.fluid);
    }

    /// The magnet's field and gradient at every particle.
    fn sample_fields(&mut self) -> Result<(), DynamicsError> {
        let (s, e) = (&self.state, &mut self.eval);
        e.samples.clear();
        for p in &s.pos {
            e.samples.push(self.magnet.field(*p)?);
        }
        e.b_ext.clear();
        e.b_ext.extend(e.samples.iter().map(|f| f.b));
        for (b, extra) in e.b_ext.iter_mut().zip(&self.applied_extra) {
            *b += *extra;
        }
        Ok(())
    }

    /// The moments by mutual induction (warm-started from the last two solves), with the
    /// dipolar forces of its last full evaluation.
    fn solve_moments(&mut self) -> Result<(), DynamicsError> {
        // Near pairs of two beads: counted in the beads' radius.
        let a = self.columns.bead_radius;
        let (s, e) = (&mut self.state, &mut self.eval);
        let n = s.pos.len();
        let near = (self.settings.near_cutoff * a).powi(2);
        self.near_pairs.clear();
        self.near_pairs.extend(
            self.pairs
                .iter()
                .filter(|&&(i, j)| (s.pos[i as usize] - s.pos[j as usize]).length_squared() < near),
        );
        // Warm start: the moments extrapolated from the last two solves (the solve still
        // iterates to the tolerance; this only saves iterations).
        let n_ok = s.moment.len() == n && s.moment_rate.len() == n;
        let elapsed = s.time_s - s.moment_time_s;
        self.moment_before.clear();
        self.moment_before.extend_from_slice(&s.moment);
        if n_ok && elapsed > 0.0 {
            for (m, r) in s.moment.iter_mut().zip(&s.moment_rate) {
                *m += *r * elapsed;
            }
        }
        let sub = &mut self.magnetic;
        e.induction = if sub.active {
            sub.gather_state(&e.b_ext, &s.moment, &self.near_pairs);
            let report = mutual::solve(
                &mut self.dipoles.solver,
                Materials {
                    laws: &self.laws,
                    species_of: &sub.species_of,
                },
                &self.induction,
                &sub.pos,
                &sub.b_ext,
                &sub.near,
                &mut sub.moment,
                &mut sub.field,
                &mut self.induction_ws,
                Some(&mut sub.dipoles),
            )?;
            sub.scatter_moments(n, &mut s.moment, &mut e.b_beads);
            if report.forces {
                sub.scatter_dipoles(n, &mut e.dipoles);
            }
            report
        } else {
            mutual::solve(
                &mut self.dipoles.solver,
                Materials {
                    laws: &self.laws,
                    species_of: &s.species_of,
                },
                &self.induction,
                &s.pos,
                &e.b_ext,
                &self.near_pairs,
                &mut s.moment,
                &mut e.b_beads,
                &mut self.induction_ws,
                Some(&mut e.dipoles),
            )?
        };
        s.induction_iterations += e.induction.iterations as u64;
        if elapsed > 0.0 && self.moment_before.len() == n {
            s.moment_rate.clear();
            s.moment_rate.extend(
                s.moment
                    .iter()
                    .zip(&self.moment_before)
                    .map(|(m, b)| (*m - *b) / elapsed),
            );
        } else if !n_ok {
            s.moment_rate.clear();
            s.moment_rate.resize(n, DVec3::ZERO);
        }
        s.moment_time_s = s.time_s;
        Ok(())
    }

    /// The dipolar forces where mutual induction did not compute them, then every force term
    /// into the forces and the Jacobian.
    fn sum_forces(&mut self) {
        let (s, e) = (&self.state, &mut self.eval);
        let n = s.pos.len();
        if !e.induction.forces {
            let sub = &mut self.magnetic;
            if sub.active && !sub.index.is_empty() {
                let solver = &mut self.dipoles.solver;
                solver.compute(&sub.pos, &sub.moment, &mut sub.dipoles);
                sub.scatter_dipoles(n, &mut e.dipoles);
            } else if self.species.iter().any(|sp| sp.is_magnetic()) {
                self.dipoles
                    .solver
                    .compute(&s.pos, &s.moment, &mut e.dipoles);
            } else {
                // No moments anywhere: no dipolar field, force or torque to compute.
                e.dipoles.reset(n);
            }
        }
        e.force.clear();
        e.force.resize(n, DVec3::ZERO);
        e.velocity.clear();
        self.jac.reset(n);
        self.contacts.clear();
        self.pair_blocks.clear();
        let input = force_input!(self, s, e);
        let mut output = forces::ForceOutput {
            force: &mut e.force,
            diagonal: &mut self.jac.diagonal,
            blocks: &mut self.pair_blocks,
            contacts: &mut self.contacts,
            low_rank: &mut self.jac.low_rank,
        };
        for term in self.terms.iter_mut() {
            term.add(&input, &mut output);
        }
        self.pair_blocks.assemble(&mut self.jac, &mut self.contacts);
    }

    /// The force on each particle of the terms whose names `which` accepts (e.g. "gradient"
    /// and "dipolar": the magnetic force), N, at the state of the last
    /// [`Simulation::evaluate`]: those terms are evaluated once more there, into scratch
    /// arrays. For output (the frames), not for the step.
    pub fn force_of_terms(&mut self, which: impl Fn(&str) -> bool) -> Vec<DVec3> {
        let (s, e) = (&self.state, &self.eval);
        let n = s.pos.len();
        let mut force = vec![DVec3::ZERO; n];
        let mut jac = Jacobian::default();
        jac.reset(n);
        let mut blocks = forces::PairBlocks::default();
        let mut contacts = Vec::new();
        let input = force_input!(self, s, e);
        let mut output = forces::ForceOutput {
            force: &mut force,
            diagonal: &mut jac.diagonal,
            blocks: &mut blocks,
            contacts: &mut contacts,
            low_rank: &mut jac.low_rank,
        };
        for term in self.terms.iter_mut().filter(|t| which(t.name())) {
            term.add(&input, &mut output);
        }
        force
    }

    /// The velocities u + F/ζ (or the inertial integrator's), checked finite with the forces.
    fn velocities(&mut self) -> Result<(), DynamicsError> {
        let (s, e) = (&self.state, &mut self.eval);
        let n = s.pos.len();
        if self.settings.integrator == Integrator::Inertial && s.velocity.len() == n {
            e.velocity.extend_from_slice(&s.velocity);
        } else {
            for i in 0..n {
                e.velocity
                    .push(e.fluid[i] + e.force[i] / self.columns.friction[i]);
            }
        }
        for (what, values) in [("force", &e.force), ("velocity", &e.velocity)] {
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(DynamicsError::NonFinite {
                    what,
                    bead: s.ids[i],
                    time: s.time_s,
                });
            }
        }
        Ok(())
    }

    /// Advances by one accepted step of at most `t_limit − time` (s), with the integrator of
    /// the settings.
    pub fn step(&mut self, t_limit: f64) -> Result<(), DynamicsError> {
        match self.settings.integrator {
            Integrator::Overdamped => match self.settings.stepping {
                Stepping::Global => self.step_overdamped(t_limit),
                Stepping::MultiRate => self.step_multirate(t_limit),
            },
            Integrator::Inertial => self.step_inertial(t_limit),
        }
    }

    /// Removes particles that left through an open end (|y| > half length), keeping the order;
    /// counts the beads among them in `washed_out`.
    pub(crate) fn remove_washed_out(&mut self) {
        let h = self.half_length;
        let s = &mut self.state;
        if s.pos.iter().all(|p| p.y.abs() <= h) {
            return;
        }
        let keep: Vec<bool> = s.pos.iter().map(|p| p.y.abs() <= h).collect();
        let species = &self.species;
        let lost_beads = (keep.iter().zip(&s.species_of))
            .filter(|(k, kind)| !**k && species[**kind as usize].bead)
            .count();
        s.retain_particles(&keep);
        s.washed_out += lost_beads;
    }

    /// After particles joined or left: the neighbour list is rebuilt at the next evaluation.
    pub(crate) fn particles_changed(&mut self) {
        self.verlet = neighbors::VerletList::default();
    }

    /// Largest particle–particle or particle–wall overlap of the current state, m.
    pub fn max_overlap(&self) -> f64 {
        let s = &self.state;
        let mut worst = s
            .pos
            .iter()
            .enumerate()
            .map(|(i, p)| self.walls.overlap(self.radius_of(i), *p))
            .fold(0.0, f64::max);
        for &(i, j) in &self.pairs {
            let (iu, ju) = (i as usize, j as usize);
            let contact = self.radius_of(iu) + self.radius_of(ju);
            worst = worst.max(contact - (s.pos[iu] - s.pos[ju]).length());
        }
        worst
    }
}
