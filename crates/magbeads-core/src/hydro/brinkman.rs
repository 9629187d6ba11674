//! The depth-averaged flow of a slit of height H (Brinkman's equation with the Hele-Shaw
//! friction 12η/H²): η(∇² − λ²)ū − ∇p = −f δ(x), ∇·ū = 0 in the plane, λ = √12/H, for a
//! line force f (N/m: the force on the fluid per unit of height) at the origin.
//!
//! Its fundamental solution ([`Brinkman::green`]) follows from the Fourier transform
//! (I − k̂k̂)/(η(k² + λ²)): G = [A(x)·I + B(x)·r̂r̂]/(2πη), x = λr, with
//! A = K0(x) + K1(x)/x − 1/x² and B = 2/x² − K0(x) − 2K1(x)/x. Near the force it is the 2-D
//! Stokeslet (−ln r·I + r̂r̂)/(4πη); beyond a few 1/λ the screened part dies out and the
//! Hele-Shaw potential dipole (2r̂r̂ − I)/(2πηλ²r²) remains.
//!
//! A post of radius R spanning the slit, held in a depth-averaged stream Ū, feels the drag per
//! unit height F/L = 4πηŪ·[(λR)²/2 + λR·K1(λR)/K0(λR)]: the exact solution of this equation
//! (stream function U·sinθ·[r + a/r + c·K1(λr)], no slip at r = R, traction −p·n + ηω×n). Its
//! thick limit 2π(λR)²ηŪ is Darcy's pressure drag on a cylinder. physics.md §11 restates Tsay &
//! Weinbaum (JFM 226:125, 1991) with (λR)²/4 in place of (λR)²/2; the resolved solution of
//! `reference_tests.rs` agrees with ½ to 1e-4 and not with ¼ (docs/HYDRODYNAMICS.md).

use glam::{DMat2, DVec2};
use puruspe::Kn;
use std::f64::consts::PI;

/// Beyond this λr the Bessel functions are below 1e-13 of the dipole part and are left out.
const SCREENED_CUTOFF: f64 = 30.0;

/// The depth-averaged (Brinkman) flow of a slit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Brinkman {
    /// Dynamic viscosity η, Pa·s.
    pub viscosity: f64,
    /// Height H of the slit, m.
    pub height: f64,
    /// Screening λ = √12/H, 1/m.
    pub lambda: f64,
}

impl Brinkman {
    /// The slit of height `height` (m) filled with fluid of viscosity `viscosity` (Pa·s).
    pub fn new(viscosity: f64, height: f64) -> Brinkman {
        Brinkman {
            viscosity,
            height,
            lambda: 12f64.sqrt() / height,
        }
    }

    /// The coefficients (A, B) of the fundamental solution at x = λr > 0.
    fn coefficients(x: f64) -> (f64, f64) {
        let dipole = 1.0 / (x * x);
        if x > SCREENED_CUTOFF {
            return (-dipole, 2.0 * dipole);
        }
        let (k0, k1) = (Kn(0, x), Kn(1, x));
        (k0 + k1 / x - dipole, 2.0 * dipole - k0 - 2.0 * k1 / x)
    }

    /// Depth-averaged velocity (m/s) at in-plane offset `r` (m, nonzero) from a unit line force
    /// (1 N/m on the fluid): the matrix G with ū = G·f.
    pub fn green(&self, r: DVec2) -> DMat2 {
        let d = r.length();
        let (a, b) = Self::coefficients(self.lambda * d);
        let u = r / d;
        let scale = 1.0 / (2.0 * PI * self.viscosity);
        let rr = DMat2::from_cols(u * u.x, u * u.y);
        (DMat2::IDENTITY * a + rr * b) * scale
    }

    /// The dimensionless drag (λR)²/2 + λR·K1(λR)/K0(λR) of a post of radius `radius` (m).
    pub fn post_coefficient(&self, radius: f64) -> f64 {
        let x = self.lambda * radius;
        x * x / 2.0 + x * Kn(1, x) / Kn(0, x)
    }

    /// Drag per unit height (N/m) on a post of radius `radius` (m) held in a depth-averaged
    /// stream `relative` (m/s, the stream's velocity relative to the post).
    pub fn post_drag_per_length(&self, radius: f64, relative: DVec2) -> DVec2 {
        4.0 * PI * self.viscosity * self.post_coefficient(radius) * relative
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn slit() -> Brinkman {
        Brinkman::new(0.015, 20e-6)
    }

    #[test]
    fn the_bessel_functions_have_their_tabulated_values() {
        // Abramowitz & Stegun table 9.8 (K0(1), K1(1)); DLMF 10.31 series at 0.1.
        for (x, k0, k1) in [
            (1.0, 0.421_024_438_240_708_3, 0.601_907_230_197_234_6),
            (0.1, 2.427_069_024_702_017, 9.853_844_780_870_606),
            (2.0, 0.113_893_872_749_533_4, 0.139_865_881_816_522_4),
        ] {
            assert!((Kn(0, x) - k0).abs() < 1e-12 * k0, "K0({x})");
            assert!((Kn(1, x) - k1).abs() < 1e-12 * k1, "K1({x})");
        }
    }

    /// The pressure of a unit line force along `j` at offset `r`: r_j/(2πr²) (as for Stokes:
    /// ∇²p = ∇·(f δ) since ū is solenoidal).
    fn pressure(r: DVec2, j: usize) -> f64 {
        r[j] / (2.0 * PI * r.length_squared())
    }

    #[test]
    fn the_fundamental_solution_solves_brinkmans_equation_and_is_solenoidal() {
        // Central differences of G at points from 0.3/λ to 8/λ: the momentum residual
        // η(∇² − λ²)G_ij − ∂_i p_j and the divergence ∂_i G_ij, against the size of the terms.
        let s = slit();
        let eta = s.viscosity;
        for (x, angle) in [(0.3, 0.2), (0.7, 1.1), (1.6, 2.5), (3.0, -0.7), (8.0, 0.4)] {
            let r = x / s.lambda * DVec2::new(f64::cos(angle), f64::sin(angle));
            let h = 1e-2 * r.length();
            let (ex, ey) = (DVec2::new(h, 0.0), DVec2::new(0.0, h));
            let g = |p: DVec2| s.green(p);
            for j in 0..2 {
                let col = |p: DVec2| g(p).col(j);
                let lap = (col(r + ex) + col(r - ex) + col(r + ey) + col(r - ey) - 4.0 * col(r))
                    / (h * h);
                let grad_p = DVec2::new(
                    (pressure(r + ex, j) - pressure(r - ex, j)) / (2.0 * h),
                    (pressure(r + ey, j) - pressure(r - ey, j)) / (2.0 * h),
                );
                let residual = eta * (lap - s.lambda * s.lambda * col(r)) - grad_p;
                let size = grad_p.length() + eta * s.lambda * s.lambda * col(r).length();
                assert!(
                    residual.length() < 2e-3 * size,
                    "x={x} j={j}: {residual} vs {size}"
                );
                let div =
                    (col(r + ex).x - col(r - ex).x + col(r + ey).y - col(r - ey).y) / (2.0 * h);
                assert!(
                    div.abs() < 1e-4 * col(r).length() / h,
                    "x={x} j={j}: div {div}"
                );
            }
        }
    }

    #[test]
    fn near_the_force_it_is_the_stokeslet_and_far_away_the_hele_shaw_dipole() {
        let s = slit();
        let eta = s.viscosity;
        // Near: G(r) − G(r0) → −ln(r/r0)/(4πη)·I at the same direction (the r̂r̂ part cancels).
        let (r0, r1) = (1e-4 / s.lambda, 2e-4 / s.lambda);
        let d = s.green(DVec2::new(r1, 0.0)) - s.green(DVec2::new(r0, 0.0));
        let stokes = -(2f64).ln() / (4.0 * PI * eta);
        assert!((d.col(0).x - stokes).abs() < 1e-3 * stokes.abs());
        assert!((d.col(1).y - stokes).abs() < 1e-3 * stokes.abs());
        // Far, along and across the force: (2r̂r̂ − I)/(2πηλ²r²) = ±1/(2πηλ²r²).
        let r = 20.0 / s.lambda;
        let dipole = 1.0 / (2.0 * PI * eta * (s.lambda * r).powi(2));
        let along = s.green(DVec2::new(r, 0.0)).col(0).x;
        let across = s.green(DVec2::new(0.0, r)).col(0).x;
        assert!((along - dipole).abs() < 1e-6 * dipole, "{along} {dipole}");
        assert!((across + dipole).abs() < 1e-6 * dipole, "{across} {dipole}");
        // Continuous where the Bessel part is left out.
        let (a, b) = (
            SCREENED_CUTOFF * (1.0 - 1e-9),
            SCREENED_CUTOFF * (1.0 + 1e-9),
        );
        let (ga, gb) = (
            s.green(DVec2::new(a / s.lambda, 0.0)),
            s.green(DVec2::new(b / s.lambda, 0.0)),
        );
        assert!((ga.col(0).x - gb.col(0).x).abs() < 1e-8 * ga.col(0).x.abs());
    }

    #[test]
    fn the_post_drag_has_its_thin_and_thick_limits() {
        let s = slit();
        // Thin post: 1/K0(λR) → 1/(ln(2/λR) − γ); thick: (λR)²/2 + λR (Darcy's pressure drag
        // 2π(λR)²ηŪ, plus a boundary layer).
        let thin = s.post_coefficient(1e-4 / s.lambda);
        let log = 1.0 / ((2e4f64).ln() - 0.577_215_664_901_532_9);
        assert!((thin - log).abs() < 1e-6, "{thin} {log}");
        let thick = s.post_coefficient(50.0 / s.lambda);
        assert!((thick / (1250.0 + 50.0) - 1.0).abs() < 0.01, "{thick}");
        // The drag is linear in the stream and along it.
        let f = s.post_drag_per_length(1e-6, DVec2::new(0.0, 1e-3));
        let g = s.post_drag_per_length(1e-6, DVec2::new(2e-3, 0.0));
        assert!(f.x == 0.0 && f.y > 0.0 && g.y == 0.0 && (g.x - 2.0 * f.y).abs() < 1e-18);
    }
}
