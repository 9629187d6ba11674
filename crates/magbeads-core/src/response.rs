//! Response of an observable to a step (the bias step of a run's last phase): its settle time.

/// A settle time and how finely the samples resolve it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settled {
    /// From the step until the value stays in its band, s.
    pub time_s: f64,
    /// Spacing of the samples around the settling point: the settle time lies within this
    /// much before `time_s`, s.
    pub resolution_s: f64,
}

/// Why a response has no settle time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Unsettled {
    /// Fewer than two samples from the step on.
    #[error("fewer than two frames after the step")]
    TooFewSamples,
    /// The value did not change.
    #[error("the value did not change after the step")]
    NoChange,
    /// Only the last sample lies in the band: it may still be moving.
    #[error("not settled within the phase")]
    NotSettled,
}

/// The settle time of a sampled response: the time from the step at `t_step` until the
/// value enters, and stays in for every later sample, the band of ±`fraction` of its whole
/// change around its final value. The change runs from the sample at `t_step` to the last
/// sample. A response that stays in the band for less than a quarter of the time it took to
/// enter it, or whose only sample in the band is the last one, has not settled within the
/// samples (the phase's end is no settle time). Samples are (time s, value), in time
/// order; the resolution is their spacing where it settles.
pub fn settle_time(
    samples: &[(f64, f64)],
    t_step: f64,
    fraction: f64,
) -> Result<Settled, Unsettled> {
    let eps = 1e-12 * t_step.abs().max(1e-30);
    let after: Vec<(f64, f64)> = samples
        .iter()
        .copied()
        .filter(|(t, _)| *t >= t_step - eps)
        .collect();
    if after.len() < 2 {
        return Err(Unsettled::TooFewSamples);
    }
    let (first, last) = (after[0].1, after[after.len() - 1].1);
    let change = last - first;
    if change == 0.0 || !change.is_finite() {
        return Err(Unsettled::NoChange);
    }
    let band = fraction * change.abs();
    // The last sample outside the band; the response settles at the sample after it (the
    // first sample is outside: it differs from the last by the whole change).
    let settled_from = after
        .iter()
        .rposition(|(_, v)| (v - last).abs() > band)
        .map_or(0, |i| i + 1);
    // Settled means staying in the band for a while: at least a quarter of the time it took
    // to get there (a response still moving at the end, as a ramp cut off by the phase's end,
    // enters the band only near the last sample).
    let t_end = after[after.len() - 1].0;
    if settled_from + 1 >= after.len()
        || settled_from == 0
        || t_end - after[settled_from].0 < 0.25 * (after[settled_from].0 - t_step)
    {
        return Err(Unsettled::NotSettled);
    }
    Ok(Settled {
        time_s: after[settled_from].0 - t_step,
        resolution_s: after[settled_from].0 - after[settled_from - 1].0,
    })
}

/// Whether a bead array is held at the end of a phase `[start, end]` (s): the mean bead
/// speed of every sample in the phase's last tenth below `fraction` of the flow speed
/// `flow_m_per_s`. Samples are (time s, mean bead speed m/s); returns the verdict and the
/// largest speed in the last tenth (m/s), or `None` without a sample there.
pub fn array_held(
    speeds: &[(f64, f64)],
    (start, end): (f64, f64),
    flow_m_per_s: f64,
    fraction: f64,
) -> Option<(bool, f64)> {
    let from = end - 0.1 * (end - start) - 1e-12 * end.abs();
    let tail: Vec<f64> = speeds
        .iter()
        .filter(|(t, _)| *t >= from && *t <= end * (1.0 + 1e-12))
        .map(|p| p.1)
        .collect();
    if tail.is_empty() {
        return None;
    }
    let fastest = tail.iter().copied().fold(0.0, f64::max);
    Some((fastest < fraction * flow_m_per_s, fastest))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponential_settles_at_ln10_time_constants() {
        // v = 1 − exp(−t/τ) reaches 90 % of its change at τ·ln 10; sampled every τ/1000 and
        // run out to 30 τ, the sampled settle time is within one sample of it.
        let tau = 0.05;
        let t0 = 20.0;
        let samples: Vec<(f64, f64)> = (0..=30_000)
            .map(|k| {
                let t = k as f64 * tau / 1000.0;
                (t0 + t, 3.0 + 2.0 * (1.0 - (-t / tau).exp()))
            })
            .collect();
        let ts = settle_time(&samples, t0, 0.1).unwrap();
        assert!(
            (ts.time_s - tau * 10f64.ln()).abs() <= tau / 1000.0 + 1e-12,
            "{ts:?}"
        );
        assert!((ts.resolution_s - tau / 1000.0).abs() < 1e-12);
    }

    #[test]
    fn an_overshoot_that_leaves_the_band_counts() {
        // 0 → 1 with a late excursion to 1.5 at t = 3: settled only after it.
        let s = [
            (0.0, 0.0),
            (1.0, 0.95),
            (2.0, 1.0),
            (3.0, 1.5),
            (4.0, 1.0),
            (5.0, 1.0),
        ];
        assert_eq!(settle_time(&s, 0.0, 0.1).map(|x| x.time_s), Ok(4.0));
        // Samples before the step are ignored.
        let pre = [(-1.0, 7.0), (0.0, 0.0), (1.0, 1.0), (2.0, 1.0)];
        assert_eq!(settle_time(&pre, 0.0, 0.1).map(|x| x.time_s), Ok(1.0));
    }

    #[test]
    fn no_change_or_no_samples_has_no_settle_time() {
        let none = |s: &[(f64, f64)], t| settle_time(s, t, 0.1).unwrap_err();
        assert_eq!(none(&[(0.0, 1.0), (1.0, 1.0)], 0.0), Unsettled::NoChange);
        assert_eq!(none(&[(0.0, 1.0)], 0.0), Unsettled::TooFewSamples);
        assert_eq!(
            none(&[(0.0, 1.0), (1.0, 2.0)], 5.0),
            Unsettled::TooFewSamples
        );
    }

    #[test]
    fn a_response_still_moving_at_the_end_has_not_settled() {
        // A ramp: only the last sample is within 10 % of the final value — the phase's end,
        // not a settle time (what design reported as 0.5 s for every row).
        let ramp: Vec<(f64, f64)> = (0..=2).map(|k| (0.25 * k as f64, k as f64)).collect();
        assert_eq!(settle_time(&ramp, 0.0, 0.1), Err(Unsettled::NotSettled));
        let ramp: Vec<(f64, f64)> = (0..=50).map(|k| (0.02 * k as f64, k as f64)).collect();
        assert_eq!(settle_time(&ramp, 0.0, 0.1), Err(Unsettled::NotSettled));
        // Settled one sample before the end: a settle time.
        let s = [(0.0, 0.0), (1.0, 0.5), (2.0, 1.0), (3.0, 1.0)];
        assert_eq!(
            settle_time(&s, 0.0, 0.1),
            Ok(Settled {
                time_s: 2.0,
                resolution_s: 1.0
            })
        );
    }

    #[test]
    fn an_array_is_held_only_when_it_stops_in_the_last_tenth() {
        // A 10 s phase with samples every second: the last tenth holds t = 9 and 10 s.
        let slowing: Vec<(f64, f64)> = (0..=10)
            .map(|k| (k as f64, 1e-4 / (1 + k) as f64))
            .collect();
        let flow = 460e-6;
        let (held, fastest) = array_held(&slowing, (0.0, 10.0), flow, 0.01).unwrap();
        assert!(!held);
        assert!((fastest - 1e-5).abs() < 1e-18);
        let (held, _) = array_held(&slowing, (0.0, 10.0), flow, 0.03).unwrap();
        assert!(held);
        assert_eq!(array_held(&slowing, (20.0, 30.0), flow, 0.01), None);
    }
}
