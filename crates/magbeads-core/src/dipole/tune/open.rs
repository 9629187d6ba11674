//! The planner of [`OpenP3m`]: the fastest plan for a target rms force error relative to the
//! rms force, checked against the exact direct sum (every particle up to 20 000, else a seeded
//! sample of 400) and re-tuned tighter while the check fails.

use super::{candidates_up_to, model_cost, Tuned};
use crate::dipole::direct::DirectSum;
use crate::dipole::fft3::fft_size;
use crate::dipole::p3m::P3mParams;
use crate::dipole::p3m_open::{bounds, OpenP3m, SelfCheck};
use crate::dipole::{dipole_field, dipole_force, DipoleOutput, RealKernel};
use glam::DVec3;
use rayon::prelude::*;

impl OpenP3m {
    /// Taper width (mesh nodes) for a relative accuracy target: the window that ends the
    /// sampled kernel at the half box leaves an error floor that falls with its width; 12 nodes
    /// stay below 1e-4, 18 below 5e-5 and 24 below 1e-5 (measured against the direct sum,
    /// `docs/PERFORMANCE.md`).
    pub fn taper_for(accuracy: f64) -> usize {
        if accuracy >= 5e-5 {
            12
        } else if accuracy >= 1e-5 {
            18
        } else {
            24
        }
    }

    /// Tunes for a target rms force error `accuracy` relative to the rms force and checks it
    /// against the exact direct sum (all particles up to 20 000, else a seeded sample of 400).
    /// The candidates of [`candidates_up_to`] are ranked by a cost model of the padded mesh,
    /// and above 2 000 particles the cheapest of each of the 4 best cut-offs is timed. While
    /// the measured error exceeds the target, the target is tightened by the excess and the
    /// solver re-tuned (at most 4 rounds). Returns the solver, its a priori estimate and the
    /// measured error (both relative). Both the force and the field (on which mutual
    /// induction iterates) must meet the target ([`OpenP3m::tuned_checked_judging`]).
    pub fn tuned_checked(
        prefactor: f64,
        pos: &[DVec3],
        mom: &[DVec3],
        accuracy: f64,
    ) -> (OpenP3m, f64, SelfCheck) {
        Self::tuned_checked_judging(prefactor, pos, mom, accuracy, true)
    }

    /// [`OpenP3m::tuned_checked`], with the field judged against the target only where
    /// `judge_field` is set (the force always is). A caller that needs the forces alone gets
    /// a cheaper plan: the field's relative error is usually the larger one and then decides.
    /// Both errors are measured and returned either way.
    pub fn tuned_checked_judging(
        prefactor: f64,
        pos: &[DVec3],
        mom: &[DVec3],
        accuracy: f64,
        judge_field: bool,
    ) -> (OpenP3m, f64, SelfCheck) {
        let n = pos.len();
        let (lo, hi) = bounds(pos);
        let m2: f64 = mom.iter().map(|m| m.length_squared()).sum();
        let spacing = ((hi - lo).x * (hi - lo).y * (hi - lo).z / n as f64)
            .cbrt()
            .max(1e-300);
        let sample = check_sample(n);
        let (f_ref, b_ref) = exact_at(pos, mom, &sample);
        let f_rms =
            (f_ref.iter().map(|f| f.length_squared()).sum::<f64>() / sample.len() as f64).sqrt();
        let rc_max = 8.0 * spacing;
        let mut target = accuracy;
        let mut out = DipoleOutput::default();
        let mut last = None;
        for _ in 0..4 {
            let request = Request {
                target: target * f_rms,
                m2,
                rc_max,
                taper: Self::taper_for(target),
                kernel: RealKernel::for_accuracy(target),
            };
            let Some((mut solver, estimate)) = Self::fastest(lo, hi, pos, mom, &request) else {
                break;
            };
            solver.compute(pos, mom, &mut out);
            let check = SelfCheck {
                force: relative_at(&sample, &out.force, &f_ref),
                field: relative_at(&sample, &out.field, &b_ref),
            };
            last = Some((solver.params, request, estimate / f_rms, check));
            let worst = if judge_field {
                check.force.max(check.field)
            } else {
                check.force
            };
            if worst <= accuracy {
                break;
            }
            target *= accuracy / worst / 1.3;
        }
        let Some((params, request, estimate, measured)) = last else {
            let params = P3mParams {
                mesh: [16, 16, 16],
                order: 5,
                alpha: 3.0 / rc_max,
                r_cut: rc_max,
            };
            let solver = OpenP3m::new(prefactor, lo, hi, params, Self::taper_for(accuracy));
            let unknown = SelfCheck {
                force: f64::NAN,
                field: f64::NAN,
            };
            return (solver, f64::NAN, unknown);
        };
        let mut solver = OpenP3m::new(prefactor, lo, hi, params, request.taper);
        solver.inner.kernel = request.kernel;
        (solver, estimate, measured)
    }

    /// This solver's errors on (`pos`, `mom`) against the exact direct sum, measured as the
    /// tuner measures them (every particle up to 20 000, else the seeded sample of 400): for a
    /// plan reused without tuning.
    pub fn self_check(&mut self, pos: &[DVec3], mom: &[DVec3]) -> SelfCheck {
        let sample = check_sample(pos.len());
        let (f_ref, b_ref) = exact_at(pos, mom, &sample);
        let k = self.prefactor;
        let scaled = |v: Vec<DVec3>| -> Vec<DVec3> { v.into_iter().map(|x| x * k).collect() };
        let (f_ref, b_ref) = (scaled(f_ref), scaled(b_ref));
        let mut out = DipoleOutput::default();
        self.compute(pos, mom, &mut out);
        SelfCheck {
            force: relative_at(&sample, &out.force, &f_ref),
            field: relative_at(&sample, &out.field, &b_ref),
        }
    }

    /// The fastest plan (prefactor 1) for `request` and its absolute error estimate: the
    /// candidates ranked by a cost model of the padded mesh, then (above 2 000 particles) the
    /// cheapest of each of the 4 best cut-offs timed on the configuration.
    fn fastest(
        lo: DVec3,
        hi: DVec3,
        pos: &[DVec3],
        mom: &[DVec3],
        request: &Request,
    ) -> Option<(OpenP3m, f64)> {
        let n = pos.len();
        let lengths = (hi - lo).max(DVec3::splat(1e-300));
        let density = n as f64 / (lengths.x * lengths.y * lengths.z);
        let mut cands = candidates_up_to(request.target, request.m2, n, lengths, request.rc_max);
        for c in cands.iter_mut() {
            let p = c.params;
            let cells: f64 = (0..3)
                .map(|d| {
                    let m = p.mesh[d] + p.order + 3;
                    let images = p.mesh[d] + (p.r_cut * p.mesh[d] as f64 / lengths[d]) as usize;
                    fft_size((2 * m + 2 * request.taper).max(images)) as f64
                })
                .product();
            let pairs = density * 4.0 / 3.0 * std::f64::consts::PI * p.r_cut.powi(3);
            c.cost = model_cost(n, pairs, p.order, cells, OPEN_FFT_WEIGHT);
        }
        cands.sort_by(|a, b| a.cost.total_cmp(&b.cost));
        let mut picked: Vec<Tuned> = Vec::new();
        for c in &cands {
            if picked.len() < 4 && !picked.iter().any(|t| t.params.r_cut == c.params.r_cut) {
                picked.push(*c);
            }
        }
        if n < 2000 {
            let c = picked.first()?;
            let mut solver = OpenP3m::new(1.0, lo, hi, c.params, request.taper);
            solver.inner.kernel = request.kernel;
            return Some((solver, c.estimated_error));
        }
        let mut best: Option<(f64, OpenP3m, f64)> = None;
        let mut out = DipoleOutput::default();
        for c in picked {
            let mut solver = OpenP3m::new(1.0, lo, hi, c.params, request.taper);
            solver.inner.kernel = request.kernel;
            let start = std::time::Instant::now();
            solver.compute(pos, mom, &mut out);
            let t = start.elapsed().as_secs_f64();
            if best.as_ref().is_none_or(|b| t < b.0) {
                // Kept without its meshes, so that at most one candidate's are alive.
                solver.inner.release_workspace();
                best = Some((t, solver, c.estimated_error));
            }
        }
        best.map(|(_, s, e)| (s, e))
    }
}

/// Weight of the FFT term of [`model_cost`] for the doubled open mesh (more than the periodic
/// one: the padded mesh is transformed, assigned and packed at a higher cost per useful point).
const OPEN_FFT_WEIGHT: f64 = 108.0;

/// What the open tuner asks of a plan.
#[derive(Clone, Copy)]
struct Request {
    /// Absolute rms force error target (prefactor 1).
    target: f64,
    /// Σ m².
    m2: f64,
    /// Largest cut-off.
    rc_max: f64,
    /// Taper width, mesh nodes.
    taper: usize,
    /// Real-space pair kernel.
    kernel: RealKernel,
}

/// Indices checked against the exact sum: all up to 20 000 particles, else 400 spread evenly.
fn check_sample(n: usize) -> Vec<usize> {
    if n <= 20_000 {
        (0..n).collect()
    } else {
        (0..400)
            .map(|k| (k * n) / 400 + (k * 7919) % (n / 400).max(1))
            .map(|i| i.min(n - 1))
            .collect()
    }
}

/// Relative rms error of `got` (every particle) against `reference` (at the particles `sample`).
fn relative_at(sample: &[usize], got: &[DVec3], reference: &[DVec3]) -> f64 {
    let num: f64 = sample
        .iter()
        .zip(reference)
        .map(|(&i, r)| (got[i] - *r).length_squared())
        .sum();
    let den: f64 = reference.iter().map(|r| r.length_squared()).sum();
    (num / den).sqrt()
}

/// Exact forces and fields (prefactor 1) at the particles `sample`, by the direct sum.
fn exact_at(pos: &[DVec3], mom: &[DVec3], sample: &[usize]) -> (Vec<DVec3>, Vec<DVec3>) {
    if sample.len() == pos.len() {
        let mut out = DipoleOutput::default();
        DirectSum::new(1.0).compute(pos, mom, &mut out);
        return (out.force, out.field);
    }
    sample
        .par_iter()
        .map(|&i| {
            let (mut f, mut b) = (DVec3::ZERO, DVec3::ZERO);
            for j in 0..pos.len() {
                if j != i {
                    let r = pos[i] - pos[j];
                    f += dipole_force(1.0, r, mom[i], mom[j]);
                    b += dipole_field(1.0, r, mom[j]);
                }
            }
            (f, b)
        })
        .unzip()
}

#[cfg(test)]
mod tests {
    use super::super::{kspace_error, real_space_error};
    use super::*;
    use crate::dipole::rel_rms;
    use rand::{Rng, SeedableRng};

    /// A wide thin slab, as a chip's layer of beads: the mesh that covers it with few cells
    /// per splitting length (α·h ≈ 2.5 across, 1.5 through) misses the field's spectrum
    /// beyond its Brillouin zone. The a priori estimate, real and k-space together, is not
    /// optimistic (at least half the error measured against the direct sum) and at most 2×
    /// pessimistic, for that mesh and for a fine one. Counted over the zone alone it was 3.2×
    /// too small here (and 150× on the chained 20 000-bead chip, where the tuner then
    /// tightened its target far past the need: docs/PERFORMANCE.md).
    #[test]
    fn the_estimate_of_a_coarse_mesh_on_a_thin_slab_is_not_optimistic() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (n, lengths) = (3000, DVec3::new(300.0, 200.0, 4.0));
        let pos: Vec<DVec3> = (0..n)
            .map(|_| DVec3::new(rng.gen(), rng.gen(), rng.gen()) * lengths)
            .collect();
        let mom: Vec<DVec3> = (0..n)
            .map(|_| DVec3::new(rng.gen::<f64>() - 0.5, rng.gen::<f64>() - 0.5, 2.0))
            .collect();
        let m2: f64 = mom.iter().map(|m| m.length_squared()).sum();
        let mut exact = DipoleOutput::default();
        DirectSum::new(1.0).compute(&pos, &mom, &mut exact);
        let (lo, hi) = bounds(&pos);
        let box_lengths = hi - lo;
        let volume = box_lengths.x * box_lengths.y * box_lengths.z;
        let f_rms = (exact.force.iter().map(|f| f.length_squared()).sum::<f64>() / n as f64).sqrt();
        let (r_cut, alpha) = (12.0, 0.4);
        for (mesh, order) in [([48, 32, 2], 3), ([150, 100, 8], 5)] {
            let params = P3mParams {
                mesh,
                order,
                alpha,
                r_cut,
            };
            let mut solver = OpenP3m::new(1.0, lo, hi, params, OpenP3m::taper_for(1e-5));
            let mut out = DipoleOutput::default();
            solver.compute(&pos, &mom, &mut out);
            let measured = rel_rms(&out.force, &exact.force);
            let real = real_space_error(m2, n, volume, alpha, r_cut);
            let kspace = kspace_error(m2, n, box_lengths, mesh, order, alpha);
            let estimate = real.hypot(kspace) / f_rms;
            println!("mesh {mesh:?}: measured {measured:.3e}, estimate {estimate:.3e}");
            assert!(
                estimate > 0.5 * measured && estimate < 2.0 * measured,
                "mesh {mesh:?}: estimate {estimate:e} against the measured {measured:e}"
            );
        }
    }
}
