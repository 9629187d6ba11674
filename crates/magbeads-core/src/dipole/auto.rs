//! The dipolar solver of a dynamic run: the direct sum or open-boundary P3M chosen by the bead
//! count, P3M tuned on the current positions, checked against the direct sum and re-tuned when
//! the bead cloud changes by more than the settings' `retune` fraction.

use super::settings::{DipoleSettings, SolverChoice};
use super::{DipoleSolver, DirectSum, OpenP3m, PlanBoundary, SavedOpenP3m};
use crate::constants::MU0_OVER_4PI;
use glam::DVec3;
use serde::Serialize;

/// Bead count from which [`SolverChoice::Auto`] takes open-boundary P3M instead of the direct
/// sum (their costs cross near here on two cores; docs/PERFORMANCE.md).
pub const P3M_MIN_BEADS: usize = 20_000;

/// Whether `choice` takes open-boundary P3M for `n` beads.
pub fn uses_p3m(choice: SolverChoice, n: usize) -> bool {
    match choice {
        SolverChoice::Direct => false,
        SolverChoice::P3m => n >= 2,
        SolverChoice::Auto => n >= P3M_MIN_BEADS,
    }
}

/// What the dipolar solver of a run is and how accurate it was found to be.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SolverReport {
    /// Solver name.
    pub name: String,
    /// Its parameters.
    pub parameters: Vec<(String, f64)>,
    /// A priori relative rms force error (0 for the exact direct sum).
    pub estimated_rms_force_error: f64,
    /// Relative rms force error measured against the direct sum at the last tuning (0 for direct).
    pub measured_rms_force_error: f64,
    /// Relative rms error of the dipolar field (on which mutual induction iterates), measured
    /// likewise (0 for direct).
    pub measured_rms_field_error: f64,
    /// Times the solver was (re-)tuned.
    pub tunings: u32,
    /// Bead count and bounding-box extent (m) of the last tuning.
    #[serde(skip)]
    tuned_for: (usize, DVec3),
}

/// One tuning of P3M during a run: when, on how many beads, the plan and its errors.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct TuningRecord {
    /// Simulated time of the tuning, s.
    pub time_s: f64,
    /// Magnetic particles tuned on.
    pub beads: usize,
    /// The plan (mesh, order, cut-off, splitting) by name.
    pub parameters: std::collections::BTreeMap<String, f64>,
    /// A priori relative rms force error.
    pub estimated_rms_force_error: f64,
    /// Relative rms force error measured against the exact direct sum.
    pub measured_rms_force_error: f64,
    /// Relative rms field error measured likewise.
    pub measured_rms_field_error: f64,
    /// Wall seconds the tuning and its check took.
    pub wall_s: f64,
}

impl SolverReport {
    /// The record of the tuning this report describes, at simulated time `time_s` (s) for
    /// `beads` particles, after `wall_s` of wall time.
    pub fn record(&self, time_s: f64, beads: usize, wall_s: f64) -> TuningRecord {
        TuningRecord {
            time_s,
            beads,
            parameters: self.parameters.iter().cloned().collect(),
            estimated_rms_force_error: self.estimated_rms_force_error,
            measured_rms_force_error: self.measured_rms_force_error,
            measured_rms_field_error: self.measured_rms_field_error,
            wall_s,
        }
    }
}

/// A run's open P3M as it stands, with its report: what a checkpoint keeps, so that a resumed
/// run goes on with the same solver instead of tuning one afresh.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct SavedSolver {
    /// The solver.
    pub solver: SavedOpenP3m,
    /// A priori relative rms force error of its tuning.
    pub estimated_rms_force_error: f64,
    /// Relative rms force error measured at its tuning.
    pub measured_rms_force_error: f64,
    /// Relative rms field error measured at its tuning.
    pub measured_rms_field_error: f64,
    /// Bead count of the last tuning.
    pub tuned_for_beads: usize,
    /// Bounding-box extent of the last tuning, m.
    pub tuned_for_extent_m: [f64; 3],
}

/// The solver of a run with its settings and its report.
#[derive(Clone, Debug)]
pub struct AutoSolver {
    /// How the solver is chosen and tuned.
    pub settings: DipoleSettings,
    /// The solver in use.
    pub solver: DipoleSolver,
    /// The solver in use and its measured accuracy.
    pub report: SolverReport,
    /// The solver is kept as given, never chosen or tuned ([`AutoSolver::pinned`]).
    pinned: bool,
}

impl AutoSolver {
    /// The solver of `settings`, chosen at the first [`AutoSolver::update`].
    pub fn new(settings: DipoleSettings) -> AutoSolver {
        AutoSolver {
            settings,
            solver: DipoleSolver::Direct(DirectSum::new(MU0_OVER_4PI)),
            report: SolverReport::default(),
            pinned: false,
        }
    }

    /// `solver`, kept as it is: [`AutoSolver::update`] neither replaces nor tunes it.
    pub fn pinned(solver: DipoleSolver) -> AutoSolver {
        AutoSolver {
            report: SolverReport {
                name: solver.name().into(),
                ..SolverReport::default()
            },
            solver,
            settings: DipoleSettings::default(),
            pinned: true,
        }
    }

    /// The solver as it stands, for a checkpoint (`None` for the direct sum, which has no
    /// state).
    pub fn saved(&self) -> Option<SavedSolver> {
        let DipoleSolver::OpenP3m(p) = &self.solver else {
            return None;
        };
        let r = &self.report;
        Some(SavedSolver {
            solver: p.saved(),
            estimated_rms_force_error: r.estimated_rms_force_error,
            measured_rms_force_error: r.measured_rms_force_error,
            measured_rms_field_error: r.measured_rms_field_error,
            tuned_for_beads: r.tuned_for.0,
            tuned_for_extent_m: r.tuned_for.1.to_array(),
        })
    }

    /// Goes on with the solver of a checkpoint: the same plan over the same region, so that it
    /// is re-tuned when and only when the uninterrupted run would re-tune it (`tunings` counts
    /// this session's, so it starts at 0). A saved plan that does not check is ignored (the
    /// next [`AutoSolver::update`] tunes afresh).
    pub fn restore(&mut self, saved: &SavedSolver) {
        let s = &saved.solver;
        let region_ok = (0..3).all(|d| s.lo_m[d].is_finite() && s.hi_m[d].is_finite())
            && (0..3).all(|d| s.lo_m[d] <= s.hi_m[d])
            && s.list_skin_m.is_finite()
            && s.list_skin_m >= 0.0;
        if s.plan.check().is_err() || s.plan.boundary != PlanBoundary::Open || !region_ok {
            return;
        }
        let solver = OpenP3m::from_saved(MU0_OVER_4PI, &saved.solver);
        self.report = SolverReport {
            name: "p3m-open".into(),
            parameters: solver.parameters(),
            estimated_rms_force_error: saved.estimated_rms_force_error,
            measured_rms_force_error: saved.measured_rms_force_error,
            measured_rms_field_error: saved.measured_rms_field_error,
            tunings: 0,
            tuned_for: (saved.tuned_for_beads, DVec3::from(saved.tuned_for_extent_m)),
        };
        self.solver = DipoleSolver::OpenP3m(Box::new(solver));
    }

    /// Chooses the solver for the particles at `pos` (m), and (re-)tunes P3M when the bead count
    /// or an extent of their bounding box changed by more than `settings.retune` (an extent by at
    /// least that fraction of `2·max_radius`, m) since the last tuning. `applied_moments` gives
    /// the moments (A·m²) in the applied field that P3M is tuned with; it is called only to tune.
    pub fn update(
        &mut self,
        pos: &[DVec3],
        max_radius: f64,
        applied_moments: impl FnOnce() -> Vec<DVec3>,
    ) {
        if self.pinned {
            return;
        }
        let n = pos.len();
        let r = &self.report;
        if !uses_p3m(self.settings.solver, n) {
            if r.tunings == 0 || r.name != "direct" {
                self.solver = DipoleSolver::Direct(DirectSum::new(MU0_OVER_4PI));
                self.report = SolverReport {
                    name: "direct".into(),
                    tunings: r.tunings + 1,
                    ..SolverReport::default()
                };
            }
            return;
        }
        let ext = extent(pos);
        if !self.needs_tuning(n, ext, max_radius) {
            return;
        }
        let mom = applied_moments();
        let mom = if mom.iter().all(|m| *m == DVec3::ZERO) {
            vec![DVec3::new(0.0, 0.0, 1.0); n]
        } else {
            mom
        };
        // The old plan's meshes are not kept alive beside the candidates.
        self.solver = DipoleSolver::Direct(DirectSum::new(MU0_OVER_4PI));
        let (mut solver, estimate, measured) =
            OpenP3m::tuned_checked(MU0_OVER_4PI, pos, &mom, self.settings.accuracy);
        solver.set_list_skin(LIST_SKIN_RADII * max_radius);
        self.report = SolverReport {
            name: "p3m-open".into(),
            parameters: solver.parameters(),
            estimated_rms_force_error: estimate,
            measured_rms_force_error: measured.force,
            measured_rms_field_error: measured.field,
            tunings: self.report.tunings + 1,
            tuned_for: (n, ext),
        };
        self.solver = DipoleSolver::OpenP3m(Box::new(solver));
    }

    /// Whether P3M must be (re-)tuned for `n` beads of bounding-box extent `ext` (m).
    fn needs_tuning(&self, n: usize, ext: DVec3, max_radius: f64) -> bool {
        let r = &self.report;
        let (n0, e0) = r.tuned_for;
        let retune = self.settings.retune;
        r.name != "p3m-open"
            || (n as f64 - n0 as f64).abs() > retune * n0 as f64
            || (0..3).any(|d| (ext[d] - e0[d]).abs() > retune * e0[d].max(2.0 * max_radius))
    }
}

/// Skin of open P3M's real-space cluster list in a run, in bead radii: beads move at most a
/// few hundredths of a radius per step, so the list lasts tens of steps, and the cut-off
/// grows by a few per cent (docs/PERFORMANCE.md, "P3M in a moving system").
pub const LIST_SKIN_RADII: f64 = 0.5;

/// Bounding-box extent of positions, m.
fn extent(pos: &[DVec3]) -> DVec3 {
    let (lo, hi) = pos.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(a, b), p| (a.min(*p), b.max(*p)),
    );
    (hi - lo).max(DVec3::ZERO)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dipole::DipoleOutput;

    #[test]
    fn auto_switches_to_p3m_at_its_bead_count_and_retunes_only_on_change() {
        assert!(!uses_p3m(SolverChoice::Auto, P3M_MIN_BEADS - 1));
        assert!(uses_p3m(SolverChoice::Auto, P3M_MIN_BEADS));
        assert!(!uses_p3m(SolverChoice::Direct, 1_000_000));
        assert!(!uses_p3m(SolverChoice::P3m, 1) && uses_p3m(SolverChoice::P3m, 2));
        // A P3M solver on a small lattice: tuned once, kept while nothing moves, re-tuned once
        // the cloud stretches by more than the retune fraction.
        let pos: Vec<DVec3> = (0..64)
            .map(|k| DVec3::new((k % 4) as f64, ((k / 4) % 4) as f64, (k / 16) as f64) * 3e-6)
            .collect();
        let mut auto = AutoSolver::new(DipoleSettings {
            solver: SolverChoice::P3m,
            ..DipoleSettings::default()
        });
        let moments = || vec![DVec3::new(0.0, 0.0, 1e-12); 64];
        auto.update(&pos, 1e-6, moments);
        assert_eq!(
            (auto.report.name.as_str(), auto.report.tunings),
            ("p3m-open", 1)
        );
        auto.update(&pos, 1e-6, || panic!("no tuning without a change"));
        let stretched: Vec<DVec3> = pos.iter().map(|p| *p * DVec3::new(1.5, 1.0, 1.0)).collect();
        auto.update(&stretched, 1e-6, moments);
        assert_eq!(auto.report.tunings, 2);
        // A tenth more beads inside the same box is within the retune fraction; a third more
        // is not.
        let grown = |extra: usize| -> Vec<DVec3> {
            let mut p = stretched.clone();
            p.extend((0..extra).map(|k| stretched[k] + DVec3::new(1e-6, 1e-6, 1e-6)));
            p
        };
        auto.update(&grown(6), 1e-6, || panic!("6 of 64 more is no change"));
        let more = grown(21);
        auto.update(&more, 1e-6, || vec![DVec3::new(0.0, 0.0, 1e-12); 85]);
        assert_eq!(auto.report.tunings, 3);
        assert!(auto.report.measured_rms_force_error < auto.settings.accuracy);
    }

    /// A solver saved and restored evaluates bit for bit as the original, is not re-tuned on
    /// the same cloud, and a saved region that is not finite is ignored.
    #[test]
    fn a_saved_solver_restores_to_the_same_evaluation_without_tuning() {
        let pos: Vec<DVec3> = (0..64)
            .map(|k| DVec3::new((k % 4) as f64, ((k / 4) % 4) as f64, (k / 16) as f64) * 3e-6)
            .collect();
        let mom = vec![DVec3::new(1e-13, 0.0, 1e-12); 64];
        let settings = DipoleSettings {
            solver: SolverChoice::P3m,
            ..DipoleSettings::default()
        };
        let mut auto = AutoSolver::new(settings.clone());
        auto.update(&pos, 1e-6, || mom.clone());
        let saved = auto.saved().expect("open P3M is saved");
        let mut back = AutoSolver::new(settings.clone());
        back.restore(&saved);
        back.update(&pos, 1e-6, || panic!("no tuning after a restore"));
        assert_eq!(back.report.tunings, 0);
        assert_eq!(back.saved().as_ref(), Some(&saved));
        let (mut a, mut b) = (DipoleOutput::default(), DipoleOutput::default());
        auto.solver.compute(&pos, &mom, &mut a);
        back.solver.compute(&pos, &mom, &mut b);
        assert!(a.force == b.force && a.field == b.field);
        let mut broken = saved.clone();
        broken.solver.lo_m[0] = f64::NAN;
        let mut ignored = AutoSolver::new(settings);
        ignored.restore(&broken);
        assert_eq!(ignored.report.name, "");
        assert!(AutoSolver::new(DipoleSettings::default()).saved().is_none());
    }
}
