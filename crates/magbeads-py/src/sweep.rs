//! `magbeads.sweep`: the points of a sweep file run in parallel, by the code of
//! `magbeads sweep` (the same folders, tables, plots and resume rules).

use crate::errors::{command_line_error, computation_error};
use crate::interrupt::stoppable;
use magbeads::{SweepArgs, SweepEnd};
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use std::path::PathBuf;

/// Runs the sweep file `path` as `magbeads sweep` does: every point (the cartesian product of
/// its `[[axes]]` times its `seeds`) in its own folder `out/runs/NNNNN`, `jobs` at a time
/// (default: the cores), points that share their first phases branching from one run of them
/// (unless `branch=False`). `out` (default `sweeps/<file stem>`) must be empty unless
/// `resume=True`, which keeps complete runs and resumes stopped ones; `shard="K/N"` runs the
/// K-th of N disjoint slices. `progress` shows the bar and a line per run on stderr.
///
/// Returns what `sweep.json` holds, as a dict: `sweep_hash`, `axes`, `rows` (per run: its
/// axis values, `seed`, `status`, `final` observables, settle time, ...), and the folder's
/// `sweep.csv` and plots are written as by the command line. A run that failed raises
/// `ComputationError` after the results are written (`sweep.csv` marks it); a bad sweep file
/// raises `ScenarioError` naming the file, line and key. Ctrl-C stops the runs at their next
/// step, leaves the folder resumable and raises `KeyboardInterrupt`.
///
/// Example:
///     >>> import pathlib, tempfile
///     >>> d = pathlib.Path(tempfile.mkdtemp())
///     >>> _ = (d / "s.toml").write_text(
///     ...     'set = ["run.bead_count=30", "run.box_y_m=[-15e-6, 15e-6]",'
///     ...     ' "run.phases[0].duration_s=0.002", "run.phases[1].duration_s=0.001"]\n'
///     ...     '[[axes]]\nkey = "beads.susceptibility"\nvalues = [0.4, 0.8]\n')
///     >>> r = magbeads.sweep(d / "s.toml", out=d / "out", progress=False)
///     >>> [row["status"] for row in r["rows"]]
///     ['complete', 'complete']
#[pyfunction]
#[pyo3(signature = (path, out = None, *, jobs = None, resume = false, branch = true,
    shard = None, progress = true))]
#[allow(clippy::too_many_arguments)] // the keyword arguments of a Python function
pub fn sweep(
    py: Python<'_>,
    path: PathBuf,
    out: Option<PathBuf>,
    jobs: Option<usize>,
    resume: bool,
    branch: bool,
    shard: Option<String>,
    progress: bool,
) -> PyResult<PyObject> {
    let folder = out.unwrap_or_else(|| magbeads::default_sweep_folder(&path));
    let args = SweepArgs {
        file: Some(path.clone()),
        out: Some(folder.clone()),
        jobs,
        shard,
        resume,
        no_branch: !branch,
        quiet: !progress,
        merge: Vec::new(),
    };
    magbeads::clear_stop();
    let ended = stoppable(py, move || magbeads::sweep(&args), magbeads::request_stop);
    magbeads::clear_stop();
    let ended = match ended {
        Ok(result) => result,
        Err(e) if e.is_instance_of::<PyKeyboardInterrupt>(py) => {
            return Err(PyKeyboardInterrupt::new_err(format!(
                "sweep stopped; continue with magbeads.sweep({:?}, out={:?}, resume=True)",
                path.display().to_string(),
                folder.display().to_string()
            )))
        }
        Err(e) => return Err(e),
    };
    match ended {
        Ok(SweepEnd::Complete) => {}
        Ok(SweepEnd::Stopped) => {
            return Err(PyKeyboardInterrupt::new_err(
                "sweep stopped on a stop request; continue with resume=True",
            ))
        }
        Err(e) => return Err(command_line_error(e)),
    }
    let text = std::fs::read_to_string(folder.join("sweep.json"))
        .map_err(|e| computation_error(format!("{}: {e}", folder.join("sweep.json").display())))?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}
