//! Stage 3 — dipole–dipole interactions between beads, through one solver interface.
//!
//! For positions r_i (m) and moments m_i (A·m²) a solver returns, for every particle, the field
//! B_i of all *other* dipoles (T), the force F_i (N), the torque τ_i = m_i × B_i (N·m) and the
//! total pair energy U = −½ Σ m_i·B_i (J). The prefactor k multiplies every kernel: µ0/4π in SI,
//! 1 in the reduced units of LAMMPS `units lj` (dielectric 1).
//!
//! Kernels (physics.md §2.1–2.2), r = r_i − r_j:
//! B_i += k [3 r (m_j·r)/r⁵ − m_j/r³],
//! F_i += 3k/r⁵ [(m_j·r) m_i + (m_i·r) m_j + (m_i·m_j) r − 5 (m_i·r)(m_j·r) r/r²].

pub mod auto;
mod clusters;
mod direct;
mod ewald;
mod fft3;
mod p3m;
mod p3m_open;
mod pair_kernel;
mod pair_sum;
pub mod plan;
mod real_space;
mod real_space_mixed;
pub mod settings;
mod special;
#[cfg(test)]
pub(crate) mod testdata;
pub mod tune;

pub use auto::{AutoSolver, SolverReport};
pub use direct::DirectSum;
pub use ewald::Ewald;
pub use p3m::{P3m, P3mParams, P3mTimes};
pub use p3m_open::{OpenP3m, SelfCheck};
pub use pair_sum::{pair_field, PairSum};
pub use plan::{P3mPlan, PlanBoundary, SavedOpenP3m};
pub use settings::{DipoleSettings, SolverChoice};

use glam::DVec3;

/// Pair kernel of the P3M real-space sum: the erfc and the floating-point precision.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RealKernel {
    /// f64 with the libm erfc: for targets of 5e-6 and below.
    Exact,
    /// f64 with the erfc of Abramowitz & Stegun 7.1.26 (absolute error 1.5e-7).
    Fast,
    /// f32 tiles with the Abramowitz–Stegun erfc and f64 sums across tiles; the rounding
    /// leaves a relative force error of about 1e-6 (tested below 1e-5).
    Mixed,
}

impl RealKernel {
    /// The cheapest kernel whose own error stays well below the target rms force error
    /// `accuracy` (relative): `Mixed` from 1e-5, `Fast` above 5e-6, `Exact` below.
    pub fn for_accuracy(accuracy: f64) -> RealKernel {
        if accuracy >= MIXED_MIN_ACCURACY {
            RealKernel::Mixed
        } else if accuracy > 5e-6 {
            RealKernel::Fast
        } else {
            RealKernel::Exact
        }
    }
}

/// Smallest target (relative rms force error) at which the f32 tiles are used.
const MIXED_MIN_ACCURACY: f64 = 1e-5;

/// Per-particle results of a dipolar evaluation, in input order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DipoleOutput {
    /// Field of all other dipoles at each particle, T (reduced units: prefactor 1).
    pub field: Vec<DVec3>,
    /// Force on each particle, N.
    pub force: Vec<DVec3>,
    /// Torque m_i × B_i on each particle, N·m.
    pub torque: Vec<DVec3>,
    /// Total interaction energy, J.
    pub energy: f64,
}

impl DipoleOutput {
    /// Resizes to `n` particles and zeroes everything.
    pub fn reset(&mut self, n: usize) {
        for v in [&mut self.field, &mut self.force, &mut self.torque] {
            v.clear();
            v.resize(n, DVec3::ZERO);
        }
        self.energy = 0.0;
    }
}

/// Boundary conditions of a dipolar evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Boundary {
    /// Free space: every pair once.
    Open,
    /// Periodic box [0, L) in all three directions with tin-foil (conducting) surroundings.
    Periodic {
        /// Box lengths, m.
        lengths: DVec3,
    },
}

/// Which dipolar solver evaluates the interactions; a closed set, chosen from the scenario.
#[derive(Clone, Debug)]
pub enum DipoleSolver {
    /// Exact O(N²) sum, open boundaries.
    Direct(DirectSum),
    /// Classic Ewald sum, periodic (a reference for small N).
    Ewald(Ewald),
    /// Particle-particle particle-mesh, periodic.
    P3m(Box<P3m>),
    /// Particle-particle particle-mesh, open boundaries (zero-padded mesh).
    OpenP3m(Box<OpenP3m>),
    /// The sum over a given list of pairs only (the near part of a split sum).
    Pairs(PairSum),
}

impl DipoleSolver {
    /// Field, force, torque and energy for `pos` (m) and `mom` (A·m²) into `out`.
    pub fn compute(&mut self, pos: &[DVec3], mom: &[DVec3], out: &mut DipoleOutput) {
        match self {
            DipoleSolver::Direct(s) => s.compute(pos, mom, out),
            DipoleSolver::Ewald(s) => s.compute(pos, mom, out),
            DipoleSolver::P3m(s) => s.compute(pos, mom, out),
            DipoleSolver::OpenP3m(s) => s.compute(pos, mom, out),
            DipoleSolver::Pairs(s) => s.compute(pos, mom, out),
        }
    }

    /// Only the field of the other dipoles at each particle (T), for mutual-induction iterations.
    pub fn field(&mut self, pos: &[DVec3], mom: &[DVec3], field: &mut Vec<DVec3>) {
        match self {
            DipoleSolver::Direct(s) => s.field(pos, mom, field),
            DipoleSolver::Pairs(s) => s.field(pos, mom, field),
            DipoleSolver::Ewald(s) => {
                let mut out = DipoleOutput::default();
                s.compute(pos, mom, &mut out);
                *field = out.field;
            }
            DipoleSolver::P3m(s) => {
                let mut out = DipoleOutput::default();
                s.compute(pos, mom, &mut out);
                *field = out.field;
            }
            DipoleSolver::OpenP3m(s) => {
                let mut out = DipoleOutput::default();
                s.compute(pos, mom, &mut out);
                *field = out.field;
            }
        }
    }

    /// Prefactor of the kernels: µ0/4π (SI) or 1 (reduced units).
    pub fn prefactor(&self) -> f64 {
        match self {
            DipoleSolver::Direct(s) => s.prefactor,
            DipoleSolver::Ewald(s) => s.prefactor,
            DipoleSolver::P3m(s) => s.prefactor,
            DipoleSolver::OpenP3m(s) => s.prefactor,
            DipoleSolver::Pairs(s) => s.prefactor,
        }
    }

    /// Short name for reports.
    pub fn name(&self) -> &'static str {
        match self {
            DipoleSolver::Direct(_) => "direct",
            DipoleSolver::Ewald(_) => "ewald",
            DipoleSolver::P3m(_) => "p3m",
            DipoleSolver::OpenP3m(_) => "p3m-open",
            DipoleSolver::Pairs(_) => "pairs",
        }
    }

    /// Seconds per stage of the last evaluation, as (name, seconds) pairs (P3M only).
    pub fn stage_times(&self) -> Vec<(String, f64)> {
        match self {
            DipoleSolver::P3m(p) => p.times.named(),
            DipoleSolver::OpenP3m(p) => p.times().named(),
            _ => Vec::new(),
        }
    }

    /// The P3M plan, to build the same solver again without tuning (P3M only).
    pub fn plan(&self) -> Option<P3mPlan> {
        match self {
            DipoleSolver::P3m(p) => Some(p.plan()),
            DipoleSolver::OpenP3m(p) => Some(p.plan()),
            _ => None,
        }
    }

    /// Parameters for reports, as (name, value) pairs.
    pub fn parameters(&self) -> Vec<(String, f64)> {
        match self {
            DipoleSolver::Direct(_) | DipoleSolver::Pairs(_) => Vec::new(),
            DipoleSolver::Ewald(e) => e.parameters(),
            DipoleSolver::P3m(p) => p.parameters(),
            DipoleSolver::OpenP3m(p) => p.parameters(),
        }
    }
}

/// Relative rms difference √(Σ|a_i − b_i|²/Σ|b_i|²) of two vector lists (b the reference).
pub fn rel_rms(a: &[DVec3], b: &[DVec3]) -> f64 {
    let num: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (*x - *y).length_squared())
        .sum();
    let den: f64 = b.iter().map(|y| y.length_squared()).sum();
    (num / den).sqrt()
}

/// Field at `r` (relative to the dipole) of a point dipole `m`, with prefactor `k`.
pub fn dipole_field(k: f64, r: DVec3, m: DVec3) -> DVec3 {
    let r2 = r.length_squared();
    let inv_r = 1.0 / r2.sqrt();
    let inv_r3 = inv_r * inv_r * inv_r;
    k * (3.0 * r * m.dot(r) * inv_r3 / r2 - m * inv_r3)
}

/// Force on dipole `mi` at r_i from dipole `mj` at r_j, with `r` = r_i − r_j and prefactor `k`.
pub fn dipole_force(k: f64, r: DVec3, mi: DVec3, mj: DVec3) -> DVec3 {
    let r2 = r.length_squared();
    let inv_r5 = 1.0 / (r2 * r2 * r2.sqrt());
    let (mir, mjr) = (mi.dot(r), mj.dot(r));
    3.0 * k * inv_r5 * (mjr * mi + mir * mj + (mi.dot(mj) - 5.0 * mir * mjr / r2) * r)
}

/// Pair energy of dipoles `mi`, `mj` at separation `r`, with prefactor `k`.
pub fn dipole_energy(k: f64, r: DVec3, mi: DVec3, mj: DVec3) -> f64 {
    let r2 = r.length_squared();
    let inv_r3 = 1.0 / (r2 * r2.sqrt());
    k * (mi.dot(mj) * inv_r3 - 3.0 * mi.dot(r) * mj.dot(r) * inv_r3 / r2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constants::MU0_OVER_4PI;

    #[test]
    fn two_dipole_closed_forms() {
        // Point dipole field: m = 1e-12 ẑ, at 2 µm on the axis B = 2k m/r³ = 0.025 T; in the plane −k m/r³.
        let m = DVec3::new(0.0, 0.0, 1e-12);
        let on_axis = dipole_field(MU0_OVER_4PI, DVec3::new(0.0, 0.0, 2e-6), m);
        assert!((on_axis.z - 2.0 * 1e-7 * 1e-12 / 8e-18).abs() < 1e-15);
        let side = dipole_field(MU0_OVER_4PI, DVec3::new(2e-6, 0.0, 0.0), m);
        assert!((side.z + 1e-7 * 1e-12 / 8e-18).abs() < 1e-15);
        // Two touching beads along z attract with 6k m²/d⁴; side by side repel with 3k m²/d⁴.
        let (d, mm) = (2e-6, 1.3e-12);
        let mz = DVec3::new(0.0, 0.0, mm);
        let axial = dipole_force(MU0_OVER_4PI, DVec3::new(0.0, 0.0, d), mz, mz);
        assert!((axial.z + 6.0 * 1e-7 * mm * mm / d.powi(4)).abs() < 1e-20);
        let lateral = dipole_force(MU0_OVER_4PI, DVec3::new(d, 0.0, 0.0), mz, mz);
        assert!((lateral.x - 3.0 * 1e-7 * mm * mm / d.powi(4)).abs() < 1e-20);
        // Energy of the aligned pair: −2k m²/d³ = −m·B.
        let u = dipole_energy(MU0_OVER_4PI, DVec3::new(0.0, 0.0, d), mz, mz);
        assert!(
            (u + mz.dot(dipole_field(MU0_OVER_4PI, DVec3::new(0.0, 0.0, d), mz))).abs()
                < 1e-12 * u.abs()
        );
        assert!((u + 2.0 * 1e-7 * mm * mm / d.powi(3)).abs() < 1e-12 * u.abs());
    }

    #[test]
    fn force_is_minus_the_energy_gradient_and_obeys_newton() {
        let (mi, mj) = (DVec3::new(0.3, -0.2, 1.0), DVec3::new(-0.5, 0.8, 0.4));
        let r = DVec3::new(1.1, -0.7, 1.9);
        let f = dipole_force(1.0, r, mi, mj);
        let h = 1e-6;
        for a in 0..3 {
            let mut e = DVec3::ZERO;
            e[a] = h;
            let fd = -(dipole_energy(1.0, r + e, mi, mj) - dipole_energy(1.0, r - e, mi, mj))
                / (2.0 * h);
            assert!((fd - f[a]).abs() < 1e-8 * f.length(), "{a}: {fd} {}", f[a]);
        }
        let back = dipole_force(1.0, -r, mj, mi);
        assert!((f + back).length() < 1e-14 * f.length());
        // Field is −∂U/∂m_i.
        let b = dipole_field(1.0, r, mj);
        for a in 0..3 {
            let mut e = DVec3::ZERO;
            e[a] = h;
            let fd = -(dipole_energy(1.0, r, mi + e, mj) - dipole_energy(1.0, r, mi - e, mj))
                / (2.0 * h);
            assert!((fd - b[a]).abs() < 1e-8);
        }
    }

    #[test]
    fn direct_and_ewald_match_the_independent_numpy_references() {
        use super::testdata::*;
        let (pos, mom) = config("random60.csv");
        let mut out = DipoleOutput::default();
        DipoleSolver::Direct(DirectSum::new(1.0)).compute(&pos, &mom, &mut out);
        let (f, t) = forces_torques("random60_direct.csv");
        assert!(rel_rms(&out.force, &f) < 1e-12 && rel_rms(&out.torque, &t) < 1e-12);
        let e = json_number("random60_direct.csv.json", "E_total");
        assert!((out.energy - e).abs() < 1e-12 * e.abs());
        for name in ["random60", "slab80"] {
            let csv = format!("{name}.csv");
            let (pos, mom) = config(&csv);
            let l = box_lengths(&csv);
            let mut ew = DipoleSolver::Ewald(Ewald::with_exponent(1.0, l, 30.0));
            ew.compute(&pos, &mom, &mut out);
            let (f, t) = forces_torques(&format!("{name}_ewald.csv"));
            let (ef, et) = (rel_rms(&out.force, &f), rel_rms(&out.torque, &t));
            assert!(
                ef < 1e-10 && et < 1e-10,
                "{name}: force {ef:e} torque {et:e}"
            );
            let e = json_number(&format!("{name}_ewald.csv.json"), "E_total");
            assert!(
                (out.energy - e).abs() < 1e-10 * e.abs().max(1.0),
                "{name}: {} vs {e}",
                out.energy
            );
        }
    }

    #[test]
    fn ewald_does_not_depend_on_the_splitting() {
        use super::testdata::*;
        let (pos, mom) = config("slab80.csv");
        let l = box_lengths("slab80.csv");
        let (mut a, mut b) = (DipoleOutput::default(), DipoleOutput::default());
        Ewald::with_exponent(1.0, l, 30.0).compute(&pos, &mom, &mut a);
        let mut other = Ewald::with_exponent(1.0, l, 30.0);
        other.alpha *= 1.3;
        other.k_cut *= 1.3;
        other.compute(&pos, &mom, &mut b);
        assert!(rel_rms(&a.force, &b.force) < 1e-9 && rel_rms(&a.field, &b.field) < 1e-9);
    }
}
