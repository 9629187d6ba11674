//! Cluster pair list for the real-space sum in a periodic box (the cluster scheme of GROMACS'
//! nbnxm kernels): particles are sorted into x-y columns and by z within a column, cut into
//! clusters of [`CLUSTER`] consecutive particles, and every pair of clusters whose bounding boxes
//! come within the cut-off (for one periodic image) is listed once. The kernel then works on
//! whole cluster pairs in SIMD lanes, with no gather and no per-pair scatter.
//!
//! The list depends only on the positions, the box and the cut-off; it is kept while the
//! positions stay bit for bit the same (repeated evaluations on a static configuration, as in
//! the benchmark and in mutual-induction iterations). With a skin s it is built for the
//! cut-off plus s and kept, with the slots' positions and bounding boxes refreshed, until some
//! particle has moved more than s/2 from where the list was built (the Verlet-list rule: no
//! pair within the cut-off can then be missing); otherwise it is rebuilt.

use glam::DVec3;
use rayon::prelude::*;

/// Particles per cluster (and SIMD lanes of the kernel).
pub(crate) const CLUSTER: usize = 4;

/// Coordinate of the padding entries of incomplete clusters: far from everything, so that
/// every pair with them is outside the cut-off.
const FAR: f64 = 1e30;

/// The cluster layout and the cluster pair list of one configuration.
#[derive(Default)]
pub(crate) struct ClusterPairs {
    /// Positions the slots hold now (the cache key).
    key: Vec<DVec3>,
    /// Positions the list was built for (the reference of the skin).
    built_at: Vec<DVec3>,
    /// Box lengths, cut-off and skin the list was built for.
    key_box: (DVec3, f64, f64),
    /// Per particle, what the build's fold subtracted (its position minus its folded one).
    fold_shift: Vec<DVec3>,
    /// Refreshes since the last build.
    pub refreshes: u64,
    /// Folded positions and moments per slot (x, y, z, mx, my, mz), CLUSTER slots per cluster.
    pub soa: [Vec<f64>; 6],
    /// Slot of each particle.
    pub slot_of: Vec<usize>,
    /// Per cluster, the start of its partners in `partners`.
    pub start: Vec<usize>,
    /// Partner cluster and index of its image shift in `shifts`; each cluster's list starts
    /// with itself at shift index 13 (no shift), the pairs within the cluster.
    pub partners: Vec<(u32, u8)>,
    /// The 27 image shifts (multiples of the box lengths).
    pub shifts: [DVec3; 27],
    /// Lower and upper corners of each cluster's bounding box (folded coordinates).
    pub bounds: Vec<[DVec3; 2]>,
    /// Number of builds so far (derived layouts compare it to know when to rebuild).
    pub generation: u64,
}

impl ClusterPairs {
    /// Whether the list applies to a box `lengths` with cut-off `rc`: more than two cut-offs
    /// per direction (at most one image of a particle within the cut-off) and enough columns
    /// that every neighbour column is one image.
    pub fn applies(lengths: DVec3, rc: f64, n: usize) -> bool {
        let cols = columns(lengths, n);
        (0..2).all(|d| cols[d] > 2 * reach(lengths[d] / cols[d] as f64, rc))
            && lengths.min_element() > 2.0 * rc
    }

    /// Makes the list current for `pos` in the box `lengths` with cut-off `rc` and `skin`
    /// (kept for the same positions; refreshed while every particle is within `skin`/2 of where
    /// the list was built; rebuilt otherwise) and writes the moments `mom` into the slots.
    pub fn update(&mut self, pos: &[DVec3], mom: &[DVec3], lengths: DVec3, rc: f64, skin: f64) {
        let same_box = self.key_box == (lengths, rc, skin) && self.key.len() == pos.len();
        if !same_box {
            self.build(pos, lengths, rc + skin);
            self.key_box = (lengths, rc, skin);
        } else if self.key.as_slice() != pos {
            let limit = 0.25 * skin * skin;
            let near = self
                .built_at
                .par_iter()
                .zip(pos)
                .all(|(k, p)| (*p - *k).length_squared() <= limit);
            if near && skin > 0.0 {
                self.refresh(pos);
            } else {
                self.build(pos, lengths, rc + skin);
            }
        }
        for (i, m) in mom.iter().enumerate() {
            let s = self.slot_of[i];
            self.soa[3][s] = m.x;
            self.soa[4][s] = m.y;
            self.soa[5][s] = m.z;
        }
    }

    /// Number of clusters.
    pub fn clusters(&self) -> usize {
        self.bounds.len()
    }

    /// Builds the layout and the pair list for `pos` in the box `lengths` with cut-off `rc`.
    fn build(&mut self, pos: &[DVec3], lengths: DVec3, rc: f64) {
        let grid = ColumnGrid::new(lengths, pos.len());
        let folded: Vec<DVec3> = pos.iter().map(|p| fold(*p, lengths)).collect();
        let (col_start, sorted) = grid.sort(&folded);
        // Clusters: each column's particles in runs of CLUSTER, the last one padded.
        let ncol = grid.count();
        let mut col_clusters = vec![0usize; ncol + 1];
        for c in 0..ncol {
            let count = col_start[c + 1] - col_start[c];
            col_clusters[c + 1] = col_clusters[c] + count.div_ceil(CLUSTER);
        }
        self.fill_slots(&folded, &col_start, &sorted, &col_clusters);
        self.shifts = image_shifts(lengths);
        let lists = self.partner_lists(&grid, &col_clusters, rc);
        self.start.clear();
        self.start.push(0);
        self.partners.clear();
        for l in &lists {
            self.partners.extend_from_slice(l);
            self.start.push(self.partners.len());
        }
        self.key.clear();
        self.key.extend_from_slice(pos);
        self.built_at.clear();
        self.built_at.extend_from_slice(pos);
        self.fold_shift.clear();
        self.fold_shift
            .extend(pos.iter().zip(&folded).map(|(p, f)| *p - *f));
        self.refreshes = 0;
        self.generation += 1;
    }

    /// Moves the slots to `pos` (each particle shifted as at the build, so that the image
    /// shifts of the list still apply) and recomputes the clusters' bounding boxes; the
    /// partner lists stay. The build's positions stay the reference for the skin.
    fn refresh(&mut self, pos: &[DVec3]) {
        for (i, p) in pos.iter().enumerate() {
            let (s, q) = (self.slot_of[i], *p - self.fold_shift[i]);
            self.soa[0][s] = q.x;
            self.soa[1][s] = q.y;
            self.soa[2][s] = q.z;
        }
        let soa = &self.soa;
        self.bounds.par_iter_mut().enumerate().for_each(|(c, b)| {
            *b = [DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)];
            let slots = c * CLUSTER..(c + 1) * CLUSTER;
            let (xs, ys, zs) = (
                &soa[0][slots.clone()],
                &soa[1][slots.clone()],
                &soa[2][slots],
            );
            for ((&x, &y), &z) in xs.iter().zip(ys).zip(zs) {
                let q = DVec3::new(x, y, z);
                if q.x != FAR {
                    b[0] = b[0].min(q);
                    b[1] = b[1].max(q);
                }
            }
        });
        self.key.clear();
        self.key.extend_from_slice(pos);
        self.refreshes += 1;
        self.generation += 1;
    }

    /// Writes the folded positions into the slots (padding at [`FAR`]), the slot of each
    /// particle and each cluster's bounding box.
    fn fill_slots(
        &mut self,
        folded: &[DVec3],
        col_start: &[usize],
        sorted: &[u32],
        col_clusters: &[usize],
    ) {
        let ncol = col_start.len() - 1;
        let clusters = col_clusters[ncol];
        let slots = clusters * CLUSTER;
        for v in self.soa.iter_mut() {
            v.clear();
            v.resize(slots, 0.0);
        }
        for v in &mut self.soa[..3] {
            v.fill(FAR);
        }
        self.slot_of.clear();
        self.slot_of.resize(folded.len(), 0);
        self.bounds.clear();
        self.bounds.resize(
            clusters,
            [DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)],
        );
        for c in 0..ncol {
            for (k, &i) in sorted[col_start[c]..col_start[c + 1]].iter().enumerate() {
                let cl = col_clusters[c] + k / CLUSTER;
                let s = cl * CLUSTER + k % CLUSTER;
                let p = folded[i as usize];
                self.soa[0][s] = p.x;
                self.soa[1][s] = p.y;
                self.soa[2][s] = p.z;
                self.slot_of[i as usize] = s;
                let b = &mut self.bounds[cl];
                b[0] = b[0].min(p);
                b[1] = b[1].max(p);
            }
        }
    }

    /// Partners of each cluster: the clusters of the neighbour columns (each one image in x
    /// and y) in each of the three z images whose bounding boxes come within the cut-off `rc`;
    /// each unordered pair once (J > I, or J = I with a positive shift).
    fn partner_lists(
        &self,
        grid: &ColumnGrid,
        col_clusters: &[usize],
        rc: f64,
    ) -> Vec<Vec<(u32, u8)>> {
        let clusters = self.bounds.len();
        let cols = grid.cols;
        let reach = [0, 1].map(|d| reach(grid.side[d], rc) as i64);
        let rc2 = rc * rc;
        let column_cluster: Vec<usize> = (0..clusters)
            .map(|cl| col_clusters.partition_point(|&s| s <= cl) - 1)
            .collect();
        let (bounds, shifts) = (&self.bounds, &self.shifts);
        (0..clusters)
            .into_par_iter()
            .map(|ci| {
                // The cluster with itself (pairs j > i) first.
                let mut list = vec![(ci as u32, 13u8)];
                let c = column_cluster[ci];
                let (cx, cy) = ((c / cols[1]) as i64, (c % cols[1]) as i64);
                for dx in -reach[0]..=reach[0] {
                    let (nx, sx) = wrap(cx + dx, cols[0]);
                    for dy in -reach[1]..=reach[1] {
                        let (ny, sy) = wrap(cy + dy, cols[1]);
                        let col = nx * cols[1] + ny;
                        for cj in col_clusters[col]..col_clusters[col + 1] {
                            for sz in 0..3usize {
                                let k = (sx * 9 + sy * 3 + sz) as u8;
                                if cj < ci || (cj == ci && k <= 13) {
                                    continue;
                                }
                                let sh = shifts[k as usize];
                                let [lo_i, hi_i] = bounds[ci];
                                let [lo_j, hi_j] = bounds[cj];
                                let gap = (lo_j + sh - hi_i).max(lo_i - hi_j - sh).max(DVec3::ZERO);
                                if gap.length_squared() < rc2 {
                                    list.push((cj as u32, k));
                                }
                            }
                        }
                    }
                }
                list
            })
            .collect()
    }
}

/// `p` folded into the box [0, lengths).
fn fold(p: DVec3, lengths: DVec3) -> DVec3 {
    let f = p - lengths * (p / lengths).floor();
    // Rounding can fold onto the upper face.
    DVec3::select(f.cmpge(lengths), DVec3::ZERO, f)
}

/// The 27 image shifts: index 9·sx + 3·sy + sz with s = 0, 1, 2 for −L, 0, +L.
fn image_shifts(lengths: DVec3) -> [DVec3; 27] {
    let mut shifts = [DVec3::ZERO; 27];
    for (k, s) in shifts.iter_mut().enumerate() {
        let o = DVec3::new(
            (k / 9) as f64 - 1.0,
            ((k / 3) % 3) as f64 - 1.0,
            (k % 3) as f64 - 1.0,
        );
        *s = o * lengths;
    }
    shifts
}

/// The x-y columns of the box.
struct ColumnGrid {
    /// Columns in x and y.
    cols: [usize; 2],
    /// Column widths in x and y, m.
    side: [f64; 2],
}

impl ColumnGrid {
    /// The columns of the box `lengths` for `n` particles ([`columns`]).
    fn new(lengths: DVec3, n: usize) -> ColumnGrid {
        let cols = columns(lengths, n);
        ColumnGrid {
            cols,
            side: [lengths.x / cols[0] as f64, lengths.y / cols[1] as f64],
        }
    }

    /// Number of columns.
    fn count(&self) -> usize {
        self.cols[0] * self.cols[1]
    }

    /// Column of the folded position `p`.
    fn column_of(&self, p: DVec3) -> usize {
        let cx = ((p.x / self.side[0]) as usize).min(self.cols[0] - 1);
        let cy = ((p.y / self.side[1]) as usize).min(self.cols[1] - 1);
        cx * self.cols[1] + cy
    }

    /// The particles sorted by column (a counting sort), then by z inside each column: the
    /// start of each column in the order, and the order.
    fn sort(&self, folded: &[DVec3]) -> (Vec<usize>, Vec<u32>) {
        let ncol = self.count();
        let mut col_start = vec![0usize; ncol + 1];
        for p in folded {
            col_start[self.column_of(*p) + 1] += 1;
        }
        for c in 0..ncol {
            col_start[c + 1] += col_start[c];
        }
        let mut fill = col_start.clone();
        let mut sorted = vec![0u32; folded.len()];
        for (i, p) in folded.iter().enumerate() {
            let c = self.column_of(*p);
            sorted[fill[c]] = i as u32;
            fill[c] += 1;
        }
        for c in 0..ncol {
            sorted[col_start[c]..col_start[c + 1]]
                .sort_unstable_by(|a, b| folded[*a as usize].z.total_cmp(&folded[*b as usize].z));
        }
        (col_start, sorted)
    }
}

/// Columns per direction (x, y): a side of about the cube root of CLUSTER particles' volume.
fn columns(lengths: DVec3, n: usize) -> [usize; 2] {
    let side = (CLUSTER as f64 * lengths.x * lengths.y * lengths.z / n.max(1) as f64).cbrt();
    [0, 1].map(|d| ((lengths[d] / side).floor() as usize).max(1))
}

/// Neighbour columns to visit on each side for columns of width `side`.
fn reach(side: f64, rc: f64) -> usize {
    (rc / side).floor() as usize + 1
}

/// Column `c` wrapped into [0, n) and the index (0, 1, 2) of the image shift −L, 0, +L that
/// brings it next to the unwrapped column.
fn wrap(c: i64, n: usize) -> (usize, usize) {
    if c < 0 {
        ((c + n as i64) as usize, 0)
    } else if c >= n as i64 {
        ((c - n as i64) as usize, 2)
    } else {
        (c as usize, 1)
    }
}
