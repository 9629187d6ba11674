//! Stage 5 — analysis of a configuration: chains (clusters of magnetic particles whose centres
//! are within 1.05 times the sum of their radii, union–find), their axes, lengths, thickness, spanning, and the gaps between
//! nearest-neighbour chains (scenario.md: gap = centre distance in the x-y plane minus the two
//! chains' half widths; spacing = centre distance).

use crate::union_find::{find, union};
use glam::DVec3;
use serde::Serialize;

pub use crate::chain_links::{spans_height, CHAIN_LINK_RADII};

/// One chain (a cluster of at least two beads).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Chain {
    /// Indices of the member beads (into the analysed arrays).
    pub members: Vec<usize>,
    /// Axis position x, m (mean of the members).
    pub x_m: f64,
    /// Axis position y, m.
    pub y_m: f64,
    /// Extent along z from the lowest bead's bottom to the highest bead's top, m.
    pub length_m: f64,
    /// Beads across the cross-section: the members' diameters summed over the length.
    pub thickness: f64,
    /// Half width in the x-y plane: largest member distance from the axis plus its radius, m.
    pub half_width_m: f64,
    /// Whether the chain touches both the bottom and the top wall (a member within 0.1 of its
    /// radius of each).
    pub spans_height: bool,
}

/// Summary of one configuration.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ChainStats {
    /// Chains (clusters of ≥ 2 beads).
    pub chains: Vec<Chain>,
    /// Beads belonging to no chain.
    pub singles: usize,
    /// Mean nearest-neighbour gap, m (NaN with fewer than two chains).
    pub mean_gap_m: f64,
    /// Mean nearest-neighbour centre spacing, m (NaN with fewer than two chains).
    pub mean_spacing_m: f64,
    /// Mean thickness of the chains (NaN without chains).
    pub mean_thickness: f64,
    /// Mean y of the chain axes, m (NaN without chains).
    pub mean_chain_y_m: f64,
    /// Chains that span the channel height.
    pub spanning: usize,
}

/// Analyses the magnetic particles (`magnetic[i]`) of radii `radius` (m) at `pos` in a channel
/// of half-height `half_height` (m), given all pairs closer than at least 1.05 times the sum of
/// their radii (more pairs are fine). Two magnetic particles are linked when their centres are
/// within 1.05·(a_i + a_j) (2.1 radii for equal beads); other particles are no part of a chain
/// nor singles.
pub fn chains(
    pos: &[DVec3],
    radius: &[f64],
    magnetic: &[bool],
    half_height: f64,
    pairs: &[(u32, u32)],
) -> ChainStats {
    let mut stats = ChainStats::default();
    for g in linked_groups(pos, radius, magnetic, pairs) {
        if g.len() < 2 {
            stats.singles += 1;
        } else {
            stats.chains.push(chain_of(g, pos, radius, half_height));
        }
    }
    let c = &stats.chains;
    let nc = c.len();
    stats.spanning = c.iter().filter(|ch| ch.spans_height).count();
    let mean = |f: fn(&Chain) -> f64| {
        if nc > 0 {
            c.iter().map(f).sum::<f64>() / nc as f64
        } else {
            f64::NAN
        }
    };
    stats.mean_thickness = mean(|ch| ch.thickness);
    stats.mean_chain_y_m = mean(|ch| ch.y_m);
    (stats.mean_gap_m, stats.mean_spacing_m) = nearest_neighbour_means(&stats.chains);
    stats
}

/// The groups of linked magnetic particles (within [`CHAIN_LINK_RADII`]/2 · (a_i + a_j)
/// among `pairs`), each non-empty, in the order of their smallest member's root.
fn linked_groups(
    pos: &[DVec3],
    radius: &[f64],
    magnetic: &[bool],
    pairs: &[(u32, u32)],
) -> Vec<Vec<usize>> {
    let n = pos.len();
    let mut parent: Vec<usize> = (0..n).collect();
    let link = 0.5 * CHAIN_LINK_RADII;
    for &(i, j) in pairs {
        let (i, j) = (i as usize, j as usize);
        let reach = link * (radius[i] + radius[j]);
        if magnetic[i] && magnetic[j] && (pos[i] - pos[j]).length_squared() < reach * reach {
            union(&mut parent, i, j);
        }
    }
    let mut groups: Vec<Vec<usize>> = vec![Vec::new(); n];
    for i in (0..n).filter(|&i| magnetic[i]) {
        let r = find(&mut parent, i);
        groups[r].push(i);
    }
    groups.retain(|g| !g.is_empty());
    groups
}

/// The chain of the particles `g` (two or more): centre, extent in z, thickness, half-width,
/// and whether it touches both walls at ±`half_height` (within a tenth of a radius).
fn chain_of(g: Vec<usize>, pos: &[DVec3], radius: &[f64], half_height: f64) -> Chain {
    let k = g.len() as f64;
    let (x, y) = (
        g.iter().map(|&i| pos[i].x).sum::<f64>() / k,
        g.iter().map(|&i| pos[i].y).sum::<f64>() / k,
    );
    let bottom = g
        .iter()
        .map(|&i| pos[i].z - radius[i])
        .fold(f64::INFINITY, f64::min);
    let top = g
        .iter()
        .map(|&i| pos[i].z + radius[i])
        .fold(f64::NEG_INFINITY, f64::max);
    let length = top - bottom;
    let half_width = g
        .iter()
        .map(|&i| ((pos[i].x - x).powi(2) + (pos[i].y - y).powi(2)).sqrt() + radius[i])
        .fold(0.0, f64::max);
    Chain {
        thickness: g.iter().map(|&i| 2.0 * radius[i]).sum::<f64>() / length,
        spans_height: spans_height(&g, pos, radius, half_height),
        members: g,
        x_m: x,
        y_m: y,
        length_m: length,
        half_width_m: half_width,
    }
}

/// Mean surface gap and mean centre spacing to each chain's nearest neighbour in the x-y
/// plane, m (NaN with fewer than two chains).
fn nearest_neighbour_means(c: &[Chain]) -> (f64, f64) {
    let nc = c.len();
    if nc < 2 {
        return (f64::NAN, f64::NAN);
    }
    let (mut gap, mut spacing) = (0.0, 0.0);
    for (i, ci) in c.iter().enumerate() {
        let (mut best, mut best_j) = (f64::INFINITY, 0);
        for (j, cj) in c.iter().enumerate() {
            let d = ((ci.x_m - cj.x_m).powi(2) + (ci.y_m - cj.y_m).powi(2)).sqrt();
            if j != i && d < best {
                best = d;
                best_j = j;
            }
        }
        spacing += best;
        gap += best - ci.half_width_m - c[best_j].half_width_m;
    }
    (gap / nc as f64, spacing / nc as f64)
}

/// The chains of a simulation's magnetic particles (each with the radius of its species),
/// from its current pair list.
pub fn chains_of(sim: &crate::dynamics::Simulation) -> ChainStats {
    let n = sim.state.pos.len();
    let radius: Vec<f64> = (0..n).map(|i| sim.radius_of(i)).collect();
    let magnetic: Vec<bool> = sim
        .state
        .species_of
        .iter()
        .map(|&k| sim.species[k as usize].is_magnetic())
        .collect();
    chains(
        &sim.state.pos,
        &radius,
        &magnetic,
        sim.walls.half_height,
        &sim.pairs,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all_pairs(n: usize) -> Vec<(u32, u32)> {
        (0..n as u32)
            .flat_map(|i| (i + 1..n as u32).map(move |j| (i, j)))
            .collect()
    }

    /// The chains of magnetic beads of one radius `a` (m) at `pos` in a 20 µm high channel.
    fn equal_beads(pos: &[DVec3], a: f64) -> ChainStats {
        let n = pos.len();
        chains(pos, &vec![a; n], &vec![true; n], 10e-6, &all_pairs(n))
    }

    #[test]
    fn two_spanning_chains_and_a_single() {
        let a = 1e-6;
        let mut pos = Vec::new();
        for k in 0..10 {
            pos.push(DVec3::new(0.0, 0.0, -9e-6 + 2e-6 * k as f64));
            pos.push(DVec3::new(20e-6, 0.0, -9e-6 + 2e-6 * k as f64));
        }
        pos.push(DVec3::new(10e-6, 30e-6, 0.0));
        let s = equal_beads(&pos, a);
        assert_eq!((s.chains.len(), s.singles, s.spanning), (2, 1, 2));
        assert!((s.mean_spacing_m - 20e-6).abs() < 1e-12);
        assert!((s.mean_gap_m - 18e-6).abs() < 1e-12);
        assert!((s.mean_thickness - 1.0).abs() < 1e-12);
        assert!((s.chains[0].length_m - 20e-6).abs() < 1e-12);
    }

    #[test]
    fn a_chain_of_two_radii_by_hand_and_other_particles_left_out() {
        // Along z from the floor (z = −10 µm): beads of radius 2, 1, 2, 1 µm touching, and a
        // non-magnetic particle of 0.25 µm touching the top one.
        let r = [2e-6, 1e-6, 2e-6, 1e-6, 0.25e-6];
        let z = [-8e-6, -5e-6, -2e-6, 1e-6, 2.25e-6];
        let pos: Vec<DVec3> = z.iter().map(|&z| DVec3::new(0.0, 0.0, z)).collect();
        let magnetic = [true, true, true, true, false];
        let s = chains(&pos, &r, &magnetic, 10e-6, &all_pairs(5));
        assert_eq!((s.chains.len(), s.singles), (1, 0));
        let c = &s.chains[0];
        assert_eq!(c.members, vec![0, 1, 2, 3]);
        // From −10 µm (bottom of the first) to 2 µm (top of the last): 12 µm; diameters
        // 4 + 2 + 4 + 2 = 12 µm over it: one bead thick. Half width: the 2 µm beads.
        assert!((c.length_m - 12e-6).abs() < 1e-15);
        assert!((c.thickness - 1.0).abs() < 1e-12);
        assert!((c.half_width_m - 2e-6).abs() < 1e-15);
        assert!(!c.spans_height, "touches the floor only");
        // Beads of 1 and 2 µm 3.1 µm apart are linked (< 1.05 · 3 µm = 3.15 µm); two 1 µm beads
        // 3.1 µm apart are not (> 2.1 µm).
        let pair = [DVec3::ZERO, DVec3::new(3.1e-6, 0.0, 0.0)];
        let linked = chains(&pair, &[1e-6, 2e-6], &[true; 2], 10e-6, &all_pairs(2));
        assert_eq!(linked.chains.len(), 1);
        let apart = chains(&pair, &[1e-6, 1e-6], &[true; 2], 10e-6, &all_pairs(2));
        assert_eq!((apart.chains.len(), apart.singles), (0, 2));
    }

    #[test]
    fn a_double_chain_is_two_beads_thick_and_wider() {
        let a = 1e-6;
        let mut pos = Vec::new();
        for k in 0..5 {
            pos.push(DVec3::new(-1e-6, 0.0, 2e-6 * k as f64));
            pos.push(DVec3::new(1e-6, 0.0, 2e-6 * k as f64));
        }
        let s = equal_beads(&pos, a);
        assert_eq!(s.chains.len(), 1);
        assert!((s.chains[0].thickness - 10.0 * 2e-6 / 10e-6).abs() < 1e-12);
        assert!((s.chains[0].half_width_m - 2e-6).abs() < 1e-15);
        assert!(!s.chains[0].spans_height);
        assert!(s.mean_gap_m.is_nan());
    }
}

/// `Some(v)` for a finite `v`, `None` for the NaN that marks an undefined chain statistic.
fn defined(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// One row of a run's time series (the columns of `observables.csv`).
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Observables {
    /// Simulated time, s.
    pub time_s: f64,
    /// Current step size, s.
    pub dt_s: f64,
    /// Beads in the channel (particles of a bead species; not the nodes of cells).
    pub beads: usize,
    /// Beads washed out so far.
    pub washed_out: usize,
    /// Chains (clusters of ≥ 2 beads).
    pub chains: usize,
    /// Mean nearest-neighbour gap between chains, m; `None` (JSON null, an empty CSV cell) when undefined (fewer than two
    /// chains for gaps and spacings, no chain for thickness and position).
    pub mean_gap_m: Option<f64>,
    /// Mean nearest-neighbour centre spacing of chains, m; `None` (JSON null, an empty CSV cell) when undefined (fewer than two
    /// chains for gaps and spacings, no chain for thickness and position).
    pub mean_spacing_m: Option<f64>,
    /// Mean chain thickness (beads across the cross-section); `None` (JSON null, an empty CSV cell) when undefined (fewer than two
    /// chains for gaps and spacings, no chain for thickness and position).
    pub mean_thickness: Option<f64>,
    /// Mean y of the chain axes, m; `None` (JSON null, an empty CSV cell) when undefined (fewer than two
    /// chains for gaps and spacings, no chain for thickness and position).
    pub mean_chain_y_m: Option<f64>,
    /// Mean bead speed, m/s.
    pub mean_speed_m_per_s: f64,
    /// Largest particle–particle or particle–wall overlap, m.
    pub max_overlap_m: f64,
    /// Chains spanning the channel height.
    pub spanning_chains: usize,
    /// Beads in no chain.
    pub singles: usize,
    /// Mutual-induction iterations of the last solve.
    pub induction_iterations: usize,
    /// Bias field along z, T.
    #[serde(rename = "bias_z_T")]
    pub bias_z_t: f64,
}

impl Observables {
    /// CSV header, in field order.
    pub const HEADER: &'static str = "time_s,dt_s,beads,washed_out,chains,mean_gap_m,mean_spacing_m,mean_thickness,mean_chain_y_m,mean_speed_m_per_s,max_overlap_m,spanning_chains,singles,induction_iterations,bias_z_T";

    /// One CSV line (no newline); an undefined value is written as an empty cell.
    pub fn csv_row(&self) -> String {
        let f = |v: f64| {
            if v.is_finite() {
                format!("{v:e}")
            } else {
                String::new()
            }
        };
        let opt = |v: Option<f64>| v.map(f).unwrap_or_default();
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            f(self.time_s),
            f(self.dt_s),
            self.beads,
            self.washed_out,
            self.chains,
            opt(self.mean_gap_m),
            opt(self.mean_spacing_m),
            opt(self.mean_thickness),
            opt(self.mean_chain_y_m),
            f(self.mean_speed_m_per_s),
            f(self.max_overlap_m),
            self.spanning_chains,
            self.singles,
            self.induction_iterations,
            f(self.bias_z_t)
        )
    }

    /// Observables of a simulation right after [`crate::dynamics::Simulation::evaluate`], with its chains.
    pub fn of(sim: &crate::dynamics::Simulation, stats: &ChainStats) -> Observables {
        let is_bead = |i: &usize| sim.species[sim.state.species_of[*i] as usize].bead;
        let beads: Vec<usize> = (0..sim.state.pos.len()).filter(is_bead).collect();
        let n = beads.len();
        let speed = if n > 0 {
            beads
                .iter()
                .map(|&i| sim.eval.velocity[i].length())
                .sum::<f64>()
                / n as f64
        } else {
            0.0
        };
        Observables {
            time_s: sim.state.time_s,
            dt_s: sim.state.dt_s,
            beads: n,
            washed_out: sim.state.washed_out,
            chains: stats.chains.len(),
            mean_gap_m: defined(stats.mean_gap_m),
            mean_spacing_m: defined(stats.mean_spacing_m),
            mean_thickness: defined(stats.mean_thickness),
            mean_chain_y_m: defined(stats.mean_chain_y_m),
            mean_speed_m_per_s: speed,
            max_overlap_m: sim.max_overlap(),
            spanning_chains: stats.spanning,
            singles: stats.singles,
            induction_iterations: sim.eval.induction.iterations,
            bias_z_t: sim.magnet.bias.z,
        }
    }
}
