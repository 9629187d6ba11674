//! `magbeads equilibrium`: the single-bead equilibrium study, its table, CSV, JSON and plots.

use crate::cli::{EquilibriumArgs, Format};
use crate::input::{bad, load_scenario, parse_list, parse_range_or_list};
use crate::output::{csv_opt, OutDir};
use crate::plot::{draw_panels, Panel, Series, Style};
use magbeads_core::scenario::{Scenario, MAX_FLUX_T, MAX_SUSCEPTIBILITY};
use magbeads_core::study::equilibrium::{
    holding_bias, solve, EquilibriumResult, MAX_HOLDING_BIAS_T,
};
use rayon::prelude::*;
use serde_json::json;
use std::path::Path;

/// Runs the subcommand: the grid of the options, the equilibria, the output.
pub fn run(a: &EquilibriumArgs) -> anyhow::Result<()> {
    let s = load_scenario(&a.scenario)?;
    if let Some(dir) = &a.out {
        OutDir::refuse_nonempty(dir)?;
    }
    let (chis, biases) = grid_of(a, &s)?;
    let cases: Vec<(f64, f64)> = chis
        .iter()
        .flat_map(|&c| biases.iter().map(move |&b| (c, b)))
        .collect();
    let results: Vec<EquilibriumResult> = cases
        .par_iter()
        .map(|&(c, b)| solve(&s, c, b))
        .collect::<Result<_, _>>()
        .map_err(|e| bad(e.to_string()))?;
    let holding: Vec<Option<f64>> = chis
        .par_iter()
        .map(|&c| holding_bias(&s, c, MAX_HOLDING_BIAS_T))
        .collect::<Result<_, _>>()
        .map_err(|e| bad(e.to_string()))?;
    let stdout = match a.format {
        Format::Json => format!(
            "{}\n",
            json!({ "results": results.iter().map(result_json).collect::<Vec<_>>() })
        ),
        Format::Csv => results_csv(&results),
        Format::Table => table(&s, &results, &chis, &holding),
    };
    if let Some(dir) = &a.out {
        write_files(dir, &s, &results, &chis, &holding)?;
    }
    print!("{stdout}");
    Ok(())
}

/// The susceptibilities and biases (T) of the options (the scenario's where not given),
/// checked against their ranges and the resource limits.
fn grid_of(a: &EquilibriumArgs, s: &Scenario) -> anyhow::Result<(Vec<f64>, Vec<f64>)> {
    let chis = match &a.chi {
        Some(c) => parse_list(c, "--chi")?,
        None => s.equilibrium.susceptibilities.clone(),
    };
    if let Some(c) = chis
        .iter()
        .find(|c| !(0.0..=MAX_SUSCEPTIBILITY).contains(*c))
    {
        return Err(bad(format!(
            "--chi: susceptibility must lie in [0, {MAX_SUSCEPTIBILITY:e}], got {c}"
        )));
    }
    let biases = match &a.bias {
        Some(b) => parse_range_or_list(b, "--bias")?,
        None => s.equilibrium.bias_t.clone(),
    };
    if let Some(b) = biases.iter().find(|b| b.abs() > MAX_FLUX_T) {
        return Err(bad(format!(
            "--bias: must lie within ±{MAX_FLUX_T} T, got {b}"
        )));
    }
    if chis.is_empty() || biases.is_empty() {
        return Err(bad("need at least one susceptibility and one bias value"));
    }
    s.check_equilibrium_limits(chis.len() * biases.len())
        .map_err(|(key, msg)| {
            let key = match (key.as_str(), &a.bias) {
                ("equilibrium.bias_T", Some(_)) => "--bias",
                _ => key.as_str(),
            };
            bad(format!("{key}: {msg}"))
        })?;
    Ok((chis, biases))
}

/// `results.csv`, `curves.csv`, `summary.json` and the two plots into `dir`.
fn write_files(
    dir: &Path,
    s: &Scenario,
    results: &[EquilibriumResult],
    chis: &[f64],
    holding: &[Option<f64>],
) -> anyhow::Result<()> {
    let out = OutDir::create(dir)?;
    out.write("results.csv", results_csv(results).as_bytes())?;
    out.write("curves.csv", curves_csv(results).as_bytes())?;
    out.write(
        "summary.json",
        serde_json::to_string_pretty(&summary(s, results, chis, holding))?.as_bytes(),
    )?;
    out.write_png("force_vs_position.png", |p| {
        draw_panels(
            p,
            &force_panels(results, chis),
            600 * chis.len() as u32,
            500,
        )
    })?;
    out.write_png("y0_vs_bias.png", |p| {
        draw_panels(p, &[y0_panel(results, chis)], 800, 550)
    })?;
    Ok(())
}

fn result_json(r: &EquilibriumResult) -> serde_json::Value {
    json!({
        "chi": r.chi,
        "bias_T": r.bias_t,
        "y0_m": r.y0_m,
        "washed_out": r.y0_m.is_none(),
        "drift_time_s": r.drift_time_s,
    })
}

fn results_csv(results: &[EquilibriumResult]) -> String {
    let mut out = String::from("chi,bias_T,y0_m,washed_out,drift_time_s\n");
    for r in results {
        out.push_str(&format!(
            "{},{},{},{},{}\n",
            r.chi,
            r.bias_t,
            csv_opt(r.y0_m),
            r.y0_m.is_none(),
            csv_opt(r.drift_time_s)
        ));
    }
    out
}

fn curves_csv(results: &[EquilibriumResult]) -> String {
    let mut out = String::from("chi,bias_T,y_m,gradient_force_N,drag_N,net_force_N\n");
    for r in results {
        let c = &r.curve;
        for i in 0..c.y_m.len() {
            let (g, d) = (c.gradient_force_n[i], c.drag_n[i]);
            out.push_str(&format!(
                "{},{},{:e},{:e},{:e},{:e}\n",
                r.chi,
                r.bias_t,
                c.y_m[i],
                g,
                d,
                g + d
            ));
        }
    }
    out
}

fn flow_numbers(s: &Scenario) -> serde_json::Value {
    let f = s.flow();
    let r = s.beads.radius_m.mean_m();
    json!({
        "drag_at_rest_N": f.friction(r) * f.max_speed(),
        "max_fluid_speed_m_per_s": f.max_speed(),
        "particle_reynolds": f.particle_reynolds(r),
        "channel_reynolds": f.channel_reynolds(),
        "stokes_number": f.stokes_number(r, s.beads.density_kg_per_m3),
        "relaxation_time_s": f.relaxation_time(r, s.beads.density_kg_per_m3),
    })
}

fn summary(
    s: &Scenario,
    results: &[EquilibriumResult],
    chis: &[f64],
    holding: &[Option<f64>],
) -> serde_json::Value {
    json!({
        "magbeads_version": env!("CARGO_PKG_VERSION"),
        "study": "equilibrium",
        "seed": s.seed,
        "flow": flow_numbers(s),
        "results": results.iter().map(result_json).collect::<Vec<_>>(),
        "holding_bias": chis.iter().zip(holding).map(|(c, h)| json!({"chi": c, "min_bias_T": h})).collect::<Vec<_>>(),
        "scenario_toml": s.to_toml(),
    })
}

fn table(
    s: &Scenario,
    results: &[EquilibriumResult],
    chis: &[f64],
    holding: &[Option<f64>],
) -> String {
    let f = flow_numbers(s);
    let mut out = String::new();
    out.push_str(&format!(
        "single-bead equilibrium on the channel axis; drag on a bead at rest {:.4e} N; particle Re {:.2e}, channel Re {:.2e}, Stokes number {:.2e}\n\n",
        f["drag_at_rest_N"].as_f64().unwrap_or(0.0),
        f["particle_reynolds"].as_f64().unwrap_or(0.0),
        f["channel_reynolds"].as_f64().unwrap_or(0.0),
        f["stokes_number"].as_f64().unwrap_or(0.0),
    ));
    out.push_str(&format!(
        "{:>6} {:>8} {:>14} {:>11} {:>14}\n",
        "chi", "bias_T", "y0_m", "washed_out", "drift_time_s"
    ));
    for r in results {
        let opt = |v: Option<f64>| v.map(|x| format!("{x:.6e}")).unwrap_or_else(|| "-".into());
        out.push_str(&format!(
            "{:>6} {:>8} {:>14} {:>11} {:>14}\n",
            r.chi,
            r.bias_t,
            opt(r.y0_m),
            r.y0_m.is_none(),
            opt(r.drift_time_s)
        ));
    }
    out.push_str("\nsmallest bias along +z that holds a bead:\n");
    for (c, h) in chis.iter().zip(holding) {
        match h {
            Some(b) => out.push_str(&format!("  chi {c}: {b:.4} T\n")),
            None => out.push_str(&format!("  chi {c}: none up to {MAX_HOLDING_BIAS_T} T\n")),
        }
    }
    out
}

fn force_panels(results: &[EquilibriumResult], chis: &[f64]) -> Vec<Panel> {
    chis.iter()
        .map(|&chi| {
            let mine: Vec<&EquilibriumResult> = results.iter().filter(|r| r.chi == chi).collect();
            let mut series: Vec<Series> = mine
                .iter()
                .map(|r| Series {
                    label: format!("-F_g, bias {} T", r.bias_t),
                    points: r
                        .curve
                        .y_m
                        .iter()
                        .zip(&r.curve.gradient_force_n)
                        .map(|(y, g)| (y * 1e3, -g * 1e12))
                        .collect(),
                    style: Style::Palette,
                    error_bars: Vec::new(),
                })
                .collect();
            if let Some(r) = mine.first() {
                series.push(Series {
                    label: "drag F_d".into(),
                    points: r
                        .curve
                        .y_m
                        .iter()
                        .zip(&r.curve.drag_n)
                        .map(|(y, d)| (y * 1e3, d * 1e12))
                        .collect(),
                    style: Style::Reference,
                    error_bars: Vec::new(),
                });
            }
            Panel {
                title: format!("chi = {chi}"),
                x_label: "position y (mm)".into(),
                y_label: "force (pN)".into(),
                series,
            }
        })
        .collect()
}

fn y0_panel(results: &[EquilibriumResult], chis: &[f64]) -> Panel {
    Panel {
        title: "equilibrium position vs bias".into(),
        x_label: "bias field (T)".into(),
        y_label: "y0 (mm)".into(),
        series: chis
            .iter()
            .map(|&chi| Series {
                label: format!("chi = {chi}"),
                points: results
                    .iter()
                    .filter(|r| r.chi == chi)
                    .filter_map(|r| r.y0_m.map(|y| (r.bias_t, y * 1e3)))
                    .collect(),
                style: Style::Palette,
                error_bars: Vec::new(),
            })
            .collect(),
    }
}
