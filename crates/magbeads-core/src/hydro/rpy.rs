//! Mobility tensors for the coming `rpy-slit` model (not yet a drag model of the run): the
//! Rotne–Prager–Yamakawa pair mobility of equal spheres and the self-mobility of a sphere near
//! a no-slip plate (Rotne–Prager–Blake, Swan & Brady 2007; physics.md §11), with both plates of
//! a slit superposed. `held_drags` uses them for a held group of beads in a flow, for the
//! comparison with the reference solver in `examples/slit_reference.rs`.

use glam::{DMat3, DVec3};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

/// RPY mobility (m/(N·s)) of sphere i from a force on sphere j, both of radius `a` (m), at
/// offset `r` = r_i − r_j (m): for |r| ≥ 2a (1/8πηr)[(1 + 2a²/3r²)I + (1 − 2a²/r²)r̂r̂], and
/// the overlapping form (1/6πηa)[(1 − 9r/32a)I + (3r/32a)r̂r̂] inside.
pub fn pair_mobility(r: DVec3, a: f64, viscosity: f64) -> DMat3 {
    let d = r.length();
    let u = r / d;
    let rr = DMat3::from_cols(u * u.x, u * u.y, u * u.z);
    if d >= 2.0 * a {
        let s = (a / d).powi(2);
        ((1.0 + 2.0 * s / 3.0) * DMat3::IDENTITY + (1.0 - 2.0 * s) * rr)
            / (8.0 * PI * viscosity * d)
    } else {
        let x = d / a;
        ((1.0 - 9.0 * x / 32.0) * DMat3::IDENTITY + (3.0 * x / 32.0) * rr)
            / (6.0 * PI * viscosity * a)
    }
}

/// Self-mobility factors (parallel, normal) of a sphere with its centre `h` radii from one
/// plate: 1 − (9/h − 2/h³ + 1/h⁵)/16 and 1 − (9/h − 4/h³ + 1/h⁵)/8 (no lubrication).
pub fn wall_factors(h: f64) -> (f64, f64) {
    (
        1.0 - (9.0 / h - 2.0 / h.powi(3) + 1.0 / h.powi(5)) / 16.0,
        1.0 - (9.0 / h - 4.0 / h.powi(3) + 1.0 / h.powi(5)) / 8.0,
    )
}

/// Self-mobility (m/(N·s)) of a sphere of radius `a` (m) at height `z` (m) in a slit of half
/// height `b` (m): the two plates' corrections superposed on 1/6πηa.
pub fn slit_self_mobility(z: f64, a: f64, b: f64, viscosity: f64) -> DMat3 {
    let (p1, n1) = wall_factors((b - z) / a);
    let (p2, n2) = wall_factors((b + z) / a);
    let (p, n) = (1.0 - (1.0 - p1) - (1.0 - p2), 1.0 - (1.0 - n1) - (1.0 - n2));
    DMat3::from_diagonal(DVec3::new(p, p, n)) / (6.0 * PI * viscosity * a)
}

/// Drags (N) on spheres of radius `a` (m) held at `centres` (m) in the flow `flow` (m/s),
/// from the grand mobility M (pairs by RPY, selves with the slit of half height `b` m, or
/// unbounded when `b` is `None`): F = M⁻¹·u.
pub fn held_drags(
    centres: &[DVec3],
    a: f64,
    b: Option<f64>,
    viscosity: f64,
    flow: &dyn Fn(DVec3) -> DVec3,
) -> Vec<DVec3> {
    let n = centres.len();
    let mut m = DMatrix::<f64>::zeros(3 * n, 3 * n);
    for i in 0..n {
        for j in 0..n {
            let block = if i == j {
                b.map_or(DMat3::IDENTITY / (6.0 * PI * viscosity * a), |b| {
                    slit_self_mobility(centres[i].z, a, b, viscosity)
                })
            } else {
                pair_mobility(centres[i] - centres[j], a, viscosity)
            };
            for (c, col) in [block.x_axis, block.y_axis, block.z_axis]
                .iter()
                .enumerate()
            {
                for (k, v) in col.to_array().iter().enumerate() {
                    m[(3 * i + k, 3 * j + c)] = *v;
                }
            }
        }
    }
    let u = DVector::from_iterator(3 * n, centres.iter().flat_map(|p| flow(*p).to_array()));
    let f = m
        .lu()
        .solve(&u)
        .expect("the RPY mobility is positive definite");
    (0..n)
        .map(|i| DVec3::new(f[3 * i], f[3 * i + 1], f[3 * i + 2]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_touching_spheres_by_rpy_are_near_stimson_and_jeffery() {
        // RPY at contact along the line: 1/(1 + 6πηa·(5/3)/(16πηa)) = 0.615 of one sphere's
        // drag, against the exact 0.6451 (and the reference solver's 0.64517).
        let (a, eta) = (1e-6, 0.015);
        let centres = [DVec3::new(0.0, 0.0, -a), DVec3::new(0.0, 0.0, a)];
        let d = held_drags(&centres, a, None, eta, &|_| DVec3::new(0.0, 0.0, 1e-3));
        let ratio = d[0].z / (6.0 * PI * eta * a * 1e-3);
        assert!((ratio - 1.0 / 1.625).abs() < 1e-12, "{ratio}");
        // The pair mobility is continuous at contact and symmetric.
        let r = DVec3::new(0.3, -0.5, 0.8).normalize() * 2.0 * a;
        let (inside, outside) = (
            pair_mobility(r * (1.0 - 1e-9), a, eta),
            pair_mobility(r, a, eta),
        );
        assert!((inside - outside)
            .abs()
            .to_cols_array()
            .iter()
            .all(|v| *v < 1e-6 * outside.x_axis.length()));
        assert!((outside - outside.transpose())
            .abs()
            .to_cols_array()
            .iter()
            .all(|v| *v < 1e-30));
    }

    #[test]
    fn the_wall_factors_follow_faxen_far_from_the_wall() {
        // Far from one plate the parallel factor is Faxén's 1 − 9/16 (a/h) + …, the normal one
        // Lorentz's 1 − 9/8 (a/h): within 1e-5 at h = 100 a.
        let (p, n) = wall_factors(100.0);
        assert!((p - (1.0 - 9.0 / 1600.0)).abs() < 1e-5 && (n - (1.0 - 9.0 / 800.0)).abs() < 1e-5);
        // Away from contact the normal factor follows Brenner's exact series (physics.md §5.2:
        // 1.413 at h/a = 3.7622, 1.125 at 10.0677) within 0.5 %; near contact it lacks
        // lubrication (2.55 against 3.036 at 1.5431).
        for (h, brenner) in [(3.7622, 1.413), (10.0677, 1.125)] {
            let k = 1.0 / wall_factors(h).1;
            assert!(
                (k / brenner - 1.0).abs() < 0.005,
                "h = {h}: {k} vs {brenner}"
            );
        }
        assert!(1.0 / wall_factors(1.5431).1 < 0.9 * 3.036);
    }
}
