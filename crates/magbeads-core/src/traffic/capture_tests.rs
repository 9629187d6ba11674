//! Size capture by a fixed square lattice of posts: each post a column of ten 1 µm beads
//! spanning the 20 µm channel, posts 10 µm apart (8 µm gaps between their surfaces) in two
//! rows. A stiff cell larger than every gap stops at the first row and is judged captured; a
//! smaller one, and a soft one of the large one's size, pass. With posts of held beads instead
//! of obstacles, the small cell that grazes a post passes, and is caught when its membrane
//! binds to the beads.

use super::fate::{fate_of, Fate};
use super::Traffic;
use crate::cell::body::CellBody;
use crate::dynamics::adhesion::{update_bonds, AdhesionSpec};
use crate::dynamics::forces::{External, Obstacles};
use crate::dynamics::{Simulation, Stepping};
use crate::scenario::{CellSpec, InflowSpec, Scenario, ShapeKind};
use glam::DVec3;

/// Centres of the lattice's post beads: columns at x = −20…20 µm every 10 µm, rows at
/// y = 0 and 10 µm, beads at z = −9…9 µm.
fn lattice() -> Vec<DVec3> {
    let mut out = Vec::new();
    for row in [0.0, 10e-6] {
        for col in -2..=2 {
            for k in 0..10 {
                out.push(DVec3::new(col as f64 * 10e-6, row, -9e-6 + 2e-6 * k as f64));
            }
        }
    }
    out
}

/// A scenario with no magnet, the lattice's planes (in at y = −20 µm, out at 30 µm) and a
/// stream of rate 0 (traffic on, no arrivals of its own).
fn scenario() -> Scenario {
    let mut s = Scenario::default();
    s.magnet.sheets.clear();
    s.run.phases.truncate(1);
    s.run.phases[0].inflow = vec![InflowSpec {
        cell_type: "ctc".into(),
        rate_per_s: 0.0,
    }];
    s.run.inflow_y_m = Some(-20e-6);
    s.run.outflow_y_m = Some(30e-6);
    s.run.capture_hold_s = 0.05;
    s
}

/// The fate of one cell of `kind` that joins at (5 µm, −20 µm, 0) — the middle of a gap —
/// carried through the lattice for `duration` (s).
fn fate_through_lattice(kind: &CellSpec, duration: f64) -> Fate {
    let s = scenario();
    let mut sim: Simulation = s.simulation_of(vec![s.bead_species()], Vec::new(), Vec::new());
    sim.terms.push(Box::new(Obstacles {
        centres: lattice(),
        radius_m: 1e-6,
        stiffness_n_per_m: s.dynamics.contact_stiffness_n_per_m,
        ..Obstacles::default()
    }));
    sim.state.traffic_planes_y_m = Some([-20e-6, 30e-6]);
    let centre = DVec3::new(5e-6, -20e-6, 0.0);
    let body = CellBody::new(&kind.model(), centre, DVec3::Y, s.fluid.viscosity_pa_s);
    sim.join(&body, &kind.name);
    let traffic = Traffic::of(&s).expect("an inflow stream");
    while sim.state.time_s < duration && sim.state.bodies[0].present() {
        traffic.update(&mut sim, 1e-12);
        sim.step(duration).unwrap();
    }
    traffic.finish(&mut sim);
    let u = s.fluid.mean_velocity_m_per_s;
    fate_of(
        &sim.state.bodies[0],
        u,
        s.run.capture_hold_s,
        sim.state.time_s,
    )
    .fate
}

/// A spherical capsule of `diameter` (m) at 1 µm spacing with linear springs `k1` (N/m) and
/// the volume constraint `k_v` (N/m²).
fn sphere(name: &str, diameter: f64, k1: f64, k_v: f64) -> CellSpec {
    CellSpec {
        name: name.into(),
        shape: ShapeKind::Sphere,
        diameter_m: Some(diameter),
        law: crate::cell::model::CellLaw::LinearQuadratic,
        ks_scale: 0.0,
        k1_n_per_m: k1,
        spacing_m: 1e-6,
        volume_stiffness_n_per_m2: k_v,
        ..CellSpec::default()
    }
}

#[test]
fn a_stiff_cell_larger_than_the_gaps_is_caught_and_a_smaller_or_softer_one_passes() {
    // The ctc preset's membrane (E = 500 Pa) without its nucleus, 12 µm: held at the first
    // row. Measured: the same cell with k₁ = 1e-3 N/m (E ≈ 190 Pa) squeezes through the 8 µm
    // gaps with its volume held as well as without; k₁ = 3e-4 N/m without it here.
    let big = sphere("big", 12e-6, 2.6e-3, 5e3);
    assert_eq!(fate_through_lattice(&big, 0.4), Fate::Captured);
    let small = sphere("small", 6e-6, 2.6e-3, 5e3);
    assert_eq!(fate_through_lattice(&small, 0.4), Fate::Passed);
    let soft = sphere("soft", 12e-6, 3e-4, 0.0);
    assert_eq!(fate_through_lattice(&soft, 0.4), Fate::Passed);
}

/// The fate of one cell of `kind` that joins at (`x`, −20 µm, 0) and the bonds it holds at the
/// end, carried for `duration` (s) through the lattice made of beads held in place (a friction
/// of 1e3 N·s/m and a force against the flow's drag at their centres).
fn fate_among_held_beads(kind: &CellSpec, x: f64, duration: f64) -> (Fate, u32) {
    let sim = run_among_held_beads(kind, x, duration, Stepping::Global);
    let record = &sim.state.bodies[0];
    (fate_at_end(&sim, record), record.bonds)
}

/// The fate of the cell of `record` at the end of `sim`, by the criteria of [`scenario`].
fn fate_at_end(sim: &Simulation, record: &crate::dynamics::bodies::BodyRecord) -> Fate {
    let s = scenario();
    let (u, hold) = (s.fluid.mean_velocity_m_per_s, s.run.capture_hold_s);
    fate_of(record, u, hold, sim.state.time_s).fate
}

/// The simulation of [`fate_among_held_beads`] at its end, stepped by `stepping`.
fn run_among_held_beads(kind: &CellSpec, x: f64, duration: f64, stepping: Stepping) -> Simulation {
    let mut s = scenario();
    s.dynamics.stepping = stepping;
    let held = crate::dynamics::species::Species {
        friction_n_s_per_m: 1e3,
        ..s.bead_species()
    };
    let posts = lattice();
    let mut sim: Simulation = s.simulation_of(vec![held], vec![0; posts.len()], posts.clone());
    let forces = (posts.iter().enumerate())
        .map(|(i, p)| (i as u32, -1e3 * sim.flow.velocity(*p)))
        .collect();
    sim.terms.push(Box::new(External { forces }));
    sim.state.traffic_planes_y_m = Some([-20e-6, 30e-6]);
    let centre = DVec3::new(x, -20e-6, 0.0);
    let body = CellBody::new(&kind.model(), centre, DVec3::Y, s.fluid.viscosity_pa_s);
    sim.join(&body, &kind.name);
    let traffic = Traffic::of(&s).expect("an inflow stream");
    while sim.state.time_s < duration && sim.state.bodies[0].present() {
        update_bonds(&mut sim, s.seed);
        traffic.update(&mut sim, 1e-12);
        sim.step(duration).unwrap();
    }
    update_bonds(&mut sim, s.seed);
    traffic.finish(&mut sim);
    sim
}

/// The 6 µm capsule of the grazing tests, and the same with bonds that form at 1000/s within
/// 0.2 µm and hardly break (k_off 1e-3/s, F_β 100 pN).
fn grazing_cells() -> (CellSpec, CellSpec) {
    let small = sphere("small", 6e-6, 2.6e-3, 5e3);
    let sticky = CellSpec {
        adhesion: Some(AdhesionSpec {
            on_rate_per_s: 1e3,
            reach_m: 0.2e-6,
            bond_stiffness_n_per_m: 1e-3,
            rest_length_m: 20e-9,
            off_rate_per_s: 1e-3,
            bell_force_n: 100e-12,
        }),
        name: "sticky".into(),
        ..small.clone()
    };
    (small, sticky)
}

#[test]
fn a_small_cell_that_grazes_a_post_passes_and_is_caught_when_it_binds_to_the_beads() {
    // The 6 µm cell 2 µm off a post's axis: it slides round the post and through the 8 µm
    // gap. With bonds that form at 1000/s within 0.2 µm and hardly break (k_off 1e-3/s,
    // F_β 100 pN) it stays on the post.
    let (small, sticky) = grazing_cells();
    let (fate, bonds) = fate_among_held_beads(&small, 2e-6, 0.4);
    assert_eq!((fate, bonds), (Fate::Passed, 0));
    let (fate, bonds) = fate_among_held_beads(&sticky, 2e-6, 0.4);
    assert_eq!(fate, Fate::Captured);
    assert!(bonds > 0, "held by bonds at the end");
}

#[test]
fn multi_rate_stepping_carries_a_cell_past_the_posts_as_the_global_step_does() {
    // The grazing cell of the test above, and the same with bonds, in one global step and in
    // multi-rate steps (the cell and the beads it touches in inner steps).
    let (small, sticky) = grazing_cells();
    for kind in [small, sticky] {
        let global = run_among_held_beads(&kind, 2e-6, 0.4, Stepping::Global);
        let multi = run_among_held_beads(&kind, 2e-6, 0.4, Stepping::MultiRate);
        let (g, m) = (&global.state.bodies[0], &multi.state.bodies[0]);
        let end = |b: &crate::dynamics::bodies::BodyRecord| {
            let p = b.track.last().expect("a track");
            DVec3::new(p[1], p[2], p[3])
        };
        println!(
            "{}: global {} steps ({} rejected), left {:?}, ends at {:?}, {} contacts, {} bonds; \
             multi-rate {} outer ({} rejected, {} with clusters) + {} inner, left {:?}, ends at {:?}, \
             {} contacts, {} bonds",
            kind.name,
            global.state.steps,
            global.state.rejected,
            g.left_s,
            end(g),
            g.contact.episodes,
            g.bonds,
            multi.state.steps,
            multi.state.rejected,
            multi.state.multi_rate_steps,
            multi.state.inner_steps,
            m.left_s,
            end(m),
            m.contact.episodes,
            m.bonds
        );
        assert_eq!(
            fate_at_end(&global, g),
            fate_at_end(&multi, m),
            "{}",
            kind.name
        );
        assert!(multi.state.multi_rate_steps > 0 && multi.state.inner_steps > 0);
        assert!(multi.state.steps < global.state.steps / 2);
        match (g.left_s, m.left_s) {
            // Measured for the small cell: 0.1190 s global, 0.1157 s multi-rate; the global
            // step at half and a quarter of `max_relative_displacement`: 0.1175, 0.1176 s.
            (Some(a), Some(b)) => assert!((a - b).abs() < 0.04 * a, "left at {a} s and {b} s"),
            (None, None) => {
                let apart = (end(g) - end(m)).length();
                assert!(apart < 1e-6, "the cells end {apart:e} m apart");
            }
            other => panic!("one cell left, the other did not: {other:?}"),
        }
    }
}
