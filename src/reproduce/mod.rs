//! `magbeads reproduce`: runs the paper's studies (the shipped sweep files of `studies/`, the
//! equilibrium and the stretch test) and writes a self-contained HTML report and a Markdown
//! one with the paper's claims beside magbeads' numbers.

pub mod claims;
pub mod report;
pub mod studies;

use crate::cli::ReproduceArgs;
use crate::input::bad;
use crate::output::OutDir;
use magbeads_core::scenario::Scenario;
use report::{Header, Section};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::time::Instant;
use studies::Runner;

/// Size of the studies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// The shipped study files (`studies/*.toml`).
    Full,
    /// `studies/quick/*.toml`: fewer seeds, coarser axes, shorter phases.
    Quick,
    /// The quick files cut to a few beads and milliseconds (tests of the report itself).
    Smoke,
}

/// The shipped sweep files: (name, full, quick).
const STUDIES: [(&str, &str, &str); 4] = [
    (
        "timeline",
        include_str!("../../studies/timeline.toml"),
        include_str!("../../studies/quick/timeline.toml"),
    ),
    (
        "gap_vs_bias",
        include_str!("../../studies/gap_vs_bias.toml"),
        include_str!("../../studies/quick/gap_vs_bias.toml"),
    ),
    (
        "density",
        include_str!("../../studies/density.toml"),
        include_str!("../../studies/quick/density.toml"),
    ),
    (
        "filter",
        include_str!("../../studies/filter.toml"),
        include_str!("../../studies/quick/filter.toml"),
    ),
];

/// The scenario files the sweep files name, written beside them: (name, full, quick; the smoke
/// level takes the quick one).
const SCENARIOS: [(&str, &str, &str); 1] = [(
    "filter_chip",
    include_str!("../../studies/filter_chip.toml"),
    include_str!("../../studies/quick/filter_chip.toml"),
)];

/// Edits that cut a quick study to a smoke test: few beads, a short box, milliseconds.
fn smoke_edits(name: &str) -> Vec<String> {
    let mut e = vec![
        "run.box_y_m=[-12e-6, 12e-6]".to_string(),
        "run.checkpoint_interval_s=1.0".to_string(),
    ];
    if name == "timeline" {
        e.push("run.phases=[{ duration_s = 0.001, bias_T = [0.0, 0.0, 0.0], output_interval_s = 0.0001 }, { duration_s = 0.003, bias_T = [0.0, 0.0, 0.0], output_interval_s = 0.001 }, { duration_s = 0.002, bias_T = [0.0, 0.0, 0.5], output_interval_s = 0.0005 }]".into());
    } else {
        e.extend([
            "run.phases[0].duration_s=0.004".into(),
            "run.phases[0].output_interval_s=0.001".into(),
            "run.phases[1].duration_s=0.002".into(),
            "run.phases[1].output_interval_s=0.0005".into(),
        ]);
    }
    if name == "density" {
        e.push("run.box_y_m=[-8e-6, 8e-6]".into());
    }
    if name == "filter" {
        e.extend([
            "run.phases[2].duration_s=0.002".into(),
            "run.phases[2].output_interval_s=0.0005".into(),
            "run.phases[3].duration_s=0.002".into(),
            "run.phases[3].output_interval_s=0.0005".into(),
        ]);
    }
    e
}

/// The text of study `name` at `level`.
fn study_text(name: &str, full: &str, quick: &str, level: Level) -> anyhow::Result<String> {
    Ok(match level {
        Level::Full => full.to_string(),
        Level::Quick => quick.to_string(),
        Level::Smoke => {
            let mut doc: toml_edit::DocumentMut = quick.parse()?;
            let set = doc["set"]
                .as_array_mut()
                .ok_or_else(|| anyhow::anyhow!("studies/quick/{name}.toml: no set list"))?;
            for e in smoke_edits(name) {
                set.push(e);
            }
            format!(
                "# Smoke test of studies/quick/{name}.toml (magbeads reproduce --smoke).\n{doc}"
            )
        }
    })
}

/// SHA-256 (hex) of `text`.
fn sha256(text: &str) -> String {
    Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The file of a report folder that names its level (`full`, `quick`, `smoke`).
const LEVEL_FILE: &str = "report_level.txt";

fn level_name(level: Level) -> String {
    format!("{level:?}").to_lowercase()
}

/// Refuses to resume the report in `root` at another level than it was started with: its
/// finished studies would be taken as done and relabelled.
fn check_level(root: &Path, level: Level, resume: bool) -> anyhow::Result<()> {
    let Ok(found) = std::fs::read_to_string(root.join(LEVEL_FILE)) else {
        return Ok(());
    };
    let (found, wanted) = (found.trim().to_string(), level_name(level));
    if resume && found != wanted {
        let flag = |l: &str| {
            if l == "full" {
                String::new()
            } else {
                format!(" --{l}")
            }
        };
        return Err(bad(format!(
            "--resume: {} holds a {found} report, not a {wanted} one: resume it with `magbeads reproduce{} --resume`, or choose another --out",
            root.display(),
            flag(&found)
        )));
    }
    Ok(())
}

/// The wall time of each study over every session of a report (`DIR/wall_times.json`), so that
/// a resumed report gives the time its finished studies took when they ran.
struct WallTimes(std::collections::BTreeMap<String, f64>);

impl WallTimes {
    const FILE: &'static str = "wall_times.json";

    /// The times recorded in `root` (none for a new report or an unreadable file).
    fn read(root: &Path) -> WallTimes {
        let text = std::fs::read_to_string(root.join(Self::FILE)).unwrap_or_default();
        let times: std::collections::BTreeMap<String, f64> =
            serde_json::from_str(&text).unwrap_or_default();
        WallTimes(
            times
                .into_iter()
                .filter(|(_, s)| s.is_finite() && *s >= 0.0)
                .collect(),
        )
    }

    /// Adds `seconds` of this session to study `name`; its time over every session, s.
    fn add(&mut self, name: &str, seconds: f64) -> f64 {
        let total = self.0.entry(name.to_string()).or_insert(0.0);
        *total += seconds;
        *total
    }

    fn write(&self, out: &OutDir) -> anyhow::Result<()> {
        out.write(
            Self::FILE,
            serde_json::to_string_pretty(&self.0)?.as_bytes(),
        )
    }
}

/// Writes the sweep files of `level` and the scenario files they name into `root/studies/`;
/// the sweep files' paths, in the order of `STUDIES`.
fn write_study_files(out: &OutDir, root: &Path, level: Level) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(root.join("studies"))
        .map_err(|e| bad(format!("--out: cannot create studies/: {e}")))?;
    let mut files = Vec::new();
    for (name, full, quick) in STUDIES {
        let text = study_text(name, full, quick, level)?;
        out.write(&format!("studies/{name}.toml"), text.as_bytes())?;
        files.push(root.join("studies").join(format!("{name}.toml")));
    }
    for (name, full, quick) in SCENARIOS {
        let text = if level == Level::Full { full } else { quick };
        out.write(&format!("studies/{name}.toml"), text.as_bytes())?;
    }
    Ok(files)
}

/// Runs the subcommand.
pub fn run(a: &ReproduceArgs) -> anyhow::Result<()> {
    let level = match (a.quick, a.smoke) {
        (_, true) => Level::Smoke,
        (true, _) => Level::Quick,
        _ => Level::Full,
    };
    let root: PathBuf = a.out.clone().unwrap_or_else(|| PathBuf::from("report"));
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = a.jobs.unwrap_or(cores);
    if jobs == 0 || jobs > 4096 {
        return Err(bad(format!("--jobs: must be 1 to 4096, got {jobs}")));
    }
    if crate::output::is_nonempty_dir(&root) && !a.resume {
        return Err(bad(format!(
            "{} is not empty: continue a stopped report there with --resume (finished studies are kept), or choose another --out",
            root.display()
        )));
    }
    check_level(&root, level, a.resume)?;
    let out = OutDir::create(&root)?;
    out.write(LEVEL_FILE, level_name(level).as_bytes())?;
    let files = write_study_files(&out, &root, level)?;
    crate::run_cmd::catch_interrupt();
    let runner = Runner {
        root: root.clone(),
        jobs,
        quiet: a.quiet,
        level,
    };
    let mut sections: Vec<Section> = Vec::new();
    let mut walls = WallTimes::read(&root);
    let mut timed = |name: &str, f: &dyn Fn() -> anyhow::Result<Section>| -> anyhow::Result<()> {
        if !a.quiet {
            eprintln!("reproduce: {name} …");
        }
        let t = Instant::now();
        let mut s = f()?;
        s.wall_s = walls.add(name, t.elapsed().as_secs_f64());
        walls.write(&out)?;
        if !a.quiet {
            eprintln!("reproduce: {name} done in {:.0} s", s.wall_s);
        }
        sections.push(s);
        Ok(())
    };
    let file = |k: usize| -> &Path { &files[k] };
    timed("equilibrium", &|| studies::equilibrium(&runner))?;
    timed("timeline", &|| studies::timeline(&runner, &out, file(0)))?;
    timed("gap against bias", &|| {
        studies::gap_vs_bias(&runner, &out, file(1))
    })?;
    timed("bead density", &|| studies::density(&runner, &out, file(2)))?;
    timed("blood cell", &|| studies::blood_cell(&runner))?;
    timed("filter", &|| studies::filter(&runner, file(3)))?;
    timed("hydrodynamics", &|| studies::hydrodynamics(&runner))?;
    let header = Header {
        level: level_name(level),
        scenario_hash: sha256(&Scenario::default().to_toml()),
        cores,
        wall_s: sections.iter().map(|s| s.wall_s).sum(),
        resumed: a.resume,
    };
    report::write(&out, &root, &header, &sections)?;
    let (agree, disagree, unchecked) = claims::tally(sections.iter().flat_map(|s| &s.claims));
    if !a.quiet {
        eprintln!(
            "done in {:.0} s: {agree} claims agree, {disagree} disagree, {unchecked} not checked; open {}",
            header.wall_s,
            root.join("index.html").display()
        );
    }
    Ok(())
}
