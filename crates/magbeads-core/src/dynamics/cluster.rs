//! One cluster of the implicit step's linear system, as the dense and the sparse solver
//! read it, and the failure they share.

use super::near::Jacobian;
use glam::DVec3;

/// The system matrix is not positive definite at this step size.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error(
    "implicit step matrix is not positive definite (dt too large for an unstable near-field mode)"
)]
pub struct NotPositiveDefinite;

/// One cluster of the implicit system as its solvers read it.
#[derive(Clone, Copy)]
pub struct Cluster<'a> {
    /// The whole system's Jacobian, N/m.
    pub jac: &'a Jacobian,
    /// The reference mobility c = max dt/ζ_i, m/N.
    pub c: f64,
    /// The row scales D_i = c/c_i of the symmetric form, per particle.
    pub scale: &'a [f64],
    /// The right-hand side, m, per particle.
    pub rhs: &'a [DVec3],
    /// The cluster's particles (indices).
    pub members: &'a [u32],
    /// The cluster's pairs (indices into `jac.pairs`).
    pub pairs: &'a [usize],
    /// Each particle's position among its cluster's members.
    pub local: &'a [usize],
}
