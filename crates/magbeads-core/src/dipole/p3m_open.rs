//! Open-boundary (free-space) dipolar P3M: the mesh covers the particles' bounding box plus
//! padding, is doubled in every direction and filled with zeros, and the long-range kernel
//! erf(αr)/r is sampled on it with minimum-image distances, so that the FFT convolution is the
//! exact aperiodic discrete convolution (Hockney & Eastwood ch. 6). The same splitting, assignment,
//! ik-differentiation and real-space sum as the periodic [`P3m`]; the doubled box is large enough
//! that no periodic image comes within the real-space cut-off.

use super::fft3::fft_size;
use super::p3m::{P3m, P3mParams, P3mTimes};
use super::DipoleOutput;
use glam::DVec3;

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
    /// The particles' bounding box the plan was built for (see [`OpenP3m::new`]).
    pub(crate) built_for: (DVec3, DVec3),
    pub(crate) inner: P3m,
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
            built_for: (lo, hi),
            inner,
        }
    }

    /// Sets the skin of the real-space cluster pair list, m ([`P3m::list_skin`]): for
    /// particles that move a little between evaluations.
    pub fn set_list_skin(&mut self, skin: f64) {
        self.inner.list_skin = skin;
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
            let (kernel, skin) = (self.inner.kernel, self.inner.list_skin);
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
            self.inner.kernel = kernel;
            self.inner.list_skin = skin;
        }
        let shifted: Vec<DVec3> = pos.iter().map(|p| *p - self.origin).collect();
        self.inner.compute(&shifted, mom, out);
    }
}

/// Bounding box of the positions.
pub(crate) fn bounds(pos: &[DVec3]) -> (DVec3, DVec3) {
    pos.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(a, b), p| (a.min(*p), b.max(*p)),
    )
}

#[cfg(test)]
mod tests {
    use super::super::testdata::*;
    use super::super::DirectSum;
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

    /// Judged on the force alone, the plan still meets the target against the direct sum, and
    /// the field's error it reports is the one it has (measured, not judged).
    #[test]
    fn a_plan_judged_on_the_force_alone_meets_it_and_reports_its_field_error() {
        let (pos, mom) = config("random60.csv");
        let mut exact = DipoleOutput::default();
        DirectSum::new(1.0).compute(&pos, &mom, &mut exact);
        for acc in [1e-3, 1e-4] {
            let (mut s, _, check) = OpenP3m::tuned_checked_judging(1.0, &pos, &mom, acc, false);
            let mut out = DipoleOutput::default();
            s.compute(&pos, &mom, &mut out);
            let force = rel_rms(&out.force, &exact.force);
            let field = rel_rms(&out.field, &exact.field);
            assert!(force <= acc, "{acc}: force {force:e}");
            assert!(
                (force - check.force).abs() <= 1e-9 * acc,
                "{force:e} vs {:e}",
                check.force
            );
            assert!(
                (field - check.field).abs() <= 1e-9 * acc,
                "{field:e} vs {:e}",
                check.field
            );
        }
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
            force < 1e-4 && field < 1e-4,
            "force {force:e}, field {field:e} at the target 1e-4"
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
                let field = rel_rms(&out.field, &exact.field);
                // Torque and energy are m_i × B_i and −½Σ m_i·B_i: their errors are bounded by
                // the field's on the scale |m_i||B_i| (the plain relative errors are not: the
                // cross product and the sum cancel where the moments follow the field).
                let scale: Vec<f64> = m
                    .iter()
                    .zip(&exact.field)
                    .map(|(a, b)| a.length() * b.length())
                    .collect();
                let torque_error: f64 = out
                    .torque
                    .iter()
                    .zip(&exact.torque)
                    .map(|(a, b)| (*a - *b).length_squared())
                    .sum();
                let tor = (torque_error / scale.iter().map(|x| x * x).sum::<f64>()).sqrt();
                let energy = (out.energy - exact.energy).abs() / (0.5 * scale.iter().sum::<f64>());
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
        // On the scale |m_i||B_i| torque and energy are held by the target the field meets.
        for (name, acc, tor, energy) in others {
            assert!(tor < acc, "{name}: torque error {tor:e} at target {acc:e}");
            assert!(
                energy < acc,
                "{name}: energy error {energy:e} at target {acc:e}"
            );
        }
    }
}
