//! The filter question of `magbeads design`: the bias at which the array captures at least a
//! given fraction of some cell types (`--capture ctc:0.9`) and lets at least a given fraction
//! of others pass (`--pass rbc:0.99`). A pure search over evaluations: the grid first, then
//! bisection between two neighbouring grid points that fail on different conditions (one
//! captures too little, the other holds back too much), until a bias meets them all or the
//! steps are spent. Fractions are per cell that arrived, pooled over seeds; a cell still in
//! the array when the run ends counts as neither captured nor passed.

use crate::input::bad;
use crate::sweep::table::Capture;
use magbeads_core::traffic::fate::wilson_interval;
use serde_json::json;
use std::collections::BTreeMap;
use std::path::Path;

/// What a condition asks of a cell type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Want {
    /// At least the fraction of its arrivals captured.
    Capture,
    /// At least the fraction of its arrivals passed.
    Pass,
}

/// One condition of the question: a cell type, what is wanted of it, and the fraction.
#[derive(Clone, Debug, PartialEq)]
pub struct Condition {
    /// The cell type's name (as in the inflow).
    pub kind: String,
    /// Captured or passed.
    pub want: Want,
    /// The least fraction of its arrivals, in (0, 1].
    pub target: f64,
}

impl Condition {
    /// Parses `TYPE:FRACTION` of the option `flag` (for the message).
    pub fn parse(text: &str, want: Want, flag: &str) -> anyhow::Result<Condition> {
        let (kind, fraction) = text.rsplit_once(':').ok_or_else(|| {
            bad(format!(
                "{flag} {text}: give TYPE:FRACTION, e.g. {flag} ctc:0.9"
            ))
        })?;
        let target: f64 = fraction
            .trim()
            .parse()
            .map_err(|_| bad(format!("{flag} {text}: `{fraction}` is not a number")))?;
        if kind.trim().is_empty() || !(target > 0.0 && target <= 1.0) {
            return Err(bad(format!(
                "{flag} {text}: the type must be named and the fraction lie in (0, 1]"
            )));
        }
        Ok(Condition {
            kind: kind.trim().to_string(),
            want,
            target,
        })
    }

    /// The cells of the type that did what is wanted, and those that arrived.
    fn counts(&self, tally: &BTreeMap<String, Capture>) -> (usize, usize) {
        let c = tally.get(&self.kind).copied().unwrap_or_default();
        let k = match self.want {
            Want::Capture => c.captured,
            Want::Pass => c.passed,
        };
        (k, c.n)
    }

    /// The fraction of the type's arrivals that did what is wanted (None when none arrived).
    pub fn fraction(&self, tally: &BTreeMap<String, Capture>) -> Option<f64> {
        let (k, n) = self.counts(tally);
        (n > 0).then(|| k as f64 / n as f64)
    }

    /// How far the fraction is above the target (negative: below; −1 when none arrived).
    fn margin(&self, tally: &BTreeMap<String, Capture>) -> f64 {
        self.fraction(tally).map_or(-1.0, |f| f - self.target)
    }

    /// The condition's counts, fraction and Wilson 95 % interval as JSON.
    pub fn json(&self, tally: &BTreeMap<String, Capture>) -> serde_json::Value {
        let (k, n) = self.counts(tally);
        let key = match self.want {
            Want::Capture => "captured",
            Want::Pass => "passed",
        };
        json!({
            "target": self.target,
            "fraction": self.fraction(tally),
            "ci95": wilson_interval(k, n),
            "n": n,
            key: k,
            "met": self.margin(tally) >= 0.0,
        })
    }
}

/// The counts by type pooled over the seeds' runs.
pub fn pooled(seeds: &[BTreeMap<String, Capture>]) -> BTreeMap<String, Capture> {
    let mut out: BTreeMap<String, Capture> = BTreeMap::new();
    for run in seeds {
        for (kind, c) in run {
            out.entry(kind.clone()).or_default().add(c);
        }
    }
    out
}

/// The outcome of a search over evaluations of type `T`.
#[derive(Clone, Debug)]
pub struct WindowSearch<T> {
    /// Every evaluation with its bias (T), sorted by bias.
    pub evaluated: Vec<(f64, T)>,
    /// Index into `evaluated` of the answer: the evaluation meeting every condition with the
    /// largest least margin, or, when none meets them all, the one closest to doing so.
    pub best: usize,
    /// Whether the answer meets every condition.
    pub reachable: bool,
}

/// The indices of the conditions that `tally` fails.
fn failing(conditions: &[Condition], tally: &BTreeMap<String, Capture>) -> Vec<usize> {
    (0..conditions.len())
        .filter(|&i| conditions[i].margin(tally) < 0.0)
        .collect()
}

/// The least margin of `tally` over the conditions.
fn least_margin(conditions: &[Condition], tally: &BTreeMap<String, Capture>) -> f64 {
    conditions
        .iter()
        .map(|c| c.margin(tally))
        .fold(f64::INFINITY, f64::min)
}

/// Searches a bias meeting every condition: `evaluate` at every point of `grid` (T,
/// increasing); when none meets them all, bisects (at most `iterations` steps) the first pair
/// of neighbouring grid points that fail on disjoint sets of conditions, keeping the half whose
/// ends still fail differently. `tally_of` gives an evaluation's counts by type, pooled. The
/// first error of `evaluate` is returned as it is.
pub fn find_window<T, E>(
    grid: &[f64],
    conditions: &[Condition],
    iterations: usize,
    mut evaluate: impl FnMut(f64) -> Result<T, E>,
    tally_of: impl Fn(&T) -> BTreeMap<String, Capture>,
) -> Result<WindowSearch<T>, E> {
    let mut evaluated: Vec<(f64, T)> = Vec::with_capacity(grid.len() + iterations);
    for &b in grid {
        evaluated.push((b, evaluate(b)?));
    }
    let fails = |e: &T| failing(conditions, &tally_of(e));
    let met = |e: &(f64, T)| fails(&e.1).is_empty();
    let split = |a: &[usize], b: &[usize]| {
        !a.is_empty() && !b.is_empty() && a.iter().all(|i| !b.contains(i))
    };
    if !evaluated.iter().any(met) {
        let bracket = evaluated.windows(2).find_map(|w| {
            let (f0, f1) = (fails(&w[0].1), fails(&w[1].1));
            split(&f0, &f1).then(|| ((w[0].0, f0), (w[1].0, f1)))
        });
        if let Some((mut lo, mut hi)) = bracket {
            for _ in 0..iterations {
                let b = 0.5 * (lo.0 + hi.0);
                let e = evaluate(b)?;
                let f = fails(&e);
                evaluated.push((b, e));
                if f.is_empty() {
                    break;
                } else if split(&f, &hi.1) {
                    lo = (b, f);
                } else if split(&lo.1, &f) {
                    hi = (b, f);
                } else {
                    break;
                }
            }
        }
    }
    evaluated.sort_by(|x, y| x.0.total_cmp(&y.0));
    let score = |i: usize| least_margin(conditions, &tally_of(&evaluated[i].1));
    let best = (0..evaluated.len())
        .max_by(|&i, &j| score(i).total_cmp(&score(j)).then(j.cmp(&i)))
        .unwrap_or(0);
    let reachable = !evaluated.is_empty() && met(&evaluated[best]);
    Ok(WindowSearch {
        evaluated,
        best,
        reachable,
    })
}

/// What to change when no bias met every condition: which conditions failed at every bias
/// of `tallies` (pooled counts in bias order, biases `biases`, T), or that they failed at
/// different biases.
pub fn advice(
    conditions: &[Condition],
    biases: &[f64],
    tallies: &[BTreeMap<String, Capture>],
) -> String {
    let always: Vec<&Condition> = conditions
        .iter()
        .filter(|c| tallies.iter().all(|t| c.margin(t) < 0.0))
        .collect();
    let range = format!(
        "[{}, {}] T",
        biases.first().copied().unwrap_or(0.0),
        biases.last().copied().unwrap_or(0.0)
    );
    let best_of = |c: &Condition| {
        let (i, f) = tallies
            .iter()
            .enumerate()
            .filter_map(|(i, t)| Some((i, c.fraction(t)?)))
            .fold(None, |best: Option<(usize, f64)>, x| match best {
                Some(b) if b.1 >= x.1 => Some(b),
                _ => Some(x),
            })?;
        Some(format!("at most {f:.3} (at {} T)", biases[i]))
    };
    let mut parts = Vec::new();
    for c in &always {
        let best = best_of(c).unwrap_or_else(|| "no cell of the type arrived".into());
        parts.push(match c.want {
            Want::Capture => format!(
                "{} is captured below {} at every bias in {range} ({best}): smaller gaps need a lower χ or a higher bead density; affinity capture needs more contact (a slower flow, a higher on-rate)",
                c.kind, c.target
            ),
            Want::Pass => format!(
                "{} passes below {} at every bias in {range} ({best}): larger gaps need a higher χ or a lower bead density; a longer last phase lets the cells still in the array leave",
                c.kind, c.target
            ),
        });
    }
    if parts.is_empty() {
        parts.push(format!(
            "each condition is met at some bias in {range} but never all at once: the array does not separate these types at this χ and density; change them, or the cells' adhesion"
        ));
    }
    parts.join("; ")
}

/// One evaluated bias as the answer shows it: the bias (T), the mean gap over seeds (m) and
/// the cells by type, pooled over seeds.
pub struct Point {
    /// The bias along z in the last phase, T.
    pub bias_t: f64,
    /// The mean gap between chains at the end, m.
    pub gap_m: Option<f64>,
    /// The cells by type, pooled over the seeds.
    pub tally: BTreeMap<String, Capture>,
}

/// What a filter design found: the conditions, every evaluated bias (in bias order), the
/// answer's index, whether it meets them all, the runs and the cache folder.
pub struct Answer<'a> {
    /// The `--capture` and `--pass` conditions.
    pub conditions: &'a [Condition],
    /// Every evaluated bias.
    pub points: &'a [Point],
    /// Index into `points` of the answer.
    pub best: usize,
    /// Whether the answer meets every condition.
    pub reachable: bool,
    /// Runs made or read (biases × seeds).
    pub runs: usize,
    /// The cache folder of the runs.
    pub folder: &'a Path,
}

impl Answer<'_> {
    /// The conditions of `want` at `p` as a JSON object by cell type.
    fn side(&self, p: &Point, want: Want) -> serde_json::Value {
        let map: serde_json::Map<String, serde_json::Value> = self
            .conditions
            .iter()
            .filter(|c| c.want == want)
            .map(|c| (c.kind.clone(), c.json(&p.tally)))
            .collect();
        serde_json::Value::Object(map)
    }

    fn advice(&self) -> String {
        let biases: Vec<f64> = self.points.iter().map(|p| p.bias_t).collect();
        let tallies: Vec<_> = self.points.iter().map(|p| p.tally.clone()).collect();
        advice(self.conditions, &biases, &tallies)
    }

    /// The answer and every evaluation as JSON: `{bias_T, capture, pass, runs, reachable,
    /// advice, …}`.
    pub fn json(&self) -> serde_json::Value {
        let best = self.points.get(self.best);
        let of = |want| best.map_or(json!({}), |p| self.side(p, want));
        json!({
            "bias_T": best.map(|p| p.bias_t),
            "gap_m": best.and_then(|p| p.gap_m),
            "capture": of(Want::Capture),
            "pass": of(Want::Pass),
            "runs": self.runs,
            "reachable": self.reachable,
            "advice": if self.reachable { serde_json::Value::Null } else { json!(self.advice()) },
            "folder": self.folder.display().to_string(),
            "evaluations": self.points.iter().map(|p| json!({
                "bias_T": p.bias_t,
                "gap_m": p.gap_m,
                "capture": self.side(p, Want::Capture),
                "pass": self.side(p, Want::Pass),
            })).collect::<Vec<_>>(),
        })
    }

    /// The column name of a condition: `TYPE_captured_fraction` or `TYPE_passed_fraction`.
    fn column(c: &Condition) -> String {
        match c.want {
            Want::Capture => format!("{}_captured", c.kind),
            Want::Pass => format!("{}_passed", c.kind),
        }
    }

    /// Every evaluation as a CSV row: bias, gap, and per condition the count, the arrivals and
    /// the fraction with its interval.
    pub fn print_csv(&self) {
        let mut header = "bias_T,gap_m".to_string();
        for c in self.conditions {
            let k = Self::column(c);
            header += &format!(",{k},{0}_n,{k}_fraction,{k}_ci95_lo,{k}_ci95_hi", c.kind);
        }
        println!("{header}");
        for p in self.points {
            let mut row = format!(
                "{:e},{}",
                p.bias_t,
                p.gap_m.map_or(String::new(), |g| format!("{g:e}"))
            );
            for c in self.conditions {
                let (k, n) = c.counts(&p.tally);
                let [lo, hi] = wilson_interval(k, n);
                let f = c
                    .fraction(&p.tally)
                    .map_or(String::new(), |f| format!("{f:e}"));
                row += &format!(",{k},{n},{f},{lo:e},{hi:e}");
            }
            println!("{row}");
        }
    }

    /// The evaluations and the answer as a table.
    pub fn print_table(&self) {
        let mut header = format!("{:>10} {:>10}", "bias_T", "gap_um");
        for c in self.conditions {
            header += &format!(" {:>22}", Self::column(c));
        }
        println!("{header}");
        for p in self.points {
            let gap = p.gap_m.map_or("-".into(), |g| format!("{:.2}", g * 1e6));
            let mut row = format!("{:>10.4} {gap:>10}", p.bias_t);
            for c in self.conditions {
                let (k, n) = c.counts(&p.tally);
                let mark = if c.margin(&p.tally) >= 0.0 {
                    ""
                } else {
                    " ✗"
                };
                row += &format!(" {:>22}", format!("{k}/{n}{mark}"));
            }
            println!("{row}");
        }
        let Some(best) = self.points.get(self.best) else {
            return;
        };
        let words: Vec<String> = self
            .conditions
            .iter()
            .map(|c| {
                let (k, n) = c.counts(&best.tally);
                let [lo, hi] = wilson_interval(k, n);
                format!(
                    "{} {k}/{n} (95 % interval {lo:.2}–{hi:.2}, wanted ≥ {})",
                    Self::column(c),
                    c.target
                )
            })
            .collect();
        if self.reachable {
            println!(
                "bias {:.4} T meets every condition: {}; {} runs in {}",
                best.bias_t,
                words.join(", "),
                self.runs,
                self.folder.display()
            );
        } else {
            println!(
                "no bias meets every condition; closest {:.4} T: {}. {}",
                best.bias_t,
                words.join(", "),
                self.advice()
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counts of 100 cells of `kind` with `captured` captured and the rest passed.
    fn tally(pairs: &[(&str, usize)]) -> BTreeMap<String, Capture> {
        pairs
            .iter()
            .map(|&(k, captured)| {
                let c = Capture {
                    n: 100,
                    captured,
                    passed: 100 - captured,
                };
                (k.to_string(), c)
            })
            .collect()
    }

    fn conditions() -> Vec<Condition> {
        vec![
            Condition::parse("ctc:0.9", Want::Capture, "--capture").unwrap(),
            Condition::parse("rbc:0.95", Want::Pass, "--pass").unwrap(),
        ]
    }

    /// A chip whose capture rises linearly with the bias: CTCs 0 % at 0 T to 100 % at
    /// `ctc_full` T, red cells from 0 % at `rbc_start` T to 100 % at `rbc_start` + 1 T.
    fn chip(ctc_full: f64, rbc_start: f64) -> impl Fn(f64) -> BTreeMap<String, Capture> {
        move |b: f64| {
            let pct = |x: f64| (100.0 * x.clamp(0.0, 1.0)).round() as usize;
            tally(&[("ctc", pct(b / ctc_full)), ("rbc", pct(b - rbc_start))])
        }
    }

    fn search(grid: &[f64], f: impl Fn(f64) -> BTreeMap<String, Capture>) -> WindowSearch<f64> {
        find_window(grid, &conditions(), 6, Ok::<_, ()>, |b| f(*b)).unwrap()
    }

    #[test]
    fn a_window_on_the_grid_is_found_without_refinement() {
        // CTCs ≥ 90 % from 0.45 T, red cells ≥ 95 % passed up to 0.75 T: 0.5 T meets both.
        let found = search(&[0.0, 0.5, 1.0], chip(0.5, 0.7));
        assert!(found.reachable);
        assert_eq!(found.evaluated.len(), 3);
        assert_eq!(found.evaluated[found.best].0, 0.5);
    }

    #[test]
    fn a_window_between_grid_points_is_found_by_bisection() {
        // CTCs ≥ 90 % from 0.54 T, red cells ≥ 95 % passed up to 0.65 T: the window
        // [0.54, 0.65] T lies between the grid points 0.5 (too few CTCs) and 1 (red cells
        // held); bisection goes 0.75 (red cells held), then 0.625 (inside).
        let found = search(&[0.0, 0.5, 1.0], chip(0.6, 0.6));
        assert!(found.reachable, "{:?}", found.evaluated);
        let b = found.evaluated[found.best].0;
        assert!((0.54..=0.65).contains(&b), "{b}");
        assert_eq!(found.evaluated.len(), 5);
    }

    #[test]
    fn conflicting_conditions_give_the_closest_bias_and_say_why() {
        // CTCs reach 90 % only from 0.9 T, red cells are held from 0.3 T: no bias meets both.
        let f = chip(1.0, 0.25);
        let found = search(&[0.0, 0.25, 0.5, 0.75, 1.0], &f);
        assert!(!found.reachable);
        let biases: Vec<f64> = found.evaluated.iter().map(|e| e.0).collect();
        let tallies: Vec<_> = biases.iter().map(|b| f(*b)).collect();
        let words = advice(&conditions(), &biases, &tallies);
        assert!(words.contains("never all at once"), "{words}");
        // The closest: the least shortfall over both conditions.
        let least = |b: f64| least_margin(&conditions(), &f(b));
        let best = found.evaluated[found.best].0;
        assert!(biases.iter().all(|&b| least(b) <= least(best)), "{best}");
    }

    #[test]
    fn a_condition_failed_everywhere_is_named_with_its_best_fraction() {
        let f = |_b: f64| tally(&[("ctc", 40), ("rbc", 0)]);
        let found = search(&[0.0, 1.0], f);
        assert!(!found.reachable);
        let words = advice(&conditions(), &[0.0, 1.0], &[f(0.0), f(1.0)]);
        assert!(words.contains("ctc is captured below 0.9"), "{words}");
        assert!(words.contains("at most 0.400"), "{words}");
        assert!(!words.contains("rbc"), "{words}");
    }

    #[test]
    fn conditions_are_parsed_or_refused_with_the_flag_named() {
        let c = Condition::parse("ctc18:0.5", Want::Capture, "--capture").unwrap();
        assert_eq!((c.kind.as_str(), c.target), ("ctc18", 0.5));
        for text in ["ctc", "ctc:x", ":0.5", "ctc:0", "ctc:1.5"] {
            let e = Condition::parse(text, Want::Pass, "--pass").unwrap_err();
            assert!(e.to_string().contains("--pass"), "{text}: {e}");
        }
    }

    #[test]
    fn seeds_are_pooled_by_type() {
        let p = pooled(&[tally(&[("ctc", 10)]), tally(&[("ctc", 30), ("rbc", 0)])]);
        assert_eq!(
            (p["ctc"].n, p["ctc"].captured, p["ctc"].passed),
            (200, 40, 160)
        );
        assert_eq!(p["rbc"].passed, 100);
    }
}
