//! Physical constants (SI).

/// Vacuum permeability µ0 in T·m/A (pre-2019 exact value; the 2019 SI value differs by ~5e-10).
pub const MU0: f64 = 4.0e-7 * std::f64::consts::PI;

/// µ0/4π in T·m/A, the dipole-field prefactor.
pub const MU0_OVER_4PI: f64 = 1.0e-7;

/// Standard gravity in m/s².
pub const G_STANDARD: f64 = 9.80665;

/// Volume of a sphere of radius `r` (m) in m³.
pub fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}
