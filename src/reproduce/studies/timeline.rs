//! The timeline study: chaining, the drift of the array, the bias step; snapshots and curves.

use super::*;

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

/// The timeline run's series and the times read from them.
struct Timeline {
    dir: PathBuf,
    /// Start of the last phase (the bias step), s.
    t_step: f64,
    /// Frame times, s.
    times: Vec<f64>,
    /// Frame at which the cluster count peaks.
    peak: usize,
    t_peak: Option<f64>,
    /// Time the array comes within 5 % of its phase-1 end position, s.
    t_drift: Option<f64>,
    /// Settle time of the gap after the bias step, s.
    t_gap: Result<f64, String>,
    /// End of the run, s.
    t_end: f64,
    y: Vec<(f64, f64)>,
    gap: Vec<(f64, f64)>,
}

impl Timeline {
    /// Reads the run in `dir`.
    fn read(dir: PathBuf) -> anyhow::Result<Timeline> {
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
        let t_drift =
            t_peak.and_then(|tp| settle_time(&drift, tp, 0.05).ok().map(|d| d.time_s + tp));
        let gap = series(&dir, "mean_gap_m");
        let t_gap = settle_time(&gap, t_step, 0.1)
            .map(|d| d.time_s)
            .map_err(|e| e.to_string());
        Ok(Timeline {
            times: chains.iter().map(|c| c.0).collect(),
            dir,
            t_step,
            peak,
            t_peak,
            t_drift,
            t_gap,
            t_end: *ends.last().expect("phases"),
            y,
            gap,
        })
    }

    /// The first frame at or after time `t` (s).
    fn frame_at(&self, t: f64) -> usize {
        self.times.iter().position(|&x| x >= t - 1e-12).unwrap_or(0)
    }

    /// The frame interval at the start, s.
    fn frame_step(&self) -> f64 {
        self.times
            .windows(2)
            .map(|w| w[1] - w[0])
            .find(|d| *d > 0.0)
            .unwrap_or(0.0)
    }
}

/// The timeline: chaining, drift to y0, response to the bias step.
pub fn timeline(r: &Runner, out: &OutDir, file: &Path) -> anyhow::Result<Section> {
    let tl = Timeline::read(r.sweep(file, "timeline")?.join("runs/00000"))?;
    let mut figures = snapshots(out, &tl)?;
    let panels = curves(&tl);
    out.write_png("timeline_curves.png", |p| {
        draw_panels(p, &panels, 1500, 450)
    })?;
    figures.push(figure("timeline_curves.png", "Mean chain position y (mm), mean bead speed (log10 of µm/s) and mean gap (µm) against time (s); the bias step is at the start of the last phase. The speed is on a log scale: the spikes at t = 0 and at the bias step (10⁴–10⁵ µm/s) are the first steps' collisions of beads pulled together, which a linear axis would let hide the slow drift of the array (tens of µm/s)."));
    Ok(Section {
        title: "Timeline: chaining, drift, bias step".into(),
        text: "One run of the canonical chip (χ = 0.4, density 0.03, studies/timeline.toml): random beads, 20 s without bias (frames every 50 µs at first), then 1 s at 0.5 T.".into(),
        figures,
        tables: Vec::new(),
        claims: timeline_claims(&tl),
        wall_s: 0.0,
    })
}

/// Top views at the start, at the chaining peak, before and after the bias step.
fn snapshots(out: &OutDir, tl: &Timeline) -> anyhow::Result<Vec<Figure>> {
    let (t_peak, t_step) = (tl.t_peak, tl.t_step);
    let last = tl.times.len().saturating_sub(1);
    let shots = [
        (
            0,
            "timeline_a_start.png",
            "a: start (random beads)".to_string(),
        ),
        (
            tl.peak,
            "timeline_b_chained.png",
            format!("b: chained (cluster count peaks at {})", secs(t_peak)),
        ),
        (
            tl.frame_at(t_step),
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
        snapshot(out, &tl.dir, *k, name, title)?;
        figures.push(figure(
            name,
            &format!("Top view (x across, y along the flow, µm), colour = chain: {title}."),
        ));
    }
    Ok(figures)
}

/// Chain position, bead speed and gap against time.
fn curves(tl: &Timeline) -> [Panel; 3] {
    let speed = series(&tl.dir, "mean_speed_m_per_s");
    let line = |label: &str, pts: Vec<(f64, f64)>| Series {
        label: label.into(),
        points: pts,
        style: Style::Palette,
        error_bars: Vec::new(),
    };
    [
        Panel {
            title: "mean chain position".into(),
            x_label: "time (s)".into(),
            y_label: "y (mm)".into(),
            series: vec![line(
                "mean chain y",
                tl.y.iter().map(|p| (p.0, p.1 * 1e3)).collect(),
            )],
        },
        Panel {
            title: "mean bead speed (log scale)".into(),
            x_label: "time (s)".into(),
            y_label: "log10 speed (µm/s)".into(),
            series: vec![line(
                "mean speed",
                speed
                    .iter()
                    .filter(|p| p.1 > 0.0)
                    .map(|p| (p.0, (p.1 * 1e6).log10()))
                    .collect(),
            )],
        },
        Panel {
            title: "mean gap between chains".into(),
            x_label: "time (s)".into(),
            y_label: "gap (µm)".into(),
            series: vec![line(
                "mean gap",
                tl.gap.iter().map(|p| (p.0, p.1 * 1e6)).collect(),
            )],
        },
    ]
}

/// The paper's timing claims: chaining, drift, gap response.
fn timeline_claims(tl: &Timeline) -> Vec<Claim> {
    let (t_peak, t_drift, t_gap, t_step) = (tl.t_peak, tl.t_drift, &tl.t_gap, tl.t_step);
    vec![
        Claim {
            claim: "The beads self-organise into chains within a few µs".into(),
            paper: "a few µs".into(),
            magbeads: format!("cluster count peaks at {} (frames every {})", secs(t_peak), secs(Some(tl.frame_step()))),
            verdict: claims::chaining_time(t_peak),
            why: "Tolerance: the peak comes within 10 µs. Chaining is set by the dipolar attraction against Stokes drag over the mean bead distance: µs–sub-ms depending on χ, B and density (docs/PHYSICS.md §8.11); the first frames after the start already hold most chains.".into(),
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
            magbeads: match t_gap {
                Ok(t) => format!("gap within 10 % of its final change {} after the 0.5 T step", secs(Some(*t))),
                Err(why) => format!("no settle time after the 0.5 T step: {why} (the phase lasts {})", secs(Some(tl.t_end - t_step))),
            },
            verdict: claims::gap_settle_time(t_gap.as_ref().ok().copied()),
            why: "Tolerance: within a factor 2. The gap follows the moments at once and then the array's slow drift to the new y0 (the bias also moves the equilibrium position), which stretches the settle time; the paper does not define how it measured its 0.13 s.".into(),
        },
    ]
}
