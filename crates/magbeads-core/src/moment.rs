//! Stage 2 — induced moments: m = V·M(B_loc), M ∥ B_loc, with the magnetisation law of the beads.
//!
//! Laws (physics.md §2.4–2.5), all with initial slope χ, written for the polarisation J = µ0·M (T)
//! as a function of the field b acting on the material (T):
//! clip J = min(χ b, Js) (the paper's, default); Fröhlich–Kennelly J = χ Js b/(Js + χ b);
//! Langevin J = Js·L(3χ b/Js). With `demagnetization` the material sees the internal field
//! b0 − J/3 of a sphere, so J = f(b0 − J/3) is solved (for the clip law J = min(χ_e b0, Js),
//! χ_e = 3χ/(3 + χ)).

use crate::constants::{sphere_volume, MU0};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Saturation behaviour of the bead material.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Saturation {
    /// Linear up to saturation, then constant (the paper's model).
    #[default]
    Clip,
    /// Fröhlich–Kennelly: J = χ Js b/(Js + χ b).
    FroehlichKennelly,
    /// Langevin: J = Js·L(3χ b/Js), L(x) = coth x − 1/x.
    Langevin,
}

/// How a bead's moment follows the local field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MomentLaw {
    /// Bead volume, m³.
    pub volume: f64,
    /// Initial (intrinsic or apparent) susceptibility χ, dimensionless.
    pub chi: f64,
    /// Saturation polarisation Js = µ0·Ms, T.
    pub saturation: f64,
    /// Saturation model.
    pub model: Saturation,
    /// Apply the demagnetising field of a sphere (χ is then the intrinsic susceptibility).
    pub demagnetization: bool,
}

/// Langevin function L(x) = coth x − 1/x, accurate near 0.
fn langevin(x: f64) -> f64 {
    if x.abs() < 1e-3 {
        x / 3.0 - x * x * x / 45.0
    } else {
        1.0 / x.tanh() - 1.0 / x
    }
}

impl MomentLaw {
    /// Law for a sphere of radius `radius` (m).
    pub fn sphere(
        radius: f64,
        chi: f64,
        saturation: f64,
        model: Saturation,
        demagnetization: bool,
    ) -> Self {
        MomentLaw {
            volume: sphere_volume(radius),
            chi,
            saturation,
            model,
            demagnetization,
        }
    }

    /// Material law J(b) in T for the field b ≥ 0 (T) acting on the material.
    fn material(&self, b: f64) -> f64 {
        let (chi, js) = (self.chi, self.saturation);
        match self.model {
            Saturation::Clip => (chi * b).min(js),
            Saturation::FroehlichKennelly => chi * js * b / (js + chi * b),
            Saturation::Langevin => js * langevin(3.0 * chi * b / js),
        }
    }

    /// Effective small-field susceptibility J/b0 of the sphere: χ, or 3χ/(3 + χ) with demagnetisation.
    pub fn effective_chi(&self) -> f64 {
        if self.demagnetization {
            3.0 * self.chi / (3.0 + self.chi)
        } else {
            self.chi
        }
    }

    /// Polarisation |J| (T) of the bead in an applied field of magnitude `b0` (T).
    pub fn polarization(&self, b0: f64) -> f64 {
        if self.chi == 0.0 || b0 <= 0.0 {
            return 0.0;
        }
        if !self.demagnetization {
            return self.material(b0);
        }
        if self.model == Saturation::Clip {
            return (self.effective_chi() * b0).min(self.saturation);
        }
        // g(J) = f(b0 − J/3) − J is strictly decreasing: bisection on [0, min(Js, χ b0)].
        let (mut lo, mut hi) = (0.0, self.saturation.min(self.chi * b0));
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if self.material(b0 - mid / 3.0) > mid {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo <= 1e-15 * hi {
                break;
            }
        }
        0.5 * (lo + hi)
    }

    /// Moment m = V·J(|B|)/µ0 · B̂ in A·m² for the local field `b` (T).
    pub fn moment(&self, b: DVec3) -> DVec3 {
        let mag = b.length();
        if mag == 0.0 {
            return DVec3::ZERO;
        }
        b * (self.volume * self.polarization(mag) / (MU0 * mag))
    }

    /// Saturation moment V·Js/µ0, A·m².
    pub fn saturation_moment(&self) -> f64 {
        self.volume * self.saturation / MU0
    }

    /// The law of a non-magnetic particle: no moment in any field.
    pub fn non_magnetic() -> Self {
        MomentLaw {
            volume: 0.0,
            chi: 0.0,
            saturation: 1.0,
            model: Saturation::Clip,
            demagnetization: false,
        }
    }
}

/// The moment laws of a set of particles: one law per species, and each particle's species.
#[derive(Clone, Copy, Debug)]
pub struct Materials<'a> {
    /// Law of each species.
    pub laws: &'a [MomentLaw],
    /// Species of each particle (index into `laws`).
    pub species_of: &'a [u32],
}

impl Materials<'_> {
    /// Moment of particle `i` in the local field `b` (T), A·m².
    pub fn moment(&self, i: usize, b: DVec3) -> DVec3 {
        self.laws[self.species_of[i] as usize].moment(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law(model: Saturation, demag: bool) -> MomentLaw {
        MomentLaw::sphere(1e-6, 0.4, 1.0, model, demag)
    }

    #[test]
    fn langevin_law_at_several_fields_matches_its_closed_form() {
        // J = Js·L(3χb/Js), L(x) = coth x − 1/x, written here with exponentials; no demagnetisation.
        let (chi, js) = (0.4, 1.0);
        let law = MomentLaw::sphere(1e-6, chi, js, Saturation::Langevin, false);
        let v = crate::constants::sphere_volume(1e-6);
        for b in [0.05, 0.3, 1.0, 2.5, 8.0] {
            let x: f64 = 3.0 * chi * b / js;
            let coth = ((2.0 * x).exp() + 1.0) / ((2.0 * x).exp() - 1.0);
            let j = js * (coth - 1.0 / x);
            let m = law.moment(DVec3::new(0.0, b, 0.0));
            let expected = v * j / crate::constants::MU0;
            assert!(
                (m.y - expected).abs() < 1e-12 * expected,
                "b = {b}: {} vs {expected}",
                m.y
            );
            assert!(m.x == 0.0 && m.z == 0.0);
        }
        // By hand at 1 T: L(1.2) = coth 1.2 − 1/1.2 = 0.36621 T (a tanh law would give 0.834 T).
        let m = law.moment(DVec3::new(0.0, 1.0, 0.0)).y;
        assert!((m * crate::constants::MU0 / v - 0.36621).abs() < 1e-5);
    }

    #[test]
    fn clip_is_linear_then_saturates_along_the_field() {
        let l = law(Saturation::Clip, false);
        let b = DVec3::new(0.3, -0.4, 1.2);
        let m = l.moment(b);
        let expected = l.volume * 0.4 * b / MU0;
        assert!((m - expected).length() < 1e-12 * expected.length());
        let big = DVec3::new(0.0, 0.0, 5.0);
        assert!((l.moment(big).z - l.saturation_moment()).abs() < 1e-25);
        assert!(l.moment(-big).z < 0.0);
        assert_eq!(l.moment(DVec3::ZERO), DVec3::ZERO);
    }

    #[test]
    fn all_laws_share_the_initial_slope_and_the_saturation() {
        for model in [
            Saturation::Clip,
            Saturation::FroehlichKennelly,
            Saturation::Langevin,
        ] {
            let l = law(model, false);
            let slope = l.polarization(1e-6) / 1e-6;
            assert!((slope - 0.4).abs() < 1e-4, "{model:?} slope {slope}");
            let high = l.polarization(1e5);
            assert!((high - 1.0).abs() < 1e-3 && high <= 1.0, "{model:?} {high}");
            // Monotone.
            let mut last = 0.0;
            for k in 1..100 {
                let j = l.polarization(k as f64 * 0.05);
                assert!(j >= last);
                last = j;
            }
        }
    }

    #[test]
    fn froehlich_kennelly_half_saturation_point() {
        // J = Js/2 where χ b = Js.
        let l = law(Saturation::FroehlichKennelly, false);
        assert!((l.polarization(2.5) - 0.5).abs() < 1e-14);
    }

    #[test]
    fn demagnetised_sphere_has_effective_susceptibility() {
        let l = law(Saturation::Clip, true);
        let chi_e = 3.0 * 0.4 / 3.4;
        assert!((l.polarization(1.0) - chi_e).abs() < 1e-15);
        // J satisfies J = χ (b0 − J/3) exactly in the linear range, for every law at small field.
        for model in [Saturation::FroehlichKennelly, Saturation::Langevin] {
            let l = law(model, true);
            let j = l.polarization(1.0);
            assert!((j - l.material(1.0 - j / 3.0)).abs() < 1e-13, "{model:?}");
            assert!((l.polarization(1e-6) / 1e-6 - chi_e).abs() < 1e-4);
        }
    }
}
