//! Size capture against affinity capture in a fixed lattice of posts (a measurement, not a
//! test): posts are columns of ten 1 µm beads held in place across the 20 µm channel, in two
//! rows, with `GAP` µm between neighbouring posts' surfaces; cells of a type are released one at
//! a time at a random x across one pitch, 20 µm upstream, and carried by the 460 µm/s flow for
//! 0.4 s. Prints, per cell type, how many were captured (slower than 1 % of the flow over the
//! last 0.05 s, or held by an adhesive bond) with the Wilson 95 % interval.
//!
//!     cargo run --release -p magbeads-core --example lattice_capture -- [GAP_UM] [CELLS]
//!
//! The types: the `ctc` preset (12 µm, its antibody–antigen bonds) and the same cell without
//! antigen; a 6 µm capsule with the `ctc` membrane and bonds, and without.

use glam::DVec3;
use magbeads_core::cell::body::CellBody;
use magbeads_core::dynamics::adhesion::update_bonds;
use magbeads_core::dynamics::forces::External;
use magbeads_core::dynamics::Simulation;
use magbeads_core::scenario::presets::preset;
use magbeads_core::scenario::{CellSpec, InflowSpec, Scenario};
use magbeads_core::traffic::fate::{fate_of, wilson_interval, Fate};
use magbeads_core::traffic::Traffic;
use rand::{Rng, SeedableRng};

/// Centres of the post beads for surface gaps of `gap` (m): columns one pitch apart across the
/// channel, two rows one pitch apart along it, beads at z = −9…9 µm.
fn lattice(gap: f64, half_width: f64) -> Vec<DVec3> {
    let pitch = gap + 2e-6;
    let columns = ((half_width - 1e-6) / pitch).floor() as i32;
    let mut out = Vec::new();
    for row in [0.0, pitch] {
        for col in -columns..=columns {
            for k in 0..10 {
                out.push(DVec3::new(col as f64 * pitch, row, -9e-6 + 2e-6 * k as f64));
            }
        }
    }
    out
}

/// The channel without a magnet, planes at y = −20 µm and one pitch plus 20 µm.
fn scenario(gap: f64) -> Scenario {
    let mut s = Scenario::default();
    s.magnet.sheets.clear();
    s.run.phases.truncate(1);
    s.run.phases[0].inflow = vec![InflowSpec {
        cell_type: "ctc".into(),
        rate_per_s: 0.0,
    }];
    s.run.inflow_y_m = Some(-20e-6);
    s.run.outflow_y_m = Some(gap + 22e-6);
    s.run.capture_hold_s = 0.05;
    s
}

/// The fate of one cell of `kind` released at (`x`, −20 µm, 0) among the held posts.
fn fate(kind: &CellSpec, gap: f64, x: f64) -> Fate {
    let s = scenario(gap);
    let held = magbeads_core::dynamics::species::Species {
        friction_n_s_per_m: 1e3,
        ..s.bead_species()
    };
    let posts = lattice(gap, 0.5 * s.channel.width_m);
    let n = posts.len();
    let mut sim: Simulation = s.simulation_of(vec![held], vec![0; n], posts.clone());
    let forces = (posts.iter().enumerate())
        .map(|(i, p)| (i as u32, -1e3 * sim.flow.velocity(*p)))
        .collect();
    sim.terms.push(Box::new(External { forces }));
    sim.state.traffic_planes_y_m = Some([-20e-6, gap + 22e-6]);
    let body = CellBody::new(
        &kind.model(),
        DVec3::new(x, -20e-6, 0.0),
        DVec3::Y,
        s.fluid.viscosity_pa_s,
    );
    sim.join(&body, &kind.name);
    let traffic = Traffic::of(&s).expect("an inflow stream");
    let end = 0.4;
    while sim.state.time_s < end && sim.state.bodies[0].present() {
        update_bonds(&mut sim, s.seed);
        traffic.update(&mut sim, 1e-12);
        sim.step(end).expect("a step");
    }
    update_bonds(&mut sim, s.seed);
    traffic.finish(&mut sim);
    let (u, hold) = (s.fluid.mean_velocity_m_per_s, s.run.capture_hold_s);
    fate_of(&sim.state.bodies[0], u, hold, sim.state.time_s).fate
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let gap = 1e-6 * args.first().and_then(|a| a.parse().ok()).unwrap_or(16.0);
    let cells: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(10);
    let ctc = preset("ctc").expect("the ctc preset");
    let inert = CellSpec {
        adhesion: None,
        ..ctc.clone()
    };
    let small = |adhesion| CellSpec {
        diameter_m: Some(6e-6),
        nucleus_diameter_m: 3.75e-6,
        adhesion,
        ..ctc.clone()
    };
    let kinds = [
        ("ctc 12 um, antigen", ctc.clone()),
        ("ctc 12 um, no antigen", inert),
        ("6 um, antigen", small(ctc.adhesion)),
        ("6 um, no antigen", small(None)),
    ];
    let pitch = gap + 2e-6;
    println!(
        "posts {:.0} um apart (surface gap {:.0} um), {cells} cells per type",
        pitch * 1e6,
        gap * 1e6
    );
    println!("| cell | captured | of | fraction | 95 % interval |");
    println!("|---|---|---|---|---|");
    for (name, kind) in &kinds {
        // The same release points for every type.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let caught = (0..cells)
            .filter(|_| fate(kind, gap, rng.gen_range(-0.5 * pitch..0.5 * pitch)) == Fate::Captured)
            .count();
        let [lo, hi] = wilson_interval(caught, cells);
        let p = caught as f64 / cells as f64;
        println!("| {name} | {caught} | {cells} | {p:.2} | [{lo:.2}, {hi:.2}] |");
    }
}
