//! The results of a sweep as read back: the plan stored in its folder and one row per point
//! read from the run folders (what `results` writes out).

use crate::input::bad;
use crate::sweep::spec::{Sweep, Unit};
use magbeads_core::analysis::Observables;
use magbeads_core::numbers::tidy;
use magbeads_core::response::{array_held, settle_time};
use magbeads_core::scenario::Scenario;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// File of the plan in a sweep folder.
pub const PLAN: &str = "plan.json";
/// Layout version of [`PLAN`].
const PLAN_FORMAT: u32 = 1;
/// Band of the settle time: within this fraction of the final change.
pub const SETTLE_FRACTION: f64 = 0.1;

/// One axis of a stored plan.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct AxisPlan {
    /// Dotted scenario key.
    pub key: String,
    /// Its values.
    pub values: Vec<toml::Value>,
}

/// One point of a stored plan.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct PointPlan {
    /// Name of the run folder (`runs/NAME`).
    pub run: String,
    /// Position in the whole sweep.
    pub index: usize,
    /// Index into each axis's values.
    pub coords: Vec<usize>,
    /// Seed repeat (0-based).
    pub repeat: usize,
    /// The scenario's seed.
    pub seed: u64,
}

/// What a sweep folder holds: the resolved sweep's identity and this folder's points.
#[derive(Serialize, Deserialize, Clone, Debug)]
pub struct Plan {
    /// Layout of this file.
    pub format: u32,
    /// SHA-256 of the resolved sweep (the magbeads version and every point's scenario).
    pub sweep_hash: String,
    /// Version of magbeads that planned it.
    pub magbeads_version: String,
    /// The sweep file as given.
    pub sweep_file: String,
    /// The axes.
    pub axes: Vec<AxisPlan>,
    /// Seed repeats.
    pub seeds: usize,
    /// Points of the whole sweep.
    pub total_points: usize,
    /// `[K, N]` of a shard, `None` for the whole sweep.
    pub shard: Option<[usize; 2]>,
    /// Whether points branch from shared first phases.
    pub branch: bool,
    /// The points of this folder.
    pub points: Vec<PointPlan>,
}

impl Plan {
    /// The plan of `units` of `sweep` (a shard's or all).
    pub fn of(sweep: &Sweep, units: &[Unit], shard: Option<(usize, usize)>, branch: bool) -> Plan {
        let mut idx: Vec<usize> = units.iter().flat_map(|u| u.points.clone()).collect();
        idx.sort_unstable();
        Plan {
            format: PLAN_FORMAT,
            sweep_hash: sweep.hash.clone(),
            magbeads_version: env!("CARGO_PKG_VERSION").into(),
            sweep_file: sweep.file.display().to_string(),
            axes: sweep
                .axes
                .iter()
                .map(|a| AxisPlan {
                    key: a.key.clone(),
                    values: a.values.clone(),
                })
                .collect(),
            seeds: sweep.seeds,
            total_points: sweep.points.len(),
            shard: shard.map(|(k, n)| [k, n]),
            branch,
            points: idx
                .into_iter()
                .map(|i| {
                    let p = &sweep.points[i];
                    PointPlan {
                        run: p.name(),
                        index: p.index,
                        coords: p.coords.clone(),
                        repeat: p.repeat,
                        seed: p.scenario.seed,
                    }
                })
                .collect(),
        }
    }

    /// Reads the plan of the sweep folder `dir`.
    pub fn read(dir: &Path) -> anyhow::Result<Plan> {
        let file = dir.join(PLAN);
        let text = std::fs::read_to_string(&file).map_err(|e| {
            bad(format!(
                "{}: no readable {PLAN} ({e}): not a magbeads sweep folder",
                dir.display()
            ))
        })?;
        let plan: Plan = serde_json::from_str(&text)
            .map_err(|e| bad(format!("{}: not a sweep plan: {e}", file.display())))?;
        if plan.format != PLAN_FORMAT {
            return Err(bad(format!(
                "{}: plan format {} (this magbeads reads {PLAN_FORMAT})",
                file.display(),
                plan.format
            )));
        }
        plan.check()
            .map_err(|(field, msg)| bad(format!("{}: {field}: {msg}", file.display())))?;
        Ok(plan)
    }

    /// Whether a plan read back can be indexed as its own code writes it: a SHA-256 hash, a
    /// shard K/N with 1 ≤ K ≤ N, and every point inside the sweep (its index below the
    /// total, a coordinate inside each axis, a repeat below the seeds, its folder named by its
    /// index). Names the field that is wrong.
    fn check(&self) -> Result<(), (String, String)> {
        let fail = |field: String, msg: String| Err((field, msg));
        let hex = |c: char| c.is_ascii_digit() || ('a'..='f').contains(&c);
        if self.sweep_hash.len() != 64 || !self.sweep_hash.chars().all(hex) {
            return fail("sweep_hash".into(), "not a SHA-256 (64 hex digits)".into());
        }
        if let Some([k, n]) = self.shard.filter(|[k, n]| !(1..=*n).contains(k)) {
            return fail(
                "shard".into(),
                format!("{k}/{n} is not a shard K/N with 1 <= K <= N"),
            );
        }
        for (i, p) in self.points.iter().enumerate() {
            let at = |f: &str| format!("points[{i}].{f}");
            if p.index >= self.total_points {
                return fail(
                    at("index"),
                    format!(
                        "{} is beyond the sweep's {} points",
                        p.index, self.total_points
                    ),
                );
            }
            if p.run != format!("{:05}", p.index) {
                return fail(
                    at("run"),
                    format!("{:?} is not the folder of point {}", p.run, p.index),
                );
            }
            if p.repeat >= self.seeds.max(1) {
                return fail(
                    at("repeat"),
                    format!("{} is beyond the sweep's {} seeds", p.repeat, self.seeds),
                );
            }
            if p.coords.len() != self.axes.len() {
                return fail(
                    at("coords"),
                    format!(
                        "{} coordinates for {} axes",
                        p.coords.len(),
                        self.axes.len()
                    ),
                );
            }
            for (k, (&c, axis)) in p.coords.iter().zip(&self.axes).enumerate() {
                if c >= axis.values.len() {
                    return fail(
                        at(&format!("coords[{k}]")),
                        format!(
                            "{c} is outside axis {k}, which has {} values",
                            axis.values.len()
                        ),
                    );
                }
            }
        }
        Ok(())
    }
}

/// The result of one point, read from its run folder.
#[derive(Serialize, Clone, Debug)]
pub struct Row {
    /// The point.
    #[serde(flatten)]
    pub point: PointPlan,
    /// `complete`, `failed` or `missing`.
    pub status: String,
    /// Why a run failed.
    pub reason: Option<String>,
    /// The last observables row (a complete run).
    #[serde(rename = "final")]
    pub last: Option<Observables>,
    /// That row as written in `observables.csv`.
    #[serde(skip)]
    pub last_csv: String,
    /// Mean gap at the start of the last phase (the bias step), m.
    pub gap_before_step_m: Option<f64>,
    /// How the last phase ended: the gap's settle time after the bias step and whether the
    /// array is held.
    #[serde(flatten)]
    pub end: PhaseEnd,
    /// The arriving cells by type and how many were captured (runs with inflow).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub capture: BTreeMap<String, Capture>,
    /// The run's folder.
    pub folder: String,
}

/// Band of "held": the mean bead speed over the last tenth of the last phase below this
/// fraction of the mean flow speed.
pub const HELD_FRACTION: f64 = 0.01;

/// How a run's last phase ended.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PhaseEnd {
    /// Time from the start of the last phase (the bias step) until the mean gap stays within
    /// 10 % of its change around its final value, s; `None` with `settle_note` saying why.
    pub settle_time_s: Option<f64>,
    /// Spacing of the frames where the gap settles (the settle time's resolution), s.
    pub settle_resolution_s: Option<f64>,
    /// Why there is no settle time ("no bias step", "not settled within the phase", …).
    pub settle_note: Option<String>,
    /// Whether the array is held at the end: the mean bead speed of every frame in the last
    /// tenth of the last phase below 1 % of the mean flow speed ([`HELD_FRACTION`]).
    pub array_held: Option<bool>,
    /// The largest mean bead speed of the frames in that last tenth, m/s.
    pub array_speed_m_per_s: Option<f64>,
}

impl PhaseEnd {
    /// The end of the last phase of the run of `s` in `dir` (from its `observables.csv`).
    pub fn of(s: &Scenario, dir: &Path) -> PhaseEnd {
        let ends = s.run.phase_ends();
        let last = ends.len() - 1;
        let start = if last > 0 { ends[last - 1] } else { 0.0 };
        let speeds = column_curve(dir, "mean_speed_m_per_s");
        // Without a flow nothing pushes the array: "held" has no meaning there.
        let flow = s.fluid.mean_velocity_m_per_s;
        let held = (flow > 0.0)
            .then(|| array_held(&speeds, (start, ends[last]), flow, HELD_FRACTION))
            .flatten();
        let phases = &s.run.phases;
        let bias_step = last > 0 && phases[last].bias_t != phases[last - 1].bias_t;
        let settle = if bias_step {
            settle_time(&gap_curve(dir), start, SETTLE_FRACTION).map_err(|e| e.to_string())
        } else {
            Err("no bias step".to_string())
        };
        PhaseEnd {
            settle_time_s: settle.as_ref().ok().map(|x| tidy(x.time_s)),
            settle_resolution_s: settle.as_ref().ok().map(|x| tidy(x.resolution_s)),
            settle_note: settle.err(),
            array_held: held.map(|h| h.0),
            array_speed_m_per_s: held.map(|h| h.1),
        }
    }
}

/// (time, mean gap) of each frame in a run's `observables.csv` with a defined gap.
pub fn gap_curve(dir: &Path) -> Vec<(f64, f64)> {
    column_curve(dir, "mean_gap_m")
}

/// (time, value) of column `name` of each frame in a run's `observables.csv` where defined.
pub fn column_curve(dir: &Path, name: &str) -> Vec<(f64, f64)> {
    let Ok(text) = std::fs::read_to_string(dir.join("observables.csv")) else {
        return Vec::new();
    };
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (Some(t), Some(g)) = (col("time_s"), col(name)) else {
        return Vec::new();
    };
    lines
        .filter_map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            Some((cells.get(t)?.parse().ok()?, cells.get(g)?.parse().ok()?))
        })
        .collect()
}

/// The `summary.json` of the run in `dir`, if it is there and JSON.
fn summary_of(dir: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// Status (`complete`, `failed`, `missing`) and reason of the run in `dir`.
pub fn status_of(dir: &Path) -> (String, Option<String>) {
    match summary_of(dir) {
        Some(s) => (
            s["status"].as_str().unwrap_or("missing").to_string(),
            s["reason"].as_str().map(str::to_string),
        ),
        None => ("missing".into(), None),
    }
}

/// The row of `point` from its run folder `dir`.
pub fn row_of(point: &PointPlan, dir: &Path) -> Row {
    let mut row = Row {
        point: point.clone(),
        status: "missing".into(),
        reason: None,
        last: None,
        last_csv: String::new(),
        gap_before_step_m: None,
        end: PhaseEnd::default(),
        capture: Default::default(),
        folder: dir.display().to_string(),
    };
    let Some(summary) = summary_of(dir) else {
        return row;
    };
    (row.status, row.reason) = status_of(dir);
    row.last = serde_json::from_value(summary["final"].clone()).ok();
    row.last_csv = row.last.as_ref().map(|o| o.csv_row()).unwrap_or_default();
    row.capture = capture_of(&summary);
    let scenario = summary["scenario_toml"]
        .as_str()
        .and_then(|t| magbeads_core::scenario::load(t, "summary.json", &[]).ok());
    let Some(s) = scenario else {
        return row;
    };
    if s.run.phases.len() >= 2 {
        let ends = s.run.phase_ends();
        let t_step = ends[ends.len() - 2];
        row.gap_before_step_m = gap_curve(dir)
            .iter()
            .find(|(t, _)| (t - t_step).abs() <= 1e-9 * t_step)
            .map(|p| p.1);
    }
    row.end = PhaseEnd::of(&s, dir);
    row
}

/// The cells of one type in one run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Capture {
    /// Cells that arrived.
    pub n: usize,
    /// Cells captured when the run ended.
    pub captured: usize,
    /// Cells whose centre went beyond the outflow plane.
    pub passed: usize,
}

impl Capture {
    /// Adds the counts of `other` (pooling runs or types).
    pub fn add(&mut self, other: &Capture) {
        self.n += other.n;
        self.captured += other.captured;
        self.passed += other.passed;
    }
}

/// The counts by cell type of a run's `summary.json` (empty without inflow).
pub fn capture_of(summary: &serde_json::Value) -> BTreeMap<String, Capture> {
    let Some(types) = summary["cells"]["by_type"].as_object() else {
        return BTreeMap::new();
    };
    let count = |v: &serde_json::Value, key: &str| v[key].as_u64().unwrap_or(0) as usize;
    types
        .iter()
        .map(|(name, v)| {
            let c = Capture {
                n: count(v, "n"),
                captured: count(v, "captured"),
                passed: count(v, "passed"),
            };
            (name.clone(), c)
        })
        .collect()
}
