//! Dipolar P3M for a periodic box (Cerdà et al. 2008 style, ik-differentiation, tin-foil
//! boundary): the Ewald splitting of [`super::Ewald`] with the reciprocal sum done on a mesh.
//!
//! Pipeline per evaluation: assign the three moment components to the mesh with cardinal
//! B-splines of order p → real-to-complex FFTs → multiply by the influence function and −k(k·M̂)
//! (field) and −i k_b k_a (k·M̂) (field gradient) → 9 inverse FFTs → interpolate field and
//! gradient back with the same splines → add the erfc-screened real-space pairs (cell list)
//! and the self-field 4α³/(3√π)·m_i. Force = (m·∇)B, torque = m × B, energy = −½ Σ m·B.
//!
//! Influence function: G(k) Ũ²(k) / [Σ_m Ũ²(k + 2πm/h)]² with G = 4π e^{−k²/4α²}/k² and
//! Ũ = Π sinc(k_d h_d/2)^p: the Ewald kernel deconvolved for assignment and interpolation with
//! the alias sums of the denominator (the principal term of the optimal influence function).

#![allow(clippy::needless_range_loop)] // mesh loops index several arrays by the same (i, j, k)

use super::fft3::Fft3;
use super::real_space::{RealScratch, RealSpace};
use super::special::{alias_sum, sinc};
use super::{DipoleOutput, RealKernel};
use glam::DVec3;
use num_complex::Complex64;
use rayon::prelude::*;
use std::f64::consts::PI;

/// Mesh, assignment order, splitting and cut-off of a P3M evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct P3mParams {
    /// Mesh points per direction.
    pub mesh: [usize; 3],
    /// Assignment order p (1–7).
    pub order: usize,
    /// Splitting parameter α, 1/length.
    pub alpha: f64,
    /// Real-space cut-off, length.
    pub r_cut: f64,
}

/// A planned periodic dipolar P3M solver.
pub struct P3m {
    /// Prefactor µ0/4π (SI) or 1 (reduced).
    pub prefactor: f64,
    /// Box lengths.
    pub lengths: DVec3,
    /// Parameters.
    pub params: P3mParams,
    /// Real-space pair kernel (erfc and precision), [`RealKernel::for_accuracy`] of the target.
    pub kernel: RealKernel,
    /// Skin of the real-space cluster pair list, length: the list is built for r_cut + skin
    /// and kept until a particle has moved skin/2 (0, the default: rebuilt whenever a position
    /// changes; the right choice for static configurations).
    pub list_skin: f64,
    /// Open boundaries: the meshed region's extent (see [`P3m::plan_open`]); periodic: `None`.
    open: Option<DVec3>,
    influence: Vec<f64>,
    kx: Vec<f64>,
    ky: Vec<f64>,
    kz: Vec<f64>,
    fft: Fft3,
    /// The 9 real meshes (the region's lines, [`Fft3::real_len`]): the moment components
    /// (0–2) on input, then the field (0–2) and its gradient (3–8) on output.
    real: Vec<Vec<f64>>,
    /// s = G(k)·(k·M̂): the spectrum every output channel derives from.
    spectrum: Vec<Complex64>,
    /// One transformed channel at a time (a moment component, then each output channel).
    channel: Vec<Complex64>,
    partial: Vec<Vec<[f64; 3]>>,
    packed: Vec<[f64; 9]>,
    real_scratch: RealScratch,
    order: Vec<u32>,
    rows: Vec<usize>,
    sorted: Vec<[DVec3; 2]>,
    /// Mesh coordinates and moments of the particles in mesh order.
    inputs: Vec<[DVec3; 2]>,
    /// Wall-clock seconds of each stage of the last evaluation.
    pub times: P3mTimes,
}

/// Wall-clock seconds spent in each stage of one P3M evaluation.
#[derive(Clone, Copy, Debug, Default)]
pub struct P3mTimes {
    /// Sorting the particles and assigning their moments to the mesh, s.
    pub assign_s: f64,
    /// Forward and inverse FFTs, s.
    pub fft_s: f64,
    /// Products with the influence function in k-space, s.
    pub kspace_s: f64,
    /// Back-interpolation of field and field gradient, s.
    pub interpolate_s: f64,
    /// Real-space (erfc-screened) pair sum, s.
    pub real_space_s: f64,
}

impl P3mTimes {
    /// The stages as (name, seconds) pairs for reports.
    pub fn named(&self) -> Vec<(String, f64)> {
        vec![
            ("assign_s".into(), self.assign_s),
            ("fft_s".into(), self.fft_s),
            ("kspace_s".into(), self.kspace_s),
            ("interpolate_s".into(), self.interpolate_s),
            ("real_space_s".into(), self.real_space_s),
        ]
    }
}

impl std::fmt::Debug for P3m {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("P3m")
            .field("params", &self.params)
            .field("lengths", &self.lengths)
            .finish()
    }
}

impl Clone for P3m {
    /// A fresh plan with the same box, parameters, boundary and real-space kernel (scratch is
    /// not copied).
    fn clone(&self) -> Self {
        let mut p = P3m::plan_inner(self.prefactor, self.lengths, self.params, self.open);
        p.kernel = self.kernel;
        p
    }
}

/// Cardinal B-spline weights of order `p` (1–7) for the mesh coordinate `u`: writes the p
/// weights of the nodes first, first + 1, … into `w` and returns `first`. The weight of node n
/// is M_p(u − n + p/2), M_p the cardinal B-spline on [0, p], computed by the Cox–de Boor
/// recursion v_q[j] = [(f + j) v_{q−1}[j] + (q − f − j) v_{q−1}[j − 1]]/(q − 1), v_q[j] = M_q(f + j).
#[inline]
fn weights(u: f64, p: usize, w: &mut [f64; 8]) -> i64 {
    let x = u - 0.5 * p as f64;
    let fl = x.floor();
    let f = x - fl;
    let mut v = [0.0; 8];
    v[0] = 1.0;
    for q in 2..=p {
        for j in (0..q).rev() {
            let a = if j + 1 < q {
                (f + j as f64) * v[j]
            } else {
                0.0
            };
            let b = if j >= 1 {
                (q as f64 - f - j as f64) * v[j - 1]
            } else {
                0.0
            };
            v[j] = (a + b) * INV_INT[q - 1];
        }
    }
    for k in 0..p {
        w[k] = v[p - 1 - k];
    }
    fl as i64 + 1
}

/// 1/k for k = 1..7 (index k; the recursion multiplies instead of dividing).
const INV_INT: [f64; 8] = [
    0.0,
    1.0,
    1.0 / 2.0,
    1.0 / 3.0,
    1.0 / 4.0,
    1.0 / 5.0,
    1.0 / 6.0,
    1.0 / 7.0,
];

/// The assignment stencil of one particle: the B-spline weights, the wrapped mesh rows of its
/// p nodes along x and y, and its first node along z in rows padded by p − 1 ghost nodes, so
/// that its p nodes along z are contiguous (see [`padded_row`]).
struct Stencil {
    w: [[f64; 8]; 3],
    nx: [usize; 8],
    ny: [usize; 8],
    z0: usize,
}

/// Length of a region row of `rz` nodes padded for stencils of order `p`: node k of a padded
/// row is mesh node k mod m_z, so a stencil that starts at any node of the row stays inside it.
fn padded_row(rz: usize, p: usize) -> usize {
    rz + p - 1
}

impl Stencil {
    /// The stencil of order `p` at mesh coordinates `u` on a mesh of `mesh` nodes.
    #[inline(always)]
    fn new(u: DVec3, p: usize, mesh: [usize; 3]) -> Stencil {
        let mut w = [[0.0; 8]; 3];
        let mut first = [0i64; 3];
        for d in 0..3 {
            first[d] = weights(u[d], p, &mut w[d]);
        }
        let wrapped =
            |d: usize, c: usize| (first[d] + c as i64).rem_euclid(mesh[d] as i64) as usize;
        Stencil {
            w,
            nx: std::array::from_fn(|c| wrapped(0, c)),
            ny: std::array::from_fn(|c| wrapped(1, c)),
            z0: wrapped(2, 0),
        }
    }

    /// Adds the moment `m` spread over the stencil to the interleaved region mesh `mesh_t`
    /// (padded rows of `region[1]` × `region[0]` per x plane, [`padded_row`]; order `p` picks
    /// the unrolled loop).
    #[inline(always)]
    fn scatter(&self, p: usize, region: [usize; 2], m: DVec3, mesh_t: &mut [[f64; 3]]) {
        match p {
            1 => self.scatter_p::<1>(region, m, mesh_t),
            2 => self.scatter_p::<2>(region, m, mesh_t),
            3 => self.scatter_p::<3>(region, m, mesh_t),
            4 => self.scatter_p::<4>(region, m, mesh_t),
            5 => self.scatter_p::<5>(region, m, mesh_t),
            6 => self.scatter_p::<6>(region, m, mesh_t),
            _ => self.scatter_p::<7>(region, m, mesh_t),
        }
    }

    /// Calls `f(first, weight)` for the P² rows of the stencil along z: `first` is the index of
    /// its first node in padded region rows of `lz` nodes, `ry` rows per x plane, and the row's
    /// P nodes follow it.
    #[inline(always)]
    fn rows<const P: usize>(&self, [ry, lz]: [usize; 2], mut f: impl FnMut(usize, f64)) {
        let [wx, wy, _] = &self.w;
        for a in 0..P {
            for b in 0..P {
                f((self.nx[a] * ry + self.ny[b]) * lz + self.z0, wx[a] * wy[b]);
            }
        }
    }

    #[inline(always)]
    fn scatter_p<const P: usize>(&self, region: [usize; 2], m: DVec3, mesh_t: &mut [[f64; 3]]) {
        // The row's values: the z weights times the moment, node by node.
        let mut e = [0.0; 24];
        for c in 0..P {
            for d in 0..3 {
                e[3 * c + d] = self.w[2][c] * m[d];
            }
        }
        let flat = mesh_t.as_flattened_mut();
        self.rows::<P>(region, |first, wab| {
            let row = &mut flat[3 * first..3 * (first + P)];
            for (v, e) in row.iter_mut().zip(&e) {
                *v = wab.mul_add(*e, *v);
            }
        });
    }

    /// The 9 interleaved channels of `packed` (padded region rows as in [`Stencil::scatter`])
    /// interpolated with the stencil.
    #[inline(always)]
    fn gather(&self, p: usize, region: [usize; 2], packed: &[[f64; 9]]) -> [f64; 9] {
        match p {
            1 => self.gather_p::<1>(region, packed),
            2 => self.gather_p::<2>(region, packed),
            3 => self.gather_p::<3>(region, packed),
            4 => self.gather_p::<4>(region, packed),
            5 => self.gather_p::<5>(region, packed),
            6 => self.gather_p::<6>(region, packed),
            _ => self.gather_p::<7>(region, packed),
        }
    }

    #[inline(always)]
    fn gather_p<const P: usize>(&self, region: [usize; 2], packed: &[[f64; 9]]) -> [f64; 9] {
        let wz = &self.w[2];
        let mut acc = [0.0; 9];
        self.rows::<P>(region, |first, wab| {
            let row = &packed[first..first + P];
            let mut t = [0.0; 9];
            for c in 0..P {
                for ch in 0..9 {
                    t[ch] = wz[c].mul_add(row[c][ch], t[ch]);
                }
            }
            for ch in 0..9 {
                acc[ch] = wab.mul_add(t[ch], acc[ch]);
            }
        });
        acc
    }
}

/// Wave numbers of a mesh axis of `m` points over `l`, in FFT order; `half` gives 0..m/2.
fn wave_numbers(m: usize, l: f64, half: bool) -> Vec<f64> {
    let count = if half { m / 2 + 1 } else { m };
    (0..count)
        .map(|i| {
            let n = if i <= m / 2 {
                i as f64
            } else {
                i as f64 - m as f64
            };
            2.0 * PI * n / l
        })
        .collect()
}

/// Ũ(k)² and the alias sum Σ_m Ũ²(k + 2πm/h) along one axis for every mode of `k`.
fn axis_factors(k: &[f64], h: f64, p: usize) -> (Vec<f64>, Vec<f64>) {
    let mut u2 = Vec::with_capacity(k.len());
    let mut alias = Vec::with_capacity(k.len());
    for &kk in k {
        let u = sinc(0.5 * kk * h).powi(p as i32);
        u2.push(u * u);
        alias.push(alias_sum(kk, h, p));
    }
    (u2, alias)
}

/// Real DFT of erf(α r)/r sampled at the mesh nodes with minimum-image distances (value
/// 2α/√π at r = 0), in the r2c layout of the mesh. Beyond `used[d]` (the largest separation
/// any two particles can have along d) the kernel is tapered to zero by a C^∞ window that ends at
/// the half box, so that the periodic continuation is smooth and ik-differentiation stays
/// spectrally accurate where the kernel is used.
fn sampled_kernel_spectrum(lengths: DVec3, params: P3mParams, used: DVec3) -> Vec<f64> {
    let [mx, my, mz] = params.mesh;
    let h = DVec3::new(
        lengths.x / mx as f64,
        lengths.y / my as f64,
        lengths.z / mz as f64,
    );
    let alpha = params.alpha;
    let img = |i: usize, m: usize| {
        if i <= m / 2 {
            i as f64
        } else {
            i as f64 - m as f64
        }
    };
    let bump = |u: f64| if u > 0.0 { (-1.0 / u).exp() } else { 0.0 };
    let window = |x: f64, a: f64, b: f64| {
        let t = ((x.abs() - a) / (b - a)).clamp(0.0, 1.0);
        bump(1.0 - t) / (bump(1.0 - t) + bump(t))
    };
    let half = 0.5 * lengths;
    let mut real = vec![0.0; mx * my * mz];
    real.par_chunks_mut(my * mz)
        .enumerate()
        .for_each(|(i, plane)| {
            for j in 0..my {
                for k in 0..mz {
                    let x = DVec3::new(img(i, mx), img(j, my), img(k, mz)) * h;
                    let r = x.length();
                    let g = if r == 0.0 {
                        2.0 * alpha / PI.sqrt()
                    } else {
                        libm::erf(alpha * r) / r
                    };
                    let w = window(x.x, used.x, half.x)
                        * window(x.y, used.y, half.y)
                        * window(x.z, used.z, half.z);
                    plane[j * mz + k] = g * w;
                }
            }
        });
    let fft = Fft3::new(params.mesh, params.mesh);
    let mut spec = vec![Complex64::new(0.0, 0.0); fft.spectrum_len()];
    fft.forward(&mut real, &mut spec);
    spec.iter().map(|c| c.re).collect()
}

/// Output channel `ch` at wave vector `k` from s = G(k)·(k·M̂): the field −k_a s (channels
/// 0–2) or its gradient −i k_a k_b s (channels 3–8: xx, xy, xz, yy, yz, zz).
#[inline(always)]
fn output_channel(ch: usize, s: Complex64, k: [f64; 3]) -> Complex64 {
    const PAIRS: [(usize, usize); 6] = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];
    if ch < 3 {
        -s * k[ch]
    } else {
        let (a, b) = PAIRS[ch - 3];
        Complex64::new(s.im, -s.re) * (k[a] * k[b])
    }
}

/// Sets each point of the half spectrum `dst` from itself and the same point of `src`, in
/// parallel over x planes: `f(dst point, src point, its wave vector, its index)`, where `k`
/// holds the wave numbers along x, y and z (half).
fn for_each_wave<F>(dst: &mut [Complex64], src: &[Complex64], k: [&[f64]; 3], f: F)
where
    F: Fn(&mut Complex64, Complex64, [f64; 3], usize) + Sync,
{
    let [kx, ky, kz] = k;
    let plane = ky.len() * kz.len();
    dst.par_chunks_mut(plane)
        .zip(src.par_chunks(plane))
        .enumerate()
        .for_each(|(i, (d, s))| {
            for (j, &ky_j) in ky.iter().enumerate() {
                for (q, &kz_q) in kz.iter().enumerate() {
                    let idx = j * kz.len() + q;
                    f(&mut d[idx], s[idx], [kx[i], ky_j, kz_q], i * plane + idx);
                }
            }
        });
}

impl P3m {
    /// Plans a solver for box `lengths` with `params`.
    pub fn new(prefactor: f64, lengths: DVec3, params: P3mParams) -> P3m {
        Self::plan_inner(prefactor, lengths, params, None)
    }

    /// The open-boundary plan of [`super::OpenP3m`] on its doubled box; `used` is the largest
    /// particle separation per direction (the meshed region).
    pub(crate) fn plan_open(prefactor: f64, lengths: DVec3, params: P3mParams, used: DVec3) -> P3m {
        P3m::plan_inner(prefactor, lengths, params, Some(used))
    }

    /// Plans the mesh machinery in the box `lengths` with `params`; `open` (the largest particle
    /// separation per direction) replaces the periodic Ewald kernel by the DFT of the tapered
    /// long-range kernel erf(αr)/r sampled on the mesh (Hockney–Eastwood zero-padded
    /// convolution: the box is then the enlarged box of [`super::OpenP3m`]) and prunes the FFTs
    /// to the region the particles occupy.
    fn plan_inner(prefactor: f64, lengths: DVec3, params: P3mParams, open: Option<DVec3>) -> P3m {
        let [mx, my, mz] = params.mesh;
        let kx = wave_numbers(mx, lengths.x, false);
        let ky = wave_numbers(my, lengths.y, false);
        let kz = wave_numbers(mz, lengths.z, true);
        let h = [
            lengths.x / mx as f64,
            lengths.y / my as f64,
            lengths.z / mz as f64,
        ];
        let p = params.order;
        let (ux, ax) = axis_factors(&kx, h[0], p);
        let (uy, ay) = axis_factors(&ky, h[1], p);
        let (uz, az) = axis_factors(&kz, h[2], p);
        let mzh = mz / 2 + 1;
        let volume = lengths.x * lengths.y * lengths.z;
        let a2 = params.alpha * params.alpha;
        let mut influence = vec![0.0; mx * my * mzh];
        let sampled = open.map(|used| sampled_kernel_spectrum(lengths, params, used));
        let nmesh = (mx * my * mz) as f64;
        for i in 0..mx {
            for j in 0..my {
                for l in 0..mzh {
                    let k2 = kx[i] * kx[i] + ky[j] * ky[j] + kz[l] * kz[l];
                    if k2 == 0.0 {
                        continue;
                    }
                    let g = match &sampled {
                        // h³·DFT approximates the continuous transform; V = N h³.
                        Some(spec) => spec[(i * my + j) * mzh + l] * volume / nmesh,
                        None => 4.0 * PI * (-k2 / (4.0 * a2)).exp() / k2,
                    };
                    let num = ux[i] * uy[j] * uz[l];
                    let den = ax[i] * ay[j] * az[l];
                    influence[(i * my + j) * mzh + l] = prefactor / volume * g * num / (den * den);
                }
            }
        }
        // Open boundaries: only the nodes of the meshed region (which holds the particles and
        // their stencils, [`super::OpenP3m`]) are non-zero on input and read on output.
        let region = match open {
            Some(used) => [0, 1, 2].map(|d| (used[d] / h[d]).ceil() as usize + 2),
            None => params.mesh,
        };
        let fft = Fft3::new(params.mesh, region);
        // Nyquist modes carry no derivative.
        let zero_nyquist = |k: &mut Vec<f64>, m: usize| {
            if m % 2 == 0 && m / 2 < k.len() {
                k[m / 2] = 0.0;
            }
        };
        let (mut kx, mut ky, mut kz) = (kx, ky, kz);
        zero_nyquist(&mut kx, mx);
        zero_nyquist(&mut ky, my);
        zero_nyquist(&mut kz, mz);
        P3m {
            prefactor,
            lengths,
            params,
            kernel: RealKernel::Exact,
            list_skin: 0.0,
            open,
            influence,
            kx,
            ky,
            kz,
            fft,
            real: Vec::new(),
            spectrum: Vec::new(),
            channel: Vec::new(),
            partial: Vec::new(),
            real_scratch: RealScratch::default(),
            order: Vec::new(),
            rows: Vec::new(),
            sorted: Vec::new(),
            inputs: Vec::new(),
            packed: Vec::new(),
            times: P3mTimes::default(),
        }
    }

    /// Parameters for reports.
    pub fn parameters(&self) -> Vec<(String, f64)> {
        let p = &self.params;
        vec![
            ("mesh_x".into(), p.mesh[0] as f64),
            ("mesh_y".into(), p.mesh[1] as f64),
            ("mesh_z".into(), p.mesh[2] as f64),
            ("order".into(), p.order as f64),
            ("alpha".into(), p.alpha),
            ("r_cut".into(), p.r_cut),
        ]
    }

    /// Field, force, torque and energy in the periodic box: particles sorted into mesh order,
    /// moments assigned to the mesh, forward FFTs, the k-space products, inverse FFTs, the field
    /// and its gradient interpolated back, then the real-space pairs; each stage timed.
    pub fn compute(&mut self, pos: &[DVec3], mom: &[DVec3], out: &mut DipoleOutput) {
        let n = pos.len();
        out.reset(n);
        let mut clock = std::time::Instant::now();
        let mut lap = || {
            let now = std::time::Instant::now();
            let dt = (now - clock).as_secs_f64();
            clock = now;
            dt
        };
        self.sort_into_mesh_order(pos, mom);
        self.allocate_workspace();
        self.assign();
        self.times.assign_s = lap();
        (self.times.fft_s, self.times.kspace_s) = (0.0, 0.0);
        for a in 0..3 {
            self.fft.forward(&mut self.real[a], &mut self.channel);
            self.times.fft_s += lap();
            self.accumulate_moment_spectrum(a);
            self.times.kspace_s += lap();
        }
        for ch in 0..9 {
            self.output_channel_spectrum(ch);
            self.times.kspace_s += lap();
            self.fft.inverse(&mut self.channel, &mut self.real[ch]);
            self.times.fft_s += lap();
        }
        self.interpolate(out);
        self.times.interpolate_s = lap();
        self.real_space()
            .compute(pos, mom, out, &mut self.real_scratch);
        self.times.real_space_s = lap();
        let mut energy = 0.0;
        for i in 0..n {
            out.torque[i] = mom[i].cross(out.field[i]);
            energy -= 0.5 * mom[i].dot(out.field[i]);
        }
        out.energy = energy;
    }

    /// Mesh units of the box: mesh points per length along each axis, 1/m.
    fn inverse_spacing(&self) -> DVec3 {
        let [mx, my, mz] = self.params.mesh;
        let l = self.lengths;
        DVec3::new(mx as f64 / l.x, my as f64 / l.y, mz as f64 / l.z)
    }

    /// Sorts the particles into mesh order and gathers their positions (mesh units) and
    /// moments into `inputs` in that order.
    fn sort_into_mesh_order(&mut self, pos: &[DVec3], mom: &[DVec3]) {
        let n = pos.len();
        let [mx, my, _] = self.params.mesh;
        let inv_h = self.inverse_spacing();
        let wrap = |i: i64, m: usize| i.rem_euclid(m as i64) as usize;
        // Particles in mesh order (by the x-y row of their stencil's first node, a counting
        // sort), so that the assignment and interpolation stencils of consecutive particles
        // share cache lines.
        let row_of = |r: DVec3| {
            let u = r * inv_h;
            wrap(u.x.floor() as i64, mx) * my + wrap(u.y.floor() as i64, my)
        };
        self.rows.clear();
        self.rows.resize(mx * my + 1, 0);
        for r in pos {
            self.rows[row_of(*r) + 1] += 1;
        }
        for k in 0..mx * my {
            self.rows[k + 1] += self.rows[k];
        }
        self.order.clear();
        self.order.resize(n, 0);
        for (i, r) in pos.iter().enumerate() {
            let slot = &mut self.rows[row_of(*r)];
            self.order[*slot] = i as u32;
            *slot += 1;
        }
        let order = &self.order;
        // Gathered once into mesh order: the stencil loops then read them sequentially instead
        // of waiting on one cache miss per particle at the head of each stencil.
        self.inputs.resize(n, [DVec3::ZERO; 2]);
        self.inputs
            .par_iter_mut()
            .zip(order.par_iter())
            .for_each(|(v, &i)| *v = [pos[i as usize] * inv_h, mom[i as usize]]);
    }

    /// Assigns the moments of `inputs` to the real meshes of the three components.
    fn assign(&mut self) {
        let n = self.inputs.len();
        let mesh = self.params.mesh;
        let mz = mesh[2];
        let p = self.params.order;
        let inputs = &self.inputs;
        // Assignment, in parallel into one interleaved mesh of the region per task, then summed
        // into the FFT meshes (zero beyond the region along z; rows outside it are not read).
        let [rx, ry, rz] = self.fft.region;
        let lz = padded_row(rz, p);
        let cells = rx * ry * lz;
        let tasks = rayon::current_num_threads().clamp(1, 16);
        self.partial.resize(tasks, Vec::new());
        let chunk = n.div_ceil(tasks).max(1);
        self.partial
            .par_iter_mut()
            .enumerate()
            .for_each(|(t, mesh_t)| {
                mesh_t.clear();
                mesh_t.resize(cells, [0.0; 3]);
                let lo = (t * chunk).min(n);
                let hi = ((t + 1) * chunk).min(n);
                for &[u, m] in &inputs[lo..hi] {
                    Stencil::new(u, p, mesh).scatter(p, [ry, lz], m, mesh_t);
                }
            });
        {
            let partial = &self.partial;
            let [r0, r1, r2] = {
                let (a, rest) = self.real.split_at_mut(1);
                let (b, rest) = rest.split_at_mut(1);
                [&mut a[0], &mut b[0], &mut rest[0]]
            };
            r0.par_chunks_mut(ry * mz)
                .zip(r1.par_chunks_mut(ry * mz))
                .zip(r2.par_chunks_mut(ry * mz))
                .enumerate()
                .for_each(|(i, ((a, b), c))| {
                    for j in 0..ry {
                        // Zero beyond the region too: the forward FFT reads whole lines.
                        let row = j * mz;
                        for k in 0..mz {
                            (a[row + k], b[row + k], c[row + k]) = (0.0, 0.0, 0.0);
                        }
                        // Padded node k is mesh node k mod m_z.
                        for k in 0..lz {
                            let mut v = [0.0; 3];
                            for mesh_t in partial {
                                let cell = &mesh_t[(i * ry + j) * lz + k];
                                for d in 0..3 {
                                    v[d] += cell[d];
                                }
                            }
                            let idx = row + k % mz;
                            a[idx] += v[0];
                            b[idx] += v[1];
                            c[idx] += v[2];
                        }
                    }
                });
        }
    }

    /// Adds moment component `a`'s spectrum (in `channel`) to s = G(k)·(k·M̂) in `spectrum`:
    /// the first component sets it, the last multiplies by the influence function G.
    fn accumulate_moment_spectrum(&mut self, a: usize) {
        let g = &self.influence;
        let k = [&self.kx[..], &self.ky[..], &self.kz[..]];
        for_each_wave(&mut self.spectrum, &self.channel, k, |s, c, k, idx| {
            *s = match a {
                0 => c * k[a],
                1 => *s + c * k[a],
                _ => (*s + c * k[a]) * g[idx],
            }
        });
    }

    /// Writes output channel `ch` ([`output_channel`]) of s into `channel`.
    fn output_channel_spectrum(&mut self, ch: usize) {
        let k = [&self.kx[..], &self.ky[..], &self.kz[..]];
        for_each_wave(&mut self.channel, &self.spectrum, k, |c, s, k, _| {
            *c = output_channel(ch, s, k)
        });
    }

    /// Allocates the meshes of an evaluation where [`P3m::release_workspace`] (or the plan)
    /// left them empty.
    fn allocate_workspace(&mut self) {
        let (real, spectrum) = (self.fft.real_len(), self.fft.spectrum_len());
        self.real.resize(9, Vec::new());
        for r in &mut self.real {
            r.resize(real, 0.0);
        }
        self.spectrum.resize(spectrum, Complex64::default());
        self.channel.resize(spectrum, Complex64::default());
    }

    /// Frees the meshes and buffers of an evaluation (the next one allocates them again): for
    /// a plan kept while others are tried.
    pub(crate) fn release_workspace(&mut self) {
        self.real = Vec::new();
        self.spectrum = Vec::new();
        self.channel = Vec::new();
        self.partial = Vec::new();
        self.packed = Vec::new();
        self.real_scratch = RealScratch::default();
    }

    /// Interpolates the field and its gradient back to the particles of `inputs`, adds the
    /// self term, and writes field and force into `out` in input order.
    fn interpolate(&mut self, out: &mut DipoleOutput) {
        let n = self.inputs.len();
        let mesh = self.params.mesh;
        let mz = mesh[2];
        let p = self.params.order;
        let [_, ry, rz] = self.fft.region;
        let lz = padded_row(rz, p);
        let cells = self.fft.region[0] * ry * lz;
        let (order, inputs) = (&self.order, &self.inputs);
        // Back-interpolation of 9 channels, interleaved per region node for locality; the
        // inverse FFT's 1/N is inside the influence function.
        self.packed.resize(cells, [0.0; 9]);
        {
            let real = &self.real;
            self.packed
                .par_chunks_mut(lz)
                .enumerate()
                .for_each(|(row, dst)| {
                    let (i, j) = (row / ry, row % ry);
                    let src = (i * ry + j) * mz;
                    for (k, v) in dst.iter_mut().enumerate() {
                        for ch in 0..9 {
                            v[ch] = real[ch][src + k % mz];
                        }
                    }
                });
        }
        let packed = &self.packed;
        let alpha = self.params.alpha;
        let self_coef = 4.0 * alpha.powi(3) / (3.0 * PI.sqrt()) * self.prefactor;
        self.sorted.resize(n, [DVec3::ZERO; 2]);
        self.sorted
            .par_iter_mut()
            .zip(inputs.par_iter())
            .for_each(|([b, f], &[u, m])| {
                let acc = Stencil::new(u, p, mesh).gather(p, [ry, lz], packed);
                *b = DVec3::new(acc[0], acc[1], acc[2]) + self_coef * m;
                let (gxx, gxy, gxz, gyy, gyz, gzz) =
                    (acc[3], acc[4], acc[5], acc[6], acc[7], acc[8]);
                *f = DVec3::new(
                    gxx * m.x + gxy * m.y + gxz * m.z,
                    gxy * m.x + gyy * m.y + gyz * m.z,
                    gxz * m.x + gyz * m.y + gzz * m.z,
                );
            });
        for (&i, [b, f]) in order.iter().zip(&self.sorted) {
            out.field[i as usize] = *b;
            out.force[i as usize] = *f;
        }
    }

    /// The real-space part of this solver.
    pub(crate) fn real_space(&self) -> RealSpace {
        RealSpace {
            lengths: self.lengths,
            r_cut: self.params.r_cut,
            skin: self.list_skin,
            alpha: self.params.alpha,
            prefactor: self.prefactor,
            kernel: self.kernel,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::testdata::*;
    use super::super::{DipoleOutput, Ewald};
    use super::*;

    #[test]
    fn spline_weights_sum_to_one_and_are_centred() {
        for p in 1..=7 {
            for &u in &[3.0, 3.25, 3.5, 3.99, 4.5001] {
                let mut w = [0.0; 8];
                let first = weights(u, p, &mut w);
                let s: f64 = w[..p].iter().sum();
                assert!((s - 1.0).abs() < 1e-12, "p {p} u {u}: sum {s}");
                let mean: f64 = (0..p).map(|k| w[k] * (first + k as i64) as f64).sum();
                assert!(
                    (mean - u).abs() < 1e-12 || p == 1,
                    "p {p} u {u}: centre {mean}"
                );
            }
        }
    }

    /// Chains of touching dipoles along z at random positions in the box (inhomogeneous).
    fn chains(lengths: DVec3, count: usize, len: usize, seed: u64) -> (Vec<DVec3>, Vec<DVec3>) {
        let mut s = seed;
        let mut r = || super::super::direct::tests::uniform(&mut s);
        let (mut pos, mut mom) = (Vec::new(), Vec::new());
        for _ in 0..count {
            let base = DVec3::new(
                r() * lengths.x,
                r() * lengths.y,
                r() * (lengths.z - len as f64),
            );
            for k in 0..len {
                pos.push(base + DVec3::new(0.0, 0.0, k as f64 + 0.5));
                mom.push(DVec3::new(0.05 * (r() - 0.5), 0.05 * (r() - 0.5), 1.0));
            }
        }
        (pos, mom)
    }

    #[test]
    fn tuned_error_meets_three_targets_on_random_and_chained_systems() {
        let (rpos, rmom) = config("slab80.csv");
        let rl = box_lengths("slab80.csv");
        let cl = DVec3::new(14.0, 14.0, 12.0);
        let (cpos, cmom) = chains(cl, 30, 6, 99);
        for (name, pos, mom, l) in [("random", &rpos, &rmom, rl), ("chains", &cpos, &cmom, cl)] {
            let mut reference = DipoleOutput::default();
            Ewald::with_exponent(1.0, l, 30.0).compute(pos, mom, &mut reference);
            for acc in [1e-3, 1e-4, 1e-5] {
                // The a priori estimate of the plain tuning is within a factor 3 of the truth.
                let (mut p3m, estimate) = P3m::tuned(1.0, l, pos, mom, acc);
                let mut out = DipoleOutput::default();
                p3m.compute(pos, mom, &mut out);
                let measured = rel_rms(&out.force, &reference.force);
                println!("{name}: target {acc:e} estimate {estimate:.3e} measured {measured:.3e} params {:?}", p3m.params);
                assert!(
                    measured / estimate < 3.0 && estimate / measured < 3.0,
                    "{name}: estimate {estimate:e} vs measured {measured:e}"
                );
                // The checked tuning meets the target against the exact Ewald sum.
                let (mut checked, _, self_measured) = P3m::tuned_checked(1.0, l, pos, mom, acc);
                checked.compute(pos, mom, &mut out);
                let measured = rel_rms(&out.force, &reference.force);
                println!("{name}: checked: measured {measured:.3e} (self-check {self_measured:.3e}) params {:?}", checked.params);
                assert!(
                    measured < acc,
                    "{name}: target {acc:e}, measured {measured:e}"
                );
            }
        }
    }

    /// An evaluation after the workspace was released allocates it again and gives the same
    /// numbers bit for bit (open and periodic).
    #[test]
    fn a_released_workspace_gives_the_same_evaluation() {
        let (pos, mom) = config("slab80.csv");
        let l = box_lengths("slab80.csv");
        let params = P3mParams {
            mesh: [16, 16, 8],
            order: 5,
            alpha: 7.0 / l.min_element(),
            r_cut: 0.45 * l.min_element(),
        };
        let (lo, hi) = super::super::p3m_open::bounds(&pos);
        let mut open = super::super::OpenP3m::new(1.0, lo, hi, params, 12);
        let mut periodic = P3m::new(1.0, l, params);
        let (mut first, mut again) = (DipoleOutput::default(), DipoleOutput::default());
        open.compute(&pos, &mom, &mut first);
        open.inner.release_workspace();
        assert!(open.inner.real.is_empty() && open.inner.spectrum.is_empty());
        open.compute(&pos, &mom, &mut again);
        assert!(first.force == again.force && first.field == again.field);
        periodic.compute(&pos, &mom, &mut first);
        periodic.release_workspace();
        periodic.compute(&pos, &mom, &mut again);
        assert!(first.force == again.force && first.field == again.field);
    }

    #[test]
    fn matches_ewald_on_the_reference_configurations() {
        for (name, mesh) in [("random60", [32, 32, 32]), ("slab80", [64, 64, 24])] {
            let csv = format!("{name}.csv");
            let (pos, mom) = config(&csv);
            let l = box_lengths(&csv);
            let mut reference = DipoleOutput::default();
            Ewald::with_exponent(1.0, l, 30.0).compute(&pos, &mom, &mut reference);
            let rc = 0.49 * l.min_element();
            let alpha = 3.6 / rc;
            let mut p3m = P3m::new(
                1.0,
                l,
                P3mParams {
                    mesh,
                    order: 6,
                    alpha,
                    r_cut: rc,
                },
            );
            let mut out = DipoleOutput::default();
            p3m.compute(&pos, &mom, &mut out);
            let (ef, et, eb) = (
                rel_rms(&out.force, &reference.force),
                rel_rms(&out.torque, &reference.torque),
                rel_rms(&out.field, &reference.field),
            );
            assert!(
                ef < 1e-4 && et < 1e-4 && eb < 1e-4,
                "{name}: force {ef:e} torque {et:e} field {eb:e}"
            );
            assert!((out.energy - reference.energy).abs() < 1e-4 * reference.energy.abs().max(1.0));
        }
    }
}
