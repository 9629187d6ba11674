//! Numbers as a person writes them: grid values and sums of steps without the last bits of
//! floating-point noise.

/// `x` rounded to 12 significant digits (0.1·3 = 0.30000000000000004 → 0.3, a sum of time
/// steps 0.013900000000000003 → 0.0139); zero without its sign, non-finite values unchanged.
/// Twelve digits keep every value a person types and drop the noise of a few roundings.
pub fn tidy(x: f64) -> f64 {
    if !x.is_finite() || x == 0.0 {
        return x + 0.0;
    }
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// The grid `start + k·step` for k = 0..=n, each value tidied.
pub fn grid(start: f64, step: f64, n: usize) -> Vec<f64> {
    (0..=n).map(|k| tidy(start + k as f64 * step)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tidy_drops_the_noise_and_keeps_what_a_person_typed() {
        assert_eq!(tidy(0.013900000000000003), 0.0139);
        assert_eq!(tidy(3.0 * 0.1), 0.3);
        assert_eq!(tidy(3.0 * 0.05), 0.15);
        assert_eq!(tidy(-0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(tidy(1.0 / 3.0), 0.333333333333);
        assert_eq!(tidy(1.23456789012e-11), 1.23456789012e-11);
        assert!(tidy(f64::NAN).is_nan());
        assert_eq!(grid(0.0, 0.1, 10)[3], 0.3);
        assert_eq!(grid(0.0, 20e-12, 10)[7], 1.4e-10);
    }
}
