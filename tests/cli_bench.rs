//! End-to-end runs of `magbeads bench dipoles`: JSON keys, measured error below the target in
//! both boundary modes, the dump file, and a clear error on a bad input file.

use std::process::{Command, Output};

fn magbeads(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_magbeads"))
        .args(args)
        .output()
        .expect("binary runs")
}

/// A seeded random dipole file of `n` unit dipoles in the box [0, l)³ (reduced units), with
/// centres at least one diameter apart.
fn write_dipoles(path: &std::path::Path, n: usize, l: f64) {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut centres: Vec<[f64; 3]> = Vec::new();
    let mut text = String::from("x,y,z,mx,my,mz\n");
    while centres.len() < n {
        let c = [uniform() * l, uniform() * l, uniform() * l];
        let clear = centres.iter().all(|q| {
            let d = [0, 1, 2].map(|k| {
                let d = (c[k] - q[k]).abs();
                d.min(l - d)
            });
            d[0] * d[0] + d[1] * d[1] + d[2] * d[2] >= 1.0
        });
        if !clear {
            continue;
        }
        let m = [uniform() - 0.5, uniform() - 0.5, uniform() - 0.5];
        let norm = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
        text.push_str(&format!(
            "{},{},{},{},{},{}\n",
            c[0],
            c[1],
            c[2],
            m[0] / norm,
            m[1] / norm,
            m[2] / norm
        ));
        centres.push(c);
    }
    std::fs::write(path, text).unwrap();
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("one JSON object")
}

#[test]
fn p3m_meets_its_target_in_both_modes_and_reports_its_stages() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("d.csv");
    write_dipoles(&input, 2500, 30.0);
    let input = input.to_str().unwrap();
    for periodic in [Some("30,30,30"), None] {
        let mut args = vec![
            "bench",
            "dipoles",
            "--input",
            input,
            "--units",
            "reduced",
            "--solver",
            "p3m",
            "--accuracy",
            "1e-3",
            "--repeat",
            "2",
            "--check",
            "--format",
            "json",
        ];
        if let Some(l) = periodic {
            args.extend(["--periodic", l]);
        }
        let v = json(&magbeads(&args));
        assert_eq!(v["n"], 2500);
        let measured = v["measured_rms_force_error"].as_f64().unwrap();
        assert!(measured < 1e-3, "{periodic:?}: measured {measured}");
        let field = v["measured_rms_field_error"].as_f64().unwrap();
        println!("{periodic:?}: measured rms field error {field:.3e}");
        if periodic.is_none() {
            // The open tuner's self-check judges the field as well as the force (the periodic
            // one judges the force only: 2.0e-3 at this 1e-3 target when last measured).
            assert!(field < 1e-3, "open: field error {field}");
            let sc = v["tuning_self_check_rms_field_error"].as_f64().unwrap();
            assert!(sc <= 1e-3, "open: self-checked field error {sc}");
        }
        // The tuner picks the cheapest parameters whose estimate meets the target, so the
        // estimate lies below it and, for a mesh that is not wildly oversized, not far below.
        let estimate = v["estimated_rms_force_error"].as_f64().unwrap();
        assert!(
            estimate <= 1e-3 && estimate > 1e-5,
            "{periodic:?}: estimate {estimate:e}"
        );
        assert!(v["seconds_per_eval"].as_f64().unwrap() > 0.0);
        assert!(v["tuning_seconds"].as_f64().unwrap() > 0.0);
        for stage in [
            "assign_s",
            "fft_s",
            "kspace_s",
            "interpolate_s",
            "real_space_s",
        ] {
            assert!(
                v["stage_seconds"][stage].as_f64().unwrap() >= 0.0,
                "{stage}"
            );
        }
        assert!(v["parameters"]["r_cut"].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn dump_has_one_row_per_dipole_and_a_bad_file_is_named_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("d.csv");
    write_dipoles(&input, 40, 12.0);
    let dump = dir.path().join("out.csv");
    let o = magbeads(&[
        "bench",
        "dipoles",
        "--input",
        input.to_str().unwrap(),
        "--solver",
        "direct",
        "--units",
        "reduced",
        "--repeat",
        "1",
        "--dump",
        dump.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&dump).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("fx,fy,fz,tx,ty,tz,bx,by,bz"));
    assert_eq!(lines.clone().count(), 40);
    assert!(lines.all(|l| l.split(',').count() == 9));

    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "x,y,z,mx,my,mz\n0,0,0,1,0,0\n1,2,oops,0,0,1\n").unwrap();
    let o = magbeads(&["bench", "dipoles", "--input", bad.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.csv:3") && err.contains("`z`"),
        "error names the file and line: {err}"
    );
}

/// Reads the `x,y,z,mx,my,mz` rows of an interchange file.
fn read_rows(path: &std::path::Path) -> Vec<[f64; 6]> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("x,y,z,mx,my,mz"));
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|t| t.parse().unwrap()).collect();
            [v[0], v[1], v[2], v[3], v[4], v[5]]
        })
        .collect()
}

#[test]
fn generate_writes_a_valid_reproducible_interchange_file() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        dir.path().join("a.csv"),
        dir.path().join("b.csv"),
        dir.path().join("c.csv"),
    );
    for (path, seed) in [(&a, "4"), (&b, "4"), (&c, "5")] {
        let o = magbeads(&[
            "bench",
            "generate",
            "--count",
            "300",
            "--seed",
            seed,
            "--out",
            path.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(
        std::fs::read(&a).unwrap(),
        std::fs::read(&b).unwrap(),
        "same seed, same file"
    );
    assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&c).unwrap());
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("a.csv.json")).unwrap()).unwrap();
    assert_eq!(meta["N"], 300);
    let hi: Vec<f64> = (0..3)
        .map(|k| meta["box_hi"][k].as_f64().unwrap())
        .collect();
    // Box volume N·π/6/φ at φ = 0.05, edges 1:1:0.4, computed by hand.
    let volume = 300.0 * std::f64::consts::PI / 6.0 / 0.05;
    assert!((hi[0] * hi[1] * hi[2] / volume - 1.0).abs() < 1e-12);
    assert!((hi[2] / hi[0] - 0.4).abs() < 1e-12 && hi[0] == hi[1]);
    let rows = read_rows(&a);
    assert_eq!(rows.len(), 300);
    for (i, r) in rows.iter().enumerate() {
        for k in 0..3 {
            assert!(r[k] >= 0.5 && r[k] <= hi[k] - 0.5, "row {i} outside");
        }
        let m2 = r[3] * r[3] + r[4] * r[4] + r[5] * r[5];
        assert!((m2 - 1.0).abs() < 1e-12);
        for q in &rows[..i] {
            let d2: f64 = (0..3).map(|k| (r[k] - q[k]).powi(2)).sum();
            assert!(d2 >= 1.0, "rows {i} overlap");
        }
    }
    let o = magbeads(&[
        "bench",
        "dipoles",
        "--input",
        a.to_str().unwrap(),
        "--units",
        "reduced",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = magbeads(&[
        "bench",
        "generate",
        "--count",
        "300",
        "--phi",
        "0.9",
        "--out",
        a.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--phi"));
}

#[test]
fn bench_stretch_times_both_cell_models() {
    let o = magbeads(&[
        "bench",
        "stretch",
        "--forces",
        "0,20e-12",
        "--spacing",
        "1.2e-6",
        "--format",
        "json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = v["rows"].as_array().unwrap();
    let models: Vec<&str> = rows.iter().map(|r| r["model"].as_str().unwrap()).collect();
    assert_eq!(models, ["paper", "membrane"]);
    for r in rows {
        assert_eq!(r["forces"], 2);
        assert!(
            r["steps"].as_u64().unwrap() > 0,
            "20 pN needs steps to relax"
        );
        assert!(r["wall_time_s"].as_f64().unwrap() > 0.0);
        assert_eq!(r["target_s"], 60.0);
    }
}
