//! The dipolar sum over a given list of pairs only (the near part of a split sum): the field,
//! force, torque and energy of the pairs a caller names, exact for those, nothing from the
//! others. Multi-rate stepping's inner steps use it with the watched pairs, the rest of the
//! field frozen (`dynamics::multirate`).

use super::{dipole_energy, dipole_field, dipole_force, DipoleOutput};
use glam::DVec3;

/// The dipolar sum over the pairs of [`PairSum::set_pairs`], with prefactor k (µ0/4π in SI).
#[derive(Clone, Debug, Default)]
pub struct PairSum {
    /// Prefactor of every kernel: µ0/4π (SI) or 1 (reduced units).
    pub prefactor: f64,
    pairs: Vec<(u32, u32)>,
}

impl PairSum {
    /// A sum with prefactor `prefactor` and no pairs yet.
    pub fn new(prefactor: f64) -> PairSum {
        PairSum {
            prefactor,
            pairs: Vec::new(),
        }
    }

    /// The pairs (i, j), each once, that the next evaluations sum over.
    pub fn set_pairs(&mut self, pairs: &[(u32, u32)]) {
        self.set_pairs_from(pairs.iter().copied());
    }

    /// The pairs (i, j), each once, that the next evaluations sum over, from an iterator.
    pub fn set_pairs_from(&mut self, pairs: impl IntoIterator<Item = (u32, u32)>) {
        self.pairs.clear();
        self.pairs.extend(pairs);
    }

    /// Field, force, torque and energy of the pairs, for `pos` (m) and `mom` (A·m²), into `out`.
    pub fn compute(&mut self, pos: &[DVec3], mom: &[DVec3], out: &mut DipoleOutput) {
        let k = self.prefactor;
        out.reset(pos.len());
        for &(i, j) in &self.pairs {
            let (i, j) = (i as usize, j as usize);
            let r = pos[i] - pos[j];
            out.field[i] += dipole_field(k, r, mom[j]);
            out.field[j] += dipole_field(k, -r, mom[i]);
            let f = dipole_force(k, r, mom[i], mom[j]);
            out.force[i] += f;
            out.force[j] -= f;
            out.energy += dipole_energy(k, r, mom[i], mom[j]);
        }
        for ((t, m), b) in out.torque.iter_mut().zip(mom).zip(&out.field) {
            *t = m.cross(*b);
        }
    }

    /// Only the field of the pairs at each particle (T).
    pub fn field(&mut self, pos: &[DVec3], mom: &[DVec3], field: &mut Vec<DVec3>) {
        field.clear();
        field.resize(pos.len(), DVec3::ZERO);
        pair_field(self.prefactor, pos, mom, &self.pairs, field);
    }
}

/// The field (T) at each particle of the `pairs` alone (each pair once), with prefactor
/// `prefactor`, positions `pos` (m) and moments `mom` (A·m²), into `out` (one entry per
/// particle, overwritten).
pub fn pair_field(
    prefactor: f64,
    pos: &[DVec3],
    mom: &[DVec3],
    pairs: &[(u32, u32)],
    out: &mut [DVec3],
) {
    out.fill(DVec3::ZERO);
    for &(i, j) in pairs {
        let (i, j) = (i as usize, j as usize);
        let r = pos[i] - pos[j];
        out[i] += dipole_field(prefactor, r, mom[j]);
        out[j] += dipole_field(prefactor, -r, mom[i]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dipole::DirectSum;

    #[test]
    fn every_pair_listed_equals_the_direct_sum_and_an_unlisted_pair_adds_nothing() {
        let pos = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(2.1, 0.3, -0.2),
            DVec3::new(-0.4, 1.9, 1.1),
            DVec3::new(0.7, -1.2, 2.5),
        ];
        let mom = [
            DVec3::new(0.1, 0.2, 1.0),
            DVec3::new(-0.3, 0.1, 0.9),
            DVec3::new(0.0, 0.4, 1.1),
            DVec3::new(0.2, -0.1, 0.8),
        ];
        let all: Vec<(u32, u32)> = (0..4)
            .flat_map(|i| (i + 1..4).map(move |j| (i, j)))
            .collect();
        let (mut sum, mut out, mut reference) = (
            PairSum::new(1.0),
            DipoleOutput::default(),
            DipoleOutput::default(),
        );
        sum.set_pairs(&all);
        sum.compute(&pos, &mom, &mut out);
        DirectSum::new(1.0).compute(&pos, &mom, &mut reference);
        for i in 0..4 {
            for (a, b) in [
                (out.field[i], reference.field[i]),
                (out.force[i], reference.force[i]),
                (out.torque[i], reference.torque[i]),
            ] {
                assert!((a - b).length() < 1e-12 * b.length(), "{a} vs {b}");
            }
        }
        assert!((out.energy - reference.energy).abs() < 1e-12 * reference.energy.abs());
        // Without the pair (0, 1), bead 0 feels exactly what beads 2 and 3 give it.
        sum.set_pairs(&all[1..]);
        let mut field = Vec::new();
        sum.field(&pos, &mom, &mut field);
        let expected =
            dipole_field(1.0, pos[0] - pos[2], mom[2]) + dipole_field(1.0, pos[0] - pos[3], mom[3]);
        assert!((field[0] - expected).length() < 1e-14 * expected.length());
    }
}
