//! Resource limits checked before any work: the size of what a scenario asks for (beads,
//! frames, steps, samples) and an estimate of its memory, against stated maxima. A request
//! beyond a limit is refused with the key that caused it, the estimate and the limit.

use super::Scenario;
use crate::dipole::auto::uses_p3m;
use crate::dynamics::Integrator;

/// Most beads of a dynamic run.
pub const MAX_BEADS: usize = 1_000_000;
/// Most frames (output times) of a dynamic run.
pub const MAX_FRAMES: f64 = 100_000.0;
/// Most time steps a run may need at the least (duration over the largest step).
pub const MAX_STEPS: f64 = 1e9;
/// Most samples of one force curve of the equilibrium study.
pub const MAX_CURVE_SAMPLES: f64 = 1e6;
/// Most samples of all curves of the equilibrium study together.
pub const MAX_STUDY_SAMPLES: f64 = 1e7;

/// Memory this program may plan to use, bytes: 80 % of what the system reports available
/// (`MemAvailable` of /proc/meminfo), or 8 GB where that cannot be read.
pub fn memory_limit_bytes() -> f64 {
    let available = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        t.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|kb| kb.parse::<f64>().ok())
    });
    0.8 * available.map(|kb| kb * 1024.0).unwrap_or(8e9)
}

/// What a dynamic run will need, estimated from the resolved scenario.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunEstimate {
    /// Beads.
    pub beads: usize,
    /// Frames written.
    pub frames: f64,
    /// Fewest time steps the run can take (duration over the largest step).
    pub min_steps: f64,
    /// Memory, bytes.
    pub memory_bytes: f64,
}

/// A limit a scenario exceeds: the key that caused it and a one-line explanation.
pub type LimitError = (String, String);

/// Peak resident memory of this process so far, bytes: `VmHWM` of /proc/self/status (`None`
/// where that cannot be read).
pub fn measured_peak_bytes() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// Resident bytes of a run before its beads count: code, thread stacks and the allocator's
/// arenas (the peak resident set of a 30-bead run: 10.7 MB; docs/PERFORMANCE.md, "Memory").
const BASE_BYTES: f64 = 10e6;

/// Bytes held per bead by the state, the evaluation, the Jacobian and the solver workspaces,
/// plus the neighbour pairs within the watch cut-off (`watch_cutoff` radii) at volume fraction
/// `phi`, while the chains form, where a run's memory peaks (16 kB per bead at the defaults:
/// the 716-bead run peaks at 21–24 MB; docs/PERFORMANCE.md, "Memory").
fn bytes_per_bead(watch_cutoff: f64, phi: f64) -> f64 {
    let neighbours = phi.max(0.01) * watch_cutoff.powi(3);
    PER_BEAD_BYTES + PER_NEIGHBOUR_BYTES * neighbours
}

/// The part of [`bytes_per_bead`] that does not grow with the neighbours, bytes.
const PER_BEAD_BYTES: f64 = 4096.0;

/// Bytes per neighbour within the watch cut-off: the pair, its Jacobian blocks and the
/// sparse solver's entries.
const PER_NEIGHBOUR_BYTES: f64 = 400.0;

/// Bytes per bead of open P3M in a run: its plan, and while it is (re-)tuned the largest timed
/// candidate's meshes (the peaks of 20 000 to 200 000 beads in the 1 mm chip less the other
/// terms: 5–14 kB per bead; docs/PERFORMANCE.md, "The whole chip").
const P3M_BYTES_PER_BEAD: f64 = 9e3;

impl Scenario {
    /// The run's needs, estimated for `beads` beads (the scenario's placement when `None`).
    pub fn run_estimate(&self, beads: Option<usize>) -> RunEstimate {
        let beads = beads.unwrap_or_else(|| self.bead_count());
        let duration: f64 = self.run.phases.iter().map(|p| p.duration_s).sum();
        let d = &self.dynamics;
        let largest_step = match d.integrator {
            Integrator::Overdamped => d.dt_max_s,
            Integrator::Inertial if d.inertial_dt_s > 0.0 => d.inertial_dt_s,
            Integrator::Inertial => {
                // As `Simulation::inertial_dt`: a tenth of the contact oscillation time.
                let bead = self.bead_species();
                0.1 * (bead.mass_kg / bead.contact_stiffness_n_per_m).sqrt()
            }
        };
        RunEstimate {
            beads,
            // Each phase writes a frame at its start, its early frames and every interval after
            // it while before its end (at most ⌊d/Δ⌋ + 1 + early), and the run one at its end:
            // an upper bound.
            frames: (0..self.run.phases.len())
                .map(|i| {
                    (self.run.phases[i].duration_s / self.run.frame_interval(i)).floor()
                        + 1.0
                        + self.run.early_frames as f64
                })
                .sum::<f64>()
                + 1.0,
            min_steps: duration / largest_step,
            memory_bytes: BASE_BYTES
                + beads as f64 * bytes_per_bead(d.watch_cutoff, self.run.bead_density)
                + if uses_p3m(self.dipoles.solver, beads) {
                    beads as f64 * P3M_BYTES_PER_BEAD
                } else {
                    0.0
                },
        }
    }

    /// Bead count of the random placement in f64 (no overflow for absurd densities or radii).
    pub(super) fn bead_count_unbounded(&self) -> f64 {
        if self.run.bead_count > 0 {
            return self.run.bead_count as f64;
        }
        let (lo, hi) = self.wrapping_box();
        let v = (hi - lo).element_product();
        (self.run.bead_density * v / self.beads.radius_m.mean_volume_m3()).round()
    }

    /// Checks a dynamic run of `beads` beads (the placement's when `None`) against the limits
    /// and against `memory_limit_bytes`.
    pub fn check_run_limits(
        &self,
        beads: Option<usize>,
        memory_limit_bytes: f64,
    ) -> Result<RunEstimate, LimitError> {
        let count = match beads {
            Some(n) => n as f64,
            None => self.bead_count_unbounded(),
        };
        let count_key = match (beads, self.run.bead_count) {
            (Some(_), _) => "run.positions_csv",
            (None, 0) => "run.bead_density",
            (None, _) => "run.bead_count",
        };
        if count > MAX_BEADS as f64 {
            return Err((
                count_key.into(),
                format!("gives {count:.3e} beads, more than the limit of {MAX_BEADS}"),
            ));
        }
        let e = self.run_estimate(Some(count as usize));
        if e.memory_bytes > memory_limit_bytes {
            return Err((
                count_key.into(),
                format!(
                    "{} beads need about {:.2} GB of memory, more than the {:.2} GB available",
                    e.beads,
                    e.memory_bytes / 1e9,
                    memory_limit_bytes / 1e9
                ),
            ));
        }
        if e.frames > MAX_FRAMES {
            return Err((
                "run.output_interval_s".into(),
                format!(
                    "gives {:.3e} frames over the run, more than the limit of {MAX_FRAMES:.0}",
                    e.frames
                ),
            ));
        }
        if e.min_steps > MAX_STEPS {
            let key = match self.dynamics.integrator {
                Integrator::Overdamped => "dynamics.dt_max_s",
                Integrator::Inertial => "dynamics.inertial_dt_s",
            };
            return Err((
                key.into(),
                format!(
                    "the run needs at least {:.3e} steps (total duration over the largest step), more than the limit of {MAX_STEPS:.0e}",
                    e.min_steps
                ),
            ));
        }
        Ok(e)
    }

    /// Checks the equilibrium study over `curves` force curves against the sample limits;
    /// returns the samples per curve.
    pub fn check_equilibrium_limits(&self, curves: usize) -> Result<f64, LimitError> {
        let per_curve = 0.5 * self.channel.length_m / self.equilibrium.step_m;
        if per_curve > MAX_CURVE_SAMPLES {
            return Err((
                "equilibrium.step_m".into(),
                format!(
                    "gives {per_curve:.3e} samples per curve (channel.length_m / 2 / step_m), more than the limit of {MAX_CURVE_SAMPLES:.0e}"
                ),
            ));
        }
        let total = per_curve * curves as f64;
        if total > MAX_STUDY_SAMPLES {
            return Err((
                "equilibrium.bias_T".into(),
                format!(
                    "{curves} curves (susceptibilities × biases) of {per_curve:.0} samples each give {total:.3e} samples, more than the limit of {MAX_STUDY_SAMPLES:.0e}"
                ),
            ));
        }
        Ok(per_curve)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PLENTY: f64 = 1e12;

    fn key_of(edit: impl FnOnce(&mut Scenario), beads: Option<usize>) -> String {
        let mut s = Scenario::default();
        edit(&mut s);
        s.check_run_limits(beads, PLENTY).unwrap_err().0
    }

    #[test]
    fn the_default_run_fits_and_its_estimate_is_counted_by_hand() {
        let s = Scenario::default();
        let e = s.check_run_limits(None, PLENTY).unwrap();
        assert_eq!(e.beads, s.bead_count());
        // `magbeads run` of the default scenario writes 83 frames (observables.csv: 84 lines);
        // the estimate bounds them by at most one more per phase.
        let duration: f64 = s.run.phases.iter().map(|p| p.duration_s).sum();
        assert_eq!(s.run.frame_times().len(), 83);
        assert!(83.0 <= e.frames && e.frames <= 85.0, "{}", e.frames);
        assert_eq!(e.min_steps, duration / s.dynamics.dt_max_s);
        assert!(s.check_run_limits(None, 1e3).is_err(), "1 kB is too little");
    }

    #[test]
    fn each_limit_names_the_key_that_caused_it() {
        assert_eq!(
            key_of(|s| s.run.bead_density = 0.4, Some(2_000_000)),
            "run.positions_csv"
        );
        assert_eq!(
            key_of(
                |s| s.beads.radius_m = crate::scenario::BeadRadius::Fixed(1e-9),
                None
            ),
            "run.bead_density"
        );
        assert_eq!(
            key_of(|s| s.run.bead_count = 5_000_000, None),
            "run.bead_count"
        );
        assert_eq!(
            key_of(|s| s.run.output_interval_s = 1e-300, None),
            "run.output_interval_s"
        );
        assert_eq!(
            key_of(|s| s.dynamics.dt_max_s = 1e-12, None),
            "dynamics.dt_max_s"
        );
        assert_eq!(
            key_of(
                |s| {
                    s.dynamics.integrator = Integrator::Inertial;
                    s.dynamics.inertial_dt_s = 1e-300;
                },
                None
            ),
            "dynamics.inertial_dt_s"
        );
        let mut s = Scenario::default();
        s.equilibrium.step_m = 1e-12;
        assert_eq!(
            s.check_equilibrium_limits(1).unwrap_err().0,
            "equilibrium.step_m"
        );
        let s = Scenario::default();
        assert_eq!(
            s.check_equilibrium_limits(1_000_000).unwrap_err().0,
            "equilibrium.bias_T"
        );
        // Default: 5 mm / 10 µm = 500 samples per curve.
        assert!((s.check_equilibrium_limits(15).unwrap() - 500.0).abs() < 1e-9);
    }
}
