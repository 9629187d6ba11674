//! The drag on a held chain: a column of touching beads from the channel's floor upward at a
//! point (x, y), held at rest in the scenario's flow, each bead's drag by the scenario's drag
//! model (`fluid.hydrodynamics`). The chain spans the height when its beads reach the ceiling.
//!
//! Its equilibrium along the channel, y0: where the magnet's gradient force on the chain (its
//! beads' moments by mutual induction in the magnet's and the bias' field; the chain's own
//! dipolar forces cancel in the sum) balances that drag — a single chain of the array, as
//! [`crate::study::equilibrium`] is a single bead.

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
    let species = s.bead_species();
    let centres = column(s, species.radius_m, count, x, y);
    let pairs: Vec<(u32, u32)> = (1..count as u32).map(|k| (k - 1, k)).collect();
    let (bead, radius) = (vec![true; count], vec![species.radius_m; count]);
    let flow = s.flow();
    let input = DragInput {
        pos: &centres,
        bead: &bead,
        radius: &radius,
        pairs: &pairs,
        last_delta: &[],
        last_dt_s: 0.0,
        flow: &flow,
    };
    let mut model = s.drag_model();
    let mut friction = vec![species.friction_n_s_per_m; count];
    HeldChain {
        model: model.name(),
        drag: model.held_drag(&input, &mut friction),
        centres,
    }
}

/// The column of `count` touching beads of radius `a` (m) from the floor of `s` at (x, y).
fn column(s: &Scenario, a: f64, count: usize, x: f64, y: f64) -> Vec<DVec3> {
    let floor = -0.5 * s.channel.height_m;
    (0..count)
        .map(|k| DVec3::new(x, y, floor + a + 2.0 * a * k as f64))
        .collect()
}

/// The magnet's gradient force (N) on the column of `count` beads at (`x`, `y`) (m) with the
/// bias `bias_t` (T) added to the magnet of `s`, the moments by the scenario's mutual induction.
pub fn magnetic_force(
    s: &Scenario,
    count: usize,
    x: f64,
    y: f64,
    bias_t: DVec3,
) -> Result<DVec3, crate::dynamics::DynamicsError> {
    let bead = s.bead_species();
    let pos = column(s, bead.radius_m, count, x, y);
    let mut sim = s.simulation_of(vec![bead], vec![0; count], pos);
    sim.magnet = s.magnet().with_bias(bias_t);
    sim.evaluate()?;
    Ok(sim.force_of_terms(|term| term == "gradient").iter().sum())
}

/// The chain's equilibrium: the first y (m) downstream of y = 0 where the drag on the held
/// column equals the magnet's pull back, found on a 50 µm grid out to the magnet's end and
/// refined by bisection to 1 nm; `None` when the drag wins everywhere (washed out).
pub fn equilibrium_y(
    s: &Scenario,
    count: usize,
    x: f64,
    bias_t: DVec3,
) -> Result<Option<f64>, crate::dynamics::DynamicsError> {
    let balance = |y: f64| -> Result<f64, crate::dynamics::DynamicsError> {
        Ok(held_chain(s, count, x, y).total().y + magnetic_force(s, count, x, y, bias_t)?.y)
    };
    let end = s
        .magnet
        .sheets
        .iter()
        .map(|sh| 0.5 * sh.size_m[1])
        .fold(0.0, f64::max);
    let step = 50e-6;
    let mut lo = 0.0;
    while lo + step < end {
        let hi = lo + step;
        if balance(hi)? < 0.0 {
            let (mut a, mut b) = (lo, hi);
            while b - a > 1e-9 {
                let m = 0.5 * (a + b);
                if balance(m)? < 0.0 {
                    b = m;
                } else {
                    a = m;
                }
            }
            return Ok(Some(0.5 * (a + b)));
        }
        lo = hi;
    }
    Ok(None)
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

    #[test]
    fn without_mutual_induction_the_pull_is_the_sum_of_single_beads_pulls() {
        let mut s = Scenario::default();
        s.induction.enabled = false;
        let (y, bias) = (1.5e-3, DVec3::new(0.0, 0.0, 0.3));
        let pull = magnetic_force(&s, 10, 2e-6, y, bias).unwrap();
        let magnet = s.magnet().with_bias(bias);
        let law = s.moment_law();
        let by_hand: DVec3 = (0..10)
            .map(|k| {
                let f = magnet
                    .field(DVec3::new(2e-6, y, -9e-6 + 2e-6 * k as f64))
                    .unwrap();
                f.gradient_force(law.moment(f.b))
            })
            .sum();
        assert!(
            (pull - by_hand).length() < 1e-9 * by_hand.length(),
            "{pull} {by_hand}"
        );
        // Mutual induction along the field strengthens the chain's moments and its pull.
        s.induction.enabled = true;
        let induced = magnetic_force(&s, 10, 2e-6, y, bias).unwrap();
        assert!(induced.y < by_hand.y && by_hand.y < 0.0);
    }

    #[test]
    fn less_drag_holds_the_chain_further_upstream() {
        let y0 = |profile, model| {
            let mut s = duct(model);
            s.fluid.profile = profile;
            equilibrium_y(&s, 10, 0.0, DVec3::ZERO).unwrap().unwrap()
        };
        let plug = y0(FlowProfile::Uniform, Hydrodynamics::FreeDraining);
        let duct_free = y0(FlowProfile::Poiseuille, Hydrodynamics::FreeDraining);
        let brinkman = y0(FlowProfile::Poiseuille, Hydrodynamics::Brinkman);
        // The duct's centre flows 1.29× faster than the plug: more drag, further downstream;
        // the post's drag is 30 % below the free-draining beads': further upstream.
        assert!(
            brinkman < duct_free && plug < duct_free,
            "{plug} {duct_free} {brinkman}"
        );
        let s = duct(Hydrodynamics::Brinkman);
        let at = held_chain(&s, 10, 0.0, brinkman).total().y;
        let pull = magnetic_force(&s, 10, 0.0, brinkman, DVec3::ZERO)
            .unwrap()
            .y;
        assert!((at + pull).abs() < 1e-3 * at, "{at} {pull}");
    }
}
