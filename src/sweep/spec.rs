//! A sweep file: a base scenario with edits, axes over scenario keys and seed repeats, resolved
//! into its points (each a checked scenario) and a hash that names the resolved sweep.

use crate::input::{bad, read_text};
use magbeads_core::scenario::{self, Scenario, DEFAULT_TOML};
use serde::Deserialize;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// Most points a sweep may have.
pub const MAX_POINTS: usize = 100_000;

/// The file as written.
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    /// Base scenario file, relative to the sweep file ("" = the built-in default).
    #[serde(default)]
    scenario: String,
    /// Edits of the base, as `--set` takes them.
    #[serde(default)]
    set: Vec<String>,
    /// Repeats of every point with the seeds seed, seed + 1, …
    #[serde(default = "one")]
    seeds: usize,
    /// The axes; the points are their cartesian product (the first axis varies slowest).
    #[serde(default)]
    axes: Vec<AxisFile>,
}

fn one() -> usize {
    1
}

/// One axis as written: a key (or a list of keys set to the same value), and `values` or
/// `range = [start, stop, step]`.
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct AxisFile {
    key: OneOrMore,
    values: Option<Vec<toml::Value>>,
    range: Option<Vec<f64>>,
}

/// `key = "a.b"` or `key = ["a.b", "c.d"]`.
#[derive(Deserialize, Debug)]
#[serde(untagged)]
enum OneOrMore {
    One(String),
    More(Vec<String>),
}

/// One axis: a scenario key and its values.
#[derive(Clone, Debug)]
pub struct Axis {
    /// Dotted key as `--set` takes it (the first of a linked list: it names the axis).
    pub key: String,
    /// Further keys set to the same value at every point (e.g. the bias of two phases).
    pub linked: Vec<String>,
    /// Its values, in order.
    pub values: Vec<toml::Value>,
}

impl Axis {
    /// The `--set` edits of value `v` (one per key).
    fn edits(&self, v: &toml::Value) -> Vec<String> {
        std::iter::once(&self.key)
            .chain(&self.linked)
            .map(|k| format!("{k}={}", set_text(v)))
            .collect()
    }
}

/// One point of the sweep: a scenario with its axis values and seed.
#[derive(Clone, Debug)]
pub struct Point {
    /// Position in the sweep (0-based), also the name of its run folder.
    pub index: usize,
    /// Index into each axis's values.
    pub coords: Vec<usize>,
    /// Repeat number (0-based).
    pub repeat: usize,
    /// The resolved, checked scenario.
    pub scenario: Scenario,
}

impl Point {
    /// Name of the point's run folder.
    pub fn name(&self) -> String {
        format!("{:05}", self.index)
    }
}

/// A resolved sweep.
#[derive(Debug)]
pub struct Sweep {
    /// Where the sweep file is.
    pub file: PathBuf,
    /// The axes.
    pub axes: Vec<Axis>,
    /// Seed repeats per axis point.
    pub seeds: usize,
    /// Every point, in order.
    pub points: Vec<Point>,
    /// SHA-256 (hex) of the magbeads version and the resolved scenarios of all points.
    pub hash: String,
}

/// A TOML value as one `--set` value and one CSV cell (arrays as `a;b;c`).
pub fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Array(a) => a.iter().map(value_text).collect::<Vec<_>>().join(";"),
        other => other.to_string(),
    }
}

fn set_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Values of `range = [start, stop, step]`, stop included (within 1e-9 of a step).
fn range_values(r: &[f64]) -> Result<Vec<toml::Value>, String> {
    let [start, stop, step] = r else {
        return Err(format!(
            "range must be [start, stop, step], got {} numbers",
            r.len()
        ));
    };
    if !(start.is_finite() && stop.is_finite() && step.is_finite()) || *step <= 0.0 {
        return Err("range needs finite numbers and a step > 0".into());
    }
    if stop < start {
        return Err(format!("range: stop {stop} is below start {start}"));
    }
    let n = ((stop - start) / step + 1e-9).floor() + 1.0;
    if n > MAX_POINTS as f64 {
        return Err(format!("range gives {n:.0} values, more than {MAX_POINTS}"));
    }
    Ok((0..n as usize)
        .map(|k| toml::Value::Float(magbeads_core::numbers::tidy(start + k as f64 * step)))
        .collect())
}

/// Reads, resolves and checks a sweep file: every point's scenario is loaded and validated.
pub fn load(path: &Path) -> anyhow::Result<Sweep> {
    let text = read_text(path)?;
    let at = path.display().to_string();
    let file: SweepFile = toml::from_str(&text).map_err(|e| {
        let line = e.span().map(|s| text[..s.start].matches('\n').count() + 1);
        let msg = e.message().replace('\n', " ");
        bad(match line {
            Some(l) => format!("{at}:{l}: {msg}"),
            None => format!("{at}: {msg}"),
        })
    })?;
    if file.seeds == 0 || file.seeds > 1000 {
        return Err(bad(format!(
            "{at}: seeds: must be 1 to 1000, got {}",
            file.seeds
        )));
    }
    let base = BaseScenario::of(path, &file)?;
    let axes = file
        .axes
        .iter()
        .enumerate()
        .map(|(i, a)| axis_of(&at, i, a, &file, &base))
        .collect::<anyhow::Result<Vec<Axis>>>()?;
    let count = axes
        .iter()
        .try_fold(file.seeds, |n, a| n.checked_mul(a.values.len()))
        .filter(|&n| n <= MAX_POINTS)
        .ok_or_else(|| bad(format!("{at}: the sweep has more than {MAX_POINTS} points")))?;
    let mut points = Vec::with_capacity(count);
    let mut hasher = Sha256::new();
    hasher.update(env!("CARGO_PKG_VERSION").as_bytes());
    for index in 0..count {
        let point = point_of(&at, index, &axes, &file, &base)?;
        hasher.update(index.to_le_bytes());
        hasher.update(point.scenario.to_toml().as_bytes());
        points.push(point);
    }
    let hash = hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    Ok(Sweep {
        file: path.to_path_buf(),
        axes,
        seeds: file.seeds,
        points,
        hash,
    })
}

/// The scenario a sweep file starts from: its text, where it came from, and it resolved with
/// the file's `set`.
struct BaseScenario {
    text: String,
    origin: String,
    scenario: Scenario,
}

impl BaseScenario {
    /// The base of the sweep file `file` at `path`: its `scenario` (relative to the file) or
    /// the built-in default.
    fn of(path: &Path, file: &SweepFile) -> anyhow::Result<BaseScenario> {
        let at = path.display();
        let (text, origin) = if file.scenario.is_empty() {
            (
                DEFAULT_TOML.to_string(),
                "built-in default scenario".to_string(),
            )
        } else {
            let p = path.parent().unwrap_or(Path::new(".")).join(&file.scenario);
            (
                read_text(&p).map_err(|e| bad(format!("{at}: scenario: {e:#}")))?,
                p.display().to_string(),
            )
        };
        let scenario = scenario::load(&text, &origin, &file.set)
            .map_err(|e| bad(format!("{at}: set: {e}")))?;
        Ok(BaseScenario {
            text,
            origin,
            scenario,
        })
    }

    /// The base with `edits` applied.
    fn with(&self, edits: &[String]) -> Result<Scenario, scenario::ScenarioError> {
        scenario::load(&self.text, &self.origin, edits)
    }
}

/// Axis `i` of the file (`at` names it): its values, each checked on the base alone, so that
/// an unknown key or a bad value is named by its axis.
fn axis_of(
    at: &str,
    i: usize,
    a: &AxisFile,
    file: &SweepFile,
    base: &BaseScenario,
) -> anyhow::Result<Axis> {
    let keys = match &a.key {
        OneOrMore::One(k) => vec![k.clone()],
        OneOrMore::More(k) => k.clone(),
    };
    let name = format!("{at}: axes[{i}] (key = \"{}\")", keys.join("\", \""));
    let values = match (&a.values, &a.range) {
        (Some(v), None) => v.clone(),
        (None, Some(r)) => range_values(r).map_err(|e| bad(format!("{name}: {e}")))?,
        _ => return Err(bad(format!("{name}: give exactly one of values or range"))),
    };
    if values.is_empty() {
        return Err(bad(format!("{name}: the axis has no values")));
    }
    if keys.is_empty()
        || keys
            .iter()
            .any(|k| k.trim().is_empty() || k.trim() == "seed")
    {
        return Err(bad(format!(
            "{name}: name a scenario key (the seed is swept by `seeds`)"
        )));
    }
    let axis = Axis {
        key: keys[0].clone(),
        linked: keys[1..].to_vec(),
        values,
    };
    for v in &axis.values {
        let mut edits = file.set.clone();
        edits.extend(axis.edits(v));
        base.with(&edits)
            .map_err(|e| bad(format!("{name}: value {}: {e}", set_text(v))))?;
    }
    Ok(axis)
}

/// Point `index` of the sweep: the seed varies fastest, then the last axis.
fn point_of(
    at: &str,
    index: usize,
    axes: &[Axis],
    file: &SweepFile,
    base: &BaseScenario,
) -> anyhow::Result<Point> {
    let mut rest = index / file.seeds;
    let repeat = index % file.seeds;
    let mut coords = vec![0; axes.len()];
    for (k, a) in axes.iter().enumerate().rev() {
        coords[k] = rest % a.values.len();
        rest /= a.values.len();
    }
    let mut edits = file.set.clone();
    for (a, &c) in axes.iter().zip(&coords) {
        edits.extend(a.edits(&a.values[c]));
    }
    edits.push(format!("seed={}", base.scenario.seed + repeat as u64));
    let scenario = base
        .with(&edits)
        .map_err(|e| bad(format!("{at}: point {index} ({}): {e}", edits.join(" "))))?;
    Ok(Point {
        index,
        coords,
        repeat,
        scenario,
    })
}

/// A work unit: points that run alone, or points that share their first phases and branch.
#[derive(Debug, Clone)]
pub struct Unit {
    /// The points (indices into the sweep's points).
    pub points: Vec<usize>,
    /// Number of leading phases all points share and run once (0: every point runs alone).
    pub shared_phases: usize,
}

/// Groups the points into work units: points whose scenarios agree in everything but the
/// phases after the first `k` share a run of those `k` phases (the largest such `k` below
/// every member's phase count). `branch = false` makes every point a unit of its own.
pub fn units(points: &[Point], branch: bool) -> Vec<Unit> {
    let key = |p: &Point| {
        let mut s = p.scenario.clone();
        s.run.phases.clear();
        s.to_toml()
    };
    let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
    for (i, p) in points.iter().enumerate() {
        let k = if branch { key(p) } else { format!("{i}") };
        match groups.iter_mut().find(|(g, _)| *g == k) {
            Some((_, members)) => members.push(i),
            None => groups.push((k, vec![i])),
        }
    }
    let mut out = Vec::new();
    for (_, members) in groups {
        let phases = |i: usize| &points[i].scenario.run.phases;
        let min_len = members.iter().map(|&i| phases(i).len()).min().unwrap_or(0);
        let first = phases(members[0]);
        let shared = (0..min_len.saturating_sub(1))
            .take_while(|&k| members.iter().all(|&i| phases(i)[k] == first[k]))
            .count();
        if members.len() > 1 && shared > 0 {
            out.push(Unit {
                points: members,
                shared_phases: shared,
            });
        } else {
            out.extend(members.into_iter().map(|i| Unit {
                points: vec![i],
                shared_phases: 0,
            }));
        }
    }
    out
}

/// Parses `K/N` (1 ≤ K ≤ N).
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (k, n) = s
        .split_once('/')
        .ok_or_else(|| format!("--shard {s}: expected K/N, e.g. 1/4"))?;
    let (k, n): (usize, usize) = match (k.trim().parse(), n.trim().parse()) {
        (Ok(k), Ok(n)) => (k, n),
        _ => return Err(format!("--shard {s}: K and N must be whole numbers")),
    };
    if n == 0 || k == 0 || k > n {
        return Err(format!("--shard {s}: need 1 <= K <= N"));
    }
    Ok((k, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, text: &str) -> PathBuf {
        let p = dir.join("s.toml");
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn product_order_seeds_and_ranges() {
        let d = tempfile::tempdir().unwrap();
        let p = write(
            d.path(),
            "set = [\"run.bead_count=10\"]\nseeds = 2\n[[axes]]\nkey = \"beads.susceptibility\"\nvalues = [0.4, 0.8]\n[[axes]]\nkey = \"run.phases[1].bias_T\"\nvalues = [[0.0, 0.0, 0.25], [0.0, 0.0, 0.75]]\n[[axes]]\nkey = \"fluid.mean_velocity_m_per_s\"\nrange = [0.0001, 0.0003, 0.0001]\n",
        );
        let s = load(&p).unwrap();
        assert_eq!(s.points.len(), 2 * 2 * 2 * 3);
        let base_seed = Scenario::default().seed;
        let p7 = &s.points[7];
        // index 7 = repeat 1 of axis point 3 = (0, 1, 0).
        assert_eq!((p7.coords.clone(), p7.repeat), (vec![0, 1, 0], 1));
        assert_eq!(p7.scenario.seed, base_seed + 1);
        assert_eq!(p7.scenario.beads.susceptibility, 0.4);
        assert_eq!(p7.scenario.run.phases[1].bias_t, [0.0, 0.0, 0.75]);
        assert_eq!(p7.scenario.run.bead_count, 10);
        let last = s.points.last().unwrap();
        assert_eq!(last.scenario.beads.susceptibility, 0.8);
        assert!((last.scenario.fluid.mean_velocity_m_per_s - 3e-4).abs() < 1e-18);
        assert_eq!(value_text(&s.axes[1].values[0]), "0.0;0.0;0.25");
        // The hash names the resolved sweep: the same file gives it again, an edit changes it.
        assert_eq!(load(&p).unwrap().hash, s.hash);
        let q = write(
            d.path(),
            "set = [\"run.bead_count=11\"]\n[[axes]]\nkey = \"beads.susceptibility\"\nvalues = [0.4]\n",
        );
        assert_ne!(load(&q).unwrap().hash, s.hash);
    }

    #[test]
    fn points_that_differ_after_the_first_phase_branch() {
        let d = tempfile::tempdir().unwrap();
        let p = write(
            d.path(),
            "seeds = 2\n[[axes]]\nkey = \"beads.susceptibility\"\nvalues = [0.4, 0.8]\n[[axes]]\nkey = \"run.phases[1].bias_T.2\"\nvalues = [0.25, 0.5, 0.75]\n",
        );
        let s = load(&p).unwrap();
        let u = units(&s.points, true);
        // One unit per (chi, seed), each with the three biases, sharing phase 1.
        assert_eq!(u.len(), 4);
        assert!(u
            .iter()
            .all(|u| u.points.len() == 3 && u.shared_phases == 1));
        assert_eq!(u[0].points, vec![0, 2, 4]);
        assert_eq!(units(&s.points, false).len(), 12);
    }

    #[test]
    fn linked_keys_take_the_same_value_and_share_the_phases_before_them() {
        let d = tempfile::tempdir().unwrap();
        let phase = "[[run.phases]]\nduration_s = 0.5\nbias_T = [0.0, 0.0, 0.0]\n";
        std::fs::write(d.path().join("chip.toml"), phase.repeat(3)).unwrap();
        let p = write(
            d.path(),
            "scenario = \"chip.toml\"\n[[axes]]\nkey = [\"run.phases[1].bias_T.2\", \"run.phases[2].bias_T.2\"]\nvalues = [0.0, 0.5]\n",
        );
        let s = load(&p).unwrap();
        assert_eq!(s.points.len(), 2);
        for (point, b) in s.points.iter().zip([0.0, 0.5]) {
            let phases = &point.scenario.run.phases;
            assert_eq!((phases[1].bias_t[2], phases[2].bias_t[2]), (b, b));
        }
        assert_eq!(s.axes[0].key, "run.phases[1].bias_T.2");
        let u = units(&s.points, true);
        assert_eq!((u.len(), u[0].shared_phases), (1, 1));
        // A bad key in the list is named by its axis.
        let bad = write(
            d.path(),
            "scenario = \"chip.toml\"\n[[axes]]\nkey = [\"run.phases[1].bias_T.2\", \"run.phases[7].bias_T.2\"]\nvalues = [0.0]\n",
        );
        let e = load(&bad).unwrap_err().to_string();
        assert!(e.contains("axes[0]") && e.contains("phases[7]"), "{e}");
    }

    #[test]
    fn shard_syntax() {
        assert_eq!(parse_shard("2/3"), Ok((2, 3)));
        assert!(parse_shard("3/2").is_err());
        assert!(parse_shard("0/2").is_err());
        assert!(parse_shard("a/2").is_err());
        assert!(parse_shard("2").is_err());
    }
}
