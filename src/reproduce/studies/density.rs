//! The bead density study: views, the thickness histogram, thick and non-spanning chains.

use super::*;

/// The chains of the runs at one density, over all seeds.
struct DensityChains {
    /// Thickness of every chain (beads across).
    thickness: Vec<f64>,
    /// Chains that do not span the channel height.
    not_spanning: usize,
    /// Beads of the first run.
    beads: u64,
}

impl DensityChains {
    /// Reads the chain tables of `runs`.
    fn read(runs: &[&SweepRow]) -> DensityChains {
        let mut thickness = Vec::new();
        let mut not_spanning = 0usize;
        for run in runs {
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
        let beads = runs
            .first()
            .and_then(|r| r.last["beads"].as_u64())
            .unwrap_or(0);
        DensityChains {
            thickness,
            not_spanning,
            beads,
        }
    }

    /// Chain count as a divisor (at least 1).
    fn n(&self) -> f64 {
        self.thickness.len().max(1) as f64
    }

    /// Fraction of the chains more than 2 beads thick (thickness > 2.5).
    fn thick_fraction(&self) -> f64 {
        self.thickness.iter().filter(|t| **t > 2.5).count() as f64 / self.n()
    }

    /// The table row of density `rho`.
    fn row(&self, rho: f64) -> Vec<String> {
        vec![
            format!("{rho}"),
            format!("{}", self.beads),
            format!("{}", self.thickness.len()),
            mean_sd(&self.thickness).map_or("—".into(), |m| format!("{:.2}", m.0)),
            format!("{:.0} %", 100.0 * self.thick_fraction()),
            format!("{:.0} %", 100.0 * self.not_spanning as f64 / self.n()),
        ]
    }

    /// Thickness histogram of density `rho`: fraction of chains per 0.5-wide bin.
    fn histogram(&self, rho: f64) -> Series {
        let bins: Vec<(f64, f64)> = (0..16)
            .map(|b| {
                let lo = 0.5 + 0.5 * b as f64;
                let count = self
                    .thickness
                    .iter()
                    .filter(|t| **t >= lo && **t < lo + 0.5)
                    .count();
                (lo + 0.25, count as f64 / self.n())
            })
            .collect();
        Series {
            label: format!("density {rho}"),
            points: bins,
            style: Style::Palette,
            error_bars: Vec::new(),
        }
    }
}

/// The top and side views of the first seed's run at density `rho`.
fn views(r: &Runner, runs: &[&SweepRow], rho: f64) -> Vec<Figure> {
    let Some(run) = runs.iter().find(|r| r.repeat == 0) else {
        return Vec::new();
    };
    ["top_view.png", "side_view.png"]
        .iter()
        .map(|view| {
            let rel = run
                .folder
                .strip_prefix(&r.root)
                .unwrap_or(&run.folder)
                .join(view);
            figure(
                &rel.display().to_string(),
                &format!(
                    "Density {rho}, final configuration, {} (µm), colour = chain.",
                    view.trim_end_matches(".png").replace('_', " ")
                ),
            )
        })
        .collect()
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
        let chains = DensityChains::read(&runs);
        thick_fraction.push(chains.thick_fraction());
        table.rows.push(chains.row(*rho));
        histogram.push(chains.histogram(*rho));
        figures.extend(views(r, &runs, *rho));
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
        claims: vec![thickness_claim(&densities, &thick_fraction)],
        wall_s: 0.0,
    })
}

/// At most 2 beads thick up to density 0.07, clumpy above; `thick_fraction` per density.
fn thickness_claim(densities: &[f64], thick_fraction: &[f64]) -> Claim {
    let idx = |x: f64| densities.iter().position(|d| (d - x).abs() < 1e-12);
    match (idx(0.03), idx(0.07), idx(0.11)) {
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
    }
}
