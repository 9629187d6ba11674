//! A red blood cell carried by the flow onto a chain of beads (the paper's "cell chain
//! interaction"): a chain of beads along z spanning the channel height on the channel axis at the
//! scenario's single-bead equilibrium position y0, and one cell released upstream, disc normal
//! along the flow by default. With a fixed chain the beads are spheres held in place and the
//! force of the cell on each is recorded; with a free chain they are ordinary beads held by the
//! magnet and their neighbours, and the force is the contact force of the cell's nodes on them.
//! The cell is the triangulated Evans–Fung mesh of the stretch test with its bonds; its nodes touch
//! beads and walls through the ordinary contacts (not each other: their bonds hold them apart).

use super::equilibrium;
use super::stretch::{cell_bonds, surface_of, StretchModel};
use crate::cell::body::{spheroid_node_friction, CellDrag};
use crate::cell::Mesh;
use crate::dynamics::forces::{standard_terms, Bond, Bonds, ForceTerm, Obstacles};
use crate::dynamics::near;
use crate::dynamics::species::{pair_stiffness, Species};
use crate::dynamics::{DynamicsError, Simulation};
use crate::moment::MomentLaw;
use crate::scenario::Scenario;
use glam::DVec3;
use std::sync::{Arc, Mutex};

/// How the chain is held.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChainHold {
    /// Beads fixed in space (the paper's set-up).
    Fixed,
    /// Beads held only by the magnet and their neighbours.
    Free,
}

/// The set-up.
#[derive(Clone, Debug, PartialEq)]
pub struct CellChainSetup {
    /// The cell model (shape, mesh spacing, spring law and constants).
    pub model: StretchModel,
    /// How the chain is held.
    pub hold: ChainHold,
    /// Drag of the nodes.
    pub drag: CellDrag,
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
    /// Contact stiffness of the nodes, N/m.
    pub node_stiffness_n_per_m: f64,
}

impl Default for CellChainSetup {
    fn default() -> Self {
        CellChainSetup {
            model: StretchModel::default(),
            hold: ChainHold::Fixed,
            drag: CellDrag::Spheroid,
            chain_beads: 10,
            upstream_m: 20e-6,
            offset_x_m: 1e-6,
            normal: DVec3::Y,
            duration_s: 0.3,
            sample_interval_s: 1e-4,
            node_stiffness_n_per_m: 0.05,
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

/// What a fixed chain's obstacle term records: the force on each sphere, N, and the particles
/// touching one.
type ObstacleRecord = (Arc<Mutex<Vec<DVec3>>>, Arc<Mutex<usize>>);

/// The particles and terms of the set-up: (simulation, node offset, chain bead positions, the
/// fixed chain's obstacle term if any, the chain y).
struct Built {
    sim: Simulation,
    first_node: usize,
    chain: Vec<DVec3>,
    obstacles: Option<ObstacleRecord>,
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

/// Friction of one node for the cell's drag model, N·s/m.
pub fn node_friction(s: &Scenario, mesh: &Mesh, setup: &CellChainSetup) -> f64 {
    let flow = s.flow();
    let r_node = 0.5 * setup.model.spacing_m;
    match setup.drag {
        CellDrag::PerNode => flow.friction(r_node),
        CellDrag::Spheroid => spheroid_node_friction(
            s.fluid.viscosity_pa_s,
            setup.model.shape.diameter_m,
            mesh.volume(),
            setup.normal,
            mesh.nodes.len(),
        ),
    }
}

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
    let a = s.beads.radius_m.mean_m();
    let h = 0.5 * s.channel.height_m;
    let n_chain = setup.chain_beads;
    // Beads touching each other along z, the chain centred in the height.
    let chain: Vec<DVec3> = (0..n_chain)
        .map(|k| DVec3::new(0.0, chain_y, (2 * k) as f64 * a - (n_chain - 1) as f64 * a))
        .collect();
    if n_chain as f64 * 2.0 * a > 2.0 * h * (1.0 + 1e-9) {
        return Err(CellChainError::Overlap(format!(
            "{n_chain} beads of radius {a:e} m do not fit the channel height"
        )));
    }
    let mesh = setup.model.build_mesh();
    let centre = DVec3::new(setup.offset_x_m, chain_y - setup.upstream_m, 0.0);
    let nodes = mesh.placed(centre, setup.normal.normalize());
    let r_node = 0.5 * setup.model.spacing_m;
    let walls = s.walls();
    if let Some(p) = nodes.iter().find(|p| walls.overlap(r_node, **p) > 0.0) {
        return Err(CellChainError::Overlap(format!(
            "a node at {:?} m lies in a wall",
            p.to_array()
        )));
    }
    if let Some(p) = nodes
        .iter()
        .find(|p| chain.iter().any(|c| (**p - *c).length() < a + r_node))
    {
        return Err(CellChainError::Overlap(format!(
            "a node at {:?} m touches the chain (release the cell farther upstream)",
            p.to_array()
        )));
    }
    let zeta = node_friction(s, &mesh, setup);
    let node = Species {
        name: "cell node".into(),
        radius_m: r_node,
        law: MomentLaw::non_magnetic(),
        friction_n_s_per_m: zeta,
        mass_kg: 1.1e3 * 94e-18 / mesh.nodes.len() as f64,
        weight_n: DVec3::ZERO,
        contact_stiffness_n_per_m: setup.node_stiffness_n_per_m,
        touches_own_kind: false,
        bead: false,
    };
    let free = setup.hold == ChainHold::Free;
    let first_node = if free { n_chain } else { 0 };
    let mut pos = if free { chain.clone() } else { Vec::new() };
    pos.extend(nodes.iter().copied());
    let mut kind = vec![0u32; first_node];
    kind.extend(std::iter::repeat(1u32).take(nodes.len()));
    let mut sim = Simulation::new(
        s.magnet().with_bias(DVec3::from_array(s.magnet.bias_t)),
        s.flow(),
        walls,
        0.5 * s.channel.length_m,
        vec![s.bead_species(), node],
        kind,
        s.dipoles.clone(),
        s.induction,
        s.dynamics.clone(),
        pos,
    );
    let bonds: Vec<Bond> = cell_bonds(&mesh, &setup.model)
        .into_iter()
        .map(|b| Bond {
            a: b.a + first_node as u32,
            b: b.b + first_node as u32,
            ..b
        })
        .collect();
    let mut terms: Vec<Box<dyn ForceTerm>> = standard_terms();
    terms.push(Box::new(Bonds { list: bonds }));
    if let Some(surface) = surface_of(&mesh, &setup.model, first_node as u32) {
        terms.push(Box::new(surface));
    }
    let obstacles = if free {
        None
    } else {
        let term = Obstacles {
            centres: chain.clone(),
            radius_m: a,
            stiffness_n_per_m: s.dynamics.contact_stiffness_n_per_m,
            ..Obstacles::default()
        };
        let handles = (term.reaction.clone(), term.touching.clone());
        terms.push(Box::new(term));
        Some(handles)
    };
    sim.terms = terms;
    Ok(Built {
        sim,
        first_node,
        chain,
        obstacles,
        chain_y,
        node_friction: zeta,
        bead_drag,
        peak_gradient,
        edges: mesh
            .edges
            .iter()
            .map(|&(i, j)| (i + n_chain as u32, j + n_chain as u32))
            .collect(),
    })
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
    let (force, contacts, shift) = match &b.obstacles {
        Some((reaction, touching)) => (
            reaction.lock().map(|r| r.clone()).unwrap_or_default(),
            touching.lock().map(|t| *t).unwrap_or(0),
            0.0,
        ),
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

    #[test]
    fn the_cell_drags_as_the_spheroid_broadside_and_edgewise() {
        let s = Scenario::default();
        let mut setup = CellChainSetup::default();
        let mesh = setup.model.build_mesh();
        let (a, b) = equivalent_spheroid(setup.model.shape.diameter_m, mesh.volume());
        let (broad, edge) = oblate_spheroid_friction(s.fluid.viscosity_pa_s, a, b);
        for (normal, expect) in [(DVec3::Y, broad), (DVec3::Z, edge)] {
            setup.normal = normal;
            let total = node_friction(&s, &mesh, &setup) * mesh.nodes.len() as f64;
            // The whole cell in a uniform flow: the sum of its node drags.
            assert!(
                (total / expect - 1.0).abs() < 0.05,
                "{total} against {expect}"
            );
            let v = s.fluid.mean_velocity_m_per_s;
            let drag = total * v;
            assert!((drag - expect * v).abs() <= 0.05 * expect * v);
        }
        // The per-node drag is many times the spheroid's (the paper's model).
        setup.drag = CellDrag::PerNode;
        let per_node = node_friction(&s, &mesh, &setup) * mesh.nodes.len() as f64;
        assert!(per_node > 5.0 * broad, "{per_node} against {broad}");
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
        let (a, r_node) = (s.beads.radius_m.mean_m(), 0.5 * setup.model.spacing_m);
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
