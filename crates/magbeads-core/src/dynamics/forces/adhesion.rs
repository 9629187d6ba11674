//! The adhesive bonds between cell nodes and beads as a force term: each bond
//! ([`crate::dynamics::adhesion`]) pulls its node and bead together with the tension
//! k·(gap − rest) of its spring when the surface-to-surface gap exceeds the rest length, and
//! not at all below it; the bonds themselves form and break between steps.

use super::{ForceInput, ForceOutput, ForceTerm};
use crate::dynamics::{DynamicsSettings, StepLimit};
use glam::{DMat3, DVec3};

/// The force term of the adhesive bonds in the state.
#[derive(Clone, Debug, Default)]
pub struct Adhesion {
    /// The particle indices (node, bead) of the bonds at the last evaluation.
    bonded: Vec<(usize, usize)>,
}

impl ForceTerm for Adhesion {
    fn name(&self) -> &'static str {
        "adhesion"
    }

    fn add(&mut self, input: &ForceInput<'_>, out: &mut ForceOutput<'_>) {
        let index = |id: u32| input.ids.binary_search(&id).ok();
        self.bonded.clear();
        for bond in input.adhesion_bonds {
            let (Some(i), Some(j)) = (index(bond.node), index(bond.bead)) else {
                continue;
            };
            let Some(spec) = input.species[input.species_of[i] as usize].adhesion else {
                continue;
            };
            self.bonded.push((i, j));
            let d = input.pos[j] - input.pos[i];
            let r = d.length();
            let tension = spec.tension(r - input.radius[i] - input.radius[j]);
            if tension <= 0.0 {
                continue;
            }
            let n = d / r;
            out.force[i] += tension * n;
            out.force[j] -= tension * n;
            // ∂F_i/∂r_i = −k·n nᵀ − T/r·(I − n nᵀ), even in d: the same for either order.
            let nn = DMat3::from_cols(n * n.x, n * n.y, n * n.z);
            let block = -spec.bond_stiffness_n_per_m * nn - (tension / r) * (DMat3::IDENTITY - nn);
            out.blocks.add(i.min(j) as u32, i.max(j) as u32, block);
        }
    }

    /// A bond's length may change by at most `max_relative_displacement` of the smaller
    /// radius per step (its tension, and with it its breaking rate, is taken at the start).
    fn step_ratio(
        &self,
        pos: &[DVec3],
        _ids: &[u32],
        delta: &[DVec3],
        radius: &[f64],
        settings: &DynamicsSettings,
    ) -> (f64, StepLimit) {
        let mut worst = 0.0f64;
        for &(i, j) in self.bonded.iter().filter(|&&(i, j)| i.max(j) < pos.len()) {
            let before = (pos[j] - pos[i]).length();
            let after = (pos[j] + delta[j] - pos[i] - delta[i]).length();
            let limit = settings.max_relative_displacement * radius[i].min(radius[j]);
            worst = worst.max((after - before).abs() / limit);
        }
        (worst, StepLimit::BondStretch)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dipole::DipoleOutput;
    use crate::dynamics::adhesion::{AdhesionBond, AdhesionSpec};
    use crate::dynamics::forces::PairBlocks;
    use crate::dynamics::near::{LowRank, Walls};
    use crate::dynamics::species::Species;
    use crate::dynamics::DynamicsSettings;
    use glam::DVec3;

    fn spec() -> AdhesionSpec {
        crate::dynamics::adhesion::test_spec()
    }

    /// Forces and the pair block of one bond between a node (id 0, radius 0.5 µm, adhesive)
    /// at `node` and a bead (id 1, radius 1 µm) at `bead`.
    fn evaluate(node: DVec3, bead: DVec3) -> ([DVec3; 2], Option<DMat3>) {
        let species = |adhesion: Option<AdhesionSpec>| Species {
            name: "p".into(),
            radius_m: 0.5e-6,
            law: crate::moment::MomentLaw::non_magnetic(),
            friction_n_s_per_m: 1e-9,
            mass_kg: 1e-15,
            weight_n: DVec3::ZERO,
            contact_stiffness_n_per_m: 0.05,
            touches_own_kind: true,
            bead: adhesion.is_none(),
            adhesion,
        };
        let table = [species(Some(spec())), species(None)];
        let settings = DynamicsSettings::default();
        let walls = Walls {
            half_width: 1.0,
            half_height: 1.0,
        };
        let (mut force, mut diagonal) = ([DVec3::ZERO; 2], [DMat3::ZERO; 2]);
        let (mut blocks, mut contacts, mut low_rank) =
            (PairBlocks::default(), Vec::new(), LowRank::default());
        let dipoles = DipoleOutput::default();
        let bonds = [AdhesionBond { node: 0, bead: 1 }];
        let input = ForceInput {
            pos: &[node, bead],
            ids: &[0, 1],
            moment: &[],
            samples: &[],
            dipoles: &dipoles,
            pairs: &[],
            walls: &walls,
            species_of: &[0, 1],
            species: &table,
            radius: &[0.5e-6, 1e-6],
            friction: &[1e-9, 1e-9],
            stiffness: &[0.05, 0.05],
            dt: 1e-6,
            settings: &settings,
            springs: &[],
            adhesion_bonds: &bonds,
        };
        let mut out = ForceOutput {
            force: &mut force,
            diagonal: &mut diagonal,
            blocks: &mut blocks,
            contacts: &mut contacts,
            low_rank: &mut low_rank,
        };
        Adhesion::default().add(&input, &mut out);
        let mut jac = crate::dynamics::near::Jacobian::default();
        blocks.assemble(&mut jac, &mut contacts);
        (force, jac.pairs.first().map(|p| p.2))
    }

    /// Energy of the bond at node–bead distance `r` (m): k·(gap − rest)²/2 when stretched.
    fn energy(r: f64) -> f64 {
        let a = spec();
        let stretch = (r - 1.5e-6 - a.rest_length_m).max(0.0);
        0.5 * a.bond_stiffness_n_per_m * stretch * stretch
    }

    #[test]
    fn a_stretched_bond_pulls_with_minus_the_energy_gradient_and_a_compressed_one_not_at_all() {
        let bead = DVec3::ZERO;
        let dir = DVec3::new(0.3, -0.5, 0.8).normalize();
        let r = 1.5e-6 + 70e-9;
        let ([f_node, f_bead], block) = evaluate(r * dir, bead);
        let h = 1e-12;
        let slope = (energy(r + h) - energy(r - h)) / (2.0 * h);
        assert!(
            (f_node + slope * dir).length() < 1e-6 * slope.abs(),
            "{f_node}"
        );
        assert_eq!(f_node, -f_bead, "equal and opposite");
        // The block is the derivative of the node's force with respect to its position.
        let block = block.expect("a stretched bond adds its block");
        for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
            let (plus, _) = evaluate(r * dir + h * axis, bead);
            let (minus, _) = evaluate(r * dir - h * axis, bead);
            let fd = (plus[0] - minus[0]) / (2.0 * h);
            assert!((block * axis - fd).length() < 1e-5 * 1e-3, "{axis}: {fd}");
        }
        // Within the rest length, and compressed: no force, no block.
        for r in [1.5e-6 + 10e-9, 1.4e-6] {
            let ([f, _], block) = evaluate(r * dir, bead);
            assert_eq!((f, block), (DVec3::ZERO, None));
        }
    }
}
