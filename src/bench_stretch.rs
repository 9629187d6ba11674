//! `magbeads bench stretch`: wall time of the stretch curve of the paper's cell model and of the
//! membrane model, against the target of one minute per curve.

use crate::cli::{BenchStretchArgs, Format};
use crate::input::{bad, parse_range_or_list};
use magbeads_core::cell::model::CellModel;
use magbeads_core::scenario::CELL_SPACING_RANGE_M;
use magbeads_core::study::stretch::{stretch, StretchTest};
use serde_json::json;

/// Target wall time of one default curve, s.
const TARGET_S: f64 = 60.0;

/// Runs the benchmark.
pub fn run(a: &BenchStretchArgs) -> anyhow::Result<()> {
    let mut forces = parse_range_or_list(&a.forces, "--forces")?;
    if forces.iter().any(|f| !(0.0..=1e-9).contains(f)) {
        return Err(bad("--forces: each force must lie in [0, 1e-9] N"));
    }
    forces.sort_by(f64::total_cmp);
    forces.dedup();
    let (lo, hi) = CELL_SPACING_RANGE_M;
    if !(lo..=hi).contains(&a.spacing) {
        return Err(bad(format!(
            "--spacing must lie in [{lo:e}, {hi:e}] m, got {}",
            a.spacing
        )));
    }
    let paper = StretchTest::of(CellModel {
        spacing_m: a.spacing,
        ..CellModel::default()
    });
    let membrane = StretchTest::of(CellModel::membrane(a.spacing));
    let mut rows = Vec::new();
    for (name, model) in [("paper", paper), ("membrane", membrane)] {
        let start = std::time::Instant::now();
        let points = stretch(&model, &forces, |_| {})?;
        let wall = start.elapsed().as_secs_f64();
        let steps: u64 = points.iter().map(|p| p.steps).sum();
        rows.push(json!({
            "model": name,
            "forces": points.len(),
            "nodes": model.cell.build_mesh().nodes.len(),
            "steps": steps,
            "wall_time_s": wall,
            "target_s": TARGET_S,
            "within_target": wall <= TARGET_S,
        }));
    }
    match a.format {
        Format::Json => println!(
            "{}",
            json!({ "threads": rayon::current_num_threads(), "rows": rows })
        ),
        _ => {
            println!("stretch curve, {} threads", rayon::current_num_threads());
            println!(
                "{:<10} {:>7} {:>6} {:>7} {:>12} {:>9}",
                "model", "forces", "nodes", "steps", "wall_time_s", "target_s"
            );
            for r in &rows {
                println!(
                    "{:<10} {:>7} {:>6} {:>7} {:>12.2} {:>9.0}{}",
                    r["model"].as_str().unwrap_or(""),
                    r["forces"].as_u64().unwrap_or(0),
                    r["nodes"].as_u64().unwrap_or(0),
                    r["steps"].as_u64().unwrap_or(0),
                    r["wall_time_s"].as_f64().unwrap_or(f64::NAN),
                    TARGET_S,
                    if r["within_target"] == true {
                        ""
                    } else {
                        "  over the target"
                    }
                );
            }
        }
    }
    Ok(())
}
