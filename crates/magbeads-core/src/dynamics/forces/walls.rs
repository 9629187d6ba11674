//! Bead–wall contacts: a linear spring normal to each channel wall a bead overlaps, with its
//! optional Coulomb friction (a tangential spring, `friction.rs`).

use super::{ForceInput, ForceOutput, ForceTerm};
use crate::dynamics::friction;

/// Wall contact forces and their diagonal Jacobian blocks, N and N/m.
#[derive(Clone, Copy, Debug, Default)]
pub struct WallContacts;

impl ForceTerm for WallContacts {
    fn name(&self) -> &'static str {
        "walls"
    }

    fn add(&mut self, input: &ForceInput<'_>, out: &mut ForceOutput<'_>) {
        let mu = input.settings.friction_coefficient;
        for (i, &p) in input.pos.iter().enumerate() {
            let (k, a) = (input.stiffness[i], input.radius[i]);
            let (mut fw, mut jw) = input.walls.force(k, a, p);
            if mu > 0.0 {
                for (w, normal, overlap) in input.walls.contacts(a, p) {
                    let key = (input.ids[i], friction::WALL_KEY + w);
                    let s0 = friction::spring_of(input.springs, key);
                    let c = friction::Contact::new(i, None, i, key, normal, s0, k * overlap, k, mu);
                    fw += c.force();
                    if !c.sliding {
                        jw += friction::tangential_block(k, normal);
                    }
                    out.contacts.push(c);
                }
            }
            out.force[i] += fw;
            out.diagonal[i] += jw;
        }
    }
}
