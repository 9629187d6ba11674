//! The gap against bias field and susceptibility: the branched sweep, its plots and claims.

use super::*;

/// The gap sweep's rows, by χ index and bias index.
struct GapSweep {
    chis: Vec<f64>,
    biases: Vec<f64>,
    rows: Vec<SweepRow>,
    seeds: u64,
}

impl GapSweep {
    /// The rows of susceptibility `c` and bias `b` (one per seed).
    fn at(&self, c: usize, b: usize) -> impl Iterator<Item = &SweepRow> {
        self.rows.iter().filter(move |r| r.coords == [c, b])
    }

    /// The final mean gaps of `(c, b)`, m.
    fn gaps(&self, c: usize, b: usize) -> Vec<f64> {
        self.finals(c, b, "mean_gap_m")
    }

    /// The final values of observable `key` of `(c, b)`.
    fn finals(&self, c: usize, b: usize, key: &str) -> Vec<f64> {
        self.at(c, b).filter_map(|r| r.last[key].as_f64()).collect()
    }

    /// Mean washed-out fraction of `(c, b)` (1 without rows).
    fn washed(&self, c: usize, b: usize) -> f64 {
        let f: Vec<f64> = self
            .at(c, b)
            .filter_map(|r| {
                let w = r.last["washed_out"].as_f64()?;
                Some(w / (w + r.last["beads"].as_f64()?))
            })
            .collect();
        mean_sd(&f).map_or(1.0, |m| m.0)
    }

    /// Whether every run of `(c, b)` ends with its array held, and the fastest array's mean
    /// bead speed over the last tenth of the phase, m/s.
    fn held(&self, c: usize, b: usize) -> (bool, f64) {
        let held = self.at(c, b).all(|r| r.held == Some(true));
        let speed = self.at(c, b).filter_map(|r| r.speed).fold(0.0, f64::max);
        (held, speed)
    }

    /// Index of susceptibility `x` on the sweep's axis.
    fn chi_index(&self, x: f64) -> Option<usize> {
        self.chis.iter().position(|c| (c - x).abs() < 1e-12)
    }

    /// Index of bias `x` (T) on the sweep's axis.
    fn bias_index(&self, x: f64) -> Option<usize> {
        self.biases.iter().position(|b| (b - x).abs() < 1e-12)
    }
}

/// Gap against bias for three susceptibilities, with settle times and washout.
pub fn gap_vs_bias(r: &Runner, out: &OutDir, file: &Path) -> anyhow::Result<Section> {
    let dir = r.sweep(file, "gap_vs_bias")?;
    let (doc, rows) = sweep_rows(&dir)?;
    let g = GapSweep {
        chis: axis_values(&doc, 0),
        biases: axis_values(&doc, 1),
        rows,
        seeds: doc["seeds"].as_u64().unwrap_or(1),
    };
    let panels = response_panels(&g);
    out.write_png("gap_response.png", |p| draw_panels(p, &panels, 1500, 450))?;
    let mut claims = gap_growth_claims(&g);
    claims.extend(chi02_claim(&g));
    claims.extend(chi08_claim(&g));
    claims.push(settle_claim(&g));
    Ok(Section {
        title: "Gap against bias field and susceptibility".into(),
        text: format!(
            "`magbeads sweep {}`: {} runs ({} χ × {} biases × {} seeds); phase 1 without bias is shared by the biases of each χ and seed and run once; phase 2 at the bias.",
            file.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
            g.rows.len(),
            g.chis.len(),
            g.biases.len(),
            g.seeds
        ),
        figures: vec![
            figure("gap_vs_bias/sweep_axis1.png", "Mean gap (µm), chain array position y (mm) and settle time (s) against the bias field (T), one curve per χ, mean ± standard deviation over seeds."),
            figure("gap_response.png", "Mean gap (µm) against time after the bias step (s), one panel per χ, one curve per bias (first seed)."),
        ],
        tables: vec![result_table(&g)],
        claims,
        wall_s: 0.0,
    })
}

/// Final gap, washout, array position and settle time of each (χ, bias).
fn result_table(g: &GapSweep) -> Table {
    let mut table = Table {
        caption: "Final mean gap (mean ± sd over seeds), washed-out fraction, chain array position, whether the array is held at the end (the mean bead speed of every frame in the phase's last tenth below 1 % of the mean flow) or still drifting (the fastest seed's speed), and the settle time of the gap after the bias step (the mean over the seeds whose gap settled; — with the reason where none did)".into(),
        header: vec!["χ".into(), "bias (T)".into(), "gap".into(), "washed out".into(), "array y (mm)".into(), "array at the end".into(), "settle time (s)".into()],
        rows: Vec::new(),
    };
    for (c, chi) in g.chis.iter().enumerate() {
        for (b, bias) in g.biases.iter().enumerate() {
            let ys: Vec<f64> = g
                .at(c, b)
                .filter_map(|r| r.last["mean_chain_y_m"].as_f64())
                .collect();
            let st: Vec<f64> = g.at(c, b).filter_map(|r| r.settle).collect();
            let runs = g.at(c, b).count();
            let note = g.at(c, b).find_map(|r| r.settle_note.clone());
            table.rows.push(vec![
                format!("{chi}"),
                format!("{bias}"),
                um(mean_sd(&g.gaps(c, b))),
                format!("{:.0} %", 100.0 * g.washed(c, b)),
                mean_sd(&ys).map_or("—".into(), |m| format!("{:.3}", m.0 * 1e3)),
                match g.held(c, b) {
                    (true, _) => "held".to_string(),
                    (false, v) => format!("drifting ({:.0} µm/s)", v * 1e6),
                },
                match mean_sd(&st) {
                    None => format!("— ({})", note.as_deref().unwrap_or("no settle time")),
                    Some(m) if st.len() < runs => {
                        format!("{:.2} ({} of {runs} seeds)", m.0, st.len())
                    }
                    Some(m) => format!("{:.2}", m.0),
                },
            ]);
        }
    }
    table
}

/// Gap against time after the step, seed 0, one panel per χ.
fn response_panels(g: &GapSweep) -> Vec<Panel> {
    g.chis
        .iter()
        .enumerate()
        .map(|(c, chi)| Panel {
            title: format!("χ = {chi}"),
            x_label: "time after the bias step (s)".into(),
            y_label: "mean gap (µm)".into(),
            series: g
                .biases
                .iter()
                .enumerate()
                .filter_map(|(b, bias)| {
                    let row = g.at(c, b).find(|r| r.repeat == 0)?;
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
                        style: Style::Palette,
                        error_bars: Vec::new(),
                    })
                })
                .collect(),
        })
        .collect()
}

/// χ = 0.4: linear growth of the gap from 0 T to 1 T, read as the surface gap and as the
/// centre spacing (the paper does not define its gap), each against the same tolerance.
fn gap_growth_claims(g: &GapSweep) -> Vec<Claim> {
    let (Some(c), Some(b0), Some(b1)) = (g.chi_index(0.4), g.bias_index(0.0), g.bias_index(1.0))
    else {
        return vec![not_checked(
            "χ = 0.4: gap 18 → 24 µm",
            "18 → 24 µm",
            "the sweep has no χ = 0.4 with biases 0 and 1 T",
        )];
    };
    [
        ("mean_gap_m", "the surface gap between neighbouring chains"),
        ("mean_spacing_m", "the centre-to-centre spacing of neighbouring chains"),
    ]
    .iter()
    .map(|(key, reading)| {
        let at = |b: usize| mean_sd(&g.finals(c, b, key));
        let (g0, g1) = (at(b0), at(b1));
        let pts: Vec<(f64, f64)> = (0..g.biases.len())
            .filter_map(|b| Some((g.biases[b], at(b)?.0)))
            .collect();
        let r2 = linear_r2(&pts);
        Claim {
            claim: format!("χ = 0.4: the gap grows linearly with the bias, from 18 µm at 0 T to 24 µm at 1 T — the gap read as {reading}"),
            paper: "18 → 24 µm, linear".into(),
            magbeads: format!("{} → {}, R² of a line {}", um(g0), um(g1), r2.map_or("—".into(), |r| format!("{r:.2}"))),
            verdict: claims::gap_growth(g0.map(|g| g.0), g1.map(|g| g.0), r2),
            why: "Tolerance: both ends are within ±3 µm and R² ≥ 0.9, the same for both readings of the paper's undefined gap. The gap depends on the array's position (the bias also moves y0 upstream, into a stronger gradient) and on the bead count per chain; the paper does not say how long it let phase 2 run.".into(),
        }
    })
    .collect()
}

/// χ = 0.2: the bias from which most beads stay, held: "not yet washed out" is not "held",
/// so a bias whose arrays still drift leaves the claim unjudged.
fn chi02_claim(g: &GapSweep) -> Option<Claim> {
    let c = g.chi_index(0.2)?;
    let staying = g
        .biases
        .iter()
        .enumerate()
        .find(|(b, _)| g.washed(c, *b) < 0.5);
    let claim = "χ = 0.2: gaps only above 0.5 T; below, the beads are washed out";
    let paper = "chains from > 0.5 T";
    if let Some((b, bias)) = staying {
        let (held, speed) = g.held(c, b);
        if !held {
            return Some(Claim {
                claim: claim.into(),
                paper: paper.into(),
                magbeads: format!("most beads are still in the channel from {bias} T, but the array there still drifts at {:.1} µm/s at the end of the phase", speed * 1e6),
                verdict: Verdict::NotChecked,
                why: format!("Held means a near-stationary array: the mean bead speed over the phase's last tenth below {:.0} % of the mean flow. An array that still drifts is not yet washed out, not held; a longer phase 2 would tell.", 100.0 * crate::sweep::table::HELD_FRACTION),
            });
        }
    }
    let held = staying.map(|(_, v)| *v);
    Some(Claim {
        claim: claim.into(),
        paper: paper.into(),
        magbeads: held.map_or("washed out at every bias".into(), |b| format!("most beads stay from {b} T (held)")),
        verdict: claims::chains_from_bias_chi02(held),
        why: "Tolerance: within one bias step (0.125 T). With the printed moment law a single χ = 0.2 bead is held from about 0.21 T (equilibrium section); in the many-bead run the chains' mutual induction holds them at lower bias still (docs/PHYSICS.md §8.10).".into(),
    })
}

/// χ = 0.8: saturated beads, similar gaps from 0.5 T on.
fn chi08_claim(g: &GapSweep) -> Option<Claim> {
    let (c, b5) = (g.chi_index(0.8)?, g.bias_index(0.5)?);
    let high: Vec<f64> = (b5..g.biases.len())
        .filter_map(|b| Some(mean_sd(&g.gaps(c, b))?.0))
        .collect();
    let spread = mean_sd(&high).map(|(m, _)| {
        (high.iter().cloned().fold(f64::MIN, f64::max)
            - high.iter().cloned().fold(f64::MAX, f64::min))
            / m
    });
    Some(Claim {
        claim: "χ = 0.8: the beads saturate, so gaps are similar above 0.5 T".into(),
        paper: "similar above 0.5 T".into(),
        magbeads: spread.map_or("—".into(), |s| format!("gaps from 0.5 T on differ by {:.1} % of their mean", 100.0 * s)),
        verdict: claims::saturated_gap_spread(spread),
        why: "Tolerance: the range of the mean gaps from 0.5 T on is at most 10 % of their mean (saturation at 1 T with clip saturation is reached near |B| = Ms/χ ≈ 1.25 T for χ = 0.8 at the centre field of about 1 T plus the bias).".into(),
    })
}

/// The median settle time of the gap after a bias step.
fn settle_claim(g: &GapSweep) -> Claim {
    let stepped: Vec<&SweepRow> = g
        .rows
        .iter()
        .filter(|r| {
            r.coords
                .get(1)
                .is_some_and(|&b| g.biases.get(b).is_some_and(|v| *v > 0.0))
        })
        .collect();
    let settles: Vec<f64> = stepped.iter().filter_map(|r| r.settle).collect();
    let unsettled = stepped.len() - settles.len();
    let median = median(&settles);
    Claim {
        claim: "The gaps change in around 0.13 s after the bias step".into(),
        paper: "0.13 s".into(),
        magbeads: format!("median settle time {} over the {} of {} runs with a bias step whose gap settled within the phase", secs(median), settles.len(), stepped.len()),
        verdict: claims::gap_settle_time(median),
        why: format!("Tolerance: within a factor 2. Settle time: from the step until the gap stays within 10 % of its change around its final value for at least two frames; {unsettled} run(s) did not settle within the phase (no settle time, not the phase's length). The gap jumps with the moments within a few frames and then creeps while the array drifts to its new y0, so the settle time measures the drift as well."),
    }
}
