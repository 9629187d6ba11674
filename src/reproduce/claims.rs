//! The paper's claims as data and each verdict as a pure function of magbeads' numbers, by the
//! tolerance the report states beside it. A missing number (the study produced none) never
//! agrees.

use super::report::{Claim, Verdict};

/// The paper's numbers the report holds magbeads against (SI units).
pub mod paper {
    /// χ = 0.2: no equilibrium below this bias, T.
    pub const HOLDING_BIAS_CHI02_T: f64 = 0.5;
    /// Chains form within this time, s ("a few µs").
    pub const CHAINING_TIME_S: f64 = 10e-6;
    /// The array reaches its equilibrium position after this time, s.
    pub const DRIFT_TIME_S: f64 = 16.0;
    /// The gaps change within this time after a bias step, s.
    pub const GAP_SETTLE_TIME_S: f64 = 0.13;
    /// χ = 0.4: the mean gap at 0 T and at 1 T, m.
    pub const GAP_CHI04_M: [f64; 2] = [18e-6, 24e-6];
    /// Hénon et al. 1999: the red cell's shear modulus and its spread, N/m.
    pub const SHEAR_MODULUS_N_PER_M: (f64, f64) = (2.5e-6, 0.4e-6);
    /// The force of a cell on a chain bead as a fraction of the bead's drag.
    pub const CELL_FORCE_OVER_DRAG: f64 = 1e-3;
}

/// Agree where `ok`, else disagree.
pub fn verdict(ok: bool) -> Verdict {
    if ok {
        Verdict::Agree
    } else {
        Verdict::Disagree
    }
}

/// χ = 0.2 is first held at `bias` (T): agrees within ±0.1 T of the paper's 0.5 T.
pub fn holding_bias_chi02(bias: Option<f64>) -> Verdict {
    verdict(bias.is_some_and(|b| (b - paper::HOLDING_BIAS_CHI02_T).abs() <= 0.1))
}

/// χ = 0.4 and 0.8 are first held at these biases (T): agrees when both are held at 0 T.
pub fn held_from_zero(chi04: Option<f64>, chi08: Option<f64>) -> Verdict {
    verdict(chi04 == Some(0.0) && chi08 == Some(0.0))
}

/// The cluster count peaks at `t` (s): agrees within the paper's few µs (10 µs).
pub fn chaining_time(t: Option<f64>) -> Verdict {
    verdict(t.is_some_and(|t| t <= paper::CHAINING_TIME_S))
}

/// The array is within 5 % of its final position after `t` (s): agrees within ±4 s of 16 s.
pub fn drift_time(t: Option<f64>) -> Verdict {
    verdict(t.is_some_and(|t| (t - paper::DRIFT_TIME_S).abs() <= 4.0))
}

/// The gap settles `t` (s) after the bias step: agrees within a factor 2 of 0.13 s.
pub fn gap_settle_time(t: Option<f64>) -> Verdict {
    let p = paper::GAP_SETTLE_TIME_S;
    verdict(t.is_some_and(|t| (0.5 * p..=2.0 * p).contains(&t)))
}

/// χ = 0.4: mean gaps `g0` at 0 T and `g1` at 1 T (m) and the R² of a line through the gap
/// against bias: agrees when both ends are within ±3 µm of 18 and 24 µm and R² ≥ 0.9.
pub fn gap_growth(g0: Option<f64>, g1: Option<f64>, r2: Option<f64>) -> Verdict {
    let [p0, p1] = paper::GAP_CHI04_M;
    let near = |g: Option<f64>, p: f64| g.is_some_and(|g| (g - p).abs() <= 3e-6);
    verdict(near(g0, p0) && near(g1, p1) && r2.is_some_and(|r| r >= 0.9))
}

/// χ = 0.2 in the sweep: most beads first stay at `bias` (T): agrees within one bias step of
/// the gap sweep (0.125 T) of 0.5 T.
pub fn chains_from_bias_chi02(bias: Option<f64>) -> Verdict {
    verdict(bias.is_some_and(|b| (b - paper::HOLDING_BIAS_CHI02_T).abs() <= 0.125))
}

/// χ = 0.8: the range of the mean gaps from 0.5 T on over their mean: agrees at most 10 %.
pub fn saturated_gap_spread(spread: Option<f64>) -> Verdict {
    verdict(spread.is_some_and(|s| s <= 0.1))
}

/// Fractions of chains thicker than 2.5 beads at the densities 0.03, 0.07, 0.11: agrees when
/// at most 20 % at the first two and more at 0.11 than at 0.07.
pub fn thickness_by_density(f003: f64, f007: f64, f011: f64) -> Verdict {
    verdict(f003 <= 0.2 && f007 <= 0.2 && f011 > f007)
}

/// The model's fitted shear modulus (N/m): agrees within Hénon's spread.
pub fn shear_modulus(mu: Option<f64>) -> Verdict {
    let (p, spread) = paper::SHEAR_MODULUS_N_PER_M;
    verdict(mu.is_some_and(|m| (m - p).abs() <= spread))
}

/// The rms distance (m) of the model's stretch curve from the data: agrees at most 0.5 µm.
pub fn stretch_residual(rms: Option<f64>) -> Verdict {
    verdict(rms.is_some_and(|d| d <= 0.5e-6))
}

/// The largest force of a cell on a bead over the bead's drag: agrees at most twice the
/// paper's 1/1000.
pub fn cell_force_ratio(ratio: Option<f64>) -> Verdict {
    verdict(ratio.is_some_and(|q| q <= 2.0 * paper::CELL_FORCE_OVER_DRAG))
}

/// How many of `claims` agree, disagree and were not checked.
pub fn tally<'a>(claims: impl IntoIterator<Item = &'a Claim>) -> (usize, usize, usize) {
    claims
        .into_iter()
        .fold((0, 0, 0), |(a, d, u), c| match c.verdict {
            Verdict::Agree => (a + 1, d, u),
            Verdict::Disagree => (a, d + 1, u),
            Verdict::NotChecked => (a, d, u + 1),
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use Verdict::{Agree, Disagree};

    /// `f` agrees at each of `inside` and disagrees at each of `outside` and at `None`.
    fn edges(f: fn(Option<f64>) -> Verdict, inside: &[f64], outside: &[f64]) {
        for &x in inside {
            assert_eq!(f(Some(x)), Agree, "{x} should agree");
        }
        for &x in outside {
            assert_eq!(f(Some(x)), Disagree, "{x} should disagree");
        }
        assert_eq!(f(None), Disagree);
    }

    #[test]
    fn each_verdict_changes_at_its_stated_tolerance() {
        edges(holding_bias_chi02, &[0.41, 0.5, 0.59], &[0.39, 0.61, 0.21]);
        edges(chains_from_bias_chi02, &[0.375, 0.625], &[0.37, 0.63, 0.0]);
        edges(chaining_time, &[1e-7, 9.9e-6], &[1.01e-5, 1e-3]);
        edges(drift_time, &[12.01, 16.0, 19.99], &[11.9, 20.1]);
        edges(
            gap_settle_time,
            &[0.0651, 0.13, 0.259],
            &[0.064, 0.261, 0.5],
        );
        edges(saturated_gap_spread, &[0.0, 0.099], &[0.101, 0.5]);
        edges(
            shear_modulus,
            &[2.11e-6, 2.89e-6],
            &[2.09e-6, 2.91e-6, 1.6e-6, 3.75e-6],
        );
        edges(stretch_residual, &[0.1e-6, 0.49e-6], &[0.51e-6, 0.65e-6]);
        edges(cell_force_ratio, &[1e-3, 1.99e-3], &[2.01e-3, 2.31]);
    }

    #[test]
    fn the_verdicts_of_several_numbers_need_every_one() {
        assert_eq!(held_from_zero(Some(0.0), Some(0.0)), Agree);
        assert_eq!(held_from_zero(Some(0.0), Some(0.05)), Disagree);
        assert_eq!(held_from_zero(None, Some(0.0)), Disagree);
        let (g0, g1) = (Some(18e-6), Some(24e-6));
        assert_eq!(gap_growth(g0, g1, Some(0.95)), Agree);
        assert_eq!(gap_growth(Some(15.1e-6), Some(26.9e-6), Some(0.9)), Agree);
        assert_eq!(gap_growth(Some(14.9e-6), g1, Some(0.95)), Disagree);
        assert_eq!(gap_growth(g0, Some(27.1e-6), Some(0.95)), Disagree);
        assert_eq!(gap_growth(g0, g1, Some(0.89)), Disagree);
        assert_eq!(gap_growth(g0, g1, None), Disagree);
        assert_eq!(thickness_by_density(0.2, 0.2, 0.21), Agree);
        assert_eq!(thickness_by_density(0.21, 0.1, 0.5), Disagree);
        assert_eq!(thickness_by_density(0.1, 0.21, 0.5), Disagree);
        assert_eq!(thickness_by_density(0.1, 0.1, 0.1), Disagree);
    }

    #[test]
    fn the_tally_counts_every_claim_once() {
        let claim = |v: Verdict| Claim {
            claim: String::new(),
            paper: String::new(),
            magbeads: String::new(),
            verdict: v,
            why: String::new(),
        };
        let claims = [
            claim(Agree),
            claim(Disagree),
            claim(Disagree),
            claim(Verdict::NotChecked),
            claim(Agree),
            claim(Disagree),
        ];
        let (a, d, u) = tally(&claims);
        assert_eq!((a, d, u), (2, 3, 1));
        assert_eq!(a + d + u, claims.len());
    }
}
