//! `magbeads stretch`: the optical-tweezers stretch test of the cell model, its table, CSV,
//! JSON, and a plot against the measured data of Mills et al. (2004).

use crate::cell_model::{cell_spec, law_name};
use crate::cli::{Format, StretchArgs};
use crate::input::{bad, load_scenario, parse_range_or_list};
use crate::output::{name_of, number, OutDir};
use crate::plot::{draw_panels, Panel, Series, Style};
use magbeads_core::cell::mills::{mills2004, MeasuredPoint};
use magbeads_core::study::stretch::{
    residual, shear_modulus, stretch, StretchPoint, StretchTest, LINEAR_REGIME_N,
};
use serde_json::json;

/// Most forces of one curve.
const MAX_FORCES: usize = 1000;

/// The cell model of the options (`cell_model::cell_spec`) with the test's tolerance, and the
/// name of its law.
fn model_of(a: &StretchArgs) -> anyhow::Result<(StretchTest, &'static str)> {
    let spec = cell_spec(&a.cell, &load_scenario(&a.scenario)?)?;
    if !(a.tolerance_m_per_s.is_finite() && a.tolerance_m_per_s > 0.0) {
        return Err(bad("--tolerance-m-per-s must be a finite number > 0"));
    }
    let model = StretchTest {
        tolerance_m_per_s: a.tolerance_m_per_s,
        ..StretchTest::of(spec.model())
    };
    Ok((model, law_name(spec.law)))
}

/// A computed stretch curve and what is read from it.
struct StretchResult {
    model: StretchTest,
    law: &'static str,
    points: Vec<StretchPoint>,
    calibration: Option<Calibration>,
    /// Shear modulus of the small-strain fit, N/m.
    mu: Option<f64>,
    /// Rms distance from the data, m, and the measured forces it used.
    residual: (Option<f64>, usize),
}

/// Runs the subcommand.
pub fn run(a: &StretchArgs) -> anyhow::Result<()> {
    let (model, law) = model_of(a)?;
    let forces = forces_of(&a.forces)?;
    let out = a.out.as_deref().map(OutDir::create_new).transpose()?;
    let started = std::time::Instant::now();
    let data = mills2004();
    let (model, points, calibration) = if a.calibrate {
        let (calibration, model, points) = calibrate(&model, &forces, &data, a.quiet)?;
        (model, points, Some(calibration))
    } else {
        let points = stretch(&model, &forces, |p| {
            if !a.quiet {
                eprintln!(
                    "F = {:6.1} pN: axial {:.3} µm, transverse {:.3} µm ({} steps, {:.1} s)",
                    p.force_n * 1e12,
                    p.axial_m * 1e6,
                    p.transverse_m * 1e6,
                    p.steps,
                    started.elapsed().as_secs_f64()
                );
            }
        })?;
        (model, points, None)
    };
    let r = StretchResult {
        mu: shear_modulus(&points, LINEAR_REGIME_N),
        residual: residual(&points, &data),
        model,
        law,
        points,
        calibration,
    };
    let summary = summary_of(&r, started.elapsed().as_secs_f64());
    let csv = csv_of(&r.points);
    if let Some(out) = &out {
        out.write("stretch.csv", csv.as_bytes())?;
        out.write("summary.json", format!("{summary:#}\n").as_bytes())?;
        out.write_png("stretch.png", |p| {
            draw_panels(p, &[plot(&r.points, &data, &model_name(&r))], 900, 600)
        })?;
    }
    match a.format {
        Format::Json => println!("{summary}"),
        Format::Csv => print!("{csv}"),
        Format::Table => print_table(&r),
    }
    Ok(())
}

/// The forces of `--forces`, N: at most [`MAX_FORCES`] in [0, 1e-9] N, in increasing order
/// without repeats (each is relaxed from the last rest state).
fn forces_of(text: &str) -> anyhow::Result<Vec<f64>> {
    let mut forces = parse_range_or_list(text, "--forces")?;
    if forces.len() > MAX_FORCES {
        return Err(bad(format!("--forces: more than {MAX_FORCES} forces")));
    }
    if let Some(f) = forces.iter().find(|f| !(**f >= 0.0 && **f <= 1e-9)) {
        return Err(bad(format!(
            "--forces: each force must lie in [0, 1e-9] N (optical tweezers reach a few hundred pN), got {f:e}"
        )));
    }
    forces.sort_by(f64::total_cmp);
    forces.dedup();
    Ok(forces)
}

/// `summary.json` of the test, with its wall time `wall_s` (s).
fn summary_of(r: &StretchResult, wall_s: f64) -> serde_json::Value {
    let (model, law, points, calibration, mu) = (&r.model, r.law, &r.points, r.calibration, r.mu);
    let (res, used) = r.residual;
    json!({
        "law": law,
        "constants": {
            "ks_N_per_m2": model.cell.ks_n_per_m2,
            "k1_N_per_m": model.cell.k1_n_per_m,
            "area_stiffness_N_per_m": model.cell.area_stiffness_n_per_m,
            "volume_stiffness_N_per_m2": model.cell.volume_stiffness_n_per_m2,
            "bending_stiffness_J": model.cell.bending_stiffness_j,
            "local_area_stiffness_N_per_m": model.cell.local_area_stiffness_n_per_m,
            "spacing_m": model.cell.spacing_m,
            "mesh": name_of(&model.cell.mesh),
            "patch_radius_m": model.patch_radius_m,
            "tolerance_m_per_s": model.tolerance_m_per_s,
        },
        "mu_N_per_m": mu,
        "mu_henon_N_per_m": 2.5e-6,
        "residual_m": res,
        "residual_points": used,
        "calibrated_scale": calibration.map(|c| c.scale),
        "calibrated_k1_factor": calibration.and_then(|c| c.k1_factor),
        "wall_time_s": wall_s,
        "magbeads_version": env!("CARGO_PKG_VERSION"),
        "points": points.iter().map(|p| json!({
            "force_N": p.force_n,
            "axial_m": p.axial_m,
            "transverse_m": p.transverse_m,
            "steps": p.steps,
        })).collect::<Vec<_>>(),
    })
}

/// The model in a few words for the plot's title: its law, first zone constant and bending.
fn model_name(r: &StretchResult) -> String {
    let c = &r.model.cell;
    let bending = if c.bending_stiffness_j > 0.0 {
        format!(", bending {:e} J", c.bending_stiffness_j)
    } else {
        ", no bending".into()
    };
    format!(
        "model ({} law, ks {} N/m² at the rim{bending})",
        r.law,
        number(crate::output::tidy(c.ks_n_per_m2[0]))
    )
}

/// The curve as CSV.
fn csv_of(points: &[StretchPoint]) -> String {
    let mut s = String::from("force_N,axial_m,transverse_m,steps\n");
    for p in points {
        s.push_str(&format!(
            "{:e},{:e},{:e},{}\n",
            p.force_n, p.axial_m, p.transverse_m, p.steps
        ));
    }
    s
}

/// The curve, the shear modulus and the distance from the data as a table.
fn print_table(r: &StretchResult) {
    let (model, law, points, calibration, mu) = (&r.model, r.law, &r.points, r.calibration, r.mu);
    let (res, used) = r.residual;
    println!(
        "law {law}, ks {} N/m², k1 {} N/m",
        model.cell.ks_n_per_m2.map(number).join(", "),
        number(model.cell.k1_n_per_m)
    );
    if let Some(c) = calibration {
        println!(
            "calibrated: the stiffnesses scaled by {:.4} (zone ratios 5:4:3:2 kept){} minimise the rms distance from the data",
            c.scale,
            c.k1_factor
                .map_or(String::new(), |t| format!(", then k1 alone by {t:.4}"))
        );
    }
    println!(
        "{:>10} {:>12} {:>16} {:>8}",
        "force_pN", "axial_um", "transverse_um", "steps"
    );
    for p in points {
        println!(
            "{:>10.1} {:>12.3} {:>16.3} {:>8}",
            p.force_n * 1e12,
            p.axial_m * 1e6,
            p.transverse_m * 1e6,
            p.steps
        );
    }
    match mu {
        Some(mu) => println!(
            "shear modulus from D_T = D0 - F/(2 pi mu), F <= {:.0} pN: {:.3} uN/m (Henon et al. 1999: 2.5 +- 0.4 uN/m)",
            LINEAR_REGIME_N * 1e12,
            mu * 1e6
        ),
        None => println!("shear modulus: no force in (0, {:.0} pN] shrinks the cell", LINEAR_REGIME_N * 1e12),
    }
    match res {
        Some(r) => println!(
            "rms distance from Mills et al. 2004 (both diameters, {used} forces): {:.3} um",
            r * 1e6
        ),
        None => println!(
            "rms distance from Mills et al. 2004: no measured force inside the computed range"
        ),
    }
}

/// Curves of one golden-section search of a calibration (on the logarithm of a factor).
const CALIBRATION_EVALUATIONS: usize = 12;
/// Range of each factor searched by `--calibrate`.
const CALIBRATION_RANGE: (f64, f64) = (0.05, 20.0);

/// The factors a calibration fitted.
#[derive(Clone, Copy, Debug)]
struct Calibration {
    /// Factor on every stiffness (ks of every zone, and k1), from the first search.
    scale: f64,
    /// Factor on k1 alone after it (`linear-quadratic` only).
    k1_factor: Option<f64>,
}

/// The point of [`CALIBRATION_RANGE`] where `cost` is least, by a golden-section search on
/// the logarithm (`CALIBRATION_EVALUATIONS` evaluations; the caller keeps the best one seen).
fn golden_search(mut cost: impl FnMut(f64) -> anyhow::Result<f64>) -> anyhow::Result<()> {
    let golden = 0.5 * (5f64.sqrt() - 1.0);
    let (mut lo, mut hi) = (CALIBRATION_RANGE.0.ln(), CALIBRATION_RANGE.1.ln());
    let (mut x1, mut x2) = (hi - golden * (hi - lo), lo + golden * (hi - lo));
    let (mut f1, mut f2) = (cost(x1.exp())?, cost(x2.exp())?);
    for _ in 2..CALIBRATION_EVALUATIONS {
        if f1 < f2 {
            (hi, x2, f2) = (x2, x1, f1);
            x1 = hi - golden * (hi - lo);
            f1 = cost(x1.exp())?;
        } else {
            (lo, x1, f1) = (x1, x2, f2);
            x2 = lo + golden * (hi - lo);
            f2 = cost(x2.exp())?;
        }
    }
    Ok(())
}

/// The constants whose curve is nearest the data (rms over both diameters): first one factor s
/// on every stiffness (zone ratios 5:4:3:2 kept), then for `linear-quadratic` a factor t on k1
/// alone at that s, each by a golden-section search on its logarithm over
/// [`CALIBRATION_RANGE`], the given constants a candidate too. The distance is not smooth where
/// folds of the mesh give way, so this finds good constants, not always the best. Returns the
/// factors, the fitted model and its curve.
fn calibrate(
    base: &StretchTest,
    forces: &[f64],
    data: &[MeasuredPoint],
    quiet: bool,
) -> anyhow::Result<(Calibration, StretchTest, Vec<StretchPoint>)> {
    let model_at = |s: f64, t: f64| {
        let mut test = base.clone();
        test.cell.ks_n_per_m2 = base.cell.ks_n_per_m2.map(|k| k * s);
        test.cell.k1_n_per_m = base.cell.k1_n_per_m * s * t;
        test
    };
    type Best = Option<(f64, f64, f64, Vec<StretchPoint>)>;
    let mut best: Best = None;
    let cost = |best: &mut Best, s: f64, t: f64| -> anyhow::Result<f64> {
        let points = stretch(&model_at(s, t), forces, |_| {})?;
        let r = residual(&points, data).0.ok_or_else(|| {
            bad("--calibrate: no measured force lies inside --forces (the data span 0-193 pN)")
        })?;
        if !quiet {
            eprintln!(
                "scale {s:.4}, k1 factor {t:.4}: rms distance {:.3} um",
                r * 1e6
            );
        }
        if best.as_ref().is_none_or(|b| r < b.2) {
            *best = Some((s, t, r, points));
        }
        Ok(r)
    };
    cost(&mut best, 1.0, 1.0)?;
    golden_search(|s| cost(&mut best, s, 1.0))?;
    let fit_k1 = base.cell.k1_n_per_m > 0.0;
    if fit_k1 {
        let s = best.as_ref().expect("evaluated").0;
        golden_search(|t| cost(&mut best, s, t))?;
    }
    let (s, t, _, points) = best.expect("evaluated");
    let calibration = Calibration {
        scale: s,
        k1_factor: fit_k1.then_some(t),
    };
    Ok((calibration, model_at(s, t), points))
}

/// The model's diameters against the measured ones and their bands, µm against pN.
fn plot(points: &[StretchPoint], data: &[MeasuredPoint], model_name: &str) -> Panel {
    let model = |f: fn(&StretchPoint) -> f64| {
        points
            .iter()
            .map(|p| (p.force_n * 1e12, f(p) * 1e6))
            .collect()
    };
    let measured = |f: fn(&MeasuredPoint) -> f64| {
        data.iter()
            .map(|d| (d.force_n * 1e12, f(d) * 1e6))
            .collect()
    };
    Panel {
        title: format!("red blood cell stretch: {model_name} against Mills et al. 2004"),
        x_label: "force per patch (pN)".into(),
        y_label: "diameter (µm)".into(),
        series: vec![
            Series {
                label: "model axial".into(),
                points: model(|p| p.axial_m),
                style: Style::Palette,
                error_bars: Vec::new(),
            },
            Series {
                label: "model transverse".into(),
                points: model(|p| p.transverse_m),
                style: Style::Palette,
                error_bars: Vec::new(),
            },
            Series {
                label: "Mills axial".into(),
                points: measured(|d| d.axial_m.0),
                style: Style::Reference,
                error_bars: Vec::new(),
            },
            Series {
                label: "Mills transverse".into(),
                points: measured(|d| d.transverse_m.0),
                style: Style::Reference,
                error_bars: Vec::new(),
            },
            Series {
                label: "Mills axial, band".into(),
                points: measured(|d| d.axial_m.1[1]),
                style: Style::Band,
                error_bars: Vec::new(),
            },
            Series {
                label: String::new(),
                points: measured(|d| d.axial_m.1[0]),
                style: Style::Band,
                error_bars: Vec::new(),
            },
            Series {
                label: "Mills transverse, band".into(),
                points: measured(|d| d.transverse_m.1[0]),
                style: Style::Band,
                error_bars: Vec::new(),
            },
            Series {
                label: String::new(),
                points: measured(|d| d.transverse_m.1[1]),
                style: Style::Band,
                error_bars: Vec::new(),
            },
        ],
    }
}
