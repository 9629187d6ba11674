//! One uniformly charged rectangular sheet (the Coulombian building block of a cuboid magnet).
//!
//! Closed forms of `physics.md` §1.2–1.4: B = σ/(4π) ∫∫ (r − r′)/|r − r′|³ dA′, evaluated as
//! corner sums of logarithms and arctangents, with the cancellation-free rewrite
//! v + R = ρ²/(R − v) for v < 0 near the extensions of the edges.

use super::{FieldError, FieldSample};
use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A coordinate axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// x, across the channel.
    X,
    /// y, along the channel (flow direction).
    Y,
    /// z, channel height.
    Z,
}

impl Axis {
    /// Index 0, 1, 2 of the axis.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// The axis with index `i` (0, 1, 2).
    pub fn from_index(i: usize) -> Axis {
        [Axis::X, Axis::Y, Axis::Z][i]
    }

    /// Global indices of the local frame (a, b, n): two in-plane axes and the normal, cyclic so
    /// that a × b = n.
    fn frame(self) -> [usize; 3] {
        match self {
            Axis::X => [1, 2, 0],
            Axis::Y => [2, 0, 1],
            Axis::Z => [0, 1, 2],
        }
    }
}

/// A rectangle of uniform pole density σ (tesla, σ = µ0·M·n) in a plane normal to a coordinate axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChargeSheet {
    /// Centre of the rectangle, m.
    pub center: DVec3,
    /// Normal axis of the sheet's plane.
    pub normal: Axis,
    /// Half side lengths along the two in-plane axes (a, b) of the cyclic frame, m.
    pub half: [f64; 2],
    /// Pole density σ in tesla; positive σ is a north face, the field points away from it.
    pub sigma: f64,
}

/// Value and derivatives (w.r.t. t, the observer shift along a, and w) of
/// ln((a2 + R2)/(a1 + R1)) with R_j = √(a_j² + t² + w²), for a1 > a2.
struct LogPair {
    value: f64,
    d_t: f64,
    d_a: f64,
    d_w: f64,
}

/// The corner-pair logarithm of the sheet integral; `None` on an edge or corner.
fn log_pair(t: f64, a1: f64, a2: f64, w: f64) -> Option<LogPair> {
    let rho2 = t * t + w * w;
    let r1 = (a1 * a1 + rho2).sqrt();
    let r2 = (a2 * a2 + rho2).sqrt();
    if a1 <= 0.0 {
        // Both ≤ 0: a + R = ρ²/(R − a); the ρ² factors cancel in the ratio.
        let c1 = r1 - a1;
        let c2 = r2 - a2;
        if c1 <= 0.0 || c2 <= 0.0 {
            return None;
        }
        return Some(LogPair {
            value: (c1 / c2).ln(),
            d_t: t / (r1 * c1) - t / (r2 * c2),
            d_a: 1.0 / r2 - 1.0 / r1,
            d_w: w / (r1 * c1) - w / (r2 * c2),
        });
    }
    // a1 > 0: its a + R is cancellation-free.
    let s1 = a1 + r1;
    let (ln_s2, inv_rs2) = if a2 >= 0.0 {
        let s2 = a2 + r2;
        if s2 <= 0.0 {
            return None;
        }
        (s2.ln(), 1.0 / (r2 * s2))
    } else {
        if rho2 == 0.0 {
            return None;
        }
        let c2 = r2 - a2;
        (rho2.ln() - c2.ln(), c2 / (r2 * rho2))
    };
    Some(LogPair {
        value: ln_s2 - s1.ln(),
        d_t: t * inv_rs2 - t / (r1 * s1),
        d_a: 1.0 / r2 - 1.0 / r1,
        d_w: w * inv_rs2 - w / (r1 * s1),
    })
}

impl ChargeSheet {
    /// Builds a sheet from its centre (m), full size (m, exactly one component zero: that axis is
    /// the normal) and pole density (T). `None` if the size does not have exactly one zero component.
    pub fn from_size(center: DVec3, size: DVec3, sigma: f64) -> Option<ChargeSheet> {
        let s = size.to_array();
        let zeros: Vec<usize> = (0..3).filter(|&i| s[i] == 0.0).collect();
        if zeros.len() != 1 || s.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return None;
        }
        let normal = Axis::from_index(zeros[0]);
        let [ia, ib, _] = normal.frame();
        Some(ChargeSheet {
            center,
            normal,
            half: [0.5 * s[ia], 0.5 * s[ib]],
            sigma,
        })
    }

    /// Area of the sheet, m².
    pub fn area(&self) -> f64 {
        4.0 * self.half[0] * self.half[1]
    }

    /// B (T) and ∇B (T/m) of this sheet at `r` (m); `index` names the sheet in errors.
    pub fn field(&self, r: DVec3, index: usize) -> Result<FieldSample, FieldError> {
        let [ia, ib, inn] = self.normal.frame();
        let d = (r - self.center).to_array();
        let (x, y, w) = (d[ia], d[ib], d[inn]);
        let (u1, u2) = (x + self.half[0], x - self.half[0]);
        let (v1, v2) = (y + self.half[1], y - self.half[1]);
        let on_edge = || FieldError::OnEdge {
            sheet: index,
            x: r.x,
            y: r.y,
            z: r.z,
        };
        let p1 = log_pair(u1, v1, v2, w).ok_or_else(on_edge)?;
        let p2 = log_pair(u2, v1, v2, w).ok_or_else(on_edge)?;
        let q1 = log_pair(v1, u1, u2, w).ok_or_else(on_edge)?;
        let q2 = log_pair(v2, u1, u2, w).ok_or_else(on_edge)?;
        let k = self.sigma / (4.0 * PI);

        let bn = if w == 0.0 {
            if u1 > 0.0 && u2 < 0.0 && v1 > 0.0 && v2 < 0.0 {
                return Err(FieldError::OnSheet {
                    sheet: index,
                    x: r.x,
                    y: r.y,
                    z: r.z,
                });
            }
            0.0
        } else {
            let corner = |u: f64, v: f64| (u * v / (w * (u * u + v * v + w * w).sqrt())).atan();
            k * (corner(u1, v1) - corner(u1, v2) - corner(u2, v1) + corner(u2, v2))
        };
        let ba = k * (p1.value - p2.value);
        let bb = k * (q1.value - q2.value);
        let gaa = k * (p1.d_t - p2.d_t);
        let gab = k * (p1.d_a - p2.d_a);
        let gan = k * (p1.d_w - p2.d_w);
        let gbb = k * (q1.d_t - q2.d_t);
        let gbn = k * (q1.d_w - q2.d_w);
        let gnn = -(gaa + gbb);
        let local = [[gaa, gab, gan], [gab, gbb, gbn], [gan, gbn, gnn]];

        let mut b = [0.0; 3];
        b[ia] = ba;
        b[ib] = bb;
        b[inn] = bn;
        let idx = [ia, ib, inn];
        let mut g = [[0.0; 3]; 3];
        for p in 0..3 {
            for q in 0..3 {
                g[idx[p]][idx[q]] = local[p][q];
            }
        }
        // Column l of the Jacobian is ∂B/∂x_l; g is symmetric, so rows serve as columns.
        Ok(FieldSample {
            b: DVec3::from_array(b),
            grad: DMat3::from_cols_array_2d(&g),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sheet_z(z0: f64, sigma: f64) -> ChargeSheet {
        ChargeSheet::from_size(
            DVec3::new(0.0, 0.0, z0),
            DVec3::new(10e-3, 10e-3, 0.0),
            sigma,
        )
        .unwrap()
    }

    #[test]
    fn jump_of_normal_field_across_the_sheet_is_sigma() {
        let s = sheet_z(0.0, 1.6);
        for &(x, y) in &[(0.0, 0.0), (1e-3, -2e-3), (4.9e-3, 4.9e-3)] {
            let above = s.field(DVec3::new(x, y, 1e-12), 0).unwrap().b.z;
            let below = s.field(DVec3::new(x, y, -1e-12), 0).unwrap().b.z;
            assert!((above - below - 1.6).abs() < 1e-6, "{above} {below}");
            assert!((above - 0.8).abs() < 1e-6);
        }
    }

    #[test]
    fn far_field_tends_to_point_pole() {
        let s = sheet_z(0.0, 1.6);
        let q = 1.6 * s.area() / (4.0 * PI);
        for dir in [
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(1.0, 2.0, -0.5).normalize(),
        ] {
            let r = dir * 2.0;
            let b = s.field(r, 0).unwrap().b;
            let pole = q * r / r.length().powi(3);
            assert!((b - pole).length() / pole.length() < 1e-4, "{b} vs {pole}");
        }
    }

    #[test]
    fn in_plane_outside_the_sheet_has_no_normal_field() {
        let s = sheet_z(0.0, 1.0);
        let f = s.field(DVec3::new(8e-3, 1e-3, 0.0), 0).unwrap();
        assert_eq!(f.b.z, 0.0);
        assert!(f.b.x > 0.0);
    }

    #[test]
    fn edge_extension_is_finite_and_matches_nearby_points() {
        // On the extension of an edge (x = -5 mm, y < -5 mm) in the sheet plane: the naive form gives NaN.
        let s = sheet_z(0.0, 1.6);
        let on = s.field(DVec3::new(-5e-3, -8e-3, 0.0), 0).unwrap();
        assert!(on.b.is_finite() && on.grad.is_finite());
        let near = s.field(DVec3::new(-5e-3, -8e-3, 1e-12), 0).unwrap();
        assert!((on.b - near.b).length() < 1e-9);
        // Continuity across the extension line from all four sides.
        for (dx, dz) in [(1e-9, 0.0), (-1e-9, 0.0), (0.0, 1e-9), (0.0, -1e-9)] {
            let p = s.field(DVec3::new(-5e-3 + dx, -8e-3, dz), 0).unwrap();
            assert!((p.b.x - on.b.x).abs() < 1e-6 && (p.b.y - on.b.y).abs() < 1e-6);
        }
    }

    #[test]
    fn edges_corners_and_surface_are_reported_not_nan() {
        let s = sheet_z(0.0, 1.6);
        assert!(matches!(
            s.field(DVec3::new(-5e-3, 0.0, 0.0), 3),
            Err(FieldError::OnEdge { sheet: 3, .. })
        ));
        assert!(matches!(
            s.field(DVec3::new(5e-3, 5e-3, 0.0), 0),
            Err(FieldError::OnEdge { .. })
        ));
        assert!(matches!(
            s.field(DVec3::new(1e-3, 1e-3, 0.0), 0),
            Err(FieldError::OnSheet { .. })
        ));
    }

    #[test]
    fn rotated_sheets_agree_with_the_z_sheet() {
        // The same physical sheet expressed with normal x and normal y, by cyclic relabelling.
        let sz = ChargeSheet::from_size(
            DVec3::new(0.1e-3, 0.2e-3, 0.3e-3),
            DVec3::new(2e-3, 3e-3, 0.0),
            1.2,
        )
        .unwrap();
        let sx = ChargeSheet::from_size(
            DVec3::new(0.3e-3, 0.1e-3, 0.2e-3),
            DVec3::new(0.0, 2e-3, 3e-3),
            1.2,
        )
        .unwrap();
        let sy = ChargeSheet::from_size(
            DVec3::new(0.2e-3, 0.3e-3, 0.1e-3),
            DVec3::new(3e-3, 0.0, 2e-3),
            1.2,
        )
        .unwrap();
        let r = DVec3::new(0.7e-3, -1.1e-3, 0.9e-3);
        let fz = sz.field(r, 0).unwrap();
        let fx = sx.field(DVec3::new(r.z, r.x, r.y), 0).unwrap();
        let fy = sy.field(DVec3::new(r.y, r.z, r.x), 0).unwrap();
        assert!((fz.b - DVec3::new(fx.b.y, fx.b.z, fx.b.x)).length() < 1e-14);
        assert!((fz.b - DVec3::new(fy.b.z, fy.b.x, fy.b.y)).length() < 1e-14);
        assert!((fz.grad.col(0).x - fx.grad.col(1).y).abs() < 1e-9);
        assert!((fz.grad.col(1).z - fy.grad.col(0).y).abs() < 1e-9);
    }

    #[test]
    fn from_size_needs_exactly_one_zero_extent() {
        assert!(ChargeSheet::from_size(DVec3::ZERO, DVec3::new(1.0, 1.0, 1.0), 1.0).is_none());
        assert!(ChargeSheet::from_size(DVec3::ZERO, DVec3::new(1.0, 0.0, 0.0), 1.0).is_none());
        assert!(ChargeSheet::from_size(DVec3::ZERO, DVec3::new(-1.0, 1.0, 0.0), 1.0).is_none());
        let s = ChargeSheet::from_size(DVec3::ZERO, DVec3::new(0.0, 1.0, 2.0), 1.0).unwrap();
        assert_eq!(s.normal, Axis::X);
        assert_eq!(s.half, [0.5, 1.0]);
    }
}
