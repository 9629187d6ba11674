//! Stokes drag of an oblate spheroid (Oberbeck 1876, Perrin 1934), the closed form the drag of a
//! whole cell is compared with. Equatorial semi-axis a, polar semi-axis b < a, eccentricity
//! e = √(1 − b²/a²), viscosity η:
//! broadside (along the axis) F = 8πηa·e³ / [e√(1 − e²) − (1 − 2e²)·asin e]·v,
//! edgewise (in the equatorial plane) F = 16πηa·e³ / [(1 + 2e²)·asin e − e√(1 − e²)]·v.
//! Both tend to 6πηa for a sphere (e → 0) and to 16ηa and 32ηa/3 for a flat disc (e → 1).

/// Friction coefficients (N·s/m) of an oblate spheroid of semi-axes `a` > `b` (m) in a fluid of
/// viscosity `eta` (Pa·s): (broadside, edgewise).
pub fn oblate_spheroid_friction(eta: f64, a: f64, b: f64) -> (f64, f64) {
    let e = (1.0 - (b / a) * (b / a)).max(0.0).sqrt();
    if e < 1e-4 {
        // The series of both denominators starts with 4e³/3 and 8e³/3: the sphere.
        let sphere = 6.0 * std::f64::consts::PI * eta * a;
        return (sphere, sphere);
    }
    let (s, c) = (e.asin(), (1.0 - e * e).sqrt());
    let pi = std::f64::consts::PI;
    let broadside = 8.0 * pi * eta * a * e.powi(3) / (e * c - (1.0 - 2.0 * e * e) * s);
    let edgewise = 16.0 * pi * eta * a * e.powi(3) / ((1.0 + 2.0 * e * e) * s - e * c);
    (broadside, edgewise)
}

/// Semi-axes (m) of the oblate spheroid of the cell's diameter and volume: a = D/2,
/// b = 3V/(4πa²).
pub fn equivalent_spheroid(diameter: f64, volume: f64) -> (f64, f64) {
    let a = 0.5 * diameter;
    (a, 3.0 * volume / (4.0 * std::f64::consts::PI * a * a))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sphere_and_disc_limits() {
        let (eta, a) = (0.015, 3.91e-6);
        let sphere = 6.0 * std::f64::consts::PI * eta * a;
        let (ax, eq) = oblate_spheroid_friction(eta, a, 0.999_999 * a);
        assert!((ax / sphere - 1.0).abs() < 1e-5 && (eq / sphere - 1.0).abs() < 1e-5);
        let (ax, eq) = oblate_spheroid_friction(eta, a, 1e-9 * a);
        assert!((ax / (16.0 * eta * a) - 1.0).abs() < 1e-6, "{ax:e}");
        assert!((eq / (32.0 / 3.0 * eta * a) - 1.0).abs() < 1e-6, "{eq:e}");
    }

    #[test]
    fn a_flatter_spheroid_drags_less_edgewise_than_broadside() {
        let (eta, a) = (0.015, 3.91e-6);
        let (mut last_ax, mut last_eq) = (f64::INFINITY, f64::INFINITY);
        for ratio in [0.9, 0.7, 0.5, 0.3, 0.1] {
            let (ax, eq) = oblate_spheroid_friction(eta, a, ratio * a);
            assert!(eq < ax && ax < last_ax && eq < last_eq, "b/a = {ratio}");
            (last_ax, last_eq) = (ax, eq);
        }
        // The red blood cell: D = 7.82 µm, V = 94.1 µm³ gives b = 1.47 µm.
        let (a, b) = equivalent_spheroid(7.82e-6, 94.1e-18);
        assert!(a == 3.91e-6 && (b - 1.469e-6).abs() < 1e-9, "{b:e}");
    }
}
