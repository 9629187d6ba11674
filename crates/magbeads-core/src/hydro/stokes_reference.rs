//! A reference Stokes solver that shares no code with the drag models: the method of
//! fundamental solutions (MFS) for held or translating spheres in unbounded fluid or between
//! two no-slip plates, in a background Stokes flow.
//!
//! The disturbance of the background is a sum of free-space Stokeslets
//! G(r) = (I/r + r rᵀ/r³)/(8πη): on a sphere inside it (at `source_depth` of the radius) and,
//! for the slit (or the lower plate alone), behind each plate (a disc of `patch_radius` in rings whose spacing grows from
//! `spacing_near` by `growth` per metre of distance from the axis up to `max_spacing`, each
//! source one spacing behind its plate). The strengths are the least-squares fit (Householder QR) of the no-slip
//! condition: on each sphere the disturbance is the sphere's velocity less the background's (at
//! Fibonacci points, `collocation_ratio` times as many as its sources), on the plates zero.
//! The drag on a sphere (force of the fluid on it) is minus the sum of its sources' strengths;
//! the background flow, itself a Stokes flow, puts no net force on a closed surface.
//!
//! The plates are a finite patch: beyond it the fluid is unbounded, which leaks a little of a
//! post's force (measured in `examples/slit_reference.rs` by growing the patch).

use faer::linalg::solvers::SolveLstsq;
use faer::Mat;
use glam::DVec3;
use std::f64::consts::PI;

/// A rigid sphere of the problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre, m.
    pub centre: DVec3,
    /// Radius, m.
    pub radius: f64,
    /// Velocity, m/s (zero: held).
    pub velocity: DVec3,
}

/// Two no-slip plates at z = ±`half_height` (or only the lower one), resolved on a finite
/// patch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plates {
    /// Half the gap, m.
    pub half_height: f64,
    /// Only the plate at z = −`half_height` (a sphere near one wall).
    pub lower_only: bool,
    /// Radius of the resolved patch around the z axis, m.
    pub patch_radius: f64,
    /// Spacing of the points at the axis, m.
    pub spacing_near: f64,
    /// Growth of the spacing per metre from the axis (dimensionless).
    pub growth: f64,
    /// Largest spacing, m.
    pub max_spacing: f64,
}

/// How finely the spheres are resolved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resolution {
    /// Stokeslets inside each sphere.
    pub sources_per_sphere: usize,
    /// Radius of the sources' sphere as a fraction of the sphere's.
    pub source_depth: f64,
    /// Collocation points per source on a sphere.
    pub collocation_ratio: f64,
}

impl Default for Resolution {
    fn default() -> Self {
        Resolution {
            sources_per_sphere: 200,
            source_depth: 0.6,
            collocation_ratio: 2.0,
        }
    }
}

/// A held column of `count` touching spheres of radius `radius` (m) on the z axis from the
/// plate at z = −`half_height` (m) upward.
pub fn held_column(count: usize, radius: f64, half_height: f64) -> Vec<Sphere> {
    (0..count)
        .map(|k| Sphere {
            centre: DVec3::new(0.0, 0.0, -half_height + radius + 2.0 * radius * k as f64),
            radius,
            velocity: DVec3::ZERO,
        })
        .collect()
}

/// `n` nearly uniform points on the unit sphere (a Fibonacci spiral).
fn fibonacci(n: usize) -> impl Iterator<Item = DVec3> {
    let golden = PI * (3.0 - 5f64.sqrt());
    (0..n).map(move |k| {
        let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
        let r = (1.0 - z * z).sqrt();
        let phi = golden * k as f64;
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    })
}

/// The points of a plate's patch (x, y) with each one's spacing, m: the axis, then rings.
fn patch(p: &Plates) -> Vec<(f64, f64, f64)> {
    let spacing = |rho: f64| (p.spacing_near + p.growth * rho).min(p.max_spacing);
    let mut out = vec![(0.0, 0.0, spacing(0.0))];
    let mut rho = spacing(0.0);
    while rho <= p.patch_radius {
        let h = spacing(rho);
        let m = ((2.0 * PI * rho / h).ceil() as usize).max(6);
        for k in 0..m {
            let t = 2.0 * PI * (k as f64 + 0.5 * (out.len() % 2) as f64) / m as f64;
            out.push((rho * t.cos(), rho * t.sin(), h));
        }
        rho += h;
    }
    out
}

/// Collocation points with the disturbance velocity they need (m, m/s), and the sources (m)
/// with the sphere each belongs to (`None`: a plate).
type Layout = (Vec<(DVec3, DVec3)>, Vec<(DVec3, Option<usize>)>);

/// Where the collocation points and the sources go.
fn layout(
    spheres: &[Sphere],
    plates: Option<&Plates>,
    background: &dyn Fn(DVec3) -> DVec3,
    res: &Resolution,
) -> Layout {
    let mut points = Vec::new();
    let mut sources = Vec::new();
    let collocation = (res.sources_per_sphere as f64 * res.collocation_ratio).ceil() as usize;
    for (i, s) in spheres.iter().enumerate() {
        for d in fibonacci(collocation) {
            let x = s.centre + s.radius * d;
            points.push((x, s.velocity - background(x)));
        }
        for d in fibonacci(res.sources_per_sphere) {
            sources.push((s.centre + res.source_depth * s.radius * d, Some(i)));
        }
    }
    if let Some(p) = plates {
        let sides: &[f64] = if p.lower_only { &[-1.0] } else { &[1.0, -1.0] };
        for &side in sides {
            for (x, y, h) in patch(p) {
                let at = DVec3::new(x, y, side * p.half_height);
                points.push((at, -background(at)));
                sources.push((DVec3::new(x, y, side * (p.half_height + h)), None));
            }
        }
    }
    (points, sources)
}

/// The drag (N: force of the fluid on each sphere) on `spheres` in the background flow
/// `background` (m/s at a point in m) of fluid of viscosity `viscosity` (Pa·s), unbounded or
/// between `plates`, resolved as `res` says.
pub fn drags(
    spheres: &[Sphere],
    plates: Option<&Plates>,
    background: &dyn Fn(DVec3) -> DVec3,
    viscosity: f64,
    res: &Resolution,
) -> Vec<DVec3> {
    let (points, sources) = layout(spheres, plates, background, res);
    let scale = spheres.iter().map(|s| s.radius).fold(0.0, f64::max);
    let (m, n) = (3 * points.len(), 3 * sources.len());
    let a = Mat::<f64>::from_fn(m, n, |row, col| {
        let (x, s) = (points[row / 3].0, sources[col / 3].0);
        let r = (x - s) / scale;
        let d = r.length();
        let (k, l) = (row % 3, col % 3);
        let delta = if k == l { 1.0 } else { 0.0 };
        (delta / d + r[k] * r[l] / (d * d * d)) / (8.0 * PI)
    });
    let b = Mat::<f64>::from_fn(m, 1, |row, _| points[row / 3].1[row % 3]);
    let q = a.qr().solve_lstsq(&b);
    // u = Σ G·F/(η·scale) with G in units of the scale: F = η·scale·q.
    let mut out = vec![DVec3::ZERO; spheres.len()];
    for (j, (_, owner)) in sources.iter().enumerate() {
        if let Some(i) = owner {
            let f = DVec3::new(q[(3 * j, 0)], q[(3 * j + 1, 0)], q[(3 * j + 2, 0)]);
            out[*i] -= viscosity * scale * f;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn still(_: DVec3) -> DVec3 {
        DVec3::ZERO
    }

    #[test]
    fn one_translating_sphere_has_stokes_drag() {
        let (a, u, eta) = (1e-6, DVec3::new(0.0, 1e-3, 0.0), 0.015);
        let s = [Sphere {
            centre: DVec3::ZERO,
            radius: a,
            velocity: u,
        }];
        let d = drags(&s, None, &still, eta, &Resolution::default())[0];
        let stokes = -6.0 * PI * eta * a * u;
        assert!(
            (d - stokes).length() < 1e-5 * stokes.length(),
            "{d} vs {stokes}"
        );
    }

    #[test]
    fn two_touching_spheres_along_their_line_have_stimson_and_jefferys_drag() {
        // Stimson & Jeffery (1926): each sphere of a touching pair moving along the line of
        // centres has 0.645 of the single sphere's drag (physics.md §11).
        let (a, u, eta) = (1e-6, DVec3::new(0.0, 0.0, 1e-3), 0.015);
        let s = [-1.0, 1.0].map(|z| Sphere {
            centre: DVec3::new(0.0, 0.0, z * a),
            radius: a,
            velocity: u,
        });
        let d = drags(&s, None, &still, eta, &Resolution::default());
        let ratio = d[0].z / (-6.0 * PI * eta * a * u.z);
        assert!((ratio - 0.6451).abs() < 0.001, "{ratio}");
        assert!((d[0] - d[1]).length() < 1e-3 * d[0].length());
    }

    #[test]
    fn a_held_chain_spanning_the_slit_feels_far_less_than_free_draining_drag() {
        // Ten touching 1 µm beads across the 20 µm slit in its Poiseuille flow (mean 460 µm/s),
        // plates resolved on a 40 µm patch (examples/slit_reference.rs: 831 pN here, 840 pN on
        // an 80 µm patch whose sphere-between-plates error is 0.2 %). Free-draining beads feel
        // 1307 pN, the "brinkman" post 910 pN (HYDRODYNAMICS.md).
        let (a, b, eta, mean) = (1e-6, 10e-6, 0.015, 460e-6);
        let flow = move |x: DVec3| DVec3::new(0.0, 1.5 * mean * (1.0 - (x.z / b).powi(2)), 0.0);
        let chain = held_column(10, a, b);
        let plates = Plates {
            half_height: b,
            lower_only: false,
            patch_radius: 40e-6,
            spacing_near: 0.5e-6,
            growth: 0.15,
            max_spacing: 5e-6,
        };
        let res = Resolution {
            sources_per_sphere: 120,
            ..Resolution::default()
        };
        let d = drags(&chain, Some(&plates), &flow, eta, &res);
        let total: f64 = d.iter().map(|v| v.y).sum();
        let free: f64 = chain
            .iter()
            .map(|s| 6.0 * PI * eta * a * flow(s.centre).y)
            .sum();
        let slit = crate::hydro::brinkman::Brinkman::new(eta, 2.0 * b);
        let post = 2.0 * b * 4.0 * PI * eta * slit.post_coefficient(a) * mean;
        assert!(free / total > 1.45, "free-draining {free:e} vs {total:e}");
        assert!(
            post / total > 1.0 && post / total < 1.12,
            "brinkman {post:e} vs {total:e}"
        );
        // The beads at the plates feel a third of the middle ones' drag, not a seventh.
        assert!(
            d[0].y / d[4].y > 0.3 && d[0].y / d[4].y < 0.45,
            "{} {}",
            d[0].y,
            d[4].y
        );
        assert!((d[0].y - d[9].y).abs() < 1e-3 * d[0].y);
        // The rpy-slit model's mobility (the same functions as its run) for the same chain:
        // 742.5 pN in total, 0.89 of this reference; 32.1 pN at a plate, 0.81 of the
        // reference's there (examples/slit_reference.rs prints the numbers).
        let centres: Vec<DVec3> = chain.iter().map(|s| s.centre).collect();
        let u: Vec<DVec3> = centres.iter().map(|p| flow(*p)).collect();
        let block = |i: usize, j: usize| crate::hydro::rpy::slit_block(&centres, i, j, a, b, eta);
        let model = crate::hydro::rpy::held_by_mobility(10, block, &u);
        let model_total: f64 = model.iter().map(|v| v.y).sum();
        assert!(
            model_total / total > 0.85 && model_total / total < 0.95,
            "rpy-slit {model_total:e} vs {total:e}"
        );
        assert!(
            model[0].y / d[0].y > 0.7 && model[0].y / d[0].y < 0.9,
            "{} {}",
            model[0].y,
            d[0].y
        );
    }

    #[test]
    fn rpy_chains_broadside_and_endwise_against_the_resolved_chains() {
        // Chains of 2 and 4 touching spheres translating along and across their axis in
        // unbounded fluid: RPY's total drag against the resolved one. Measured (per sphere, in
        // 6πηaU): endwise 0.6154 / 0.6451 and 0.4274 / 0.4428, broadside 0.6957 / 0.7247 and
        // 0.5324 / 0.5499 — RPY is 3–5 % low (no lubrication between the touching spheres).
        let (a, eta, speed) = (1e-6, 0.015, 1e-3);
        let res = Resolution {
            sources_per_sphere: 150,
            ..Resolution::default()
        };
        for n in [2, 4] {
            for direction in [DVec3::Z, DVec3::X] {
                let spheres: Vec<Sphere> = (0..n)
                    .map(|k| Sphere {
                        centre: DVec3::new(0.0, 0.0, 2.0 * a * k as f64),
                        radius: a,
                        velocity: direction * speed,
                    })
                    .collect();
                let exact: f64 = drags(&spheres, None, &still, eta, &res)
                    .iter()
                    .map(|d| -d.dot(direction))
                    .sum();
                let centres: Vec<DVec3> = spheres.iter().map(|s| s.centre).collect();
                let rpy: f64 =
                    crate::hydro::rpy::held_drags(&centres, a, None, eta, &|_| direction * speed)
                        .iter()
                        .map(|d| d.dot(direction))
                        .sum();
                let low = 1.0 - rpy / exact;
                assert!(
                    low > 0.02 && low < 0.05,
                    "{n} along {direction}: {rpy} vs {exact}"
                );
            }
        }
    }
}
