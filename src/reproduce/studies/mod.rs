//! The studies of the report: each runs magbeads subcommands into its folder, reads their
//! outputs and returns a [`Section`] with figures, tables and the paper's claims beside
//! magbeads' numbers.

use super::claims;
use super::report::{Claim, Figure, Section, Table, Verdict};
use super::Level;
use crate::output::OutDir;
use crate::plot::{bead_views, draw_panels, draw_scatter, Panel, Series, Style};
use crate::vtk::read_vtu;
use magbeads_core::cell::model::{MEMBRANE_BENDING_J, MEMBRANE_KS_SCALE};
use magbeads_core::response::settle_time;
use magbeads_core::scenario::Scenario;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

mod blood_cell;
mod density;
mod equilibrium;
mod filter;
mod gap_vs_bias;
mod hydrodynamics;
mod timeline;

pub use blood_cell::blood_cell;
pub use density::density;
pub use equilibrium::equilibrium;
pub use filter::filter;
pub use gap_vs_bias::gap_vs_bias;
pub use hydrodynamics::hydrodynamics;
pub use timeline::timeline;

/// Runs the magbeads binary for the studies.
pub struct Runner {
    /// The report folder.
    pub root: PathBuf,
    /// Runs at a time in sweeps.
    pub jobs: usize,
    /// No progress output of the subcommands.
    pub quiet: bool,
    /// Study size.
    pub level: Level,
}

impl Runner {
    /// Runs `magbeads ARGS`; its standard output, or an error naming the command. Exit code 1
    /// is accepted where `failures_ok` (a sweep with failed runs still has its table). A stop
    /// of the report (Ctrl-C, or SIGINT to it alone) is passed on to the running subcommand,
    /// which writes its checkpoint; the report then ends with code 130 (`stop`).
    fn magbeads(&self, args: &[String], failures_ok: bool) -> anyhow::Result<String> {
        let exe = std::env::current_exe()?;
        let mut child = Command::new(exe)
            .args(args)
            .stdout(std::process::Stdio::piped())
            .stderr(if self.quiet {
                std::process::Stdio::null()
            } else {
                std::process::Stdio::inherit()
            })
            .spawn()?;
        let mut stdout = child.stdout.take().expect("stdout is piped");
        let reader = std::thread::spawn(move || {
            let mut text = String::new();
            let _ = std::io::Read::read_to_string(&mut stdout, &mut text);
            text
        });
        let mut passed_on = false;
        let status = loop {
            if let Some(status) = child.try_wait()? {
                break status;
            }
            if !passed_on && crate::run_cmd::interrupted() {
                passed_on = true;
                let _ = Command::new("kill")
                    .args(["-INT", &child.id().to_string()])
                    .status();
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        };
        let stdout = reader.join().unwrap_or_default();
        if crate::run_cmd::interrupted() {
            self.stop();
        }
        let code = status.code();
        if status.success() || (failures_ok && code == Some(1)) {
            return Ok(stdout);
        }
        Err(anyhow::anyhow!(
            "`magbeads {}` ended with exit code {:?}",
            args.join(" "),
            code
        ))
    }

    /// Ends a stopped report with code 130: the finished studies stay in the folder.
    fn stop(&self) -> ! {
        eprintln!(
            "stopped; the finished studies are kept: continue with `magbeads reproduce --out {} --resume` (and the same level)",
            self.root.display()
        );
        std::process::exit(130)
    }

    /// Runs the sweep file `file` into `name/` (resuming a stopped one there).
    fn sweep(&self, file: &Path, name: &str) -> anyhow::Result<PathBuf> {
        let dir = self.root.join(name);
        if dir.join("sweep.csv").exists() {
            return Ok(dir);
        }
        let mut args = vec![
            "sweep".to_string(),
            file.display().to_string(),
            "--out".into(),
            dir.display().to_string(),
            "--jobs".into(),
            self.jobs.to_string(),
        ];
        if dir.join(crate::sweep::table::PLAN).exists() {
            args.push("--resume".into());
        }
        if self.quiet {
            args.push("--quiet".into());
        }
        self.magbeads(&args, true)?;
        Ok(dir)
    }
}

/// Runs `magbeads SUB ARGS… --out root/NAME --format json` and reads the
/// `summary.json` it writes there.
fn summary_of_run(r: &Runner, sub: &str, name: &str, args: &[&str]) -> anyhow::Result<Value> {
    let dir = r.root.join(name);
    // A resumed report keeps a study that finished (its summary is written last) and redoes
    // one that stopped half-way: the folder is the report's own.
    if dir.join("summary.json").exists() {
        return json(&dir.join("summary.json"));
    }
    if dir.exists() {
        std::fs::remove_dir_all(&dir)
            .map_err(|e| anyhow::anyhow!("cannot clear {}: {e}", dir.display()))?;
    }
    let mut all: Vec<String> = vec![sub.into()];
    all.extend(args.iter().map(|a| a.to_string()));
    all.extend([
        "--out".into(),
        dir.display().to_string(),
        "--format".into(),
        "json".into(),
    ]);
    r.magbeads(&all, false)?;
    json(&dir.join("summary.json"))
}

/// Reads `path` (a JSON file).
fn json(path: &Path) -> anyhow::Result<Value> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))?;
    Ok(serde_json::from_str(&text)?)
}

/// The columns `names` of a CSV file with a header; empty cells are `None`.
fn columns(path: &Path, names: &[&str]) -> Vec<Vec<Option<f64>>> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let idx: Vec<Option<usize>> = names
        .iter()
        .map(|n| header.iter().position(|h| h == n))
        .collect();
    lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            idx.iter()
                .map(|i| i.and_then(|i| cells.get(i)?.parse().ok()))
                .collect()
        })
        .collect()
}

fn mean_sd(v: &[f64]) -> Option<(f64, f64)> {
    if v.is_empty() {
        return None;
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    Some((
        m,
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt(),
    ))
}

fn um(v: Option<(f64, f64)>) -> String {
    match v {
        Some((m, sd)) if sd > 0.0 => format!("{:.1} ± {:.1} µm", m * 1e6, sd * 1e6),
        Some((m, _)) => format!("{:.1} µm", m * 1e6),
        None => "none".into(),
    }
}

fn secs(v: Option<f64>) -> String {
    match v {
        Some(t) if t < 1e-3 => format!("{:.0} µs", t * 1e6),
        Some(t) if t < 1.0 => format!("{:.3} s", t),
        Some(t) => format!("{:.1} s", t),
        None => "none".into(),
    }
}

fn figure(file: &str, caption: &str) -> Figure {
    Figure {
        file: file.into(),
        caption: caption.into(),
    }
}

fn not_checked(claim: &str, paper: &str, why: &str) -> Claim {
    Claim {
        claim: claim.into(),
        paper: paper.into(),
        magbeads: "—".into(),
        verdict: Verdict::NotChecked,
        why: why.into(),
    }
}

/// Time series of a run folder's observables: (time, value) of column `name` where defined.
fn series(dir: &Path, name: &str) -> Vec<(f64, f64)> {
    crate::sweep::table::column_curve(dir, name)
}

/// Phase ends of the run in `dir` (from its summary's scenario).
fn phase_ends(dir: &Path) -> anyhow::Result<Vec<f64>> {
    let summary = json(&dir.join("summary.json"))?;
    let text = summary["scenario_toml"]
        .as_str()
        .ok_or_else(|| anyhow::anyhow!("{}: no scenario in summary.json", dir.display()))?;
    let s: Scenario = magbeads_core::scenario::load(text, "summary.json", &[])
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(s.run.phase_ends())
}

/// One row of a sweep's `sweep.json`.
struct SweepRow {
    coords: Vec<usize>,
    repeat: usize,
    last: Value,
    settle: Option<f64>,
    /// Why there is no settle time ("no bias step", "not settled within the phase", …).
    settle_note: Option<String>,
    /// Whether the array is held at the end (`None`: unknown), and its largest mean bead
    /// speed over the last tenth of the phase, m/s.
    held: Option<bool>,
    speed: Option<f64>,
    folder: PathBuf,
}

fn sweep_rows(dir: &Path) -> anyhow::Result<(Value, Vec<SweepRow>)> {
    let doc = json(&dir.join("sweep.json"))?;
    let rows = doc["rows"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|r| SweepRow {
            coords: r["coords"]
                .as_array()
                .into_iter()
                .flatten()
                .filter_map(|c| c.as_u64().map(|c| c as usize))
                .collect(),
            repeat: r["repeat"].as_u64().unwrap_or(0) as usize,
            last: r["final"].clone(),
            settle: r["settle_time_s"].as_f64(),
            settle_note: r["settle_note"].as_str().map(str::to_string),
            held: r["array_held"].as_bool(),
            speed: r["array_speed_m_per_s"].as_f64(),
            folder: PathBuf::from(r["folder"].as_str().unwrap_or("")),
        })
        .collect();
    Ok((doc, rows))
}

fn axis_values(doc: &Value, k: usize) -> Vec<f64> {
    doc["axes"][k]["values"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(Value::as_f64)
        .collect()
}

fn median(v: &[f64]) -> Option<f64> {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    (!v.is_empty()).then(|| v[v.len() / 2])
}

/// R² of the least-squares line through `pts` (None with fewer than three points).
fn linear_r2(pts: &[(f64, f64)]) -> Option<f64> {
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let syy: f64 = pts.iter().map(|p| (p.1 - my).powi(2)).sum();
    (sxx > 0.0 && syy > 0.0).then(|| sxy * sxy / (sxx * syy))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_fit_and_median() {
        let line: Vec<(f64, f64)> = (0..5).map(|i| (i as f64, 2.0 * i as f64 + 1.0)).collect();
        assert!((linear_r2(&line).unwrap() - 1.0).abs() < 1e-12);
        let noisy = [(0.0, 0.0), (1.0, 1.0), (2.0, 0.0), (3.0, 1.0)];
        assert!((linear_r2(&noisy).unwrap() - 0.2).abs() < 1e-12);
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[]), None);
        assert_eq!(mean_sd(&[1.0, 3.0]), Some((2.0, 1.0)));
    }
}
