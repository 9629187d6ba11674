//! The magnet as a whole: a list of charge sheets plus a uniform bias field.

use super::{ChargeSheet, FieldError, FieldSample};
use glam::DVec3;

/// The applied field of a scenario: charge sheets (from the scenario's sheets and cuboids) and
/// a uniform bias B (T).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Magnet {
    /// All charge sheets.
    pub sheets: Vec<ChargeSheet>,
    /// Uniform bias flux density, T.
    pub bias: DVec3,
}

impl Magnet {
    /// B (T) and ∇B (T/m) of all sheets plus the bias at `r` (m).
    pub fn field(&self, r: DVec3) -> Result<FieldSample, FieldError> {
        let mut f = FieldSample {
            b: self.bias,
            ..FieldSample::ZERO
        };
        for (i, s) in self.sheets.iter().enumerate() {
            let part = s.field(r, i)?;
            if !part.is_finite() {
                return Err(FieldError::NotFinite {
                    sheet: i,
                    x: r.x,
                    y: r.y,
                    z: r.z,
                });
            }
            f += part;
        }
        Ok(f)
    }

    /// The same magnet with another bias (T).
    pub fn with_bias(&self, bias: DVec3) -> Magnet {
        Magnet {
            sheets: self.sheets.clone(),
            bias,
        }
    }
}

/// The charge sheets σ = J·n̂ on the faces of a uniformly polarised cuboid: centre (m),
/// full size (m, all positive) and polarisation J = µ0·M (T). Faces with σ = 0 are left out.
pub fn cuboid_sheets(center: DVec3, size: DVec3, polarization: DVec3) -> Vec<ChargeSheet> {
    let mut out = Vec::new();
    for axis in 0..3 {
        let j = polarization[axis];
        if j == 0.0 {
            continue;
        }
        let mut face = size;
        face[axis] = 0.0;
        for sign in [1.0, -1.0] {
            let mut c = center;
            c[axis] += sign * 0.5 * size[axis];
            if let Some(s) = ChargeSheet::from_size(c, face, sign * j) {
                out.push(s);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constants::{MU0, MU0_OVER_4PI};
    use std::path::PathBuf;

    /// The canonical magnet of scenario.md, written out here independently of the scenario module.
    fn canonical() -> Magnet {
        let size = DVec3::new(10e-3, 10e-3, 0.0);
        let d = 10e-6 + 2e-3;
        Magnet {
            sheets: vec![
                ChargeSheet::from_size(DVec3::new(0.0, 0.0, -d), size, 1.6).unwrap(),
                ChargeSheet::from_size(DVec3::new(0.0, 0.0, d), size, -1.6).unwrap(),
            ],
            bias: DVec3::ZERO,
        }
    }

    fn testdata(name: &str) -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(name)
    }

    #[test]
    fn matches_quadrature_test_vectors() {
        let text = std::fs::read_to_string(testdata("sheets_field.csv"))
            .expect("tests/data/sheets_field.csv");
        let m = canonical();
        let mut rows = 0;
        for line in text.lines().skip(1) {
            let v: Vec<f64> = line.split(',').map(|s| s.trim().parse().unwrap()).collect();
            let b = m.field(DVec3::new(v[0], v[1], v[2])).unwrap().b;
            let reference = DVec3::new(v[3], v[4], v[5]);
            for k in 0..3 {
                let tol = 1e-10 + 1e-9 * reference[k].abs();
                assert!(
                    (b[k] - reference[k]).abs() <= tol,
                    "row {rows} comp {k}: {} vs {}",
                    b[k],
                    reference[k]
                );
            }
            rows += 1;
        }
        assert!(rows >= 10);
    }

    #[test]
    fn a_point_too_far_for_double_precision_is_an_error_not_a_nan() {
        let m = canonical();
        assert!(m.field(DVec3::new(1e9, 0.0, 0.0)).unwrap().is_finite());
        assert!(matches!(
            m.field(DVec3::new(1e300, 0.0, 0.0)),
            Err(FieldError::NotFinite { sheet: 0, .. })
        ));
        assert!(matches!(
            m.field(DVec3::new(0.0, 1e200, 0.0)),
            Err(FieldError::NotFinite { .. })
        ));
    }

    #[test]
    fn centre_field_matches_two_sheet_closed_form() {
        let (a, d, s): (f64, f64, f64) = (5e-3, 2.01e-3, 1.6);
        let closed =
            2.0 * s / std::f64::consts::PI * (a * a / (d * (2.0 * a * a + d * d).sqrt())).atan();
        let b = canonical().field(DVec3::ZERO).unwrap().b;
        assert!((b.z - closed).abs() < 1e-12 && b.x == 0.0 && b.y == 0.0);
    }

    /// Central finite difference of B along axis l.
    fn fd_column(m: &Magnet, r: DVec3, l: usize, h: f64) -> DVec3 {
        let mut e = DVec3::ZERO;
        e[l] = h;
        (m.field(r + e).unwrap().b - m.field(r - e).unwrap().b) / (2.0 * h)
    }

    fn sample_points() -> Vec<DVec3> {
        vec![
            DVec3::new(2.5e-5, 4e-3, 1e-5),
            DVec3::new(-1e-5, -3e-3, 7e-6),
            DVec3::new(1e-3, 6e-3, -1.5e-3),
            DVec3::new(-4.8e-3, 5.2e-3, 1.9e-3),
            DVec3::new(0.0, 1e-2, 0.0),
        ]
    }

    #[test]
    fn gradient_matches_finite_differences_and_is_symmetric_traceless() {
        let m = canonical();
        for r in sample_points() {
            let f = m.field(r).unwrap();
            let scale = f
                .grad
                .to_cols_array()
                .iter()
                .fold(1.0f64, |a, v| a.max(v.abs()));
            for l in 0..3 {
                let fd = fd_column(&m, r, l, 1e-7);
                let err = (fd - f.grad.col(l)).abs().max_element();
                assert!(
                    err < 1e-6 * scale,
                    "at {r}: col {l} fd {fd} analytic {}",
                    f.grad.col(l)
                );
            }
            // Symmetric and traceless by construction of the block (a guard, not a check of
            // the physics); the finite differences above are the independent check.
            let g = f.grad;
            let asym = (g - g.transpose())
                .to_cols_array()
                .iter()
                .fold(0.0f64, |a, v| a.max(v.abs()));
            assert!(asym < 1e-12 * scale);
            let trace = g.col(0).x + g.col(1).y + g.col(2).z;
            assert!(trace.abs() < 1e-12 * scale);
        }
    }

    #[test]
    fn finite_differences_show_div_and_curl_free() {
        // Independent of the closed-form gradient: div B and curl B from central differences of B.
        let m = canonical();
        for r in sample_points() {
            let c: Vec<DVec3> = (0..3).map(|l| fd_column(&m, r, l, 1e-7)).collect();
            let scale = c.iter().map(|v| v.abs().max_element()).fold(1.0, f64::max);
            let div = c[0].x + c[1].y + c[2].z;
            let curl = DVec3::new(c[1].z - c[2].y, c[2].x - c[0].z, c[0].y - c[1].x);
            assert!(div.abs() < 1e-6 * scale && curl.abs().max_element() < 1e-6 * scale);
        }
    }

    #[test]
    fn a_cuboid_with_all_three_face_normals_has_a_consistent_gradient() {
        // Oblique polarisation: charged faces normal to x, y and z. Gradient against central
        // differences of B; div B and curl B from the differences alone (outside the magnet).
        let m = Magnet {
            sheets: cuboid_sheets(
                DVec3::new(0.0, 0.0, -3e-3),
                DVec3::new(2e-3, 3e-3, 1e-3),
                DVec3::new(0.4, -0.7, 1.1),
            ),
            bias: DVec3::ZERO,
        };
        assert_eq!(m.sheets.len(), 6);
        for r in [
            DVec3::new(1.7e-3, 0.4e-3, -2.2e-3),
            DVec3::new(-0.3e-3, 2.1e-3, -3.1e-3),
            DVec3::new(1.2e-3, -1.9e-3, -4e-3),
            DVec3::new(0.2e-3, 0.1e-3, 1e-3),
        ] {
            let f = m.field(r).unwrap();
            let c: Vec<DVec3> = (0..3).map(|l| fd_column(&m, r, l, 1e-8)).collect();
            let scale = c.iter().map(|v| v.abs().max_element()).fold(1.0, f64::max);
            for (l, fd) in c.iter().enumerate() {
                let err = (*fd - f.grad.col(l)).abs().max_element();
                assert!(
                    err < 1e-6 * scale,
                    "at {r}: col {l} fd {fd} analytic {}",
                    f.grad.col(l)
                );
            }
            let div = c[0].x + c[1].y + c[2].z;
            let curl = DVec3::new(c[1].z - c[2].y, c[2].x - c[0].z, c[0].y - c[1].x);
            assert!(
                div.abs() < 1e-6 * scale && curl.abs().max_element() < 1e-6 * scale,
                "at {r}"
            );
        }
    }

    #[test]
    fn canonical_magnet_mirror_symmetries() {
        let m = canonical();
        let r = DVec3::new(1.3e-5, 2.7e-3, 4e-6);
        let f = m.field(r).unwrap().b;
        let fx = m.field(DVec3::new(-r.x, r.y, r.z)).unwrap().b;
        let fy = m.field(DVec3::new(r.x, -r.y, r.z)).unwrap().b;
        let fz = m.field(DVec3::new(r.x, r.y, -r.z)).unwrap().b;
        let tol = 1e-13;
        // x → −x flips Bx; y → −y flips By; z → −z (with σ → −σ swapped) flips Bx and By.
        assert!((fx - DVec3::new(-f.x, f.y, f.z)).abs().max_element() < tol);
        assert!((fy - DVec3::new(f.x, -f.y, f.z)).abs().max_element() < tol);
        assert!((fz - DVec3::new(-f.x, -f.y, f.z)).abs().max_element() < tol);
    }

    #[test]
    fn far_from_a_cuboid_the_field_is_a_point_dipole() {
        let (size, j) = (DVec3::new(1e-3, 2e-3, 1.5e-3), DVec3::new(0.3, -0.5, 1.2));
        let m = Magnet {
            sheets: cuboid_sheets(DVec3::ZERO, size, j),
            bias: DVec3::ZERO,
        };
        assert_eq!(m.sheets.len(), 6);
        let moment = j * size.x * size.y * size.z / MU0;
        for r in [DVec3::new(0.0, 0.0, 0.5), DVec3::new(0.3, -0.2, 0.25)] {
            let rn = r.normalize();
            let dip = MU0_OVER_4PI * (3.0 * rn * rn.dot(moment) - moment) / r.length().powi(3);
            let b = m.field(r).unwrap().b;
            assert!((b - dip).length() < 1e-4 * dip.length(), "{b} {dip}");
        }
    }

    #[test]
    fn cuboid_interior_field_of_a_cube_centre() {
        // Centre of a cube polarised along z: B = J/3 + (demag-free part) = J·(1 - N_z) with N_z = 1/3.
        let m = Magnet {
            sheets: cuboid_sheets(DVec3::ZERO, DVec3::splat(1e-3), DVec3::new(0.0, 0.0, 1.5)),
            bias: DVec3::ZERO,
        };
        // Sheets give µ0·H = −N·J = −J/3 inside; the cube's B = J + µ0·H = 2J/3.
        let hz = m.field(DVec3::ZERO).unwrap().b.z;
        assert!((hz + 0.5).abs() < 1e-12, "{hz}");
    }

    #[test]
    fn bias_adds_a_uniform_field_without_gradient() {
        let m = canonical().with_bias(DVec3::new(0.0, 0.0, 0.5));
        let f0 = canonical().field(DVec3::new(0.0, 3e-3, 0.0)).unwrap();
        let f1 = m.field(DVec3::new(0.0, 3e-3, 0.0)).unwrap();
        assert!((f1.b.z - f0.b.z - 0.5).abs() < 1e-15);
        assert_eq!(f1.grad, f0.grad);
    }
}
