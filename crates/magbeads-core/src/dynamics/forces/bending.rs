//! Bending of a triangulated membrane: one hinge per edge shared by two triangles, of energy
//! E = k_b·(φ − φ₀)²/2 with φ the dihedral angle between the two triangles and φ₀ its value at
//! rest (the OIF bending term of ESPResSo; k_b ≈ 2κ/√3 for a Helfrich modulus κ on a
//! near-equilateral mesh). The angle of the four corners (w₁, a, b, w₂), hinge a–b, is
//! φ = atan2(|b₂|·b₁·n₂, n₁·n₂) with b₁ = a − w₁, b₂ = b − a, b₃ = w₂ − b, n₁ = b₁ × b₂,
//! n₂ = b₂ × b₃; its gradient is the closed form of Blondel & Karplus (1996).

use glam::DVec3;
use std::collections::HashMap;

/// One hinge: the wing corners and the shared edge, by stable particle ids, and its rest angle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hinge {
    /// Ids of the corners (w₁, a, b, w₂): a–b the shared edge.
    pub corners: [u32; 4],
    /// Dihedral angle at rest φ₀, rad.
    pub rest_rad: f64,
}

/// The dihedral angle (rad, in (−π, π]) of four points and its gradient with respect to each,
/// rad/m; `None` where a triangle is degenerate (no normal).
pub fn dihedral(p: [DVec3; 4]) -> Option<(f64, [DVec3; 4])> {
    let (b1, b2, b3) = (p[1] - p[0], p[2] - p[1], p[3] - p[2]);
    let (n1, n2) = (b1.cross(b2), b2.cross(b3));
    let (nn1, nn2, lb2) = (n1.length_squared(), n2.length_squared(), b2.length());
    if nn1 <= 0.0 || nn2 <= 0.0 || lb2 <= 0.0 {
        return None;
    }
    let phi = (lb2 * b1.dot(n2)).atan2(n1.dot(n2));
    let g0 = -lb2 / nn1 * n1;
    let g3 = lb2 / nn2 * n2;
    let (s1, s3) = (b1.dot(b2) / (lb2 * lb2), b3.dot(b2) / (lb2 * lb2));
    let g1 = -(1.0 + s1) * g0 + s3 * g3;
    let g2 = -(g0 + g1 + g3);
    Some((phi, [g0, g1, g2, g3]))
}

/// `angle` wrapped into (−π, π], rad.
pub fn wrapped(angle: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let a = angle.rem_euclid(tau);
    if a > std::f64::consts::PI {
        a - tau
    } else {
        a
    }
}

/// The hinges of a closed surface of `triangles` (ids, consistently oriented) with rest
/// positions `rest` indexed by id: for each edge, the third corners of its two triangles.
pub fn hinges(triangles: &[[u32; 3]], rest: &[DVec3]) -> Vec<Hinge> {
    let mut third: HashMap<(u32, u32), u32> = HashMap::new();
    for t in triangles {
        for k in 0..3 {
            third.insert((t[k], t[(k + 1) % 3]), t[(k + 2) % 3]);
        }
    }
    let mut out: Vec<Hinge> = third
        .iter()
        .filter(|((a, b), _)| a < b)
        .filter_map(|(&(a, b), &w1)| {
            let w2 = *third.get(&(b, a))?;
            let corners = [w1, a, b, w2];
            let (phi, _) = dihedral(corners.map(|i| rest[i as usize]))?;
            Some(Hinge {
                corners,
                rest_rad: phi,
            })
        })
        .collect();
    out.sort_by_key(|h| (h.corners[1], h.corners[2]));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gradient_is_the_finite_difference_of_the_angle() {
        let p = [
            DVec3::new(0.1, 1.0, 0.2),
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.1, -0.1),
            DVec3::new(0.8, -0.9, 0.6),
        ];
        let (phi, grad) = dihedral(p).unwrap();
        let h = 1e-7;
        for k in 0..4 {
            for c in 0..3 {
                let (mut up, mut down) = (p, p);
                up[k][c] += h;
                down[k][c] -= h;
                let fd = (wrapped(dihedral(up).unwrap().0 - dihedral(down).unwrap().0)) / (2.0 * h);
                assert!(
                    (fd - grad[k][c]).abs() < 1e-6,
                    "corner {k}, axis {c}: {} vs {fd} (φ {phi})",
                    grad[k][c]
                );
            }
        }
        // Rigid motions leave the angle: the gradients sum to zero, and so do their torques.
        let net: DVec3 = grad.iter().copied().sum();
        let torque: DVec3 = p.iter().zip(&grad).map(|(x, g)| x.cross(*g)).sum();
        assert!(net.length() < 1e-12 && torque.length() < 1e-12);
    }

    #[test]
    fn a_flat_hinge_has_angle_zero_or_pi_and_a_fold_changes_it() {
        let flat = [
            DVec3::new(0.5, 1.0, 0.0),
            DVec3::ZERO,
            DVec3::X,
            DVec3::new(0.5, -1.0, 0.0),
        ];
        let (phi, _) = dihedral(flat).unwrap();
        assert!(phi.abs() < 1e-12 || (phi.abs() - std::f64::consts::PI).abs() < 1e-12);
        let mut folded = flat;
        folded[3].z = 1.0;
        let (psi, _) = dihedral(folded).unwrap();
        assert!((wrapped(psi - phi).abs() - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        assert!(wrapped(3.0 * std::f64::consts::PI) == std::f64::consts::PI);
    }

    #[test]
    fn every_edge_of_a_closed_mesh_is_one_hinge() {
        // A tetrahedron, outward: 6 edges, 6 hinges, each of the interior angle's supplement.
        let rest = vec![
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(1.0, -1.0, -1.0),
            DVec3::new(-1.0, 1.0, -1.0),
            DVec3::new(-1.0, -1.0, 1.0),
        ];
        let triangles = [[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]];
        let hs = hinges(&triangles, &rest);
        assert_eq!(hs.len(), 6);
        let dihedral_tetra = (1.0f64 / 3.0).acos();
        for h in &hs {
            let a = h.rest_rad.abs();
            assert!(
                (a - dihedral_tetra).abs() < 1e-12
                    || (a - (std::f64::consts::PI - dihedral_tetra)).abs() < 1e-12,
                "{a}"
            );
        }
    }
}
