//! Mobility tensors of the `rpy-slit` model ([`crate::hydro::rpy_slit`]): the
//! Rotne–Prager–Yamakawa pair mobility of equal spheres, its correction by the image system of
//! one no-slip plate (Rotne–Prager–Blake, Swan & Brady 2007; physics.md §11), and the
//! self-mobility of a sphere between two plates. `held_drags` uses the free-space pairs with
//! superposed self-mobilities for a held group of beads, for the comparison in
//! `examples/slit_reference.rs`.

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
/// height `b` (m): the two plates' corrections of the mobility superposed on 1/6πηa (singular
/// where they add up to 1; [`slit_drag_factors`] is the model's).
pub fn slit_self_mobility(z: f64, a: f64, b: f64, viscosity: f64) -> DMat3 {
    let (p1, n1) = wall_factors((b - z) / a);
    let (p2, n2) = wall_factors((b + z) / a);
    let (p, n) = (1.0 - (1.0 - p1) - (1.0 - p2), 1.0 - (1.0 - n1) - (1.0 - n2));
    DMat3::from_diagonal(DVec3::new(p, p, n)) / (6.0 * PI * viscosity * a)
}

/// Drag factors (parallel, normal) K = ζ/6πηa of a sphere whose centre is `low` and `high`
/// radii from the two plates of a slit: the plates' drag increases superposed,
/// K = K_low + K_high − 1, each by [`wall_factors`] with its distance clamped to contact (1
/// radius) — finite and at least 1 everywhere, also for a sphere that touches both plates.
pub fn slit_drag_factors(low: f64, high: f64) -> (f64, f64) {
    superposed(one_plate_self(low), one_plate_self(high))
}

/// The slit's drag factors (parallel, normal) from the one-plate mobility factors of its
/// lower and upper plate: the drag increases 1/f − 1 added.
fn superposed((pl, nl): (f64, f64), (ph, nh): (f64, f64)) -> (f64, f64) {
    (1.0 / pl + 1.0 / ph - 1.0, 1.0 / nl + 1.0 / nh - 1.0)
}

/// The change (m/(N·s)) of the pair mobility of sphere i (centre `ri`, m) from a force on
/// sphere j (`rj`), both of radius `a` (m), that one no-slip plate at z = 0 makes (fluid at
/// z > 0): the Rotne–Prager–Blake image terms of Swan & Brady (2007), with R the offset of i
/// from j's mirror image in units of a, ĥ = z_j/(a·R_z), e = R/|R|.
pub fn wall_pair_correction(ri: DVec3, rj: DVec3, a: f64, viscosity: f64) -> DMat3 {
    let big_r = DVec3::new(ri.x - rj.x, ri.y - rj.y, ri.z + rj.z) / a;
    let h = rj.z / (a * big_r.z);
    let inv = 1.0 / big_r.length();
    let (inv3, inv5) = (inv.powi(3), inv.powi(5));
    let e = big_r * inv;
    let ez2 = e.z * e.z;
    let f1 = -(3.0 * (1.0 + 2.0 * h * (1.0 - h) * ez2) * inv + 2.0 * (1.0 - 3.0 * ez2) * inv3
        - 2.0 * (1.0 - 5.0 * ez2) * inv5)
        / 3.0;
    let f2 = -(3.0 * (1.0 - 6.0 * h * (1.0 - h) * ez2) * inv - 6.0 * (1.0 - 5.0 * ez2) * inv3
        + 10.0 * (1.0 - 7.0 * ez2) * inv5)
        / 3.0;
    let f3 = e.z
        * (3.0 * h * (1.0 - 6.0 * (1.0 - h) * ez2) * inv - 6.0 * (1.0 - 5.0 * ez2) * inv3
            + 10.0 * (2.0 - 7.0 * ez2) * inv5)
        * 2.0
        / 3.0;
    let f4 = e.z * (3.0 * h * inv - 10.0 * inv5) * 2.0 / 3.0;
    let f5 = -(3.0 * h * h * ez2 * inv + 3.0 * ez2 * inv3 + (2.0 - 15.0 * ez2) * inv5) * 4.0 / 3.0;
    // Columns: the force on j; rows: the velocity of i. f3 is the column of a normal force,
    // f4 the row of the normal velocity, f5 their corner.
    let mut m =
        f1 * DMat3::IDENTITY + DMat3::from_cols(e * (f2 * e.x), e * (f2 * e.y), e * (f2 * e.z));
    m.z_axis += e * f3;
    m.x_axis.z += f4 * e.x;
    m.y_axis.z += f4 * e.y;
    m.z_axis.z += f4 * e.z + f5;
    m / (8.0 * PI * viscosity * a)
}

/// The change of the pair mobility `wall_pair_correction` makes for the plate at z = −b
/// (`upper` false) or z = +b (`upper` true) of a slit centred on z = 0, m/(N·s).
/// Heights closer to the plate than a radius are clamped to contact.
fn plate_correction(ri: DVec3, rj: DVec3, a: f64, b: f64, viscosity: f64, upper: bool) -> DMat3 {
    let clamp = |p: DVec3| DVec3::new(p.x, p.y, p.z.max(a));
    if upper {
        let flip = |p: DVec3| clamp(DVec3::new(p.x, p.y, b - p.z));
        let mirror = DMat3::from_diagonal(DVec3::new(1.0, 1.0, -1.0));
        mirror * wall_pair_correction(flip(ri), flip(rj), a, viscosity) * mirror
    } else {
        let shift = DVec3::new(0.0, 0.0, b);
        wall_pair_correction(clamp(ri + shift), clamp(rj + shift), a, viscosity)
    }
}

/// A particle's factors in the slit's grand mobility ([`slit_pair_mobility`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlitWeights {
    /// Weight w of the lower plate's one-plate mobility, (b − z)/2b clamped to [0, 1]; the
    /// upper plate's is 1 − w.
    pub lower: f64,
    /// The diagonal scale S (parallel, parallel, normal) that makes the self-mobility the
    /// slit's, 1/(6πηa·K) of [`slit_drag_factors`].
    pub scale: DVec3,
    /// The slit's drag factors K (parallel, normal) of [`slit_drag_factors`] at this height.
    pub drag: (f64, f64),
}

/// The one-plate self-mobility factors (parallel, normal) `h` radii from that plate, clamped
/// to contact.
fn one_plate_self(h: f64) -> (f64, f64) {
    wall_factors(h.max(1.0))
}

/// The weights of a particle of radius `a` (m) at height `z` (m) in a slit of half height `b`.
pub fn slit_weights(z: f64, a: f64, b: f64) -> SlitWeights {
    let lower = ((b - z) / (2.0 * b)).clamp(0.0, 1.0);
    let (low, up) = (one_plate_self((z + b) / a), one_plate_self((b - z) / a));
    let (weighted_p, weighted_n) = (
        lower * low.0 + (1.0 - lower) * up.0,
        lower * low.1 + (1.0 - lower) * up.1,
    );
    let (kp, kn) = superposed(low, up);
    let (sp, sn) = (
        (1.0 / (kp * weighted_p)).sqrt(),
        (1.0 / (kn * weighted_n)).sqrt(),
    );
    SlitWeights {
        lower,
        scale: DVec3::new(sp, sp, sn),
        drag: (kp, kn),
    }
}

/// Pair mobility (m/(N·s)) of sphere i (centre `ri`, weights `wi`) from a force on sphere j
/// (`rj`, `wj`), both of radius `a` (m), in a slit of half height `b` (m) centred on z = 0:
/// M = S·(W_low·M_low·W_low + W_up·M_up·W_up)·S, M_plate the one-plate Rotne–Prager–Blake
/// grand mobility (RPY plus the plate's images, positive definite), W = diag(√w) the
/// particles' weights of each plate (they add up to 1), S the diagonal scale that makes each
/// self-mobility the slit's. A sum of congruences of positive definite matrices, the grand
/// mobility stays positive definite; it is reciprocal, smooth in the heights, falls off as
/// 1/r³ along the slit as one plate's images do, and near a plate it is that plate's.
/// (Blending the plates' corrections by the pair's mean height loses positive definiteness
/// for dense packings; superposing both plates' corrections falls off as −1/8πηr, the wrong
/// sign and range.)
pub fn slit_pair_mobility(
    ri: DVec3,
    wi: SlitWeights,
    rj: DVec3,
    wj: SlitWeights,
    a: f64,
    b: f64,
    viscosity: f64,
) -> DMat3 {
    let free = pair_mobility(ri - rj, a, viscosity);
    let low = (wi.lower * wj.lower).sqrt();
    let up = ((1.0 - wi.lower) * (1.0 - wj.lower)).sqrt();
    let mut m = (low + up) * free;
    if low > 0.0 {
        m += low * plate_correction(ri, rj, a, b, viscosity, false);
    }
    if up > 0.0 {
        m += up * plate_correction(ri, rj, a, b, viscosity, true);
    }
    DMat3::from_diagonal(wi.scale) * m * DMat3::from_diagonal(wj.scale)
}

/// Self-mobility (m/(N·s)) of a sphere of radius `a` (m) at height `z` (m) in a slit of half
/// height `b` (m) by [`slit_drag_factors`]: diag(1/K∥, 1/K∥, 1/K⊥)/6πηa.
pub fn slit_self_mobility_by_drag(z: f64, a: f64, b: f64, viscosity: f64) -> DMat3 {
    let (p, n) = slit_drag_factors((z + b) / a, (b - z) / a);
    DMat3::from_diagonal(DVec3::new(1.0 / p, 1.0 / p, 1.0 / n)) / (6.0 * PI * viscosity * a)
}

/// Block (i, j) of the slit's grand mobility (m/(N·s)) of spheres of radius `a` (m) at
/// `centres` (m) between plates at z = ±`b` (m): the self block 1/(6πηa·K) on the diagonal,
/// [`slit_pair_mobility`] off it — the matrix of the `rpy-slit` model.
pub fn slit_block(centres: &[DVec3], i: usize, j: usize, a: f64, b: f64, viscosity: f64) -> DMat3 {
    let (ri, rj) = (centres[i], centres[j]);
    if i == j {
        slit_self_mobility_by_drag(ri.z, a, b, viscosity)
    } else {
        let (wi, wj) = (slit_weights(ri.z, a, b), slit_weights(rj.z, a, b));
        slit_pair_mobility(ri, wi, rj, wj, a, b, viscosity)
    }
}

/// The forces F (N) that hold `n` particles at rest in the flow `u` (m/s at each) when block
/// (i, j) of the grand mobility is `block(i, j)` (m/(N·s)): F = M⁻¹·u, the drag on each.
pub fn held_by_mobility(
    n: usize,
    block: impl Fn(usize, usize) -> DMat3,
    u: &[DVec3],
) -> Vec<DVec3> {
    let mut m = DMatrix::<f64>::zeros(3 * n, 3 * n);
    for i in 0..n {
        for j in 0..n {
            let b = block(i, j);
            for (c, col) in [b.x_axis, b.y_axis, b.z_axis].iter().enumerate() {
                for (k, v) in col.to_array().iter().enumerate() {
                    m[(3 * i + k, 3 * j + c)] = *v;
                }
            }
        }
    }
    let rhs = DVector::from_iterator(3 * n, u.iter().flat_map(|v| v.to_array()));
    let f = m
        .lu()
        .solve(&rhs)
        .expect("the grand mobility of separate spheres is not singular");
    (0..n)
        .map(|i| DVec3::new(f[3 * i], f[3 * i + 1], f[3 * i + 2]))
        .collect()
}

/// Drags (N) on spheres of radius `a` (m) held at `centres` (m) in the flow `flow` (m/s),
/// from the grand mobility M (pairs by free-space RPY, selves with the slit of half height `b`
/// m superposed, or unbounded when `b` is `None`): F = M⁻¹·u.
pub fn held_drags(
    centres: &[DVec3],
    a: f64,
    b: Option<f64>,
    viscosity: f64,
    flow: &dyn Fn(DVec3) -> DVec3,
) -> Vec<DVec3> {
    let u: Vec<DVec3> = centres.iter().map(|p| flow(*p)).collect();
    let block = |i: usize, j: usize| {
        if i == j {
            b.map_or(DMat3::IDENTITY / (6.0 * PI * viscosity * a), |b| {
                slit_self_mobility(centres[i].z, a, b, viscosity)
            })
        } else {
            pair_mobility(centres[i] - centres[j], a, viscosity)
        }
    };
    held_by_mobility(centres.len(), block, &u)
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

    /// Blake's (1971) mobility (m/(N·s)) at `x` of a point force at `y` above a no-slip plate
    /// at z = 0, written out independently of the Rotne–Prager–Blake code: the Stokeslet, its
    /// image, and 2h(δ_jα δ_αk − δ_j3 δ_3k) ∂/∂R_k [h R_i/R³ − (δ_i3/R + R_i R_3/R³)], the
    /// derivative by central differences.
    fn blake(x: DVec3, y: DVec3, eta: f64) -> DMat3 {
        let stokeslet = |r: DVec3| {
            let d = r.length();
            (DMat3::IDENTITY / d + DMat3::from_cols(r * r.x, r * r.y, r * r.z) / d.powi(3))
                .to_cols_array_2d()
        };
        let h = y.z;
        let image = DVec3::new(y.x, y.y, -h);
        let bracket = |r: DVec3, i: usize| {
            let d = r.length();
            let ri = r.to_array()[i];
            h * ri / d.powi(3) - (if i == 2 { 1.0 / d } else { 0.0 } + ri * r.z / d.powi(3))
        };
        let (g, gi) = (stokeslet(x - y), stokeslet(x - image));
        let big_r = x - image;
        let step = 1e-6 * big_r.length();
        let mut m = [[0.0; 3]; 3];
        for (j, column) in m.iter_mut().enumerate() {
            for (i, entry) in column.iter_mut().enumerate() {
                // g[j][i]: column j (force), row i (velocity); symmetric Stokeslets.
                let mut value = g[j][i] - gi[j][i];
                let sign = if j == 2 { -1.0 } else { 1.0 };
                let mut dr = DVec3::ZERO;
                dr[j] = step;
                let derivative = (bracket(big_r + dr, i) - bracket(big_r - dr, i)) / (2.0 * step);
                value += 2.0 * h * sign * derivative;
                *entry = value;
            }
        }
        DMat3::from_cols_array_2d(&m) / (8.0 * PI * eta)
    }

    #[test]
    fn blakes_tensor_as_written_here_vanishes_on_the_plate() {
        let (y, eta) = (DVec3::new(0.3, -0.2, 1.7), 0.015);
        for x in [DVec3::new(2.0, 1.0, 0.0), DVec3::new(-0.5, 0.4, 0.0)] {
            let m = blake(x, y, eta);
            let scale = 1.0 / (8.0 * PI * eta * (x - y).length());
            assert!(
                m.to_cols_array().iter().all(|v| v.abs() < 1e-8 * scale),
                "{m}"
            );
        }
    }

    #[test]
    fn the_plate_correction_tends_to_blakes_point_force_image_far_from_the_spheres() {
        // Spheres of 1 µm, 30–100 radii from each other and from the plate: RPY plus the
        // Rotne–Prager–Blake correction is Blake's point-force tensor to O(a²/r²).
        let (a, eta) = (1e-6, 0.015);
        for (x, y) in [
            (DVec3::new(30e-6, 10e-6, 40e-6), DVec3::new(0.0, 0.0, 30e-6)),
            (
                DVec3::new(-60e-6, 80e-6, 30e-6),
                DVec3::new(5e-6, 0.0, 50e-6),
            ),
        ] {
            let m = pair_mobility(x - y, a, eta) + wall_pair_correction(x, y, a, eta);
            let exact = blake(x, y, eta);
            let scale = exact
                .abs()
                .to_cols_array()
                .iter()
                .fold(0.0f64, |s, v| s.max(*v));
            let error = (m - exact)
                .abs()
                .to_cols_array()
                .iter()
                .fold(0.0f64, |s, v| s.max(*v));
            assert!(error < 2e-3 * scale, "{m} vs {exact}");
            // Reciprocity: the mobility of j from a force on i is the transpose.
            let back = pair_mobility(y - x, a, eta) + wall_pair_correction(y, x, a, eta);
            assert!((back.transpose() - m)
                .abs()
                .to_cols_array()
                .iter()
                .all(|v| *v < 1e-9 * scale));
        }
    }

    #[test]
    fn the_slit_pair_mobility_is_reciprocal_and_continuous_across_the_mid_plane() {
        let (a, b, eta) = (1e-6, 10e-6, 0.015);
        let scale = 1.0 / (6.0 * PI * eta * a);
        let w = |p: DVec3| slit_weights(p.z, a, b);
        let near = |ri: DVec3, rj: DVec3| slit_pair_mobility(ri, w(ri), rj, w(rj), a, b, eta);
        let (ri, rj) = (DVec3::new(0.0, 0.0, -6e-6), DVec3::new(3e-6, 2e-6, 4e-6));
        let diff = (near(ri, rj) - near(rj, ri).transpose()).abs();
        assert!(diff.to_cols_array().iter().all(|v| *v < 1e-12 * scale));
        // The pair's mean height crosses the blend's edges (±a) and the mid-plane.
        for edge in [-1e-6, 0.0, 1e-6] {
            let shift = |d: f64| DVec3::new(0.0, 0.0, 2.0 * (edge + d) + 2e-6);
            let (lo, hi) = (near(ri + shift(-1e-12), rj), near(ri + shift(1e-12), rj));
            assert!((lo - hi)
                .abs()
                .to_cols_array()
                .iter()
                .all(|v| *v < 1e-6 * scale));
        }
        // Near the plates the pair interaction is screened: a pair side by side along the
        // flow at a plate moves each other less than in free space.
        let (p, q) = (DVec3::new(0.0, 0.0, -9e-6), DVec3::new(0.0, 4e-6, -9e-6));
        assert!(near(p, q).y_axis.y < 0.5 * pair_mobility(p - q, a, eta).y_axis.y);
    }

    #[test]
    fn the_slit_grand_mobility_of_a_dense_packing_is_positive_definite() {
        // 160 touching beads, 4 × 4 columns from plate to plate: the smallest eigenvalue of
        // the grand mobility is 0.109/6πηa (the plates' corrections blended by each pair's
        // mean height instead gave −0.0097: motion that would raise the energy).
        let (a, b, eta) = (1e-6, 10e-6, 0.015);
        let mut centres = Vec::new();
        for x in 0..4 {
            for y in 0..4 {
                for z in 0..10 {
                    centres.push(DVec3::new(
                        2.0 * a * x as f64,
                        2.0 * a * y as f64,
                        -9e-6 + 2.0 * a * z as f64,
                    ));
                }
            }
        }
        let n = centres.len();
        let mut m = DMatrix::<f64>::zeros(3 * n, 3 * n);
        for i in 0..n {
            for j in 0..n {
                let c = slit_block(&centres, i, j, a, b, eta).to_cols_array_2d();
                for (col, column) in c.iter().enumerate() {
                    for (row, v) in column.iter().enumerate() {
                        m[(3 * i + row, 3 * j + col)] = *v;
                    }
                }
            }
        }
        let mu0 = 1.0 / (6.0 * PI * eta * a);
        assert!((&m - m.transpose()).abs().max() < 1e-12 * mu0);
        let smallest = nalgebra::SymmetricEigen::new(m).eigenvalues.min() / mu0;
        assert!(smallest > 0.05, "{smallest}");
        // The construction's self block S²·(w·M_low + (1 − w)·M_up) is the slit's 1/K.
        let z = -7e-6;
        let wz = slit_weights(z, a, b);
        let (pl, nl) = wall_factors(3.0);
        let (pu, nu) = wall_factors(17.0);
        let (kp, kn) = slit_drag_factors(3.0, 17.0);
        let implied_p = wz.scale.x.powi(2) * (wz.lower * pl + (1.0 - wz.lower) * pu);
        let implied_n = wz.scale.z.powi(2) * (wz.lower * nl + (1.0 - wz.lower) * nu);
        assert!((implied_p * kp - 1.0).abs() < 1e-12 && (implied_n * kn - 1.0).abs() < 1e-12);
        assert!((wz.lower - 0.85).abs() < 1e-12 && wz.scale.x < 1.0);
    }

    #[test]
    fn the_slit_self_drag_follows_faxen_between_two_plates_and_near_one() {
        // Faxén (Happel & Brenner §7-4, physics.md §5.2 and §11), 20 radii apart: midway
        // 1.1111, a quarter across 1.1489. The superposed drag increases are within 1.4 % (the
        // superposed mobilities would be 1.4 % and 2.3 % high).
        let faxen_mid = 1.0 / (1.0 - 1.004 * 0.1 + 0.418e-3 + 0.21e-4 - 0.169e-5);
        let l: f64 = 0.2;
        let faxen_quarter =
            1.0 / (1.0 - 0.6526 * l + 0.1475 * l.powi(3) - 0.131 * l.powi(4) - 0.0644 * l.powi(5));
        let mid = slit_drag_factors(10.0, 10.0).0;
        let quarter = slit_drag_factors(5.0, 15.0).0;
        assert!(
            mid / faxen_mid - 1.0 > 0.0 && mid / faxen_mid - 1.0 < 0.008,
            "{mid}"
        );
        assert!(
            quarter / faxen_quarter - 1.0 > 0.0 && quarter / faxen_quarter - 1.0 < 0.014,
            "{quarter}"
        );
        // One plate far away: Faxén's one-wall series (physics.md §5.2), 1.5 % low at h/a = 2
        // (1.365 against 1.386), within 0.3 % from h/a = 3. Near contact, no lubrication: at a gap of 0.05a Goldman, Cox & Brenner's
        // −(8/15)ln(δ/a) + 0.9588 = 2.557, the model 1.91 (25 % low).
        for (h, faxen) in [(2.0, 1.386), (3.0, 1.227), (5.0, 1.126), (10.0, 1.060)] {
            let k = slit_drag_factors(h, 1e9).0;
            let tolerance = if h < 3.0 { 0.016 } else { 0.003 };
            assert!(
                (k / faxen - 1.0).abs() < tolerance,
                "h = {h}: {k} vs {faxen}"
            );
        }
        let gcb = -(8.0 / 15.0) * 0.05f64.ln() + 0.9588;
        let k = slit_drag_factors(1.05, 1e9).0;
        assert!(k / gcb > 0.7 && k / gcb < 0.8, "{k} vs {gcb}");
        // Touching both plates (a slit of one diameter): finite, and the largest.
        let (p, n) = slit_drag_factors(1.0, 1.0);
        assert!(p == 3.0 && n == 7.0, "{p} {n}");
    }
}
