//! The magnetic particles apart: where some particles are not magnetic (a cell's nodes), the
//! dipolar solver, its tuning and mutual induction run over the magnetic ones alone, gathered
//! into a compact copy and scattered back (zero moment, field, force and torque elsewhere). A
//! particle without a moment adds exactly nothing to any dipolar sum, so this changes the sums
//! only by the order of their terms; with every particle magnetic nothing is gathered at all.

use super::species::Species;
use crate::dipole::DipoleOutput;
use glam::DVec3;

/// The pairs of `pairs` between two particles with a compact index in `local`, in those.
fn compact<'a>(local: &'a [u32], pairs: &'a [(u32, u32)]) -> impl Iterator<Item = (u32, u32)> + 'a {
    pairs.iter().filter_map(|&(i, j)| {
        let (a, b) = (local[i as usize], local[j as usize]);
        (a != u32::MAX && b != u32::MAX).then_some((a, b))
    })
}

/// The compact copy of the magnetic particles and the way back.
#[derive(Clone, Debug, Default)]
pub struct MagneticSubset {
    /// Whether some particles are not magnetic (then the copy below is in use).
    pub active: bool,
    /// Index in the full arrays of each magnetic particle.
    pub index: Vec<usize>,
    /// Their positions, m.
    pub pos: Vec<DVec3>,
    /// Their applied field, T.
    pub b_ext: Vec<DVec3>,
    /// Their moments, A·m².
    pub moment: Vec<DVec3>,
    /// The beads' field at each of them, T.
    pub field: Vec<DVec3>,
    /// Their species.
    pub species_of: Vec<u32>,
    /// The near pairs among them, in compact indices.
    pub near: Vec<(u32, u32)>,
    /// The dipolar output over them.
    pub dipoles: DipoleOutput,
    /// Compact index of each particle (u32::MAX: not magnetic).
    local: Vec<u32>,
}

impl MagneticSubset {
    /// Finds the magnetic particles of `species_of` (indices into `species`).
    pub fn refresh(&mut self, species: &[Species], species_of: &[u32]) {
        let magnetic = |k: u32| species[k as usize].is_magnetic();
        self.active = species_of.iter().any(|&k| !magnetic(k));
        self.index.clear();
        self.local.clear();
        if !self.active {
            return;
        }
        for (i, &k) in species_of.iter().enumerate() {
            self.local.push(if magnetic(k) {
                self.index.push(i);
                (self.index.len() - 1) as u32
            } else {
                u32::MAX
            });
        }
        self.species_of.clear();
        self.species_of
            .extend(self.index.iter().map(|&i| species_of[i]));
    }

    /// Copies the magnetic particles' positions out of `pos` (m).
    pub fn gather_positions(&mut self, pos: &[DVec3]) {
        self.pos.clear();
        self.pos.extend(self.index.iter().map(|&i| pos[i]));
    }

    /// Copies their applied field and moments out, and the near pairs of two magnetic
    /// particles in compact indices.
    pub fn gather_state(&mut self, b_ext: &[DVec3], moment: &[DVec3], near: &[(u32, u32)]) {
        self.b_ext.clear();
        self.b_ext.extend(self.index.iter().map(|&i| b_ext[i]));
        self.moment.clear();
        self.moment.extend(self.index.iter().map(|&i| moment[i]));
        self.near.clear();
        self.near.extend(compact(&self.local, near));
    }

    /// The pairs of `pairs` (full indices) between two magnetic particles, in compact indices.
    pub fn compact_pairs<'a>(
        &'a self,
        pairs: &'a [(u32, u32)],
    ) -> impl Iterator<Item = (u32, u32)> + 'a {
        compact(&self.local, pairs)
    }

    /// Writes the moments and the beads' field back into the full arrays of `n` particles
    /// (zero at the others).
    pub fn scatter_moments(&self, n: usize, moment: &mut Vec<DVec3>, field: &mut Vec<DVec3>) {
        scatter(&self.index, &self.moment, n, moment);
        scatter(&self.index, &self.field, n, field);
    }

    /// Writes the dipolar output back into `out` over `n` particles.
    pub fn scatter_dipoles(&self, n: usize, out: &mut DipoleOutput) {
        scatter(&self.index, &self.dipoles.field, n, &mut out.field);
        scatter(&self.index, &self.dipoles.force, n, &mut out.force);
        scatter(&self.index, &self.dipoles.torque, n, &mut out.torque);
        out.energy = self.dipoles.energy;
    }
}

/// `full` of length `n`: zero, with `part[k]` at `index[k]`.
fn scatter(index: &[usize], part: &[DVec3], n: usize, full: &mut Vec<DVec3>) {
    full.clear();
    full.resize(n, DVec3::ZERO);
    for (&i, v) in index.iter().zip(part) {
        full[i] = *v;
    }
}

#[cfg(test)]
mod tests {
    use crate::scenario::Scenario;
    use glam::DVec3;

    #[test]
    fn non_magnetic_particles_change_no_moment_or_dipolar_force_of_the_beads() {
        // Eight beads in a chain-like cluster; then the same with twenty non-magnetic
        // particles far from them: the beads' moments, dipolar field and force agree to
        // rounding, and the others carry none.
        let s = Scenario::default();
        let bead = s.bead_species();
        let beads: Vec<DVec3> = (0..8)
            .map(|k| {
                DVec3::new(
                    0.3e-6 * (k % 2) as f64,
                    2.05e-6 * k as f64,
                    0.1e-6 * k as f64,
                )
            })
            .collect();
        let mut alone = s.simulation_of(vec![bead.clone()], vec![0; 8], beads.clone());
        alone.evaluate().unwrap();
        let node = crate::dynamics::species::Species {
            name: "node".into(),
            law: crate::moment::MomentLaw::non_magnetic(),
            bead: false,
            adhesion: None,
            ..bead.clone()
        };
        // The others first, as a scenario orders a cell's nodes before the beads.
        let mut pos: Vec<DVec3> = (0..20)
            .map(|k| DVec3::new(15e-6, -30e-6 + 3e-6 * k as f64, 0.0))
            .collect();
        pos.extend(&beads);
        let mut species_of = vec![1; 20];
        species_of.extend([0; 8]);
        let mut mixed = s.simulation_of(vec![bead, node], species_of, pos);
        mixed.evaluate().unwrap();
        let close = |a: DVec3, b: DVec3| (a - b).length() <= 1e-12 * b.length().max(1e-300);
        for i in 0..8 {
            let j = i + 20;
            assert!(
                close(mixed.state.moment[j], alone.state.moment[i]),
                "moment {i}"
            );
            assert!(
                close(mixed.eval.dipoles.force[j], alone.eval.dipoles.force[i]),
                "force {i}"
            );
            assert!(
                close(mixed.eval.b_beads[j], alone.eval.b_beads[i]),
                "field {i}"
            );
        }
        for i in 0..20 {
            assert_eq!(mixed.state.moment[i], DVec3::ZERO);
            assert_eq!(mixed.eval.dipoles.force[i], DVec3::ZERO);
        }
        assert!(alone.eval.dipoles.force[0].length() > 0.0);
    }
}
