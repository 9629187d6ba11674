//! End-to-end runs of `magbeads run` with the new particle model: a red blood cell from
//! `[[cells]]` among the beads, and polydisperse beads (`beads.radius_m = { mean_m, cv }`).

use std::path::Path;
use std::process::{Command, Output};

fn magbeads(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_magbeads"))
        .args(args)
        .output()
        .unwrap()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The values of the point array `name` of a VTU file.
fn array(vtu: &str, name: &str) -> Vec<f64> {
    let at = vtu
        .find(&format!("Name=\"{name}\""))
        .unwrap_or_else(|| panic!("no {name}"));
    let start = at + vtu[at..].find('>').unwrap() + 1;
    let end = start + vtu[start..].find('<').unwrap();
    vtu[start..end]
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect()
}

/// The point coordinates of a VTU file, m.
fn points(vtu: &str) -> Vec<[f64; 3]> {
    let at = vtu.find("<Points>").unwrap();
    let start = at + vtu[at..].find("format=\"ascii\">").unwrap() + 15;
    let end = start + vtu[start..].find('<').unwrap();
    let v: Vec<f64> = vtu[start..end]
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect();
    v.chunks(3).map(|c| [c[0], c[1], c[2]]).collect()
}

/// Runs `scenario` into `out` with `extra` options; panics with stderr unless the exit code is
/// `code`.
fn run(scenario: &Path, out: &Path, extra: &[&str], code: i32) {
    let mut args = vec![
        "run",
        "--quiet",
        "--scenario",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = magbeads(&args);
    assert_eq!(
        o.status.code(),
        Some(code),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A stopped and resumed run equals the uninterrupted one in every frame and observable.
fn assert_resume_is_exact(scenario: &Path, dir: &Path, stop_after: &str) {
    let (whole, parts) = (dir.join("whole"), dir.join("parts"));
    run(scenario, &whole, &[], 0);
    run(scenario, &parts, &["--stop-after-steps", stop_after], 130);
    let o = magbeads(&[
        "run",
        "--quiet",
        "--resume",
        "--out",
        parts.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        read(&whole.join("observables.csv")),
        read(&parts.join("observables.csv"))
    );
    for f in std::fs::read_dir(whole.join("frames")).unwrap() {
        let name = f.unwrap().file_name();
        assert_eq!(
            read(&whole.join("frames").join(&name)),
            read(&parts.join("frames").join(&name)),
            "{name:?}"
        );
    }
}

const CELL_AMONG_BEADS: &str = "\
[run]
bead_count = 30
box_y_m = [10e-6, 50e-6]
output_interval_s = 0.005
[[run.phases]]
duration_s = 0.02
bias_T = [0.0, 0.0, 0.0]

[[cells]]
center_m = [0.0, -20e-6, 0.0]
area_stiffness_N_per_m = 1e-5
volume_stiffness_N_per_m2 = 100.0
local_area_stiffness_N_per_m = 1e-6
bending_stiffness_J = 2.3e-19
";

#[test]
fn a_cell_of_the_scenario_drifts_with_the_flow_shows_its_mesh_and_resumes_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("chip.toml");
    std::fs::write(&scenario, CELL_AMONG_BEADS).unwrap();
    assert_resume_is_exact(&scenario, dir.path(), "60");
    let out = dir.path().join("whole");
    let first = read(&out.join("frames/frame_000000.vtu"));
    let last = read(&out.join("frames/frame_000004.vtu"));
    let species = array(&last, "species");
    // Species 0: the cell's nodes (first), 1: the beads.
    let nodes = species.iter().filter(|&&k| k == 0.0).count();
    assert!((550..700).contains(&nodes), "{nodes} nodes");
    assert_eq!(species.len() - nodes, 30);
    assert!(species[..nodes].iter().all(|&k| k == 0.0));
    // One line per bond: each node has about 6 neighbours, so about 3 bonds per node.
    let cells: usize = last
        .split("NumberOfCells=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let bonds = cells - species.len();
    assert!(bonds > 2 * nodes && bonds < 4 * nodes, "{bonds} bonds");
    // Carried by the uniform 460 µm/s flow for 20 ms, far from the beads: 9.2 µm downstream.
    let centre_y = |v: &str| points(v)[..nodes].iter().map(|p| p[1]).sum::<f64>() / nodes as f64;
    let moved = centre_y(&last) - centre_y(&first);
    assert!((moved / 9.2e-6 - 1.0).abs() < 0.02, "moved {moved:e} m");
    // The observables count beads only.
    let rows = read(&out.join("observables.csv"));
    let last_row: Vec<&str> = rows.lines().last().unwrap().split(',').collect();
    assert_eq!(last_row[2], "30");
    let summary: serde_json::Value =
        serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    assert!(summary["scenario_toml"]
        .as_str()
        .unwrap()
        .contains("[[cells]]"));
}

const POLYDISPERSE: &str = "\
[beads]
radius_m = { mean_m = 1e-6, cv = 0.2 }
[run]
bead_count = 60
box_y_m = [-20e-6, 20e-6]
output_interval_s = 0.001
[[run.phases]]
duration_s = 0.004
bias_T = [0.0, 0.0, 0.5]
";

#[test]
fn polydisperse_beads_keep_their_own_radii_and_resume_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("chip.toml");
    std::fs::write(&scenario, POLYDISPERSE).unwrap();
    assert_resume_is_exact(&scenario, dir.path(), "30");
    let out = dir.path().join("whole");
    let first = read(&out.join("frames/frame_000000.vtu"));
    let last = read(&out.join("frames/frame_000004.vtu"));
    let radii = array(&first, "radius_m");
    assert_eq!(radii, array(&last, "radius_m"));
    assert_eq!(radii.len(), 60);
    // Log-normal of cv 0.2 truncated at ±3σ of ln a: every radius within exp(µ ± 3σ).
    let sigma = (1.0f64 + 0.04).ln().sqrt();
    let mu = (1e-6f64).ln() - 0.5 * sigma * sigma;
    let (lo, hi) = ((mu - 3.0 * sigma).exp(), (mu + 3.0 * sigma).exp());
    assert!(radii.iter().all(|a| (lo..=hi).contains(a)));
    let mut sorted = radii.clone();
    sorted.sort_by(f64::total_cmp);
    sorted.dedup();
    assert_eq!(sorted.len(), 60, "all radii differ");
    let mean = radii.iter().sum::<f64>() / 60.0;
    // Sampling error of the mean of 60: 0.2e-6/√60 = 2.6e-8 m; 4 of them.
    assert!((mean - 1e-6).abs() < 1.1e-7, "mean {mean:e}");
    // No two beads overlap by more than 1 % of the sum of their radii; none crosses a wall.
    let p = points(&last);
    for i in 0..p.len() {
        assert!(p[i][2].abs() + radii[i] <= 10e-6 * (1.0 + 1e-3), "{i}");
        for j in 0..i {
            let d = ((p[i][0] - p[j][0]).powi(2)
                + (p[i][1] - p[j][1]).powi(2)
                + (p[i][2] - p[j][2]).powi(2))
            .sqrt();
            assert!(d > 0.99 * (radii[i] + radii[j]), "{i} {j}: {d:e}");
        }
    }
}

#[test]
fn stretch_takes_the_cell_model_of_the_scenario_and_options_override_it() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("chip.toml");
    std::fs::write(
        &scenario,
        "[[cells]]\nlaw = \"linear-quadratic\"\nk1_N_per_m = 4e-6\nspacing_m = 1e-6\nks_scale = 2.0\n",
    )
    .unwrap();
    let stretch = |extra: &[&str]| {
        let mut args = vec![
            "stretch", "--quiet", "--forces", "0,10e-12", "--format", "json",
        ];
        args.extend_from_slice(extra);
        let o = magbeads(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let path = scenario.to_str().unwrap();
    let v = stretch(&["--scenario", path]);
    assert_eq!(v["law"], "linear-quadratic");
    assert_eq!(v["constants"]["k1_N_per_m"].as_f64(), Some(4e-6));
    assert_eq!(v["constants"]["spacing_m"].as_f64(), Some(1e-6));
    assert_eq!(v["constants"]["ks_N_per_m2"][0].as_f64(), Some(1000.0));
    let v = stretch(&["--scenario", path, "--law", "paper", "--spacing", "1.5e-6"]);
    assert_eq!(v["law"], "paper");
    assert_eq!(v["constants"]["k1_N_per_m"].as_f64(), Some(0.0));
    assert_eq!(v["constants"]["spacing_m"].as_f64(), Some(1.5e-6));
    assert_eq!(v["constants"]["ks_N_per_m2"][3].as_f64(), Some(400.0));
}

const INFLOW: &str = "\
[run]
bead_count = 4
box_y_m = [100e-6, 120e-6]
inflow_y_m = -40e-6
outflow_y_m = -8e-6
output_interval_s = 0.02
capture_hold_s = 0.02
[[cell_types]]
name = \"small\"
shape = \"sphere\"
diameter_m = 6e-6
spacing_m = 1.5e-6
law = \"linear-quadratic\"
ks_scale = 0.0
k1_N_per_m = 1e-3
[[run.phases]]
duration_s = 0.1
bias_T = [0.0, 0.0, 0.0]
inflow = [{ cell_type = \"small\", rate_per_s = 60 }]
";

#[test]
fn cells_arrive_leave_past_the_outflow_plane_without_a_trace_and_resume_exactly() {
    let dir = tempfile::tempdir().unwrap();
    assert_cells_arrive_and_leave(INFLOW, dir.path(), "40");
}

/// The rows of a `cells.csv` file, split at the commas.
fn rows(csv: &str) -> Vec<Vec<&str>> {
    csv.lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect()
}

#[test]
fn multi_rate_stepping_carries_arriving_cells_as_the_global_step_does() {
    let dir = tempfile::tempdir().unwrap();
    let multi = format!("{INFLOW}[dynamics]\nstepping = \"multi-rate\"\n");
    assert_cells_arrive_and_leave(&multi, dir.path(), "6");
    let scenario = dir.path().join("global.toml");
    std::fs::write(&scenario, INFLOW).unwrap();
    run(&scenario, &dir.path().join("global"), &[], 0);
    let summary = |run: &str| -> serde_json::Value {
        serde_json::from_str(&read(&dir.path().join(run).join("summary.json"))).unwrap()
    };
    let (g, m) = (summary("global"), summary("whole"));
    let steps = |s: &serde_json::Value, key: &str| s[key].as_u64().unwrap();
    println!(
        "global: {} steps; multi-rate: {} outer steps, {} with clusters, {} inner",
        steps(&g, "steps"),
        steps(&m, "steps"),
        steps(&m, "multi_rate_steps"),
        steps(&m, "inner_steps")
    );
    assert!(steps(&m, "steps") < steps(&g, "steps") / 2);
    assert!(steps(&m, "multi_rate_steps") > 0);
    let (gc, mc) = (
        read(&dir.path().join("global/cells.csv")),
        read(&dir.path().join("whole/cells.csv")),
    );
    let (gr, mr) = (rows(&gc), rows(&mc));
    assert_eq!(gr.len(), mr.len(), "{gc}\n{mc}");
    for (a, b) in gr.iter().zip(&mr) {
        // The same cells arrive at the same times, and meet the same fates.
        assert_eq!((a[3], a[5]), (b[3], b[5]), "{a:?}\n{b:?}");
        if a[5] == "passed" {
            let (t0, ta, tb): (f64, f64, f64) = (
                a[3].parse().unwrap(),
                a[4].parse().unwrap(),
                b[4].parse().unwrap(),
            );
            let transit = ta - t0;
            assert!((tb - ta).abs() < 0.02 * transit, "{a:?}\n{b:?}");
        }
    }
}

/// The run of `text` (a scenario with inflow) in `dir`: whole, and stopped after `stop_after`
/// steps and resumed, equal; the cells that arrive name the beads they touch, pass in the time
/// the flow takes, and leave nothing behind.
fn assert_cells_arrive_and_leave(text: &str, dir: &Path, stop_after: &str) {
    let scenario = dir.join("chip.toml");
    std::fs::write(&scenario, text).unwrap();
    assert_resume_is_exact(&scenario, dir, stop_after);
    let out = dir.join("whole");
    assert_eq!(
        read(&out.join("cells.csv")),
        read(&dir.join("parts/cells.csv"))
    );
    let csv = read(&out.join("cells.csv"));
    let rows = rows(&csv);
    assert!(rows.len() >= 2, "{csv}");
    // A cell that touched beads names them, and no more chains than beads hold them.
    for r in &rows {
        let (contacts, beads, chains): (u32, usize, usize) = (
            r[12].parse().unwrap(),
            r[18].parse().unwrap(),
            r[19].parse().unwrap(),
        );
        assert_eq!(contacts > 0, beads > 0, "{r:?}");
        assert!(chains <= beads, "{r:?}");
    }
    // Carried 32 µm at 460 µm/s (70 ms): the early cells passed, each with its departure.
    let passed: Vec<&Vec<&str>> = rows.iter().filter(|r| r[5] == "passed").collect();
    assert!(!passed.is_empty(), "{csv}");
    for r in &passed {
        let (t0, t1): (f64, f64) = (r[3].parse().unwrap(), r[4].parse().unwrap());
        assert!(((t1 - t0) / (32e-6 / 460e-6) - 1.0).abs() < 0.15, "{r:?}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    let small = &summary["cells"]["by_type"]["small"];
    assert_eq!(small["n"].as_u64().unwrap() as usize, rows.len());
    assert_eq!(small["passed"].as_u64().unwrap() as usize, passed.len());
    // Nothing of a departed cell is left: the particles are the beads and the nodes of the
    // cells still there, and the species the beads' and one per cell still there.
    let cp: serde_json::Value = serde_json::from_str(&read(&out.join("checkpoint.json"))).unwrap();
    let state = &cp["state"];
    let present: Vec<&serde_json::Value> = state["bodies"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|b| b["left_s"].is_null())
        .collect();
    let nodes: u64 = present
        .iter()
        .map(|b| b["particles"].as_u64().unwrap())
        .sum();
    assert_eq!(state["ids"].as_array().unwrap().len() as u64, 4 + nodes);
    let species = state["species"].as_array().unwrap();
    let top = species.iter().map(|k| k.as_u64().unwrap()).max().unwrap();
    assert_eq!(
        top as usize,
        present.len(),
        "bead species 0, then one per cell present"
    );
}
