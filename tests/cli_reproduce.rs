//! End to end: `magbeads reproduce --smoke` writes a report with every section, every figure
//! embedded and nothing fetched from the network; `magbeads design` answers and says when a
//! target is out of reach.

use std::process::Command;

fn magbeads(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_magbeads"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn the_smoke_report_has_every_section_and_figure() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("report");
    let o = magbeads(&[
        "reproduce",
        "--smoke",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for section in [
        "Single-bead equilibrium position",
        "Timeline: chaining, drift, bias step",
        "Gap against bias field and susceptibility",
        "Bead density",
        "Blood cell",
        "Filter (beyond the paper)",
        "Hydrodynamics (beyond the paper)",
    ] {
        assert!(
            html.contains(&format!("<h2>{section}</h2>")),
            "html: {section}"
        );
        assert!(md.contains(&format!("## {section}")), "md: {section}");
    }
    // The drag models side by side: a table of the held chain and of its y0 by case.
    assert!(md.contains("duct, brinkman") && md.contains("duct, rpy-slit"));
    assert!(md.contains("Equilibrium y0 of that chain"));
    for head in [
        "magbeads version",
        "scenario (built-in default) SHA-256",
        "cores",
        "wall time",
    ] {
        assert!(html.contains(head), "header: {head}");
    }
    // Every figure of the Markdown report is a file, and embedded in the HTML as a data URI.
    let figures: Vec<&str> = md
        .lines()
        .filter_map(|l| l.strip_prefix("!["))
        .filter_map(|l| l.rsplit_once("](")?.1.strip_suffix(')'))
        .collect();
    assert!(figures.len() >= 16, "{} figures", figures.len());
    for f in &figures {
        let meta = std::fs::metadata(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(meta.len() > 1000, "{f} is nearly empty");
    }
    let images = html.matches("<img ").count();
    assert_eq!(images, figures.len());
    assert_eq!(html.matches("src=\"data:image/png;base64,").count(), images);
    assert!(
        !html.contains("http"),
        "the report must not reference the network"
    );
    // The claims table has a verdict in each row.
    let rows = html.matches("<tr class=\"").count();
    assert!(rows >= 10, "{rows} claims");
    assert!(html.contains("<tr class=\"disagree\""));
    // The study files are beside the report.
    for s in [
        "timeline",
        "gap_vs_bias",
        "density",
        "filter",
        "filter_chip",
    ] {
        assert!(out.join(format!("studies/{s}.toml")).exists());
    }
    resume_keeps_the_finished_studies(&out);
}

/// A second report into the folder `out` of a finished one needs --resume, which keeps the
/// finished studies and the time each took.
fn resume_keeps_the_finished_studies(out: &std::path::Path) {
    let again = magbeads(&[
        "reproduce",
        "--smoke",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(again.status.code(), Some(2));
    let resumed = magbeads(&[
        "reproduce",
        "--smoke",
        "--quiet",
        "--resume",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(resumed.status.success());
    // The resumed report gives each study the time it took when it ran, not the instant of
    // reading its finished runs back.
    let times: std::collections::BTreeMap<String, f64> =
        serde_json::from_str(&std::fs::read_to_string(out.join("wall_times.json")).unwrap())
            .unwrap();
    let total: f64 = times.values().sum();
    assert!(times["gap against bias"] > 0.05, "{times:?}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains(&format!("all studies | {total:.0} s |")),
        "header of the resumed report: {}",
        &md[..md.find("## ").unwrap_or(0)]
    );
}

const TINY: [&str; 10] = [
    "--set",
    "run.bead_count=24",
    "--set",
    "run.phases[0].duration_s=0.004",
    "--set",
    "run.phases[1].duration_s=0.002",
    "--set",
    "run.output_interval_s=0.001",
    "--set",
    "run.box_y_m=[-15e-6, 15e-6]",
];

fn design(dir: &std::path::Path, target: &str) -> serde_json::Value {
    let mut args = vec![
        "design",
        "--target-gap",
        target,
        "--seeds",
        "2",
        "--bias",
        "0,0.5,1",
        "--iterations",
        "3",
        "--format",
        "json",
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend_from_slice(&TINY);
    let o = magbeads(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim()).unwrap()
}

#[test]
fn design_finds_a_bracketed_gap_and_names_an_unreachable_one() {
    let d = tempfile::tempdir().unwrap();
    // Half a millimetre is out of reach: the advice says which way to go.
    let far = design(d.path(), "5e-4");
    assert_eq!(far["reachable"], false);
    assert!(far["advice"].as_str().unwrap().contains("larger gaps need"));
    let gaps: Vec<f64> = far["evaluations"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|e| e["gap_m"].as_f64())
        .collect();
    assert_eq!(gaps.len(), 3, "{far}");
    let (lo, hi) = gaps
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), g| (a.min(*g), b.max(*g)));
    // The grid's gaps bracket their own midpoint, so that target is reachable.
    if hi - lo > 1e-8 {
        let mid = 0.5 * (lo + hi);
        let near = design(d.path(), &format!("{mid:e}"));
        assert_eq!(near["reachable"], true, "{near}");
        for key in ["target_gap_m", "bias_T", "gap_m", "gap_spread_m", "runs"] {
            assert!(!near[key].is_null(), "{key}: {near}");
        }
        // The answer is no farther from the target than the closest grid point.
        let best_grid = gaps
            .iter()
            .map(|g| (g - mid).abs())
            .fold(f64::MAX, f64::min);
        assert!((near["gap_m"].as_f64().unwrap() - mid).abs() <= best_grid + 1e-15);
    }
    // The first phases ran once per seed and are reused: two shared folders in all.
    let scen: Vec<_> = std::fs::read_dir(d.path()).unwrap().flatten().collect();
    assert_eq!(scen.len(), 1);
    let shared = std::fs::read_dir(scen[0].path().join("shared"))
        .unwrap()
        .count();
    assert_eq!(shared, 2);
}

/// Four beads far downstream, then 0.1 s in which small capsules arrive at 60/s, 32 µm
/// upstream of the outflow plane: the early ones pass.
const PASSING_CELLS: &str = "\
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
duration_s = 0.002
bias_T = [0.0, 0.0, 0.0]
[[run.phases]]
duration_s = 0.1
bias_T = [0.0, 0.0, 0.0]
inflow = [{ cell_type = \"small\", rate_per_s = 60 }]
";

#[test]
fn design_answers_the_filter_question_from_the_fates_of_its_runs_cells() {
    let d = tempfile::tempdir().unwrap();
    let scenario = d.path().join("chip.toml");
    std::fs::write(&scenario, PASSING_CELLS).unwrap();
    let out = d.path().join("designs");
    let ask = |extra: &[&str]| {
        let mut args = vec![
            "design",
            "--scenario",
            scenario.to_str().unwrap(),
            "--seeds",
            "2",
            "--bias",
            "0,1",
            "--format",
            "json",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        magbeads(&args)
    };
    let o = ask(&["--pass", "small:0.2", "--capture", "small:0.5"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim()).unwrap();
    // Nothing is captured where nothing stands in the way: the question cannot be met, and
    // the advice names the capture that failed everywhere.
    assert_eq!(v["reachable"], false, "{v}");
    assert!(
        v["advice"]
            .as_str()
            .unwrap()
            .contains("small is captured below 0.5"),
        "{v}"
    );
    assert_eq!(v["runs"], 4);
    let folder = std::path::PathBuf::from(v["folder"].as_str().unwrap());
    for e in v["evaluations"].as_array().unwrap() {
        let b = e["bias_T"].as_f64().unwrap();
        // The counts are those of the seeds' cells.csv, pooled.
        let (mut n, mut passed, mut captured) = (0, 0, 0);
        for k in 0..2 {
            let csv =
                std::fs::read_to_string(folder.join(format!("runs/bias{b:.6}_seed{k}/cells.csv")))
                    .unwrap();
            for line in csv.lines().skip(1) {
                n += 1;
                match line.split(',').nth(5).unwrap() {
                    "passed" => passed += 1,
                    "captured" => captured += 1,
                    _ => {}
                }
            }
        }
        let pass = &e["pass"]["small"];
        assert_eq!(pass["n"].as_u64(), Some(n), "{e}");
        assert_eq!(pass["passed"].as_u64(), Some(passed), "{e}");
        assert_eq!(
            e["capture"]["small"]["captured"].as_u64(),
            Some(captured),
            "{e}"
        );
        assert!(passed > 0, "early cells pass: {e}");
        let f = passed as f64 / n as f64;
        assert_eq!(pass["met"].as_bool(), Some(f >= 0.2), "{e}");
        let ci: Vec<f64> = serde_json::from_value(pass["ci95"].clone()).unwrap();
        assert!(ci[0] <= f && f <= ci[1], "{e}");
    }
    // A cell type the inflow does not carry, or a fraction outside (0, 1], exits 2 naming it,
    // before anything is run or written.
    let fresh = d.path().join("none");
    for (flag, text, words) in [
        ("--capture", "ctc:0.9", "has no cell type `ctc`"),
        ("--pass", "small:1.5", "--pass small:1.5"),
    ] {
        let o = magbeads(&[
            "design",
            "--scenario",
            scenario.to_str().unwrap(),
            flag,
            text,
            "--out",
            fresh.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&o.stderr).contains(words), "{o:?}");
        assert!(!fresh.exists());
    }
}
