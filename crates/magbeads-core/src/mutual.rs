//! Stage 2b — mutual induction: m_i = V·M(B_ext(r_i) + B_i(m)), where B_i is the field of all
//! other beads at bead i (physics.md §3). Solved by a relaxed fixed-point (Picard) iteration,
//! warm-started from the previous moments, with divergence detection: touching high-χ point
//! dipoles can have a spectral radius ρ(αT) > 1 (the "polarisation catastrophe").
//!
//! Near/far splitting: the strong coupling is between close beads (a chain), the far field
//! changes little from one iteration to the next. Each outer iteration evaluates the full field
//! once through the dipolar solver, keeps its far part (full minus the exact sum over the given
//! near pairs) fixed and iterates the near part alone, a cheap sparse sum, to convergence. The
//! fixed point is the same; the full evaluations (the expensive part) drop from the ~6 of plain
//! Picard to 2–3 per solve.

use crate::dipole::{pair_field, DipoleSolver};
use crate::moment::Materials;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Settings of the self-consistent moment solve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InductionSettings {
    /// Solve mutual induction at all (otherwise m = V·M(B_ext)).
    pub enabled: bool,
    /// Stop when max_i |Δm_i| ≤ tolerance · max_i |m_i| (dimensionless).
    pub tolerance: f64,
    /// Give up (with an error) after this many iterations.
    pub max_iterations: usize,
    /// Relaxation ω of m ← (1 − ω) m + ω M(B); 1 is plain Picard.
    pub relaxation: f64,
}

impl Default for InductionSettings {
    fn default() -> Self {
        InductionSettings {
            enabled: true,
            tolerance: 1e-6,
            max_iterations: 200,
            relaxation: 1.0,
        }
    }
}

/// Outcome of a converged solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InductionReport {
    /// Iterations used (full field evaluations).
    pub iterations: usize,
    /// Iterations of the near part alone between full evaluations.
    pub near_iterations: usize,
    /// Final relative change max |Δm| / max |m|.
    pub residual: f64,
    /// Whether the `forces` output of [`solve`] holds the dipolar forces at the returned moments.
    pub forces: bool,
}

/// The iteration did not converge.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("mutual induction did not converge: relative change {residual:.3e} after {iterations} iterations ({reason}); {}", self.advice())]
pub struct InductionError {
    /// Iterations done.
    pub iterations: usize,
    /// Last relative change.
    pub residual: f64,
    /// Why it stopped.
    pub reason: &'static str,
}

/// Below this relative change the iteration is at the round-off floor of f64.
const ROUND_OFF_FLOOR: f64 = 1e-12;

impl InductionError {
    /// What the user can change: a tolerance below round-off, or a diverging iteration.
    pub fn advice(&self) -> &'static str {
        if self.residual.is_finite() && self.residual < ROUND_OFF_FLOOR {
            "the change reached the round-off floor of double precision: induction.tolerance is tighter than can be reached, raise it (1e-6 to 1e-10 is typical)"
        } else {
            "touching high-susceptibility point dipoles can diverge — try beads.demagnetization = true, a smaller susceptibility, or induction.relaxation < 1"
        }
    }
}

/// Watches a sequence of relative changes for divergence.
struct Divergence {
    growing: usize,
    last: f64,
}

impl Divergence {
    fn new() -> Divergence {
        Divergence {
            growing: 0,
            last: f64::INFINITY,
        }
    }

    /// Records the change of iteration `it`; an error if it is not finite or stopped shrinking.
    fn check(&mut self, it: usize, residual: f64) -> Result<(), InductionError> {
        if !residual.is_finite() {
            return Err(InductionError {
                iterations: it,
                residual,
                reason: "non-finite moments",
            });
        }
        self.growing = if residual > 0.99 * self.last {
            self.growing + 1
        } else {
            0
        };
        if self.growing >= 5 {
            return Err(InductionError {
                iterations: it,
                residual,
                reason: "the change stopped shrinking for 5 iterations in a row",
            });
        }
        self.last = residual;
        Ok(())
    }
}

/// One relaxed Picard update m ← m + ω(M(B_ext + B) − m) with `field(i)` the beads' field at
/// bead i; returns the relative change max |Δm| / max |m|.
fn update(
    law: Materials<'_>,
    omega: f64,
    b_ext: &[DVec3],
    field: impl Fn(usize) -> DVec3,
    moments: &mut [DVec3],
) -> f64 {
    let (mut dmax, mut mmax) = (0.0f64, 0.0f64);
    for i in 0..moments.len() {
        let target = law.moment(i, b_ext[i] + field(i));
        let new = moments[i] + omega * (target - moments[i]);
        dmax = dmax.max((new - moments[i]).length());
        mmax = mmax.max(new.length());
        moments[i] = new;
    }
    if mmax > 0.0 {
        dmax / mmax
    } else {
        0.0
    }
}

/// Scratch arrays of the near/far split, allocated once.
#[derive(Clone, Debug, Default)]
pub struct InductionWorkspace {
    far: Vec<DVec3>,
    near: Vec<DVec3>,
    next: Vec<DVec3>,
}

/// The relaxed Picard update m + ω(M(B_ext + B) − m) into `next`, without applying it; returns
/// the relative change max |Δm| / max |m_next|.
fn propose(
    law: Materials<'_>,
    omega: f64,
    b_ext: &[DVec3],
    field: &[DVec3],
    moments: &[DVec3],
    next: &mut Vec<DVec3>,
) -> f64 {
    next.clear();
    next.extend_from_slice(moments);
    update(law, omega, b_ext, |i| field[i], next)
}

/// Solves the moments in place. `b_ext` is the applied field at each bead (T); `moments` holds
/// the starting guess (A·m²) and receives the solution: the moments of the last full
/// evaluation, whose update was below the tolerance; `field` receives exactly their field (T).
/// `near_pairs` (each pair once, may be empty) are the pairs iterated between full evaluations,
/// `ws` their scratch. With `forces`, the full evaluations from the second on compute forces,
/// torques and energy too, into `forces`; the report says whether it holds the solution's.
#[allow(clippy::too_many_arguments)]
pub fn solve(
    solver: &mut DipoleSolver,
    law: Materials<'_>,
    settings: &InductionSettings,
    pos: &[DVec3],
    b_ext: &[DVec3],
    near_pairs: &[(u32, u32)],
    moments: &mut Vec<DVec3>,
    field: &mut Vec<DVec3>,
    ws: &mut InductionWorkspace,
    mut forces: Option<&mut crate::dipole::DipoleOutput>,
) -> Result<InductionReport, InductionError> {
    let n = pos.len();
    moments.resize(n, DVec3::ZERO);
    if !settings.enabled || n < 2 {
        for (i, (m, b)) in moments.iter_mut().zip(b_ext).enumerate() {
            *m = law.moment(i, *b);
        }
        return Ok(InductionReport::default());
    }
    let (omega, tol, k) = (settings.relaxation, settings.tolerance, solver.prefactor());
    let mut outer = Divergence::new();
    let mut inner_total = 0;
    ws.far.resize(n, DVec3::ZERO);
    ws.near.resize(n, DVec3::ZERO);
    for it in 1..=settings.max_iterations {
        let with_forces = match forces.as_deref_mut() {
            Some(out) if it >= 2 => {
                solver.compute(pos, moments, out);
                field.clear();
                field.extend_from_slice(&out.field);
                true
            }
            _ => {
                solver.field(pos, moments, field);
                false
            }
        };
        if !near_pairs.is_empty() {
            // The far part at these moments, held fixed while the near part is iterated.
            pair_field(k, pos, moments, near_pairs, &mut ws.near);
            for ((f, b), nb) in ws.far.iter_mut().zip(field.iter()).zip(&ws.near) {
                *f = *b - *nb;
            }
        }
        let residual = propose(law, omega, b_ext, field, moments, &mut ws.next);
        outer.check(it, residual)?;
        if residual <= tol {
            return Ok(InductionReport {
                iterations: it,
                near_iterations: inner_total,
                residual,
                forces: with_forces,
            });
        }
        std::mem::swap(moments, &mut ws.next);
        if near_pairs.is_empty() {
            continue;
        }
        let mut inner = Divergence::new();
        for _ in 0..settings.max_iterations {
            inner_total += 1;
            pair_field(k, pos, moments, near_pairs, &mut ws.near);
            let (far, near) = (&ws.far, &ws.near);
            let change = update(law, omega, b_ext, |i| far[i] + near[i], moments);
            inner.check(inner_total, change)?;
            if change <= 0.1 * tol {
                break;
            }
        }
    }
    Err(InductionError {
        iterations: settings.max_iterations,
        residual: outer.last,
        reason: "iteration limit reached",
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constants::MU0_OVER_4PI;
    use crate::dipole::{DipoleOutput, DirectSum};
    use crate::moment::{MomentLaw, Saturation};

    fn run(
        chi: f64,
        demag: bool,
        pos: &[DVec3],
        b0: DVec3,
    ) -> Result<(Vec<DVec3>, InductionReport), InductionError> {
        let law = MomentLaw::sphere(1e-6, chi, f64::MAX, Saturation::Clip, demag);
        let mut solver = DipoleSolver::Direct(DirectSum::new(MU0_OVER_4PI));
        let b_ext = vec![b0; pos.len()];
        let (mut m, mut f) = (Vec::new(), Vec::new());
        let settings = InductionSettings {
            tolerance: 1e-10,
            ..InductionSettings::default()
        };
        let kind = vec![0u32; pos.len()];
        let materials = Materials {
            laws: &[law],
            species_of: &kind,
        };
        let r = solve(
            &mut solver,
            materials,
            &settings,
            pos,
            &b_ext,
            &[],
            &mut m,
            &mut f,
            &mut InductionWorkspace::default(),
            None,
        )?;
        Ok((m, r))
    }

    #[test]
    fn touching_pair_along_the_field_matches_the_closed_form() {
        // m_pair = m_single / (1 − χ_e/12) for two touching point-dipole spheres along B0.
        let pos = [DVec3::ZERO, DVec3::new(0.0, 0.0, 2e-6)];
        let b0 = DVec3::new(0.0, 0.0, 1.0);
        let (m, rep) = run(0.4, true, &pos, b0).unwrap();
        let chi_e = 3.0 * 0.4 / 3.4;
        let single = crate::constants::sphere_volume(1e-6) * chi_e / crate::constants::MU0;
        let expected = single / (1.0 - chi_e / 12.0);
        assert!(
            (m[0].z - expected).abs() < 1e-9 * expected,
            "{} vs {expected}",
            m[0].z
        );
        assert!(rep.iterations >= 3 && rep.iterations < 20, "{rep:?}");
        // Side by side, perpendicular to B0: m = m_single/(1 + χ_e/24).
        let pos = [DVec3::ZERO, DVec3::new(2e-6, 0.0, 0.0)];
        let (m, _) = run(0.4, true, &pos, b0).unwrap();
        let expected = single / (1.0 + chi_e / 24.0);
        assert!((m[0].z - expected).abs() < 1e-9 * expected);
    }

    #[test]
    fn chains_of_10_and_50_match_the_independent_enhancements() {
        // physics.md §3.3 (computed there independently): moment enhancement over a single
        // bead, demagnetisation-corrected, B0 = 1 T along a touching chain of r = 1 µm beads,
        // to the 0.1 % they are quoted at: chain of 10 (mean, middle bead), chain of 50 (mean).
        let b0 = DVec3::new(0.0, 0.0, 1.0);
        let chain = |n: usize| -> Vec<DVec3> {
            (0..n)
                .map(|k| DVec3::new(0.0, 0.0, 2e-6 * k as f64))
                .collect()
        };
        let cases = [
            (0.2, 3.4, 3.8, 3.8),
            (0.4, 6.6, 7.5, 7.4),
            (0.8, 12.4, 14.2, 14.1),
        ];
        for (chi, mean10, middle10, mean50) in cases {
            let chi_e = 3.0 * chi / (3.0 + chi);
            let single = crate::constants::sphere_volume(1e-6) * chi_e / crate::constants::MU0;
            let percent = |m: f64| 100.0 * (m / single - 1.0);
            let (m, _) = run(chi, true, &chain(10), b0).unwrap();
            let mean = m.iter().map(|v| v.z).sum::<f64>() / 10.0;
            assert!(
                (percent(mean) - mean10).abs() <= 0.05,
                "χ {chi}: chain of 10 mean {:.3} %",
                percent(mean)
            );
            assert!(
                (percent(m[4].z) - middle10).abs() <= 0.05,
                "χ {chi}: middle {:.3} %",
                percent(m[4].z)
            );
            assert!((m[4].z - m[5].z).abs() < 1e-12 * m[4].z, "symmetric chain");
            let (m, _) = run(chi, true, &chain(50), b0).unwrap();
            let mean = m.iter().map(|v| v.z).sum::<f64>() / 50.0;
            assert!(
                (percent(mean) - mean50).abs() <= 0.05,
                "χ {chi}: chain of 50 mean {:.3} %",
                percent(mean)
            );
        }
    }

    #[test]
    fn moments_are_parallel_to_the_local_field_so_torques_vanish() {
        let pos: Vec<DVec3> = (0..6)
            .map(|k| {
                DVec3::new(
                    0.3e-6 * k as f64,
                    0.7e-6 * (k % 2) as f64,
                    2.1e-6 * k as f64,
                )
            })
            .collect();
        let (m, _) = run(0.8, false, &pos, DVec3::new(0.1, 0.0, 1.0)).unwrap();
        let mut solver = DipoleSolver::Direct(DirectSum::new(MU0_OVER_4PI));
        let mut out = DipoleOutput::default();
        solver.compute(&pos, &m, &mut out);
        for (mi, bi) in m.iter().zip(&out.field) {
            let b_loc = DVec3::new(0.1, 0.0, 1.0) + *bi;
            assert!(mi.cross(b_loc).length() < 1e-9 * mi.length() * b_loc.length());
        }
    }

    #[test]
    fn the_near_far_split_reaches_the_same_moments_with_fewer_full_evaluations() {
        // Five touching chains of 8 beads, 5 µm apart, tilted field.
        let mut pos = Vec::new();
        for c in 0..5 {
            for k in 0..8 {
                pos.push(DVec3::new(
                    5e-6 * c as f64,
                    0.3e-6 * c as f64,
                    2.0e-6 * k as f64,
                ));
            }
        }
        let law = MomentLaw::sphere(1e-6, 0.8, f64::MAX, Saturation::Clip, true);
        let b_ext = vec![DVec3::new(0.05, 0.0, 0.3); pos.len()];
        let mut pairs = Vec::new();
        for i in 0..pos.len() {
            for j in 0..i {
                if (pos[i] - pos[j]).length() < 4e-6 {
                    pairs.push((j as u32, i as u32));
                }
            }
        }
        let solve_with = |near: &[(u32, u32)], tolerance: f64, out: &mut DipoleOutput| {
            let mut solver = DipoleSolver::Direct(DirectSum::new(MU0_OVER_4PI));
            let (mut m, mut f) = (Vec::new(), Vec::new());
            let settings = InductionSettings {
                tolerance,
                ..InductionSettings::default()
            };
            let kind = vec![0u32; pos.len()];
            let materials = Materials {
                laws: std::slice::from_ref(&law),
                species_of: &kind,
            };
            let r = solve(
                &mut solver,
                materials,
                &settings,
                &pos,
                &b_ext,
                near,
                &mut m,
                &mut f,
                &mut InductionWorkspace::default(),
                Some(out),
            )
            .unwrap();
            (m, f, r)
        };
        let mut out = DipoleOutput::default();
        // Each solve returns the moments of its last full evaluation, whose update was below the
        // tolerance (1e-6 of the largest moment): both must lie that close to a tight solution.
        let (exact, _, _) = solve_with(&[], 1e-13, &mut out);
        let (plain, _, rp) = solve_with(&[], 1e-6, &mut out);
        let (split, field, rs) = solve_with(&pairs, 1e-6, &mut out);
        let scale = exact.iter().map(|m| m.length()).fold(0.0, f64::max);
        for m in [&plain, &split] {
            let diff = exact
                .iter()
                .zip(m)
                .map(|(a, b)| (*a - *b).length())
                .fold(0.0, f64::max);
            assert!(diff < 1e-6 * scale, "{diff:e} of {scale:e}");
        }
        println!("plain Picard {rp:?}; split {rs:?}");
        assert!(rs.iterations < rp.iterations, "{rs:?} vs {rp:?}");
        assert!(rs.near_iterations > 0 && rp.near_iterations == 0);
        // The forces computed in the last full evaluation are those of the returned moments,
        // and the returned field is exactly their field.
        assert!(rs.forces);
        let mut fresh = DipoleOutput::default();
        DipoleSolver::Direct(DirectSum::new(MU0_OVER_4PI)).compute(&pos, &split, &mut fresh);
        assert_eq!(fresh.force, out.force);
        assert_eq!(fresh.field, field);
    }

    #[test]
    fn a_polarisation_catastrophe_is_reported() {
        // Raw χ = 100 on a touching chain of 10: ρ(αT) ≈ 18, the point-dipole iteration diverges.
        let pos: Vec<DVec3> = (0..10)
            .map(|k| DVec3::new(0.0, 0.0, 2e-6 * k as f64))
            .collect();
        let e = run(100.0, false, &pos, DVec3::new(0.0, 0.0, 1e-3)).unwrap_err();
        assert!(e.iterations < 50, "{e}");
        assert!(e.to_string().contains("demagnetization"));
    }
}
