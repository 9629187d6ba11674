//! `magbeads sweep`: the points of a sweep file run in parallel, each in its own folder written
//! atomically (`runs/NNNNN.partial` renamed to `runs/NNNNN` when it ends); points that share
//! their first phases run them once (`shared/`) and branch from its checkpoint; a stopped sweep
//! resumes; a shard runs a disjoint slice; `--merge` combines shards.

pub mod capture;
pub mod results;
pub mod spec;
pub mod table;

use crate::cli::SweepArgs;
use crate::input::{bad, InputError};
use crate::output::OutDir;
use crate::progress::{Progress, Reporter};
use crate::run_cmd::{self, RunEnd, RunJob, Start};
use magbeads_core::scenario::limits::memory_limit_bytes;
use magbeads_core::scenario::Scenario;
use serde_json::json;
use spec::{Point, Sweep, Unit};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use table::{Plan, PLAN};

/// How one run of a sweep ended.
pub enum Outcome {
    /// Complete (now or before).
    Done,
    /// Failed; its folder records why.
    Failed(String),
    /// Stopped by Ctrl-C; resumable.
    Stopped,
}

/// Shared state of the workers: where, how many threads per run, progress.
struct Workers {
    out: PathBuf,
    threads: usize,
    bar: Progress,
    finished: AtomicUsize,
    failed: AtomicUsize,
    stopped: AtomicBool,
}

/// Work of the sweep: a unit (its shared phases, or its one point), or a point that branches
/// from a finished shared run.
enum Task {
    Unit(Unit),
    Branch { point: usize, shared: PathBuf },
}

/// The tasks left and how many are running; the first error stops the workers.
struct Queue {
    state: Mutex<(VecDeque<Task>, usize)>,
    ready: Condvar,
    error: Mutex<Option<anyhow::Error>>,
}

/// How a sweep ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SweepEnd {
    /// Every run complete (or failed: then [`execute`] returned an error) and the results
    /// written.
    Complete,
    /// Stopped on request ([`crate::request_stop`], Ctrl-C); the folder resumes.
    Stopped,
}

/// Runs the subcommand: Ctrl-C stops the runs at their next step, and a stopped sweep exits
/// with 130 after saying how to resume it.
pub fn run(a: &SweepArgs) -> anyhow::Result<()> {
    run_cmd::catch_interrupt();
    if execute(a)? == SweepEnd::Stopped {
        let file = a.file.as_ref().expect("clap: a file unless --merge");
        eprintln!(
            "stopped; continue with `magbeads sweep {} --out {} --resume{}`",
            file.display(),
            a.out.clone().unwrap_or_else(|| default_out(file)).display(),
            a.shard
                .as_ref()
                .map(|s| format!(" --shard {s}"))
                .unwrap_or_default()
        );
        std::process::exit(130);
    }
    Ok(())
}

/// The sweep (or the merge) of `a`, as `magbeads sweep` runs it, without touching the
/// process's signals or its exit: the runs stop early when a stop is requested. Errors: bad
/// input (an [`InputError`]), a run that failed (after the results are written).
pub fn execute(a: &SweepArgs) -> anyhow::Result<SweepEnd> {
    if !a.merge.is_empty() {
        let out = a.out.as_ref().expect("clap: --merge requires --out");
        results::merge(&a.merge, out)?;
        return Ok(SweepEnd::Complete);
    }
    let file = a.file.as_ref().expect("clap: a file unless --merge");
    let sweep = spec::load(file)?;
    let shard = a
        .shard
        .as_deref()
        .map(spec::parse_shard)
        .transpose()
        .map_err(bad)?;
    let branch = !a.no_branch;
    let units: Vec<Unit> = spec::units(&sweep.points, branch)
        .into_iter()
        .enumerate()
        .filter(|(u, _)| shard.is_none_or(|(k, n)| u % n == k - 1))
        .map(|(_, u)| u)
        .collect();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = a.jobs.unwrap_or(cores);
    if jobs == 0 || jobs > 4096 {
        return Err(bad(format!("--jobs: must be 1 to 4096, got {jobs}")));
    }
    check_limits(file, &sweep, jobs, units.len())?;
    let plan = Plan::of(&sweep, &units, shard, branch);
    let out_path = a.out.clone().unwrap_or_else(|| default_out(file));
    let out = prepare_out(&out_path, &plan, a.resume)?;
    let workers = Workers {
        out: out_path.clone(),
        threads: (cores / jobs).max(1),
        bar: progress_bar(a.quiet, plan.points.len()),
        finished: AtomicUsize::new(0),
        failed: AtomicUsize::new(0),
        stopped: AtomicBool::new(false),
    };
    workers.run_all(&sweep, &units, jobs)?;
    if workers.stopped.load(Ordering::SeqCst) {
        return Ok(SweepEnd::Stopped);
    }
    write_results(&out, &out_path, &plan, a.quiet)?;
    Ok(SweepEnd::Complete)
}

/// Every point's run against the resource limits, with the memory shared by `jobs` runs at a
/// time (at most `units` of them).
fn check_limits(file: &Path, sweep: &Sweep, jobs: usize, units: usize) -> anyhow::Result<()> {
    let memory = memory_limit_bytes() / jobs.min(units.max(1)) as f64;
    for p in &sweep.points {
        p.scenario
            .check_run_limits(None, memory)
            .map_err(|(key, msg)| {
                bad(format!(
                    "{}: point {}: {key}: {msg} (memory shared by --jobs {jobs})",
                    file.display(),
                    p.index
                ))
            })?;
    }
    Ok(())
}

/// `sweeps/STEM` of the sweep file: the folder of a sweep run without `--out`.
pub fn default_out(file: &Path) -> PathBuf {
    let stem = file
        .file_stem()
        .map_or("sweep".into(), |s| s.to_string_lossy().into_owned());
    PathBuf::from("sweeps").join(stem)
}

/// The sweep's folder with its plan, `runs/` and `shared/`: a new or empty one, or on
/// `resume` one that holds the same sweep, shard and branching.
fn prepare_out(out_path: &Path, plan: &Plan, resume: bool) -> anyhow::Result<OutDir> {
    if resume {
        let stored = Plan::read(out_path)?;
        if stored.sweep_hash != plan.sweep_hash
            || stored.shard != plan.shard
            || stored.branch != plan.branch
        {
            return Err(bad(format!(
                "{}: holds another sweep, shard or branching (sweep hash {}, {}); resume with the same file and options, or use a new --out",
                out_path.display(),
                &stored.sweep_hash[..12],
                stored.shard.map_or("no shard".into(), |[k, n]| format!("shard {k}/{n}"))
            )));
        }
    } else if crate::output::is_nonempty_dir(out_path) {
        return Err(bad(format!(
            "{} is not empty: continue a stopped sweep there with --resume, or choose another --out",
            out_path.display()
        )));
    }
    let out = OutDir::create(out_path)?;
    out.write(PLAN, serde_json::to_string_pretty(plan)?.as_bytes())?;
    for d in ["runs", "shared"] {
        std::fs::create_dir_all(out.file(d))
            .map_err(|e| bad(format!("--out: cannot create {d}: {e}")))?;
    }
    Ok(out)
}

/// The bar of finished runs out of `n_points` (hidden when `quiet`; lines on a non-terminal).
fn progress_bar(quiet: bool, n_points: usize) -> Progress {
    Progress::new(
        quiet,
        n_points as u64,
        "{bar:30} {pos}/{len} runs {msg} [{elapsed_precise}]",
        "sweep: ",
    )
}

/// The table, JSON and plots of the sweep's runs in `out` (at `out_path`); an error if any run
/// failed.
fn write_results(out: &OutDir, out_path: &Path, plan: &Plan, quiet: bool) -> anyhow::Result<()> {
    let rows: Vec<table::Row> = plan
        .points
        .iter()
        .map(|p| table::row_of(p, &out.file("runs").join(&p.run)))
        .collect();
    results::write_results(out, plan, &rows)?;
    let failed = rows.iter().filter(|r| r.status != "complete").count();
    if !quiet {
        eprintln!(
            "done: {} runs ({} failed); sweep.csv, sweep.json and plots in {}",
            rows.len(),
            failed,
            out_path.display()
        );
    }
    if failed > 0 {
        return Err(anyhow::anyhow!(
            "{failed} of {} runs failed: sweep.csv marks them, their summary.json says why",
            rows.len()
        ));
    }
    Ok(())
}

impl Workers {
    /// Runs `units` on `jobs` workers; the first error.
    fn run_all(&self, sweep: &Sweep, units: &[Unit], jobs: usize) -> anyhow::Result<()> {
        let queue = Queue {
            state: Mutex::new((units.iter().map(|u| Task::Unit(u.clone())).collect(), 0)),
            ready: Condvar::new(),
            error: Mutex::new(None),
        };
        std::thread::scope(|scope| {
            for _ in 0..jobs {
                scope.spawn(|| self.work(sweep, &queue));
            }
        });
        if let Some(e) = queue.error.into_inner().unwrap_or_else(|p| p.into_inner()) {
            return Err(e);
        }
        self.bar.finish();
        Ok(())
    }

    /// A worker: takes tasks until none is left or running (a running unit may add its
    /// branches); each task's run gets a rayon pool of its own, so `--jobs` bounds the runs.
    fn work(&self, sweep: &Sweep, queue: &Queue) {
        loop {
            let task = {
                let mut g = queue.state.lock().unwrap_or_else(|p| p.into_inner());
                loop {
                    if queue.error.lock().map_or(true, |e| e.is_some()) {
                        break None;
                    }
                    if let Some(t) = g.0.pop_front() {
                        g.1 += 1;
                        break Some(t);
                    }
                    if g.1 == 0 {
                        break None;
                    }
                    g = queue.ready.wait(g).unwrap_or_else(|p| p.into_inner());
                }
            };
            let Some(task) = task else {
                queue.ready.notify_all();
                return;
            };
            let result = match task {
                Task::Unit(u) => self.unit(sweep, &u),
                Task::Branch { point, shared } => self
                    .point(&sweep.points[point], Some(&shared))
                    .map(|_| Vec::new()),
            };
            let mut g = queue.state.lock().unwrap_or_else(|p| p.into_inner());
            match result {
                // Branches go first: a unit's points finish before the next unit starts.
                Ok(more) => more.into_iter().rev().for_each(|t| g.0.push_front(t)),
                Err(e) => {
                    let mut slot = queue.error.lock().unwrap_or_else(|p| p.into_inner());
                    slot.get_or_insert(e);
                }
            }
            g.1 -= 1;
            queue.ready.notify_all();
        }
    }

    /// Runs a unit: a point alone, or the shared first phases, whose points it returns as
    /// branch tasks.
    fn unit(&self, sweep: &Sweep, u: &Unit) -> anyhow::Result<Vec<Task>> {
        let points: Vec<&Point> = u.points.iter().map(|&i| &sweep.points[i]).collect();
        if u.shared_phases == 0 {
            for p in points {
                self.point(p, None)?;
            }
            return Ok(Vec::new());
        }
        let mut cut = points[0].scenario.clone();
        cut.run.phases.truncate(u.shared_phases);
        let name = format!("{}-phases{}", points[0].name(), u.shared_phases);
        let shared = self.out.join("shared").join(&name);
        let prefix = if points
            .iter()
            .all(|p| self.out.join("runs").join(p.name()).is_dir())
        {
            Outcome::Done
        } else {
            self.execute(&cut, &shared, None, true)?
        };
        match prefix {
            Outcome::Done => Ok(points
                .iter()
                .map(|p| Task::Branch {
                    point: p.index,
                    shared: shared.clone(),
                })
                .collect()),
            Outcome::Stopped => {
                self.stopped.store(true, Ordering::SeqCst);
                Ok(Vec::new())
            }
            Outcome::Failed(why) => {
                for p in points {
                    let reason = format!("the shared first phases ({name}) failed: {why}");
                    let dir = self.out.join("runs").join(p.name());
                    if !dir.is_dir() {
                        record_failure(&p.scenario, &dir, &reason)?;
                    }
                    self.report(p, &Outcome::Failed(reason));
                }
                Ok(Vec::new())
            }
        }
    }

    /// Runs one point (from the end of the shared run in `branch_from`, if given).
    fn point(&self, p: &Point, branch_from: Option<&Path>) -> anyhow::Result<Outcome> {
        let dir = self.out.join("runs").join(p.name());
        let outcome = self.execute(&p.scenario, &dir, branch_from, false)?;
        self.report(p, &outcome);
        Ok(outcome)
    }

    /// One line per finished run above the progress bar.
    fn report(&self, p: &Point, o: &Outcome) {
        let what = match o {
            Outcome::Done => "complete".to_string(),
            Outcome::Failed(why) => {
                self.failed.fetch_add(1, Ordering::SeqCst);
                format!("FAILED: {why}")
            }
            Outcome::Stopped => {
                self.stopped.store(true, Ordering::SeqCst);
                return;
            }
        };
        let n = self.finished.fetch_add(1, Ordering::SeqCst) + 1;
        self.bar.set(
            n as u64,
            format!("({} failed)", self.failed.load(Ordering::SeqCst)),
        );
        self.bar.println(format!("run {} {what}", p.name()));
    }

    /// Runs `s` in `dir` (see [`run_in`]) on this sweep's threads per run.
    fn execute(
        &self,
        s: &Scenario,
        dir: &Path,
        branch_from: Option<&Path>,
        save_branch_point: bool,
    ) -> anyhow::Result<Outcome> {
        let name = dir
            .file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into_owned());
        let bar = self.bar.clone();
        let report: Reporter = Arc::new(move |line: &str| bar.message(format!("{name}: {line}")));
        run_in(
            s,
            dir,
            branch_from,
            save_branch_point,
            self.threads,
            Some(report),
        )
    }
}

/// Runs `s` in `dir` on `threads` threads unless complete there: resumed from
/// `dir.partial`'s checkpoint if one is there, else from the start or from the branch point of
/// the shared run `branch_from`; renamed to `dir` when it ends (complete or failed). With
/// `save_branch_point` it also leaves the state from which longer runs branch off.
pub fn run_in(
    s: &Scenario,
    dir: &Path,
    branch_from: Option<&Path>,
    save_branch_point: bool,
    threads: usize,
    report: Option<Reporter>,
) -> anyhow::Result<Outcome> {
    if dir.is_dir() {
        return Ok(match table::status_of(dir) {
            (status, _) if status == "complete" => Outcome::Done,
            (_, reason) => Outcome::Failed(reason.unwrap_or_else(|| "no reason recorded".into())),
        });
    }
    if run_cmd::interrupted() {
        return Ok(Outcome::Stopped);
    }
    let partial = partial_of(dir);
    // Killed after its summary (written last) but before the rename: complete.
    if run_cmd::is_complete(&partial) {
        std::fs::rename(&partial, dir)?;
        return Ok(Outcome::Done);
    }
    let resumable = run_cmd::read_checkpoint(&partial)
        .ok()
        .filter(|(stored, _)| stored == s);
    let start = match resumable {
        Some((_, cp)) => Start::Checkpoint(Box::new(cp)),
        None => {
            if partial.exists() {
                std::fs::remove_dir_all(&partial)?;
            }
            match branch_from {
                Some(shared) => run_cmd::branch_start(shared, s, &partial)?,
                None => Start::Fresh,
            }
        }
    };
    let job = RunJob {
        scenario: s.clone(),
        out: partial.clone(),
        start,
        quiet: true,
        stop_after_steps: None,
        save_branch_point,
        report,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| anyhow::anyhow!("cannot start {} threads: {e}", threads))?;
    match pool.install(|| run_cmd::execute(job)) {
        Ok(RunEnd::Complete) => {
            std::fs::rename(&partial, dir)?;
            Ok(Outcome::Done)
        }
        Ok(RunEnd::Stopped) => Ok(Outcome::Stopped),
        Err(e) => {
            let reason = format!("{e:#}");
            let input = e.downcast_ref::<InputError>().is_some();
            if input || !partial.join("summary.json").exists() {
                record_failure(s, &partial, &reason)?;
            }
            std::fs::rename(&partial, dir)?;
            Ok(Outcome::Failed(reason))
        }
    }
}

/// Writes a `summary.json` of a failed run into `dir`.
fn record_failure(s: &Scenario, dir: &Path, reason: &str) -> anyhow::Result<()> {
    let out = OutDir::create(dir)?;
    let summary = json!({
        "status": "failed",
        "reason": reason,
        "magbeads_version": env!("CARGO_PKG_VERSION"),
        "seed": s.seed,
        "scenario_toml": s.to_toml(),
    });
    out.write("summary.json", format!("{summary:#}").as_bytes())
}

/// `DIR.partial` beside `DIR`.
fn partial_of(dir: &Path) -> PathBuf {
    let name = dir
        .file_name()
        .map_or("run".into(), |n| n.to_string_lossy().into_owned());
    dir.with_file_name(format!("{name}.partial"))
}
