//! Stage 4 (part) — the blood flow: velocity field along +y and Stokes drag on a sphere.
//!
//! Poiseuille flow of a rectangular duct (physics.md §5.3): for half-width `a` (x) and half-height
//! `b` (z), u(x, z) ∝ Σ_{n odd} n⁻³ [1 − cosh(nπx/2b)/cosh(nπa/2b)] sin(nπ(z + b)/2b), scaled so that
//! its mean over the cross-section is the scenario's mean velocity.

use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Velocity profile across the channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum FlowProfile {
    /// Plug flow: the mean velocity everywhere (the paper).
    #[default]
    Uniform,
    /// Pressure-driven flow of a rectangular duct with the same mean velocity.
    Poiseuille,
}

/// Odd terms of the duct series that are summed (error of the sum ≲ 1/(4N²) ≈ 2e-6 relative).
const SERIES_TERMS: usize = 400;

/// The flow in the channel.
#[derive(Clone, Debug, PartialEq)]
pub struct Flow {
    /// Dynamic viscosity η, Pa·s.
    pub viscosity: f64,
    /// Fluid density, kg/m³.
    pub density: f64,
    /// Mean velocity along +y over the cross-section, m/s.
    pub mean_velocity: f64,
    /// Profile.
    pub profile: FlowProfile,
    /// Channel half-width (x), m.
    pub half_width: f64,
    /// Channel half-height (z), m.
    pub half_height: f64,
    /// Series value of the mean of the un-normalised profile.
    series_mean: f64,
}

impl Flow {
    /// Flow of viscosity η (Pa·s), density (kg/m³) and mean velocity (m/s) through a channel of
    /// half-width (x) and half-height (z), in m.
    pub fn new(
        viscosity: f64,
        density: f64,
        mean_velocity: f64,
        profile: FlowProfile,
        half_width: f64,
        half_height: f64,
    ) -> Flow {
        let (a, b) = (half_width, half_height);
        let tail: f64 = (0..SERIES_TERMS)
            .map(|k| {
                let n = (2 * k + 1) as f64;
                (n * PI * a / (2.0 * b)).tanh() / n.powi(5)
            })
            .sum();
        // Mean of Σ n⁻³[…] sin(…): (π³/48)·[1 − (192 b/(π⁵ a)) Σ tanh(nπa/2b)/n⁵].
        let series_mean = PI.powi(3) / 48.0 * (1.0 - 192.0 * b / (PI.powi(5) * a) * tail);
        Flow {
            viscosity,
            density,
            mean_velocity,
            profile,
            half_width,
            half_height,
            series_mean,
        }
    }

    /// The side walls' terms ratio_n(x) = cosh(nπx/2b)/cosh(nπa/2b) for odd n = 1, 3, …,
    /// each passed to `term(n, ratio)`, until the ratio has fallen below 1e-16 (the terms
    /// decay as e^{−nπ(a − |x|)/2b}) or `SERIES_TERMS` are summed.
    fn side_wall_terms(&self, x: f64, mut term: impl FnMut(f64, f64)) {
        let (a, b) = (self.half_width, self.half_height);
        for k in 0..SERIES_TERMS {
            let n = (2 * k + 1) as f64;
            let c = n * PI / (2.0 * b);
            // cosh(c x)/cosh(c a) without overflow.
            let ratio = (c * (x.abs() - a)).exp() * (1.0 + (-2.0 * c * x.abs()).exp())
                / (1.0 + (-2.0 * c * a).exp());
            term(n, ratio);
            if ratio < 1e-16 {
                break;
            }
        }
    }

    /// Un-normalised duct series Σ_{n odd} n⁻³[1 − ratio_n(x)] sin(nθ), θ = π(z + b)/2b, at
    /// (x, z); zero outside the channel. The plates' part Σ sin(nθ)/n³ = πθ(π − θ)/8 is summed
    /// in closed form, so only the side walls' terms are, and they die out away from the walls.
    fn series(&self, x: f64, z: f64) -> f64 {
        let (a, b) = (self.half_width, self.half_height);
        if x.abs() >= a || z.abs() >= b {
            return 0.0;
        }
        let theta = PI * (z + b) / (2.0 * b);
        let mut s = PI * theta * (PI - theta) / 8.0;
        self.side_wall_terms(x, |n, ratio| s -= ratio * (n * theta).sin() / (n * n * n));
        s
    }

    /// Fluid velocity at `r` (m), in m/s (along +y).
    pub fn velocity(&self, r: DVec3) -> DVec3 {
        let u = match self.profile {
            FlowProfile::Uniform => self.mean_velocity,
            FlowProfile::Poiseuille => {
                self.mean_velocity * self.series(r.x, r.z) / self.series_mean
            }
        };
        DVec3::new(0.0, u, 0.0)
    }

    /// Depth-averaged velocity (m/s, along +y) at `x` (m) across the width: the mean of the
    /// profile over the channel's height (the plug flow's mean velocity for `Uniform`). For the
    /// duct each term's height average is ∫sin(nπ(z + b)/2b)dz/2b = 2/(nπ).
    pub fn depth_averaged_velocity(&self, x: f64) -> f64 {
        match self.profile {
            FlowProfile::Uniform => self.mean_velocity,
            FlowProfile::Poiseuille => {
                if x.abs() >= self.half_width {
                    return 0.0;
                }
                // Σ_{n odd} 2/(πn⁴) = π³/48 less the side walls' terms.
                let mut s = PI.powi(3) / 48.0;
                self.side_wall_terms(x, |n, ratio| s -= ratio * 2.0 / (PI * n.powi(4)));
                self.mean_velocity * s / self.series_mean
            }
        }
    }

    /// Translational friction coefficient 6πηa of a sphere of radius `radius` (m), N·s/m.
    pub fn friction(&self, radius: f64) -> f64 {
        6.0 * PI * self.viscosity * radius
    }

    /// Stokes drag 6πηa(u − v) on a sphere of radius `radius` (m) at `r` (m) moving with `v` (m/s), N.
    pub fn drag(&self, r: DVec3, radius: f64, v: DVec3) -> DVec3 {
        self.friction(radius) * (self.velocity(r) - v)
    }

    /// Largest fluid speed in the channel (on the axis), m/s.
    pub fn max_speed(&self) -> f64 {
        self.velocity(DVec3::ZERO).y
    }

    /// Particle Reynolds number 2aρu/η with the largest fluid speed (the paper's definition).
    pub fn particle_reynolds(&self, radius: f64) -> f64 {
        2.0 * radius * self.density * self.max_speed() / self.viscosity
    }

    /// Channel Reynolds number ρ·u_mean·D_h/η with the hydraulic diameter D_h = 4A/P.
    pub fn channel_reynolds(&self) -> f64 {
        let (w, h) = (2.0 * self.half_width, 2.0 * self.half_height);
        let dh = 2.0 * w * h / (w + h);
        self.density * self.mean_velocity * dh / self.viscosity
    }

    /// Stokes number τ_p·u/(2a) of a sphere of radius `radius` (m) and density `particle_density`
    /// (kg/m³), τ_p = m_p/(6πηa) its inertial relaxation time.
    pub fn stokes_number(&self, radius: f64, particle_density: f64) -> f64 {
        self.relaxation_time(radius, particle_density) * self.max_speed() / (2.0 * radius)
    }

    /// Inertial relaxation time m_p/(6πηa) of a sphere, s.
    pub fn relaxation_time(&self, radius: f64, particle_density: f64) -> f64 {
        particle_density * crate::constants::sphere_volume(radius) / self.friction(radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn duct(a: f64, b: f64) -> Flow {
        Flow::new(0.015, 1055.0, 1.0, FlowProfile::Poiseuille, a, b)
    }

    #[test]
    fn stokes_drag_closed_form() {
        let f = Flow::new(0.015, 1055.0, 460e-6, FlowProfile::Uniform, 25e-6, 10e-6);
        let d = f.drag(DVec3::ZERO, 1e-6, DVec3::ZERO);
        assert!((d.y - 6.0 * PI * 0.015 * 1e-6 * 460e-6).abs() < 1e-24);
        assert_eq!(
            f.drag(DVec3::ZERO, 1e-6, DVec3::new(0.0, 460e-6, 0.0)),
            DVec3::ZERO
        );
    }

    #[test]
    fn centreline_ratio_limits() {
        // Parallel plates: u_max/u_mean → 3/2; square duct ≈ 2.096.
        let wide = duct(100.0, 1.0).max_speed();
        assert!((wide - 1.5).abs() < 0.01 * 1.5, "{wide}");
        let square = duct(1.0, 1.0).max_speed();
        assert!((square - 2.096).abs() < 0.002, "{square}");
        // Orientation does not matter for the square.
        assert!(
            (duct(1.0, 1.0).velocity(DVec3::new(0.3, 0.0, -0.5)).y
                - duct(1.0, 1.0).velocity(DVec3::new(-0.5, 0.0, 0.3)).y)
                .abs()
                < 1e-5
        );
    }

    #[test]
    fn the_canonical_duct_has_the_reference_profile() {
        // physics.md §5.3 (series computed independently): for 50 × 20 µm, u_max/u_mean =
        // 1.924, and a bead touching the top wall (centre 1 µm from it) sees 0.37 u_mean.
        let f = duct(25e-6, 10e-6);
        assert!((f.max_speed() - 1.924).abs() < 5e-4, "{}", f.max_speed());
        let near_wall = f.velocity(DVec3::new(0.0, 0.0, 9e-6)).y;
        assert!((near_wall - 0.37).abs() < 5e-3, "{near_wall}");
    }

    #[test]
    fn the_series_vanishes_linearly_at_the_walls() {
        // Just inside each wall (where the series runs, not the on-wall shortcut) the velocity
        // falls linearly to zero: u(ε)/ε is the same at ε = 1 nm and 2 nm, and u(ε) → 0.
        let f = duct(25e-6, 10e-6);
        let u = |p: DVec3| f.velocity(p).y;
        for (wall, inward) in [
            (DVec3::new(0.0, 0.0, 10e-6), DVec3::new(0.0, 0.0, -1.0)),
            (DVec3::new(0.0, 0.0, -10e-6), DVec3::new(0.0, 0.0, 1.0)),
            (DVec3::new(25e-6, 0.0, 3e-6), DVec3::new(-1.0, 0.0, 0.0)),
            (DVec3::new(-25e-6, 0.0, -5e-6), DVec3::new(1.0, 0.0, 0.0)),
        ] {
            let (u1, u2) = (u(wall + 1e-9 * inward), u(wall + 2e-9 * inward));
            assert!(u1 > 0.0 && u1 < 1e-3, "{wall}: {u1}");
            assert!(
                (u1 / 1e-9 - u2 / 2e-9).abs() < 1e-3 * (u2 / 2e-9),
                "{wall}: slopes {} {}",
                u1 / 1e-9,
                u2 / 2e-9
            );
        }
    }

    #[test]
    fn mean_over_the_cross_section_is_the_mean_velocity() {
        let f = duct(25e-6, 10e-6);
        let n = 200;
        let mut sum = 0.0;
        for i in 0..n {
            for k in 0..n {
                let x = -25e-6 + (i as f64 + 0.5) * 50e-6 / n as f64;
                let z = -10e-6 + (k as f64 + 0.5) * 20e-6 / n as f64;
                sum += f.velocity(DVec3::new(x, 0.0, z)).y;
            }
        }
        assert!((sum / (n * n) as f64 - 1.0).abs() < 1e-4);
    }

    #[test]
    fn profile_solves_the_poisson_equation_with_no_slip() {
        // ∇²u = const inside (pressure-driven Stokes flow), u = 0 on the walls.
        let f = duct(25e-6, 10e-6);
        let u = |x: f64, z: f64| f.velocity(DVec3::new(x, 0.0, z)).y;
        let h = 2e-7;
        let lap = |x: f64, z: f64| {
            (u(x + h, z) + u(x - h, z) + u(x, z + h) + u(x, z - h) - 4.0 * u(x, z)) / (h * h)
        };
        let l0 = lap(0.0, 0.0);
        assert!(l0 < 0.0);
        for (x, z) in [(1e-5, 3e-6), (-2e-5, -7e-6), (2.3e-5, 8e-6)] {
            assert!(
                (lap(x, z) - l0).abs() < 2e-3 * l0.abs(),
                "{} {}",
                lap(x, z),
                l0
            );
        }
        for (x, z) in [(25e-6, 0.0), (0.0, 10e-6), (-25e-6, 5e-6), (3e-6, -10e-6)] {
            assert!(u(x, z).abs() < 1e-9);
        }
        assert!(u(24.999e-6, 0.0).abs() < 1e-3);
    }

    #[test]
    fn the_depth_average_is_the_profiles_mean_over_the_height() {
        // Midpoint quadrature of the 3-D profile over z against the series' own average, and
        // the width average of the depth average is the mean velocity.
        let f = duct(25e-6, 10e-6);
        for x in [0.0, 1.2e-5, -2.2e-5] {
            let n = 400;
            let quad: f64 = (0..n)
                .map(|k| {
                    let z = -10e-6 + (k as f64 + 0.5) * 20e-6 / n as f64;
                    f.velocity(DVec3::new(x, 0.0, z)).y
                })
                .sum::<f64>()
                / n as f64;
            let series = f.depth_averaged_velocity(x);
            assert!(
                (quad - series).abs() < 1e-5 * series,
                "{x}: {quad} {series}"
            );
        }
        let n = 2000;
        let width_mean: f64 = (0..n)
            .map(|i| f.depth_averaged_velocity(-25e-6 + (i as f64 + 0.5) * 50e-6 / n as f64))
            .sum::<f64>()
            / n as f64;
        assert!((width_mean - 1.0).abs() < 1e-5, "{width_mean}");
        // physics.md §11: the centre's depth average is 1.285× the mean in 50 × 20 µm and
        // 1.013× in 1 mm × 20 µm; plug flow is its mean everywhere.
        assert!((f.depth_averaged_velocity(0.0) - 1.285).abs() < 1e-3);
        let wide = duct(0.5e-3, 10e-6).depth_averaged_velocity(0.0);
        assert!((wide - 1.013).abs() < 1e-3, "{wide}");
        let plug = Flow::new(0.015, 1055.0, 2.0, FlowProfile::Uniform, 25e-6, 10e-6);
        assert_eq!(plug.depth_averaged_velocity(3e-6), 2.0);
    }

    #[test]
    fn dimensionless_numbers() {
        let f = Flow::new(0.015, 1055.0, 460e-6, FlowProfile::Uniform, 25e-6, 10e-6);
        // By hand: 2a·ρ·u/η = 2e-6 · 1055 · 460e-6 / 0.015 = 6.4707e-5 (physics.md §5.1: 6.5e-5).
        let re = f.particle_reynolds(1e-6);
        assert!((re - 6.4707e-5).abs() < 1e-9, "{re:e}");
        let tau = f.relaxation_time(1e-6, 1055.0);
        assert!((f.stokes_number(1e-6, 1055.0) - tau * 460e-6 / 2e-6).abs() < 1e-18);
    }
}
