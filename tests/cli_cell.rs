//! End to end: `magbeads cell-on-chain` writes the force table, the picture, the summary and
//! the VTK series of cell and chain (with the bonds as lines).

use std::process::Command;

#[test]
fn a_short_cell_on_chain_run_writes_every_output() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("coc");
    let o = Command::new(env!("CARGO_BIN_EXE_magbeads"))
        .args([
            "cell-on-chain",
            "--upstream-m",
            "5.5e-6",
            "--offset-x-m",
            "0",
            "--duration-s",
            "0.012",
            "--sample-interval-s",
            "5e-4",
            "--format",
            "json",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim()).unwrap();
    for key in [
        "peak_force_per_bead_N",
        "mean_force_per_bead_N",
        "peak_force_over_drag",
        "bead_drag_N",
        "peak_gradient_force_N",
        "passed",
        "contact_time_s",
        "peak_net_force_along_flow_N",
    ] {
        assert!(!summary[key].is_null(), "{key}");
    }
    assert_eq!(
        summary["peak_force_per_bead_N"].as_array().unwrap().len(),
        10
    );
    // The cell reached the chain within 12 ms and pushes it: a contact time and a force.
    assert!(summary["contact_time_s"].as_f64().unwrap() > 0.0);
    assert!(summary["peak_force_N"].as_f64().unwrap() > 0.0);
    // The bead drag is 6πηau of the scenario: 6π·0.015·1e-6·460e-6 N.
    let drag = 6.0 * std::f64::consts::PI * 0.015 * 1e-6 * 460e-6;
    assert!((summary["bead_drag_N"].as_f64().unwrap() / drag - 1.0).abs() < 1e-9);
    let csv = std::fs::read_to_string(out.join("force.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.starts_with("time_s,force_bead0_N,"));
    assert!(header.ends_with(",net_force_along_flow_N,cell_x_m,cell_y_m,cell_z_m,axial_m,transverse_m,contacts,chain_shift_m"));
    assert_eq!(
        csv.lines().count(),
        1 + 13,
        "one row per millisecond, 0 to 12 ms"
    );
    assert!(out.join("force.png").metadata().unwrap().len() > 1000);
    let pvd = std::fs::read_to_string(out.join("cell.pvd")).unwrap();
    assert!(pvd.contains("frames/cell_000000.vtu"));
    let frame = std::fs::read_to_string(out.join("frames/cell_000000.vtu")).unwrap();
    // 10 beads + 556 nodes as vertices, the mesh edges as lines (type 3).
    assert!(frame.contains("NumberOfPoints=\"566\""));
    assert!(frame.contains(" 3 "), "line cells");
}

#[test]
fn cell_on_chain_takes_the_cell_of_the_scenario_and_options_override_it() {
    let d = tempfile::tempdir().unwrap();
    let chip = d.path().join("chip.toml");
    std::fs::write(
        &chip,
        "[[cells]]\nlaw = \"linear-quadratic\"\nks_scale = 2.0\nk1_N_per_m = 3e-6\nspacing_m = 1e-6\n\
         drag = \"per-node\"\nnode_stiffness_N_per_m = 0.02\nbending_stiffness_J = 2.3e-19\n\
         volume_stiffness_N_per_m2 = 50.0\nmesh = \"grid\"\n",
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_magbeads"))
        .args(["cell-on-chain", "--scenario"])
        .arg(&chip)
        .args([
            "--ks-scale",
            "0.5",
            "--duration-s",
            "0.002",
            "--sample-interval-s",
            "1e-3",
            "--format",
            "json",
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim()).unwrap();
    let c = &summary["constants"];
    assert_eq!(summary["law"], "linear-quadratic");
    assert_eq!(summary["drag"], "per-node");
    // The option's scale 0.5 replaces the scenario's 2: the centre zone's 500 N/m² halved.
    assert_eq!(c["ks_N_per_m2"][0].as_f64(), Some(250.0));
    assert_eq!(c["k1_N_per_m"].as_f64(), Some(3e-6));
    assert_eq!(c["spacing_m"].as_f64(), Some(1e-6));
    assert_eq!(c["mesh"], "grid");
    assert_eq!(c["node_stiffness_N_per_m"].as_f64(), Some(0.02));
    assert_eq!(c["bending_stiffness_J"].as_f64(), Some(2.3e-19));
    assert_eq!(c["volume_stiffness_N_per_m2"].as_f64(), Some(50.0));
    // Per-node drag of the 1 µm mesh's nodes: 6πη·0.5 µm each.
    let zeta = 6.0 * std::f64::consts::PI * 0.015 * 0.5e-6;
    assert!((summary["node_friction_N_s_per_m"].as_f64().unwrap() / zeta - 1.0).abs() < 1e-12);
}
