//! `magbeads.Simulation`: a dynamic run of a scenario, stepped and steered from Python, with
//! the command line's physics, protocol (phases, bias, inflow, adhesion) and checkpoints.

use crate::arrays::{vectors, vectors_out};
use crate::errors::{command_line_error, computation_error, scenario_error};
use crate::scenario::Scenario;
use magbeads_core::analysis::{chains_of, Observables};
use magbeads_core::checkpoint::{Checkpoint, CHECKPOINT_BINARY_FILE, CHECKPOINT_FILE};
use magbeads_core::dynamics::neighbors::deepest_overlap;
use magbeads_core::dynamics::Simulation as CoreSimulation;
use magbeads_core::run::Protocol;
use magbeads_core::scenario::limits::memory_limit_bytes;
use magbeads_core::DVec3;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Longest stretch of stepping between two looks at Ctrl-C and the progress line.
const SLICE: Duration = Duration::from_millis(200);

/// A dynamic simulation of a scenario in physical time: beads (and cells) in the magnet's
/// field and the flow, through the scenario's phases.
///
/// Example:
///     >>> s = magbeads.Scenario.default()
///     >>> s.set("run.bead_count", 50)
///     >>> sim = magbeads.Simulation(s)
///     >>> sim.run(until_s=1e-3, progress=False)
///     >>> sim.time_s
///     0.001
#[pyclass(module = "magbeads")]
pub struct Simulation {
    sim: CoreSimulation,
    protocol: Protocol,
    scenario: magbeads_core::scenario::Scenario,
    /// `state.steps` at the last evaluation made for reading (forces, observables).
    evaluated_at: Option<u64>,
    wall_s: f64,
}

/// Positions given by the caller, checked as the command line checks a positions file: inside
/// the channel and not overlapping beyond `dynamics.max_overlap`.
fn check_positions(s: &magbeads_core::scenario::Scenario, pos: &[DVec3]) -> PyResult<()> {
    if pos.is_empty() {
        return Err(PyValueError::new_err("positions: no beads to simulate"));
    }
    s.check_run_limits(Some(pos.len()), memory_limit_bytes())
        .map_err(|(key, msg)| scenario_error(format!("{key}: {msg}")))?;
    let (walls, half_len) = (s.walls(), 0.5 * s.channel.length_m);
    let radii = s.bead_radii(pos.len());
    if let Some(i) = (0..pos.len())
        .position(|i| walls.overlap(radii[i], pos[i]) > 0.0 || pos[i].y.abs() > half_len)
    {
        return Err(PyValueError::new_err(format!(
            "positions: bead {i} at {:?} m is not inside the channel",
            pos[i].to_array()
        )));
    }
    if let Some((i, j, d, contact)) = deepest_overlap(pos, &radii, s.dynamics.max_overlap) {
        return Err(PyValueError::new_err(format!(
            "positions: beads {i} and {j} are {d:e} m apart, closer than (a_i + a_j)·(1 − dynamics.max_overlap) = {:e} m",
            contact * (1.0 - s.dynamics.max_overlap)
        )));
    }
    Ok(())
}

impl Simulation {
    /// The simulation of scenario `s` from `sim`, with `next_frame` frames behind it.
    fn of(
        s: magbeads_core::scenario::Scenario,
        sim: CoreSimulation,
        next_frame: usize,
        wall_s: f64,
    ) -> Simulation {
        Simulation {
            protocol: Protocol::new(&s, next_frame),
            sim,
            scenario: s,
            evaluated_at: None,
            wall_s,
        }
    }

    /// One step as `magbeads run` takes it: the phase's bias, the adhesive bonds, the cells'
    /// arrivals and departures, then a step of at most `until` (s).
    fn step_to(&mut self, until: f64) -> PyResult<()> {
        let (sim, protocol) = (&mut self.sim, &mut self.protocol);
        let t = sim.state.time_s;
        sim.magnet.bias = protocol.bias_at(t);
        protocol.update_adhesion(sim);
        protocol.update_traffic(sim);
        // No frames are written here, but the state is evaluated at each frame time as
        // `magbeads run` does (`run::drive`: the next mutual-induction solve starts from those
        // moments), and the counter keeps pace, so that steps land on the frame times and a
        // checkpoint knows which frame is next.
        if protocol.frame_due(t) {
            sim.evaluate().map_err(computation_error)?;
            self.evaluated_at = Some(sim.state.steps);
            protocol.frame_written(t);
        }
        let target = protocol.step_target(sim).min(until);
        sim.step(target).map_err(computation_error)?;
        protocol.watch_stall(sim).map_err(computation_error)?;
        Ok(())
    }

    /// Steps until time `until` (s) or for at most [`SLICE`] of wall time, without the GIL.
    fn steps_for_a_while(&mut self, py: Python<'_>, until: f64) -> PyResult<()> {
        let eps = 1e-12 * self.protocol.total_s();
        py.allow_threads(|| {
            let start = Instant::now();
            while self.sim.state.time_s < until - eps && start.elapsed() < SLICE {
                self.step_to(until)?;
            }
            self.wall_s += start.elapsed().as_secs_f64();
            Ok(())
        })
    }

    /// Evaluates the current state once for reading its forces, velocities and observables.
    fn evaluated(&mut self) -> PyResult<&CoreSimulation> {
        let steps = self.sim.state.steps;
        if self.evaluated_at != Some(steps) {
            self.sim.magnet.bias = self.protocol.bias_at(self.sim.state.time_s);
            self.sim.evaluate().map_err(computation_error)?;
            self.evaluated_at = Some(steps);
        }
        Ok(&self.sim)
    }
}

/// A serialisable value as Python objects (through the json module).
fn as_python<'py>(py: Python<'py>, value: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(computation_error)?;
    py.import("json")?.call_method1("loads", (text,))
}

/// The checkpoint file of `path`: the file itself, or the checkpoint of a run folder
/// (`checkpoint.json` or `checkpoint.bin`).
fn checkpoint_file(path: &Path) -> PyResult<PathBuf> {
    if !path.is_dir() {
        return Ok(path.to_path_buf());
    }
    magbeads::checkpoint_in(path).ok_or_else(|| {
        scenario_error(format!(
            "{}: no {CHECKPOINT_FILE} or {CHECKPOINT_BINARY_FILE} there",
            path.display()
        ))
    })
}

#[pymethods]
impl Simulation {
    /// A simulation of `scenario` at time 0 with the beads at `positions` (m, shape (N, 3)),
    /// or else where `magbeads run` puts them (by its code): the file of `run.positions_csv`,
    /// or placed at random from the scenario's seed; the scenario's cells where it has any.
    #[new]
    #[pyo3(signature = (scenario, positions = None))]
    fn new(scenario: &Scenario, positions: Option<&Bound<'_, PyAny>>) -> PyResult<Simulation> {
        let s = scenario.inner.clone();
        let pos = match positions {
            Some(p) => {
                let pos = vectors(p, "positions", false)?;
                check_positions(&s, &pos)?;
                pos
            }
            None => magbeads::initial_positions(&s).map_err(command_line_error)?,
        };
        let sim = s.simulation(pos);
        Ok(Simulation::of(s, sim, 0, 0.0))
    }

    /// Takes one accepted step (its size set by the step control) and returns the new time, s.
    fn step(&mut self, py: Python<'_>) -> PyResult<f64> {
        let total = self.protocol.total_s();
        if self.protocol.finished(self.sim.state.time_s) {
            return Err(PyValueError::new_err(format!(
                "the scenario's phases end at {total} s: nothing left to step"
            )));
        }
        py.allow_threads(|| self.step_to(total))?;
        Ok(self.sim.state.time_s)
    }

    /// Runs to `until_s` (s; default: the end of the scenario's last phase). With `every_s`
    /// and `callback`, calls `callback(sim)` at each multiple of `every_s` and at the end; a
    /// callback that returns `False` stops the run there. `progress` prints a line on stderr
    /// about once a second. Ctrl-C stops between two steps (`KeyboardInterrupt`), the state
    /// consistent: `save_checkpoint` can keep it.
    ///
    /// Example:
    ///     >>> s = magbeads.Scenario.default()
    ///     >>> s.set("run.bead_count", 50)
    ///     >>> sim = magbeads.Simulation(s)
    ///     >>> gaps = []
    ///     >>> sim.run(until_s=2e-3, every_s=1e-3, progress=False,
    ///     ...         callback=lambda s: gaps.append(s.observables()["mean_gap_m"]))
    ///     >>> len(gaps)
    ///     2
    #[pyo3(signature = (until_s = None, every_s = None, callback = None, progress = true))]
    fn run(
        slf: &Bound<'_, Self>,
        until_s: Option<f64>,
        every_s: Option<f64>,
        callback: Option<Bound<'_, PyAny>>,
        progress: bool,
    ) -> PyResult<()> {
        let py = slf.py();
        let (t0, total) = {
            let me = slf.borrow();
            (me.sim.state.time_s, me.protocol.total_s())
        };
        let until = until_s.unwrap_or(total);
        if !(until.is_finite() && until <= total * (1.0 + 1e-12)) {
            return Err(PyValueError::new_err(format!(
                "until_s: wanted a time up to the end of the scenario's phases ({total} s), got {until}"
            )));
        }
        if let Some(e) = every_s.filter(|e| !(e.is_finite() && *e > 0.0)) {
            return Err(PyValueError::new_err(format!(
                "every_s: wanted a positive interval, got {e}"
            )));
        }
        let every = every_s.unwrap_or(f64::INFINITY);
        // Callback times are multiples k·every_s, counted, so that they do not drift.
        let mut k = (t0 / every).floor() + 1.0;
        let mut next_call = k * every;
        let (start, mut last_line) = (Instant::now(), Instant::now());
        loop {
            let t = slf.borrow().sim.state.time_s;
            let eps = 1e-12 * total;
            if t >= until - eps {
                break;
            }
            let stop_at = next_call.min(until);
            slf.borrow_mut().steps_for_a_while(py, stop_at)?;
            py.check_signals()?;
            let t = slf.borrow().sim.state.time_s;
            if progress && last_line.elapsed() > Duration::from_secs(1) {
                last_line = Instant::now();
                let me = slf.borrow();
                let line = format!(
                    "\rmagbeads: t = {t:.4e} s of {until:.4e} s, {} steps, dt {:.2e} s, {:.0} s",
                    me.sim.state.steps,
                    me.sim.state.dt_s,
                    start.elapsed().as_secs_f64()
                );
                py.import("sys")?
                    .getattr("stderr")?
                    .call_method1("write", (line,))?;
            }
            if t >= stop_at - eps && t < until - eps {
                k += 1.0;
                next_call = k * every;
                if let Some(cb) = &callback {
                    let answer = cb.call1((slf,))?;
                    if answer.is_instance_of::<PyBool>() && !answer.extract::<bool>()? {
                        return Ok(());
                    }
                }
            }
        }
        if progress {
            py.import("sys")?
                .getattr("stderr")?
                .call_method1("write", ("\n",))?;
        }
        if let Some(cb) = &callback {
            cb.call1((slf,))?;
        }
        Ok(())
    }

    /// Simulated time, s.
    #[getter]
    fn time_s(&self) -> f64 {
        self.sim.state.time_s
    }

    /// The step size the step control proposes next, s.
    #[getter]
    fn dt_s(&self) -> f64 {
        self.sim.state.dt_s
    }

    /// Accepted steps so far.
    #[getter]
    fn steps(&self) -> u64 {
        self.sim.state.steps
    }

    /// Particle positions (beads and cell nodes), m, shape (N, 3).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vectors_out(py, &self.sim.state.pos)
    }

    /// Magnetic moments of the last solve, A·m², shape (N, 3).
    #[getter]
    fn moments<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vectors_out(py, &self.sim.state.moment)
    }

    /// Force on each particle at the current state, everything but the drag, N, shape (N, 3).
    #[getter]
    fn forces<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(vectors_out(py, &self.evaluated()?.eval.force))
    }

    /// Velocity of each particle at the current state (fluid velocity plus force over
    /// friction), m/s, shape (N, 3).
    #[getter]
    fn velocities<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(vectors_out(py, &self.evaluated()?.eval.velocity))
    }

    /// Stable particle ids (kept across removals), shape (N,).
    #[getter]
    fn ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        self.sim.state.ids.clone().into_pyarray(py)
    }

    /// Species index of each particle (into `species_table`), shape (N,).
    #[getter]
    fn species<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        self.sim.state.species_of.clone().into_pyarray(py)
    }

    /// The species: a list of dicts with `name`, `radius_m`, `bead` (a magnetic bead rather
    /// than a cell's node) and `friction_N_s_per_m`.
    #[getter]
    fn species_table<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.sim
            .species
            .iter()
            .map(|k| {
                let d = PyDict::new(py);
                d.set_item("name", &k.name)?;
                d.set_item("radius_m", k.radius_m)?;
                d.set_item("bead", k.bead)?;
                d.set_item("friction_N_s_per_m", k.friction_n_s_per_m)?;
                Ok(d)
            })
            .collect()
    }

    /// The chains at the current state (as `chains.csv`): a dict with `chains` (each with
    /// `members`, `x_m`, `y_m`, `length_m`, `thickness`, `half_width_m`, `spans_height`),
    /// `singles`, `mean_gap_m`, `mean_spacing_m`, `mean_thickness`, `mean_chain_y_m`,
    /// `spanning` (NaN where undefined).
    fn chains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let stats = chains_of(&self.sim);
        let d = as_python(py, &stats.chains)?;
        let out = PyDict::new(py);
        out.set_item("chains", d)?;
        out.set_item("singles", stats.singles)?;
        out.set_item("mean_gap_m", stats.mean_gap_m)?;
        out.set_item("mean_spacing_m", stats.mean_spacing_m)?;
        out.set_item("mean_thickness", stats.mean_thickness)?;
        out.set_item("mean_chain_y_m", stats.mean_chain_y_m)?;
        out.set_item("spanning", stats.spanning)?;
        Ok(out.into_any())
    }

    /// Every tuning of P3M in this run so far (none while the direct sum runs): dicts with
    /// `time_s`, `beads`, `parameters`, `estimated_rms_force_error`,
    /// `measured_rms_force_error`, `measured_rms_field_error` and `wall_s`.
    #[getter]
    fn dipole_tunings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        as_python(py, &self.sim.state.dipole_tunings)
    }

    /// The observables at the current state: the columns of `observables.csv`, units in the
    /// keys (`time_s`, `mean_gap_m`, `bias_z_T`, …; `None` where undefined).
    fn observables<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let sim = self.evaluated()?;
        let obs = Observables::of(sim, &chains_of(sim));
        as_python(py, &obs)
    }

    /// Saves the state as a checkpoint in the run folder `path` (created if missing; a folder
    /// holding anything but a checkpoint is refused; at least one step must have been taken):
    /// `magbeads run --out PATH --resume`
    /// continues it, as does `Simulation.resume(PATH)`.
    fn save_checkpoint(&self, path: PathBuf) -> PyResult<()> {
        if self.sim.state.steps == 0 {
            return Err(PyValueError::new_err(
                "nothing to save yet: take a step first (the state at time 0 is the scenario itself)",
            ));
        }
        if path.is_dir() {
            let other = std::fs::read_dir(&path)
                .map_err(|e| PyValueError::new_err(format!("path: {}: {e}", path.display())))?
                .filter_map(|e| e.ok())
                .find(|e| {
                    e.file_name() != CHECKPOINT_FILE && e.file_name() != CHECKPOINT_BINARY_FILE
                });
            if let Some(e) = other {
                return Err(PyValueError::new_err(format!(
                    "path: {} holds {:?}: a checkpoint goes into a new folder or replaces the checkpoint of one (magbeads does not overwrite results)",
                    path.display(),
                    e.file_name()
                )));
            }
        }
        let cp = Checkpoint::of_state(&self.scenario, self.sim.checkpoint_state(), self.wall_s);
        let io =
            |e: std::io::Error| PyValueError::new_err(format!("path: {}: {e}", path.display()));
        std::fs::create_dir_all(&path).map_err(io)?;
        let encoding = self.scenario.run.checkpoint_encoding;
        let name = Checkpoint::file_name(encoding);
        let partial = path.join(format!("{name}.partial"));
        std::fs::write(&partial, cp.encode(encoding)).map_err(io)?;
        std::fs::rename(&partial, path.join(name)).map_err(io)
    }

    /// The simulation of the checkpoint at `path` (a run folder of `magbeads run` or of
    /// `save_checkpoint`, or the checkpoint file itself), to continue it.
    #[staticmethod]
    fn resume(path: PathBuf) -> PyResult<Simulation> {
        let file = checkpoint_file(&path)?;
        let origin = file.display().to_string();
        let bytes = std::fs::read(&file)
            .map_err(|e| scenario_error(format!("{origin}: cannot read the checkpoint: {e}")))?;
        let (s, cp) = Checkpoint::parse_bytes(&bytes, &origin).map_err(scenario_error)?;
        let sim = s.simulation_from(cp.state);
        Ok(Simulation::of(s, sim, cp.next_frame, cp.wall_s))
    }

    /// The scenario of this simulation.
    #[getter]
    fn scenario(&self) -> Scenario {
        Scenario::wrap(self.scenario.clone())
    }

    fn __repr__(&self) -> String {
        format!(
            "Simulation(time_s={:e}, particles={}, steps={})",
            self.sim.state.time_s,
            self.sim.state.pos.len(),
            self.sim.state.steps
        )
    }
}
