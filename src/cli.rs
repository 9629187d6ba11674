//! Command-line interface: subcommands and their options.

use clap::{Args, Parser, Subcommand, ValueEnum};
use magbeads_core::cell::model::{CellDrag, CellLaw};
use magbeads_core::cell::MeshKind;
use magbeads_core::study::cell_chain::ChainHold;

/// An option's value as a core enum, by the same names the scenario files use.
fn choice<T: serde::de::DeserializeOwned>(value: &str) -> Result<T, String> {
    use serde::de::IntoDeserializer;
    T::deserialize(value.into_deserializer()).map_err(|e: serde::de::value::Error| e.to_string())
}
use std::path::PathBuf;

/// Design tool for lab-on-chip filters made of self-organising magnetic beads (SI units throughout).
#[derive(Parser, Debug)]
#[command(name = "magbeads", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Dynamic simulation: beads chain up and drift; frames, observables, chains, summary, pictures.
    #[command(
        allow_negative_numbers = true,
        after_help = "Example:\n  magbeads run --out chip1\n  magbeads run --out dense --set run.bead_density=0.07 --set beads.susceptibility=0.8\n  magbeads run --out chip1 --resume   # continue a stopped run"
    )]
    Run(RunArgs),
    /// Single-bead equilibrium position y0 and drift time on the channel axis.
    #[command(
        allow_negative_numbers = true,
        after_help = "Example:\n  magbeads equilibrium --chi 0.2,0.4,0.8 --bias 0:1:0.25 --out eq\n  magbeads equilibrium --set fluid.profile=poiseuille --format json"
    )]
    Equilibrium(EquilibriumArgs),
    /// Sample B and its gradient of the scenario's magnet and bias.
    #[command(
        allow_negative_numbers = true,
        after_help = "Example:\n  magbeads field --point 0,0.003,0\n  magbeads field --line 0,-0.006,0:0,0.006,0:121 --format csv > axis.csv"
    )]
    Field(FieldArgs),
    /// The drag on each bead of a chain held at rest in the flow, by drag model.
    #[command(
        allow_negative_numbers = true,
        after_help = "Example:\n  magbeads held-chain --set fluid.profile=poiseuille --models free-draining,brinkman,rpy-slit\n  magbeads held-chain --beads 5 --at 1e-5,0 --format csv\n  magbeads held-chain --set fluid.profile=poiseuille --models free-draining,brinkman --equilibrium --bias 0,0.5,1"
    )]
    HeldChain(HeldChainArgs),
    /// Print the default scenario or check a scenario file.
    #[command(
        allow_negative_numbers = true,
        after_help = "Example:\n  magbeads scenario --print-default > chip.toml\n  magbeads scenario --check chip.toml --set beads.susceptibility=0.8"
    )]
    Scenario(ScenarioCmdArgs),
    /// Optical-tweezers stretch test of the red blood cell model against Mills et al. (2004).
    #[command(
        allow_negative_numbers = true,
        after_help = "Example:\n  magbeads stretch                                   # the paper's law, 0-200 pN in 10 pN steps\n  magbeads stretch --law linear-quadratic --forces 0,20e-12,50e-12 --format json\n  magbeads stretch --ks-scale 2 --out stretch1       # table, CSV, JSON summary and a PNG against the data\n\nThe cell: the Evans-Fung shape meshed at --spacing (a triangulation, docs/CELL.md), one bond per\nedge at its rest length with f = k1*delta + ks*delta*|delta| (paper: k1 = 0, ks = 500, 400, 300,\n200 N/m^2 in four zones from the centre to the rim, times --ks-scale). The nodes within 1 um of\nthe rim points (+-R, 0, 0) are pulled apart with +-F; each force is relaxed until the largest\nnode speed is below --tolerance-m-per-s."
    )]
    Stretch(StretchArgs),
    /// Many runs: axes over scenario keys and seeds, branching at shared phases, in parallel,
    /// sharded over cluster jobs; one table, plots and a JSON of the final observables.
    #[command(
        allow_negative_numbers = true,
        after_help = "Example:\n  magbeads sweep studies/gap_vs_bias.toml --out gap --jobs 4\n  magbeads sweep studies/gap_vs_bias.toml --out gap --resume          # after a stop or a crash\n  magbeads sweep studies/gap_vs_bias.toml --out part1 --shard 1/2     # on one cluster job\n  magbeads sweep studies/gap_vs_bias.toml --out part2 --shard 2/2     # on another\n  magbeads sweep --merge part1 part2 --out gap-all\n\nA sweep file (TOML):\n  scenario = \"\"                        # base scenario file (relative to this file); \"\" = the built-in default\n  set = [\"run.bead_count=40\"]          # edits of the base, as --set takes them\n  seeds = 3                            # repeats with seed, seed+1, ...\n  [[axes]]\n  key = \"beads.susceptibility\"\n  values = [0.4, 0.8]\n  [[axes]]\n  key = \"run.phases[1].bias_T.2\"\n  range = [0.0, 1.0, 0.125]            # start, stop (inclusive), step\n\nPoints that agree in everything but their later phases share one run of the common phases\nand continue from its checkpoint (bit for bit the run they would be alone; --no-branch turns it off)."
    )]
    Sweep(SweepArgs),
    /// Run the paper's studies and write a self-contained HTML report (and Markdown) with the
    /// paper's claims beside magbeads' numbers.
    #[command(
        after_help = "Example:\n  magbeads reproduce --quick --out report-quick   # about 30 minutes on 2 cores, 20 of them the filter\n  magbeads reproduce --out report                 # the full studies: hours on 2 cores (the filter; the rest about 22 minutes)\n  magbeads reproduce --out report --resume        # after a stop: finished studies are kept\n\nWrites DIR/index.html (images embedded; opens from disk), DIR/report.md, the study files\nDIR/studies/*.toml and every run folder (ParaView: runs/*/beads.pvd)."
    )]
    Reproduce(ReproduceArgs),
    /// Which bias field gives a target mean gap between chains (bisection over branching runs).
    #[command(
        allow_negative_numbers = true,
        after_help = "Example:\n  magbeads design --target-gap 15.5e-6 --chi 0.4   # reachable: between the gaps at 0 T and 1 T\n  magbeads design --target-gap 20e-6 --chi 0.4     # not reachable: says what to change\n  magbeads design --target-gap 20e-6 --seeds 3 --set run.phases[1].duration_s=2 --format json\n  magbeads design --scenario studies/filter_chip.toml --capture ctc:0.9 --pass rbc:0.99 --seeds 1   # the filter (hours)\n\nThe phases before the bias phases run once per seed (in --out/scenario-<hash>/shared); each\ncandidate bias (along z, in the bias phases: the last phase and those before it with the same\nbias, the first phase excepted) continues from there, on the --bias grid first, then by\nregula falsi between the two grid points that bracket the target. Runs are kept and reused by\nlater questions about the same scenario. The answer is the evaluated bias whose mean gap is\nclosest to the target; `reachable` is false when no grid interval brackets it.\n\nWith --capture TYPE:FRACTION and --pass TYPE:FRACTION instead of --target-gap (types of the bias\nphases' inflow), the answer is the bias at which every condition holds (fractions per cell that\narrived, pooled over seeds; a cell still in the array at the end is neither captured nor\npassed): the grid first, then bisection between two neighbouring grid points that fail on\ndifferent conditions. When none holds them all, the bias closest to doing so and the advice."
    )]
    Design(DesignArgs),
    /// A red blood cell carried by the flow onto a chain of beads: the force on each bead.
    #[command(
        name = "cell-on-chain",
        allow_negative_numbers = true,
        after_help = "Example:\n  magbeads cell-on-chain --out coc                      # fixed chain, spheroid drag\n  magbeads cell-on-chain --chain free --drag per-node --format json\n\nA chain of 10 beads along z spans the channel height on its axis at the scenario's single-bead\nequilibrium position y0; the cell (the stretch test's mesh and springs) starts --upstream-m\nupstream, offset --offset-x-m across, disc normal --normal, and the flow carries it. Nodes touch\nbeads and walls through the ordinary contacts; node drag is scaled to the oblate spheroid's\nStokes drag (--drag spheroid) or 6*pi*eta*r per node (--drag per-node, the paper's)."
    )]
    CellOnChain(CellChainArgs),
    /// Benchmarks that print a table.
    #[command(subcommand)]
    Bench(BenchCommand),
}

/// Benchmarks.
#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// Time the dipolar solvers on an interchange CSV (header x,y,z,mx,my,mz).
    #[command(
        allow_negative_numbers = true,
        after_help = "Example:\n  magbeads bench generate --count 2000 --seed 1 --out d.csv   # prints its box: 37.4110,37.4110,14.9644\n  magbeads bench dipoles --input d.csv --units reduced --check\n  magbeads bench dipoles --input d.csv --units reduced --periodic 37.4110,37.4110,14.9644 --solver ewald"
    )]
    Dipoles(BenchDipolesArgs),
    /// Write random non-overlapping unit dipoles as an interchange CSV (input of `bench dipoles`).
    #[command(
        allow_negative_numbers = true,
        after_help = "Example:\n  magbeads bench generate --count 10000 --seed 1 --out d.csv           # box 1:1:0.4 at phi 0.05\n  magbeads bench generate --count 60 --seed 5 --cubic --out c.csv\n  magbeads bench generate --count 80 --seed 9 --box 20,20,8 --out s.csv\n\nReduced units: sphere diameter 1, |m| = 1. Centres lie in [0.5, L - 0.5] of the box [0, L] and\nare pairwise at least 1 apart, so one file serves open, walled and periodic boundaries.\nA sidecar OUT.json records N, seed, phi, box_lo, box_hi and the generator."
    )]
    Generate(BenchGenerateArgs),
    /// Time the stretch curve of the cell models against the target of 1 minute.
    #[command(
        allow_negative_numbers = true,
        after_help = "Example:\n  magbeads bench stretch                  # the default 21 forces, 0.5 µm mesh\n  magbeads bench stretch --format json\n\nModels: the paper's constants on the triangulation, and the membrane model (bending\n2.3e-19 J, the paper's constants x 0.4421, docs/CELL.md). One curve each, one after the other."
    )]
    Stretch(BenchStretchArgs),
}

/// Options of `magbeads bench stretch`.
#[derive(Args, Debug)]
pub struct BenchStretchArgs {
    /// Forces per patch in newtons: a list or START:STOP:STEP (inclusive).
    #[arg(long, default_value = "0:200e-12:10e-12", allow_hyphen_values = true)]
    pub forces: String,
    /// Node spacing of the mesh, m.
    #[arg(
        long,
        value_name = "M",
        default_value_t = 0.5e-6,
        allow_hyphen_values = true
    )]
    pub spacing: f64,
    /// Format of the table.
    #[arg(long, value_enum, default_value_t)]
    pub format: Format,
}

/// Options of `magbeads bench generate`.
#[derive(Args, Debug)]
pub struct BenchGenerateArgs {
    /// Number of dipoles.
    #[arg(long, value_name = "N")]
    pub count: usize,
    /// Seed of the random positions and orientations.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Volume fraction that sets the box volume (ignored with --box).
    #[arg(long, default_value_t = 0.05, allow_hyphen_values = true)]
    pub phi: f64,
    /// Cubic box (edge ratios 1:1:1) instead of the channel-like 1:1:0.4.
    #[arg(long, conflicts_with = "box_size")]
    pub cubic: bool,
    /// Explicit box edges LX,LY,LZ (reduced units).
    #[arg(long = "box", value_name = "LX,LY,LZ", allow_hyphen_values = true)]
    pub box_size: Option<String>,
    /// Output CSV (the sidecar is written to OUT.json beside it).
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
}

/// Unit system of a dipole file.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Units {
    /// SI: metres, A·m², prefactor µ0/4π; forces in N, fields in T.
    Si,
    /// Reduced: prefactor 1 (LAMMPS `units lj`, dielectric 1).
    Reduced,
}

/// Dipolar solver of the benchmark.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum BenchSolver {
    /// Exact open-boundary direct sum.
    Direct,
    /// Ewald sum (periodic; the reference).
    Ewald,
    /// Particle-particle particle-mesh tuned to --accuracy (periodic with --periodic, else open).
    P3m,
    /// Open boundaries: the rule of dynamic runs (`dipoles.solver = "auto"`: the direct sum below
    /// 20 000 dipoles, open P3M above); periodic (no dynamic run is periodic): Ewald below 500
    /// dipoles, where its cost is still small, P3M above.
    Auto,
}

/// Options of `magbeads bench dipoles`.
#[derive(Args, Debug)]
pub struct BenchDipolesArgs {
    /// Dipoles, CSV with header x,y,z,mx,my,mz.
    #[arg(long, value_name = "FILE.csv")]
    pub input: PathBuf,
    /// Units of the file.
    #[arg(long, value_enum, default_value = "si")]
    pub units: Units,
    /// Solver.
    #[arg(long, value_enum, default_value = "auto")]
    pub solver: BenchSolver,
    /// Target rms force error relative to the rms force.
    #[arg(long, default_value_t = 1e-4, allow_hyphen_values = true)]
    pub accuracy: f64,
    /// Periodic box [0,LX) x [0,LY) x [0,LZ) (default: open boundaries).
    #[arg(long, value_name = "LX,LY,LZ", allow_hyphen_values = true)]
    pub periodic: Option<String>,
    /// Timed evaluations (the median is reported).
    #[arg(long, default_value_t = 5)]
    pub repeat: usize,
    /// Measure the rms force and torque errors against the exact reference.
    #[arg(long)]
    pub check: bool,
    /// Write fx,fy,fz,tx,ty,tz,bx,by,bz in input order to this CSV.
    #[arg(long, value_name = "FILE.csv")]
    pub dump: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t)]
    pub format: Format,
}

/// Where the scenario comes from.
#[derive(Args, Debug, Clone, Default)]
pub struct ScenarioArgs {
    /// Scenario TOML file (default: the built-in canonical chip).
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Override one scenario key, dotted path, applied before validation (repeatable),
    /// e.g. `--set beads.susceptibility=0.8 --set magnet.sheets[1].pole_density_T=-1.2`
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// Output format of results on standard output.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Format {
    /// Aligned human-readable table.
    #[default]
    Table,
    /// Comma-separated values with a header row.
    Csv,
    /// One JSON object.
    Json,
}

/// Options of `magbeads equilibrium`.
#[derive(Args, Debug)]
pub struct EquilibriumArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Susceptibilities, comma-separated (default: equilibrium.susceptibilities of the scenario).
    #[arg(long, value_name = "LIST", allow_hyphen_values = true)]
    pub chi: Option<String>,
    /// Bias values along +z in tesla: a list `0,0.5,1` or a range `START:STOP:STEP` (inclusive)
    /// (default: equilibrium.bias_T of the scenario).
    #[arg(long, value_name = "LIST|START:STOP:STEP", allow_hyphen_values = true)]
    pub bias: Option<String>,
    /// Write the force curves (CSV), the results and two PNG plots into this folder.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Format of the results printed on standard output.
    #[arg(long, value_enum, default_value_t)]
    pub format: Format,
}

/// Options of `magbeads run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Output folder (default: `runs/run-<unix time>`); must be empty unless --resume.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Continue the stopped run in --out DIR from its checkpoint.
    #[arg(long, requires = "out")]
    pub resume: bool,
    /// No progress bar and no closing line.
    #[arg(long)]
    pub quiet: bool,
    /// Stop after this many steps of this session, write a checkpoint and exit with code 130,
    /// as Ctrl-C does (for tests and for splitting long jobs).
    #[arg(long, value_name = "N")]
    pub stop_after_steps: Option<u64>,
}

/// Options of `magbeads sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// The sweep file (not with --merge).
    #[arg(value_name = "SWEEP.toml", required_unless_present = "merge")]
    pub file: Option<PathBuf>,
    /// Output folder (default: `sweeps/<file stem>`); must be empty unless --resume.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Runs at the same time (default: the cores); each gets cores/N threads.
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Run only the K-th of N disjoint slices of the sweep (a cluster job array), e.g. 2/8.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Continue a stopped sweep in --out: complete runs are kept, stopped ones resumed.
    #[arg(long, requires = "out")]
    pub resume: bool,
    /// Run every point from the start, no shared phases.
    #[arg(long)]
    pub no_branch: bool,
    /// No progress bar and no per-run lines.
    #[arg(long)]
    pub quiet: bool,
    /// Combine the folders of shards of one sweep into --out.
    #[arg(long, value_name = "DIR", num_args = 1.., conflicts_with_all = ["file", "shard", "resume", "jobs", "no_branch"], requires = "out")]
    pub merge: Vec<PathBuf>,
}

/// Options of `magbeads cell-on-chain`.
#[derive(Args, Debug)]
pub struct CellChainArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// How the chain is held: `fixed` (beads fixed in space, the paper's set-up) or `free`
    /// (held only by the magnet and their neighbours).
    #[arg(long, value_parser = choice::<ChainHold>, default_value = "fixed")]
    pub chain: ChainHold,
    /// The cell model of the first `[[cells]]` entry of the scenario (its constants, drag, node
    /// stiffness and normal; not its centre: the study places the cell), unless the cell
    /// options say otherwise.
    #[command(flatten)]
    pub cell: CellModelArgs,
    /// Drag of the cell's nodes: `spheroid` (scaled to the oblate spheroid's Stokes drag of
    /// the cell) or `per-node` (6πη·r_n per node, the paper's) [default: the scenario's first
    /// cell's, else spheroid].
    #[arg(long, value_parser = choice::<CellDrag>)]
    pub drag: Option<CellDrag>,
    /// Contact stiffness of the cell's nodes, N/m [default: the scenario's first cell's, else
    /// 0.05].
    #[arg(long, value_name = "N_PER_M", allow_hyphen_values = true)]
    pub node_stiffness: Option<f64>,
    /// Release distance of the cell's centre upstream of the chain, m.
    #[arg(long, default_value_t = 20e-6, allow_hyphen_values = true)]
    pub upstream_m: f64,
    /// Offset of the cell's centre across the channel, m (0: head-on).
    #[arg(long, default_value_t = 1e-6, allow_hyphen_values = true)]
    pub offset_x_m: f64,
    /// Unit normal of the disc plane, X,Y,Z [default: the scenario's first cell's, else 0,1,0:
    /// along the flow].
    #[arg(long, allow_hyphen_values = true)]
    pub normal: Option<String>,
    /// Simulated time, s (ends earlier once the cell has passed).
    #[arg(long, default_value_t = 0.3, allow_hyphen_values = true)]
    pub duration_s: f64,
    /// Time between samples of the force, s.
    #[arg(long, default_value_t = 1e-4, allow_hyphen_values = true)]
    pub sample_interval_s: f64,
    /// Write force.csv, force.png, summary.json and the VTK series (cell.pvd) here.
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// Format of the results on standard output: `table` the result in words, `csv` the
    /// binned forces (the rows of force.csv), `json` the summary.
    #[arg(long, value_enum, default_value_t)]
    pub format: Format,
    /// No progress line.
    #[arg(long)]
    pub quiet: bool,
}

/// Options of `magbeads design`.
#[derive(Args, Debug)]
pub struct DesignArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// The mean gap between chains to reach, m (or give --capture / --pass instead).
    #[arg(long, value_name = "M", allow_hyphen_values = true, conflicts_with_all = ["capture", "pass"])]
    pub target_gap: Option<f64>,
    /// A cell type of the bias phases' inflow and the fraction of its arrivals the array must
    /// capture, e.g. `ctc:0.9` (repeatable; with --pass, the bias that meets them all).
    #[arg(long, value_name = "TYPE:FRACTION")]
    pub capture: Vec<String>,
    /// A cell type of the bias phases' inflow and the fraction of its arrivals that must pass
    /// the array (centre beyond the outflow plane), e.g. `rbc:0.99` (repeatable).
    #[arg(long = "pass", value_name = "TYPE:FRACTION")]
    pub pass: Vec<String>,
    /// Bead susceptibility (sets beads.susceptibility).
    #[arg(long, allow_hyphen_values = true)]
    pub chi: Option<f64>,
    /// Seeds per candidate bias (the gap is their mean).
    #[arg(long, default_value_t = 3)]
    pub seeds: usize,
    /// First grid of biases in tesla: a list or START:STOP:STEP.
    #[arg(long, default_value = "0:1:0.25", allow_hyphen_values = true)]
    pub bias: String,
    /// Refinement steps after the grid: regula falsi on the gap, bisection on --capture/--pass.
    #[arg(long, default_value_t = 4)]
    pub iterations: usize,
    /// Stop when the mean gap is this close to the target, m.
    #[arg(long, default_value_t = 0.25e-6, allow_hyphen_values = true)]
    pub tolerance_m: f64,
    /// Folder of the runs, kept and reused (default: designs).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Format of the answer on standard output.
    #[arg(long, value_enum, default_value_t)]
    pub format: Format,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
}

/// Options of `magbeads reproduce`.
#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// Fewer seeds, coarser axes, shorter phases (studies/quick/*.toml).
    #[arg(long)]
    pub quick: bool,
    /// A few beads for milliseconds: checks that every section and figure is made (seconds;
    /// its numbers mean nothing).
    #[arg(long, conflicts_with = "quick")]
    pub smoke: bool,
    /// Report folder (default: report); must be empty unless --resume.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Runs at a time in the sweeps (default: the cores).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Continue a stopped report in --out: finished sweeps are kept, stopped ones resumed.
    #[arg(long, requires = "out")]
    pub resume: bool,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

/// The cell model's options of `stretch` and `cell-on-chain`: each overrides the constant of
/// the scenario's first `[[cells]]` entry (or of the default cell).
#[derive(Args, Debug)]
pub struct CellModelArgs {
    /// Spring law: `paper` (F = ks·δ|δ|, no stiffness at rest) or `linear-quadratic`
    /// (F = k1·δ + ks·δ|δ|) [default: the scenario's first cell's, else paper].
    #[arg(long, value_parser = choice::<CellLaw>)]
    pub law: Option<CellLaw>,
    /// Factor on the paper's zone constants ks = 500, 400, 300, 200 N/m² [default: the
    /// scenario's first cell's, else 1].
    #[arg(long, allow_hyphen_values = true)]
    pub ks_scale: Option<f64>,
    /// Linear constant k1 of `linear-quadratic`, N/m [default: the scenario's first cell's, else
    /// 5.8e-6: a triangular network of linear springs has µ = √3·k1/4, so this is Hénon's 2.5 µN/m].
    #[arg(long, value_name = "N_PER_M", allow_hyphen_values = true)]
    pub k1: Option<f64>,
    /// Node spacing of the mesh, m [default: the scenario's first cell's, else 0.5e-6].
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub spacing: Option<f64>,
    /// The mesh: `triangles` (a spring on every side of every triangle) or `grid` (the paper's
    /// orthogonal grid, springs along rings and meridians only) [default: the scenario's first
    /// cell's, else triangles; the grid at 0.5 µm has 952 nodes, at 0.65 µm 496].
    #[arg(long, value_parser = choice::<MeshKind>)]
    pub mesh: Option<MeshKind>,
    /// Global area constraint k_A, N/m: E = k_A·(A − A0)²/(2·A0) [default: the scenario's first
    /// cell's, else 0 = none].
    #[arg(long, value_name = "N_PER_M", allow_hyphen_values = true)]
    pub area_stiffness: Option<f64>,
    /// Global volume constraint k_V, N/m²: E = k_V·(V − V0)²/(2·V0) [default: the scenario's
    /// first cell's, else 0 = none].
    #[arg(long, value_name = "N_PER_M2", allow_hyphen_values = true)]
    pub volume_stiffness: Option<f64>,
    /// Bending stiffness k_b of each mesh edge, J: E = k_b·(φ − φ0)²/2 with φ the dihedral angle
    /// [default: the scenario's first cell's, else 0 = none; a red cell's κ ≈ 2e-19 J gives
    /// k_b = 2κ/√3 ≈ 2.3e-19 J].
    #[arg(long, value_name = "J", allow_hyphen_values = true)]
    pub bending_stiffness: Option<f64>,
    /// Local area stiffness k_a of each triangle, N/m: E = k_a·(A_t − A_t0)²/(2·A_t0)
    /// [default: the scenario's first cell's, else 0 = none].
    #[arg(long, value_name = "N_PER_M", allow_hyphen_values = true)]
    pub local_area_stiffness: Option<f64>,
}

/// Options of `magbeads stretch`.
#[derive(Args, Debug)]
pub struct StretchArgs {
    /// Forces per patch in newtons: a list `0,20e-12` or a range `START:STOP:STEP` (inclusive).
    #[arg(
        long,
        value_name = "LIST|START:STOP:STEP",
        default_value = "0:200e-12:10e-12",
        allow_hyphen_values = true
    )]
    pub forces: String,
    /// The cell model of the first `[[cells]]` entry of this scenario, unless the cell options
    /// say otherwise.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub cell: CellModelArgs,
    /// A force is relaxed when the largest node speed is below this, m/s.
    #[arg(
        long,
        value_name = "M_PER_S",
        default_value_t = 1e-7,
        allow_hyphen_values = true
    )]
    pub tolerance_m_per_s: f64,
    /// Fit the constants so that the curve is nearest the measured data: one factor on every
    /// stiffness (ks and k1; zone ratios kept), then for linear-quadratic a factor on k1 alone,
    /// each by 12 curves of a golden-section search over 0.05–20, the given constants a
    /// candidate too (a coarser --spacing makes it faster).
    #[arg(long)]
    pub calibrate: bool,
    /// Write stretch.csv, summary.json and stretch.png into this folder.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Format of the results on standard output.
    #[arg(long, value_enum, default_value_t)]
    pub format: Format,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
}

/// Options of `magbeads field`.
#[derive(Args, Debug)]
#[group(id = "where", required = true, multiple = false, args = ["point", "line", "points"])]
pub struct FieldArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// One point X,Y,Z in metres.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub point: Option<String>,
    /// N points evenly spaced on a segment from X0,Y0,Z0 to X1,Y1,Z1 (metres), both ends included.
    #[arg(long, value_name = "X0,Y0,Z0:X1,Y1,Z1:N", allow_hyphen_values = true)]
    pub line: Option<String>,
    /// CSV file of points with the header `x,y,z` (metres).
    #[arg(long, value_name = "FILE.csv")]
    pub points: Option<PathBuf>,
    /// Output format (CSV columns x,y,z,bx,by,bz,dbx_dx,…,dbz_dz in SI units).
    #[arg(long, value_enum, default_value_t)]
    pub format: Format,
}

/// Options of `magbeads held-chain`.
#[derive(Args, Debug)]
pub struct HeldChainArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Beads in the column, stacked from the floor (10 span the default 20 µm channel).
    #[arg(long, default_value_t = 10)]
    pub beads: usize,
    /// Where the column stands, X,Y in metres.
    #[arg(
        long,
        value_name = "X,Y",
        default_value = "0,0",
        allow_hyphen_values = true
    )]
    pub at: String,
    /// Drag models to compare, comma-separated (`free-draining`, `brinkman`, `rpy-slit`); default: the
    /// scenario's `fluid.hydrodynamics`.
    #[arg(long, value_name = "LIST")]
    pub models: Option<String>,
    /// Instead of the drags at --at, the chain's equilibrium y0 (m) at x of --at: where the
    /// magnet's pull on the held column balances its drag, per model and bias.
    #[arg(long)]
    pub equilibrium: bool,
    /// Bias flux densities along +z for --equilibrium, comma-separated, T (default: the first
    /// phase's bias).
    #[arg(
        long,
        value_name = "LIST",
        requires = "equilibrium",
        allow_hyphen_values = true
    )]
    pub bias: Option<String>,
    /// Output format (CSV columns model,bead,z_m,drag_x_N,drag_y_N,drag_z_N; with
    /// --equilibrium model,bias_T,y0_m).
    #[arg(long, value_enum, default_value_t)]
    pub format: Format,
}

/// Options of `magbeads scenario`.
#[derive(Args, Debug)]
pub struct ScenarioCmdArgs {
    /// Write the built-in default scenario as a commented TOML file to standard output.
    #[arg(long, conflicts_with_all = ["check", "set"])]
    pub print_default: bool,
    /// Validate a scenario file (with any --set overrides) and print its resolved form.
    #[arg(long, value_name = "FILE")]
    pub check: Option<PathBuf>,
    /// Override one scenario key (repeatable), as for the other subcommands; without --check
    /// the edited built-in default is checked.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}
