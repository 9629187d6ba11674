//! Special functions of the P3M kernels, in f64 and (for the f32 tiles) f32: sinc and the
//! alias sum of the assignment function, a vectorisable e^x for x ≤ 0, the erfc of
//! Abramowitz & Stegun 7.1.26, and the erfc-screened real-space kernels B_1, B_2, B_3.

use std::f64::consts::PI;

/// sinc(x) = sin(x)/x.
pub(crate) fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-12 {
        1.0
    } else {
        x.sin() / x
    }
}

/// The alias sum Σ_{m=−12}^{12} Ũ²(k + 2πm/h) of the order-`p` assignment function along one
/// axis of mesh spacing `h`, Ũ(k) = sinc(kh/2)^p.
pub(crate) fn alias_sum(k: f64, h: f64, p: usize) -> f64 {
    let mut s = 0.0;
    for m in -12i32..=12 {
        let km = k + 2.0 * PI * m as f64 / h;
        s += sinc(0.5 * km * h).powi(2 * p as i32);
    }
    s
}

/// e^x for x in [−700, 0], written with arithmetic only so that the compiler vectorises the
/// real-space lane loop (a libm call would keep it scalar): x = n ln 2 + r (Cody–Waite split),
/// e^r by its Taylor polynomial of degree 11 on |r| ≤ ln2/2 in fused multiply-adds (remainder
/// below 7e-15 relative), 2^n by the exponent bits, set with float arithmetic only.
#[inline(always)]
pub(crate) fn exp_neg(x: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    let x = x.max(-700.0);
    let n = (x * std::f64::consts::LOG2_E).round();
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let mut p: f64 = INV_FACT[11];
    for k in (1..11).rev() {
        p = p.mul_add(r, INV_FACT[k]);
    }
    p = p.mul_add(r, 1.0);
    // 2^n from the bits of n + 1023 + 2^52, whose low bits hold n + 1023 (a float-to-integer
    // `as` cast would be scalar, with its saturation and NaN checks).
    let biased = (n + (1023.0 + 4_503_599_627_370_496.0)).to_bits();
    p * f64::from_bits(biased << 52)
}

/// 1/k! for k = 0..11.
const INV_FACT: [f64; 12] = [
    1.0,
    1.0,
    0.5,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5040.0,
    1.0 / 40320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
];

/// erfc(x) for x ≥ 0 by Abramowitz & Stegun 7.1.26 (absolute error ≤ 1.5e-7), given e^{−x²}.
#[inline]
pub(crate) fn erfc_as(x: f64, exp_mx2: f64) -> f64 {
    erfc_as_t(1.0 / ERFC_P.mul_add(x, 1.0), exp_mx2)
}

/// The constant p of Abramowitz & Stegun 7.1.26, t = 1/(1 + p x).
pub(crate) const ERFC_P: f64 = 0.327_591_1;

/// Abramowitz & Stegun 7.1.26 from t = 1/(1 + p x) and e^{−x²}.
#[inline]
pub(crate) fn erfc_as_t(t: f64, exp_mx2: f64) -> f64 {
    let p = 1.061_405_429f64.mul_add(t, -1.453_152_027);
    let p = p.mul_add(t, 1.421_413_741);
    let p = p.mul_add(t, -0.284_496_736);
    let p = p.mul_add(t, 0.254_829_592);
    t * p * exp_mx2
}

/// e^x for x ≤ 0 in f32 (relative error about 1e-7; clamped below at −87).
#[inline(always)]
pub(crate) fn exp_neg32(x: f32) -> f32 {
    // ln 2 split so that n·LN2_HI is exact for the n that occur.
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    let x = x.max(-87.0);
    let n = (x * std::f32::consts::LOG2_E).round_ties_even();
    let r = n.mul_add(-LN2_LO, n.mul_add(-LN2_HI, x));
    let mut p = 1.0f32 / 5040.0;
    for c in [
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = p.mul_add(r, c);
    }
    // 2^n from the bits of n + 127 + 2^23, whose low bits hold n + 127.
    let biased = (n + (127.0 + 8_388_608.0)).to_bits();
    p * f32::from_bits(biased << 23)
}

/// The constant p of Abramowitz & Stegun 7.1.26 in f32.
pub(crate) const ERFC_P32: f32 = 0.327_591_1;

/// Abramowitz & Stegun 7.1.26 in f32 from t = 1/(1 + p x) and e^{−x²}.
#[inline(always)]
pub(crate) fn erfc_as_t32(t: f32, exp_mx2: f32) -> f32 {
    let p = 1.061_405_4f32.mul_add(t, -1.453_152);
    let p = p.mul_add(t, 1.421_413_7);
    let p = p.mul_add(t, -0.284_496_72);
    let p = p.mul_add(t, 0.254_829_6);
    t * p * exp_mx2
}

/// Real-space kernels B_1, B_2, B_3 of the erfc-screened dipole interaction at distance r;
/// `fast` uses the Abramowitz–Stegun erfc (for accuracy targets above 5e-6, as ESPResSo does).
#[inline]
pub(crate) fn screened(alpha: f64, r: f64, fast: bool) -> (f64, f64, f64) {
    let (r2, ar) = (r * r, alpha * r);
    let e = (-ar * ar).exp();
    let c = 2.0 / PI.sqrt();
    let erfc = if fast { erfc_as(ar, e) } else { libm::erfc(ar) };
    let inv_r2 = 1.0 / r2;
    let b1 = (erfc + c * ar * e) * inv_r2 / r;
    let b2 = (3.0 * b1 + 2.0 * c * alpha * alpha * alpha * e) * inv_r2;
    let b3 = (5.0 * b2 + 4.0 * c * alpha.powi(5) * e) * inv_r2;
    (b1, b2, b3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vectorisable_exp_is_accurate() {
        for k in 0..2000 {
            let x = -40.0 * k as f64 / 2000.0;
            let (a, b) = (exp_neg(x), x.exp());
            assert!((a - b).abs() <= 1e-14 * b, "{x}: {a} vs {b}");
        }
    }

    #[test]
    fn fast_erfc_meets_its_stated_error_in_both_precisions() {
        for k in 0..=400 {
            let x = 4.0 * k as f64 / 400.0;
            let e = (-x * x).exp();
            let exact = libm::erfc(x);
            assert!((erfc_as(x, e) - exact).abs() <= 1.5e-7, "{x}");
            let t = 1.0 / ERFC_P32.mul_add(x as f32, 1.0);
            let single = erfc_as_t32(t, exp_neg32(-(x * x) as f32)) as f64;
            assert!((single - exact).abs() <= 5e-7, "{x}: {single} vs {exact}");
        }
    }

    #[test]
    fn the_alias_sum_holds_the_central_term_and_sums_to_one_at_order_one() {
        // Σ_m sinc²(x + πm) = sin²x · Σ_m 1/(x + πm)² = 1 for every x; truncated at m = ±12
        // it falls short by about 2·sin²x/(12π²) < 2 %.
        let h = 0.5;
        for k in [0.1, 1.0, 3.0, 6.0] {
            let s = alias_sum(k, h, 1);
            assert!(s <= 1.0 && s > 0.98, "{k}: {s}");
            assert!(s >= sinc(0.5 * k * h).powi(2));
        }
        assert_eq!(sinc(0.0), 1.0);
        assert!((sinc(PI) - 0.0).abs() < 1e-15);
    }
}
