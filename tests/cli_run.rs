//! End-to-end runs of `magbeads run`: outputs, refusal to overwrite, resume = uninterrupted.

use std::path::Path;
use std::process::{Command, Output};

const SMALL: [&str; 10] = [
    "--set",
    "run.bead_count=30",
    "--set",
    "run.phases[0].duration_s=0.002",
    "--set",
    "run.phases[1].duration_s=0.001",
    "--set",
    "run.output_interval_s=0.0005",
    "--set",
    "run.box_y_m=[-15e-6, 15e-6]",
];

fn run(out: &Path, extra: &[&str]) -> Output {
    run_on(out, extra, 2)
}

/// The small run on `threads` rayon threads.
fn run_on(out: &Path, extra: &[&str], threads: usize) -> Output {
    let mut args = vec!["run", "--quiet", "--out", out.to_str().unwrap()];
    args.extend_from_slice(&SMALL);
    args.extend_from_slice(extra);
    Command::new(env!("CARGO_BIN_EXE_magbeads"))
        .args(&args)
        .env("RAYON_NUM_THREADS", threads.to_string())
        .output()
        .unwrap()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// `magbeads run --resume` of the run folder `out` on `threads` rayon threads.
fn resume_on(out: &Path, threads: usize) -> Output {
    Command::new(env!("CARGO_BIN_EXE_magbeads"))
        .args(["run", "--quiet", "--resume", "--out", out.to_str().unwrap()])
        .env("RAYON_NUM_THREADS", threads.to_string())
        .output()
        .unwrap()
}

#[test]
fn the_frame_estimate_bounds_the_frames_a_run_writes() {
    // Frames every 0.3 ms over phases of 2 and 1 ms: 0, 0.3, …, 1.8, 2.0, 2.3, 2.6, 2.9 and the
    // end, 12 frames, where d/Δ summed gives 11.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let o = run(&out, &["--set", "run.output_interval_s=0.0003"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let written = std::fs::read_dir(out.join("frames")).unwrap().count();
    assert_eq!(written, 12);
    assert_eq!(
        read(&out.join("observables.csv")).lines().count(),
        1 + written
    );
    let mut sets: Vec<String> = SMALL.chunks(2).map(|p| p[1].to_string()).collect();
    sets.push("run.output_interval_s=0.0003".into());
    let s = magbeads_core::scenario::load(magbeads_core::scenario::DEFAULT_TOML, "small", &sets)
        .unwrap();
    let estimate = s.run_estimate(None).frames;
    assert!(
        written as f64 <= estimate,
        "{written} frames, estimate {estimate}"
    );
}

#[test]
fn a_small_run_writes_every_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let o = run(&out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let obs = read(&out.join("observables.csv"));
    let header = obs.lines().next().unwrap();
    for col in "time_s,dt_s,beads,washed_out,chains,mean_gap_m,mean_spacing_m,mean_thickness,mean_chain_y_m,mean_speed_m_per_s,max_overlap_m".split(',') {
        assert!(header.split(',').any(|h| h == col), "missing column {col}");
    }
    assert_eq!(obs.lines().count(), 1 + 7, "frames at 0, 0.5, …, 3 ms");
    let last: Vec<&str> = obs.lines().last().unwrap().split(',').collect();
    assert_eq!(last[0].parse::<f64>().unwrap(), 3e-3);
    assert_eq!(last[2], "30");
    let pvd = read(&out.join("beads.pvd"));
    assert_eq!(pvd.matches("<DataSet").count(), 7);
    let vtu = read(&out.join("frames/frame_000006.vtu"));
    assert!(vtu.contains("NumberOfPoints=\"30\""));
    for name in [
        "radius_m",
        "moment_A_m2",
        "force_N",
        "velocity_m_per_s",
        "chain_id",
    ] {
        assert!(vtu.contains(&format!("Name=\"{name}\"")), "{name}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    assert!(summary["steps"].as_u64().unwrap() > 10);
    assert_eq!(summary["dipole_solver"]["name"], "direct");
    assert_eq!(
        summary["dipole_solver"]["tuning_history"],
        serde_json::json!([]),
        "the direct sum is not tuned"
    );
    assert_eq!(summary["final"]["beads"], 30);
    assert_eq!(summary["final"]["time_s"].as_f64(), Some(3e-3));
    assert!(summary["scenario_toml"]
        .as_str()
        .unwrap()
        .contains("bead_count = 30"));
    // Each stage took time, and together no more than the run's wall time (one session).
    let wall = summary["session_wall_time_s"].as_f64().unwrap();
    assert_eq!(summary["wall_time_s"].as_f64(), Some(wall));
    let stages = summary["stage_times_s"].as_object().unwrap();
    assert_eq!(stages.len(), 7, "{stages:?}");
    let total: f64 = stages.values().map(|v| v.as_f64().unwrap()).sum();
    assert!(
        stages.values().all(|v| v.as_f64().unwrap() > 0.0),
        "{stages:?}"
    );
    assert!(total <= wall, "stages {total} s in a run of {wall} s");
    assert!(read(&out.join("chains.csv")).starts_with("chain,x_m,y_m,length_m,thickness"));
    for png in ["top_view.png", "side_view.png"] {
        assert_eq!(&std::fs::read(out.join(png)).unwrap()[1..4], b"PNG");
    }
    // A second run into the same folder is refused without --resume.
    let again = run(&out, &[]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--resume"));
}

/// With P3M every tuning of the run is in `summary.json`, each with its measured errors.
#[test]
fn a_p3m_run_reports_every_tuning_with_its_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p3m");
    let o = run(&out, &["--set", "dipoles.solver=\"p3m\""]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    let solver = &summary["dipole_solver"];
    let history = solver["tuning_history"].as_array().unwrap();
    assert_eq!(history.len() as u64, solver["tunings"].as_u64().unwrap());
    assert!(!history.is_empty());
    assert_eq!(history[0]["time_s"].as_f64(), Some(0.0));
    for r in history {
        assert_eq!(r["beads"], 30);
        for key in ["measured_rms_force_error", "measured_rms_field_error"] {
            let e = r[key].as_f64().unwrap();
            assert!(e > 0.0 && e <= 1e-4, "{key} {e}");
        }
        assert!(r["parameters"]["r_cut"].as_f64().unwrap() > 0.0);
    }
}

/// Stopped on two threads and resumed on one, a run equals the uninterrupted two-thread run bit
/// for bit (the direct sum's work split does not depend on the thread count), and so does a run
/// on one thread from the start.
#[test]
fn a_stopped_and_resumed_run_equals_an_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, parts) = (dir.path().join("whole"), dir.path().join("parts"));
    assert!(run(&whole, &[]).status.success());
    let stopped = run(&parts, &["--stop-after-steps", "40"]);
    assert_eq!(
        stopped.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&stopped.stderr)
    );
    assert!(parts.join("checkpoint.json").exists());
    let resumed = resume_on(&parts, 1);
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    assert_eq!(
        read(&whole.join("observables.csv")),
        read(&parts.join("observables.csv"))
    );
    assert_eq!(
        read(&whole.join("frames/frame_000006.vtu")),
        read(&parts.join("frames/frame_000006.vtu"))
    );
    assert_eq!(
        read(&whole.join("chains.csv")),
        read(&parts.join("chains.csv"))
    );
    let single = dir.path().join("single");
    assert!(run_on(&single, &[], 1).status.success());
    assert_eq!(
        read(&whole.join("observables.csv")),
        read(&single.join("observables.csv"))
    );
}

/// Every array of every frame, as the `vtkio` crate reads it: (name, values as f64), the
/// points first.
fn frames_read_by_vtkio(dir: &Path) -> Vec<Vec<(String, Vec<f64>)>> {
    use vtkio::model::{Attribute, DataSet, Piece};
    let mut files: Vec<_> = std::fs::read_dir(dir.join("frames"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    files
        .iter()
        .map(|f| {
            let vtk = vtkio::Vtk::import(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
                panic!("{}: not an unstructured grid", f.display())
            };
            let Piece::Inline(p) = pieces.into_iter().next().unwrap() else {
                panic!("{}: not inline", f.display())
            };
            let mut arrays = vec![("points".to_string(), p.points.cast_into::<f64>().unwrap())];
            arrays.extend(p.data.point.into_iter().map(|a| match a {
                Attribute::DataArray(d) => (d.name, d.data.cast_into::<f64>().unwrap()),
                Attribute::Field { name, .. } => panic!("field {name}"),
            }));
            arrays
        })
        .collect()
}

#[test]
fn binary_and_compressed_frames_hold_the_ascii_frames_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let mut frames = Vec::new();
    for encoding in ["ascii", "binary", "binary-zlib"] {
        let out = tmp.path().join(encoding);
        let set = format!("run.frame_encoding=\"{encoding}\"");
        let o = run(&out, &["--set", &set]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        frames.push(frames_read_by_vtkio(&out));
    }
    assert!(frames[0].len() >= 6 && frames[0][0].len() > 5);
    assert_eq!(frames[1], frames[0]);
    assert_eq!(frames[2], frames[0]);
}

/// With binary checkpoints a stopped run writes `checkpoint.bin` (smaller than the JSON one)
/// and its resume equals the uninterrupted run bit for bit; a binary checkpoint of another
/// layout version is refused with the version named (exit 2).
#[test]
fn a_run_resumed_from_a_binary_checkpoint_equals_an_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    let binary = ["--set", "run.checkpoint_encoding=\"binary\""];
    let (whole, parts, json) = (
        dir.path().join("whole"),
        dir.path().join("parts"),
        dir.path().join("json"),
    );
    assert!(run(&whole, &binary).status.success());
    assert!(whole.join("checkpoint.bin").exists() && !whole.join("checkpoint.json").exists());
    let stopped = run(
        &parts,
        &[&binary[..], &["--stop-after-steps", "40"]].concat(),
    );
    assert_eq!(
        stopped.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&stopped.stderr)
    );
    assert_eq!(
        run(&json, &["--stop-after-steps", "40"]).status.code(),
        Some(130)
    );
    let size = |p: &Path| std::fs::metadata(p).unwrap().len();
    assert!(size(&parts.join("checkpoint.bin")) < size(&json.join("checkpoint.json")) * 3 / 4);
    let resume = |out: &Path| resume_on(out, 2);
    let resumed = resume(&parts);
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    for f in ["observables.csv", "chains.csv", "frames/frame_000006.vtu"] {
        assert_eq!(read(&whole.join(f)), read(&parts.join(f)), "{f}");
    }
    let other = dir.path().join("other");
    std::fs::create_dir(&other).unwrap();
    let mut bytes = std::fs::read(whole.join("checkpoint.bin")).unwrap();
    bytes[8..12].copy_from_slice(&9u32.to_le_bytes());
    std::fs::write(other.join("checkpoint.bin"), bytes).unwrap();
    let refused = resume(&other);
    let err = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{err}");
    assert!(
        err.contains("binary checkpoint format 9 (this magbeads reads 1)"),
        "{err}"
    );
}

/// With `run.early_frames` a run writes them too: 3 per phase from 10 µs after its start
/// (ratio 50^(1/3) up to the 0.5 ms interval), 13 frames in all, in time order.
#[test]
fn early_frames_are_written_in_time_order() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let early = [
        "--set",
        "run.early_frames=3",
        "--set",
        "run.early_frames_from_s=1e-5",
    ];
    let o = run(&out, &early);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let obs = read(&out.join("observables.csv"));
    let times: Vec<f64> = obs
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(times.len(), 13, "{times:?}");
    assert!(times.windows(2).all(|w| w[0] < w[1]), "{times:?}");
    // Tidied as the regular frame times are: 2 ms + 10 µs is 0.00201 s, not 0.0020099….
    assert_eq!((times[1], times[8]), (1e-5, 0.00201), "{times:?}");
    assert_eq!(std::fs::read_dir(out.join("frames")).unwrap().count(), 13);
}

/// The memory estimate the limits are checked with is within 20 % of the peak resident set of
/// the default 716-bead run while its chains form (the first 0.01 s, where its memory peaks;
/// docs/PERFORMANCE.md, "Memory"), both in `summary.json`.
#[test]
fn the_memory_estimate_is_within_a_fifth_of_the_measured_peak() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let o = Command::new(env!("CARGO_BIN_EXE_magbeads"))
        .args(["run", "--quiet", "--out", out.to_str().unwrap()])
        .args(["--set", "run.phases[0].duration_s=0.01"])
        .args(["--set", "run.phases[1].duration_s=0.001"])
        .args(["--set", "run.output_interval_s=0.001"])
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    assert_eq!(summary["final"]["beads"], 716);
    let memory = &summary["memory"];
    let estimate = memory["estimated_peak_bytes"].as_f64().unwrap();
    let Some(peak) = memory["measured_peak_bytes"].as_f64() else {
        assert!(!Path::new("/proc/self/status").exists(), "{memory}");
        return;
    };
    assert!(
        (estimate / peak - 1.0).abs() < 0.2,
        "estimate {estimate:.3e} B against a measured peak of {peak:.3e} B"
    );
}

/// With P3M a resumed run goes on with the checkpoint's solver: no tuning at the resume, the
/// same plan over the same region, so its numbers are the uninterrupted run's to rounding
/// (the real-space cluster list is built afresh at the resume).
#[test]
fn a_resumed_p3m_run_keeps_its_plan() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, parts) = (dir.path().join("whole"), dir.path().join("parts"));
    let p3m = ["--set", "dipoles.solver=\"p3m\""];
    assert!(run(&whole, &p3m).status.success());
    let stopped = run(&parts, &[&p3m[..], &["--stop-after-steps", "40"]].concat());
    assert_eq!(stopped.status.code(), Some(130));
    let resumed = resume_on(&parts, 2);
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    let summary = |d: &Path| -> serde_json::Value {
        serde_json::from_str(&read(&d.join("summary.json"))).unwrap()
    };
    let (a, b) = (summary(&whole), summary(&parts));
    let (sa, sb) = (&a["dipole_solver"], &b["dipole_solver"]);
    assert_eq!(sb["tunings"], 0, "no tuning in the resumed session");
    let plans = |s: &serde_json::Value| -> Vec<serde_json::Value> {
        let history = s["tuning_history"].as_array().unwrap();
        history.iter().map(|r| r["parameters"].clone()).collect()
    };
    assert_eq!(plans(sa).len(), 1);
    assert_eq!(plans(sa), plans(sb));
    assert_eq!(sa["parameters"], sb["parameters"]);
    let (fa, fb) = (&a["final"], &b["final"]);
    assert_eq!(fa["time_s"], fb["time_s"]);
    for key in ["mean_gap_m", "mean_chain_y_m", "mean_speed_m_per_s"] {
        let (x, y) = (fa[key].as_f64().unwrap(), fb[key].as_f64().unwrap());
        assert!((x - y).abs() <= 1e-9 * x.abs(), "{key}: {x} against {y}");
    }
}
