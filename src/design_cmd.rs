//! `magbeads design`: the bias field (along z, in the bias phases: the last phase and those
//! before it with the same bias, the first phase excepted) that gives a target mean gap between
//! chains, or that captures and passes given fractions of the cells (`design_capture.rs`). The
//! phases before the bias phases run once per seed; each candidate bias branches from them (so
//! every candidate sees the same chains: common random numbers), on a coarse grid first, then
//! by regula falsi inside the bracket (bisection for the filter question). Completed runs are
//! kept in the folder and reused by later questions about the same scenario.

use crate::cli::{DesignArgs, Format};
use crate::design_capture::{self, Condition, Want};
use crate::design_search::{find_bias, Miss};
use crate::input::{bad, load_scenario_from, parse_range_or_list};
use crate::progress::Reporter;
use crate::sweep::table::{capture_of, Capture, PhaseEnd};
use crate::sweep::{run_in, Outcome};
use magbeads_core::scenario::limits::memory_limit_bytes;
use magbeads_core::scenario::Scenario;
use serde_json::json;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// One evaluated bias: the mean gap over seeds and its spread, how the gap settled, whether
/// the arrays are held.
#[derive(Clone, Debug)]
struct Evaluation {
    bias_t: f64,
    /// Gaps of the seeds that have one (two or more chains), m.
    gaps: Vec<f64>,
    /// How the last phase of each seed ended.
    ends: Vec<PhaseEnd>,
    /// The cells of each seed's run by type (runs with inflow).
    cells: Vec<BTreeMap<String, Capture>>,
    seeds: usize,
}

impl Evaluation {
    fn gap(&self) -> Option<f64> {
        (!self.gaps.is_empty()).then(|| self.gaps.iter().sum::<f64>() / self.gaps.len() as f64)
    }
    fn spread(&self) -> Option<f64> {
        let m = self.gap()?;
        let n = self.gaps.len() as f64;
        Some((self.gaps.iter().map(|g| (g - m).powi(2)).sum::<f64>() / n).sqrt())
    }
    /// Mean settle time over the seeds, s: only when every seed's gap settled.
    fn settle(&self) -> Option<f64> {
        let t: Vec<f64> = self.ends.iter().filter_map(|e| e.settle_time_s).collect();
        (!t.is_empty() && t.len() == self.ends.len())
            .then(|| t.iter().sum::<f64>() / t.len() as f64)
    }
    /// Why there is no settle time (the first seed's reason).
    fn settle_note(&self) -> Option<String> {
        self.ends.iter().find_map(|e| e.settle_note.clone())
    }
    /// The cells by type, pooled over the seeds.
    fn tally(&self) -> BTreeMap<String, Capture> {
        design_capture::pooled(&self.cells)
    }
    /// Seeds whose array still drifts at the end.
    fn drifting(&self) -> usize {
        self.ends
            .iter()
            .filter(|e| e.array_held == Some(false))
            .count()
    }
}

/// Runs and reads the candidates of one scenario.
struct Design {
    base: Scenario,
    seeds: usize,
    dir: PathBuf,
    threads: usize,
    quiet: bool,
}

impl Design {
    fn seeded(&self, k: usize) -> Scenario {
        let mut s = self.base.clone();
        s.seed = self.base.seed + k as u64;
        s
    }

    /// The shared first phases of seed `k` (run once).
    fn shared(&self, k: usize) -> anyhow::Result<PathBuf> {
        let mut cut = self.seeded(k);
        cut.run.phases.truncate(first_bias_phase(&self.base));
        let dir = self.dir.join("shared").join(format!("seed{k}"));
        let report = self.reporter(format!("shared first phases, seed {k}"));
        match run_in(&cut, &dir, None, true, self.threads, report)? {
            Outcome::Done => Ok(dir),
            Outcome::Failed(why) => Err(anyhow::anyhow!(
                "the first phases of seed {k} failed: {why}"
            )),
            Outcome::Stopped => Err(anyhow::anyhow!("stopped")),
        }
    }

    /// A line `design: LABEL: t = … s of … s` every 10 s of a run (none when quiet).
    fn reporter(&self, label: String) -> Option<Reporter> {
        if self.quiet {
            return None;
        }
        let last = Mutex::new(Instant::now());
        Some(Arc::new(move |line: &str| {
            let mut last = last.lock().unwrap_or_else(|p| p.into_inner());
            if last.elapsed().as_secs_f64() >= 10.0 {
                *last = Instant::now();
                eprintln!("design: {label}: {line}");
            }
        }))
    }

    /// Runs (or reads) every seed at `bias` (T along z in the bias phases).
    fn evaluate(&self, bias: f64, shared: &[PathBuf]) -> anyhow::Result<Evaluation> {
        type SeedResult = (Option<f64>, PhaseEnd, BTreeMap<String, Capture>);
        let results: Vec<SeedResult> = per_seed(self.seeds, |k| {
            let mut s = self.seeded(k);
            for p in first_bias_phase(&self.base)..s.run.phases.len() {
                s.run.phases[p].bias_t[2] = bias;
            }
            let dir = self.dir.join("runs").join(format!("bias{bias:.6}_seed{k}"));
            let report = self.reporter(format!("bias {bias:.4} T, seed {k}"));
            match run_in(&s, &dir, Some(&shared[k]), false, self.threads, report)? {
                Outcome::Done => {}
                Outcome::Failed(why) => {
                    return Err(anyhow::anyhow!(
                        "the run at {bias} T, seed {k} failed: {why}"
                    ))
                }
                Outcome::Stopped => return Err(anyhow::anyhow!("stopped")),
            }
            let summary: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json"))?)?;
            let gap = summary["final"]["mean_gap_m"].as_f64();
            Ok((gap, PhaseEnd::of(&s, &dir), capture_of(&summary)))
        })?;
        let e = Evaluation {
            bias_t: bias,
            gaps: results.iter().filter_map(|r| r.0).collect(),
            ends: results.iter().map(|r| r.1.clone()).collect(),
            cells: results.into_iter().map(|r| r.2).collect(),
            seeds: self.seeds,
        };
        if !self.quiet {
            eprintln!(
                "design: bias {bias:.4} T -> gap {}",
                e.gap()
                    .map_or("none (fewer than two chains)".into(), |g| format!(
                        "{:.2} µm",
                        g * 1e6
                    ))
            );
        }
        Ok(e)
    }
}

/// `f` of every seed, each on a thread of its own (each run has its own rayon pool).
fn per_seed<T: Send>(
    seeds: usize,
    f: impl Fn(usize) -> anyhow::Result<T> + Sync,
) -> anyhow::Result<Vec<T>> {
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..seeds)
            .map(|k| {
                let f = &f;
                scope.spawn(move || f(k))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("a run panicked")))
            })
            .collect()
    })
}

/// Runs the subcommand.
pub fn run(a: &DesignArgs) -> anyhow::Result<()> {
    check_options(a)?;
    let grid = bias_grid(&a.bias)?;
    let mut edits = a.scenario.set.clone();
    if let Some(chi) = a.chi {
        edits.push(format!("beads.susceptibility={chi}"));
    }
    let base = load_scenario_from(a.scenario.scenario.as_deref(), &edits)?;
    if base.run.phases.len() < 2 {
        return Err(bad(
            "run.phases: design needs at least two phases (the bias goes into the last ones)",
        ));
    }
    let conditions = conditions_of(a, &base)?;
    base.check_run_limits(None, memory_limit_bytes() / a.seeds as f64)
        .map_err(|(key, msg)| bad(format!("{key}: {msg}")))?;
    let dir = cache_folder(a, &base)?;
    crate::run_cmd::catch_interrupt();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let design = Design {
        base,
        seeds: a.seeds,
        dir: dir.clone(),
        threads: (cores / a.seeds).max(1),
        quiet: a.quiet || a.format == Format::Json,
    };
    let shared: Vec<PathBuf> =
        per_seed(a.seeds, |k| design.shared(k)).map_err(|e| stop_or(e, &dir))?;
    match a.target_gap {
        Some(target) => design_gap(a, target, &grid, &design, &shared),
        None => design_filter(a, &conditions, &grid, &design, &shared),
    }
}

/// The conditions of `--capture` and `--pass`, each naming a cell type of the inflow of the
/// bias phases of `base`.
fn conditions_of(a: &DesignArgs, base: &Scenario) -> anyhow::Result<Vec<Condition>> {
    let mut out = Vec::new();
    for (texts, want, flag) in [
        (&a.capture, Want::Capture, "--capture"),
        (&a.pass, Want::Pass, "--pass"),
    ] {
        for text in texts {
            out.push(Condition::parse(text, want, flag)?);
        }
    }
    let first = first_bias_phase(base);
    let inflow: Vec<&str> = base.run.phases[first..]
        .iter()
        .flat_map(|p| &p.inflow)
        .map(|i| i.cell_type.as_str())
        .collect();
    if let Some(c) = out.iter().find(|c| !inflow.contains(&c.kind.as_str())) {
        return Err(bad(format!(
            "{} {}: the inflow of the bias phases (run.phases[{first}..]) has no cell type `{}`; it has: {}",
            if c.want == Want::Capture { "--capture" } else { "--pass" },
            c.kind,
            c.kind,
            if inflow.is_empty() { "none".to_string() } else { inflow.join(", ") }
        )));
    }
    Ok(out)
}

/// The first of the bias phases of `base`: the last phase and those just before it with the
/// same bias, never the first phase (at least 1; `base` has two phases or more).
fn first_bias_phase(base: &Scenario) -> usize {
    let phases = &base.run.phases;
    let bias = phases[phases.len() - 1].bias_t;
    let mut first = phases.len() - 1;
    while first > 1 && phases[first - 1].bias_t == bias {
        first -= 1;
    }
    first
}

/// The bias whose mean gap is `target` (m): grid, then regula falsi.
fn design_gap(
    a: &DesignArgs,
    target: f64,
    grid: &[f64],
    design: &Design,
    shared: &[PathBuf],
) -> anyhow::Result<()> {
    let found = find_bias(
        grid,
        target,
        a.tolerance_m,
        a.iterations,
        |b| design.evaluate(b, shared),
        Evaluation::gap,
    )
    .map_err(|e| stop_or(e, &design.dir))?;
    let advice = found
        .miss
        .as_ref()
        .map_or(String::new(), |m| advice(m, grid[0], grid[grid.len() - 1]));
    let reachable = found.reachable;
    let closest = found.closest.map(|i| found.evaluated[i].1.clone());
    let evals: Vec<Evaluation> = found.evaluated.into_iter().map(|(_, e)| e).collect();
    let runs = evals.len() * a.seeds;
    let answer = closest.as_ref();
    let found = Answer {
        target,
        evals: &evals,
        answer,
        reachable,
        advice: &advice,
        runs,
        dir: &design.dir,
    };
    match a.format {
        Format::Json => println!("{}", answer_json(&found)),
        Format::Csv => print_csv(&evals),
        Format::Table => print_table(&found),
    }
    Ok(())
}

/// The bias that meets every `--capture` and `--pass` condition: grid, then bisection.
fn design_filter(
    a: &DesignArgs,
    conditions: &[Condition],
    grid: &[f64],
    design: &Design,
    shared: &[PathBuf],
) -> anyhow::Result<()> {
    let found = design_capture::find_window(
        grid,
        conditions,
        a.iterations,
        |b| design.evaluate(b, shared),
        Evaluation::tally,
    )
    .map_err(|e| stop_or(e, &design.dir))?;
    let points: Vec<design_capture::Point> = found
        .evaluated
        .iter()
        .map(|(b, e)| design_capture::Point {
            bias_t: *b,
            gap_m: e.gap(),
            tally: e.tally(),
        })
        .collect();
    let answer = design_capture::Answer {
        conditions,
        points: &points,
        best: found.best,
        reachable: found.reachable,
        runs: points.len() * a.seeds,
        folder: &design.dir,
    };
    match a.format {
        Format::Json => println!("{}", answer.json()),
        Format::Csv => answer.print_csv(),
        Format::Table => answer.print_table(),
    }
    Ok(())
}

/// The error `e`, or, after Ctrl-C, the exit of a stopped design (code 130): its finished
/// runs stay in the cache folder `dir`, and the same command continues.
fn stop_or(e: anyhow::Error, dir: &Path) -> anyhow::Error {
    if crate::run_cmd::interrupted() {
        eprintln!(
            "stopped; the finished runs are kept in {}: the same command continues from them",
            dir.display()
        );
        std::process::exit(130);
    }
    e
}

/// The numeric options in their ranges.
fn check_options(a: &DesignArgs) -> anyhow::Result<()> {
    if a.target_gap.is_none() && a.capture.is_empty() && a.pass.is_empty() {
        return Err(bad(
            "give the question: --target-gap M (a mean gap), or --capture TYPE:FRACTION and/or --pass TYPE:FRACTION (the filter)",
        ));
    }
    if let Some(g) = a
        .target_gap
        .filter(|g| !(g.is_finite() && *g > 0.0 && *g < 1e-3))
    {
        return Err(bad(format!(
            "--target-gap: must be a gap in metres in (0, 1e-3), got {g}"
        )));
    }
    if a.seeds == 0 || a.seeds > 100 {
        return Err(bad(format!("--seeds: must be 1 to 100, got {}", a.seeds)));
    }
    let max_chi = magbeads_core::scenario::MAX_SUSCEPTIBILITY;
    if a.chi
        .is_some_and(|c| !(c.is_finite() && c > 0.0 && c <= max_chi))
    {
        return Err(bad(format!(
            "--chi: must be a finite susceptibility in (0, {max_chi:e}]"
        )));
    }
    if a.iterations > 50 {
        return Err(bad(format!(
            "--iterations: at most 50, got {}",
            a.iterations
        )));
    }
    if !(a.tolerance_m.is_finite() && a.tolerance_m > 0.0) {
        return Err(bad(format!(
            "--tolerance-m: must be > 0, got {}",
            a.tolerance_m
        )));
    }
    Ok(())
}

/// The bias grid of `--bias`: 2 to 101 increasing values within ±100 T.
fn bias_grid(text: &str) -> anyhow::Result<Vec<f64>> {
    let grid = parse_range_or_list(text, "--bias")?;
    if grid.len() < 2 || grid.len() > 101 || grid.windows(2).any(|w| w[1] <= w[0]) {
        return Err(bad(
            "--bias: give 2 to 101 increasing values (a list or START:STOP:STEP)",
        ));
    }
    if grid.iter().any(|b| b.abs() > 100.0) {
        return Err(bad("--bias: values beyond ±100 T"));
    }
    Ok(grid)
}

/// The cache folder of scenario `base` under `--out` (`designs/` by default):
/// `scenario-HASH/` with `shared/`, `runs/` and the scenario.
fn cache_folder(a: &DesignArgs, base: &Scenario) -> anyhow::Result<PathBuf> {
    let hash: String = Sha256::digest(base.to_toml().as_bytes())
        .iter()
        .take(6)
        .map(|b| format!("{b:02x}"))
        .collect();
    let root = a.out.clone().unwrap_or_else(|| PathBuf::from("designs"));
    let dir = root.join(format!("scenario-{hash}"));
    for d in ["shared", "runs"] {
        std::fs::create_dir_all(dir.join(d))
            .map_err(|e| bad(format!("--out {}: cannot create {d}: {e}", root.display())))?;
    }
    std::fs::write(dir.join("scenario.toml"), base.to_toml())?;
    Ok(dir)
}

/// What to change when the target gap is out of reach on the grid `[lo, hi]` T.
fn advice(miss: &Miss, lo: f64, hi: f64) -> String {
    match miss {
        Miss::NoGap => format!(
            "no bias in [{lo}, {hi}] T gives two or more chains: the beads are washed out or gather in one chain; raise χ (or the magnet) or the bead density"
        ),
        Miss::AllAbove(smallest) => format!(
            "every bias in [{lo}, {hi}] T gives gaps above the target (smallest {:.2} µm): smaller gaps need a lower χ or a higher bead density",
            smallest * 1e6
        ),
        Miss::AllBelow(largest) => format!(
            "every bias in [{lo}, {hi}] T gives gaps below the target (largest {:.2} µm): larger gaps need a higher χ, a lower bead density, or a bias beyond the range",
            largest * 1e6
        ),
    }
}

/// What a design found: the target, every evaluation, the closest one, whether the target is
/// reached, what to change if not, the runs and the cache folder.
struct Answer<'a> {
    target: f64,
    evals: &'a [Evaluation],
    answer: Option<&'a Evaluation>,
    reachable: bool,
    advice: &'a str,
    runs: usize,
    dir: &'a Path,
}

/// The answer and every evaluation as JSON.
fn answer_json(a: &Answer<'_>) -> serde_json::Value {
    json!({
        "target_gap_m": a.target,
        "bias_T": a.answer.map(|e| e.bias_t),
        "gap_m": a.answer.and_then(Evaluation::gap),
        "gap_spread_m": a.answer.and_then(Evaluation::spread),
        "settle_time_s": a.answer.and_then(Evaluation::settle),
        "settle_note": a.answer.and_then(Evaluation::settle_note),
        "seeds_still_drifting": a.answer.map(Evaluation::drifting),
        "runs": a.runs,
        "reachable": a.reachable,
        "advice": if a.reachable { serde_json::Value::Null } else { json!(a.advice) },
        "folder": a.dir.display().to_string(),
        "evaluations": a.evals.iter().map(|e| json!({
            "bias_T": e.bias_t,
            "gap_m": e.gap(),
            "gap_spread_m": e.spread(),
            "seeds_with_gap": e.gaps.len(),
            "seeds": e.seeds,
            "settle_time_s": e.settle(),
            "settle_note": e.settle_note(),
            "seeds_still_drifting": e.drifting(),
        })).collect::<Vec<_>>(),
    })
}

/// Every evaluation as a CSV row.
fn print_csv(evals: &[Evaluation]) {
    println!(
        "bias_T,gap_m,gap_spread_m,seeds_with_gap,settle_time_s,settle_note,seeds_still_drifting"
    );
    let o = |v: Option<f64>| v.map(|x| format!("{x:e}")).unwrap_or_default();
    for e in evals {
        println!(
            "{:e},{},{},{},{},{},{}",
            e.bias_t,
            o(e.gap()),
            o(e.spread()),
            e.gaps.len(),
            o(e.settle()),
            e.settle_note().unwrap_or_default(),
            e.drifting()
        );
    }
}

/// The evaluations and the answer as a table.
fn print_table(a: &Answer<'_>) {
    println!(
        "{:>10} {:>12} {:>12} {:>9} {:>12}  array",
        "bias_T", "gap_um", "spread_um", "seeds", "settle_s"
    );
    let o = |v: Option<f64>, k: f64, p: usize| v.map_or("-".into(), |x| format!("{:.*}", p, x * k));
    for e in a.evals {
        println!(
            "{:>10.4} {:>12} {:>12} {:>9} {:>12}  {}",
            e.bias_t,
            o(e.gap(), 1e6, 2),
            o(e.spread(), 1e6, 2),
            format!("{}/{}", e.gaps.len(), e.seeds),
            o(e.settle(), 1.0, 3),
            array_words(e)
        );
    }
    let notes: Vec<String> = a
        .evals
        .iter()
        .filter(|e| e.settle().is_none())
        .filter_map(|e| Some(format!("{} T: {}", e.bias_t, e.settle_note()?)))
        .collect();
    if !notes.is_empty() {
        println!("settle_s \"-\": {}", notes.join("; "));
    }
    match (a.reachable, a.answer) {
        (true, Some(e)) => println!(
            "target gap {:.2} µm: bias {:.4} T gives {} ± {} µm (settle time {} s; array {}); {} runs in {}",
            a.target * 1e6,
            e.bias_t,
            o(e.gap(), 1e6, 2),
            o(e.spread(), 1e6, 2),
            o(e.settle(), 1.0, 3),
            array_words(e),
            a.runs,
            a.dir.display()
        ),
        _ => println!(
            "target gap {:.2} µm not reachable: {}",
            a.target * 1e6,
            a.advice
        ),
    }
}

/// "held", or how many seeds' arrays still drift at the end of the phase.
fn array_words(e: &Evaluation) -> String {
    match e.drifting() {
        0 => "held".into(),
        n => format!("still drifting ({n}/{} seeds)", e.seeds),
    }
}

#[cfg(test)]
mod tests {
    use super::first_bias_phase;
    use magbeads_core::scenario::Scenario;

    /// A scenario whose phases have the z biases `biases` (T).
    fn phases(biases: &[f64]) -> Scenario {
        let mut s = Scenario::default();
        let template = s.run.phases[0].clone();
        s.run.phases = biases
            .iter()
            .map(|b| {
                let mut p = template.clone();
                p.bias_t[2] = *b;
                p
            })
            .collect();
        s
    }

    #[test]
    fn the_bias_phases_are_the_trailing_ones_of_one_bias_after_the_first() {
        assert_eq!(first_bias_phase(&phases(&[0.0, 0.5])), 1);
        assert_eq!(first_bias_phase(&phases(&[0.0, 0.5, 0.5, 0.5])), 1);
        assert_eq!(first_bias_phase(&phases(&[0.0, 0.2, 0.5, 0.5])), 2);
        assert_eq!(first_bias_phase(&phases(&[0.0, 0.0, 0.0])), 1);
    }
}
