//! Stage 2b — mutual induction: m_i = V·M(B_ext(r_i) + B_i(m)), where B_i is the field of all
//! other beads at bead i (physics.md §3). Solved by a relaxed fixed-point (Picard) iteration,
//! warm-started from the previous moments, with divergence detection: touching high-χ point
//! dipoles can have a spectral radius ρ(αT) > 1 (the "polarisation catastrophe").

use crate::dipole::DipoleSolver;
use crate::moment::MomentLaw;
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
            tolerance: 1e-8,
            max_iterations: 200,
            relaxation: 1.0,
        }
    }
}

/// Outcome of a converged solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InductionReport {
    /// Iterations used (field evaluations).
    pub iterations: usize,
    /// Final relative change max |Δm| / max |m|.
    pub residual: f64,
}

/// The iteration did not converge.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("mutual induction did not converge: relative change {residual:.3e} after {iterations} iterations ({reason}); touching high-susceptibility point dipoles can diverge — try beads.demagnetization = true, a smaller susceptibility, or induction.relaxation < 1")]
pub struct InductionError {
    /// Iterations done.
    pub iterations: usize,
    /// Last relative change.
    pub residual: f64,
    /// Why it stopped.
    pub reason: &'static str,
}

/// Solves the moments in place. `b_ext` is the applied field at each bead (T); `moments` holds
/// the starting guess (A·m²) and receives the solution; `field` is scratch for the beads' field.
pub fn solve(
    solver: &mut DipoleSolver,
    law: &MomentLaw,
    settings: &InductionSettings,
    pos: &[DVec3],
    b_ext: &[DVec3],
    moments: &mut Vec<DVec3>,
    field: &mut Vec<DVec3>,
) -> Result<InductionReport, InductionError> {
    let n = pos.len();
    moments.resize(n, DVec3::ZERO);
    if !settings.enabled || n < 2 {
        for (m, b) in moments.iter_mut().zip(b_ext) {
            *m = law.moment(*b);
        }
        return Ok(InductionReport::default());
    }
    let omega = settings.relaxation;
    let mut growing = 0;
    let mut last = f64::INFINITY;
    for it in 1..=settings.max_iterations {
        solver.field(pos, moments, field);
        let (mut dmax, mut mmax) = (0.0f64, 0.0f64);
        for i in 0..n {
            let target = law.moment(b_ext[i] + field[i]);
            let new = moments[i] + omega * (target - moments[i]);
            dmax = dmax.max((new - moments[i]).length());
            mmax = mmax.max(new.length());
            moments[i] = new;
        }
        let residual = if mmax > 0.0 { dmax / mmax } else { 0.0 };
        if !residual.is_finite() {
            return Err(InductionError {
                iterations: it,
                residual,
                reason: "non-finite moments",
            });
        }
        if residual <= settings.tolerance {
            return Ok(InductionReport {
                iterations: it,
                residual,
            });
        }
        growing = if residual > 0.99 * last {
            growing + 1
        } else {
            0
        };
        if growing >= 5 {
            return Err(InductionError {
                iterations: it,
                residual,
                reason: "the change stopped shrinking for 5 iterations in a row",
            });
        }
        last = residual;
    }
    Err(InductionError {
        iterations: settings.max_iterations,
        residual: last,
        reason: "iteration limit reached",
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constants::MU0_OVER_4PI;
    use crate::dipole::DirectSum;
    use crate::moment::Saturation;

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
        let r = solve(
            &mut solver,
            &law,
            &InductionSettings::default(),
            pos,
            &b_ext,
            &mut m,
            &mut f,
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
        let mut out = crate::dipole::DipoleOutput::default();
        solver.compute(&pos, &m, &mut out);
        for i in 0..pos.len() {
            let b_loc = DVec3::new(0.1, 0.0, 1.0) + out.field[i];
            assert!(m[i].cross(b_loc).length() < 1e-9 * m[i].length() * b_loc.length());
        }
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
