//! O(N) neighbour search: a cell list with cells at least as wide as the cut-off, rebuilt from
//! the positions at every call (so the pair order depends only on the positions: deterministic).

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
        let mut cell = cutoff;
        let dims = |c: f64| {
            let d = ((hi - lo) / c).floor() + DVec3::ONE;
            [d.x as usize, d.y as usize, d.z as usize]
        };
        let mut d = dims(cell);
        while d[0] * d[1] * d[2] > 8 * n + 1024 {
            cell *= 1.5;
            d = dims(cell);
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn finds_exactly_the_brute_force_pairs() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let pos: Vec<DVec3> = (0..700)
            .map(|_| {
                DVec3::new(
                    rng.gen_range(-25e-6..25e-6),
                    rng.gen_range(-3e-3..3e-3),
                    rng.gen_range(-10e-6..10e-6),
                )
            })
            .collect();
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
}
