//! Response of an observable to a step (the bias step of a run's last phase): its settle time.

/// The settle time of a sampled response, s: the time from the step at `t_step` until the
/// value enters, and stays in for every later sample, the band of ±`fraction` of its whole
/// change around its final value. The change runs from the sample at `t_step` to the last
/// sample. `None` with fewer than two samples from the step on, or when the value did not
/// change. Samples are (time s, value), in time order; the resolution is their spacing.
pub fn settle_time(samples: &[(f64, f64)], t_step: f64, fraction: f64) -> Option<f64> {
    let eps = 1e-12 * t_step.abs().max(1e-30);
    let after: Vec<(f64, f64)> = samples
        .iter()
        .copied()
        .filter(|(t, _)| *t >= t_step - eps)
        .collect();
    if after.len() < 2 {
        return None;
    }
    let (first, last) = (after[0].1, after[after.len() - 1].1);
    let change = last - first;
    if change == 0.0 || !change.is_finite() {
        return None;
    }
    let band = fraction * change.abs();
    // The last sample outside the band; the response settles at the sample after it.
    let settled_from = after
        .iter()
        .rposition(|(_, v)| (v - last).abs() > band)
        .map_or(0, |i| i + 1);
    Some(after[settled_from].0 - t_step)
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
            (ts - tau * 10f64.ln()).abs() <= tau / 1000.0 + 1e-12,
            "{ts}"
        );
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
        assert_eq!(settle_time(&s, 0.0, 0.1), Some(4.0));
        // Samples before the step are ignored.
        let pre = [(-1.0, 7.0), (0.0, 0.0), (1.0, 1.0), (2.0, 1.0)];
        assert_eq!(settle_time(&pre, 0.0, 0.1), Some(1.0));
    }

    #[test]
    fn no_change_or_no_samples_has_no_settle_time() {
        assert_eq!(settle_time(&[(0.0, 1.0), (1.0, 1.0)], 0.0, 0.1), None);
        assert_eq!(settle_time(&[(0.0, 1.0)], 0.0, 0.1), None);
        assert_eq!(settle_time(&[(0.0, 1.0), (1.0, 2.0)], 5.0, 0.1), None);
    }
}
