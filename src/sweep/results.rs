//! What a sweep writes from its rows: `sweep.csv`, `sweep.json` and the summary plots (mean
//! gap, array position and settle time against each axis; the capture of arriving cells, by
//! `capture`), and the merge of shard folders into one.

use super::capture;
use super::table::{row_of, AxisPlan, Plan, Row, PLAN, SETTLE_FRACTION};
use crate::input::bad;
use crate::output::OutDir;
use crate::plot::{draw_panels, Panel, Series, Style};
use crate::sweep::spec::value_text;
use magbeads_core::analysis::Observables;
use serde_json::json;
use std::path::{Path, PathBuf};

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:e}")).unwrap_or_default()
}

/// `sweep.csv`: run, axis values, seed, status, the final observables and the extras.
pub fn csv(plan: &Plan, rows: &[Row]) -> String {
    let mut out = String::from("run");
    for a in &plan.axes {
        out.push(',');
        out.push_str(&a.key);
    }
    out.push_str(",seed,status,");
    out.push_str(Observables::HEADER);
    out.push_str(",gap_before_step_m,settle_time_s,settle_resolution_s,settle_note,array_held,array_speed_m_per_s");
    let types = capture::types(rows);
    out.push_str(&capture::csv_header(&types));
    out.push('\n');
    let empty_obs = ",".repeat(Observables::HEADER.matches(',').count());
    for r in rows {
        out.push_str(&r.point.run);
        for (a, &c) in plan.axes.iter().zip(&r.point.coords) {
            out.push(',');
            out.push_str(&value_text(&a.values[c]));
        }
        let obs = if r.last_csv.is_empty() {
            &empty_obs
        } else {
            &r.last_csv
        };
        let e = &r.end;
        out.push_str(&format!(
            ",{},{},{obs},{},{},{},{},{},{}{}\n",
            r.point.seed,
            r.status,
            opt(r.gap_before_step_m),
            opt(e.settle_time_s),
            opt(e.settle_resolution_s),
            e.settle_note.as_deref().unwrap_or(""),
            e.array_held.map_or(String::new(), |h| h.to_string()),
            opt(e.array_speed_m_per_s),
            capture::csv_cells(r, &types)
        ));
    }
    out
}

/// Writes `sweep.csv`, `sweep.json` and the summary plots of `rows` into `out`.
pub fn write_results(out: &OutDir, plan: &Plan, rows: &[Row]) -> anyhow::Result<Vec<String>> {
    out.write("sweep.csv", csv(plan, rows).as_bytes())?;
    let doc = json!({
        "sweep_hash": plan.sweep_hash,
        "magbeads_version": plan.magbeads_version,
        "sweep_file": plan.sweep_file,
        "axes": plan.axes,
        "seeds": plan.seeds,
        "shard": plan.shard,
        "total_points": plan.total_points,
        "settle_fraction": SETTLE_FRACTION,
        "rows": rows,
    });
    out.write("sweep.json", serde_json::to_string_pretty(&doc)?.as_bytes())?;
    let mut pictures = Vec::new();
    for (k, axis) in plan.axes.iter().enumerate() {
        let Some((label, xs)) = numeric_axis(axis) else {
            continue;
        };
        let name = format!("sweep_axis{k}.png");
        let panels = [
            axis_panel(plan, rows, k, &xs, &label, "mean gap (µm)", |r| {
                r.last.as_ref().and_then(|o| o.mean_gap_m).map(|g| g * 1e6)
            }),
            axis_panel(plan, rows, k, &xs, &label, "chain array y (mm)", |r| {
                r.last
                    .as_ref()
                    .and_then(|o| o.mean_chain_y_m)
                    .map(|y| y * 1e3)
            }),
            axis_panel(plan, rows, k, &xs, &label, "settle time (s)", |r| {
                r.end.settle_time_s
            }),
        ];
        out.write_png(&name, |p| draw_panels(p, &panels, 1500, 450))?;
        pictures.push(name);
        if let Some(panels) = capture::panels(plan, rows, k, &xs, &label) {
            let name = format!("sweep_capture_axis{k}.png");
            out.write_png(&name, |p| draw_panels(p, &panels, 1400, 520))?;
            pictures.push(name);
        }
    }
    Ok(pictures)
}

/// The axis as numbers: its values, or the first component that varies of array values.
fn numeric_axis(axis: &AxisPlan) -> Option<(String, Vec<f64>)> {
    let num = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    if let Some(xs) = axis.values.iter().map(num).collect::<Option<Vec<f64>>>() {
        return Some((axis_label(&axis.key), xs));
    }
    let arrays: Vec<Vec<f64>> = axis
        .values
        .iter()
        .map(|v| v.as_array()?.iter().map(num).collect::<Option<Vec<f64>>>())
        .collect::<Option<Vec<_>>>()?;
    let n = arrays.first()?.len();
    let c = (0..n)
        .find(|&c| arrays.iter().any(|a| a.get(c) != arrays[0].get(c)))
        .unwrap_or(0);
    let xs = arrays
        .iter()
        .map(|a| a.get(c).copied())
        .collect::<Option<Vec<f64>>>()?;
    Some((axis_label(&format!("{}.{c}", axis.key)), xs))
}

/// A sweep key as an axis label with its unit: `run.phases[1].bias_T.2` →
/// `run.phases[1].bias, z (T)`, `beads.radius_m` → `beads.radius (m)`, `beads.susceptibility` →
/// `beads.susceptibility (no unit)`.
pub fn axis_label(key: &str) -> String {
    let (name, unit) = name_and_unit(key);
    format!("{name} ({unit})")
}

/// A sweep key and one of its values as a legend label: `run.phases[1].bias_T.2`, 0.5 →
/// `run.phases[1].bias, z = 0.5 T`.
fn value_label(key: &str, value: &str) -> String {
    match name_and_unit(key) {
        (name, "no unit") => format!("{name} = {value}"),
        (name, unit) => format!("{name} = {value} {unit}"),
    }
}

/// A sweep key's name with its component (`, z`) and the unit its suffix names (`no unit`
/// without one).
fn name_and_unit(key: &str) -> (String, &'static str) {
    const UNITS: [(&str, &str); 11] = [
        ("_m_per_s", "m/s"),
        ("_kg_per_m3", "kg/m³"),
        ("_N_per_m2", "N/m²"),
        ("_N_per_m", "N/m"),
        ("_N_s_per_m", "N·s/m"),
        ("_Pa_s", "Pa·s"),
        ("_T", "T"),
        ("_m", "m"),
        ("_s", "s"),
        ("_J", "J"),
        ("_N", "N"),
    ];
    let (path, component) = match key.rsplit_once('.') {
        Some((p, c)) if c.parse::<usize>().is_ok() => (p, c.parse::<usize>().ok()),
        _ => (key, None),
    };
    let (name, unit) = UNITS
        .iter()
        .find_map(|(suffix, unit)| path.strip_suffix(suffix).map(|n| (n, *unit)))
        .unwrap_or((path, "no unit"));
    let component = component.map_or(String::new(), |c| match c {
        0 => ", x".into(),
        1 => ", y".into(),
        2 => ", z".into(),
        k => format!(", component {k}"),
    });
    (format!("{name}{component}"), unit)
}

/// Mean and standard deviation over seeds of `y` against axis `k`, one series per combination
/// of the other axes.
fn axis_panel(
    plan: &Plan,
    rows: &[Row],
    k: usize,
    xs: &[f64],
    x_label: &str,
    y_label: &str,
    y: impl Fn(&Row) -> Option<f64>,
) -> Panel {
    let others = |r: &Row| {
        r.point
            .coords
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != k)
            .map(|(_, c)| *c)
            .collect::<Vec<_>>()
    };
    let mut combos: Vec<Vec<usize>> = rows.iter().map(others).collect();
    combos.sort();
    combos.dedup();
    let series = combos
        .iter()
        .map(|combo| {
            let mut points = Vec::new();
            let mut bars = Vec::new();
            for (c, &x) in xs.iter().enumerate() {
                let ys: Vec<f64> = rows
                    .iter()
                    .filter(|r| r.point.coords[k] == c && others(r) == *combo)
                    .filter_map(&y)
                    .collect();
                if ys.is_empty() {
                    continue;
                }
                let n = ys.len() as f64;
                let mean = ys.iter().sum::<f64>() / n;
                let var = ys.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
                points.push((x, mean));
                bars.push(var.sqrt());
            }
            let label = plan
                .axes
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != k)
                .zip(combo)
                .map(|((_, a), &c)| value_label(&a.key, &value_text(&a.values[c])))
                .collect::<Vec<_>>()
                .join(", ");
            Series {
                label: if label.is_empty() {
                    format!("mean ± sd over {} seeds", plan.seeds)
                } else {
                    label
                },
                points,
                style: Style::Palette,
                error_bars: bars,
            }
        })
        .collect();
    Panel {
        title: format!("{y_label} against {x_label}"),
        x_label: x_label.into(),
        y_label: y_label.into(),
        series,
    }
}

/// `magbeads sweep --merge DIR… --out DIR`: the shards of one sweep in one table.
pub fn merge(dirs: &[PathBuf], out_path: &Path) -> anyhow::Result<()> {
    let plans: Vec<Plan> = dirs
        .iter()
        .map(|d| Plan::read(d))
        .collect::<Result<_, _>>()?;
    let first = &plans[0];
    for (d, p) in dirs.iter().zip(&plans).skip(1) {
        if p.sweep_hash != first.sweep_hash {
            return Err(bad(format!(
                "--merge: {} holds a different sweep than {} (sweep hash {} against {}): merge only shards of one sweep file",
                d.display(),
                dirs[0].display(),
                &p.sweep_hash[..12],
                &first.sweep_hash[..12]
            )));
        }
    }
    if crate::output::is_nonempty_dir(out_path) {
        return Err(bad(format!(
            "--out {}: not empty; merge into a new folder",
            out_path.display()
        )));
    }
    let mut rows: Vec<Row> = Vec::new();
    for (d, p) in dirs.iter().zip(&plans) {
        for point in &p.points {
            if rows.iter().any(|r| r.point.index == point.index) {
                continue;
            }
            rows.push(row_of(point, &d.join("runs").join(&point.run)));
        }
    }
    rows.sort_by_key(|r| r.point.index);
    let missing = first.total_points - rows.len();
    let mut plan = first.clone();
    plan.shard = None;
    plan.points = rows.iter().map(|r| r.point.clone()).collect();
    let out = OutDir::create(out_path)?;
    out.write(PLAN, serde_json::to_string_pretty(&plan)?.as_bytes())?;
    write_results(&out, &plan, &rows)?;
    eprintln!(
        "merged {} shard folders: {} of {} points{}; results in {}",
        dirs.len(),
        rows.len(),
        first.total_points,
        if missing > 0 {
            format!(" ({missing} not in any shard given)")
        } else {
            String::new()
        },
        out_path.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_keys_read_as_labels_with_their_units() {
        assert_eq!(
            axis_label("run.phases[1].bias_T.2"),
            "run.phases[1].bias, z (T)"
        );
        assert_eq!(axis_label("beads.radius_m"), "beads.radius (m)");
        assert_eq!(
            value_label("run.phases[1].bias_T.2", "0.5"),
            "run.phases[1].bias, z = 0.5 T"
        );
        assert_eq!(
            value_label("beads.susceptibility", "0.4"),
            "beads.susceptibility = 0.4"
        );
        assert_eq!(
            axis_label("beads.susceptibility"),
            "beads.susceptibility (no unit)"
        );
        assert_eq!(
            axis_label("fluid.mean_velocity_m_per_s"),
            "fluid.mean_velocity (m/s)"
        );
    }
}
