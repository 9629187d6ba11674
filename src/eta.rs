//! Time left of a run, from the simulated time per wall second of the recent past: the step of
//! a run grows by orders of magnitude (µs steps while the chains form, ms ones while the array
//! drifts), so the average since the start says nothing about the rest. No estimate until the
//! window spans a few wall seconds. While the rate still grows (the newer half of the window
//! more than a tenth faster than the older) any estimate is too long by the growth still to
//! come, by orders of magnitude while the chains form, so none is given: the rate is shown
//! instead. Nor is one given while it would exceed ten times the wall time run so far: a rate
//! that held still for a few seconds early in a run says little about the hours it promises.

use std::collections::VecDeque;

/// Wall seconds of the past that the rate is taken over.
const WINDOW_S: f64 = 20.0;
/// Wall seconds of samples needed before an estimate is shown.
const MIN_SPAN_S: f64 = 3.0;
/// Largest ratio of an estimate to the wall time since the first sample at which it is shown.
const MAX_HORIZON: f64 = 10.0;
/// Largest ratio of the newer half's rate to the older half's at which an estimate is shown.
const MAX_GROWTH: f64 = 1.1;

/// What is known of the time left of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Left {
    /// Wall seconds left at the steady rate of the recent past.
    About(f64),
    /// The rate still grows: no estimate; the newest rate in simulated seconds per wall second.
    Rising(f64),
    /// Too early for the estimate the rate gives (more than ten times the time run so far):
    /// the recent rate in simulated seconds per wall second.
    Early(f64),
}

impl std::fmt::Display for Left {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Left::About(s) => write!(f, "ETA {}", human(s)),
            Left::Rising(rate) => write!(
                f,
                "ETA: not yet known, the rate still grows ({rate:.1e} s simulated per wall s)"
            ),
            Left::Early(rate) => {
                write!(f, "ETA: not yet known ({rate:.1e} s simulated per wall s)")
            }
        }
    }
}

/// Samples (wall s, simulated s) of the recent past.
#[derive(Clone, Debug, Default)]
pub struct Eta {
    samples: VecDeque<(f64, f64)>,
    /// Wall time of the first sample, s.
    first_wall_s: Option<f64>,
}

impl Eta {
    /// Records that the run reached simulated time `sim_s` at wall time `wall_s` (both s), and
    /// returns the wall seconds left to `total_s` at the recent rate, or the rate while it
    /// still grows, if it means something yet (samples over at least 3 s, and the simulated
    /// time moved).
    pub fn update(&mut self, wall_s: f64, sim_s: f64, total_s: f64) -> Option<Left> {
        self.samples.push_back((wall_s, sim_s));
        let since = wall_s - *self.first_wall_s.get_or_insert(wall_s);
        while self
            .samples
            .front()
            .is_some_and(|&(w, _)| wall_s - w > WINDOW_S)
            && self.samples.len() > 2
        {
            self.samples.pop_front();
        }
        let &(w0, t0) = self.samples.front()?;
        let (span, advanced) = (wall_s - w0, sim_s - t0);
        if span < MIN_SPAN_S || advanced <= 0.0 {
            return None;
        }
        let rest = (total_s - sim_s).max(0.0);
        let rate = advanced / span;
        match self.halves() {
            Some((older, newer)) if newer > MAX_GROWTH * older => Some(Left::Rising(newer)),
            _ if rest / rate > MAX_HORIZON * since => Some(Left::Early(rate)),
            _ => Some(Left::About(rest / rate)),
        }
    }

    /// The simulated time per wall second of the older and the newer half of the window,
    /// when the newer half has advanced.
    fn halves(&self) -> Option<(f64, f64)> {
        let (&(w0, t0), &(w1, t1)) = (self.samples.front()?, self.samples.back()?);
        let mid = 0.5 * (w0 + w1);
        let &(wm, tm) = self.samples.iter().find(|(w, _)| *w >= mid)?;
        let older = (tm - t0) / (wm - w0).max(1e-9);
        let newer = (t1 - tm) / (w1 - wm).max(1e-9);
        (newer > 0.0).then_some((older, newer))
    }
}

/// A duration of `s` seconds as a person reads it: "45 s", "12 min", "3.2 h".
pub fn human(s: f64) -> String {
    if s < 90.0 {
        format!("{s:.0} s")
    } else if s < 5400.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_estimate_before_it_means_something() {
        let mut eta = Eta::default();
        assert_eq!(eta.update(0.0, 0.0, 3.5), None);
        assert_eq!(
            eta.update(1.0, 0.0, 3.5),
            None,
            "one wall second is too little"
        );
        assert_eq!(eta.update(4.0, 0.0, 3.5), None, "nothing moved");
        assert!(
            matches!(eta.update(5.0, 1e-3, 3.5), Some(Left::Rising(_))),
            "the rate jumped from nothing: it still grows"
        );
    }

    #[test]
    fn no_estimate_while_the_rate_still_grows() {
        // The rate growing by 10 % or by 100 % per wall second (chains forming): an estimate
        // from the recent rate would be too long by far, so none is shown, only the rate; once
        // the rate is steady, an estimate is.
        for growth in [1.1, 2.0] {
            let mut eta = Eta::default();
            let (mut sim, mut rate, total) = (0.0, 1e-6, 200.0);
            for k in 0..=200 {
                sim += rate;
                match eta.update(k as f64, sim, total) {
                    None => assert!(k < 3, "nothing at {k} s"),
                    Some(Left::Rising(r)) => assert!(r <= rate * (1.0 + 1e-12), "{r} > {rate}"),
                    Some(other) => panic!("{other:?} at {k} s, growing ×{growth} a second"),
                }
                if sim > 0.5 * total {
                    break;
                }
                rate *= growth;
            }
            let (mut last, end) = (None, sim + 1000.0 * rate);
            for k in 201..=240 {
                sim += rate;
                last = eta.update(k as f64, sim, end);
            }
            let Some(Left::About(left)) = last else {
                panic!("{last:?}")
            };
            assert!((left - (end - sim) / rate).abs() < 1e-6 * left, "{left}");
        }
    }

    #[test]
    fn the_estimate_follows_the_recent_rate_not_the_average() {
        // A slow start (1 ms of simulated time in 60 s), then 0.05 s per wall second: the rest
        // of a 3.5 s run after 40 s more takes 30 s, where the average since the start says
        // 1.5 min.
        let mut eta = Eta::default();
        for k in 0..=60 {
            eta.update(k as f64, 1e-3 * k as f64 / 60.0, 3.5);
        }
        let mut last = None;
        for k in 1..=40 {
            last = eta.update(60.0 + k as f64, 1e-3 + 0.05 * k as f64, 3.5);
        }
        let expect: f64 = (3.5 - (1e-3 + 2.0)) / 0.05;
        assert!(
            matches!(last, Some(Left::About(l)) if (l - expect).abs() < 1e-9),
            "{last:?} vs {expect}"
        );
        let mut steady = Eta::default();
        for k in 0..=10 {
            last = steady.update(k as f64, 0.1 * k as f64, 3.5);
        }
        assert!(
            matches!(last, Some(Left::About(l)) if (l - 25.0).abs() < 1e-9),
            "{last:?}"
        );
    }

    #[test]
    fn no_estimate_of_hours_from_the_first_seconds() {
        // A steady 1e-5 s per wall second for 5 s of a 20 s run: 2e6 s to go at that rate,
        // which the first seconds of a run cannot promise.
        let mut eta = Eta::default();
        let mut last = None;
        for k in 0..=5 {
            last = eta.update(k as f64, 1e-5 * k as f64, 20.0);
        }
        assert!(
            matches!(last, Some(Left::Early(r)) if (r - 1e-5).abs() < 1e-12),
            "{last:?}"
        );
        assert_eq!(
            Left::Early(1e-5).to_string(),
            "ETA: not yet known (1.0e-5 s simulated per wall s)"
        );
    }

    #[test]
    fn durations_read_as_a_person_writes_them() {
        assert_eq!(human(14.2), "14 s");
        assert_eq!(human(157.0), "3 min");
        assert_eq!(human(9000.0), "2.5 h");
        assert_eq!(Left::About(14.2).to_string(), "ETA 14 s");
        assert_eq!(
            Left::Rising(2e-5).to_string(),
            "ETA: not yet known, the rate still grows (2.0e-5 s simulated per wall s)"
        );
    }
}
