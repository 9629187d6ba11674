//! Open-boundary (free-space) dipolar P3M: the mesh covers the particles' bounding box plus
//! padding, is doubled in every direction and filled with zeros, and the long-range kernel
//! erf(αr)/r is sampled on it with minimum-image distances, so that the FFT convolution is the
//! exact aperiodic discrete convolution (Hockney & Eastwood ch. 6). The same splitting, assignment,
//! ik-differentiation and real-space sum as the periodic [`P3m`]; the doubled box is large enough
//! that no periodic image comes within the real-space cut-off.

use super::direct::DirectSum;
use super::p3m::{P3m, P3mParams, P3mTimes};
use super::tune::{candidates_up_to, fft_size, model_cost};
use super::{dipole_field, dipole_force, DipoleOutput, RealKernel};
use glam::DVec3;
use rayon::prelude::*;

/// What the tuner's self-check measured against the exact direct sum on a sample of the
/// particles: relative rms errors of the force and of the field (NaN when no plan was checked).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SelfCheck {
    /// Relative rms force error.
    pub force: f64,
    /// Relative rms error of the field of the other dipoles.
    pub field: f64,
}

/// A planned open-boundary P3M solver for particles inside a given region.
#[derive(Clone, Debug)]
pub struct OpenP3m {
    /// Prefactor µ0/4π (SI) or 1 (reduced).
    pub prefactor: f64,
    /// Physical parameters: mesh over the bounding box, order, α, cut-off.
    pub params: P3mParams,
    /// Width of the kernel's taper window, mesh nodes.
    pub taper: usize,
    /// Mesh spacing per direction.
    spacing: DVec3,
    /// Lower corner of the meshed region (bounding box minus padding).
    origin: DVec3,
    /// Upper corner of the meshed region.
    top: DVec3,
    inner: P3m,
}

impl OpenP3m {
    /// Plans for particles in the box [lo, hi] with `params` (whose mesh spans hi − lo) and a
    /// kernel taper of `taper` mesh nodes ([`OpenP3m::taper_for`]).
    pub fn new(prefactor: f64, lo: DVec3, hi: DVec3, params: P3mParams, taper: usize) -> OpenP3m {
        let extent = (hi - lo).max(DVec3::splat(1e-300));
        let spacing = DVec3::new(
            extent.x / params.mesh[0] as f64,
            extent.y / params.mesh[1] as f64,
            extent.z / params.mesh[2] as f64,
        );
        // Padding: the assignment stencil plus one node, and 1 % for particles that move.
        let pad = spacing * (0.5 * params.order as f64 + 1.0) + 0.01 * extent;
        let (origin, top) = (lo - pad, hi + pad);
        let region = top - origin;
        // Box: twice the region plus a taper margin of `taper` nodes on each side (kernel
        // window), and at least region + cut-off so that no image enters the real-space sum.
        let mut mesh = [0usize; 3];
        for d in 0..3 {
            let m = (region[d] / spacing[d]).ceil() as usize;
            let min_images = ((region[d] + params.r_cut) / spacing[d]).ceil() as usize;
            mesh[d] = fft_size((2 * m + 2 * taper).max(min_images));
        }
        let lengths = DVec3::new(
            mesh[0] as f64 * spacing.x,
            mesh[1] as f64 * spacing.y,
            mesh[2] as f64 * spacing.z,
        );
        let inner = P3m::plan_open(prefactor, lengths, P3mParams { mesh, ..params }, region);
        OpenP3m {
            prefactor,
            params,
            taper,
            spacing,
            origin,
            top,
            inner,
        }
    }

    /// The doubled mesh actually transformed.
    pub fn fft_mesh(&self) -> [usize; 3] {
        self.inner.params.mesh
    }

    /// Seconds per stage of the last evaluation.
    pub fn times(&self) -> P3mTimes {
        self.inner.times
    }

    /// Parameters for reports.
    pub fn parameters(&self) -> Vec<(String, f64)> {
        let mut v = self.inner.parameters();
        v.extend([
            ("spacing_x".into(), self.spacing.x),
            ("spacing_y".into(), self.spacing.y),
            ("spacing_z".into(), self.spacing.z),
        ]);
        v
    }

    /// Field, force, torque and energy in free space. Particles outside the planned region (less
    /// the assignment stencil) trigger a new plan with the same spacing, order, α and cut-off.
    pub fn compute(&mut self, pos: &[DVec3], mom: &[DVec3], out: &mut DipoleOutput) {
        let (lo, hi) = bounds(pos);
        // The assignment stencils must stay inside the meshed region.
        let stencil = self.spacing * (0.5 * self.params.order as f64 + 1.0);
        if lo.cmplt(self.origin + stencil).any() || hi.cmpgt(self.top - stencil).any() {
            let extent = hi - lo;
            let mesh = [0, 1, 2].map(|d| ((extent[d] / self.spacing[d]).ceil() as usize).max(1));
            *self = OpenP3m::new(
                self.prefactor,
                lo,
                hi,
                P3mParams {
                    mesh,
                    ..self.params
                },
                self.taper,
            );
        }
        let shifted: Vec<DVec3> = pos.iter().map(|p| *p - self.origin).collect();
        self.inner.compute(&shifted, mom, out);
    }

    /// Taper width (mesh nodes) for a relative accuracy target: the window that ends the
    /// sampled kernel at the half box leaves an error floor that falls with its width; 12 nodes
    /// stay below 1e-4 and 24 below 1e-5 (measured against the direct sum, `docs/PERFORMANCE.md`).
    pub fn taper_for(accuracy: f64) -> usize {
        if accuracy >= 5e-5 {
            12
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
    /// measured error (both relative).
    pub fn tuned_checked(
        prefactor: f64,
        pos: &[DVec3],
        mom: &[DVec3],
        accuracy: f64,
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
        // Relative rms error of `got` against the reference values at the sample.
        let relative = |got: &[DVec3], reference: &[DVec3]| -> f64 {
            let num: f64 = sample
                .iter()
                .zip(reference)
                .map(|(&i, r)| (got[i] - *r).length_squared())
                .sum();
            let den: f64 = reference.iter().map(|r| r.length_squared()).sum();
            (num / den).sqrt()
        };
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
                force: relative(&out.force, &f_ref),
                field: relative(&out.field, &b_ref),
            };
            last = Some((solver.params, request, estimate / f_rms, check));
            // Both the force and the field (on which mutual induction iterates) must meet it.
            let worst = check.force.max(check.field);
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
        let mut picked: Vec<super::tune::Tuned> = Vec::new();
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
            if best.as_ref().map_or(true, |b| t < b.0) {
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

/// Bounding box of the positions.
fn bounds(pos: &[DVec3]) -> (DVec3, DVec3) {
    pos.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(a, b), p| (a.min(*p), b.max(*p)),
    )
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
    use super::super::testdata::*;
    use super::*;

    /// The mesh assignment sums per-thread partial meshes, so the thread count changes the
    /// order of additions: results agree to rounding, the tolerance README states.
    #[test]
    fn one_and_three_threads_agree_to_rounding() {
        let (pos, mom) = config("slab80.csv");
        let (s, _, _) = OpenP3m::tuned_checked(1.0, &pos, &mom, 1e-4);
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut out = DipoleOutput::default();
                s.clone().compute(&pos, &mom, &mut out);
                out
            })
        };
        let (one, three) = (on(1), on(3));
        let force = rel_rms(&three.force, &one.force);
        let field = rel_rms(&three.field, &one.field);
        let energy = ((three.energy - one.energy) / one.energy).abs();
        println!("1 vs 3 threads: force {force:.2e}, field {field:.2e}, energy {energy:.2e}");
        assert!(
            force < 1e-13 && field < 1e-13 && energy < 1e-13,
            "force {force:e}, field {field:e}, energy {energy:e}"
        );
    }

    #[test]
    fn a_plan_follows_particles_that_leave_its_region() {
        // Tuned on one configuration, then evaluated after every particle moved and the set
        // spread to twice its extent along x: the solver re-plans (same spacing, order, α,
        // cut-off) and stays within its target against the direct sum of the new configuration.
        let (pos, mom) = config("slab80.csv");
        let (mut s, _, _) = OpenP3m::tuned_checked(1.0, &pos, &mom, 1e-4);
        let before = s.fft_mesh();
        let moved: Vec<DVec3> = pos
            .iter()
            .enumerate()
            .map(|(i, p)| DVec3::new(2.0 * p.x + 0.1 * (i % 3) as f64, p.y + 0.37, p.z))
            .collect();
        let mut out = DipoleOutput::default();
        s.compute(&moved, &mom, &mut out);
        assert_ne!(s.fft_mesh(), before, "a new plan for the wider set");
        let mut exact = DipoleOutput::default();
        DirectSum::new(1.0).compute(&moved, &mom, &mut exact);
        let force = rel_rms(&out.force, &exact.force);
        let field = rel_rms(&out.field, &exact.field);
        println!("after the re-plan: force error {force:.3e}, field error {field:.3e}");
        assert!(
            force < 3e-4 && field < 3e-4,
            "force {force:e}, field {field:e}"
        );
    }

    #[test]
    fn open_p3m_matches_the_direct_sum_at_three_targets() {
        let (pos, mom) = config("slab80.csv");
        // A chain-like inhomogeneous set too: columns of touching dipoles.
        let mut cpos = Vec::new();
        let mut cmom = Vec::new();
        for c in 0..12 {
            for k in 0..8 {
                cpos.push(DVec3::new(
                    3.0 * (c % 4) as f64 + 0.1 * k as f64 % 0.3,
                    4.0 * (c / 4) as f64,
                    k as f64,
                ));
                cmom.push(DVec3::new(0.02 * c as f64, 0.0, 1.0));
            }
        }
        let mut others = Vec::new();
        for (name, p, m) in [("random", &pos, &mom), ("chains", &cpos, &cmom)] {
            let mut exact = DipoleOutput::default();
            DirectSum::new(1.0).compute(p, m, &mut exact);
            for acc in [1e-3, 1e-4, 1e-5] {
                let (mut s, estimate, check) = OpenP3m::tuned_checked(1.0, p, m, acc);
                let self_measured = check.force;
                assert!(
                    check.field <= acc,
                    "{name}: self-checked field {:e}",
                    check.field
                );
                let mut out = DipoleOutput::default();
                s.compute(p, m, &mut out);
                let measured = rel_rms(&out.force, &exact.force);
                let tor = rel_rms(&out.torque, &exact.torque);
                let field = rel_rms(&out.field, &exact.field);
                let energy = (out.energy - exact.energy).abs() / exact.energy.abs();
                println!("{name} {acc:e}: measured {measured:.3e} (self {self_measured:.3e}) estimate {estimate:.3e} torque {tor:.3e} field {field:.3e} energy {energy:.3e} params {:?}", s.parameters());
                // The field (mutual induction iterates on it) within the target too.
                assert!(
                    field < acc,
                    "{name}: field error {field:e} at target {acc:e}"
                );
                others.push((name, acc, tor, energy));
                assert!(
                    measured < acc,
                    "{name}: target {acc:e} measured {measured:e}"
                );
                // A clone is the same open solver.
                let mut again = DipoleOutput::default();
                s.clone().compute(p, m, &mut again);
                assert!(
                    rel_rms(&again.force, &out.force) < 1e-13,
                    "{name}: clone differs"
                );
            }
        }
        // The tuner aims at the force error only; torque and energy follow it within small
        // factors (measured: torque up to 1.75× the target on the chains at 1e-4, energy up to
        // 2.5× on the random set at 1e-3). These bounds hold that until the tuner judges them.
        for (name, acc, tor, energy) in others {
            assert!(
                tor < 2.0 * acc,
                "{name}: torque error {tor:e} at target {acc:e}"
            );
            assert!(
                energy < 3.0 * acc,
                "{name}: energy error {energy:e} at target {acc:e}"
            );
        }
    }
}
