//! The step control of a cell sliding round a post (`dynamics.max_sliding`): a 6 µm capsule
//! carried by the flow grazes a column of held beads; the default control, which lets a node
//! slide past a bead by a twentieth of their distance per step, ends within 2 % of the
//! distance travelled of where tiny fixed steps end.

use super::forces::External;
use super::Simulation;
use crate::cell::body::CellBody;
use crate::scenario::{CellSpec, Scenario, ShapeKind};
use glam::DVec3;

/// The run: no magnet, one post of ten beads at x = y = 0 spanning the channel (held by a
/// friction of 1e3 N·s/m and a force against the flow's drag), and a 6 µm capsule that starts
/// 8 µm upstream, 2 µm off the post's axis; `settings` changed by `tune`. Returns the cell's
/// centre after `duration` (s) and the steps taken.
fn graze(duration: f64, tune: impl Fn(&mut super::DynamicsSettings)) -> (DVec3, u64) {
    let mut s = Scenario::default();
    s.magnet.sheets.clear();
    tune(&mut s.dynamics);
    let held = super::species::Species {
        friction_n_s_per_m: 1e3,
        ..s.bead_species()
    };
    let post: Vec<DVec3> = (0..10)
        .map(|k| DVec3::new(0.0, 0.0, -9e-6 + 2e-6 * k as f64))
        .collect();
    let mut sim: Simulation = s.simulation_of(vec![held], vec![0; post.len()], post.clone());
    let forces = (post.iter().enumerate())
        .map(|(i, p)| (i as u32, -1e3 * sim.flow.velocity(*p)))
        .collect();
    sim.terms.push(Box::new(External { forces }));
    let cell = CellSpec {
        shape: ShapeKind::Sphere,
        diameter_m: Some(6e-6),
        law: crate::cell::model::CellLaw::LinearQuadratic,
        ks_scale: 0.0,
        k1_n_per_m: 2.6e-3,
        spacing_m: 1e-6,
        volume_stiffness_n_per_m2: 5e3,
        ..CellSpec::default()
    };
    let centre = DVec3::new(2e-6, -8e-6, 0.0);
    let body = CellBody::new(&cell.model(), centre, DVec3::Y, s.fluid.viscosity_pa_s);
    sim.join(&body, "cell");
    while sim.state.time_s < duration {
        sim.step(duration).unwrap();
    }
    let nodes = sim.state.species_of.iter().filter(|&&k| k != 0);
    let sum: DVec3 = (sim.state.pos.iter().zip(&sim.state.species_of))
        .filter(|(_, &k)| k != 0)
        .map(|(p, _)| *p)
        .sum();
    (sum / nodes.count() as f64, sim.state.steps)
}

#[test]
fn a_cell_sliding_round_a_post_ends_where_tiny_fixed_steps_end() {
    let duration = 0.04;
    let (adaptive, steps) = graze(duration, |_| {});
    let (strict, strict_steps) = graze(duration, |d| d.max_sliding = 0.01);
    let (fixed, _) = graze(duration, |d| {
        (d.dt_initial_s, d.dt_min_s, d.dt_max_s) = (2e-6, 2e-6, 2e-6);
        d.max_relative_displacement = 1e9;
        d.max_gap_closure = 1e9;
        d.max_sliding = 1e9;
        d.max_deviation = 1e9;
        d.max_displacement_m = 1e9;
        d.max_overlap = 1e9;
    });
    let (e_adaptive, e_strict) = ((adaptive - fixed).length(), (strict - fixed).length());
    println!(
        "cell centre after {duration} s: fixed {fixed:?}; default control {steps} steps, off \
         by {e_adaptive:.3e} m; max_sliding 0.01 {strict_steps} steps, off by {e_strict:.3e} m"
    );
    // Measured: the cell travels 16.7 µm and is pushed 2.1 µm aside; the default control is
    // off by 0.20 µm (max_sliding 0.02: 0.14 µm in 478 steps, 0.01: 0.065 µm in 888).
    assert!(fixed.y > 8e-6, "the cell passed the post: {fixed:?}");
    assert!(
        fixed.x > 3.5e-6,
        "the post pushed the cell aside: {fixed:?}"
    );
    assert!(e_adaptive < 0.3e-6, "{e_adaptive}");
    assert!(e_strict < e_adaptive, "{e_strict} vs {e_adaptive}");
    assert!(steps * 2 < strict_steps, "{steps} vs {strict_steps}");
}
