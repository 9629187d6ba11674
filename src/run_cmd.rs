//! `magbeads run`: a dynamic simulation in physical time, with frames (ParaView), observables,
//! chain table, summary, pictures, progress, checkpoints and resume.

use crate::cli::RunArgs;
use crate::input::{bad, load_scenario, points_of, read_csv, refuse_close_pairs};
use crate::output::{counts, is_nonempty_dir, OutDir};
use crate::plot::{bead_views, draw_scatter};
use crate::progress::{Progress, Reporter};
use crate::vtk::{pvd, vtu_with_lines, PointArray};
use magbeads_core::analysis::{chains_of, ChainStats, Observables};
use magbeads_core::checkpoint::{
    Checkpoint, CHECKPOINT_BINARY_FILE, CHECKPOINT_FILE, CHECKPOINT_FORMAT,
};
use magbeads_core::dynamics::neighbors::deepest_overlap;
use magbeads_core::dynamics::{DynamicsError, Simulation};
use magbeads_core::run::{drive, Control, DriveError, Observer, Outcome, Protocol};
use magbeads_core::scenario::limits::{measured_peak_bytes, memory_limit_bytes};
use magbeads_core::scenario::{CheckpointEncoding, Scenario};
use magbeads_core::DVec3;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Set by Ctrl-C: stop after the current step and write a checkpoint.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

fn default_out() -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    PathBuf::from("runs").join(format!("run-{secs}"))
}

/// The run's sizes against the resource limits, for `beads` beads (the placement's if `None`).
pub fn check_limits(s: &Scenario, beads: Option<usize>) -> anyhow::Result<()> {
    s.check_run_limits(beads, memory_limit_bytes())
        .map(|_| ())
        .map_err(|(key, msg)| bad(format!("{key}: {msg}")))
}

/// The run's peak resident memory so far beside the estimate the limits were checked with,
/// for `beads` beads: one line.
fn memory_words(s: &Scenario, beads: usize) -> String {
    let estimate = s.run_estimate(Some(beads)).memory_bytes;
    match measured_peak_bytes() {
        Some(peak) => format!(
            "peak memory {:.1} MB (estimate {:.1} MB)",
            peak / 1e6,
            estimate / 1e6
        ),
        None => format!(
            "peak memory not measurable here (estimate {:.1} MB)",
            estimate / 1e6
        ),
    }
}

/// Initial positions from the scenario, m: the file of `run.positions_csv` (columns x, y, z)
/// or the random placement from the seed; all inside the channel, none overlapping another by
/// more than `dynamics.max_overlap`, none inside a cell. Errors are
/// [`crate::input::InputError`]s naming the key, the file and its lines.
pub fn initial_positions(s: &Scenario) -> anyhow::Result<Vec<DVec3>> {
    let a = s.beads.radius_m.mean_m();
    let pos = if s.run.positions_csv.is_empty() {
        check_limits(s, None)?;
        s.random_positions()
            .map_err(|e| bad(format!("run.bead_density: {e}")))?
    } else {
        let path = Path::new(&s.run.positions_csv);
        let csv = read_csv(path, &["x", "y", "z"])
            .map_err(|e| bad(format!("run.positions_csv: {e:#}")))?;
        check_limits(s, Some(csv.rows.len()))?;
        let fraction = s.dynamics.max_overlap;
        if s.beads.radius_m.is_fixed() {
            let closest = 2.0 * a * (1.0 - fraction);
            refuse_close_pairs(
                path,
                &csv,
                closest,
                "beads",
                &format!("centres must be at least 2·beads.radius_m·(1 − dynamics.max_overlap) = {closest:e} m apart"),
            )
            .map_err(|e| bad(format!("run.positions_csv: {e:#}")))?;
        }
        let pos = points_of(&csv);
        let radii = s.bead_radii(pos.len());
        let polydisperse = !s.beads.radius_m.is_fixed();
        if let Some((i, j, d, contact)) = polydisperse
            .then(|| deepest_overlap(&pos, &radii, fraction))
            .flatten()
        {
            return Err(bad(format!(
                "run.positions_csv: {}: beads on lines {} and {} overlap ({d:e} m apart; with the radii drawn from beads.radius_m their centres must be at least (a_i + a_j)·(1 − dynamics.max_overlap) = {:e} m apart)",
                path.display(),
                csv.lines[i],
                csv.lines[j],
                contact * (1.0 - fraction)
            )));
        }
        pos
    };
    let (walls, half_len) = (s.walls(), 0.5 * s.channel.length_m);
    let radii = s.bead_radii(pos.len());
    if let Some(i) = (0..pos.len())
        .position(|i| walls.overlap(radii[i], pos[i]) > 0.0 || pos[i].y.abs() > half_len)
    {
        return Err(bad(format!(
            "run.positions_csv: bead {} at {:?} m is not inside the channel",
            i + 1,
            pos[i].to_array()
        )));
    }
    if pos.is_empty() {
        return Err(bad(
            "run.bead_density: no beads to simulate (bead_density or bead_count gives 0)",
        ));
    }
    for (k, clear) in s.cell_keep_clear().iter().enumerate() {
        for (i, p) in pos.iter().enumerate() {
            if clear.iter().any(|(q, r)| (*p - *q).length() < r + radii[i]) {
                return Err(bad(format!(
                    "cells[{k}].center_m: the cell overlaps bead {} of run.positions_csv at {:?} m at the start",
                    i + 1,
                    p.to_array()
                )));
            }
        }
    }
    Ok(pos)
}

/// The newest of the files `names` in `dir` that exist.
fn newest_of(dir: &Path, names: [&str; 2]) -> Option<PathBuf> {
    names
        .iter()
        .map(|n| dir.join(n))
        .filter(|p| p.is_file())
        .max_by_key(|p| p.metadata().and_then(|m| m.modified()).ok())
}

/// The checkpoint of the run folder `dir`: `checkpoint.json` or `checkpoint.bin`, the newer
/// where both exist.
pub fn checkpoint_in(dir: &Path) -> Option<PathBuf> {
    newest_of(dir, [CHECKPOINT_FILE, CHECKPOINT_BINARY_FILE])
}

/// Reads and checks the checkpoint of the run in `dir`.
pub fn read_checkpoint(dir: &Path) -> anyhow::Result<(Scenario, Checkpoint)> {
    let Some(file) = checkpoint_in(dir) else {
        return Err(bad(if dir.is_dir() {
            format!(
                "{}: no {CHECKPOINT_FILE} or {CHECKPOINT_BINARY_FILE} there: the run stopped before its first checkpoint (or the folder holds no magbeads run); start over in a new --out, or remove the folder first",
                dir.display()
            )
        } else {
            format!("{}: no such folder, so nothing to resume", dir.display())
        }));
    };
    read_checkpoint_file(&file)
}

/// Reads and checks the checkpoint `file`.
fn read_checkpoint_file(file: &Path) -> anyhow::Result<(Scenario, Checkpoint)> {
    let bytes = std::fs::read(file).map_err(|e| {
        bad(format!(
            "{}: cannot read the checkpoint to resume: {e}",
            file.display()
        ))
    })?;
    Checkpoint::parse_bytes(&bytes, &file.display().to_string()).map_err(bad)
}

/// Writes `summary.json` of a run that failed, with the reason, and returns the error.
fn failed(out: &OutDir, sim: &Simulation, s: &Scenario, e: DynamicsError) -> anyhow::Error {
    let reason = match e {
        DynamicsError::Field(_) | DynamicsError::Induction(_) => {
            format!("at t = {:e} s: {e}", sim.state.time_s)
        }
        DynamicsError::NonFinite { .. } | DynamicsError::StepTooSmall { .. } => e.to_string(),
    };
    let summary = json!({
        "status": "failed",
        "reason": reason,
        "magbeads_version": env!("CARGO_PKG_VERSION"),
        "seed": s.seed,
        "time_s": sim.state.time_s,
        "steps": sim.state.steps,
        "scenario_toml": s.to_toml(),
    });
    if let Err(w) = out.write("summary.json", format!("{summary:#}").as_bytes()) {
        return anyhow::anyhow!("{reason} (and summary.json could not be written: {w:#})");
    }
    anyhow::anyhow!("{reason} (summary.json marks the run failed)")
}

/// How a run begins.
pub enum Start {
    /// From the scenario's initial positions.
    Fresh,
    /// From a checkpoint (of this run, or of a run of the scenario's first phases).
    Checkpoint(Box<Checkpoint>),
}

/// One run: its scenario, its folder and how it begins.
pub struct RunJob {
    /// The resolved scenario.
    pub scenario: Scenario,
    /// The run's folder.
    pub out: PathBuf,
    /// How the run begins.
    pub start: Start,
    /// No progress bar and no closing line.
    pub quiet: bool,
    /// Write a checkpoint and stop after this many steps (tests of resume).
    pub stop_after_steps: Option<u64>,
    /// Also write [`BRANCH_POINT`]: the state at the end before its last frame, from which a
    /// run with more phases continues (its own frame there has the next phase's bias).
    pub save_branch_point: bool,
    /// Where the run reports its progress every few seconds (a sweep's or design's display).
    pub report: Option<Reporter>,
}

/// Checkpoint of a run at its end, before the last frame: where longer runs branch off
/// (`branch_point.bin` with binary checkpoints).
pub const BRANCH_POINT: &str = "branch_point.json";
/// [`BRANCH_POINT`] with binary checkpoints.
const BRANCH_POINT_BINARY: &str = "branch_point.bin";

/// What a run saves of its state.
#[derive(Clone, Copy)]
enum SavedFile {
    /// Its checkpoint, to resume.
    Checkpoint,
    /// Its branch point.
    BranchPoint,
}

impl SavedFile {
    /// The file name of this kind in `encoding`.
    fn file(self, encoding: CheckpointEncoding) -> &'static str {
        match (self, encoding) {
            (SavedFile::Checkpoint, e) => Checkpoint::file_name(e),
            (SavedFile::BranchPoint, CheckpointEncoding::Json) => BRANCH_POINT,
            (SavedFile::BranchPoint, CheckpointEncoding::Binary) => BRANCH_POINT_BINARY,
        }
    }
}

/// How a run ended.
pub enum RunEnd {
    /// Simulated to the end of its last phase; results written.
    Complete,
    /// Stopped by Ctrl-C or `stop_after_steps`; a checkpoint is written.
    Stopped,
}

/// Whether Ctrl-C was pressed (the run loops then stop at their next step).
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// Makes Ctrl-C request a stop at the next step instead of killing the process.
pub fn catch_interrupt() {
    let _ = ctrlc::set_handler(request_stop);
}

/// Asks every run of this process to stop at its next step and write its checkpoint (what
/// Ctrl-C does; a host that handles the signal itself, like Python, calls this).
pub fn request_stop() {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// Withdraws a stop request, so that the next runs go on (a host that keeps running after a
/// stop calls this before it starts new work).
pub fn clear_stop() {
    INTERRUPTED.store(false, Ordering::SeqCst);
}

/// The start of a run of `full` from the branch point of a finished run in `prefix` of the same
/// scenario cut after its first phases: the prefix's frames before its end are linked into
/// `out` and the state continues under `full` exactly as the uncut run would at that time (the
/// cut run's frames are the first frames of the whole run, and a phase always starts with a
/// frame, which the branch writes with its own phase's bias).
pub fn branch_start(prefix: &Path, full: &Scenario, out: &Path) -> anyhow::Result<Start> {
    let point = newest_of(prefix, [BRANCH_POINT, BRANCH_POINT_BINARY])
        .unwrap_or_else(|| prefix.join(BRANCH_POINT));
    let (s, cp) = read_checkpoint_file(&point)?;
    let k = s.run.phases.len();
    let mut cut = full.clone();
    cut.run.phases.truncate(k);
    if cut != s || full.run.phases.len() <= k {
        return Err(anyhow::anyhow!(
            "{}: not a run of the first phases of this scenario",
            prefix.display()
        ));
    }
    let end = *s.run.phase_ends().last().expect("validated: a phase");
    if (cp.state.time_s - end).abs() > 1e-12 * end {
        return Err(anyhow::anyhow!(
            "{}: stopped at t = {} s before its end at {end} s",
            prefix.display(),
            cp.state.time_s
        ));
    }
    std::fs::create_dir_all(out.join("frames"))?;
    for (_, name) in &cp.frames {
        let (from, to) = (prefix.join(name), out.join(name));
        if !to.exists() && std::fs::hard_link(&from, &to).is_err() {
            std::fs::copy(&from, &to).map_err(|e| {
                anyhow::anyhow!("cannot copy {} to {}: {e}", from.display(), to.display())
            })?;
        }
    }
    Ok(Start::Checkpoint(Box::new(cp)))
}

/// Whether the run folder `dir` holds a complete run (its summary.json says so; written last).
pub fn is_complete(dir: &Path) -> bool {
    std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|v| v["status"] == "complete")
}

/// Runs the subcommand.
pub fn run(a: &RunArgs) -> anyhow::Result<()> {
    let out_path = a.out.clone().unwrap_or_else(default_out);
    let (scenario, start) = if a.resume {
        if a.scenario.scenario.is_some() || !a.scenario.set.is_empty() {
            return Err(bad("--resume continues with the scenario stored in the checkpoint: drop --scenario and --set"));
        }
        if is_complete(&out_path) {
            return Err(bad(format!(
                "{}: the run there is complete (summary.json), nothing to resume",
                out_path.display()
            )));
        }
        let (s, cp) = read_checkpoint(&out_path)?;
        (s, Start::Checkpoint(Box::new(cp)))
    } else {
        if is_nonempty_dir(&out_path) {
            return Err(bad(format!(
                "{} is not empty: continue a stopped run there with --resume, or choose another --out",
                out_path.display()
            )));
        }
        (load_scenario(&a.scenario)?, Start::Fresh)
    };
    catch_interrupt();
    let job = RunJob {
        scenario,
        out: out_path.clone(),
        start,
        quiet: a.quiet,
        stop_after_steps: a.stop_after_steps,
        save_branch_point: false,
        report: None,
    };
    match execute(job)? {
        RunEnd::Complete => Ok(()),
        RunEnd::Stopped => {
            eprintln!(
                "checkpoint written: continue with `magbeads run --out {} --resume`",
                out_path.display()
            );
            std::process::exit(130);
        }
    }
}

/// Runs one job to its end or to a stop, writing its folder.
pub fn execute(mut job: RunJob) -> anyhow::Result<RunEnd> {
    let start = std::mem::replace(&mut job.start, Start::Fresh);
    let s = &job.scenario;
    let (mut sim, saved) = match start {
        Start::Checkpoint(cp) => {
            let cp = *cp;
            let saved = Saved {
                frames: cp.frames,
                rows: cp.rows,
                next_frame: cp.next_frame,
                wall_s: cp.wall_s,
            };
            (s.simulation_from(cp.state), saved)
        }
        Start::Fresh => (s.simulation(initial_positions(s)?), Saved::default()),
    };
    let out = OutDir::create(&job.out)?;
    std::fs::create_dir_all(out.file("frames"))
        .map_err(|e| bad(format!("--out: cannot create the frames folder: {e}")))?;
    let mut protocol = Protocol::new(s, saved.next_frame);
    let mut writer = RunWriter::new(&job, out, saved, protocol.total_s());
    writer.particles = particles_in_words(&sim, !job.quiet);
    match drive(&mut sim, &mut protocol, &mut writer) {
        Ok(Outcome::Complete) => {}
        Ok(Outcome::Stopped) => return Ok(RunEnd::Stopped),
        Err(DriveError::Dynamics(e)) => return Err(failed(&writer.out, &sim, s, e)),
        Err(DriveError::Observer(e)) => return Err(e),
    }
    writer.finish(&mut sim, protocol.next_frame())?;
    Ok(RunEnd::Complete)
}

/// The particles of `sim` in words ("716 beads", "716 beads + 556 cell nodes"); with `say`
/// also what the cells cost, at the start.
fn particles_in_words(sim: &Simulation, say: bool) -> String {
    let n = sim.state.pos.len();
    let beads = (0..n)
        .filter(|&i| sim.species[sim.state.species_of[i] as usize].bead)
        .count();
    let nodes = n - beads;
    if nodes == 0 {
        return format!("{beads} beads");
    }
    if say {
        eprintln!(
            "{nodes} cell nodes among {beads} beads: the membrane's stiff terms hold the step down and every step solves the cells' coupled nodes, so expect a run several times slower than with the beads alone"
        );
    }
    format!("{beads} beads + {nodes} cell nodes")
}

/// What a run has written before this session: frames, observables rows, the frame counter,
/// the wall time.
#[derive(Default)]
struct Saved {
    frames: Vec<(f64, String)>,
    rows: Vec<String>,
    next_frame: usize,
    wall_s: f64,
}

/// The run's output as the protocol goes: frames and observables, progress, checkpoints,
/// the stop requests.
struct RunWriter<'a> {
    job: &'a RunJob,
    out: OutDir,
    bond_ids: Vec<(u32, u32)>,
    saved: Saved,
    /// The last frame's observables and chains.
    last: Option<(Observables, ChainStats)>,
    bar: Progress,
    eta: crate::eta::Eta,
    /// When the progress was last reported to `job.report`.
    last_report: Instant,
    total_s: f64,
    start: Instant,
    last_checkpoint: Instant,
    steps_this_session: u64,
    /// The particles in words: "716 beads" or "716 beads + 556 cell nodes".
    particles: String,
}

impl<'a> RunWriter<'a> {
    fn new(job: &'a RunJob, out: OutDir, saved: Saved, total_s: f64) -> RunWriter<'a> {
        let bar = Progress::new(
            job.quiet,
            1000,
            "{bar:30} {percent:>3}% {msg} [{elapsed_precise}]",
            "run: ",
        );
        RunWriter {
            bond_ids: job.scenario.cell_bond_ids(),
            job,
            out,
            saved,
            last: None,
            bar,
            eta: crate::eta::Eta::default(),
            total_s,
            start: Instant::now(),
            last_checkpoint: Instant::now(),
            last_report: Instant::now(),
            steps_this_session: 0,
            particles: String::new(),
        }
    }

    /// Writes the checkpoint `file` of `sim` with `next_frame` frames written.
    fn save_as(&self, kind: SavedFile, sim: &Simulation, next_frame: usize) -> anyhow::Result<()> {
        let cp = Checkpoint {
            format: CHECKPOINT_FORMAT,
            magbeads_version: env!("CARGO_PKG_VERSION").into(),
            scenario_toml: self.job.scenario.to_toml(),
            state: sim.checkpoint_state(),
            frames: self.saved.frames.clone(),
            rows: self.saved.rows.clone(),
            next_frame,
            wall_s: self.saved.wall_s + self.start.elapsed().as_secs_f64(),
        };
        let encoding = self.job.scenario.run.checkpoint_encoding;
        self.out.write(kind.file(encoding), &cp.encode(encoding))
    }

    /// The progress bar's message after a step, and the short line to `job.report` every
    /// few seconds.
    fn show_progress(&mut self, sim: &Simulation) {
        let (t, total) = (sim.state.time_s, self.total_s);
        let wall = self.start.elapsed().as_secs_f64();
        let left = self
            .eta
            .update(wall, t, total)
            .map_or("ETA: not yet known".into(), |l| l.to_string());
        if let Some(report) = &self.job.report {
            if self.last_report.elapsed() > Duration::from_secs(2) {
                self.last_report = Instant::now();
                report(&format!("t = {t:.4} s of {total} s, {left}"));
            }
        }
        self.bar.set(
            (1000.0 * t / total) as u64,
            format!(
                "t = {t:.4} s, dt = {:.2e} s ({}), {}, {:.0} steps/s, {left}",
                sim.state.dt_s,
                sim.limiter,
                self.particles,
                self.steps_this_session as f64 / wall.max(1e-9)
            ),
        );
    }

    /// Saves the checkpoint of a stopped run and says where it stopped.
    fn stop(&self, sim: &Simulation, next_frame: usize) -> anyhow::Result<()> {
        self.save_as(SavedFile::Checkpoint, sim, next_frame)?;
        self.bar.abandon();
        if !self.job.quiet {
            eprintln!(
                "steps limited by: {}; rejected by: {}",
                counts(&sim.state.step_limiters),
                counts(&sim.state.step_rejections)
            );
            eprintln!(
                "stopped at t = {:.6e} s after {} steps",
                sim.state.time_s, sim.state.steps,
            );
            eprintln!("{}", memory_words(&self.job.scenario, sim.state.pos.len()));
        }
        Ok(())
    }

    /// The results of the finished run: chain table, pictures, summary, then the checkpoint
    /// at the end (after the summary: a checkpoint at the end exists only beside a complete
    /// summary, so a run killed before it resumes from a state whose last frame is still to
    /// be written).
    fn finish(mut self, sim: &mut Simulation, next_frame: usize) -> anyhow::Result<()> {
        self.bar.finish();
        let s = &self.job.scenario;
        let (obs, stats) = match self.last.take() {
            Some(last) => last,
            None => {
                sim.evaluate().map_err(|e| failed(&self.out, sim, s, e))?;
                let stats = chains_of(sim);
                (Observables::of(sim, &stats), stats)
            }
        };
        let session = self.start.elapsed().as_secs_f64();
        write_final(
            &self.out,
            sim,
            s,
            &obs,
            &stats,
            [self.saved.wall_s + session, session],
        )?;
        self.save_as(SavedFile::Checkpoint, sim, next_frame)?;
        if !self.job.quiet {
            eprintln!(
                "done: t = {:.3} s in {} steps; {} chains ({}), {} beads, {} washed out; results in {}",
                obs.time_s,
                sim.state.steps,
                obs.chains,
                chain_words(&obs),
                obs.beads,
                obs.washed_out,
                self.job.out.display()
            );
            eprintln!("{}", memory_words(s, sim.state.pos.len()));
        }
        Ok(())
    }
}

impl Observer for RunWriter<'_> {
    type Error = anyhow::Error;

    /// Writes the branch point once: a run resumed from its final checkpoint is past it.
    fn reached_end(&mut self, sim: &Simulation, next_frame: usize) -> anyhow::Result<()> {
        let encoding = self.job.scenario.run.checkpoint_encoding;
        let point = SavedFile::BranchPoint.file(encoding);
        if self.job.save_branch_point && !self.out.file(point).exists() {
            self.save_as(SavedFile::BranchPoint, sim, next_frame)?;
        }
        Ok(())
    }

    fn frame(&mut self, sim: &mut Simulation) -> anyhow::Result<()> {
        let frame = write_frame(
            &self.out,
            sim,
            &self.job.scenario,
            &self.bond_ids,
            &mut self.saved.frames,
            &mut self.saved.rows,
        )?;
        self.last = Some(frame);
        Ok(())
    }

    fn stepped(&mut self, sim: &Simulation, next_frame: usize) -> anyhow::Result<Control> {
        self.steps_this_session += 1;
        self.show_progress(sim);
        let stop_requested = self
            .job
            .stop_after_steps
            .is_some_and(|n| self.steps_this_session >= n);
        if interrupted() || stop_requested {
            self.stop(sim, next_frame)?;
            return Ok(Control::Stop);
        }
        let interval = Duration::from_secs_f64(self.job.scenario.run.checkpoint_interval_s);
        if self.last_checkpoint.elapsed() > interval {
            self.save_as(SavedFile::Checkpoint, sim, next_frame)?;
            self.last_checkpoint = Instant::now();
        }
        Ok(Control::Continue)
    }
}

/// Analyses the current (evaluated) state, writes its VTU file (with the cells' bonds between
/// the particles of stable ids `bond_ids` as lines), updates the collection and the
/// observables CSV.
fn write_frame(
    out: &OutDir,
    sim: &mut Simulation,
    s: &Scenario,
    bond_ids: &[(u32, u32)],
    frames: &mut Vec<(f64, String)>,
    rows: &mut Vec<String>,
) -> anyhow::Result<(Observables, ChainStats)> {
    let stats = chains_of(sim);
    let obs = Observables::of(sim, &stats);
    let n = sim.state.pos.len();
    let mut chain_id = vec![-1i32; n];
    for (c, ch) in stats.chains.iter().enumerate() {
        for &i in &ch.members {
            chain_id[i] = c as i32;
        }
    }
    let v3 = |v: &[DVec3]| v.iter().map(|x| x.to_array()).collect::<Vec<_>>();
    let magnetic = sim.force_of_terms(|t| t == "gradient" || t == "dipolar");
    let contact = sim.force_of_terms(|t| t == "walls" || t == "contacts" || t == "obstacles");
    let joined_bonds = sim.joined_bond_ids();
    let sim = &*sim;
    let e = &sim.eval;
    let drag: Vec<DVec3> = (0..n).map(|i| sim.drag_on(i)).collect();
    let name = format!("frames/frame_{:06}.vtu", frames.len());
    let ids = &sim.state.ids;
    let index = |id: u32| ids.binary_search(&id).ok().map(|i| i as u32);
    let lines: Vec<(u32, u32)> = (bond_ids.iter().chain(&joined_bonds))
        .filter_map(|&(a, b)| Some((index(a)?, index(b)?)))
        .collect();
    let text = vtu_with_lines(
        &v3(&sim.state.pos),
        &[
            PointArray::Scalar("radius_m", (0..n).map(|i| sim.radius_of(i)).collect()),
            PointArray::Int(
                "species",
                sim.state.species_of.iter().map(|&k| k as i32).collect(),
            ),
            PointArray::Int("cell_id", sim.joined_body_of()),
            PointArray::Int("fate", crate::cells_out::fate_so_far(sim, s)),
            PointArray::Vector("moment_A_m2", v3(&sim.state.moment)),
            PointArray::Vector("force_N", v3(&e.force)),
            PointArray::Vector("magnetic_force_N", v3(&magnetic)),
            PointArray::Vector("contact_force_N", v3(&contact)),
            PointArray::Vector("drag_N", v3(&drag)),
            PointArray::Vector("velocity_m_per_s", v3(&e.velocity)),
            PointArray::Int("chain_id", chain_id),
            PointArray::Int("bead_id", sim.state.ids.iter().map(|&i| i as i32).collect()),
        ],
        &lines,
        s.run.frame_encoding,
    );
    out.write(&name, text.as_bytes())?;
    frames.push((sim.state.time_s, name));
    out.write("beads.pvd", pvd(frames).as_bytes())?;
    rows.push(obs.csv_row());
    let mut csv = String::from(Observables::HEADER);
    csv.push('\n');
    for r in rows.iter() {
        csv.push_str(r);
        csv.push('\n');
    }
    out.write("observables.csv", csv.as_bytes())?;
    Ok((obs, stats))
}

/// The mean gap and thickness in words, or what is undefined.
fn chain_words(obs: &Observables) -> String {
    let gap = match obs.mean_gap_m {
        Some(g) => format!("mean gap {:.2} µm", g * 1e6),
        None => "no gap (fewer than two chains)".into(),
    };
    match obs.mean_thickness {
        Some(t) => format!("{gap}, thickness {t:.2}"),
        None => gap,
    }
}

/// `chains.csv`: a row per chain of the final state.
fn write_chains(out: &OutDir, stats: &ChainStats) -> anyhow::Result<()> {
    let mut csv =
        String::from("chain,x_m,y_m,length_m,thickness,half_width_m,spans_height,beads\n");
    for (c, ch) in stats.chains.iter().enumerate() {
        csv.push_str(&format!(
            "{c},{:e},{:e},{:e},{},{:e},{},{}\n",
            ch.x_m,
            ch.y_m,
            ch.length_m,
            ch.thickness,
            ch.half_width_m,
            ch.spans_height,
            ch.members.len()
        ));
    }
    out.write("chains.csv", csv.as_bytes())?;
    Ok(())
}

/// Chain table, cells, pictures and summary of the final frame (the summary last). `wall`
/// (s): the run's whole wall time (with the sessions before a resume or a branch point) and
/// this session's.
fn write_final(
    out: &OutDir,
    sim: &Simulation,
    s: &Scenario,
    obs: &Observables,
    stats: &ChainStats,
    wall: [f64; 2],
) -> anyhow::Result<()> {
    write_chains(out, stats)?;
    let st = &sim.state;
    let flow = s.flow();
    let cells = crate::cells_out::write_cells(out, sim, s)?;
    let mut summary = json!({
        "status": "complete",
        "magbeads_version": env!("CARGO_PKG_VERSION"),
        "seed": s.seed,
        "wall_time_s": wall[0],
        "session_wall_time_s": wall[1],
        "steps": st.steps,
        "rejected_steps": st.rejected,
        "smallest_step_s": st.dt_range_s[0],
        "largest_step_s": st.dt_range_s[1],
        "induction_iterations": st.induction_iterations,
        "cg_iterations": st.cg_iterations,
        "multi_rate_steps": st.multi_rate_steps,
        "inner_steps": st.inner_steps,
        "step_limiters": st.step_limiters,
        "step_rejections": st.step_rejections,
        "stage_times_s": sim.times,
        "dipole_solver": {
            "name": sim.dipoles.report.name,
            "parameters": sim.dipoles.report.parameters.iter().map(|(k, v)| (k.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
            "estimated_rms_force_error": sim.dipoles.report.estimated_rms_force_error,
            "measured_rms_force_error": sim.dipoles.report.measured_rms_force_error,
            "measured_rms_field_error": sim.dipoles.report.measured_rms_field_error,
            "spot_check": if sim.dipoles.report.name == "direct" { "exact direct sum: no approximation error" } else { "measured against the exact direct sum at each tuning" },
            "tunings": sim.dipoles.report.tunings,
            "tuning_history": &sim.state.dipole_tunings,
        },
        "flow": {
            "particle_reynolds": flow.particle_reynolds(s.beads.radius_m.mean_m()),
            "channel_reynolds": flow.channel_reynolds(),
            "stokes_number": flow.stokes_number(s.beads.radius_m.mean_m(), s.beads.density_kg_per_m3),
        },
        "final": obs,
        "scenario_toml": s.to_toml(),
    });
    if let Some(cells) = cells {
        summary["cells"] = cells;
    }
    let mut colour = vec![-1i64; st.pos.len()];
    for (c, ch) in stats.chains.iter().enumerate() {
        for &i in &ch.members {
            colour[i] = c as i64;
        }
    }
    let title = format!(
        "t = {:.3} s: {} chains, {}",
        obs.time_s,
        obs.chains,
        chain_words(obs)
    );
    let pos: Vec<[f64; 3]> = st.pos.iter().map(|p| p.to_array()).collect();
    let (top, side, width) = bead_views(&pos, &colour, &s.channel, &title);
    out.write_png("top_view.png", |p| draw_scatter(p, &top, width, 420))?;
    out.write_png("side_view.png", |p| draw_scatter(p, &side, width, 300))?;
    summary["memory"] = json!({
        "estimated_peak_bytes": s.run_estimate(Some(st.pos.len())).memory_bytes,
        "measured_peak_bytes": measured_peak_bytes(),
        "measured_by": "VmHWM of /proc/self/status: this process's peak resident set (null where unreadable)",
    });
    // Last: a complete summary.json marks a complete run folder.
    out.write(
        "summary.json",
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(())
}
