//! Scenario files: TOML tables mirrored by serde structs, validated, then built into the
//! physics objects of the pipeline.
//!
//! Three steps: [`load`] parses (with `--set KEY=VALUE` overrides applied to the TOML tree first)
//! and [`Scenario::validate`] checks every value; [`Scenario::magnet`], [`Scenario::moment_law`] and
//! [`Scenario::flow`] build. Every key is optional and defaults to the canonical chip
//! (`scenario.md`); [`DEFAULT_TOML`] is that default as a commented file.

mod cell_checks;
mod cells;
mod inflow;
pub mod limits;
mod load;
pub mod presets;
#[cfg(test)]
mod proptests;
mod radius;
mod validate;

pub use cell_checks::{check_cell, MAX_CELL_DIAMETER_M};
pub use cells::{CellSpec, ShapeKind, CELL_SPACING_RANGE_M};
pub use inflow::InflowSpec;
pub use limits::{LimitError, RunEstimate, MAX_BEADS};
pub use load::{load, ScenarioError};
pub use radius::{BeadRadius, MAX_RADIUS_CV};
pub use validate::{MAX_FLUX_T, MAX_SUSCEPTIBILITY};

use crate::cell::body::CellBody;
use crate::dipole::DipoleSettings;
use crate::dynamics::near::Walls;
use crate::dynamics::particles::Particles;
use crate::dynamics::species::Species;
use crate::dynamics::{placement, DynamicsSettings, Simulation};
use crate::field::{cuboid_sheets, ChargeSheet, Magnet};
use crate::fluid::{Flow, FlowProfile};
use crate::moment::{MomentLaw, Saturation};
use crate::mutual::InductionSettings;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The built-in canonical scenario as a commented TOML file.
pub const DEFAULT_TOML: &str = include_str!("default.toml");

/// A complete scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scenario {
    /// Format version of the file (1).
    pub version: u32,
    /// Seed of every random choice.
    pub seed: u64,
    /// Channel geometry.
    pub channel: Channel,
    /// Magnet: charge sheets, cuboids, bias.
    pub magnet: MagnetSpec,
    /// Bead properties.
    pub beads: Beads,
    /// Fluid properties and flow.
    pub fluid: FluidSpec,
    /// Settings of the single-bead equilibrium study.
    pub equilibrium: EquilibriumSpec,
    /// The dynamic run: placement, phases, output cadence.
    pub run: RunSpec,
    /// Integrator and contact model.
    pub dynamics: DynamicsSettings,
    /// Mutual induction between beads.
    pub induction: InductionSettings,
    /// Dipolar solver of dynamic runs.
    pub dipoles: DipoleSettings,
    /// Named cell types that cells and inflows refer to (`[[cell_types]]`; by default the
    /// presets rbc, wbc, ctc of [`presets`], which stay available by name in any case).
    pub cell_types: Vec<CellSpec>,
    /// Cells in the channel at the start of a run (`[[cells]]`; none by default).
    pub cells: Vec<CellSpec>,
}

/// How a `.vtu` frame stores its arrays (all of them read by ParaView).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FrameEncoding {
    /// Text, one number after another.
    #[default]
    Ascii,
    /// Base64 of the little-endian bytes inside the XML (`format="binary"`, UInt64 headers).
    Binary,
    /// The same, each array one zlib-compressed block (`vtkZLibDataCompressor`).
    BinaryZlib,
}

/// How a run's checkpoint is stored ([`crate::checkpoint`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CheckpointEncoding {
    /// `checkpoint.json`: JSON text.
    #[default]
    Json,
    /// `checkpoint.bin`: a versioned header and CBOR, about half the size.
    Binary,
}

/// A dynamic run: initial beads, phases and output cadence.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunSpec {
    /// Bead density N·V_bead/V_box of the random placement in the wrapping box.
    pub bead_density: f64,
    /// Number of beads; 0 derives it from `bead_density`.
    pub bead_count: usize,
    /// The wrapping box spans the channel cross-section and y from `box_y_m[0]` to `box_y_m[1]`, m.
    pub box_y_m: [f64; 2],
    /// CSV file with columns x,y,z (m) of the initial bead centres, instead of random placement
    /// ("" = random).
    pub positions_csv: String,
    /// Simulated time between frames (observables, VTK files), s.
    pub output_interval_s: f64,
    /// Frames added early in each phase, spaced evenly in log time from `early_frames_from_s`
    /// after its start to its first regular frame: the chains form in µs to ms, the array
    /// drifts in seconds (0: none, the uniform cadence alone).
    pub early_frames: usize,
    /// Time after a phase's start of its first early frame, s.
    pub early_frames_from_s: f64,
    /// How the VTK frames store their arrays.
    pub frame_encoding: FrameEncoding,
    /// Wall-clock time between checkpoints, s.
    pub checkpoint_interval_s: f64,
    /// How checkpoints are stored.
    pub checkpoint_encoding: CheckpointEncoding,
    /// Phases, run in order; each starts with a step of the bias to its value.
    pub phases: Vec<PhaseSpec>,
    /// Plane where arriving cells (a phase's `inflow`) enter, y in m (`None`: when the first
    /// arrives, the beads' front less the largest arriving cell's radius and 10 µm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inflow_y_m: Option<f64>,
    /// Plane past which a cell's centre leaves the run (it passed), y in m (`None`: the beads'
    /// back plus the largest arriving cell's radius and 10 µm, fixed with the inflow plane).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outflow_y_m: Option<f64>,
    /// A cell counts as captured when its centre moved slower than 1 % of the mean flow over
    /// this last stretch of the run, s (its track is sampled at a tenth of it).
    pub capture_hold_s: f64,
}

impl RunSpec {
    /// Simulated time at the end of each phase, s (tidied sums: 0.1 + 0.2 ends at 0.3 s).
    pub fn phase_ends(&self) -> Vec<f64> {
        self.phases
            .iter()
            .scan(0.0, |t, p| {
                *t = crate::numbers::tidy(*t + p.duration_s);
                Some(*t)
            })
            .collect()
    }

    /// Times of the early frames after a phase's start, s, for a frame interval `dt`: from
    /// `early_frames_from_s` up to (not including) `dt` in equal ratios (none where the first
    /// is not before `dt`).
    fn early_frame_times(&self, dt: f64) -> impl Iterator<Item = f64> {
        let (n, from) = (self.early_frames, self.early_frames_from_s);
        let count = if from < dt { n } else { 0 };
        let ratio = (dt / from).powf(1.0 / n.max(1) as f64);
        (0..count).map(move |e| from * ratio.powi(e as i32))
    }

    /// Frame interval of phase `i`, s.
    pub fn frame_interval(&self, i: usize) -> f64 {
        self.phases[i]
            .output_interval_s
            .unwrap_or(self.output_interval_s)
    }

    /// Times of the frames, s: each phase from its start in steps of its interval, with its
    /// [`RunSpec::early_frames`] between its start and its first regular frame (each time
    /// [`crate::numbers::tidy`]: 0.15 s, not 0.15000000000000002 s), and the end of the run.
    /// A phase's start is always a frame, so the frames of a run cut after phase k are the
    /// first frames of the whole run (what lets a sweep branch at a phase).
    pub fn frame_times(&self) -> Vec<f64> {
        let ends = self.phase_ends();
        let total = *ends.last().unwrap_or(&0.0);
        let eps = 1e-12 * total;
        let mut times = Vec::new();
        let mut start = 0.0;
        for (i, end) in ends.iter().enumerate() {
            let dt = self.frame_interval(i);
            let mut k = 0usize;
            loop {
                let t = start + k as f64 * dt;
                if t >= end - eps {
                    break;
                }
                times.push(crate::numbers::tidy(t));
                if k == 0 {
                    let first = (start + dt).min(*end) - eps;
                    let early = self.early_frame_times(dt);
                    let early = early.map(|e| crate::numbers::tidy(start + e));
                    times.extend(early.filter(|t| *t < first));
                }
                k += 1;
            }
            start = *end;
        }
        times.push(total);
        times
    }
}

/// One phase of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseSpec {
    /// Duration, s.
    pub duration_s: f64,
    /// Bias flux density during the phase, T (replaces magnet.bias_T).
    #[serde(rename = "bias_T")]
    pub bias_t: [f64; 3],
    /// Simulated time between frames in this phase, s (`None`: `run.output_interval_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub output_interval_s: Option<f64>,
    /// Cells that arrive at the inflow plane during the phase, one Poisson stream each.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inflow: Vec<InflowSpec>,
}

/// Channel centred on the origin; walls at x = ±width/2 and z = ±height/2, open ends at y = ±length/2.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Channel {
    /// Extent along x, m.
    pub width_m: f64,
    /// Extent along y (flow), m.
    pub length_m: f64,
    /// Extent along z, m.
    pub height_m: f64,
}

/// The magnet of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MagnetSpec {
    /// Uniform bias flux density, T.
    #[serde(rename = "bias_T")]
    pub bias_t: [f64; 3],
    /// Charge sheets.
    pub sheets: Vec<SheetSpec>,
    /// Cuboid magnets, each the sheets σ = J·n on its faces.
    pub cuboids: Vec<CuboidSpec>,
}

/// One uniformly charged rectangle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SheetSpec {
    /// Centre, m.
    pub center_m: [f64; 3],
    /// Full size, m; exactly one component zero (the normal).
    pub size_m: [f64; 3],
    /// Pole density σ = µ0·M·n, T.
    #[serde(rename = "pole_density_T")]
    pub pole_density_t: f64,
}

/// A uniformly polarised cuboid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CuboidSpec {
    /// Centre, m.
    pub center_m: [f64; 3],
    /// Full size, m (all components positive).
    pub size_m: [f64; 3],
    /// Polarisation J = µ0·M, T.
    #[serde(rename = "polarization_T")]
    pub polarization_t: [f64; 3],
}

/// Bead species.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Beads {
    /// Radius, m: one for every bead, or a log-normal distribution drawn from the seed.
    pub radius_m: BeadRadius,
    /// Initial susceptibility χ.
    pub susceptibility: f64,
    /// Saturation polarisation µ0·Ms, T.
    #[serde(rename = "saturation_T")]
    pub saturation_t: f64,
    /// Saturation model.
    pub saturation_model: Saturation,
    /// Demagnetisation-corrected sphere.
    pub demagnetization: bool,
    /// Material density, kg/m³.
    pub density_kg_per_m3: f64,
}

/// Fluid and flow.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FluidSpec {
    /// Dynamic viscosity, Pa·s.
    #[serde(rename = "viscosity_Pa_s")]
    pub viscosity_pa_s: f64,
    /// Density, kg/m³.
    pub density_kg_per_m3: f64,
    /// Mean velocity along +y, m/s.
    pub mean_velocity_m_per_s: f64,
    /// Profile across the channel.
    pub profile: FlowProfile,
    /// Hydrodynamic model of the drag (docs/HYDRODYNAMICS.md).
    pub hydrodynamics: crate::hydro::Hydrodynamics,
}

/// Settings of the single-bead equilibrium study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EquilibriumSpec {
    /// Susceptibilities to study.
    pub susceptibilities: Vec<f64>,
    /// Bias flux densities along +z, T.
    #[serde(rename = "bias_T")]
    pub bias_t: Vec<f64>,
    /// Sampling step of the force curves along y, m.
    pub step_m: f64,
    /// Fraction of y0 that ends the drift-time integration.
    pub drift_fraction: f64,
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            version: 1,
            seed: 20120101,
            channel: Channel::default(),
            magnet: MagnetSpec::default(),
            beads: Beads::default(),
            fluid: FluidSpec::default(),
            equilibrium: EquilibriumSpec::default(),
            run: RunSpec::default(),
            dynamics: DynamicsSettings::default(),
            induction: InductionSettings::default(),
            dipoles: DipoleSettings::default(),
            cell_types: presets::presets(),
            cells: Vec::new(),
        }
    }
}

impl Default for RunSpec {
    fn default() -> Self {
        RunSpec {
            bead_density: 0.03,
            bead_count: 0,
            box_y_m: [-50e-6, 50e-6],
            positions_csv: String::new(),
            output_interval_s: 0.25,
            early_frames: 0,
            early_frames_from_s: 1e-6,
            frame_encoding: FrameEncoding::Ascii,
            checkpoint_interval_s: 60.0,
            checkpoint_encoding: CheckpointEncoding::Json,
            phases: vec![
                PhaseSpec {
                    duration_s: 20.0,
                    bias_t: [0.0; 3],
                    output_interval_s: None,
                    inflow: Vec::new(),
                },
                PhaseSpec {
                    duration_s: 0.5,
                    bias_t: [0.0, 0.0, 0.5],
                    output_interval_s: None,
                    inflow: Vec::new(),
                },
            ],
            inflow_y_m: None,
            outflow_y_m: None,
            capture_hold_s: 0.1,
        }
    }
}

impl Default for Channel {
    fn default() -> Self {
        Channel {
            width_m: 50e-6,
            length_m: 10e-3,
            height_m: 20e-6,
        }
    }
}

impl Default for MagnetSpec {
    fn default() -> Self {
        let sheet = |z: f64, sigma: f64| SheetSpec {
            center_m: [0.0, 0.0, z],
            size_m: [10e-3, 10e-3, 0.0],
            pole_density_t: sigma,
        };
        MagnetSpec {
            bias_t: [0.0; 3],
            sheets: vec![sheet(-2.01e-3, 1.6), sheet(2.01e-3, -1.6)],
            cuboids: Vec::new(),
        }
    }
}

impl Default for Beads {
    fn default() -> Self {
        Beads {
            radius_m: BeadRadius::Fixed(1e-6),
            susceptibility: 0.4,
            saturation_t: 1.0,
            saturation_model: Saturation::Clip,
            demagnetization: false,
            density_kg_per_m3: 1800.0,
        }
    }
}

impl Default for FluidSpec {
    fn default() -> Self {
        FluidSpec {
            viscosity_pa_s: 0.015,
            density_kg_per_m3: 1055.0,
            mean_velocity_m_per_s: 460e-6,
            profile: FlowProfile::Uniform,
            hydrodynamics: crate::hydro::Hydrodynamics::FreeDraining,
        }
    }
}

impl Default for EquilibriumSpec {
    fn default() -> Self {
        EquilibriumSpec {
            susceptibilities: vec![0.2, 0.4, 0.8],
            bias_t: vec![0.0, 0.25, 0.5, 0.75, 1.0],
            step_m: 10e-6,
            drift_fraction: 0.95,
        }
    }
}

impl Scenario {
    /// The magnet: all sheets and cuboid faces, and the bias.
    pub fn magnet(&self) -> Magnet {
        let v = DVec3::from_array;
        let mut sheets: Vec<ChargeSheet> = self
            .magnet
            .sheets
            .iter()
            .filter_map(|s| ChargeSheet::from_size(v(s.center_m), v(s.size_m), s.pole_density_t))
            .collect();
        for c in &self.magnet.cuboids {
            sheets.extend(cuboid_sheets(
                v(c.center_m),
                v(c.size_m),
                v(c.polarization_t),
            ));
        }
        Magnet {
            sheets,
            bias: v(self.magnet.bias_t),
        }
    }

    /// The moment law of a bead of the mean radius, with susceptibility `chi`.
    pub fn moment_law_with_chi(&self, chi: f64) -> MomentLaw {
        self.moment_law_of_sphere(self.beads.radius_m.mean_m(), chi)
    }

    /// The moment law of a bead of radius `radius` (m) and this scenario's material.
    pub fn moment_law_of(&self, radius: f64) -> MomentLaw {
        self.moment_law_of_sphere(radius, self.beads.susceptibility)
    }

    fn moment_law_of_sphere(&self, radius: f64, chi: f64) -> MomentLaw {
        let b = &self.beads;
        MomentLaw::sphere(
            radius,
            chi,
            b.saturation_t,
            b.saturation_model,
            b.demagnetization,
        )
    }

    /// The moment law of a bead of the mean radius.
    pub fn moment_law(&self) -> MomentLaw {
        self.moment_law_with_chi(self.beads.susceptibility)
    }

    /// The flow through the channel.
    pub fn flow(&self) -> Flow {
        let f = &self.fluid;
        Flow::new(
            f.viscosity_pa_s,
            f.density_kg_per_m3,
            f.mean_velocity_m_per_s,
            f.profile,
            0.5 * self.channel.width_m,
            0.5 * self.channel.height_m,
        )
    }

    /// The channel walls.
    pub fn walls(&self) -> Walls {
        Walls {
            half_width: 0.5 * self.channel.width_m,
            half_height: 0.5 * self.channel.height_m,
        }
    }

    /// Corners of the wrapping box of the random placement, m.
    pub fn wrapping_box(&self) -> (DVec3, DVec3) {
        let (w, h) = (0.5 * self.channel.width_m, 0.5 * self.channel.height_m);
        (
            DVec3::new(-w, self.run.box_y_m[0], -h),
            DVec3::new(w, self.run.box_y_m[1], h),
        )
    }

    /// Number of beads of the random placement: `bead_count`, or the density times the box volume
    /// over the mean bead volume, rounded.
    pub fn bead_count(&self) -> usize {
        self.bead_count_unbounded() as usize
    }

    /// Random non-overlapping initial positions from the scenario's seed (bead k of radius
    /// `bead_radii(n)[k]`), clear of the cells.
    pub fn random_positions(&self) -> Result<Vec<DVec3>, placement::PlacementError> {
        let (lo, hi) = self.wrapping_box();
        let radii = self.bead_radii(self.bead_count());
        let clear: Vec<(DVec3, f64)> = self.cell_keep_clear().concat();
        placement::random_around(&radii, lo, hi, self.seed, &clear)
    }

    /// Radii of the first `n` beads, m: `beads.radius_m` itself, or drawn from its distribution
    /// with the scenario's seed (bead k's radius does not depend on `n`).
    pub fn bead_radii(&self, n: usize) -> Vec<f64> {
        self.beads.radius_m.draw(n, self.seed)
    }

    /// The species of `n` beads and the species index of each: one species when every bead
    /// has the same radius, one per bead when the radii are drawn from a distribution.
    pub fn bead_species_table(&self, n: usize) -> (Vec<Species>, Vec<u32>) {
        match self.beads.radius_m {
            BeadRadius::Fixed(a) => (vec![self.bead_species_of(a)], vec![0; n]),
            _ => (
                self.bead_radii(n)
                    .into_iter()
                    .map(|a| self.bead_species_of(a))
                    .collect(),
                (0..n as u32).collect(),
            ),
        }
    }

    /// Beads of the mean radius as a particle species (see [`Scenario::bead_species_of`]).
    pub fn bead_species(&self) -> Species {
        self.bead_species_of(self.beads.radius_m.mean_m())
    }

    /// Beads of radius `radius` (m) as a particle species (moment law, Stokes friction 6πηa,
    /// mass, buoyant weight when `dynamics.gravity`, contact stiffness).
    pub fn bead_species_of(&self, radius: f64) -> Species {
        let b = &self.beads;
        let v = crate::constants::sphere_volume(radius);
        let weight = if self.dynamics.gravity {
            DVec3::new(
                0.0,
                0.0,
                -(b.density_kg_per_m3 - self.fluid.density_kg_per_m3)
                    * v
                    * crate::constants::G_STANDARD,
            )
        } else {
            DVec3::ZERO
        };
        Species {
            name: "bead".into(),
            radius_m: radius,
            law: self.moment_law_of(radius),
            friction_n_s_per_m: self.flow().friction(radius),
            mass_kg: b.density_kg_per_m3 * v,
            weight_n: weight,
            contact_stiffness_n_per_m: self.dynamics.contact_stiffness_n_per_m,
            touches_own_kind: true,
            bead: true,
            adhesion: None,
        }
    }

    /// The cell type named `name`: the scenario's `[[cell_types]]` entry of that name, else
    /// the preset.
    pub fn cell_type(&self, name: &str) -> Option<CellSpec> {
        self.cell_types
            .iter()
            .find(|c| c.name == name)
            .cloned()
            .or_else(|| presets::preset(name))
    }

    /// The names a cell may give as `cell_type`: the scenario's types, then the presets it
    /// does not redefine.
    pub fn cell_type_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.cell_types.iter().map(|c| c.name.clone()).collect();
        for p in presets::presets() {
            if !names.contains(&p.name) {
                names.push(p.name);
            }
        }
        names
    }

    /// The cells of `[[cells]]` with the constants they take: their own, or their type's.
    pub fn resolved_cells(&self) -> Vec<CellSpec> {
        self.cells
            .iter()
            .map(|c| match self.cell_type(&c.cell_type) {
                Some(kind) if !c.cell_type.is_empty() => c.of_type(&kind),
                _ => c.clone(),
            })
            .collect()
    }

    /// The cells of `[[cells]]` as bodies, in order.
    pub fn cell_bodies(&self) -> Vec<CellBody> {
        self.resolved_cells()
            .iter()
            .map(|c| c.body(self.fluid.viscosity_pa_s))
            .collect()
    }

    /// How many species the cells of `[[cells]]` have (one each, two with a nucleus): the
    /// beads' species follow them.
    pub fn cell_species(&self) -> usize {
        self.cell_particles().species.len()
    }

    /// The particles of the cells of `[[cells]]`, cell by cell (nodes, then the nucleus).
    fn cell_particles(&self) -> Particles {
        let mut particles = Particles::default();
        for body in self.cell_bodies() {
            particles.add_body(&body);
        }
        particles
    }

    /// A simulation of beads at `pos` (m) and the cells of `[[cells]]`, with the bias of the
    /// first phase. The particles are the cells' nodes and nuclei (cell by cell), then the
    /// beads; bead k has the radius `bead_radii(n)[k]`. Species: one per cell (two with a
    /// nucleus), then the beads'.
    pub fn simulation(&self, pos: Vec<DVec3>) -> Simulation {
        let beads = pos.len();
        self.assemble(pos, beads)
    }

    /// The simulation of a checkpointed `state` of this scenario (the species table and the
    /// cells' bonds rebuilt as [`Scenario::simulation`] made them).
    pub fn simulation_from(&self, state: crate::dynamics::State) -> Simulation {
        let cells = self.cell_species();
        // The species of cells that joined the run follow the beads'.
        let joined = state
            .bodies
            .iter()
            .filter(|b| b.present())
            .map(|b| b.first_species as usize)
            .min()
            .unwrap_or(usize::MAX);
        let beads = state
            .species_of
            .iter()
            .map(|&k| k as usize)
            .filter(|&k| k >= cells && k < joined)
            .max()
            .map_or(1, |k| k + 1 - cells);
        let mut sim = self.assemble(Vec::new(), beads);
        let present: Vec<_> = state
            .bodies
            .iter()
            .filter(|b| b.present())
            .cloned()
            .collect();
        let mut state = state;
        if let Some(saved) = state.dipole_solver.take() {
            sim.dipoles.restore(&saved);
        }
        sim.state = state;
        for record in &present {
            if let Some(body) = self.joined_body(record) {
                sim.attach(&body, record);
            }
        }
        sim
    }

    /// The cell of a record of a cell that joined the run, as it joined (its type's model and
    /// its axis; where it is does not matter: its particles are in the state).
    fn joined_body(&self, record: &crate::dynamics::bodies::BodyRecord) -> Option<CellBody> {
        let kind = self.cell_type(&record.kind)?;
        Some(CellBody::new(
            &kind.model(),
            DVec3::ZERO,
            DVec3::from_array(record.axis),
            self.fluid.viscosity_pa_s,
        ))
    }

    /// The simulation of the cells and the beads at `pos`, with a species table for `beads`
    /// beads (at least `pos.len()`).
    fn assemble(&self, pos: Vec<DVec3>, beads: usize) -> Simulation {
        let mut particles = self.cell_particles();
        let cells = particles.species.len() as u32;
        let (bead_species, bead_species_of) = self.bead_species_table(beads);
        particles.species.extend(bead_species);
        particles
            .species_of
            .extend(bead_species_of[..pos.len()].iter().map(|k| k + cells));
        particles.pos.extend(pos);
        let terms = particles.body_terms();
        let mut sim = self.simulation_of(particles.species, particles.species_of, particles.pos);
        sim.terms.extend(terms);
        sim
    }

    /// The cells' bonds as pairs of stable particle ids (as [`Scenario::simulation`] numbers
    /// them), for drawing the meshes.
    pub fn cell_bond_ids(&self) -> Vec<(u32, u32)> {
        self.cell_particles()
            .bonds
            .iter()
            .map(|b| (b.a, b.b))
            .collect()
    }

    /// Per cell, the spheres (centre, radius in m) the beads keep clear of at the start: its
    /// nodes and nucleus, and for a spherical cell its whole inside (its centre, radius to the
    /// outside of its nodes).
    pub fn cell_keep_clear(&self) -> Vec<Vec<(DVec3, f64)>> {
        let specs = self.resolved_cells();
        let bodies = self.cell_bodies();
        specs
            .iter()
            .zip(bodies)
            .map(|(spec, b)| {
                let r = b.species.radius_m;
                let mut out: Vec<(DVec3, f64)> = b.nodes.iter().map(|p| (*p, r)).collect();
                out.extend(b.nucleus.iter().map(|(s, p)| (*p, s.radius_m)));
                if let crate::cell::CellShape::Sphere { diameter_m } = spec.cell_shape() {
                    out.push((DVec3::from_array(spec.center_m), 0.5 * diameter_m + r));
                }
                out
            })
            .collect()
    }

    /// A simulation of particles of `species` (`species_of`: each particle's index into it) at `pos`
    /// (m) in this scenario's magnet, flow and channel, with the bias of the first phase.
    pub fn simulation_of(
        &self,
        species: Vec<Species>,
        species_of: Vec<u32>,
        pos: Vec<DVec3>,
    ) -> Simulation {
        let bias = self
            .run
            .phases
            .first()
            .map(|p| DVec3::from_array(p.bias_t))
            .unwrap_or(DVec3::from_array(self.magnet.bias_t));
        let mut sim = Simulation::new(
            self.magnet().with_bias(bias),
            self.flow(),
            self.walls(),
            0.5 * self.channel.length_m,
            species,
            species_of,
            self.dipoles.clone(),
            self.induction,
            self.dynamics.clone(),
            pos,
        );
        sim.drag = self.drag_model();
        sim
    }

    /// The drag model of `fluid.hydrodynamics` in this channel.
    pub fn drag_model(&self) -> Box<dyn crate::hydro::DragModel> {
        crate::hydro::model(
            self.fluid.hydrodynamics,
            self.fluid.viscosity_pa_s,
            self.channel.height_m,
        )
    }

    /// The resolved scenario as TOML (every key written out).
    pub fn to_toml(&self) -> String {
        crate::numbers::scientific_floats(
            &toml::to_string(self).expect("a scenario always serialises"),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commented_default_file_is_the_built_in_default() {
        let s = load(DEFAULT_TOML, "default.toml", &[]).unwrap();
        assert_eq!(s, Scenario::default());
    }

    #[test]
    fn an_empty_file_is_the_default() {
        assert_eq!(load("", "empty.toml", &[]).unwrap(), Scenario::default());
    }

    #[test]
    fn resolved_toml_round_trips() {
        let mut s = Scenario::default();
        s.magnet.cuboids.push(CuboidSpec {
            center_m: [0.0, 0.0, -5e-3],
            size_m: [1e-3, 1e-3, 1e-3],
            polarization_t: [0.0, 0.0, 1.2],
        });
        let back = load(&s.to_toml(), "resolved.toml", &[]).unwrap();
        assert_eq!(back, s);
        assert_eq!(back.magnet().sheets.len(), 4);
    }

    #[test]
    fn canonical_centre_field() {
        let b = Scenario::default().magnet().field(DVec3::ZERO).unwrap().b;
        assert!((b.z - 1.056).abs() < 1e-3);
    }

    /// Early frames: evenly in log time from `early_frames_from_s` after each phase's start up
    /// to its first regular frame; none beyond the phase; the run's frame estimate bounds them.
    #[test]
    fn early_frames_are_log_spaced_before_each_phases_first_interval() {
        let mut s = Scenario::default();
        s.run.output_interval_s = 0.1;
        s.run.early_frames = 4;
        s.run.early_frames_from_s = 1e-5;
        s.run.phases[0].duration_s = 0.3;
        s.run.phases[1].duration_s = 1e-3;
        let t = s.run.frame_times();
        // Ratio (0.1 / 1e-5)^(1/4) = 10: 1e-5, 1e-4, 1e-3, 1e-2 after each start; the second
        // phase (1 ms long, from 0.3 s) keeps only what comes before its end.
        let expect = [
            0.0, 1e-5, 1e-4, 1e-3, 1e-2, 0.1, 0.2, 0.3, 0.30001, 0.3001, 0.301,
        ];
        assert_eq!(t.len(), expect.len(), "{t:?}");
        for (a, b) in t.iter().zip(expect) {
            assert!((a - b).abs() < 1e-12, "{t:?}");
        }
        assert!(t.windows(2).all(|w| w[0] < w[1]), "{t:?}");
        assert!(s.run_estimate(Some(10)).frames >= t.len() as f64);
        // A first early frame at or after the interval adds none.
        s.run.early_frames_from_s = 0.2;
        assert_eq!(s.run.frame_times().len(), 5);
    }

    #[test]
    fn frames_start_each_phase_and_end_the_run() {
        let mut s = Scenario::default();
        s.run.output_interval_s = 0.3;
        s.run.phases[0].duration_s = 1.0;
        s.run.phases[1].duration_s = 0.25;
        s.run.phases[1].output_interval_s = Some(0.1);
        let t = s.run.frame_times();
        let expect = [0.0, 0.3, 0.6, 0.9, 1.0, 1.1, 1.2, 1.25];
        assert_eq!(t.len(), expect.len(), "{t:?}");
        for (a, b) in t.iter().zip(expect) {
            assert!((a - b).abs() < 1e-12, "{t:?}");
        }
        // Cut after the first phase, the frames are the first frames of the whole run.
        let mut cut = s.clone();
        cut.run.phases.truncate(1);
        let c = cut.run.frame_times();
        assert_eq!(c[..], t[..c.len()]);
        // The estimate bounds the frames from above (⌊1/0.3⌋ + 1 + ⌊0.25/0.1⌋ + 1 + 1 = 8).
        assert_eq!(s.run_estimate(Some(10)).frames, 8.0);
        let back = load(&s.to_toml(), "resolved.toml", &[]).unwrap();
        assert_eq!(back, s);
    }
}
