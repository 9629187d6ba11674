//! Bonds: springs between named pairs of particles (the mesh of a blood cell). One law covers
//! the paper's and its linear extension: the tension f(δ) = k₁·δ + k_s·δ·|δ| with δ = |d| − l₀
//! the stretch of the bond (d = r_i − r_j), the force on i is −f(δ)·d/|d| and the energy
//! E = k₁δ²/2 + k_s|δ|³/3. k₁ = 0 is the paper's law F = k_s·(d/|d|)·(|d| − l₀)·|(|d| − l₀)|
//! (no stiffness at rest); k₁ > 0 is the `linear-quadratic` law with a finite small-strain
//! modulus.

use super::{ForceInput, ForceOutput, ForceTerm};
use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

/// One spring between the particles of stable ids `a` and `b`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bond {
    /// Stable id of one particle.
    pub a: u32,
    /// Stable id of the other.
    pub b: u32,
    /// Rest length l₀, m.
    pub rest_m: f64,
    /// Linear stiffness k₁, N/m.
    pub k1_n_per_m: f64,
    /// Quadratic stiffness k_s, N/m².
    pub ks_n_per_m2: f64,
}

impl Bond {
    /// Tension f(δ) at stretch `delta` (m), N (positive: stretched, pulling the ends together).
    pub fn tension(&self, delta: f64) -> f64 {
        self.k1_n_per_m * delta + self.ks_n_per_m2 * delta * delta.abs()
    }

    /// Elastic energy at length `d` (m), J.
    pub fn energy(&self, d: f64) -> f64 {
        let delta = d - self.rest_m;
        0.5 * self.k1_n_per_m * delta * delta + self.ks_n_per_m2 * delta.abs().powi(3) / 3.0
    }

    /// Force on the first particle, N, for r = r_a − r_b (m).
    pub fn force(&self, r: DVec3) -> DVec3 {
        let d = r.length();
        -self.tension(d - self.rest_m) * r / d
    }

    /// Jacobian block ∂F_a/∂r_a, N/m: −f'(δ)·n nᵀ − f(δ)/|d|·(I − n nᵀ) with n = r/|r|.
    pub fn block(&self, r: DVec3) -> DMat3 {
        let d = r.length();
        let delta = d - self.rest_m;
        let n = r / d;
        let nn = DMat3::from_cols(n * n.x, n * n.y, n * n.z);
        let slope = self.k1_n_per_m + 2.0 * self.ks_n_per_m2 * delta.abs();
        -slope * nn - (self.tension(delta) / d) * (DMat3::IDENTITY - nn)
    }
}

/// The bonds of all bodies, as a force term (forces and their Jacobian blocks).
#[derive(Clone, Debug, Default)]
pub struct Bonds {
    /// The springs.
    pub list: Vec<Bond>,
}

/// Index of the particle with stable id `id` in `ids` (sorted ascending), if it is present.
fn index_of(ids: &[u32], id: u32) -> Option<usize> {
    ids.binary_search(&id).ok()
}

impl ForceTerm for Bonds {
    fn name(&self) -> &'static str {
        "bonds"
    }

    fn add(&mut self, input: &ForceInput<'_>, out: &mut ForceOutput<'_>) {
        for bond in &self.list {
            // A bond whose particle has left the channel no longer acts.
            let (Some(i), Some(j)) = (index_of(input.ids, bond.a), index_of(input.ids, bond.b))
            else {
                continue;
            };
            let r = input.pos[i] - input.pos[j];
            let f = bond.force(r);
            out.force[i] += f;
            out.force[j] -= f;
            // The block is even in r, so the same for either order of the pair.
            out.blocks
                .add(i.min(j) as u32, i.max(j) as u32, bond.block(r));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bond(k1: f64, ks: f64) -> Bond {
        Bond {
            a: 0,
            b: 1,
            rest_m: 0.5e-6,
            k1_n_per_m: k1,
            ks_n_per_m2: ks,
        }
    }

    #[test]
    fn the_paper_law_by_hand() {
        // k_s = 500 N/m², stretched by 0.1 µm: |F| = 500·(1e-7)² = 5e-12 N, pulling back.
        let b = bond(0.0, 500.0);
        let f = b.force(DVec3::new(0.6e-6, 0.0, 0.0));
        assert!((f - DVec3::new(-5e-12, 0.0, 0.0)).length() < 1e-24);
        // Compressed by 0.1 µm: pushed apart with the same magnitude.
        let f = b.force(DVec3::new(0.0, -0.4e-6, 0.0));
        assert!((f - DVec3::new(0.0, -5e-12, 0.0)).length() < 1e-24);
        // No stiffness at rest.
        assert_eq!(b.block(DVec3::new(0.0, 0.0, 0.5e-6)), DMat3::ZERO);
    }

    #[test]
    fn force_is_minus_the_energy_gradient_and_the_block_its_derivative() {
        for b in [bond(0.0, 300.0), bond(2e-6, 200.0)] {
            for r in [
                DVec3::new(0.3e-6, 0.4e-6, 0.2e-6),
                DVec3::new(-0.2e-6, 0.1e-6, 0.3e-6),
                DVec3::new(0.0, 0.71e-6, 0.0),
            ] {
                let h = 1e-12;
                let scale = b.force(r).length().max(1e-15);
                for a in 0..3 {
                    let mut e = DVec3::ZERO;
                    e[a] = h;
                    let de = (b.energy((r + e).length()) - b.energy((r - e).length())) / (2.0 * h);
                    assert!(
                        (-de - b.force(r)[a]).abs() < 1e-6 * scale,
                        "F_{a} = {} vs −dE/dr = {}",
                        b.force(r)[a],
                        -de
                    );
                    let col = (b.force(r + e) - b.force(r - e)) / (2.0 * h);
                    let k = b.block(r).col(a);
                    let kscale = b.block(r).col(a).length().max(1.0);
                    assert!((col - k).length() < 1e-5 * kscale, "{col} vs {k}");
                }
            }
        }
    }

    #[test]
    fn internal_forces_sum_to_zero_and_a_lost_particle_drops_its_bonds() {
        use crate::dipole::DipoleOutput;
        use crate::dynamics::forces::{ForceInput, ForceOutput, PairBlocks};
        use crate::dynamics::near::{Jacobian, Walls};
        use crate::dynamics::DynamicsSettings;
        // A tetrahedron of four particles with stretched and compressed bonds.
        let pos = vec![
            DVec3::ZERO,
            DVec3::new(0.7e-6, 0.0, 0.0),
            DVec3::new(0.2e-6, 0.45e-6, 0.0),
            DVec3::new(0.1e-6, 0.2e-6, 0.55e-6),
        ];
        let mut list = Vec::new();
        for a in 0..4u32 {
            for b in a + 1..4 {
                list.push(Bond {
                    a,
                    b,
                    rest_m: 0.5e-6,
                    k1_n_per_m: 1e-6,
                    ks_n_per_m2: 400.0,
                });
            }
        }
        let mut term = Bonds { list };
        let (settings, walls) = (
            DynamicsSettings::default(),
            Walls {
                half_width: 1.0,
                half_height: 1.0,
            },
        );
        let evaluate = |term: &mut Bonds, ids: &[u32], pos: &[DVec3]| {
            let n = pos.len();
            let (mut force, mut diagonal) = (vec![DVec3::ZERO; n], vec![DMat3::ZERO; n]);
            let (mut blocks, mut contacts) = (PairBlocks::default(), Vec::new());
            let dipoles = DipoleOutput::default();
            let input = ForceInput {
                pos,
                ids,
                moment: &[],
                samples: &[],
                dipoles: &dipoles,
                pairs: &[],
                walls: &walls,
                species_of: &[],
                species: &[],
                radius: &[],
                friction: &[],
                stiffness: &[],
                dt: 1e-6,
                settings: &settings,
                springs: &[],
                adhesion_bonds: &[],
            };
            let mut out = ForceOutput {
                force: &mut force,
                diagonal: &mut diagonal,
                blocks: &mut blocks,
                contacts: &mut contacts,
                low_rank: &mut Default::default(),
            };
            term.add(&input, &mut out);
            let mut jac = Jacobian::default();
            jac.reset(n);
            blocks.assemble(&mut jac, &mut contacts);
            (force, jac)
        };
        let (force, jac) = evaluate(&mut term, &[0, 1, 2, 3], &pos);
        let total: DVec3 = force.iter().copied().sum();
        let scale: f64 = force.iter().map(|f| f.length()).sum();
        assert!(scale > 0.0 && total.length() < 1e-12 * scale, "{total}");
        assert_eq!(jac.pairs.len(), 6);
        // Particle 2 gone (washed out): its three bonds no longer act.
        let (force, jac) = evaluate(&mut term, &[0, 1, 3], &[pos[0], pos[1], pos[3]]);
        assert_eq!(jac.pairs.len(), 3);
        let total: DVec3 = force.iter().copied().sum();
        assert!(total.length() < 1e-12 * scale);
    }
}
