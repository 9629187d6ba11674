//! End-to-end sweeps: a branched point equals its run alone, a killed and resumed sweep equals
//! an uninterrupted one, merged shards equal the whole sweep.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Two susceptibilities × two biases of phase 2 × two seeds: four branched units of two.
const SWEEP: &str = r#"
set = ["run.bead_count=30", "run.box_y_m=[-15e-6, 15e-6]", "run.phases[0].duration_s=0.004",
       "run.phases[1].duration_s=0.002", "run.output_interval_s=0.001",
       "run.phases[1].output_interval_s=0.0005", "run.checkpoint_interval_s=0.001"]
seeds = 2
[[axes]]
key = "beads.susceptibility"
values = [0.4, 0.8]
[[axes]]
key = "run.phases[1].bias_T"
values = [[0.0, 0.0, 0.25], [0.0, 0.0, 0.75]]
"#;

fn magbeads(args: &[&str], threads: usize) -> Output {
    Command::new(env!("CARGO_BIN_EXE_magbeads"))
        .args(args)
        .env("RAYON_NUM_THREADS", threads.to_string())
        .output()
        .unwrap()
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn sweep_file(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("sweep.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn sweep(file: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "sweep",
        file.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    magbeads(&args, 2)
}

#[test]
fn a_branched_point_equals_its_run_alone() {
    let d = tempfile::tempdir().unwrap();
    let f = sweep_file(d.path(), SWEEP);
    let branched = d.path().join("b");
    ok(&sweep(&f, &branched, &["--jobs", "2"]));
    assert_eq!(
        std::fs::read_dir(branched.join("shared")).unwrap().count(),
        4,
        "one shared first phase per (chi, seed)"
    );
    let csv = read(&branched.join("sweep.csv"));
    assert_eq!(csv.lines().count(), 1 + 8);
    assert!(
        csv.lines().skip(1).all(|l| l.contains(",complete,")),
        "{csv}"
    );
    let header = csv.lines().next().unwrap();
    assert!(header.starts_with("run,beads.susceptibility,run.phases[1].bias_T,seed,status,time_s,"));
    assert!(header.ends_with(",gap_before_step_m,settle_time_s,settle_resolution_s,settle_note,array_held,array_speed_m_per_s"));
    for png in ["sweep_axis0.png", "sweep_axis1.png"] {
        assert!(branched.join(png).metadata().unwrap().len() > 1000, "{png}");
    }

    // The same sweep without branching: the same table.
    let plain = d.path().join("p");
    ok(&sweep(&f, &plain, &["--jobs", "1", "--no-branch"]));
    assert_eq!(read(&plain.join("sweep.csv")), csv);

    // Point 3 (chi 0.4, bias 0.75 T, second seed) as a run of its own: every frame and every
    // observable bit for bit.
    let summary: serde_json::Value =
        serde_json::from_str(&read(&branched.join("runs/00003/summary.json"))).unwrap();
    let scenario = d.path().join("point3.toml");
    std::fs::write(&scenario, summary["scenario_toml"].as_str().unwrap()).unwrap();
    let alone = d.path().join("alone");
    ok(&magbeads(
        &[
            "run",
            "--quiet",
            "--scenario",
            scenario.to_str().unwrap(),
            "--out",
            alone.to_str().unwrap(),
        ],
        1,
    ));
    let point = branched.join("runs/00003");
    assert_eq!(
        read(&alone.join("observables.csv")),
        read(&point.join("observables.csv"))
    );
    let frames = std::fs::read_dir(alone.join("frames")).unwrap().count();
    assert_eq!(
        frames,
        4 + 4 + 1,
        "frames every 1 ms, then every 0.5 ms, and the end"
    );
    for k in 0..frames {
        let name = format!("frames/frame_{k:06}.vtu");
        assert_eq!(read(&alone.join(&name)), read(&point.join(&name)), "{name}");
    }
}

#[test]
fn a_killed_sweep_resumes_to_the_same_table() {
    let d = tempfile::tempdir().unwrap();
    // Longer runs, checkpoints every millisecond of wall time.
    let text = SWEEP
        .replace("duration_s=0.004", "duration_s=0.04")
        .replace("duration_s=0.002", "duration_s=0.02")
        .replace("output_interval_s=0.001\"", "output_interval_s=0.01\"")
        .replace("output_interval_s=0.0005", "output_interval_s=0.005");
    let f = sweep_file(d.path(), &text);
    let whole = d.path().join("whole");
    ok(&sweep(&f, &whole, &["--jobs", "1"]));

    let out = d.path().join("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_magbeads"))
        .args([
            "sweep",
            f.to_str().unwrap(),
            "--quiet",
            "--jobs",
            "1",
            "--out",
        ])
        .arg(&out)
        .env("RAYON_NUM_THREADS", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Kill it once a run is complete and another has written a checkpoint.
    let start = Instant::now();
    let mid_run = |out: &Path| {
        let runs = out.join("runs");
        let entries: Vec<String> = std::fs::read_dir(&runs)
            .map(|d| {
                d.flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default();
        entries.iter().any(|e| !e.ends_with(".partial"))
            && entries
                .iter()
                .any(|e| e.ends_with(".partial") && runs.join(e).join("checkpoint.json").exists())
    };
    let mut killed_mid_run = false;
    while start.elapsed() < Duration::from_secs(120) {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if mid_run(&out) {
            child.kill().unwrap();
            killed_mid_run = true;
            // --jobs 1 runs one run at a time: one folder in progress.
            let partials: usize = ["runs", "shared"]
                .iter()
                .flat_map(|d| {
                    std::fs::read_dir(out.join(d))
                        .into_iter()
                        .flatten()
                        .flatten()
                })
                .filter(|e| e.file_name().to_string_lossy().ends_with(".partial"))
                .count();
            assert_eq!(partials, 1, "runs in progress at once with --jobs 1");
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    child.wait().unwrap();
    assert!(
        killed_mid_run,
        "the sweep ended before it could be killed half way"
    );
    assert!(!out.join("sweep.csv").exists());
    // Restarting without --resume is refused; with it, the table is the uninterrupted one.
    assert_eq!(sweep(&f, &out, &["--jobs", "1"]).status.code(), Some(2));
    ok(&sweep(&f, &out, &["--jobs", "2", "--resume"]));
    assert_eq!(read(&out.join("sweep.csv")), read(&whole.join("sweep.csv")));
}

#[test]
fn merged_shards_equal_the_whole_sweep() {
    let d = tempfile::tempdir().unwrap();
    let f = sweep_file(d.path(), SWEEP);
    let whole = d.path().join("whole");
    ok(&sweep(&f, &whole, &[]));
    let (s1, s2) = (d.path().join("s1"), d.path().join("s2"));
    ok(&sweep(&f, &s1, &["--shard", "1/2"]));
    ok(&sweep(&f, &s2, &["--shard", "2/2"]));
    let (n1, n2) = (
        read(&s1.join("sweep.csv")).lines().count() - 1,
        read(&s2.join("sweep.csv")).lines().count() - 1,
    );
    assert_eq!((n1, n2), (4, 4), "two units of two points each");
    let merged = d.path().join("merged");
    ok(&magbeads(
        &[
            "sweep",
            "--merge",
            s1.to_str().unwrap(),
            s2.to_str().unwrap(),
            "--out",
            merged.to_str().unwrap(),
        ],
        2,
    ));
    assert_eq!(
        read(&merged.join("sweep.csv")),
        read(&whole.join("sweep.csv"))
    );
}

/// A chip with a phase of arriving cells: 30 beads, then 2 ms with small coarse capsules
/// arriving at 2000/s.
const CHIP_WITH_CELLS: &str = r#"
[run]
bead_count = 30
box_y_m = [-15e-6, 15e-6]
output_interval_s = 0.001
[[cell_types]]
name = "small"
shape = "sphere"
diameter_m = 6e-6
spacing_m = 2e-6
law = "linear-quadratic"
ks_scale = 0.0
k1_N_per_m = 2.6e-3
[[run.phases]]
duration_s = 0.002
bias_T = [0.0, 0.0, 0.0]
[[run.phases]]
duration_s = 0.002
bias_T = [0.0, 0.0, 0.5]
inflow = [{ cell_type = "small", rate_per_s = 2000.0 }]
"#;

#[test]
fn a_sweep_with_inflow_tabulates_each_runs_cells_by_type() {
    // The columns of sweep.csv count what each run's cells.csv holds, with the Wilson interval
    // of the fraction, and the capture plot is drawn.
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("chip.toml"), CHIP_WITH_CELLS).unwrap();
    let f = sweep_file(
        d.path(),
        "scenario = \"chip.toml\"\n[[axes]]\nkey = \"run.phases[1].bias_T.2\"\nvalues = [0.0, 0.5]\n",
    );
    let out = d.path().join("out");
    ok(&sweep(&f, &out, &[]));
    let table = read(&out.join("sweep.csv"));
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no {name} in {header:?}"))
    };
    let (n, captured, lo, hi) = (
        col("small_n"),
        col("small_captured"),
        col("small_capture_ci95_lo"),
        col("small_capture_ci95_hi"),
    );
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let run = out.join("runs").join(cells[0]);
        let fates: Vec<String> = read(&run.join("cells.csv"))
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(5).unwrap().to_string())
            .collect();
        assert!(!fates.is_empty(), "cells arrived in run {}", cells[0]);
        assert_eq!(cells[n], fates.len().to_string());
        let caught = fates.iter().filter(|f| *f == "captured").count();
        assert_eq!(cells[captured], caught.to_string());
        let (lo, hi): (f64, f64) = (cells[lo].parse().unwrap(), cells[hi].parse().unwrap());
        let p = caught as f64 / fates.len() as f64;
        assert!(lo <= p && p <= hi && hi > lo, "{lo} {p} {hi}");
    }
    assert!(out.join("sweep_capture_axis0.png").exists());
}
