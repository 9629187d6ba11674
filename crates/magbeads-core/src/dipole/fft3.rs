//! Three-dimensional real-to-complex FFTs of a P3M mesh (realfft along z, rustfft along y and
//! x), pruned to a region: when only the nodes [0, R_x) × [0, R_y) × [0, R_z) of the input are
//! non-zero and only those of the output are read (the zero-padded open-boundary mesh), the
//! passes skip the lines that are known to be zero or not needed. Lines are transformed in
//! batches of adjacent columns, so that every strided access reads whole cache lines, with
//! scratch allocated once per task and call.

use num_complex::Complex64;
use rayon::prelude::*;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// Columns transformed together in the strided passes.
const BATCH: usize = 8;

/// Planned transforms of one mesh with its non-zero region.
pub(crate) struct Fft3 {
    /// Mesh points per direction.
    pub mesh: [usize; 3],
    /// Region (nodes from 0) holding the non-zero input and the needed output.
    pub region: [usize; 3],
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    fy: Arc<dyn Fft<f64>>,
    iy: Arc<dyn Fft<f64>>,
    fx: Arc<dyn Fft<f64>>,
    ix: Arc<dyn Fft<f64>>,
}

impl Fft3 {
    /// Plans for `mesh` with the region `region` (each at most the mesh).
    pub fn new(mesh: [usize; 3], region: [usize; 3]) -> Fft3 {
        let [mx, my, mz] = mesh;
        let mut rp = RealFftPlanner::<f64>::new();
        let mut cp = FftPlanner::<f64>::new();
        Fft3 {
            mesh,
            region: [0, 1, 2].map(|d| region[d].clamp(1, mesh[d])),
            r2c: rp.plan_fft_forward(mz),
            c2r: rp.plan_fft_inverse(mz),
            fy: cp.plan_fft_forward(my),
            iy: cp.plan_fft_inverse(my),
            fx: cp.plan_fft_forward(mx),
            ix: cp.plan_fft_inverse(mx),
        }
    }

    /// Complex points of the half spectrum, mx · my · (mz/2 + 1).
    pub fn spectrum_len(&self) -> usize {
        self.mesh[0] * self.mesh[1] * (self.mesh[2] / 2 + 1)
    }

    /// Real points of the region's lines, R_x · R_y · m_z: the layout of the real meshes that
    /// [`Fft3::forward`] reads and [`Fft3::inverse`] writes (the lines (i, j) of the region,
    /// i-major, each a whole line of m_z points).
    pub fn real_len(&self) -> usize {
        self.region[0] * self.region[1] * self.mesh[2]
    }

    /// Forward transform of `real` (the region's lines, [`Fft3::real_len`]; the mesh is zero
    /// elsewhere) into `spec` (unnormalised).
    pub fn forward(&self, real: &mut [f64], spec: &mut [Complex64]) {
        let [_, my, mz] = self.mesh;
        let [rx, ry, _] = self.region;
        let mzh = mz / 2 + 1;
        let (inside, outside) = spec.split_at_mut(rx * my * mzh);
        outside
            .par_chunks_mut(mzh * my)
            .for_each(|plane| plane.fill(Complex64::default()));
        inside
            .par_chunks_mut(mzh * my)
            .zip(real.par_chunks_mut(mz * ry))
            .for_each(|(splane, rplane)| {
                let mut scratch = vec![Complex64::default(); self.r2c.get_scratch_len()];
                for (j, s) in splane.chunks_mut(mzh).enumerate() {
                    if j < ry {
                        let line = &mut rplane[j * mz..(j + 1) * mz];
                        self.r2c
                            .process_with_scratch(line, s, &mut scratch)
                            .expect("sizes match the plan");
                    } else {
                        s.fill(Complex64::default());
                    }
                }
            });
        self.ypass(spec, &self.fy);
        self.xpass(spec, &self.fx);
    }

    /// Inverse transform of `spec` (destroyed) into `real`, the region's lines
    /// ([`Fft3::real_len`]), unnormalised.
    pub fn inverse(&self, spec: &mut [Complex64], real: &mut [f64]) {
        let [_, my, mz] = self.mesh;
        let ry = self.region[1];
        let mzh = mz / 2 + 1;
        self.xpass(spec, &self.ix);
        self.ypass(spec, &self.iy);
        real.par_chunks_mut(mz * ry)
            .zip(spec.par_chunks_mut(mzh * my))
            .for_each(|(rplane, splane)| {
                let mut scratch = vec![Complex64::default(); self.c2r.get_scratch_len()];
                for (r, s) in rplane.chunks_mut(mz).zip(splane.chunks_mut(mzh)) {
                    // The c2r transform needs real DC and Nyquist inputs; they are real up to
                    // rounding.
                    s[0].im = 0.0;
                    if mz % 2 == 0 {
                        s[mzh - 1].im = 0.0;
                    }
                    self.c2r
                        .process_with_scratch(s, r, &mut scratch)
                        .expect("sizes match the plan");
                }
            });
    }

    /// Transforms along y every plane i < R_x (the others are zero, or not needed).
    fn ypass(&self, spec: &mut [Complex64], fft: &Arc<dyn Fft<f64>>) {
        let [_, my, mz] = self.mesh;
        let mzh = mz / 2 + 1;
        spec.par_chunks_mut(my * mzh)
            .take(self.region[0])
            .for_each(|plane| {
                let mut line = vec![Complex64::default(); BATCH * my];
                let mut scratch = vec![Complex64::default(); fft.get_inplace_scratch_len()];
                for l0 in (0..mzh).step_by(BATCH) {
                    let b = BATCH.min(mzh - l0);
                    for j in 0..my {
                        let row = &plane[j * mzh + l0..j * mzh + l0 + b];
                        for (c, v) in row.iter().enumerate() {
                            line[c * my + j] = *v;
                        }
                    }
                    fft.process_with_scratch(&mut line[..b * my], &mut scratch);
                    for j in 0..my {
                        let row = &mut plane[j * mzh + l0..j * mzh + l0 + b];
                        for (c, v) in row.iter_mut().enumerate() {
                            *v = line[c * my + j];
                        }
                    }
                }
            });
    }

    /// Transforms along x every column, in batches of adjacent columns.
    fn xpass(&self, spec: &mut [Complex64], fft: &Arc<dyn Fft<f64>>) {
        let [mx, my, mz] = self.mesh;
        let stride = my * (mz / 2 + 1);
        let ptr = SharedSlice(spec.as_mut_ptr(), spec.len());
        let starts: Vec<usize> = (0..stride).step_by(BATCH).collect();
        starts
            .par_chunks(8.max(starts.len() / 64))
            .for_each(|chunk| {
                let mut line = vec![Complex64::default(); BATCH * mx];
                let mut scratch = vec![Complex64::default(); fft.get_inplace_scratch_len()];
                for &c0 in chunk {
                    let b = BATCH.min(stride - c0);
                    for i in 0..mx {
                        for c in 0..b {
                            // SAFETY: columns c0..c0 + b belong to this task alone.
                            line[c * mx + i] = unsafe { ptr.get(i * stride + c0 + c) };
                        }
                    }
                    fft.process_with_scratch(&mut line[..b * mx], &mut scratch);
                    for i in 0..mx {
                        for c in 0..b {
                            // SAFETY: as above.
                            unsafe { ptr.set(i * stride + c0 + c, line[c * mx + i]) };
                        }
                    }
                }
            });
    }
}

/// A raw slice shared between rayon tasks that touch disjoint elements.
#[derive(Clone, Copy)]
pub(crate) struct SharedSlice(pub *mut Complex64, pub usize);
unsafe impl Send for SharedSlice {}
unsafe impl Sync for SharedSlice {}
impl SharedSlice {
    /// # Safety
    /// `i` is in bounds and no other task touches element `i` concurrently.
    pub unsafe fn get(&self, i: usize) -> Complex64 {
        debug_assert!(i < self.1);
        *self.0.add(i)
    }
    /// # Safety
    /// As for `get`.
    pub unsafe fn set(&self, i: usize, v: Complex64) {
        debug_assert!(i < self.1);
        *self.0.add(i) = v;
    }
}

/// Smallest FFT-friendly size (2^a 3^b 5^c) ≥ `n`.
pub fn fft_size(n: usize) -> usize {
    let mut m = n.max(4);
    loop {
        let mut r = m;
        for f in [2, 3, 5] {
            while r % f == 0 {
                r /= f;
            }
        }
        if r == 1 && m % 2 == 0 {
            return m;
        }
        m += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pruned and batched transforms of the region's lines against a plain O(N²) DFT on a
    /// small mesh, and the inverse recovering the input (times the mesh size) on the region.
    #[test]
    fn pruned_transform_matches_the_direct_dft() {
        let (mesh, region) = ([6, 10, 8], [3, 4, 5]);
        let [mx, my, mz] = mesh;
        let fft = Fft3::new(mesh, region);
        let mut real = vec![0.0; fft.real_len()];
        let at = |i: usize, j: usize, k: usize| (i * region[1] + j) * mz + k;
        let mut seed = 11u64;
        for i in 0..region[0] {
            for j in 0..region[1] {
                for k in 0..region[2] {
                    real[at(i, j, k)] = super::super::direct::tests::uniform(&mut seed);
                }
            }
        }
        let input = real.clone();
        let mut spec = vec![Complex64::default(); fft.spectrum_len()];
        fft.forward(&mut real, &mut spec);
        let mzh = mz / 2 + 1;
        let tau = 2.0 * std::f64::consts::PI;
        for (a, b, c) in [(0, 0, 0), (1, 3, 2), (5, 9, 4), (2, 7, 1)] {
            let mut sum = Complex64::default();
            for i in 0..region[0] {
                for j in 0..region[1] {
                    for k in 0..region[2] {
                        let phase = -tau
                            * ((a * i) as f64 / mx as f64
                                + (b * j) as f64 / my as f64
                                + (c * k) as f64 / mz as f64);
                        sum += input[at(i, j, k)] * Complex64::from_polar(1.0, phase);
                    }
                }
            }
            let got = spec[(a * my + b) * mzh + c];
            assert!((got - sum).norm() < 1e-12, "{a} {b} {c}: {got} vs {sum}");
        }
        let mut back = vec![0.0; fft.real_len()];
        fft.inverse(&mut spec, &mut back);
        let scale = (mx * my * mz) as f64;
        for i in 0..region[0] {
            for j in 0..region[1] {
                for k in 0..mz {
                    let idx = at(i, j, k);
                    assert!((back[idx] / scale - input[idx]).abs() < 1e-13);
                }
            }
        }
    }
}
