//! `magbeads held-chain`: the drag on each bead of a chain held at rest in the flow, by one or
//! more drag models (`fluid.hydrodynamics`), side by side.

use crate::cli::{Format, HeldChainArgs};
use crate::input::{bad, load_scenario_from};
use magbeads_core::scenario::Scenario;
use magbeads_core::study::held_chain::{equilibrium_y, held_chain, HeldChain};
use magbeads_core::DVec3;

/// The point of `--at`, m.
fn at(a: &HeldChainArgs) -> anyhow::Result<(f64, f64)> {
    let at: Vec<f64> = crate::input::parse_list(&a.at, "--at")?;
    let [x, y] = at[..] else {
        return Err(bad(format!("--at: expected X,Y in metres, got `{}`", a.at)));
    };
    if !(1..=1000).contains(&a.beads) {
        return Err(bad(format!(
            "--beads: must be from 1 to 1000, got {}",
            a.beads
        )));
    }
    Ok((x, y))
}

/// The scenario of each model named by `a.models` (the scenario's own when none is), checked
/// for a column of `a.beads` at x.
fn scenarios(a: &HeldChainArgs, x: f64) -> anyhow::Result<Vec<Scenario>> {
    let path = a.scenario.scenario.as_deref();
    let models: Vec<Option<&str>> = match &a.models {
        None => vec![None],
        Some(list) => list.split(',').map(|m| Some(m.trim())).collect(),
    };
    models
        .into_iter()
        .map(|m| {
            let mut sets = a.scenario.set.clone();
            sets.extend(m.map(|m| format!("fluid.hydrodynamics=\"{m}\"")));
            let s = load_scenario_from(path, &sets)?;
            let height = s.channel.height_m;
            if x.abs() >= 0.5 * s.channel.width_m {
                return Err(bad(format!("--at: x = {x:e} m is outside the channel")));
            }
            if a.beads as f64 * 2.0 * s.beads.radius_m.mean_m() > height * (1.0 + 1e-9) {
                return Err(bad(format!(
                    "--beads: {} beads do not fit in the channel's height {height:e} m",
                    a.beads
                )));
            }
            Ok(s)
        })
        .collect()
}

/// The held chains of each model.
fn chains(a: &HeldChainArgs) -> anyhow::Result<Vec<HeldChain>> {
    let (x, y) = at(a)?;
    Ok(scenarios(a, x)?
        .iter()
        .map(|s| held_chain(s, a.beads, x, y))
        .collect())
}

/// One equilibrium: the model, the bias (T) and y0 (m; `None`: washed out).
type Equilibrium = (&'static str, f64, Option<f64>);

/// The chain's y0 for each model and bias.
fn equilibria(a: &HeldChainArgs) -> anyhow::Result<Vec<Equilibrium>> {
    let (x, _) = at(a)?;
    let mut out = Vec::new();
    for s in scenarios(a, x)? {
        let first = s
            .run
            .phases
            .first()
            .map_or(s.magnet.bias_t[2], |p| p.bias_t[2]);
        let biases = match &a.bias {
            Some(list) => crate::input::parse_list(list, "--bias")?,
            None => vec![first],
        };
        for b in biases {
            let y0 = equilibrium_y(&s, a.beads, x, DVec3::new(0.0, 0.0, b))
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            out.push((s.drag_model().name(), b, y0));
        }
    }
    Ok(out)
}

/// Prints the equilibria in `format`.
fn print_equilibria(rows: &[Equilibrium], format: Format) {
    match format {
        Format::Csv => {
            println!("model,bias_T,y0_m");
            for (m, b, y) in rows {
                println!("{m},{b},{}", y.map_or(String::new(), |v| format!("{v:e}")));
            }
        }
        Format::Json => {
            let list: Vec<serde_json::Value> = rows
                .iter()
                .map(|(m, b, y)| serde_json::json!({"model": m, "bias_T": b, "y0_m": y}))
                .collect();
            println!("{}", serde_json::json!({ "equilibria": list }));
        }
        Format::Table => {
            println!("{:>16} {:>8} {:>14}", "model", "bias (T)", "y0 (mm)");
            for (m, b, y) in rows {
                let shown = y.map_or("washed out".to_string(), |v| format!("{:.4}", v * 1e3));
                println!("{m:>16} {b:>8} {shown:>14}");
            }
        }
    }
}

/// Runs the subcommand.
pub fn run(a: &HeldChainArgs) -> anyhow::Result<()> {
    if a.equilibrium {
        print_equilibria(&equilibria(a)?, a.format);
        return Ok(());
    }
    let chains = chains(a)?;
    let mut out = String::new();
    match a.format {
        Format::Csv => {
            out.push_str("model,bead,z_m,drag_x_N,drag_y_N,drag_z_N\n");
            for c in &chains {
                for (k, (p, d)) in c.centres.iter().zip(&c.drag).enumerate() {
                    out.push_str(&format!(
                        "{},{k},{:e},{:e},{:e},{:e}\n",
                        c.model, p.z, d.x, d.y, d.z
                    ));
                }
            }
        }
        Format::Json => {
            let models: Vec<serde_json::Value> = chains
                .iter()
                .map(|c| {
                    serde_json::json!({
                        "model": c.model,
                        "total_drag_N": c.total().to_array(),
                        "beads": c.centres.iter().zip(&c.drag).map(|(p, d)| serde_json::json!({
                            "z_m": p.z, "drag_N": d.to_array()})).collect::<Vec<_>>(),
                    })
                })
                .collect();
            out = serde_json::json!({"beads": a.beads, "models": models}).to_string();
            out.push('\n');
        }
        Format::Table => table(&chains, &mut out),
    }
    print!("{out}");
    Ok(())
}

/// The drag along the flow per bead, one column per model, and the totals.
fn table(chains: &[HeldChain], out: &mut String) {
    out.push_str(&format!("{:>6} {:>10}", "bead", "z (µm)"));
    for c in chains {
        out.push_str(&format!(" {:>16}", format!("{} (pN)", c.model)));
    }
    out.push('\n');
    for (k, p) in chains[0].centres.iter().enumerate() {
        out.push_str(&format!("{k:>6} {:>10.3}", p.z * 1e6));
        for c in chains {
            out.push_str(&format!(" {:>16.4}", c.drag[k].y * 1e12));
        }
        out.push('\n');
    }
    out.push_str(&format!("{:>17}", "total"));
    for c in chains {
        out.push_str(&format!(" {:>16.4}", c.total().y * 1e12));
    }
    out.push_str("\n(drag along the flow on each bead held at rest)\n");
}
