//! The erfc-screened dipole pair terms of one SIMD lane, generic over the lane's float type:
//! f64 for the tiles of [`super::real_space`], f32 for those of [`super::real_space_mixed`].
//! Written in fused multiply-adds (Rust does not contract a·b + c by itself) and without calls
//! or float-to-integer casts, so that the lane loops around it vectorise.

use super::special::{erfc_as_t, erfc_as_t32, exp_neg, exp_neg32, ERFC_P, ERFC_P32};
use std::ops::{Add, Div, Mul, Neg, Sub};

/// Float type of a lane.
pub(crate) trait Real:
    Copy
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// 0, 1, 3, 5.
    const NUMBERS: [Self; 4];
    /// The constant p of Abramowitz & Stegun 7.1.26, t = 1/(1 + p x).
    const ERFC_P: Self;
    /// self · a + b, fused.
    fn mul_add(self, a: Self, b: Self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// e^self for self ≤ 0, vectorisable.
    fn exp_neg(self) -> Self;
    /// Abramowitz & Stegun 7.1.26 from t = 1/(1 + p x) and e^{−x²}.
    fn erfc_as_t(t: Self, exp_mx2: Self) -> Self;
    /// erfc(self) to the type's precision (a call: keeps the loop scalar).
    fn erfc(self) -> Self;
}

impl Real for f64 {
    const NUMBERS: [f64; 4] = [0.0, 1.0, 3.0, 5.0];
    const ERFC_P: f64 = ERFC_P;
    #[inline(always)]
    fn mul_add(self, a: f64, b: f64) -> f64 {
        f64::mul_add(self, a, b)
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn exp_neg(self) -> f64 {
        exp_neg(self)
    }
    #[inline(always)]
    fn erfc_as_t(t: f64, exp_mx2: f64) -> f64 {
        erfc_as_t(t, exp_mx2)
    }
    #[inline(always)]
    fn erfc(self) -> f64 {
        libm::erfc(self)
    }
}

impl Real for f32 {
    const NUMBERS: [f32; 4] = [0.0, 1.0, 3.0, 5.0];
    const ERFC_P: f32 = ERFC_P32;
    #[inline(always)]
    fn mul_add(self, a: f32, b: f32) -> f32 {
        f32::mul_add(self, a, b)
    }
    #[inline(always)]
    fn sqrt(self) -> f32 {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn exp_neg(self) -> f32 {
        exp_neg32(self)
    }
    #[inline(always)]
    fn erfc_as_t(t: f32, exp_mx2: f32) -> f32 {
        erfc_as_t32(t, exp_mx2)
    }
    #[inline(always)]
    fn erfc(self) -> f32 {
        libm::erfcf(self)
    }
}

/// The kernel's constants: α and 2/√π, 4α³/√π, 8α⁵/√π, in the lane's units.
#[derive(Clone, Copy)]
pub(crate) struct PairConsts<T> {
    /// Splitting parameter.
    pub alpha: T,
    /// 2/√π, 4α³/√π, 8α⁵/√π.
    pub c: [T; 3],
}

impl<T: Real> PairConsts<T> {
    /// The constants for splitting parameter `alpha` (in the lane's length unit).
    pub fn new(alpha: f64, convert: impl Fn(f64) -> T) -> Self {
        let c2 = 2.0 / std::f64::consts::PI.sqrt();
        PairConsts {
            alpha: convert(alpha),
            c: [c2, 2.0 * c2 * alpha.powi(3), 4.0 * c2 * alpha.powi(5)].map(convert),
        }
    }

    /// Adds the terms of one pair at r = r_i − r_j with squared length `r2` (`inside` false:
    /// the pair is outside the cut-off and adds nothing) to lane `lane` of the target's sums
    /// `t` and of the source's sums `s` (field x, y, z, then force x, y, z, each over W lanes).
    /// `FAST` selects the Abramowitz–Stegun erfc, which keeps the lane loop free of calls.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn add<const FAST: bool, const W: usize>(
        &self,
        lane: usize,
        r: [T; 3],
        r2: T,
        inside: bool,
        mi: [T; 3],
        mj: [T; 3],
        t: &mut [[T; W]; 6],
        s: &mut [[T; W]; 6],
    ) {
        let [zero, one, three, five] = T::NUMBERS;
        let [c2, a3, a5] = self.c;
        // Outside lanes compute at unit distance and are weighted by zero.
        let r2 = if inside { r2 } else { one };
        let w = if inside { one } else { zero };
        let d = r2.sqrt();
        let ar = self.alpha * d;
        let e = (-ar * ar).exp_neg();
        // One division for both 1/d and the Abramowitz–Stegun t = 1/(1 + p·αd).
        let q = T::ERFC_P.mul_add(ar, one);
        let inv = one / (d * q);
        let inv_d = inv * q;
        let erfc = if FAST {
            T::erfc_as_t(inv * d, e)
        } else {
            ar.erfc()
        };
        // Outside lanes get zero kernels through the weighted e^{−α²r²} and erfc.
        let (e, erfc) = (w * e, w * erfc);
        let inv_r2 = inv_d * inv_d;
        let b1 = (c2 * ar).mul_add(e, erfc) * (inv_r2 * inv_d);
        let b2 = three.mul_add(b1, a3 * e) * inv_r2;
        let b3 = five.mul_add(b2, a5 * e) * inv_r2;
        let dot = |a: [T; 3], b: [T; 3]| a[0].mul_add(b[0], a[1].mul_add(b[1], a[2] * b[2]));
        let (mjr, mir, mimj) = (dot(mj, r), dot(mi, r), dot(mi, mj));
        let (mjr_b2, mir_b2) = (mjr * b2, mir * b2);
        // Field at the target −m_j B1 + r (m_j·r) B2, and at the source (the kernel is even in
        // r) −m_i B1 + r (m_i·r) B2.
        for c in 0..3 {
            t[c][lane] = (-mj[c]).mul_add(b1, r[c].mul_add(mjr_b2, t[c][lane]));
            s[c][lane] = (-mi[c]).mul_add(b1, r[c].mul_add(mir_b2, s[c][lane]));
        }
        // Force on the target r (m_i·m_j B2 − (m_i·r)(m_j·r) B3) + B2 (m_i (m_j·r) +
        // m_j (m_i·r)); minus it on the source.
        let sr = b2.mul_add(mimj, -(mir * mjr) * b3);
        for c in 0..3 {
            let f = r[c].mul_add(sr, b2 * mi[c].mul_add(mjr, mj[c] * mir));
            t[3 + c][lane] = t[3 + c][lane] + f;
            s[3 + c][lane] = s[3 + c][lane] - f;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f32_exp_is_accurate_to_f32_precision() {
        let mut worst = 0.0f64;
        for k in 0..4000 {
            // The exact exponential of the f32 argument itself.
            let x = (-30.0 * k as f64 / 4000.0) as f32 as f64;
            let a = exp_neg32(x as f32) as f64;
            worst = worst.max((a - x.exp()).abs() / x.exp());
        }
        assert!(worst < 3e-7, "worst relative error {worst}");
    }

    #[test]
    fn f64_exp_and_erfc_against_libm_over_the_range_the_kernel_uses() {
        // The real space evaluates erfc(αr) for αr up to about 4 (erfc(4) = 1.5e-8, below
        // every target) and e^x for x ≥ −αr_c² ≈ −16.
        let (mut exp_worst, mut erfc_abs, mut erfc_rel3) = (0.0f64, 0.0f64, 0.0f64);
        for k in 0..=20_000 {
            let x = -20.0 * k as f64 / 20_000.0;
            exp_worst = exp_worst.max((exp_neg(x) - libm::exp(x)).abs() / libm::exp(x));
            let y = 4.5 * k as f64 / 20_000.0;
            let fast = erfc_as_t(1.0 / (1.0 + ERFC_P * y), libm::exp(-y * y));
            let exact = libm::erfc(y);
            erfc_abs = erfc_abs.max((fast - exact).abs());
            if y <= 3.0 {
                erfc_rel3 = erfc_rel3.max((fast - exact).abs() / exact);
            }
        }
        println!(
            "worst relative error of exp on [−20, 0]: {exp_worst:.2e}; A&S erfc on [0, 4.5]: \
             absolute {erfc_abs:.2e}, relative on [0, 3] {erfc_rel3:.2e}"
        );
        assert!(exp_worst < 1e-14, "exp {exp_worst:e}");
        // Abramowitz & Stegun 7.1.26 bound their formula by 1.5e-7 in absolute value.
        assert!(erfc_abs <= 1.5e-7, "erfc absolute {erfc_abs:e}");
        // Its relative error grows where erfc is small (measured 6.6e-4 at αr = 3, where
        // erfc = 2.2e-5): it is the absolute error that enters the force, scaled by the term.
        assert!(erfc_rel3 < 7e-4, "erfc relative {erfc_rel3:e}");
    }

    #[test]
    fn f32_erfc_matches_the_f64_approximation() {
        for k in 1..400 {
            let x = 4.0 * k as f64 / 400.0;
            let e = (-x * x).exp();
            let t = 1.0 / (1.0 + ERFC_P * x);
            let a = f32::erfc_as_t(t as f32, e as f32) as f64;
            let b = erfc_as_t(t, e);
            assert!((a - b).abs() <= 1e-6 * b, "{x}: {a} vs {b}");
        }
    }
}
