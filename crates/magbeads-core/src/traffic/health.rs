//! The array's health after the traffic: what the cells did to the chains between the first
//! arrival and the end of the run — beads displaced against the array's own motion, chains
//! split or merged, beads washed out, the front and back moved, the gap before and after.

use crate::analysis::chains_of;
use crate::dynamics::bodies::ArraySnapshot;
use crate::dynamics::Simulation;
use glam::DVec3;
use serde::Serialize;

/// A bead counts as displaced when it moved this far more than the array's median motion, m.
pub const DISPLACED_M: f64 = 2e-6;

/// The beads' array of `sim` now.
pub fn snapshot(sim: &Simulation) -> ArraySnapshot {
    let stats = chains_of(sim);
    let s = &sim.state;
    let beads: Vec<(u32, DVec3)> = (0..s.pos.len())
        .filter(|&i| sim.species[s.species_of[i] as usize].bead)
        .map(|i| (s.ids[i], s.pos[i]))
        .collect();
    ArraySnapshot {
        front_back_y_m: front_and_back(&beads),
        time_s: s.time_s,
        washed_out: s.washed_out,
        chains: stats.chains.len(),
        mean_gap_m: stats.mean_gap_m.is_finite().then_some(stats.mean_gap_m),
        beads,
    }
}

/// The least and the largest y of `beads` (id, position in m), m; [∞, −∞] for none.
pub fn front_and_back(beads: &[(u32, DVec3)]) -> [f64; 2] {
    (beads.iter()).fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], b| {
        [lo.min(b.1.y), hi.max(b.1.y)]
    })
}

/// What the traffic did to the array.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ArrayHealth {
    /// From when, s (the first arrival).
    pub since_s: f64,
    /// Beads present at both times that moved more than [`DISPLACED_M`] beyond the median
    /// displacement of all of them (the array's drift and its response to the bias included
    /// in that median, so what is left is mostly what the cells did).
    pub beads_displaced: usize,
    /// Chains then and now.
    pub chains_before: usize,
    /// Chains now.
    pub chains_after: usize,
    /// Beads washed out since.
    pub washed_out: usize,
    /// Shift of the beads' front and back along the flow, m.
    pub front_shift_m: f64,
    /// Shift of the back, m.
    pub back_shift_m: f64,
    /// Mean gap then, m.
    pub gap_before_m: Option<f64>,
    /// Mean gap now, m.
    pub gap_after_m: Option<f64>,
}

/// The health of the array `after` against `before`.
pub fn health(before: &ArraySnapshot, after: &ArraySnapshot) -> ArrayHealth {
    let moved: Vec<DVec3> = before
        .beads
        .iter()
        .filter_map(|(id, p)| {
            let at = after.beads.binary_search_by_key(id, |b| b.0).ok()?;
            Some(after.beads[at].1 - *p)
        })
        .collect();
    let median = |f: fn(&DVec3) -> f64| {
        let mut v: Vec<f64> = moved.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    let common = DVec3::new(median(|d| d.x), median(|d| d.y), median(|d| d.z));
    ArrayHealth {
        since_s: before.time_s,
        beads_displaced: moved
            .iter()
            .filter(|d| (**d - common).length() > DISPLACED_M)
            .count(),
        chains_before: before.chains,
        chains_after: after.chains,
        washed_out: after.washed_out - before.washed_out.min(after.washed_out),
        front_shift_m: after.front_back_y_m[0] - before.front_back_y_m[0],
        back_shift_m: after.front_back_y_m[1] - before.front_back_y_m[1],
        gap_before_m: before.mean_gap_m,
        gap_after_m: after.mean_gap_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn array(beads: Vec<(u32, DVec3)>, washed_out: usize) -> ArraySnapshot {
        ArraySnapshot {
            time_s: 1.0,
            washed_out,
            chains: 2,
            mean_gap_m: Some(15e-6),
            front_back_y_m: front_and_back(&beads),
            beads,
        }
    }

    #[test]
    fn a_common_drift_displaces_no_bead_and_a_pushed_one_counts() {
        let before = array(
            (0..10)
                .map(|i| (i, DVec3::new(0.0, i as f64 * 2e-6, 0.0)))
                .collect(),
            0,
        );
        // Everything 30 µm downstream, bead 3 pushed 5 µm across, bead 9 gone.
        let after = array(
            (0..9)
                .map(|i| {
                    let push = if i == 3 {
                        DVec3::new(5e-6, 0.0, 0.0)
                    } else {
                        DVec3::ZERO
                    };
                    (i, DVec3::new(0.0, i as f64 * 2e-6 + 30e-6, 0.0) + push)
                })
                .collect(),
            1,
        );
        let h = health(&before, &after);
        assert_eq!(h.beads_displaced, 1);
        assert_eq!(h.washed_out, 1);
        assert!((h.front_shift_m - 30e-6).abs() < 1e-12);
        assert!((h.back_shift_m - (16e-6 + 30e-6 - 18e-6)).abs() < 1e-12);
    }
}
