//! Hydrodynamics beside the paper's model: the drag on a held chain and its equilibrium y0 by
//! drag model (`magbeads held-chain`), with the independent Stokes solution of
//! docs/HYDRODYNAMICS.md for the same chain.

use super::*;

/// The four drag cases: the paper's (plug flow, free-draining), the duct flow free-draining,
/// with the brinkman posts and with the rpy-slit mobility; each as `held-chain` options.
const CASES: [(&str, &[&str]); 4] = [
    ("plug, free-draining (the paper)", &[]),
    (
        "duct, free-draining",
        &["--set", "fluid.profile=poiseuille"],
    ),
    (
        "duct, brinkman",
        &[
            "--set",
            "fluid.profile=poiseuille",
            "--set",
            "fluid.hydrodynamics=brinkman",
        ],
    ),
    (
        "duct, rpy-slit",
        &[
            "--set",
            "fluid.profile=poiseuille",
            "--set",
            "fluid.hydrodynamics=rpy-slit",
        ],
    ),
];

/// Runs `magbeads held-chain OPTIONS EXTRA --format json` and parses its output.
fn held_chain(r: &Runner, options: &[&str], extra: &[&str]) -> anyhow::Result<Value> {
    let mut args: Vec<String> = vec!["held-chain".into()];
    args.extend(options.iter().chain(extra).map(|a| a.to_string()));
    args.extend(["--format".into(), "json".into()]);
    Ok(serde_json::from_str(&r.magbeads(&args, false)?)?)
}

/// The drag per bead (pN) and the chain's y0 (mm) at each bias, by case.
pub fn hydrodynamics(r: &Runner) -> anyhow::Result<Section> {
    let mut drags = Table {
        caption: "Drag along the flow on each bead of a held chain of 10 beads spanning the channel at its centre (pN)".into(),
        header: vec!["bead z (µm)".into()],
        rows: (0..10).map(|k| vec![format!("{:+.0}", -9.0 + 2.0 * k as f64)]).collect(),
    };
    let mut totals = vec!["total".to_string()];
    let mut y0 = Table {
        caption: "Equilibrium y0 of that chain at the channel's centre (mm): the magnet's pull on it, by mutual induction, against its drag (χ = 0.4)".into(),
        header: vec!["bias (T)".into()],
        rows: ["0", "0.5", "1"].iter().map(|b| vec![b.to_string()]).collect(),
    };
    for (name, options) in CASES {
        let chain = held_chain(r, options, &[])?;
        let beads = chain["models"][0]["beads"]
            .as_array()
            .cloned()
            .unwrap_or_default();
        drags.header.push(name.into());
        for (row, bead) in drags.rows.iter_mut().zip(&beads) {
            row.push(format!(
                "{:.1}",
                bead["drag_N"][1].as_f64().unwrap_or(f64::NAN) * 1e12
            ));
        }
        totals.push(format!(
            "{:.1}",
            chain["models"][0]["total_drag_N"][1]
                .as_f64()
                .unwrap_or(f64::NAN)
                * 1e12
        ));
        let eq = held_chain(r, options, &["--equilibrium", "--bias", "0,0.5,1"])?;
        y0.header.push(name.into());
        for (row, e) in y0
            .rows
            .iter_mut()
            .zip(eq["equilibria"].as_array().into_iter().flatten())
        {
            row.push(
                e["y0_m"]
                    .as_f64()
                    .map_or("washed out".into(), |y| format!("{:.3}", y * 1e3)),
            );
        }
    }
    drags.rows.push(totals);
    Ok(Section {
        title: "Hydrodynamics (beyond the paper)".into(),
        text: "`magbeads held-chain`: ten touching beads from floor to ceiling at the channel's centre, held at rest, the drag on each by the paper's model (each bead 6πηa in the plug flow), by the same free-draining beads in the duct's Poiseuille flow, by the `brinkman` model (the chain a post in the slit's depth-averaged flow), and by the `rpy-slit` model (the beads coupled by their mobility between the plates, the plates' Rotne–Prager–Blake mobilities weighted by height); `--equilibrium`: where the magnet's pull balances that drag. The same chain in the same flow between unbounded plates, resolved by an independent Stokes solver (method of fundamental solutions, `cargo run --release --example slit_reference -- 80`, not re-run here), feels 840.5 pN in total (40.1 pN at each plate, 112.2 pN in the middle): the free-draining beads in the duct flow feel 1.56× that, the brinkman post 1.08×, the rpy-slit beads 0.88× (32.1 pN at a plate, 101.5 pN in the middle; RPY lacks the lubrication between touching beads and the slit's own pair terms) (docs/HYDRODYNAMICS.md). The reference lies between the two hydrodynamic models, and so does the chain's equilibrium: both move it upstream of the free-draining beads in the same flow, brinkman by 0.5–0.7 mm, rpy-slit by 0.75–1.07 mm.".into(),
        figures: Vec::new(),
        tables: vec![drags, y0],
        claims: Vec::new(),
        wall_s: 0.0,
    })
}
