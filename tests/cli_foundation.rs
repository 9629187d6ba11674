//! End-to-end runs of the binary: scenarios, errors, field sampling, the equilibrium study.

use std::path::Path;
use std::process::{Command, Output};

fn magbeads(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_magbeads"))
        .args(args)
        .output()
        .expect("binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn equilibrium_is_the_same_on_the_default_and_on_the_default_written_to_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("chip.toml");
    let printed = magbeads(&["scenario", "--print-default"]);
    assert!(printed.status.success());
    std::fs::write(&file, &printed.stdout).unwrap();
    let a = magbeads(&["equilibrium", "--format", "json"]);
    let b = magbeads(&[
        "equilibrium",
        "--format",
        "json",
        "--scenario",
        file.to_str().unwrap(),
    ]);
    assert!(a.status.success() && b.status.success(), "{}", stderr(&b));
    assert_eq!(stdout(&a), stdout(&b));
}

#[test]
fn equilibrium_json_is_one_object_with_the_documented_keys() {
    let o = magbeads(&[
        "equilibrium",
        "--chi",
        "0.2,0.4",
        "--bias",
        "0:0.5:0.5",
        "--format",
        "json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(stdout(&o).trim()).expect("exactly one JSON object");
    let results = v["results"].as_array().unwrap();
    assert_eq!(results.len(), 4);
    let washed = &results[0];
    assert_eq!(
        (washed["chi"].as_f64(), washed["bias_T"].as_f64()),
        (Some(0.2), Some(0.0))
    );
    assert_eq!(washed["washed_out"], true);
    assert!(washed["y0_m"].is_null() && washed["drift_time_s"].is_null());
    let held = &results[3];
    assert_eq!(held["washed_out"], false);
    assert!(held["y0_m"].as_f64().unwrap() > 0.0 && held["drift_time_s"].as_f64().unwrap() > 0.0);
}

#[test]
fn equilibrium_out_writes_curves_results_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("eq");
    let o = magbeads(&[
        "equilibrium",
        "--chi",
        "0.4,0.8",
        "--bias",
        "0,1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "results.csv",
        "curves.csv",
        "summary.json",
        "force_vs_position.png",
        "y0_vs_bias.png",
    ] {
        let p = out.join(f);
        assert!(p.metadata().map(|m| m.len() > 100).unwrap_or(false), "{f}");
    }
    let png = std::fs::read(out.join("y0_vs_bias.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let curves = std::fs::read_to_string(out.join("curves.csv")).unwrap();
    assert!(curves.starts_with("chi,bias_T,y_m,gradient_force_N,drag_N,net_force_N\n"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(summary["seed"].is_u64() && summary["magbeads_version"].is_string());
    // By hand: ρ u (2a) / η = 1055 · 4.6e-4 · 2e-6 / 0.015 = 6.4707e-5 (the default scenario).
    let re = summary["flow"]["particle_reynolds"].as_f64().unwrap();
    assert!(
        (re / 6.4707e-5 - 1.0).abs() < 1e-4,
        "particle Reynolds {re}"
    );
}

fn assert_bad_input(scenario_text: &str, key: &str, extra: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.toml");
    std::fs::write(&file, scenario_text).unwrap();
    let out = dir.path().join("never");
    let mut args = vec![
        "equilibrium",
        "--scenario",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = magbeads(&args);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains("bad.toml") || err.contains("--set"), "{err}");
    assert!(err.contains(key), "{err}");
    assert!(!Path::new(&out).exists(), "nothing written to --out");
}

#[test]
fn bad_scenarios_end_with_exit_code_2_and_one_line() {
    assert_bad_input("[beads]\nsusceptibilty = 0.4\n", "beads.susceptibilty", &[]);
    assert_bad_input("[beads]\nradius_m = -1e-6\n", "beads.radius_m", &[]);
    assert_bad_input(
        "[fluid]\nviscosity_Pa_s = \"high\"\n",
        "fluid.viscosity_Pa_s",
        &[],
    );
    assert_bad_input(
        "",
        "beads.susceptibility",
        &["--set", "beads.susceptibility=-1"],
    );
}

#[test]
fn scenario_check_accepts_the_default_and_rejects_a_typo() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.toml");
    std::fs::write(&good, "[beads]\nsusceptibility = 0.8\n").unwrap();
    let o = magbeads(&["scenario", "--check", good.to_str().unwrap()]);
    assert!(o.status.success());
    assert!(stdout(&o).contains("susceptibility = 0.8"));
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "sed = 1\n").unwrap();
    let o = magbeads(&["scenario", "--check", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("bad.toml:1: sed: unknown field"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn field_csv_has_the_documented_columns_and_matches_point_mode() {
    let dir = tempfile::tempdir().unwrap();
    let pts = dir.path().join("pts.csv");
    std::fs::write(&pts, "x,y,z\n0,0.003,0\n2.5e-5,0.004,1e-5\n").unwrap();
    let o = magbeads(&[
        "field",
        "--points",
        pts.to_str().unwrap(),
        "--format",
        "csv",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "x,y,z,bx,by,bz,dbx_dx,dbx_dy,dbx_dz,dby_dx,dby_dy,dby_dz,dbz_dx,dbz_dy,dbz_dz"
    );
    let row: Vec<f64> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|c| c.parse().unwrap())
        .collect();
    assert_eq!(row.len(), 15);
    assert!(
        row[5] > 0.9 && row[13] < 0.0,
        "Bz > 0 and dBz/dy < 0 downstream"
    );
    assert!(
        (row[11] - row[13]).abs() < 1e-9 * row[13].abs(),
        "symmetric gradient"
    );
    let p = magbeads(&["field", "--point", "0,0.003,0", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&p)).unwrap();
    assert!((v["samples"][0]["bz"].as_f64().unwrap() - row[5]).abs() < 1e-15);
    let l = magbeads(&[
        "field",
        "--line",
        "0,-0.006,0:0,0.006,0:13",
        "--format",
        "csv",
    ]);
    assert_eq!(stdout(&l).lines().count(), 14);
}

#[test]
fn field_on_a_sheet_edge_is_a_clear_error() {
    let o = magbeads(&["field", "--point", "-0.005,0,-0.00201"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("edge"), "{}", stderr(&o));
    let dir = tempfile::tempdir().unwrap();
    let pts = dir.path().join("pts.csv");
    std::fs::write(&pts, "x,y,z\n0,0,0\n1,abc,0\n").unwrap();
    let o = magbeads(&["field", "--points", pts.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("pts.csv:3: column `y`"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn negative_numbers_are_option_values() {
    let o = magbeads(&[
        "equilibrium",
        "--chi",
        "0.4",
        "--bias",
        "-0.5:0:0.5",
        "--format",
        "json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    let biases: Vec<f64> = v["results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["bias_T"].as_f64().unwrap())
        .collect();
    assert_eq!(biases, vec![-0.5, 0.0]);
}

#[test]
fn scenario_set_alone_checks_the_edited_default() {
    let o = magbeads(&["scenario", "--set", "beads.susceptibility=0.8"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("susceptibility = 0.8"));
    assert!(stderr(&o).contains("built-in default scenario: ok"));
    assert!(
        stderr(&o).contains("a run: 716 beads, at most 85 frames"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn stretch_json_has_the_documented_keys_and_a_monotonic_curve() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("st");
    let o = magbeads(&[
        "stretch",
        "--spacing",
        "1e-6",
        "--forces",
        "0,20e-12,40e-12",
        "--law",
        "linear-quadratic",
        "--format",
        "json",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    for key in ["law", "constants", "mu_N_per_m", "residual_m", "points"] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["law"], "linear-quadratic");
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 3);
    let axial: Vec<f64> = points
        .iter()
        .map(|p| p["axial_m"].as_f64().unwrap())
        .collect();
    assert!(axial[0] < axial[1] && axial[1] < axial[2], "{axial:?}");
    assert!(v["mu_N_per_m"].as_f64().unwrap() > 0.0);
    for f in ["stretch.csv", "summary.json", "stretch.png"] {
        assert!(out.join(f).exists(), "{f}");
    }
}

#[test]
fn the_calibrated_membrane_model_stays_within_0_7_um_of_mills() {
    // The membrane model of docs/CELL.md (bending 2.3e-19 J, the paper's constants × 0.4421,
    // the 0.5 µm triangulation, 0-200 pN): 0.65 µm rms from the data of Mills et al. 2004 when
    // it was calibrated. An absolute bound, not a comparison with another run of the code.
    let o = magbeads(&[
        "stretch",
        "--bending-stiffness",
        "2.3e-19",
        "--ks-scale",
        "0.4421",
        "--format",
        "json",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    let rms = v["residual_m"].as_f64().unwrap();
    println!("membrane model: rms {rms:e} m from Mills et al.");
    assert!(rms <= 0.7e-6, "{rms:e} m");
    // Hénon's micropipette shear modulus is 2.5 ± 0.4 µN/m; the model's fitted µ lies within a
    // factor 2 of it (3.75 µN/m when calibrated).
    let mu = v["mu_N_per_m"].as_f64().unwrap();
    assert!((1.25e-6..=5e-6).contains(&mu), "{mu:e} N/m");
}

#[test]
fn stretch_calibration_reports_its_scale_and_beats_the_paper_constants() {
    let run = |extra: &[&str]| {
        let mut args = vec![
            "stretch",
            "--spacing",
            "2e-6",
            "--forces",
            "0:200e-12:50e-12",
            "--format",
            "json",
            "--quiet",
        ];
        args.extend_from_slice(extra);
        let o = magbeads(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_str::<serde_json::Value>(stdout(&o).trim()).unwrap()
    };
    let plain = run(&[]);
    let fitted = run(&["--calibrate"]);
    let scale = fitted["calibrated_scale"].as_f64().unwrap();
    assert!((0.05..=20.0).contains(&scale), "{scale}");
    assert!(plain["calibrated_scale"].is_null());
    // The given constants are one of the candidates, so the calibration is never worse.
    let (r_plain, r_fit) = (
        plain["residual_m"].as_f64().unwrap(),
        fitted["residual_m"].as_f64().unwrap(),
    );
    println!("rms distance: paper {r_plain:e} m, calibrated {r_fit:e} m at scale {scale}");
    assert!(
        r_fit <= r_plain,
        "calibrated {r_fit:e} vs paper {r_plain:e}"
    );
    assert!(
        fitted["calibrated_k1_factor"].is_null(),
        "the paper's law has no k1"
    );
    // linear-quadratic: k1 alone is fitted after the common scale, and improves on it or ties.
    let lq = run(&["--law", "linear-quadratic", "--calibrate"]);
    let t = lq["calibrated_k1_factor"].as_f64().unwrap();
    assert!((0.05..=20.0).contains(&t), "{t}");
    let s = lq["calibrated_scale"].as_f64().unwrap();
    let k1 = lq["constants"]["k1_N_per_m"].as_f64().unwrap();
    assert!((k1 / (5.8e-6 * s * t) - 1.0).abs() < 1e-12, "{k1:e}");
    let at_scale = run(&[
        "--law",
        "linear-quadratic",
        "--ks-scale",
        &s.to_string(),
        "--k1",
        &(5.8e-6 * s).to_string(),
    ]);
    assert!(
        lq["residual_m"].as_f64().unwrap()
            <= at_scale["residual_m"].as_f64().unwrap() * (1.0 + 1e-9)
    );
}

#[test]
fn held_chain_compares_the_drag_models_and_refuses_brinkman_in_plug_flow() {
    let out = magbeads(&[
        "held-chain",
        "--set",
        "fluid.profile=poiseuille",
        "--models",
        "free-draining,brinkman,rpy-slit",
        "--format",
        "json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    let models = v["models"].as_array().unwrap();
    let total = |k: usize| models[k]["total_drag_N"][1].as_f64().unwrap();
    let beads = |k: usize| models[k]["beads"].as_array().unwrap().len();
    let names: Vec<_> = models.iter().map(|m| m["model"].as_str()).collect();
    assert_eq!(
        names,
        [Some("free-draining"), Some("brinkman"), Some("rpy-slit")]
    );
    assert_eq!((beads(0), beads(1), beads(2)), (10, 10, 10));
    // The spanning post feels about 70 % of the free-draining beads' drag (HYDRODYNAMICS.md).
    assert!(
        total(1) < 0.8 * total(0) && total(1) > 0.5 * total(0),
        "{} {}",
        total(0),
        total(1)
    );
    // The coupled beads feel less again: 0.57 of the free-draining drag.
    assert!(
        total(2) < 0.9 * total(1) && total(2) > 0.4 * total(0),
        "{} {}",
        total(1),
        total(2)
    );
    let sum: f64 = models[1]["beads"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["drag_N"][1].as_f64().unwrap())
        .sum();
    assert!((sum - total(1)).abs() < 1e-9 * total(1));
    // The post's equilibrium lies upstream of the free-draining chain's, the coupled beads'
    // further upstream.
    let eq = magbeads(&[
        "held-chain",
        "--set",
        "fluid.profile=poiseuille",
        "--models",
        "free-draining,brinkman,rpy-slit",
        "--equilibrium",
        "--format",
        "csv",
    ]);
    assert!(eq.status.success(), "{}", stderr(&eq));
    let y0: Vec<f64> = stdout(&eq)
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    assert!(
        y0.len() == 3 && y0[2] < y0[1] && y0[1] < y0[0] && y0[2] > 1e-3,
        "{y0:?}"
    );
    // A model of the walls in a plug flow is refused, naming the key.
    for model in ["brinkman", "rpy-slit"] {
        let bad = magbeads(&["held-chain", "--models", model]);
        assert_eq!(bad.status.code(), Some(2));
        assert!(stderr(&bad).contains("fluid.hydrodynamics") && stdout(&bad).is_empty());
    }
    let bad = magbeads(&["held-chain", "--beads", "11"]);
    assert_eq!(bad.status.code(), Some(2), "{}", stderr(&bad));
}
