//! The dipolar forces of the particles on each other (from the dipolar solver of this
//! evaluation), and the stiffness of the close pairs at fixed moments for the implicit step.

use super::{ForceInput, ForceOutput, ForceTerm};
use crate::dynamics::near;

/// Largest dt·S/ζ (S a pair's dipolar stiffness) at which a pair not in contact stays explicit;
/// explicit Euler of a stable mode oscillates above 1 and diverges above 2.
const EXPLICIT_LIMIT: f64 = 0.5;

/// Dipolar force on each particle, N, as the dipolar solver computed it.
#[derive(Clone, Copy, Debug, Default)]
pub struct Dipolar;

impl ForceTerm for Dipolar {
    fn name(&self) -> &'static str {
        "dipolar"
    }

    fn add(&mut self, input: &ForceInput<'_>, out: &mut ForceOutput<'_>) {
        for (f, d) in out.force.iter_mut().zip(&input.dipoles.force) {
            *f += *d;
        }
    }
}

/// Jacobian blocks of the dipolar pair force at fixed moments, for the pairs in contact and
/// those stiff enough that an explicit step of the proposed size would be unstable or
/// oscillate: dt·S/ζ > `EXPLICIT_LIMIT`, with S bounded by 24k|m_i||m_j|/r⁵ (the axial
/// stiffness of aligned dipoles). Adds no force (the solver's force is in [`Dipolar`]).
#[derive(Clone, Debug, Default)]
pub struct DipolarStiffness {
    /// Moment magnitudes of this evaluation, A·m² (scratch).
    size: Vec<f64>,
}

impl ForceTerm for DipolarStiffness {
    fn name(&self) -> &'static str {
        "dipolar stiffness"
    }

    fn add(&mut self, input: &ForceInput<'_>, out: &mut ForceOutput<'_>) {
        let prefactor = crate::constants::MU0_OVER_4PI;
        let (radius, zeta) = (input.radius, input.friction);
        self.size.clear();
        self.size.extend(input.moment.iter().map(|m| m.length()));
        for &(i, j) in input.pairs {
            let (iu, ju) = (i as usize, j as usize);
            let r = input.pos[iu] - input.pos[ju];
            let d2 = r.length_squared();
            let contact = radius[iu] + radius[ju];
            if d2 >= contact * contact {
                // The more mobile particle of the pair sets the limit.
                let stiff = EXPLICIT_LIMIT * zeta[iu].min(zeta[ju]) / input.dt;
                let bound =
                    24.0 * prefactor * self.size[iu] * self.size[ju] / (d2 * d2 * d2.sqrt());
                if bound < stiff {
                    continue;
                }
            }
            let block = near::dipole_block(prefactor, r, input.moment[iu], input.moment[ju]);
            out.blocks.add(i, j, block);
        }
    }
}
