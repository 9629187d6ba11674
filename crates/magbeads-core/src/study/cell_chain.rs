//! A red blood cell carried by the flow onto a chain of beads (the paper's "cell chain
//! interaction"): a chain of beads along z spanning the channel height on the channel axis at the
//! scenario's single-bead equilibrium position y0, and one cell released upstream, disc normal
//! along the flow by default. With a fixed chain the beads are spheres held in place and the
//! force of the cell on each is recorded; with a free chain they are ordinary beads held by the
//! magnet and their neighbours, and the force is the contact force of the cell's nodes on them.
//! The cell is the triangulated Evans–Fung mesh of the stretch test with its bonds; its nodes touch
//! beads and walls through the ordinary contacts (not each other: their bonds hold them apart).

use super::equilibrium;
use crate::cell::body::CellBody;
use crate::cell::model::CellModel;
use crate::dynamics::forces::{standard_terms, ForceTerm, Obstacles};
use crate::dynamics::near;
use crate::dynamics::particles::Particles;
use crate::dynamics::species::pair_stiffness;
use crate::dynamics::{DynamicsError, Simulation};
use crate::scenario::Scenario;
use glam::DVec3;

/// How the chain is held.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ChainHold {
    /// Beads fixed in space (the paper's set-up).
    Fixed,
    /// Beads held only by the magnet and their neighbours.
    Free,
}

/// The set-up.
#[derive(Clone, Debug, PartialEq)]
pub struct CellChainSetup {
    /// The cell (shape, mesh, spring law and constants, membrane terms, drag, node stiffness).
    pub cell: CellModel,
    /// How the chain is held.
    pub hold: ChainHold,
    /// Beads in the chain.
    pub chain_beads: usize,
    /// Release distance of the cell's centre upstream of the chain, m.
    pub upstream_m: f64,
    /// Offset of the cell's centre across the channel (x), m: a head-on cell on the axis meets
    /// the chain symmetrically and may rest there; the offset decides the side it passes.
    pub offset_x_m: f64,
    /// Unit normal of the disc plane at release.
    pub normal: DVec3,
    /// Simulated time, s (the run ends earlier once the cell has passed the chain).
    pub duration_s: f64,
    /// Time between recorded samples, s.
    pub sample_interval_s: f64,
}

impl Default for CellChainSetup {
    fn default() -> Self {
        CellChainSetup {
            cell: CellModel::default(),
            hold: ChainHold::Fixed,
            chain_beads: 10,
            upstream_m: 20e-6,
            offset_x_m: 1e-6,
            normal: DVec3::Y,
            duration_s: 0.3,
            sample_interval_s: 1e-4,
        }
    }
}

/// One recorded instant.
#[derive(Clone, Debug, PartialEq)]
pub struct CellSample {
    /// Time, s.
    pub time_s: f64,
    /// Force of the cell on each chain bead, N.
    pub force_n: Vec<DVec3>,
    /// Mean of the node positions, m.
    pub centre_m: DVec3,
    /// Extent of the nodes along the flow (y), m.
    pub axial_m: f64,
    /// Extent of the nodes across the channel (x), m.
    pub transverse_m: f64,
    /// Nodes touching a chain bead.
    pub contacts: usize,
    /// Largest displacement of a chain bead from its start, m (zero for a fixed chain).
    pub chain_shift_m: f64,
    /// Mean velocity of the nodes over the last step (its displacement over its duration), m/s.
    pub cell_velocity_m_per_s: DVec3,
    /// The drag balance of the cell over the last step: Σ ζ_n (u − v_n) over its nodes with
    /// the step's velocities, N — the net force the cell puts on what holds it (chain and
    /// walls), free of the contact springs' stiffness.
    pub drag_balance_n: DVec3,
}

/// The outcome.
#[derive(Clone, Debug, PartialEq)]
pub struct CellChainResult {
    /// The samples, in time order.
    pub samples: Vec<CellSample>,
    /// Position of the chain (the single-bead y0), m.
    pub chain_y_m: f64,
    /// Drag on one bead at rest in the flow, N.
    pub bead_drag_n: f64,
    /// Largest gradient force on one bead along the channel axis, N.
    pub peak_gradient_n: f64,
    /// Friction of one node, N·s/m, and of the whole cell (their sum), N·s/m.
    pub node_friction_n_s_per_m: f64,
    /// Whether every node ended downstream of the chain.
    pub passed: bool,
    /// Chain beads with no other chain bead within 2.1 radii at the end (free chain).
    pub beads_off_chain: usize,
    /// Positions at the end: the chain beads, then the cell's nodes, m.
    pub final_positions_m: Vec<DVec3>,
    /// The cell's bonds as pairs of indices into those positions.
    pub edges: Vec<(u32, u32)>,
}

/// The particles and terms of the set-up: simulation, node offset, chain bead positions, the
/// index of the fixed chain's obstacle term among the simulation's terms (if any), the chain y.
struct Built {
    sim: Simulation,
    first_node: usize,
    chain: Vec<DVec3>,
    obstacles: Option<usize>,
    chain_y: f64,
    node_friction: f64,
    bead_drag: f64,
    peak_gradient: f64,
    edges: Vec<(u32, u32)>,
}

/// Why the set-up cannot run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CellChainError {
    /// A single bead of the scenario has no equilibrium position.
    #[error(
        "a single bead of the scenario is washed out (no equilibrium position): no chain to place"
    )]
    WashedOut,
    /// The field could not be evaluated.
    #[error(transparent)]
    Field(#[from] crate::field::FieldError),
    /// The cell does not fit the channel at its release point.
    #[error("the cell at its release point overlaps a wall or the chain: {0}")]
    Overlap(String),
    /// The dynamics failed.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
}

/// The set-up built: the equilibrium position of the chain, the chain, the cell released
/// clear of walls and chain, and the simulation of both.
fn build(s: &Scenario, setup: &CellChainSetup) -> Result<Built, CellChainError> {
    let chi = s.beads.susceptibility;
    let bias = s.magnet.bias_t[2];
    let eq = equilibrium::solve(s, chi, bias)?;
    let chain_y = eq.y0_m.ok_or(CellChainError::WashedOut)?;
    let peak_gradient = eq
        .curve
        .gradient_force_n
        .iter()
        .fold(0.0f64, |m, f| m.max(f.abs()));
    let bead_drag = eq.curve.drag_n.first().copied().unwrap_or(0.0).abs();
    let chain = chain_at(s, setup.chain_beads, chain_y)?;
    let centre = DVec3::new(setup.offset_x_m, chain_y - setup.upstream_m, 0.0);
    let body = CellBody::new(&setup.cell, centre, setup.normal, s.fluid.viscosity_pa_s);
    check_release(s, &body, &chain)?;
    let (sim, first_node, obstacles) = simulation_of(s, setup.hold, &body, &chain);
    let n_chain = setup.chain_beads as u32;
    Ok(Built {
        sim,
        first_node,
        chain,
        obstacles,
        chain_y,
        node_friction: body.species.friction_n_s_per_m,
        bead_drag,
        peak_gradient,
        edges: body
            .bonds
            .iter()
            .map(|b| (b.a + n_chain, b.b + n_chain))
            .collect(),
    })
}

/// `n_chain` beads touching each other along z at y = `chain_y` (m), centred in the height,
/// m; an error if they do not fit it.
fn chain_at(s: &Scenario, n_chain: usize, chain_y: f64) -> Result<Vec<DVec3>, CellChainError> {
    let a = s.beads.radius_m.mean_m();
    let h = 0.5 * s.channel.height_m;
    if n_chain as f64 * 2.0 * a > 2.0 * h * (1.0 + 1e-9) {
        return Err(CellChainError::Overlap(format!(
            "{n_chain} beads of radius {a:e} m do not fit the channel height"
        )));
    }
    Ok((0..n_chain)
        .map(|k| DVec3::new(0.0, chain_y, (2 * k) as f64 * a - (n_chain - 1) as f64 * a))
        .collect())
}

/// The cell's nodes clear of the walls and of the chain.
fn check_release(s: &Scenario, body: &CellBody, chain: &[DVec3]) -> Result<(), CellChainError> {
    let a = s.beads.radius_m.mean_m();
    let r_node = body.species.radius_m;
    let walls = s.walls();
    if let Some(p) = body.nodes.iter().find(|p| walls.overlap(r_node, **p) > 0.0) {
        return Err(CellChainError::Overlap(format!(
            "a node at {:?} m lies in a wall",
            p.to_array()
        )));
    }
    if let Some(p) = body
        .nodes
        .iter()
        .find(|p| chain.iter().any(|c| (**p - *c).length() < a + r_node))
    {
        return Err(CellChainError::Overlap(format!(
            "a node at {:?} m touches the chain (release the cell farther upstream)",
            p.to_array()
        )));
    }
    Ok(())
}

/// The simulation of the cell and the chain: the chain's beads as particles when `hold` is
/// free, else as fixed obstacles (their term's index returned); the index of the first node.
fn simulation_of(
    s: &Scenario,
    hold: ChainHold,
    body: &CellBody,
    chain: &[DVec3],
) -> (Simulation, usize, Option<usize>) {
    let free = hold == ChainHold::Free;
    let mut particles = Particles::default();
    let bead = particles.add_species(s.bead_species());
    if free {
        particles.add(bead, chain.iter().copied());
    }
    let first_node = particles.add_body(body) as usize;
    let mut terms: Vec<Box<dyn ForceTerm>> = standard_terms();
    terms.extend(particles.body_terms());
    let mut sim = Simulation::new(
        s.magnet().with_bias(DVec3::from_array(s.magnet.bias_t)),
        s.flow(),
        s.walls(),
        0.5 * s.channel.length_m,
        particles.species,
        particles.species_of,
        s.dipoles.clone(),
        s.induction,
        s.dynamics.clone(),
        particles.pos,
    );
    let obstacles = if free {
        None
    } else {
        terms.push(Box::new(Obstacles {
            centres: chain.to_vec(),
            radius_m: s.beads.radius_m.mean_m(),
            stiffness_n_per_m: s.dynamics.contact_stiffness_n_per_m,
            ..Obstacles::default()
        }));
        Some(terms.len() - 1)
    };
    sim.terms = terms;
    (sim, first_node, obstacles)
}

impl CellChainSetup {
    /// Checks the set-up's own numbers against scenario `s`: a unit normal, positive times,
    /// stiffness and distances, a release point inside the channel, at most 10 s and 1e6
    /// samples, an offset inside the width. The error names the field (`upstream_m`, …) and
    /// says what is wrong.
    pub fn check_options(&self, s: &Scenario) -> Result<(), (String, String)> {
        let fail = |field: &str, msg: String| Err((field.to_string(), msg));
        if (self.normal.length() - 1.0).abs() > 1e-6 {
            return fail(
                "normal",
                format!("must be a unit vector, got length {}", self.normal.length()),
            );
        }
        for (field, v) in [
            ("node_stiffness", self.cell.node_stiffness_n_per_m),
            ("duration_s", self.duration_s),
            ("sample_interval_s", self.sample_interval_s),
            ("upstream_m", self.upstream_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return fail(field, format!("must be a finite number > 0, got {v}"));
            }
        }
        let half_length = 0.5 * s.channel.length_m;
        if self.upstream_m >= half_length {
            return fail("upstream_m", format!("the release point must lie inside the channel: less than its half-length {half_length} m, got {}", self.upstream_m));
        }
        if self.duration_s > 10.0 {
            return fail(
                "duration_s",
                format!("at most 10 s, got {}", self.duration_s),
            );
        }
        if self.duration_s / self.sample_interval_s > 1e6 {
            return fail(
                "sample_interval_s",
                format!(
                    "at most 1e6 samples, so at least duration_s / 1e6 = {} s, got {}",
                    self.duration_s / 1e6,
                    self.sample_interval_s
                ),
            );
        }
        if !self.offset_x_m.is_finite() || self.offset_x_m.abs() > 0.5 * s.channel.width_m {
            return fail("offset_x_m", "must lie inside the channel width".into());
        }
        Ok(())
    }
}

/// Checks that the set-up can start (a chain position, the cell clear of walls and chain)
/// without running it.
pub fn check(s: &Scenario, setup: &CellChainSetup) -> Result<(), CellChainError> {
    build(s, setup).map(|_| ())
}

/// The chain beads (fixed or moving), then the nodes, m.
fn positions(b: &Built) -> Vec<DVec3> {
    let nodes = &b.sim.state.pos[b.first_node..];
    let chain = if b.first_node > 0 {
        &b.sim.state.pos[..b.first_node]
    } else {
        &b.chain[..]
    };
    chain.iter().chain(nodes).copied().collect()
}

/// The sample of the evaluated state of `b`.
fn sample(b: &Built, s: &Scenario) -> CellSample {
    let sim = &b.sim;
    let nodes = &sim.state.pos[b.first_node..];
    let n = nodes.len() as f64;
    let centre = nodes.iter().copied().sum::<DVec3>() / n;
    let extent = |axis: usize| {
        let (lo, hi) = nodes
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                (l.min(p[axis]), h.max(p[axis]))
            });
        hi - lo
    };
    let held = b.obstacles.and_then(|k| sim.terms[k].reaction());
    let (force, contacts, shift) = match held {
        Some(r) => (r.force_n.clone(), r.touching, 0.0),
        None => {
            let a = s.beads.radius_m.mean_m();
            let k_node = sim.species[1].contact_stiffness_n_per_m;
            let k = pair_stiffness(sim.species[0].contact_stiffness_n_per_m, k_node);
            let r_node = sim.species[1].radius_m;
            let mut force = vec![DVec3::ZERO; b.first_node];
            let mut contacts = 0;
            for p in nodes {
                let mut touched = false;
                for (c, f) in force.iter_mut().enumerate() {
                    let r = sim.state.pos[c] - *p;
                    if r.length() < a + r_node {
                        *f += near::contact_force(k, r, a + r_node);
                        touched = true;
                    }
                }
                contacts += usize::from(touched);
            }
            let shift = (0..b.first_node)
                .map(|c| (sim.state.pos[c] - b.chain[c]).length())
                .fold(0.0, f64::max);
            (force, contacts, shift)
        }
    };
    let st = &sim.state;
    let (mut step_velocity, mut drag_balance) = (DVec3::ZERO, DVec3::ZERO);
    if st.last_delta.len() == st.pos.len() && st.last_delta_dt_s > 0.0 {
        let zeta = sim.species[1].friction_n_s_per_m;
        for i in b.first_node..st.pos.len() {
            let v = st.last_delta[i] / st.last_delta_dt_s;
            step_velocity += v;
            drag_balance += zeta * (sim.flow.velocity(st.pos[i]) - v);
        }
    }
    CellSample {
        time_s: sim.state.time_s,
        force_n: force,
        centre_m: centre,
        axial_m: extent(1),
        transverse_m: extent(0),
        contacts,
        chain_shift_m: shift,
        cell_velocity_m_per_s: step_velocity / n,
        drag_balance_n: drag_balance,
    }
}

/// Runs the set-up: samples every `sample_interval_s` until `duration_s` or until the whole
/// cell is downstream of the chain (then one more millisecond); `progress` gets each sample and
/// the positions of the chain beads and the nodes, m.
pub fn run(
    s: &Scenario,
    setup: &CellChainSetup,
    mut progress: impl FnMut(&CellSample, &[DVec3]),
) -> Result<CellChainResult, CellChainError> {
    let mut b = build(s, setup)?;
    let a = s.beads.radius_m.mean_m();
    let mut samples = Vec::new();
    let mut passed_at: Option<f64> = None;
    let mut k = 0u64;
    loop {
        b.sim.evaluate()?;
        let smp = sample(&b, s);
        progress(&smp, &positions(&b));
        let t = smp.time_s;
        let chain_y = b.chain_y;
        let behind = b.sim.state.pos[b.first_node..]
            .iter()
            .all(|p| p.y > chain_y + a);
        samples.push(smp);
        if behind && passed_at.is_none() {
            passed_at = Some(t);
        }
        let done = passed_at.is_some_and(|t0| t >= t0 + 1e-3);
        if t >= setup.duration_s * (1.0 - 1e-12) || done {
            break;
        }
        k += 1;
        let next = (k as f64 * setup.sample_interval_s).min(setup.duration_s);
        while b.sim.state.time_s < next * (1.0 - 1e-12) {
            b.sim.step(next)?;
        }
    }
    let beads_off_chain = if setup.hold == ChainHold::Free {
        let pos = &b.sim.state.pos[..b.first_node];
        (0..pos.len())
            .filter(|&i| !(0..pos.len()).any(|j| j != i && (pos[i] - pos[j]).length() < 2.1 * a))
            .count()
    } else {
        0
    };
    Ok(CellChainResult {
        samples,
        chain_y_m: b.chain_y,
        bead_drag_n: b.bead_drag,
        peak_gradient_n: b.peak_gradient,
        node_friction_n_s_per_m: b.node_friction,
        passed: passed_at.is_some(),
        beads_off_chain,
        final_positions_m: positions(&b),
        edges: b.edges,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::drag::{equivalent_spheroid, oblate_spheroid_friction};

    /// Stokes friction (N·s/m) of an oblate spheroid of semi-axes a > b in oblate spheroidal
    /// coordinates (Happel & Brenner, Low Reynolds number hydrodynamics, §4-26): with the focal
    /// distance c = √(a² − b²) and λ0 = b/c, broadside (along the axis)
    /// 8πηc/[λ0 − (λ0² − 1)·acot λ0], edgewise 16πηc/[(λ0² + 3)·acot λ0 − λ0].
    fn spheroid_friction_in_spheroidal_coordinates(eta: f64, a: f64, b: f64) -> (f64, f64) {
        let c = (a * a - b * b).sqrt();
        let l = b / c;
        let acot = (1.0 / l).atan();
        let pi = std::f64::consts::PI;
        (
            8.0 * pi * eta * c / (l - (l * l - 1.0) * acot),
            16.0 * pi * eta * c / ((l * l + 3.0) * acot - l),
        )
    }

    #[test]
    fn the_spheroid_drag_is_oberbecks_at_every_aspect_ratio() {
        let (eta, a) = (0.015, 3.91e-6);
        for ratio in [0.05, 0.2, 0.35, 0.5, 0.8, 0.95] {
            let b = ratio * a;
            let (broad, edge) = oblate_spheroid_friction(eta, a, b);
            let (hb_broad, hb_edge) = spheroid_friction_in_spheroidal_coordinates(eta, a, b);
            assert!(
                (broad / hb_broad - 1.0).abs() < 1e-10,
                "{ratio}: {broad} {hb_broad}"
            );
            assert!(
                (edge / hb_edge - 1.0).abs() < 1e-10,
                "{ratio}: {edge} {hb_edge}"
            );
            // Broadside drags more than edgewise; both between the disc's and the sphere's.
            let sphere = 6.0 * std::f64::consts::PI * eta * a;
            assert!(broad > edge && broad < sphere && edge > 32.0 / 3.0 * eta * a);
        }
    }

    #[test]
    fn a_pushed_cell_drifts_at_the_flow_plus_force_over_the_spheroid_friction() {
        // A cell in the uniform flow, far from walls and beads, pushed by a net force F spread
        // over its nodes: its internal forces cancel, so its centroid moves at u + F/ζ with ζ
        // the friction of the oblate spheroid of its diameter and volume.
        for (normal, push) in [
            (DVec3::Y, DVec3::new(0.0, 2e-12, 0.0)),
            (DVec3::X, DVec3::new(1e-12, -1e-12, 0.0)),
        ] {
            let s = Scenario {
                cells: vec![crate::scenario::CellSpec {
                    normal: normal.to_array(),
                    spacing_m: 1e-6,
                    ..Default::default()
                }],
                ..Default::default()
            };
            let mut sim = s.simulation(Vec::new());
            let n = sim.state.pos.len();
            sim.terms.push(Box::new(crate::dynamics::forces::External {
                forces: (0..n as u32).map(|i| (i, push / n as f64)).collect(),
            }));
            let centroid = |p: &[DVec3]| p.iter().copied().sum::<DVec3>() / p.len() as f64;
            let start = centroid(&sim.state.pos);
            while sim.state.time_s < 2e-3 {
                sim.step(2e-3).unwrap();
            }
            let drift = (centroid(&sim.state.pos) - start) / sim.state.time_s;
            let volume = sim_volume(&s);
            let (a, b) = equivalent_spheroid(7.82e-6, volume);
            let (broad, edge) =
                spheroid_friction_in_spheroidal_coordinates(s.fluid.viscosity_pa_s, a, b);
            let zeta = if normal == DVec3::Y { broad } else { edge };
            let expect = DVec3::new(0.0, s.fluid.mean_velocity_m_per_s, 0.0) + push / zeta;
            assert!(
                (drift - expect).length() < 1e-6 * expect.length(),
                "{normal}: {drift} against {expect}"
            );
        }
    }

    /// The resting volume of the scenario's first cell, m³.
    fn sim_volume(s: &Scenario) -> f64 {
        s.cells[0].model().build_mesh().volume()
    }

    #[test]
    fn at_rest_without_flow_the_cell_keeps_its_shape() {
        let mut s = Scenario::default();
        s.fluid.mean_velocity_m_per_s = 0.0;
        let b = build(&s, &CellChainSetup::default()).unwrap();
        let mut sim = b.sim;
        sim.evaluate().unwrap();
        let largest = sim.eval.force[b.first_node..]
            .iter()
            .map(|f| f.length())
            .fold(0.0, f64::max);
        // Bonds at rest length (to rounding of the placed mesh), no node–node contacts,
        // nothing touching: no force beyond rounding (a drag would be ~1e-12 N).
        assert!(largest < 1e-30, "{largest:e} N");
    }

    #[test]
    fn the_cell_cannot_pass_through_a_fixed_bead_and_pushes_it_downstream() {
        let s = Scenario::default();
        let setup = CellChainSetup {
            upstream_m: 5.5e-6,
            offset_x_m: 0.0,
            duration_s: 0.02,
            sample_interval_s: 1e-3,
            ..CellChainSetup::default()
        };
        let r = run(&s, &setup, |_, _| {}).unwrap();
        let last = r.samples.last().unwrap();
        assert!(last.contacts > 0, "the cell reached the chain");
        // Pushed along the flow: the force on the chain is downstream.
        let total: DVec3 = last.force_n.iter().copied().sum();
        assert!(total.y > 0.0, "{total:?}");
        // No node inside a bead: the overlap is the contact spring's compression under the
        // cell's drag, a small fraction of a node radius.
        let (a, r_node) = (s.beads.radius_m.mean_m(), setup.cell.node_radius_m());
        let (chain, nodes) = r.final_positions_m.split_at(setup.chain_beads);
        let closest = nodes
            .iter()
            .flat_map(|p| chain.iter().map(move |c| (*p - *c).length()))
            .fold(f64::INFINITY, f64::min);
        assert!(closest > a + 0.9 * r_node, "closest {closest:e} m");
        assert!(
            !r.passed,
            "head-on on the axis, the cell rests on the chain"
        );
    }
}
