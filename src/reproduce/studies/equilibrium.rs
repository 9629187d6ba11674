//! The single-bead equilibrium study: F_g and F_d against position, y0 against bias, the holding bias.

use super::*;

/// Single-bead equilibrium: F_g and F_d against position, y0 against bias, the holding bias.
pub fn equilibrium(r: &Runner) -> anyhow::Result<Section> {
    let bias = match r.level {
        Level::Smoke => "0,0.5,1",
        _ => "0:1:0.125",
    };
    let summary = summary_of_run(
        r,
        "equilibrium",
        "equilibrium",
        &["--chi", "0.2,0.4,0.8", "--bias", bias],
    )?;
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
            why: "Tolerance: within ±0.1 T. The paper's printed moment law m = VχB/µ0 (clip saturation, no demagnetisation) on the scenario's geometry holds χ = 0.2 from about 0.21 T; the paper's 0.5 T is reproduced only with demagnetisation and Fröhlich–Kennelly saturation (docs/PHYSICS.md §8.10), so its code probably differs from its formulas.".into(),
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
