//! `magbeads field`: B and ∇B of the scenario's magnet and bias at points, on a line, or from CSV.

use crate::cli::{FieldArgs, Format};
use crate::input::{bad, load_scenario, parse_point, points_of, read_csv};
use magbeads_core::field::FieldSample;
use magbeads_core::DVec3;

/// CSV/JSON column names of one sample, in SI units (m, T, T/m).
const COLUMNS: [&str; 15] = [
    "x", "y", "z", "bx", "by", "bz", "dbx_dx", "dbx_dy", "dbx_dz", "dby_dx", "dby_dy", "dby_dz",
    "dbz_dx", "dbz_dy", "dbz_dz",
];

/// The 15 numbers of one output row: position, B, and ∂B_k/∂x_l row by row.
fn row(r: DVec3, f: &FieldSample) -> [f64; 15] {
    let mut v = [0.0; 15];
    v[..3].copy_from_slice(&r.to_array());
    v[3..6].copy_from_slice(&f.b.to_array());
    for k in 0..3 {
        for l in 0..3 {
            v[6 + 3 * k + l] = f.grad.col(l)[k];
        }
    }
    v
}

/// Parses `X0,Y0,Z0:X1,Y1,Z1:N` into N points.
fn line_points(spec: &str) -> anyhow::Result<Vec<DVec3>> {
    let parts: Vec<&str> = spec.split(':').collect();
    if parts.len() != 3 {
        return Err(bad(format!(
            "--line: expected X0,Y0,Z0:X1,Y1,Z1:N, got `{spec}`"
        )));
    }
    let a = DVec3::from_array(parse_point(parts[0], "--line start")?);
    let b = DVec3::from_array(parse_point(parts[1], "--line end")?);
    let n: usize = parts[2]
        .trim()
        .parse()
        .ok()
        .filter(|&n| (1..=1_000_000).contains(&n))
        .ok_or_else(|| {
            bad(format!(
                "--line: N must be an integer from 1 to 1000000, got `{}`",
                parts[2]
            ))
        })?;
    Ok((0..n)
        .map(|i| {
            if n == 1 {
                a
            } else {
                a + (b - a) * (i as f64 / (n - 1) as f64)
            }
        })
        .collect())
}

/// Runs the subcommand.
pub fn run(a: &FieldArgs) -> anyhow::Result<()> {
    let scenario = load_scenario(&a.scenario)?;
    let points = if let Some(p) = &a.point {
        vec![DVec3::from_array(parse_point(p, "--point")?)]
    } else if let Some(l) = &a.line {
        line_points(l)?
    } else if let Some(f) = &a.points {
        points_of(&read_csv(f, &["x", "y", "z"])?)
    } else {
        return Err(bad("give one of --point, --line or --points"));
    };
    let magnet = scenario.magnet();
    let rows: Vec<[f64; 15]> = points
        .iter()
        .map(|&r| {
            magnet
                .field(r)
                .map(|f| row(r, &f))
                .map_err(|e| bad(e.to_string()))
        })
        .collect::<anyhow::Result<_>>()?;
    let mut out = String::new();
    match a.format {
        Format::Csv => {
            out.push_str(&COLUMNS.join(","));
            out.push('\n');
            for r in &rows {
                let cells: Vec<String> = r.iter().map(|v| format!("{v:e}")).collect();
                out.push_str(&cells.join(","));
                out.push('\n');
            }
        }
        Format::Json => {
            let objs: Vec<serde_json::Value> = rows
                .iter()
                .map(|r| {
                    serde_json::Value::Object(
                        COLUMNS
                            .iter()
                            .zip(r)
                            .map(|(c, v)| (c.to_string(), (*v).into()))
                            .collect(),
                    )
                })
                .collect();
            out = serde_json::json!({"units": "m, T, T/m", "samples": objs}).to_string();
            out.push('\n');
        }
        Format::Table => {
            for r in &rows {
                out.push_str(&format!(
                    "{:<18}{:>14.6e} {:>14.6e} {:>14.6e}\n",
                    "point (m)", r[0], r[1], r[2]
                ));
                out.push_str(&format!(
                    "{:<18}{:>14.6e} {:>14.6e} {:>14.6e}\n",
                    "B (T)", r[3], r[4], r[5]
                ));
                for (k, name) in ["dBx/d(x,y,z)", "dBy/d(x,y,z)", "dBz/d(x,y,z)"]
                    .iter()
                    .enumerate()
                {
                    let g = &r[6 + 3 * k..9 + 3 * k];
                    out.push_str(&format!(
                        "{:<18}{:>14.6e} {:>14.6e} {:>14.6e}\n",
                        format!("{name} T/m"),
                        g[0],
                        g[1],
                        g[2]
                    ));
                }
                out.push('\n');
            }
        }
    }
    print!("{out}");
    Ok(())
}
