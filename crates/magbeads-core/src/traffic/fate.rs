//! The fate of each cell when the run ends, from its track: *passed* (its centre went beyond
//! the outflow plane), *captured* (still in the channel, its centre slower than 1 % of the
//! mean flow over the last `capture_hold_s`, or held by at least one adhesive bond), or *in
//! array* (neither); and the stops on the way (stretches of at least `capture_hold_s` slower
//! than that).

use crate::dynamics::bodies::BodyRecord;
use serde::Serialize;

/// Speed below which a cell counts as stopped, as a fraction of the mean flow speed.
pub const STOPPED_FRACTION: f64 = 0.01;

/// What became of a cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Fate {
    /// Its centre went beyond the outflow plane.
    Passed,
    /// Held: slower than 1 % of the mean flow over the last hold of the run, or bound to a
    /// bead by at least one adhesive bond when it ended.
    Captured,
    /// Still on its way when the run ended.
    InArray,
}

impl Fate {
    /// Its number in outputs (frames, colours): 0 in the array, 1 captured, 2 passed.
    pub fn index(&self) -> i32 {
        match self {
            Fate::InArray => 0,
            Fate::Captured => 1,
            Fate::Passed => 2,
        }
    }

    /// Its name in outputs.
    pub fn name(&self) -> &'static str {
        match self {
            Fate::Passed => "passed",
            Fate::Captured => "captured",
            Fate::InArray => "in-array",
        }
    }
}

/// A stretch of a cell's track slower than [`STOPPED_FRACTION`] of the flow.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Stop {
    /// Where it stood (its centre at the start of the stop), m.
    pub at_m: [f64; 3],
    /// When the stop began, s.
    pub from_s: f64,
    /// How long it lasted (to the end of the run for a cell still stopped), s.
    pub duration_s: f64,
}

/// The fate of one cell and its stops.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CellFate {
    /// Passed, captured or in the array.
    pub fate: Fate,
    /// Its stops, in order.
    pub stops: Vec<Stop>,
}

/// The fate of the cell of `record` at the run's end `end_s` (s), with the mean flow speed
/// `flow` (m/s) and the hold `hold_s` (s).
pub fn fate_of(record: &BodyRecord, flow: f64, hold_s: f64, end_s: f64) -> CellFate {
    let slow = STOPPED_FRACTION * flow;
    let until = if record.present() {
        end_s
    } else {
        record.left_s.unwrap_or(end_s)
    };
    let stops = stops(&record.track, slow, hold_s, until);
    let fate = if !record.present() {
        Fate::Passed
    } else if record.bonds > 0 || held_to_the_end(&record.track, slow, hold_s, end_s) {
        Fate::Captured
    } else {
        Fate::InArray
    };
    CellFate { fate, stops }
}

/// Whether the track covers the last `hold` (s) before `end` (s) and stays within `slow·hold`
/// (m) of its last sample over it.
fn held_to_the_end(track: &[[f64; 4]], slow: f64, hold: f64, end: f64) -> bool {
    let Some(last) = track.last() else {
        return false;
    };
    let from = end - hold;
    let covered = track.first().is_some_and(|s| s[0] <= from + 1e-9 * hold);
    covered
        && last[0] >= end - 1e-9 * hold
        && track
            .iter()
            .filter(|s| s[0] >= from - 1e-9 * hold)
            .all(|s| distance(s, last) <= slow * hold)
}

/// The stretches of `track` between samples slower than `slow` (m/s) that last at least
/// `hold` (s); one that lasts to the track's end runs to `end` (s: the run's end for a cell
/// still there, its departure for one that left).
fn stops(track: &[[f64; 4]], slow: f64, hold: f64, end: f64) -> Vec<Stop> {
    let mut out = Vec::new();
    let mut start: Option<usize> = None;
    for k in 0..track.len() {
        let still = k + 1 < track.len() && {
            let (a, b) = (&track[k], &track[k + 1]);
            b[0] > a[0] && distance(a, b) <= slow * (b[0] - a[0])
        };
        match (still, start) {
            (true, None) => start = Some(k),
            (false, Some(s)) => {
                let until = if k + 1 == track.len() {
                    end.max(track[k][0])
                } else {
                    track[k][0]
                };
                if until - track[s][0] >= hold * (1.0 - 1e-9) {
                    out.push(Stop {
                        at_m: [track[s][1], track[s][2], track[s][3]],
                        from_s: track[s][0],
                        duration_s: until - track[s][0],
                    });
                }
                start = None;
            }
            _ => {}
        }
    }
    out
}

/// Distance between the centres of two samples, m.
fn distance(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    ((a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2) + (a[3] - b[3]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A record whose centre moves along y as `y(t)` sampled every 0.01 s from `t0` to `t1`.
    fn record(t0: f64, t1: f64, y: impl Fn(f64) -> f64, left: bool) -> BodyRecord {
        let n = ((t1 - t0) / 0.01).round() as usize;
        BodyRecord {
            id: 0,
            kind: "ctc".into(),
            first_id: 0,
            particles: 1,
            first_species: 0,
            species: 1,
            axis: [0.0, 1.0, 0.0],
            joined_s: t0,
            left_s: left.then_some(t1),
            track: (0..=n)
                .map(|k| {
                    let t = t0 + 0.01 * k as f64;
                    [t, 0.0, y(t), 0.0]
                })
                .collect(),
            contact: Default::default(),
            bonds: 0,
            bonds_formed: 0,
        }
    }

    const U: f64 = 460e-6;

    #[test]
    fn a_cell_that_stops_for_good_is_captured_and_one_still_moving_is_not() {
        // Moves at the flow speed until 0.3 s, then stands: captured, one stop from 0.3 s.
        let stuck = record(0.0, 1.0, |t| U * t.min(0.3), false);
        let f = fate_of(&stuck, U, 0.1, 1.0);
        assert_eq!(f.fate, Fate::Captured);
        assert_eq!(f.stops.len(), 1);
        assert!(
            (f.stops[0].from_s - 0.3).abs() < 1e-9 && (f.stops[0].duration_s - 0.7).abs() < 1e-9
        );
        // Creeping at 2 % of the flow: not captured, in the array.
        let creeping = record(0.0, 1.0, |t| 0.02 * U * t, false);
        assert_eq!(fate_of(&creeping, U, 0.1, 1.0).fate, Fate::InArray);
        // Stopped only over the last 0.05 s of a 0.1 s hold: in the array.
        let late = record(0.0, 1.0, |t| U * t.min(0.95), false);
        assert_eq!(fate_of(&late, U, 0.1, 1.0).fate, Fate::InArray);
        // Arrived 0.05 s before the end: too short a track to be judged captured.
        let new = record(0.95, 1.0, |_| 0.0, false);
        assert_eq!(fate_of(&new, U, 0.1, 1.0).fate, Fate::InArray);
    }

    #[test]
    fn a_cell_that_stopped_and_went_on_passed_with_its_stop() {
        // Held from 0.2 s to 0.5 s, then on, and out at 0.8 s.
        let y = |t: f64| U * (t.min(0.2) + (t - 0.5).max(0.0));
        let f = fate_of(&record(0.0, 0.8, y, true), U, 0.1, 1.0);
        assert_eq!(f.fate, Fate::Passed);
        assert_eq!(f.stops.len(), 1);
        assert!((f.stops[0].duration_s - 0.3).abs() < 1e-9, "{:?}", f.stops);
        assert!((f.stops[0].at_m[1] - 0.2 * U).abs() < 1e-12);
        // A pause shorter than the hold is not a stop.
        let y = |t: f64| U * (t.min(0.2) + (t - 0.25).max(0.0));
        assert!(fate_of(&record(0.0, 0.8, y, true), U, 0.1, 1.0)
            .stops
            .is_empty());
    }
}

/// The Wilson score interval at 95 % (z = 1.96) of a proportion of `k` in `n`: [lo, hi];
/// [0, 1] for n = 0.
pub fn wilson_interval(k: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let (z, n) = (1.96f64, n as f64);
    let p = k as f64 / n;
    let centre = p + z * z / (2.0 * n);
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    let d = 1.0 + z * z / n;
    [
        ((centre - half) / d).max(0.0),
        ((centre + half) / d).min(1.0),
    ]
}

/// The fates of the cells of one type.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct TypeCount {
    /// Cells of the type that arrived.
    pub n: usize,
    /// Of them, passed.
    pub passed: usize,
    /// Captured.
    pub captured: usize,
    /// In the array at the end.
    pub in_array: usize,
    /// captured / n (0 for none).
    pub capture_fraction: f64,
    /// Wilson 95 % interval of the capture fraction.
    pub capture_ci95: [f64; 2],
}

/// Counts of the fates by cell type (`kinds[k]` the type of the cell of `fates[k]`).
pub fn count_by_type(
    kinds: &[&str],
    fates: &[Fate],
) -> std::collections::BTreeMap<String, TypeCount> {
    let mut out: std::collections::BTreeMap<String, TypeCount> = Default::default();
    for (kind, fate) in kinds.iter().zip(fates) {
        let c = out.entry(kind.to_string()).or_default();
        c.n += 1;
        match fate {
            Fate::Passed => c.passed += 1,
            Fate::Captured => c.captured += 1,
            Fate::InArray => c.in_array += 1,
        }
    }
    for c in out.values_mut() {
        c.capture_fraction = c.captured as f64 / c.n.max(1) as f64;
        c.capture_ci95 = wilson_interval(c.captured, c.n);
    }
    out
}

#[cfg(test)]
mod count_tests {
    use super::*;

    #[test]
    fn the_wilson_interval_of_known_proportions() {
        // By hand from the formula (PHYSICS.md §10.5): 0 of 10 → [0, 0.2775]; 5 of 10 →
        // [0.2366, 0.7634]; 10 of 10 → [0.7225, 1].
        let near =
            |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-4 && (a[1] - b[1]).abs() < 1e-4;
        assert!(
            near(wilson_interval(0, 10), [0.0, 0.2775]),
            "{:?}",
            wilson_interval(0, 10)
        );
        assert!(near(wilson_interval(5, 10), [0.2366, 0.7634]));
        assert!(near(wilson_interval(10, 10), [0.7225, 1.0]));
        assert_eq!(wilson_interval(0, 0), [0.0, 1.0]);
    }

    #[test]
    fn fates_are_counted_by_type() {
        let c = count_by_type(
            &["ctc", "rbc", "ctc", "ctc"],
            &[Fate::Captured, Fate::Passed, Fate::InArray, Fate::Captured],
        );
        let ctc = &c["ctc"];
        assert_eq!(
            (ctc.n, ctc.captured, ctc.in_array, ctc.passed),
            (3, 2, 1, 0)
        );
        assert!((ctc.capture_fraction - 2.0 / 3.0).abs() < 1e-15);
        assert_eq!(c["rbc"].passed, 1);
    }
}
