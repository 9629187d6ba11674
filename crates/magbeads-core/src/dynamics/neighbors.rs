//! O(N) neighbour search: a cell list with cells at least as wide as the cut-off, and on top of
//! it a Verlet list that keeps the pairs within the cut-off plus a skin and rebuilds them only
//! when the beads have moved far enough relative to each other. Both return exactly the pairs
//! within the cut-off, sorted, so the result depends only on the positions: deterministic.

use glam::DVec3;

/// Cell list and its scratch buffers, reused between calls.
#[derive(Clone, Debug, Default)]
pub struct CellList {
    cell_of: Vec<usize>,
    start: Vec<usize>,
    order: Vec<u32>,
}

impl CellList {
    /// All pairs (i < j) with |r_i − r_j| < `cutoff` (m) into `pairs`, sorted.
    pub fn pairs(&mut self, pos: &[DVec3], cutoff: f64, pairs: &mut Vec<(u32, u32)>) {
        pairs.clear();
        let n = pos.len();
        if n < 2 {
            return;
        }
        let (mut lo, mut hi) = (pos[0], pos[0]);
        for p in pos {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        // Cells at least as wide as the cut-off, widened until there are at most 8n + 1024 of
        // them (counted in f64, so that a tiny cut-off cannot overflow the count).
        let budget = (8 * n + 1024) as f64;
        let cells_along = |c: f64| ((hi - lo) / c).floor() + DVec3::ONE;
        let mut cell = cutoff
            .max((hi - lo).max_element() / budget)
            .max(f64::MIN_POSITIVE);
        while cells_along(cell).element_product() > budget {
            cell *= 1.5;
        }
        let d = {
            let c = cells_along(cell);
            [c.x as usize, c.y as usize, c.z as usize]
        };
        let index = |p: DVec3| -> [usize; 3] {
            let q = (p - lo) / cell;
            [
                (q.x as usize).min(d[0] - 1),
                (q.y as usize).min(d[1] - 1),
                (q.z as usize).min(d[2] - 1),
            ]
        };
        let ncell = d[0] * d[1] * d[2];
        self.cell_of.clear();
        self.start.clear();
        self.start.resize(ncell + 1, 0);
        for p in pos {
            let [a, b, c] = index(*p);
            let id = (a * d[1] + b) * d[2] + c;
            self.cell_of.push(id);
            self.start[id + 1] += 1;
        }
        for k in 0..ncell {
            self.start[k + 1] += self.start[k];
        }
        self.order.clear();
        self.order.resize(n, 0);
        let mut fill = self.start.clone();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.order[fill[c]] = i as u32;
            fill[c] += 1;
        }
        let c2 = cutoff * cutoff;
        for i in 0..n {
            let [a, b, c] = index(pos[i]);
            for da in a.saturating_sub(1)..=(a + 1).min(d[0] - 1) {
                for db in b.saturating_sub(1)..=(b + 1).min(d[1] - 1) {
                    for dc in c.saturating_sub(1)..=(c + 1).min(d[2] - 1) {
                        let id = (da * d[1] + db) * d[2] + dc;
                        for &j in &self.order[self.start[id]..self.start[id + 1]] {
                            if (j as usize) > i && (pos[i] - pos[j as usize]).length_squared() < c2
                            {
                                pairs.push((i as u32, j));
                            }
                        }
                    }
                }
            }
        }
        pairs.sort_unstable();
    }
}

/// The closest pair (i < j, distance in m) among those nearer than `distance` (m), if any:
/// the check of input files for coincident or overlapping particles.
pub fn closest_pair_within(pos: &[DVec3], distance: f64) -> Option<(usize, usize, f64)> {
    let mut pairs = Vec::new();
    CellList::default().pairs(pos, distance, &mut pairs);
    pairs
        .into_iter()
        .map(|(i, j)| {
            let (i, j) = (i as usize, j as usize);
            (i, j, (pos[i] - pos[j]).length())
        })
        .min_by(|a, b| a.2.total_cmp(&b.2))
}

/// The pair (i < j, distance in m, sum of the radii in m) whose centres are closest relative
/// to the sum of their radii `radii` (m) among those nearer than `(1 − fraction)` times it, if
/// any: the check of input positions of particles of several radii.
pub fn deepest_overlap(
    pos: &[DVec3],
    radii: &[f64],
    fraction: f64,
) -> Option<(usize, usize, f64, f64)> {
    let largest = radii.iter().copied().fold(0.0, f64::max);
    let mut pairs = Vec::new();
    CellList::default().pairs(pos, 2.0 * largest * (1.0 - fraction), &mut pairs);
    pairs
        .into_iter()
        .map(|(i, j)| {
            let (i, j) = (i as usize, j as usize);
            (i, j, (pos[i] - pos[j]).length(), radii[i] + radii[j])
        })
        .filter(|&(_, _, d, contact)| d < contact * (1.0 - fraction))
        .min_by(|a, b| (a.2 / a.3).total_cmp(&(b.2 / b.3)))
}

/// Skin of the Verlet list as a fraction of the cut-off.
const SKIN_FRACTION: f64 = 0.2;

/// Pairs within a cut-off from a candidate list within cut-off + skin, rebuilt (with a
/// [`CellList`]) only when some bead has moved more than half the skin relative to the common
/// motion of all beads since the last build: a common translation changes no distance, so the
/// drift of the whole array does not force rebuilds.
#[derive(Clone, Debug, Default)]
pub struct VerletList {
    cells: CellList,
    cutoff: f64,
    skin: f64,
    reference: Vec<DVec3>,
    candidates: Vec<(u32, u32)>,
    builds: u64,
}

impl VerletList {
    /// All pairs (i < j) with |r_i − r_j| < `cutoff` (m) into `pairs`, sorted — the same as
    /// [`CellList::pairs`].
    pub fn pairs(&mut self, pos: &[DVec3], cutoff: f64, pairs: &mut Vec<(u32, u32)>) {
        if self.needs_rebuild(pos, cutoff) {
            self.cutoff = cutoff;
            self.skin = SKIN_FRACTION * cutoff;
            self.cells
                .pairs(pos, cutoff + self.skin, &mut self.candidates);
            self.reference.clear();
            self.reference.extend_from_slice(pos);
            self.builds += 1;
        }
        let c2 = cutoff * cutoff;
        pairs.clear();
        pairs.extend(
            self.candidates
                .iter()
                .filter(|&&(i, j)| (pos[i as usize] - pos[j as usize]).length_squared() < c2),
        );
    }

    /// How often the candidate list was built.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// Whether a pair may have come within the cut-off unseen: with d_i the displacement of
    /// bead i since the build and c the centre of the box of all d_i, every distance changed
    /// by at most |d_i − c| + |d_j − c|, which must stay below the skin.
    fn needs_rebuild(&self, pos: &[DVec3], cutoff: f64) -> bool {
        if pos.len() != self.reference.len() || cutoff != self.cutoff {
            return true;
        }
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for (p, r) in pos.iter().zip(&self.reference) {
            let d = *p - *r;
            lo = lo.min(d);
            hi = hi.max(d);
        }
        let centre = 0.5 * (lo + hi);
        let limit = (0.5 * self.skin).powi(2);
        pos.iter()
            .zip(&self.reference)
            .any(|(p, r)| (*p - *r - centre).length_squared() > limit)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// `n` random positions in the channel cross-section (50 × 20 µm), |y| < `half_y` (m).
    fn random_beads(rng: &mut impl Rng, n: usize, half_y: f64) -> Vec<DVec3> {
        (0..n)
            .map(|_| {
                DVec3::new(
                    rng.gen_range(-25e-6..25e-6),
                    rng.gen_range(-half_y..half_y),
                    rng.gen_range(-10e-6..10e-6),
                )
            })
            .collect()
    }

    #[test]
    fn finds_exactly_the_brute_force_pairs() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let pos = random_beads(&mut rng, 700, 3e-3);
        let mut got = Vec::new();
        CellList::default().pairs(&pos, 30e-6, &mut got);
        let mut want = Vec::new();
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                if (pos[i] - pos[j]).length() < 30e-6 {
                    want.push((i as u32, j as u32));
                }
            }
        }
        assert!(!want.is_empty());
        assert_eq!(got, want);
    }

    #[test]
    fn closest_pair_finds_coincident_points_even_with_a_tiny_cut_off() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut pos = random_beads(&mut rng, 300, 1e-3);
        assert_eq!(closest_pair_within(&pos, 1e-15), None);
        pos[201] = pos[17];
        pos[250] = pos[40] + DVec3::new(0.0, 0.0, 3e-7);
        assert_eq!(closest_pair_within(&pos, 1e-15), Some((17, 201, 0.0)));
        let (i, j, d) = closest_pair_within(&pos, 1e-6).unwrap();
        assert_eq!((i, j, d), (17, 201, 0.0));
        pos[201].x += 1e-9;
        let (i, j, d) = closest_pair_within(&pos, 1e-6).unwrap();
        assert_eq!((i, j), (17, 201));
        assert!((d - 1e-9).abs() < 1e-15);
        // A cut-off of f64's smallest positive value over a 2 mm spread keeps the grid small.
        assert_eq!(
            closest_pair_within(&pos, f64::MIN_POSITIVE),
            None,
            "no pair is nearer than 5e-324 m once 201 moved"
        );
    }

    #[test]
    fn the_deepest_overlap_is_judged_by_the_sum_of_the_radii() {
        let pos = [
            DVec3::ZERO,
            DVec3::new(2.9e-6, 0.0, 0.0),
            DVec3::new(0.0, 10e-6, 0.0),
            DVec3::new(0.0, 11.4e-6, 0.0),
        ];
        // 0–1: 2.9 µm apart, radii 2 + 1 µm: 3.3 % into each other; 2–3: 1.4 µm for 0.5 +
        // 1 µm: 6.7 %, the deeper one by the ratio though the first pair is farther in metres.
        let radii = [2e-6, 1e-6, 0.5e-6, 1e-6];
        let (i, j, d, contact) = deepest_overlap(&pos, &radii, 0.01).unwrap();
        assert_eq!((i, j, contact), (2, 3, 1.5e-6));
        assert!((d - 1.4e-6).abs() < 1e-15);
        assert_eq!(deepest_overlap(&pos, &radii, 0.1), None);
        let (i, j, ..) = deepest_overlap(&pos, &[2e-6, 1e-6, 0.4e-6, 1e-6], 0.01).unwrap();
        assert_eq!((i, j), (0, 1));
    }

    #[test]
    fn the_verlet_list_gives_the_cell_list_pairs_and_rebuilds_only_when_needed() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut pos = random_beads(&mut rng, 500, 100e-6);
        let cutoff = 10e-6;
        let (mut verlet, mut cells) = (VerletList::default(), CellList::default());
        let (mut got, mut want) = (Vec::new(), Vec::new());
        for step in 0..60 {
            verlet.pairs(&pos, cutoff, &mut got);
            cells.pairs(&pos, cutoff, &mut want);
            assert_eq!(got, want, "step {step}");
            // A common drift of 5 µm per step plus random relative motion of up to 0.1 µm.
            for p in pos.iter_mut() {
                *p += DVec3::new(0.0, 5e-6, 0.0)
                    + DVec3::new(
                        rng.gen_range(-1e-7..1e-7),
                        rng.gen_range(-1e-7..1e-7),
                        rng.gen_range(-1e-7..1e-7),
                    );
            }
        }
        // Relative motion of at most 0.17 µm per step against a skin of 2 µm: a rebuild about
        // every 6 steps at worst, never for the 300 µm drift.
        assert!(
            verlet.builds() > 1 && verlet.builds() < 15,
            "{}",
            verlet.builds()
        );
    }
}
