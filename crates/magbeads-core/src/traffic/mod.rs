//! Cells that arrive and leave during a run: the arrivals of the phases' inflows
//! ([`schedule`]), each placed at the inflow plane where it fits, each removed when its centre
//! passes the outflow plane, and the track of every cell's centre; [`fate`] reads the tracks
//! when the run ends. The particles, bonds and species of a cell that joins or leaves are the
//! particle model's ([`crate::dynamics::bodies`]).

#[cfg(test)]
mod capture_tests;
pub mod fate;
pub mod health;
pub mod schedule;

use crate::cell::body::CellBody;
use crate::cell::CellShape;
use crate::dynamics::Simulation;
use crate::scenario::{CellSpec, Scenario};
use glam::DVec3;
use rand::{Rng, SeedableRng};
use schedule::Arrival;

/// Margin between the beads' front (back) and the inflow (outflow) plane beyond the largest
/// arriving cell's radius, m.
pub const PLANE_MARGIN_M: f64 = 10e-6;
/// Random positions tried on the inflow plane in one pass before an arrival waits for the
/// next step.
pub const PLACEMENT_TRIES: u32 = 20;

/// The traffic of a run: its arrivals and what is needed to place and judge them.
#[derive(Clone, Debug)]
pub struct Traffic {
    /// Every arrival of the run in time order; the first `state.bodies.len()` have happened.
    pub arrivals: Vec<Arrival>,
    scenario: Scenario,
    /// Interval of the tracks' samples, s.
    pub track_interval_s: f64,
}

impl Traffic {
    /// The traffic of scenario `s`; `None` when no phase has an inflow.
    pub fn of(s: &Scenario) -> Option<Traffic> {
        s.has_inflow().then(|| Traffic {
            arrivals: schedule::arrivals(&s.run, s.seed),
            scenario: s.clone(),
            track_interval_s: 0.1 * s.run.capture_hold_s,
        })
    }

    /// Time of the next arrival of `sim`, s, if one is to come.
    pub fn next_arrival(&self, sim: &Simulation) -> Option<f64> {
        self.arrivals.get(sim.state.bodies.len()).map(|a| a.time_s)
    }

    /// At the current time of `sim`: samples the tracks that are due, logs the cells' contacts
    /// with beads, removes the cells past the outflow plane and, in a pass that removed none,
    /// places the arrivals that are due (an arrival that does not fit waits for the next pass).
    /// Times within `eps` (s) count as reached.
    pub fn update(&self, sim: &mut Simulation, eps: f64) {
        let t = sim.state.time_s;
        let due = self.next_arrival(sim).is_some_and(|a| a <= t + eps);
        if sim.state.traffic_planes_y_m.is_none() && due {
            let array = health::snapshot(sim);
            sim.state.traffic_planes_y_m = Some(self.planes(&array));
            sim.state.array_at_first_arrival = Some(array);
        }
        self.sample_tracks(sim, false);
        sim.log_contacts();
        if self.depart(sim) {
            return;
        }
        while self.next_arrival(sim).is_some_and(|a| a <= t + eps) {
            let arrival = &self.arrivals[sim.state.bodies.len()];
            if !self.arrive(sim, arrival) {
                break;
            }
        }
    }

    /// At the end of the run: a last sample of every cell present.
    pub fn finish(&self, sim: &mut Simulation) {
        self.sample_tracks(sim, true);
    }

    /// The inflow and outflow planes, y in m: the scenario's, or from the beads of `array`.
    fn planes(&self, array: &crate::dynamics::bodies::ArraySnapshot) -> [f64; 2] {
        let r = &self.scenario.run;
        let largest = self
            .arrivals
            .iter()
            .filter_map(|a| self.scenario.cell_type(&a.cell_type))
            .map(|c| c.cell_shape().radius())
            .fold(0.0, f64::max);
        let margin = largest + PLANE_MARGIN_M;
        let (front, back) = if array.beads.is_empty() {
            (r.box_y_m[0] + margin, r.box_y_m[1] - margin)
        } else {
            (array.front_back_y_m[0], array.front_back_y_m[1])
        };
        let end = 0.5 * self.scenario.channel.length_m - margin;
        [
            r.inflow_y_m.unwrap_or((front - margin).max(-end)),
            r.outflow_y_m.unwrap_or((back + margin).min(end)),
        ]
    }

    /// Adds a sample to the track of each cell present whose last sample is at least a track
    /// interval old (every one with `all`).
    fn sample_tracks(&self, sim: &mut Simulation, all: bool) {
        let t = sim.state.time_s;
        for k in 0..sim.state.bodies.len() {
            let b = &sim.state.bodies[k];
            let last = b.track.last().map_or(f64::NEG_INFINITY, |s| s[0]);
            if !b.present() || t <= last || (!all && t - last < self.track_interval_s) {
                continue;
            }
            if let Some(c) = sim.centre_of(b) {
                sim.state.bodies[k].track.push([t, c.x, c.y, c.z]);
            }
        }
    }

    /// Removes the cells whose centre passed the outflow plane (or whose particles all left
    /// the channel), their last position in their track; whether any left.
    fn depart(&self, sim: &mut Simulation) -> bool {
        let Some([_, outflow]) = sim.state.traffic_planes_y_m else {
            return false;
        };
        let t = sim.state.time_s;
        let leaving: Vec<(usize, Option<DVec3>)> = (sim.state.bodies.iter().enumerate())
            .filter(|(_, b)| b.present())
            .map(|(k, b)| (k, sim.centre_of(b)))
            .filter(|(_, c)| c.is_none_or_past(outflow))
            .collect();
        for &(k, c) in &leaving {
            let track = &mut sim.state.bodies[k].track;
            match (c, track.last_mut()) {
                (Some(c), Some(last)) if last[0] >= t => *last = [t, c.x, c.y, c.z],
                (Some(c), _) => track.push([t, c.x, c.y, c.z]),
                (None, _) => {}
            }
            let id = sim.state.bodies[k].id;
            sim.leave(id);
        }
        !leaving.is_empty()
    }

    /// Places `arrival` on the inflow plane where it fits; whether it did.
    fn arrive(&self, sim: &mut Simulation, arrival: &Arrival) -> bool {
        let Some(kind) = self.scenario.cell_type(&arrival.cell_type) else {
            return false;
        };
        let index = sim.state.bodies.len() as u64;
        let [inflow, _] = sim.state.traffic_planes_y_m.expect("fixed before arrivals");
        for attempt in 0..PLACEMENT_TRIES {
            let seed = self.scenario.seed ^ 0xa771_7a10_0000_0000 ^ (index << 8) ^ attempt as u64;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let Some(body) = self.try_place(sim, &kind, inflow, &mut rng) else {
                continue;
            };
            let record = sim.join(&body, &kind.name);
            let k = sim.state.bodies.len() - 1;
            sim.state.bodies[k].axis = body.axis.to_array();
            let c = sim
                .centre_of(&record)
                .unwrap_or(DVec3::new(0.0, inflow, 0.0));
            let t = sim.state.time_s;
            sim.state.bodies[k].track.push([t, c.x, c.y, c.z]);
            return true;
        }
        false
    }

    /// A cell of `kind` at a random x and z on the plane y = `inflow` (a random axis for a
    /// disc), inside the walls and clear of every particle and of every spherical cell present;
    /// `None` when this draw does not fit.
    fn try_place(
        &self,
        sim: &Simulation,
        kind: &CellSpec,
        inflow: f64,
        rng: &mut impl Rng,
    ) -> Option<CellBody> {
        let shape = kind.cell_shape();
        let axis = match shape {
            CellShape::Sphere { .. } => DVec3::Y,
            CellShape::EvansFung(_) => random_unit(rng),
        };
        let viscosity = self.scenario.fluid.viscosity_pa_s;
        let model = kind.model();
        let trial = CellBody::new(&model, DVec3::new(0.0, inflow, 0.0), axis, viscosity);
        let r = trial.species.radius_m;
        let walls = sim.walls;
        let (lo, hi) = trial.nodes.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let room_x = (-walls.half_width + r - lo.x, walls.half_width - r - hi.x);
        let room_z = (-walls.half_height + r - lo.z, walls.half_height - r - hi.z);
        if room_x.0 > room_x.1 || room_z.0 > room_z.1 {
            return None;
        }
        let centre = DVec3::new(
            rng.gen_range(room_x.0..=room_x.1),
            inflow,
            rng.gen_range(room_z.0..=room_z.1),
        );
        let mut body = trial;
        body.translate(centre - DVec3::new(0.0, inflow, 0.0));
        self.fits(sim, &body, &shape, centre).then_some(body)
    }

    /// Whether `body` (of `shape`, centred at `centre`) is clear of every particle of `sim`
    /// and, if it is a sphere, of the inside of every spherical cell present.
    fn fits(&self, sim: &Simulation, body: &CellBody, shape: &CellShape, centre: DVec3) -> bool {
        let r = body.species.radius_m;
        let s = &sim.state;
        let clear_of_particles = s.pos.iter().enumerate().all(|(i, q)| {
            let reach = r + sim.radius_of(i);
            body.nodes
                .iter()
                .all(|p| (*p - *q).length_squared() >= reach * reach)
        });
        let sphere_radius = |shape: &CellShape| match shape {
            CellShape::Sphere { diameter_m } => Some(0.5 * diameter_m),
            CellShape::EvansFung(_) => None,
        };
        let clear_of_cells = s.bodies.iter().filter(|b| b.present()).all(|b| {
            let other = self.scenario.cell_type(&b.kind).map(|k| k.cell_shape());
            match (sphere_radius(shape), other.as_ref().and_then(sphere_radius)) {
                (Some(a), Some(c)) => sim.centre_of(b).is_none_or_far(centre, a + c),
                _ => true,
            }
        });
        clear_of_particles && clear_of_cells
    }
}

/// A unit vector drawn uniformly over the sphere.
fn random_unit(rng: &mut impl Rng) -> DVec3 {
    let z: f64 = rng.gen_range(-1.0..=1.0);
    let phi: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
    let s = (1.0 - z * z).max(0.0).sqrt();
    DVec3::new(s * phi.cos(), s * phi.sin(), z)
}

/// Tests on an optional centre (MSRV 1.80 has no `Option::is_none_or`).
trait CentreTests {
    /// No centre, or one downstream of `y` (m).
    fn is_none_or_past(&self, y: f64) -> bool;
    /// No centre, or one at least `d` (m) from `p`.
    fn is_none_or_far(&self, p: DVec3, d: f64) -> bool;
}

impl CentreTests for Option<DVec3> {
    fn is_none_or_past(&self, y: f64) -> bool {
        self.is_none_or(|c| c.y > y)
    }
    fn is_none_or_far(&self, p: DVec3, d: f64) -> bool {
        self.is_none_or(|c| (c - p).length() >= d)
    }
}
