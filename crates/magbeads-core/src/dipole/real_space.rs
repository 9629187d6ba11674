//! The erfc-screened real-space part of a P3M evaluation in a periodic box: the pairs within
//! the cut-off r_c, each once, through a periodic cell list (or all pairs by minimum image when
//! the box is shorter than three cut-offs).

#![allow(clippy::needless_range_loop)] // the sweeps index several coordinate arrays by one slot

use super::p3m::{erfc_as, exp_neg, screened};
use super::DipoleOutput;
use glam::DVec3;
use rayon::prelude::*;
use std::f64::consts::PI;

/// The erfc-screened real-space part of a P3M evaluation in a periodic box.
pub(crate) struct RealSpace {
    /// Box lengths.
    pub lengths: DVec3,
    /// Cut-off.
    pub r_cut: f64,
    /// Splitting parameter.
    pub alpha: f64,
    /// Prefactor.
    pub prefactor: f64,
    /// Abramowitz–Stegun erfc.
    pub fast: bool,
}

impl RealSpace {
    /// Adds the erfc-screened pair terms within the cut-off (periodic cell list).
    /// `partials` is scratch (per-task partial sums), kept by the caller between evaluations.
    pub(crate) fn compute(
        &self,
        pos: &[DVec3],
        mom: &[DVec3],
        out: &mut DipoleOutput,
        partials: &mut Vec<Vec<[f64; 6]>>,
    ) {
        let (l, rc) = (self.lengths, self.r_cut);
        // Cells of at least r_c / reach, visited within ±reach cells; both reaches need
        // 2·reach + 1 cells per direction so that every neighbour cell is one image.
        for reach in [2usize, 1] {
            let cells = [0, 1, 2].map(|d| (l[d] * reach as f64 / rc).floor().max(1.0) as usize);
            if cells.iter().all(|&c| c > 2 * reach) {
                self.real_space_cells(pos, mom, out, cells, reach as i64, partials);
                return;
            }
        }
        self.real_space_small(pos, mom, out);
    }

    /// (box lengths, cut-off, α, prefactor, fast erfc).
    fn parameters(&self) -> (DVec3, f64, f64, f64, bool) {
        (
            self.lengths,
            self.r_cut,
            self.alpha,
            self.prefactor,
            self.fast,
        )
    }

    /// Real space for boxes of fewer than three cut-offs in some direction: all pairs, minimum image.
    fn real_space_small(&self, pos: &[DVec3], mom: &[DVec3], out: &mut DipoleOutput) {
        let (l, rc, alpha, k, fast) = self.parameters();
        out.field
            .par_iter_mut()
            .zip(out.force.par_iter_mut())
            .enumerate()
            .for_each(|(i, (bi, fi))| {
                let (mi, ri) = (mom[i], pos[i]);
                let (mut b, mut f) = (DVec3::ZERO, DVec3::ZERO);
                for j in 0..pos.len() {
                    let mut r = ri - pos[j];
                    r -= l * (r / l).round();
                    let d2 = r.length_squared();
                    if j == i || d2 >= rc * rc {
                        continue;
                    }
                    let (b1, b2, b3) = screened(alpha, d2.sqrt(), fast);
                    let mj = mom[j];
                    let (mir, mjr) = (mi.dot(r), mj.dot(r));
                    b += -mj * b1 + r * (mjr * b2);
                    f += (mi.dot(mj) * r + mi * mjr + mj * mir) * b2 - r * (mir * mjr * b3);
                }
                *bi += k * b;
                *fi += k * f;
            });
    }

    /// Real space with a periodic cell list of at least 2·reach + 1 cells per direction, each
    /// pair once (Newton's third law): particles sorted by cell into structure-of-arrays blocks;
    /// a target visits its own cell (sources after it) and the upper half of the neighbour
    /// cells (offsets lexicographically > 0, each one image), gathers the sources within the
    /// cut-off, runs the kernel over them in lanes and adds the sources' shares into its task's
    /// partial sums, which are added up at the end.
    fn real_space_cells(
        &self,
        pos: &[DVec3],
        mom: &[DVec3],
        out: &mut DipoleOutput,
        cells: [usize; 3],
        reach: i64,
        partials: &mut Vec<Vec<[f64; 6]>>,
    ) {
        let (l, rc, alpha, k, fast) = self.parameters();
        let ncell = cells[0] * cells[1] * cells[2];
        let cell3 = |r: DVec3| -> [usize; 3] {
            let q = (r / l).fract_gl();
            [0, 1, 2].map(|d| ((q[d] * cells[d] as f64) as usize).min(cells[d] - 1))
        };
        let lin = |c: [usize; 3]| (c[0] * cells[1] + c[1]) * cells[2] + c[2];
        let mut count = vec![0usize; ncell];
        let ids: Vec<usize> = pos.iter().map(|r| lin(cell3(*r))).collect();
        for &c in &ids {
            count[c] += 1;
        }
        let mut start = vec![0usize; ncell + 1];
        for c in 0..ncell {
            start[c + 1] = start[c] + count[c];
        }
        let total = start[ncell];
        let mut soa = [(); 6].map(|_| vec![0.0; total]);
        let mut slot_of = vec![0usize; pos.len()];
        let mut cell_of = vec![0usize; total];
        let mut fill = start.clone();
        for (i, &c) in ids.iter().enumerate() {
            let s = fill[c];
            fill[c] += 1;
            cell_of[s] = c;
            // Positions folded into the box so that image shifts are whole box lengths.
            let p = pos[i] - l * (pos[i] / l).floor();
            for (a, v) in [p.x, p.y, p.z, mom[i].x, mom[i].y, mom[i].z]
                .into_iter()
                .enumerate()
            {
                soa[a][s] = v;
            }
            slot_of[i] = s;
        }
        let [x, y, z, mx, my, mz] = &soa;
        let rc2 = rc * rc;
        let side = [0, 1, 2].map(|d| l[d] / cells[d] as f64);
        let c2 = 2.0 / PI.sqrt();
        let consts = [c2, 2.0 * c2 * alpha.powi(3), 4.0 * c2 * alpha.powi(5)];
        // The upper half of the neighbour offsets (and the own cell, handled apart).
        let mut offsets = Vec::new();
        for dx in -reach..=reach {
            for dy in -reach..=reach {
                for dz in -reach..=reach {
                    if (dx, dy, dz) > (0, 0, 0) {
                        offsets.push([dx, dy, dz]);
                    }
                }
            }
        }
        // Contiguous slot ranges (cell order) per task, each with its own partial sums.
        let tasks = (rayon::current_num_threads() * TASKS_PER_THREAD).min(total.max(1));
        let per = total.div_ceil(tasks);
        partials.resize(tasks, Vec::new());
        partials[..tasks]
            .par_iter_mut()
            .enumerate()
            .for_each(|(t, part)| {
                part.clear();
                part.resize(total, [0.0; 6]);
                let mut g = Gathered::default();
                for s in (t * per).min(total)..((t + 1) * per).min(total) {
                    let (px, py, pz) = (x[s], y[s], z[s]);
                    // The cell the particle was sorted into (not recomputed from the folded
                    // position, which could round into the next cell).
                    let own = cell_of[s];
                    let c = [
                        own / (cells[1] * cells[2]),
                        (own / cells[2]) % cells[1],
                        own % cells[2],
                    ];
                    g.clear();
                    // Own cell: the sources after this one.
                    g.gather(soa_ref(&soa), (px, py, pz), s + 1, start[own + 1], rc2);
                    // Offset of the particle inside its cell, per direction, for culling cells.
                    let f = [0, 1, 2].map(|d| [px, py, pz][d] - c[d] as f64 * side[d]);
                    let gap = |d: i64, axis: usize| -> f64 {
                        match d {
                            0 => 0.0,
                            d if d > 0 => d as f64 * side[axis] - f[axis],
                            d => (-d - 1) as f64 * side[axis] + f[axis],
                        }
                    };
                    for o in &offsets {
                        let g2 = gap(o[0], 0).powi(2) + gap(o[1], 1).powi(2) + gap(o[2], 2).powi(2);
                        if g2 >= rc2 {
                            continue;
                        }
                        let (cx, sx) = wrap_cell(c[0] as i64 + o[0], cells[0], l.x);
                        let (cy, sy) = wrap_cell(c[1] as i64 + o[1], cells[1], l.y);
                        let (cz, sz) = wrap_cell(c[2] as i64 + o[2], cells[2], l.z);
                        let id = (cx * cells[1] + cy) * cells[2] + cz;
                        g.gather(
                            soa_ref(&soa),
                            (px - sx, py - sy, pz - sz),
                            start[id],
                            start[id + 1],
                            rc2,
                        );
                    }
                    g.pad();
                    let mi = [mx[s], my[s], mz[s]];
                    let acc = if fast {
                        lane_kernel::<true>(&mut g, mi, alpha, consts)
                    } else {
                        lane_kernel::<false>(&mut g, mi, alpha, consts)
                    };
                    for (a, v) in acc.iter().enumerate() {
                        part[s][a] += v.iter().sum::<f64>();
                    }
                    for e in 0..g.real {
                        let dst = &mut part[g.index[e]];
                        for a in 0..6 {
                            dst[a] += g.partner[a][e];
                        }
                    }
                }
            });
        let partials = &partials[..tasks];
        out.field
            .par_iter_mut()
            .zip(out.force.par_iter_mut())
            .enumerate()
            .for_each(|(i, (b, f))| {
                let s = slot_of[i];
                let mut v = [0.0; 6];
                for p in partials {
                    for a in 0..6 {
                        v[a] += p[s][a];
                    }
                }
                *b += k * DVec3::new(v[0], v[1], v[2]);
                *f += k * DVec3::new(v[3], v[4], v[5]);
            });
    }
}

/// Parallel tasks per thread of the real-space sweep.
const TASKS_PER_THREAD: usize = 2;
/// Width of the kernel's lanes.
const LANES: usize = 8;

/// Borrowed coordinate arrays (x, y, z, mx, my, mz) of the cell-sorted particles.
fn soa_ref(soa: &[Vec<f64>; 6]) -> [&[f64]; 6] {
    [&soa[0], &soa[1], &soa[2], &soa[3], &soa[4], &soa[5]]
}

/// The sources of one target within the cut-off: separations, moments, slots, and the
/// kernel's per-source output (their field from the target and minus the pair force).
#[derive(Default)]
struct Gathered {
    /// rx, ry, rz (target minus source), mx, my, mz.
    buf: [Vec<f64>; 6],
    /// Slot of each source.
    index: Vec<usize>,
    /// Per source: field (0–2) and force (3–5) from the target.
    partner: [Vec<f64>; 6],
    /// Sources gathered (before padding).
    real: usize,
    /// Entries including padding (a multiple of `LANES`).
    len: usize,
}

impl Gathered {
    fn clear(&mut self) {
        self.real = 0;
        self.len = 0;
    }

    /// Appends the sources `lo..hi` closer than √rc2 to the target at `q` (image-shifted),
    /// by branch-free compaction: always write, advance when inside.
    fn gather(&mut self, s: [&[f64]; 6], q: (f64, f64, f64), lo: usize, hi: usize, rc2: f64) {
        if hi <= lo {
            return;
        }
        let need = self.real + (hi - lo) + LANES;
        if self.buf[0].len() < need {
            for v in self.buf.iter_mut().chain(self.partner.iter_mut()) {
                v.resize(2 * need, 0.0);
            }
            self.index.resize(2 * need, 0);
        }
        let mut cnt = self.real;
        for j in lo..hi {
            let (rx, ry, rz) = (q.0 - s[0][j], q.1 - s[1][j], q.2 - s[2][j]);
            let r2 = rx * rx + ry * ry + rz * rz;
            self.buf[0][cnt] = rx;
            self.buf[1][cnt] = ry;
            self.buf[2][cnt] = rz;
            self.buf[3][cnt] = s[3][j];
            self.buf[4][cnt] = s[4][j];
            self.buf[5][cnt] = s[5][j];
            self.index[cnt] = j;
            cnt += (r2 < rc2 && r2 > 0.0) as usize;
        }
        self.real = cnt;
    }

    /// Pads to a multiple of `LANES` with harmless entries (unit distance, zero moment).
    fn pad(&mut self) {
        let mut cnt = self.real;
        while cnt % LANES != 0 {
            for (v, pad) in self.buf.iter_mut().zip([1.0, 0.0, 0.0, 0.0, 0.0, 0.0]) {
                v[cnt] = pad;
            }
            cnt += 1;
        }
        self.len = cnt;
    }
}

/// The screened pair kernel over the gathered sources: returns per-lane sums of the target's
/// field (0–2) and force (3–5) and writes each source's field from the target and minus the
/// pair force into `g.partner`. `FAST` selects the Abramowitz–Stegun erfc, which keeps the loop
/// free of calls so that it vectorises.
#[inline(always)]
fn lane_kernel<const FAST: bool>(
    g: &mut Gathered,
    mi: [f64; 3],
    alpha: f64,
    consts: [f64; 3],
) -> [[f64; LANES]; 6] {
    let [c2, a3, a5] = consts;
    let [mix, miy, miz] = mi;
    let mut acc = [[0.0f64; LANES]; 6];
    let cnt = g.len;
    let [bx, by, bz, bmx, bmy, bmz] = &g.buf;
    let (bx, by, bz) = (&bx[..cnt], &by[..cnt], &bz[..cnt]);
    let (bmx, bmy, bmz) = (&bmx[..cnt], &bmy[..cnt], &bmz[..cnt]);
    let [px, py, pz, pfx, pfy, pfz] = &mut g.partner;
    for b in (0..cnt).step_by(LANES) {
        // Fixed-size windows: no bounds checks inside the lane loop, so it vectorises.
        let w = b..b + LANES;
        let (wx, wy, wz) = (&bx[w.clone()], &by[w.clone()], &bz[w.clone()]);
        let (wmx, wmy, wmz) = (&bmx[w.clone()], &bmy[w.clone()], &bmz[w.clone()]);
        let mut part = [[0.0f64; LANES]; 6];
        for lane in 0..LANES {
            let (rx, ry, rz) = (wx[lane], wy[lane], wz[lane]);
            let (mjx, mjy, mjz) = (wmx[lane], wmy[lane], wmz[lane]);
            let r2 = rx * rx + ry * ry + rz * rz;
            let d = r2.sqrt();
            let ar = alpha * d;
            let e = exp_neg(-ar * ar);
            let erfc = if FAST { erfc_as(ar, e) } else { libm::erfc(ar) };
            let inv_r2 = 1.0 / r2;
            let b1 = (erfc + c2 * ar * e) * inv_r2 / d;
            let b2 = (3.0 * b1 + a3 * e) * inv_r2;
            let b3 = (5.0 * b2 + a5 * e) * inv_r2;
            let mjr = mjx * rx + mjy * ry + mjz * rz;
            let mir = mix * rx + miy * ry + miz * rz;
            let mimj = mix * mjx + miy * mjy + miz * mjz;
            acc[0][lane] += -mjx * b1 + rx * (mjr * b2);
            acc[1][lane] += -mjy * b1 + ry * (mjr * b2);
            acc[2][lane] += -mjz * b1 + rz * (mjr * b2);
            let t = mir * mjr * b3;
            let fx = (mimj * rx + mix * mjr + mjx * mir) * b2 - rx * t;
            let fy = (mimj * ry + miy * mjr + mjy * mir) * b2 - ry * t;
            let fz = (mimj * rz + miz * mjr + mjz * mir) * b2 - rz * t;
            acc[3][lane] += fx;
            acc[4][lane] += fy;
            acc[5][lane] += fz;
            // The source's field from the target (the kernel is even in r) and the reaction.
            part[0][lane] = -mix * b1 + rx * (mir * b2);
            part[1][lane] = -miy * b1 + ry * (mir * b2);
            part[2][lane] = -miz * b1 + rz * (mir * b2);
            part[3][lane] = -fx;
            part[4][lane] = -fy;
            part[5][lane] = -fz;
        }
        for (dst, src) in [
            &mut *px, &mut *py, &mut *pz, &mut *pfx, &mut *pfy, &mut *pfz,
        ]
        .into_iter()
        .zip(&part)
        {
            dst[b..b + LANES].copy_from_slice(src);
        }
    }
    acc
}

/// Cell index `c` wrapped into [0, n) and the shift (a multiple of the box length `l`) that
/// brings that cell's particles next to the unwrapped cell.
#[inline]
fn wrap_cell(c: i64, n: usize, l: f64) -> (usize, f64) {
    if c < 0 {
        ((c + n as i64) as usize, -l)
    } else if c >= n as i64 {
        ((c - n as i64) as usize, l)
    } else {
        (c as usize, 0.0)
    }
}
