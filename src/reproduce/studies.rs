//! The studies of the report: each runs magbeads subcommands into its folder, reads their
//! outputs and returns a [`Section`] with figures, tables and the paper's claims beside
//! magbeads' numbers.

use super::claims;
use super::report::{Claim, Figure, Section, Table, Verdict};
use super::Level;
use crate::output::OutDir;
use crate::plot::{bead_views, draw_panels, draw_scatter, Panel, Series};
use crate::vtk::read_vtu;
use magbeads_core::cell::model::{MEMBRANE_BENDING_J, MEMBRANE_KS_SCALE};
use magbeads_core::response::settle_time;
use magbeads_core::scenario::Scenario;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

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
    /// is accepted where `failures_ok` (a sweep with failed runs still has its table).
    fn magbeads(&self, args: &[String], failures_ok: bool) -> anyhow::Result<String> {
        let exe = std::env::current_exe()?;
        let out = Command::new(exe)
            .args(args)
            .stderr(if self.quiet {
                std::process::Stdio::null()
            } else {
                std::process::Stdio::inherit()
            })
            .output()?;
        let code = out.status.code();
        if out.status.success() || (failures_ok && code == Some(1)) {
            return Ok(String::from_utf8_lossy(&out.stdout).into_owned());
        }
        Err(anyhow::anyhow!(
            "`magbeads {}` ended with exit code {:?}",
            args.join(" "),
            code
        ))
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

/// Runs `magbeads SUB ARGS… --out root/NAME --format json --quiet` and reads the
/// `summary.json` it writes there.
fn summary_of_run(r: &Runner, sub: &str, name: &str, args: &[&str]) -> anyhow::Result<Value> {
    let dir = r.root.join(name);
    let mut all: Vec<String> = vec![sub.into()];
    all.extend(args.iter().map(|a| a.to_string()));
    all.extend([
        "--out".into(),
        dir.display().to_string(),
        "--format".into(),
        "json".into(),
        "--quiet".into(),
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

/// Single-bead equilibrium: F_g and F_d against position, y0 against bias, the holding bias.
pub fn equilibrium(r: &Runner) -> anyhow::Result<Section> {
    let bias = match r.level {
        Level::Smoke => "0,0.5,1",
        _ => "0:1:0.125",
    };
    let dir = r.root.join("equilibrium");
    r.magbeads(
        &[
            "equilibrium".into(),
            "--chi".into(),
            "0.2,0.4,0.8".into(),
            "--bias".into(),
            bias.into(),
            "--out".into(),
            dir.display().to_string(),
            "--format".into(),
            "json".into(),
        ],
        false,
    )?;
    let summary = json(&dir.join("summary.json"))?;
    let holding = |chi: f64| {
        summary["holding_bias"]
            .as_array()?
            .iter()
            .find(|h| h["chi"].as_f64() == Some(chi))?["min_bias_T"]
            .as_f64()
    };
    let mut table = Table {
        caption: "Equilibrium position y0 of a single bead on the channel axis (mm; washed out: no crossing of F_g and F_d) and the overdamped drift time from y = 0 to 95 % of y0 (s)".into(),
        header: vec!["χ".into(), "bias (T)".into(), "y0 (mm)".into(), "drift time (s)".into()],
        rows: Vec::new(),
    };
    for res in summary["results"].as_array().into_iter().flatten() {
        table.rows.push(vec![
            format!("{}", res["chi"].as_f64().unwrap_or(f64::NAN)),
            format!("{}", res["bias_T"].as_f64().unwrap_or(f64::NAN)),
            res["y0_m"]
                .as_f64()
                .map_or("washed out".into(), |y| format!("{:.3}", y * 1e3)),
            res["drift_time_s"]
                .as_f64()
                .map_or("—".into(), |t| format!("{t:.1}")),
        ]);
    }
    let h02 = holding(0.2);
    let claims = vec![
        Claim {
            claim: "χ = 0.2: no equilibrium below a bias of 0.5 T (the drag exceeds the largest gradient force; Fig. FgFd a)".into(),
            paper: "0.5 T".into(),
            magbeads: h02.map_or("never held".into(), |b| format!("{b:.3} T")),
            verdict: claims::holding_bias_chi02(h02),
            why: "Tolerance: within ±0.1 T. The paper's printed moment law m = VχB/µ0 (clip saturation, no demagnetisation) on the scenario's geometry holds χ = 0.2 from about 0.21 T; the paper's 0.5 T is reproduced only with demagnetisation and Fröhlich–Kennelly saturation (physics.md §8.10), so its code probably differs from its formulas.".into(),
        },
        Claim {
            claim: "χ = 0.4 and 0.8: held at every bias (Fig. FgFd b, c)".into(),
            paper: "held from 0 T".into(),
            magbeads: format!(
                "χ = 0.4 from {}, χ = 0.8 from {}",
                holding(0.4).map_or("never".into(), |b| format!("{b} T")),
                holding(0.8).map_or("never".into(), |b| format!("{b} T"))
            ),
            verdict: claims::held_from_zero(holding(0.4), holding(0.8)),
            why: "Tolerance: both are held at 0 T.".into(),
        },
    ];
    Ok(Section {
        title: "Single-bead equilibrium position".into(),
        text: format!("`magbeads equilibrium --chi 0.2,0.4,0.8 --bias {bias}`: the gradient force F_g,y of the charge sheets and the bias on one bead moving along the channel axis, against the Stokes drag F_d of the plug flow; y0 is the first crossing downstream of y = 0."),
        figures: vec![
            figure("equilibrium/force_vs_position.png", "−F_g,y against position y along the channel for each bias (one panel per χ) and the drag F_d (black); crossings are the equilibrium positions y0."),
            figure("equilibrium/y0_vs_bias.png", "Equilibrium position y0 (mm) against the bias field (T) for each χ; missing points are washed out."),
        ],
        tables: vec![table],
        claims,
        wall_s: 0.0,
    })
}

/// Time series of a run folder's observables: (time, value) of column `name` where defined.
fn series(dir: &Path, name: &str) -> Vec<(f64, f64)> {
    columns(&dir.join("observables.csv"), &["time_s", name])
        .into_iter()
        .filter_map(|c| Some((c[0]?, c[1]?)))
        .collect()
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

/// Draws the top view of frame `k` of the run in `dir` into `file`, titled `title`.
fn snapshot(out: &OutDir, dir: &Path, k: usize, file: &str, title: &str) -> anyhow::Result<()> {
    let path = dir.join(format!("frames/frame_{k:06}.vtu"));
    let text = std::fs::read_to_string(&path)
        .map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))?;
    let (pos, chain) = read_vtu(&text, "chain_id")
        .ok_or_else(|| anyhow::anyhow!("{}: no points or chain_id", path.display()))?;
    let channel = Scenario::default().channel;
    let (top, _, width) = bead_views(&pos, &chain, &channel, title);
    out.write_png(file, |p| draw_scatter(p, &top, width, 420))
}

/// The timeline: chaining, drift to y0, response to the bias step.
pub fn timeline(r: &Runner, out: &OutDir, file: &Path) -> anyhow::Result<Section> {
    let dir = r.sweep(file, "timeline")?.join("runs/00000");
    let ends = phase_ends(&dir)?;
    let t_step = ends[ends.len() - 2];
    let chains = series(&dir, "chains");
    let peak = chains
        .windows(2)
        .position(|w| w[1].1 < w[0].1 && w[0].1 > 0.0)
        .unwrap_or(chains.len().saturating_sub(1));
    let t_peak = chains.get(peak).map(|c| c.0);
    let y = series(&dir, "mean_chain_y_m");
    let drift: Vec<(f64, f64)> = y
        .iter()
        .copied()
        .filter(|(t, _)| t_peak.is_some_and(|tp| *t >= tp) && *t <= t_step * (1.0 + 1e-12))
        .collect();
    let t_drift = t_peak.and_then(|tp| settle_time(&drift, tp, 0.05).map(|d| d + tp));
    let gap = series(&dir, "mean_gap_m");
    let t_gap = settle_time(&gap, t_step, 0.1);
    let times: Vec<f64> = chains.iter().map(|c| c.0).collect();
    let frame_at = |t: f64| times.iter().position(|&x| x >= t - 1e-12).unwrap_or(0);
    let last = times.len().saturating_sub(1);
    let shots = [
        (
            0,
            "timeline_a_start.png",
            "a: start (random beads)".to_string(),
        ),
        (
            peak,
            "timeline_b_chained.png",
            format!("b: chained (cluster count peaks at {})", secs(t_peak)),
        ),
        (
            frame_at(t_step),
            "timeline_c_equilibrium.png",
            format!("c: before the bias step, t = {t_step} s"),
        ),
        (
            last,
            "timeline_d_bias.png",
            "d: after the bias step".to_string(),
        ),
    ];
    let mut figures = Vec::new();
    for (k, name, title) in &shots {
        snapshot(out, &dir, *k, name, title)?;
        figures.push(figure(
            name,
            &format!("Top view (x across, y along the flow, µm), colour = chain: {title}."),
        ));
    }
    let speed = series(&dir, "mean_speed_m_per_s");
    let line = |label: &str, pts: Vec<(f64, f64)>| Series {
        label: label.into(),
        points: pts,
        reference: false,
        error_bars: Vec::new(),
    };
    let panels = [
        Panel {
            title: "mean chain position".into(),
            x_label: "time (s)".into(),
            y_label: "y (mm)".into(),
            series: vec![line(
                "mean chain y",
                y.iter().map(|p| (p.0, p.1 * 1e3)).collect(),
            )],
        },
        Panel {
            title: "mean bead speed".into(),
            x_label: "time (s)".into(),
            y_label: "speed (µm/s)".into(),
            series: vec![line(
                "mean speed",
                speed.iter().map(|p| (p.0, p.1 * 1e6)).collect(),
            )],
        },
        Panel {
            title: "mean gap between chains".into(),
            x_label: "time (s)".into(),
            y_label: "gap (µm)".into(),
            series: vec![line(
                "mean gap",
                gap.iter().map(|p| (p.0, p.1 * 1e6)).collect(),
            )],
        },
    ];
    out.write_png("timeline_curves.png", |p| {
        draw_panels(p, &panels, 1500, 450)
    })?;
    figures.push(figure("timeline_curves.png", "Mean chain position y (mm), mean bead speed (µm/s) and mean gap (µm) against time (s); the bias step is at the start of the last phase."));
    let frame_step = times
        .windows(2)
        .map(|w| w[1] - w[0])
        .find(|d| *d > 0.0)
        .unwrap_or(0.0);
    let claims = vec![
        Claim {
            claim: "The beads self-organise into chains within a few µs".into(),
            paper: "a few µs".into(),
            magbeads: format!("cluster count peaks at {} (frames every {})", secs(t_peak), secs(Some(frame_step))),
            verdict: claims::chaining_time(t_peak),
            why: "Tolerance: the peak comes within 10 µs. Chaining is set by the dipolar attraction against Stokes drag over the mean bead distance: µs–sub-ms depending on χ, B and density (physics.md §8.11); the first frames after the start already hold most chains.".into(),
        },
        Claim {
            claim: "After about 16 s the chain array finds its equilibrium position".into(),
            paper: "16 s".into(),
            magbeads: format!("within 5 % of its position at {t_step} s after {}", secs(t_drift)),
            verdict: claims::drift_time(t_drift),
            why: "Tolerance: within ±4 s. The time to within 5 % of the phase-1 end position; at 460 µm/s the drift over ~3 mm takes about that long for a single bead (the equilibrium section's drift time).".into(),
        },
        Claim {
            claim: "A bias step changes the gaps in around 0.13 s".into(),
            paper: "0.13 s".into(),
            magbeads: format!("gap within 10 % of its final change {} after the 0.5 T step", secs(t_gap)),
            verdict: claims::gap_settle_time(t_gap),
            why: "Tolerance: within a factor 2. The gap follows the moments at once and then the array's slow drift to the new y0 (the bias also moves the equilibrium position), which stretches the settle time; the paper does not define how it measured its 0.13 s.".into(),
        },
    ];
    Ok(Section {
        title: "Timeline: chaining, drift, bias step".into(),
        text: "One run of the canonical chip (χ = 0.4, density 0.03, studies/timeline.toml): random beads, 20 s without bias (frames every 50 µs at first), then 1 s at 0.5 T.".into(),
        figures,
        tables: Vec::new(),
        claims,
        wall_s: 0.0,
    })
}

/// One row of a sweep's `sweep.json`.
struct SweepRow {
    coords: Vec<usize>,
    repeat: usize,
    last: Value,
    settle: Option<f64>,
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

/// Gap against bias for three susceptibilities, with settle times and washout.
pub fn gap_vs_bias(r: &Runner, out: &OutDir, file: &Path) -> anyhow::Result<Section> {
    let dir = r.sweep(file, "gap_vs_bias")?;
    let (doc, rows) = sweep_rows(&dir)?;
    let (chis, biases) = (axis_values(&doc, 0), axis_values(&doc, 1));
    let at = |c: usize, b: usize| rows.iter().filter(move |r| r.coords == [c, b]);
    let gaps = |c: usize, b: usize| -> Vec<f64> {
        at(c, b)
            .filter_map(|r| r.last["mean_gap_m"].as_f64())
            .collect()
    };
    let mut table = Table {
        caption: "Final mean gap (mean ± sd over seeds), washed-out fraction, chain array position and settle time of the gap after the bias step".into(),
        header: vec!["χ".into(), "bias (T)".into(), "gap".into(), "washed out".into(), "array y (mm)".into(), "settle time (s)".into()],
        rows: Vec::new(),
    };
    let washed = |c: usize, b: usize| -> f64 {
        let f: Vec<f64> = at(c, b)
            .filter_map(|r| {
                let w = r.last["washed_out"].as_f64()?;
                Some(w / (w + r.last["beads"].as_f64()?))
            })
            .collect();
        mean_sd(&f).map_or(1.0, |m| m.0)
    };
    for (c, chi) in chis.iter().enumerate() {
        for (b, bias) in biases.iter().enumerate() {
            let ys: Vec<f64> = at(c, b)
                .filter_map(|r| r.last["mean_chain_y_m"].as_f64())
                .collect();
            let st: Vec<f64> = at(c, b).filter_map(|r| r.settle).collect();
            table.rows.push(vec![
                format!("{chi}"),
                format!("{bias}"),
                um(mean_sd(&gaps(c, b))),
                format!("{:.0} %", 100.0 * washed(c, b)),
                mean_sd(&ys).map_or("—".into(), |m| format!("{:.3}", m.0 * 1e3)),
                mean_sd(&st).map_or("—".into(), |m| format!("{:.2}", m.0)),
            ]);
        }
    }
    // Gap against time after the step, seed 0, one panel per χ.
    let panels: Vec<Panel> = chis
        .iter()
        .enumerate()
        .map(|(c, chi)| Panel {
            title: format!("χ = {chi}"),
            x_label: "time after the bias step (s)".into(),
            y_label: "mean gap (µm)".into(),
            series: biases
                .iter()
                .enumerate()
                .filter_map(|(b, bias)| {
                    let row = at(c, b).find(|r| r.repeat == 0)?;
                    let t0 = phase_ends(&row.folder)
                        .ok()
                        .and_then(|e| e.get(e.len().checked_sub(2)?).copied())?;
                    Some(Series {
                        label: format!("{bias} T"),
                        points: series(&row.folder, "mean_gap_m")
                            .into_iter()
                            .filter(|p| p.0 >= t0 - 1e-9)
                            .map(|p| (p.0 - t0, p.1 * 1e6))
                            .collect(),
                        reference: false,
                        error_bars: Vec::new(),
                    })
                })
                .collect(),
        })
        .collect();
    out.write_png("gap_response.png", |p| draw_panels(p, &panels, 1500, 450))?;

    let chi_index = |x: f64| chis.iter().position(|c| (c - x).abs() < 1e-12);
    let bias_index = |x: f64| biases.iter().position(|b| (b - x).abs() < 1e-12);
    let mut claims = Vec::new();
    match (chi_index(0.4), bias_index(0.0), bias_index(1.0)) {
        (Some(c), Some(b0), Some(b1)) => {
            let (g0, g1) = (mean_sd(&gaps(c, b0)), mean_sd(&gaps(c, b1)));
            let pts: Vec<(f64, f64)> = (0..biases.len())
                .filter_map(|b| Some((biases[b], mean_sd(&gaps(c, b))?.0)))
                .collect();
            let r2 = linear_r2(&pts);
            claims.push(Claim {
                claim: "χ = 0.4: the gap grows linearly with the bias, from 18 µm at 0 T to 24 µm at 1 T".into(),
                paper: "18 → 24 µm, linear".into(),
                magbeads: format!("{} → {}, R² of a line {}", um(g0), um(g1), r2.map_or("—".into(), |r| format!("{r:.2}"))),
                verdict: claims::gap_growth(g0.map(|g| g.0), g1.map(|g| g.0), r2),
                why: "Tolerance: both ends are within ±3 µm and R² ≥ 0.9. The gap depends on the array's position (the bias also moves y0 upstream, into a stronger gradient) and on the bead count per chain; the paper does not say how long it let phase 2 run.".into(),
            });
        }
        _ => claims.push(not_checked(
            "χ = 0.4: gap 18 → 24 µm",
            "18 → 24 µm",
            "the sweep has no χ = 0.4 with biases 0 and 1 T",
        )),
    }
    if let Some(c) = chi_index(0.2) {
        let held = biases
            .iter()
            .enumerate()
            .find(|(b, _)| washed(c, *b) < 0.5)
            .map(|(_, v)| *v);
        claims.push(Claim {
            claim: "χ = 0.2: gaps only above 0.5 T; below, the beads are washed out".into(),
            paper: "chains from > 0.5 T".into(),
            magbeads: held.map_or("washed out at every bias".into(), |b| format!("most beads stay from {b} T")),
            verdict: claims::chains_from_bias_chi02(held),
            why: "Tolerance: within one bias step (0.125 T). With the printed moment law a single χ = 0.2 bead is held from about 0.21 T (equilibrium section); in the many-bead run the chains' mutual induction holds them at lower bias still (physics.md §8.10).".into(),
        });
    }
    if let (Some(c), Some(b5)) = (chi_index(0.8), bias_index(0.5)) {
        let high: Vec<f64> = (b5..biases.len())
            .filter_map(|b| Some(mean_sd(&gaps(c, b))?.0))
            .collect();
        let spread = mean_sd(&high).map(|(m, _)| {
            (high.iter().cloned().fold(f64::MIN, f64::max)
                - high.iter().cloned().fold(f64::MAX, f64::min))
                / m
        });
        claims.push(Claim {
            claim: "χ = 0.8: the beads saturate, so gaps are similar above 0.5 T".into(),
            paper: "similar above 0.5 T".into(),
            magbeads: spread.map_or("—".into(), |s| format!("gaps from 0.5 T on differ by {:.1} % of their mean", 100.0 * s)),
            verdict: claims::saturated_gap_spread(spread),
            why: "Tolerance: the range of the mean gaps from 0.5 T on is at most 10 % of their mean (saturation at 1 T with clip saturation is reached near |B| = Ms/χ ≈ 1.25 T for χ = 0.8 at the centre field of about 1 T plus the bias).".into(),
        });
    }
    let settles: Vec<f64> = rows
        .iter()
        .filter(|r| {
            r.coords
                .get(1)
                .is_some_and(|&b| biases.get(b).is_some_and(|v| *v > 0.0))
        })
        .filter_map(|r| r.settle)
        .collect();
    let median = median(&settles);
    claims.push(Claim {
        claim: "The gaps change in around 0.13 s after the bias step".into(),
        paper: "0.13 s".into(),
        magbeads: format!("median settle time {} over {} runs with a bias step", secs(median), settles.len()),
        verdict: claims::gap_settle_time(median),
        why: "Tolerance: within a factor 2. Settle time: from the step until the gap stays within 10 % of its change around its final value. The gap jumps with the moments within a few frames and then creeps while the array drifts to its new y0, so the settle time measures the drift as well.".into(),
    });
    Ok(Section {
        title: "Gap against bias field and susceptibility".into(),
        text: format!(
            "`magbeads sweep {}`: {} runs ({} χ × {} biases × {} seeds); phase 1 without bias is shared by the biases of each χ and seed and run once; phase 2 at the bias.",
            file.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
            rows.len(),
            chis.len(),
            biases.len(),
            doc["seeds"].as_u64().unwrap_or(1)
        ),
        figures: vec![
            figure("gap_vs_bias/sweep_axis1.png", "Mean gap (µm), chain array position y (mm) and settle time (s) against the bias field (T), one curve per χ, mean ± standard deviation over seeds."),
            figure("gap_response.png", "Mean gap (µm) against time after the bias step (s), one panel per χ, one curve per bias (first seed)."),
        ],
        tables: vec![table],
        claims,
        wall_s: 0.0,
    })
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

/// Chains at three bead densities: thickness, spanning, clumps.
pub fn density(r: &Runner, out: &OutDir, file: &Path) -> anyhow::Result<Section> {
    let dir = r.sweep(file, "density")?;
    let (doc, rows) = sweep_rows(&dir)?;
    let densities = axis_values(&doc, 0);
    let mut table = Table {
        caption: "Chains at the end, over all seeds: count, mean thickness (beads across), fraction more than 2 beads thick (thickness > 2.5), fraction not spanning the channel height".into(),
        header: vec!["density".into(), "beads".into(), "chains".into(), "mean thickness".into(), "> 2 thick".into(), "not spanning".into()],
        rows: Vec::new(),
    };
    let mut thick_fraction = Vec::new();
    let mut histogram = Vec::new();
    let mut figures = Vec::new();
    for (k, rho) in densities.iter().enumerate() {
        let runs: Vec<&SweepRow> = rows.iter().filter(|r| r.coords == [k]).collect();
        let mut thickness = Vec::new();
        let mut not_spanning = 0usize;
        for run in &runs {
            for c in columns(&run.folder.join("chains.csv"), &["thickness"]) {
                if let Some(t) = c[0] {
                    thickness.push(t);
                }
            }
            let text = std::fs::read_to_string(run.folder.join("chains.csv")).unwrap_or_default();
            not_spanning += text
                .lines()
                .skip(1)
                .filter(|l| l.contains(",false,"))
                .count();
        }
        let n = thickness.len().max(1) as f64;
        let thick = thickness.iter().filter(|t| **t > 2.5).count() as f64 / n;
        thick_fraction.push(thick);
        let beads = runs
            .first()
            .and_then(|r| r.last["beads"].as_u64())
            .unwrap_or(0);
        table.rows.push(vec![
            format!("{rho}"),
            format!("{beads}"),
            format!("{}", thickness.len()),
            mean_sd(&thickness).map_or("—".into(), |m| format!("{:.2}", m.0)),
            format!("{:.0} %", 100.0 * thick),
            format!("{:.0} %", 100.0 * not_spanning as f64 / n),
        ]);
        let bins: Vec<(f64, f64)> = (0..16)
            .map(|b| {
                let lo = 0.5 + 0.5 * b as f64;
                let count = thickness
                    .iter()
                    .filter(|t| **t >= lo && **t < lo + 0.5)
                    .count();
                (lo + 0.25, count as f64 / n)
            })
            .collect();
        histogram.push(Series {
            label: format!("density {rho}"),
            points: bins,
            reference: false,
            error_bars: Vec::new(),
        });
        if let Some(run) = runs.iter().find(|r| r.repeat == 0) {
            for view in ["top_view.png", "side_view.png"] {
                let rel = run
                    .folder
                    .strip_prefix(&r.root)
                    .unwrap_or(&run.folder)
                    .join(view);
                figures.push(figure(
                    &rel.display().to_string(),
                    &format!(
                        "Density {rho}, final configuration, {} (µm), colour = chain.",
                        view.trim_end_matches(".png").replace('_', " ")
                    ),
                ));
            }
        }
    }
    let panel = Panel {
        title: "chain thickness".into(),
        x_label: "thickness (beads across the cross-section)".into(),
        y_label: "fraction of chains".into(),
        series: histogram,
    };
    out.write_png("density_thickness.png", |p| {
        draw_panels(p, &[panel], 900, 450)
    })?;
    figures.insert(0, figure("density_thickness.png", "Histogram of chain thickness (members · 2a / length) per bead density, fraction of chains per 0.5-wide bin."));
    let idx = |x: f64| densities.iter().position(|d| (d - x).abs() < 1e-12);
    let claim = match (idx(0.03), idx(0.07), idx(0.11)) {
        (Some(a), Some(b), Some(c)) => {
            let (fa, fb, fc) = (thick_fraction[a], thick_fraction[b], thick_fraction[c]);
            Claim {
                claim: "Up to a density of 0.07 the chains are at most 2 beads thick; above, the beads get clumpy".into(),
                paper: "≤ 2 thick up to 0.07; clumpy at 0.11".into(),
                magbeads: format!("chains more than 2 thick: {:.0} % at 0.03, {:.0} % at 0.07, {:.0} % at 0.11", 100.0 * fa, 100.0 * fb, 100.0 * fc),
                verdict: claims::thickness_by_density(fa, fb, fc),
                why: "Tolerance: at most 20 % of the chains are thicker than 2.5 beads at 0.03 and 0.07, and more at 0.11 than at 0.07. The paper judged its pictures; this is a count.".into(),
            }
        }
        _ => not_checked(
            "≤ 2 thick up to 0.07",
            "0.07",
            "the sweep lacks one of the densities 0.03, 0.07, 0.11",
        ),
    };
    Ok(Section {
        title: "Bead density".into(),
        text: format!(
            "`magbeads sweep {}`: densities {:?} (bead volume over the wrapping box), {} seed(s), no bias.",
            file.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
            densities,
            doc["seeds"].as_u64().unwrap_or(1)
        ),
        figures,
        tables: vec![table],
        claims: vec![claim],
        wall_s: 0.0,
    })
}

/// The blood cell: the stretch test against Mills et al. and the force of a cell on a chain.
pub fn blood_cell(r: &Runner) -> anyhow::Result<Section> {
    let forces: &[&str] = match r.level {
        Level::Full => &[],
        Level::Quick => &["--forces", "0:200e-12:20e-12"],
        Level::Smoke => &["--forces", "0,40e-12", "--spacing", "1.2e-6"],
    };
    let summary = summary_of_run(r, "stretch", "stretch", forces)?;
    let mu = summary["mu_N_per_m"].as_f64();
    let residual = summary["residual_m"].as_f64();
    let mut claims = vec![
        Claim {
            claim: "The cell model has the shear modulus of Hénon et al. (D_T = D0 − F/(2πµ))".into(),
            paper: "µ = 2.5 ± 0.4 µN/m".into(),
            magbeads: mu.map_or("—".into(), |m| format!("µ = {:.2} µN/m (paper's spring constants)", m * 1e6)),
            verdict: claims::shear_modulus(mu),
            why: "Tolerance: within Hénon's ±0.4 µN/m. The paper's law F = k_s·δ|δ| has no stiffness at rest and its k_s carry no units (physics.md §8.8, §8.9); docs/CELL.md gives the calibrated constants.".into(),
        },
        Claim {
            claim: "The model follows the optical-tweezers stretch data".into(),
            paper: "Mills et al. 2004 (0–193 pN)".into(),
            magbeads: residual.map_or("—".into(), |d| format!("rms distance from the data {:.2} µm", d * 1e6)),
            verdict: claims::stretch_residual(residual),
            why: "Tolerance: the rms distance of axial and transverse diameters from the data is at most 0.5 µm. The paper's model (no bending) folds across the force and collapses transversally, to one of several equilibria (docs/CELL.md); the membrane model below adds bending.".into(),
        },
    ];
    // The membrane model of docs/CELL.md: bending κ ≈ 2e-19 J (k_b = 2κ/√3) and the paper's
    // constants times the scale `stretch --calibrate` fits with it.
    let (bending, scale) = (
        MEMBRANE_BENDING_J.to_string(),
        MEMBRANE_KS_SCALE.to_string(),
    );
    let membrane_args: Vec<&str> = [
        forces,
        &["--bending-stiffness", &bending, "--ks-scale", &scale],
    ]
    .concat();
    let membrane = summary_of_run(r, "stretch", "stretch_membrane", &membrane_args)?;
    let (mu_b, residual_b) = (
        membrane["mu_N_per_m"].as_f64(),
        membrane["residual_m"].as_f64(),
    );
    claims.push(Claim {
        claim: "A membrane model with bending follows the stretch data".into(),
        paper: "— (the paper has no bending)".into(),
        magbeads: match (residual_b, mu_b) {
            (Some(d), Some(m)) => format!("rms distance {:.2} µm, µ = {:.2} µN/m (bending {MEMBRANE_BENDING_J:e} J, constants × {MEMBRANE_KS_SCALE})", d * 1e6, m * 1e6),
            _ => "—".into(),
        },
        verdict: claims::stretch_residual(residual_b),
        why: "Same tolerance as above (0.5 µm rms). Bending keeps the pulled disc from folding across the force; the stiffness scale is the one `stretch --bending-stiffness 2.3e-19 --calibrate` fits. The data's own spread is about ±1 µm (physics.md §6.3).".into(),
    });
    // The spheroid drag only: with the paper's per-node drag (40 times more) the cell pressed
    // on the chain advances by ever smaller steps (docs/CELL.md), too slow for a report.
    let short: &[&str] = match r.level {
        Level::Full | Level::Quick => &[],
        Level::Smoke => &["--upstream-m", "5.5e-6", "--duration-s", "0.004"],
    };
    let chain = summary_of_run(r, "cell-on-chain", "cell_on_chain", short)?;
    let (ratio, force) = (
        chain["peak_force_over_drag"].as_f64(),
        chain["peak_force_N"].as_f64(),
    );
    claims.push(Claim {
        claim: "The force of a cell on a chain bead is 1000 times smaller than the drag or the gradient force".into(),
        paper: "1/1000 of the bead drag (1.3e-10 N)".into(),
        magbeads: match (ratio, force) {
            (Some(q), Some(f)) => format!("spheroid drag: largest {f:.2e} N per bead = {q:.2} × the drag"),
            _ => "—".into(),
        },
        verdict: claims::cell_force_ratio(ratio),
        why: "Tolerance: a ratio of at most 2e-3. The cell pressed on a fixed chain by the flow pushes it with about its whole drag (spheroid: 4.5e-10 N for the cell), shared by the few beads it touches, so the force per bead is of the order of a bead's drag, not a thousandth of it; the paper does not say how it averaged or which force it compared.".into(),
    });
    let figures = vec![
        figure("stretch/stretch.png", "Axial and transverse diameter (µm) against the stretching force (pN): the model (paper's constants) against the data of Mills et al. 2004 and its band."),
        figure("stretch_membrane/stretch.png", "The same test with bending (2.3e-19 J per hinge) and the paper's constants scaled by the calibrated factor."),
        figure("cell_on_chain/force.png", "Force of the cell on the chain beads (log10 N, 1 ms means) against time (ms), node drag scaled to the spheroid, fixed chain; black: the bead's drag and its peak gradient force."),
    ];
    Ok(Section {
        title: "Blood cell".into(),
        text: "`magbeads stretch`: the Evans–Fung cell, triangulated, pulled at two rim patches with ±F and relaxed at each force; the transverse diameter gives the shear modulus. `magbeads cell-on-chain`: the same cell carried by the flow onto a fixed chain of 10 beads at y0, with the node drag scaled to the oblate spheroid's (the paper's 6πη·r per node is 40 times more; that run is not in the report, docs/CELL.md).".into(),
        figures,
        tables: Vec::new(),
        claims,
        wall_s: 0.0,
    })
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
