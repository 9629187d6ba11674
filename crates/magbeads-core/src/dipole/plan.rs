//! A P3M plan: the parameters a tuner chose, kept so that the same solver can be built again
//! without tuning — on the same configuration (benchmarks that compare two front ends) or on
//! another of the same shape and density (a script that evaluates many frames).

use super::p3m::{P3m, P3mParams};
use super::p3m_open::{bounds, OpenP3m};
use super::RealKernel;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The boundary a plan is for (a kind, without the box: see [`super::Boundary`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlanBoundary {
    /// Free space ([`OpenP3m`]).
    Open,
    /// A periodic box with conducting surroundings ([`P3m`]).
    Periodic,
}

/// What a P3M solver needs besides the particles (and, periodic, the box). Lengths are in
/// the particles' unit: metres in SI, σ in reduced units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct P3mPlan {
    /// Open or periodic.
    pub boundary: PlanBoundary,
    /// Mesh points per direction: open, over the particles' bounding box (the mesh that is
    /// transformed is padded and doubled from it); periodic, over the box.
    pub mesh: [usize; 3],
    /// Charge-assignment order, 1 to 7.
    pub order: usize,
    /// Ewald splitting parameter α, 1/m.
    #[serde(rename = "alpha_per_m")]
    pub alpha: f64,
    /// Real-space cut-off, m.
    #[serde(rename = "r_cut_m")]
    pub r_cut: f64,
    /// Open: width of the kernel's taper window, mesh nodes; periodic: 0.
    pub taper_nodes: usize,
    /// The real-space pair kernel.
    pub real_kernel: RealKernel,
}

/// Largest mesh a plan may ask for per direction (a 4096³ mesh already needs ~0.5 TB).
const MAX_MESH: usize = 4096;

impl P3mPlan {
    /// Why the plan cannot be used, naming the field, or `Ok`.
    pub fn check(&self) -> Result<(), String> {
        if let Some(m) = self.mesh.iter().find(|m| !(1..=MAX_MESH).contains(*m)) {
            return Err(format!(
                "mesh: 1 to {MAX_MESH} points per direction, got {m}"
            ));
        }
        if !(1..=7).contains(&self.order) {
            return Err(format!("order: 1 to 7, got {}", self.order));
        }
        if !(self.alpha.is_finite() && self.alpha > 0.0) {
            return Err(format!(
                "alpha_per_m: a positive number, got {}",
                self.alpha
            ));
        }
        if !(self.r_cut.is_finite() && self.r_cut > 0.0) {
            return Err(format!("r_cut_m: a positive length, got {}", self.r_cut));
        }
        match (self.boundary, self.taper_nodes) {
            (PlanBoundary::Open, 0) => Err("taper_nodes: at least 1 for an open plan".into()),
            (PlanBoundary::Open, t) if t > MAX_MESH => {
                Err(format!("taper_nodes: at most {MAX_MESH}, got {t}"))
            }
            _ => Ok(()),
        }
    }

    fn params(&self) -> P3mParams {
        P3mParams {
            mesh: self.mesh,
            order: self.order,
            alpha: self.alpha,
            r_cut: self.r_cut,
        }
    }
}

impl OpenP3m {
    /// The plan of this solver.
    pub fn plan(&self) -> P3mPlan {
        P3mPlan {
            boundary: PlanBoundary::Open,
            mesh: self.params.mesh,
            order: self.params.order,
            alpha: self.params.alpha,
            r_cut: self.params.r_cut,
            taper_nodes: self.taper,
            real_kernel: self.inner.kernel,
        }
    }

    /// The solver of an open `plan` (checked by the caller) for particles at `pos`.
    pub fn from_plan(prefactor: f64, pos: &[DVec3], plan: &P3mPlan) -> OpenP3m {
        let (lo, hi) = bounds(pos);
        let mut solver = OpenP3m::new(prefactor, lo, hi, plan.params(), plan.taper_nodes);
        solver.inner.kernel = plan.real_kernel;
        solver
    }
}

/// An open solver as it stands, to be built again exactly (a checkpoint's): its plan, the
/// bounding box it was built for (m) and its list skin (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SavedOpenP3m {
    /// The plan.
    pub plan: P3mPlan,
    /// Lower corner of the particles' bounding box the mesh was laid over, m.
    pub lo_m: [f64; 3],
    /// Upper corner of that box, m.
    pub hi_m: [f64; 3],
    /// Skin of the real-space cluster list, m.
    pub list_skin_m: f64,
}

impl OpenP3m {
    /// This solver as it stands: the same mesh over the same region when built again by
    /// [`OpenP3m::from_saved`] (a plan re-laid over new particles moves with them).
    pub fn saved(&self) -> SavedOpenP3m {
        SavedOpenP3m {
            plan: self.plan(),
            lo_m: self.built_for.0.to_array(),
            hi_m: self.built_for.1.to_array(),
            list_skin_m: self.inner.list_skin,
        }
    }

    /// The solver `saved` describes (its plan checked by the caller).
    pub fn from_saved(prefactor: f64, saved: &SavedOpenP3m) -> OpenP3m {
        let (lo, hi) = (DVec3::from(saved.lo_m), DVec3::from(saved.hi_m));
        let plan = &saved.plan;
        let mut solver = OpenP3m::new(prefactor, lo, hi, plan.params(), plan.taper_nodes);
        solver.inner.kernel = plan.real_kernel;
        solver.inner.list_skin = saved.list_skin_m;
        solver
    }
}

impl P3m {
    /// The plan of this solver (periodic).
    pub fn plan(&self) -> P3mPlan {
        P3mPlan {
            boundary: PlanBoundary::Periodic,
            mesh: self.params.mesh,
            order: self.params.order,
            alpha: self.params.alpha,
            r_cut: self.params.r_cut,
            taper_nodes: 0,
            real_kernel: self.kernel,
        }
    }

    /// The solver of a periodic `plan` (checked by the caller) in the box `lengths`.
    pub fn from_plan(prefactor: f64, lengths: DVec3, plan: &P3mPlan) -> P3m {
        let mut solver = P3m::new(prefactor, lengths, plan.params());
        solver.kernel = plan.real_kernel;
        solver
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dipole::DipoleOutput;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn cloud(n: usize, side: f64) -> (Vec<DVec3>, Vec<DVec3>) {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut v = || DVec3::new(rng.gen(), rng.gen(), rng.gen());
        let pos = (0..n).map(|_| v() * side).collect();
        let mom = (0..n).map(|_| v() - DVec3::splat(0.5)).collect();
        (pos, mom)
    }

    fn forces(solver: &mut dyn FnMut(&mut DipoleOutput)) -> Vec<DVec3> {
        let mut out = DipoleOutput::default();
        solver(&mut out);
        out.force
    }

    #[test]
    fn an_open_plan_rebuilds_the_tuned_solver_bit_for_bit() {
        let (pos, mom) = cloud(300, 12.0);
        let (mut tuned, _, _) = OpenP3m::tuned_checked(1.0, &pos, &mom, 1e-3);
        let plan = tuned.plan();
        assert_eq!(plan.check(), Ok(()));
        let text = serde_json::to_string(&plan).unwrap();
        let back: P3mPlan = serde_json::from_str(&text).unwrap();
        assert_eq!(back, plan);
        let mut rebuilt = OpenP3m::from_plan(1.0, &pos, &back);
        let a = forces(&mut |o| tuned.compute(&pos, &mom, o));
        let b = forces(&mut |o| rebuilt.compute(&pos, &mom, o));
        assert_eq!(a, b);
    }

    #[test]
    fn a_reused_plan_measures_the_errors_the_tuner_measured() {
        let (pos, mom) = cloud(400, 14.0);
        let (tuned, _, check) = OpenP3m::tuned_checked(1.0, &pos, &mom, 1e-3);
        let mut si = OpenP3m::from_plan(1e-7, &pos, &tuned.plan());
        let again = si.self_check(&pos, &mom);
        assert!(
            (again.force / check.force - 1.0).abs() < 1e-9,
            "{again:?} {check:?}"
        );
        assert!(
            (again.field / check.field - 1.0).abs() < 1e-9,
            "{again:?} {check:?}"
        );
        let l = DVec3::splat(14.0);
        let (periodic, _, measured) = P3m::tuned_checked(1.0, l, &pos, &mom, 1e-3);
        let mut si = P3m::from_plan(1e-7, l, &periodic.plan());
        let again = si.measured_error(&pos, &mom, 1e-3);
        assert!((again / measured - 1.0).abs() < 1e-6, "{again} {measured}");
    }

    #[test]
    fn a_periodic_plan_rebuilds_the_tuned_solver_bit_for_bit() {
        let (pos, mom) = cloud(300, 12.0);
        let l = DVec3::splat(12.0);
        let (mut tuned, _) = P3m::tuned(1.0, l, &pos, &mom, 1e-3);
        let plan = tuned.plan();
        assert_eq!(plan.boundary, PlanBoundary::Periodic);
        let mut rebuilt = P3m::from_plan(1.0, l, &plan);
        let a = forces(&mut |o| tuned.compute(&pos, &mom, o));
        let b = forces(&mut |o| rebuilt.compute(&pos, &mom, o));
        assert_eq!(a, b);
    }

    #[test]
    fn bad_plans_are_refused_with_the_field_named() {
        let good = P3mPlan {
            boundary: PlanBoundary::Open,
            mesh: [8, 8, 8],
            order: 5,
            alpha: 1.0,
            r_cut: 3.0,
            taper_nodes: 12,
            real_kernel: RealKernel::Mixed,
        };
        assert_eq!(good.check(), Ok(()));
        let cases = [
            (
                P3mPlan {
                    mesh: [8, 0, 8],
                    ..good
                },
                "mesh",
            ),
            (P3mPlan { order: 8, ..good }, "order"),
            (
                P3mPlan {
                    alpha: f64::NAN,
                    ..good
                },
                "alpha_per_m",
            ),
            (
                P3mPlan {
                    r_cut: -1.0,
                    ..good
                },
                "r_cut_m",
            ),
            (
                P3mPlan {
                    taper_nodes: 0,
                    ..good
                },
                "taper_nodes",
            ),
        ];
        for (plan, field) in cases {
            let err = plan.check().unwrap_err();
            assert!(err.starts_with(field), "{err}");
        }
        let periodic = P3mPlan {
            boundary: PlanBoundary::Periodic,
            taper_nodes: 0,
            ..good
        };
        assert_eq!(periodic.check(), Ok(()));
        let unknown = r#"{"boundary":"open","mesh":[8,8,8],"order":5,"alpha_per_m":1,"r_cut_m":3,"taper_nodes":12,"real_kernel":"mixed","extra":1}"#;
        assert!(serde_json::from_str::<P3mPlan>(unknown).is_err());
    }
}
