//! The drag on a held chain: a column of touching beads from the channel's floor upward at a
//! point (x, y), held at rest in the scenario's flow, each bead's drag by the scenario's drag
//! model (`fluid.hydrodynamics`). The chain spans the height when its beads reach the ceiling.

use crate::hydro::DragInput;
use crate::scenario::Scenario;
use glam::DVec3;

/// The drag on each bead of a held column.
#[derive(Clone, Debug, PartialEq)]
pub struct HeldChain {
    /// Name of the drag model.
    pub model: &'static str,
    /// Bead centres, m.
    pub centres: Vec<DVec3>,
    /// Drag on each bead (the force of the fluid on it, the bead at rest), N.
    pub drag: Vec<DVec3>,
}

impl HeldChain {
    /// The drag on the whole chain, N.
    pub fn total(&self) -> DVec3 {
        self.drag.iter().sum()
    }
}

/// The drag on each of `count` touching beads of the mean radius stacked from the floor at
/// (`x`, `y`) (m), held at rest in the flow of `s`.
pub fn held_chain(s: &Scenario, count: usize, x: f64, y: f64) -> HeldChain {
    let species = vec![s.bead_species()];
    let a = species[0].radius_m;
    let floor = -0.5 * s.channel.height_m;
    let centres: Vec<DVec3> = (0..count)
        .map(|k| DVec3::new(x, y, floor + a + 2.0 * a * k as f64))
        .collect();
    let pairs: Vec<(u32, u32)> = (1..count as u32).map(|k| (k - 1, k)).collect();
    let (species_of, radius) = (vec![0; count], vec![a; count]);
    let flow = s.flow();
    let input = DragInput {
        pos: &centres,
        species_of: &species_of,
        species: &species,
        radius: &radius,
        pairs: &pairs,
        last_delta: &[],
        last_dt_s: 0.0,
        flow: &flow,
    };
    let mut model = s.drag_model();
    let mut fluid = Vec::new();
    let mut friction = vec![species[0].friction_n_s_per_m; count];
    model.apply(&input, &mut fluid, &mut friction);
    HeldChain {
        model: model.name(),
        drag: fluid.iter().zip(&friction).map(|(u, z)| *u * *z).collect(),
        centres,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::FlowProfile;
    use crate::hydro::{brinkman::Brinkman, Hydrodynamics};
    use glam::DVec2;

    fn duct(model: Hydrodynamics) -> Scenario {
        let mut s = Scenario::default();
        s.fluid.profile = FlowProfile::Poiseuille;
        s.fluid.hydrodynamics = model;
        s
    }

    #[test]
    fn free_draining_beads_feel_6_pi_eta_a_u_at_their_centres() {
        let s = duct(Hydrodynamics::FreeDraining);
        let chain = held_chain(&s, 10, 0.0, 0.0);
        let flow = s.flow();
        for (p, d) in chain.centres.iter().zip(&chain.drag) {
            assert_eq!(*d, flow.friction(1e-6) * flow.velocity(*p));
        }
        assert!((chain.centres[9].z - 9e-6).abs() < 1e-18);
    }

    #[test]
    fn a_held_spanning_chain_feels_the_posts_drag_shared_by_the_profile() {
        let s = duct(Hydrodynamics::Brinkman);
        let chain = held_chain(&s, 10, 0.0, 0.0);
        let flow = s.flow();
        // Σ drag is the post's drag H·4πηc·Ū∞(0).
        let slit = Brinkman::new(0.015, 20e-6);
        let post =
            slit.post_drag_per_length(1e-6, DVec2::new(0.0, flow.depth_averaged_velocity(0.0)));
        let total = chain.total().y;
        assert!(
            (total - 20e-6 * post.y).abs() < 1e-12 * total,
            "{total} {}",
            post.y
        );
        // The beads at the plates feel the least, the middle ones the most, symmetrically.
        let d: Vec<f64> = chain.drag.iter().map(|v| v.y).collect();
        assert!(d[0] < 0.5 * d[4] && (d[0] - d[9]).abs() < 1e-9 * d[0]);
        // Below the free-draining drag of the same beads in the same flow.
        let free = held_chain(&duct(Hydrodynamics::FreeDraining), 10, 0.0, 0.0)
            .total()
            .y;
        assert!(total < 0.85 * free, "{total} vs free-draining {free}");
        // A chain one bead short of the ceiling is no post: free-draining drag.
        let short = held_chain(&s, 9, 0.0, 0.0);
        let short_free = held_chain(&duct(Hydrodynamics::FreeDraining), 9, 0.0, 0.0);
        assert_eq!(short.drag, short_free.drag);
    }
}
