//! Bead–bead contacts: a linear repulsive spring between overlapping beads, with its optional
//! Coulomb friction (a tangential spring, `friction.rs`).

use super::{ForceInput, ForceOutput, ForceTerm};
use crate::dynamics::species::pair_stiffness;
use crate::dynamics::{friction, near};

/// Contact forces of overlapping pairs and their Jacobian blocks, N and N/m.
#[derive(Clone, Copy, Debug, Default)]
pub struct Contacts;

impl ForceTerm for Contacts {
    fn name(&self) -> &'static str {
        "contacts"
    }

    fn add(&mut self, input: &ForceInput<'_>, out: &mut ForceOutput<'_>) {
        let mu = input.settings.friction_coefficient;
        for &(i, j) in input.pairs {
            let (iu, ju) = (i as usize, j as usize);
            let r = input.pos[iu] - input.pos[ju];
            let d2 = r.length_squared();
            let contact = input.radius[iu] + input.radius[ju];
            if d2 >= contact * contact {
                continue;
            }
            let k = pair_stiffness(input.stiffness[iu], input.stiffness[ju]);
            let f = near::contact_force(k, r, contact);
            out.force[iu] += f;
            out.force[ju] -= f;
            out.blocks.add(i, j, near::contact_block(k, r));
            if mu > 0.0 {
                let (normal, key) = (r / d2.sqrt(), (input.ids[iu], input.ids[ju]));
                let s0 = friction::spring_of(input.springs, key);
                // The block index is set when the Jacobian is assembled.
                let c = friction::Contact::new(iu, Some(ju), 0, key, normal, s0, f.length(), k, mu);
                out.force[iu] += c.force();
                out.force[ju] -= c.force();
                if !c.sliding {
                    out.blocks
                        .add_unprojected(i, j, friction::tangential_block(k, normal));
                }
                out.contacts.push(c);
            }
        }
    }
}
