//! The protocol of a dynamic run, shared by `run`, `sweep` and `design`: the phases and their
//! bias, the frame times, how far each step may go, the stall watch, and the check that a
//! saved state can continue under a scenario.
//!
//! [`drive`] runs a [`Simulation`] through a [`Protocol`] and hands each frame and each step to
//! an [`Observer`], which writes what it likes (files, progress, checkpoints) and may stop the run.

use crate::dynamics::neighbors::deepest_overlap;
use crate::dynamics::{DynamicsError, Simulation, State, StepLimit};
use crate::scenario::Scenario;
use crate::traffic::Traffic;
use glam::DVec3;

/// Steps in a row at (within 10 times) the smallest step after which a run counts as stalled.
pub const MAX_STEPS_AT_FLOOR: u64 = 20_000;

/// The schedule of a run: phase ends, their biases, frame times, and which frame is next.
#[derive(Clone, Debug)]
pub struct Protocol {
    phase_ends: Vec<f64>,
    biases: Vec<DVec3>,
    frame_times: Vec<f64>,
    /// Times closer than this count as equal, s.
    eps: f64,
    next_frame: usize,
    dt_min_s: f64,
    steps_at_floor: u64,
    /// Cells that arrive and leave, if a phase has an inflow.
    pub traffic: Option<Traffic>,
    /// The seed of the adhesive bonds' draws, if a cell or cell type has adhesion.
    adhesion_seed: Option<u64>,
}

impl Protocol {
    /// The protocol of scenario `s`, with `next_frame` frames already written.
    pub fn new(s: &Scenario, next_frame: usize) -> Protocol {
        let phase_ends = s.run.phase_ends();
        let total = *phase_ends.last().expect("validated: at least one phase");
        Protocol {
            biases: s
                .run
                .phases
                .iter()
                .map(|p| DVec3::from_array(p.bias_t))
                .collect(),
            frame_times: s.run.frame_times(),
            eps: 1e-12 * total,
            phase_ends,
            next_frame,
            dt_min_s: s.dynamics.dt_min_s,
            steps_at_floor: 0,
            traffic: Traffic::of(s),
            adhesion_seed: s.has_adhesion().then_some(s.seed),
        }
    }

    /// End of the last phase, s.
    pub fn total_s(&self) -> f64 {
        *self
            .phase_ends
            .last()
            .expect("validated: at least one phase")
    }

    /// Index of the next frame to write.
    pub fn next_frame(&self) -> usize {
        self.next_frame
    }

    /// Index of the phase that holds time `t` (s); the last phase at and after its end.
    pub fn phase_at(&self, t: f64) -> usize {
        self.phase_ends
            .iter()
            .position(|end| t < end - self.eps)
            .unwrap_or(self.phase_ends.len() - 1)
    }

    /// Bias field of the phase at time `t` (s), T.
    pub fn bias_at(&self, t: f64) -> DVec3 {
        self.biases[self.phase_at(t)]
    }

    /// Whether time `t` (s) is the end of the run.
    pub fn finished(&self, t: f64) -> bool {
        t >= self.total_s() - self.eps
    }

    /// Whether a frame is due at time `t` (s): its frame time has been reached.
    pub fn frame_due(&self, t: f64) -> bool {
        self.frame_times
            .get(self.next_frame)
            .is_some_and(|&f| t >= f - self.eps)
    }

    /// Marks the frames up to time `t` (s) as written.
    pub fn frame_written(&mut self, t: f64) {
        while self
            .frame_times
            .get(self.next_frame)
            .is_some_and(|&f| f <= t + self.eps)
        {
            self.next_frame += 1;
        }
    }

    /// How far a step of `sim` may go: the next frame time, the phase's end or the next
    /// arrival, s.
    pub fn step_target(&self, sim: &Simulation) -> f64 {
        let t = sim.state.time_s;
        let arrival = (self.traffic.as_ref())
            .and_then(|tr| tr.next_arrival(sim))
            .filter(|&a| a > t + self.eps)
            .unwrap_or(f64::INFINITY);
        self.step_target_at(t).min(arrival)
    }

    /// How far a step from time `t` (s) may go by the schedule alone: the next frame time or
    /// the phase's end, s.
    pub fn step_target_at(&self, t: f64) -> f64 {
        self.frame_times
            .get(self.next_frame)
            .copied()
            .unwrap_or(self.total_s())
            .min(self.phase_ends[self.phase_at(t)])
    }

    /// The adhesive bonds of `sim` after a step: broken and formed over the time since the
    /// last update (nothing without adhesion).
    pub fn update_adhesion(&self, sim: &mut Simulation) {
        if let Some(seed) = self.adhesion_seed {
            crate::dynamics::adhesion::update_bonds(sim, seed);
        }
    }

    /// The arrivals, departures and tracks of the cells at the current time of `sim`; at the
    /// end of the run a last sample of every track.
    pub fn update_traffic(&self, sim: &mut Simulation) {
        if let Some(tr) = &self.traffic {
            if self.finished(sim.state.time_s) {
                tr.finish(sim);
            } else {
                tr.update(sim, self.eps);
            }
        }
    }

    /// Counts a step of `sim`; a run that only creeps on at the smallest step (more than
    /// [`MAX_STEPS_AT_FLOOR`] steps in a row within 10× of `dt_min_s`) has stalled and fails
    /// with the reason instead of spending hours.
    pub fn watch_stall(&mut self, sim: &Simulation) -> Result<(), DynamicsError> {
        if sim.state.dt_s <= 10.0 * self.dt_min_s {
            self.steps_at_floor += 1;
        } else {
            self.steps_at_floor = 0;
        }
        if self.steps_at_floor > MAX_STEPS_AT_FLOOR {
            return Err(DynamicsError::StepTooSmall {
                dt_min: self.dt_min_s,
                time: sim.state.time_s,
                why: StepLimit::Stalled,
            });
        }
        Ok(())
    }

    /// Whether `next_frame` frames fit time `t` (s): past every frame time before it and at
    /// most those up to it (a step that ended on a frame time writes that frame next).
    pub fn check_next_frame(&self, t: f64, next_frame: usize) -> Result<(), String> {
        let before = self
            .frame_times
            .iter()
            .filter(|&&f| f < t - self.eps)
            .count();
        let up_to = self
            .frame_times
            .iter()
            .filter(|&&f| f <= t + self.eps)
            .count();
        if (before..=up_to).contains(&next_frame) {
            return Ok(());
        }
        Err(format!(
            "is {next_frame} at t = {t} s, where the run has written {before} to {up_to} of its {} frames",
            self.frame_times.len()
        ))
    }
}

/// What the driver asks an observer to decide after a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Take the next step.
    Continue,
    /// Stop here (the observer has saved what it needs to continue).
    Stop,
}

/// How a driven run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// At the end of its last phase, the last frame written.
    Complete,
    /// Stopped by the observer.
    Stopped,
}

/// Why a driven run failed: the physics, or the observer.
#[derive(Debug)]
pub enum DriveError<E> {
    /// The simulation could not go on.
    Dynamics(DynamicsError),
    /// The observer failed (e.g. a file could not be written).
    Observer(E),
}

/// What a run does besides simulating: frames, progress, checkpoints, stops.
pub trait Observer {
    /// The observer's error.
    type Error;
    /// Called once the run has reached its end, before its last frame; `next_frame` is the
    /// protocol's frame counter then.
    fn reached_end(&mut self, sim: &Simulation, next_frame: usize) -> Result<(), Self::Error>;
    /// A frame of `sim`, evaluated at its current state (mutable: the observer may evaluate
    /// force terms apart, [`Simulation::force_of_terms`]).
    fn frame(&mut self, sim: &mut Simulation) -> Result<(), Self::Error>;
    /// After each step; `next_frame` is the protocol's frame counter.
    fn stepped(&mut self, sim: &Simulation, next_frame: usize) -> Result<Control, Self::Error>;
}

/// Runs `sim` through `protocol` to the end of its last phase or until `observer` stops it:
/// the bias of each phase, a frame at each frame time (each phase's start among them) and at
/// the end, steps that land on frame times and phase ends, the stall watch.
pub fn drive<O: Observer>(
    sim: &mut Simulation,
    protocol: &mut Protocol,
    observer: &mut O,
) -> Result<Outcome, DriveError<O::Error>> {
    loop {
        let time = sim.state.time_s;
        sim.magnet.bias = protocol.bias_at(time);
        protocol.update_adhesion(sim);
        protocol.update_traffic(sim);
        if protocol.finished(time) {
            observer
                .reached_end(sim, protocol.next_frame())
                .map_err(DriveError::Observer)?;
        }
        if protocol.frame_due(time) {
            sim.evaluate().map_err(DriveError::Dynamics)?;
            observer.frame(sim).map_err(DriveError::Observer)?;
            protocol.frame_written(time);
        }
        if protocol.finished(time) {
            return Ok(Outcome::Complete);
        }
        sim.step(protocol.step_target(sim))
            .map_err(DriveError::Dynamics)?;
        protocol.watch_stall(sim).map_err(DriveError::Dynamics)?;
        let control = observer
            .stepped(sim, protocol.next_frame())
            .map_err(DriveError::Observer)?;
        if control == Control::Stop {
            return Ok(Outcome::Stopped);
        }
    }
}

/// A wrong field of a saved state: its name (relative to the state) and what is wrong.
pub type FieldError = (String, String);

/// Whether the saved `state` can continue under scenario `s`: array lengths, species the
/// scenario has, finite time, step and vectors, beads inside the channel and not sunk into
/// each other beyond the contact model's limit. Names the field that is wrong.
pub fn check_state(s: &Scenario, state: &State) -> Result<(), FieldError> {
    let fail = |field: &str, msg: String| Err((field.to_string(), msg));
    check_lengths(state)?;
    let table = s.simulation_from(state.clone()).species;
    if let Some(i) = state
        .species_of
        .iter()
        .position(|&k| k as usize >= table.len())
    {
        return fail(
            "species_of",
            format!(
                "entry {i} names species {}, the scenario has {} ({} for its cells' nodes and nuclei, then the beads)",
                state.species_of[i],
                table.len(),
                s.cell_species()
            ),
        );
    }
    if !(state.time_s.is_finite() && state.time_s >= 0.0) {
        return fail(
            "time_s",
            format!("must be finite and >= 0, got {}", state.time_s),
        );
    }
    if !(state.dt_s.is_finite() && state.dt_s > 0.0) {
        return fail(
            "dt_s",
            format!("must be finite and > 0, got {}", state.dt_s),
        );
    }
    check_finite(state)?;
    let radii: Vec<f64> = state
        .species_of
        .iter()
        .map(|&k| table[k as usize].radius_m)
        .collect();
    let is_bead: Vec<bool> = state
        .species_of
        .iter()
        .map(|&k| table[k as usize].bead)
        .collect();
    check_placement(s, state, &radii, &is_bead)
}

/// Every per-particle array as long as `ids` (the optional ones may be empty).
fn check_lengths(st: &State) -> Result<(), FieldError> {
    let n = st.ids.len();
    for (field, len, optional) in [
        ("pos", st.pos.len(), false),
        ("moment", st.moment.len(), false),
        ("species_of", st.species_of.len(), false),
        ("velocity", st.velocity.len(), true),
        ("moment_rate", st.moment_rate.len(), true),
        ("last_delta", st.last_delta.len(), true),
    ] {
        if len != n && !(optional && len == 0) {
            return Err((field.into(), format!("has {len} entries, ids has {n}")));
        }
    }
    Ok(())
}

/// Every vector of the state finite.
fn check_finite(st: &State) -> Result<(), FieldError> {
    for (field, values) in [
        ("pos", &st.pos),
        ("moment", &st.moment),
        ("velocity", &st.velocity),
        ("moment_rate", &st.moment_rate),
        ("last_delta", &st.last_delta),
    ] {
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err((field.into(), format!("entry {i} is not finite")));
        }
    }
    Ok(())
}

/// Beads that may overlap by the contact model's own limit, never coincide or sink into each
/// other beyond it (the run would start from forces it never produces); every particle inside
/// the channel. The nodes of a cell are held apart by its bonds, not by contacts: only the
/// beads are checked against each other.
fn check_placement(
    s: &Scenario,
    st: &State,
    radii: &[f64],
    is_bead: &[bool],
) -> Result<(), FieldError> {
    let (half_len, fraction) = (0.5 * s.channel.length_m, s.dynamics.max_overlap);
    let beads: Vec<usize> = (0..st.pos.len()).filter(|&i| is_bead[i]).collect();
    let bead_pos: Vec<DVec3> = beads.iter().map(|&i| st.pos[i]).collect();
    let bead_radii: Vec<f64> = beads.iter().map(|&i| radii[i]).collect();
    if let Some((i, j, d, contact)) = deepest_overlap(&bead_pos, &bead_radii, fraction) {
        return Err((
            "pos".into(),
            format!(
                "beads {} and {} are {d:e} m apart, less than (a_i + a_j)·(1 − dynamics.max_overlap) = {:e} m",
                st.ids[beads[i]],
                st.ids[beads[j]],
                contact * (1.0 - fraction)
            ),
        ));
    }
    let walls = s.walls();
    if let Some(i) = (0..st.pos.len()).position(|i| {
        walls.overlap(radii[i], st.pos[i]) > fraction * radii[i] || st.pos[i].y.abs() > half_len
    }) {
        return Err((
            "pos".into(),
            format!(
                "bead {} at {:?} m lies outside the channel of the scenario",
                st.ids[i],
                st.pos[i].to_array()
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_phases() -> Scenario {
        let mut s = Scenario::default();
        s.run.phases.truncate(1);
        s.run.phases[0].duration_s = 1.0;
        s.run.phases[0].bias_t = [0.0, 0.0, 0.0];
        let mut second = s.run.phases[0].clone();
        second.duration_s = 0.5;
        second.bias_t = [0.0, 0.0, 0.3];
        s.run.phases.push(second);
        s.run.output_interval_s = 0.4;
        for p in &mut s.run.phases {
            p.output_interval_s = None;
        }
        s
    }

    #[test]
    fn phases_frames_and_step_targets_follow_the_schedule() {
        // Phase 1 over [0, 1) s with frames at 0, 0.4, 0.8; phase 2 over [1, 1.5) s with
        // frames at 1.0, 1.4; the end at 1.5 s.
        let p = Protocol::new(&two_phases(), 0);
        assert_eq!(p.total_s(), 1.5);
        assert_eq!(
            (p.phase_at(0.0), p.phase_at(0.999), p.phase_at(1.0)),
            (0, 0, 1)
        );
        assert_eq!(p.phase_at(2.0), 1);
        assert_eq!(p.bias_at(0.5), DVec3::ZERO);
        assert_eq!(p.bias_at(1.2), DVec3::new(0.0, 0.0, 0.3));
        let mut p = p;
        assert!(p.frame_due(0.0));
        p.frame_written(0.0);
        assert_eq!(p.next_frame(), 1);
        assert!(!p.frame_due(0.3));
        assert_eq!(p.step_target_at(0.3), 0.4);
        p.frame_written(0.9);
        assert_eq!(p.next_frame(), 3);
        // The next frame is at the phase's end: the step stops there.
        assert_eq!(p.step_target_at(0.9), 1.0);
        p.frame_written(1.4);
        assert_eq!(p.step_target_at(1.45), 1.5);
        assert!(!p.finished(1.45) && p.finished(1.5));
    }

    #[test]
    fn the_frame_counter_must_fit_the_time() {
        let p = Protocol::new(&two_phases(), 0);
        // At t = 0.4 s exactly, frame 1 (0.4 s) may be written or still due.
        assert!(p.check_next_frame(0.4, 1).is_ok());
        assert!(p.check_next_frame(0.4, 2).is_ok());
        assert!(p.check_next_frame(0.4, 0).is_err());
        assert!(p.check_next_frame(0.4, 3).is_err());
        assert!(p.check_next_frame(0.5, 2).is_ok());
        let err = p.check_next_frame(0.5, 1_000_000_000_000_000).unwrap_err();
        assert!(err.contains("2 to 2 of its 6 frames"), "{err}");
    }

    #[test]
    fn a_run_that_creeps_at_the_smallest_step_stalls() {
        let s = Scenario::default();
        let mut sim = s.simulation(vec![DVec3::ZERO]);
        let mut p = Protocol::new(&s, 0);
        sim.state.dt_s = 10.0 * s.dynamics.dt_min_s;
        for _ in 0..MAX_STEPS_AT_FLOOR {
            assert!(p.watch_stall(&sim).is_ok());
        }
        assert!(matches!(
            p.watch_stall(&sim),
            Err(DynamicsError::StepTooSmall {
                why: StepLimit::Stalled,
                ..
            })
        ));
        // One larger step resets the count.
        let mut p = Protocol::new(&s, 0);
        for _ in 0..MAX_STEPS_AT_FLOOR {
            p.watch_stall(&sim).unwrap();
        }
        sim.state.dt_s = 11.0 * s.dynamics.dt_min_s;
        p.watch_stall(&sim).unwrap();
        sim.state.dt_s = s.dynamics.dt_min_s;
        assert!(p.watch_stall(&sim).is_ok());
    }

    /// Counts what the driver hands over, and stops after `stop_after` steps.
    struct Tally {
        frames: Vec<(f64, DVec3)>,
        ends: usize,
        steps: usize,
        stop_after: usize,
    }

    impl Observer for Tally {
        type Error = ();
        fn reached_end(&mut self, _: &Simulation, _: usize) -> Result<(), ()> {
            self.ends += 1;
            Ok(())
        }
        fn frame(&mut self, sim: &mut Simulation) -> Result<(), ()> {
            self.frames.push((sim.state.time_s, sim.magnet.bias));
            Ok(())
        }
        fn stepped(&mut self, _: &Simulation, _: usize) -> Result<Control, ()> {
            self.steps += 1;
            Ok(if self.steps >= self.stop_after {
                Control::Stop
            } else {
                Control::Continue
            })
        }
    }

    #[test]
    fn the_driver_writes_every_frame_with_its_phase_bias_and_stops_when_asked() {
        // One bead mid-channel, far from everything: large steps, the frames on time.
        let mut s = two_phases();
        s.run.phases[0].duration_s = 2e-4;
        s.run.phases[1].duration_s = 1e-4;
        s.run.output_interval_s = 1e-4;
        let start = vec![DVec3::new(0.0, 0.0, 0.0)];
        let mut sim = s.simulation(start.clone());
        let mut protocol = Protocol::new(&s, 0);
        let mut tally = Tally {
            frames: Vec::new(),
            ends: 0,
            steps: 0,
            stop_after: usize::MAX,
        };
        let end = drive(&mut sim, &mut protocol, &mut tally).unwrap();
        assert_eq!(end, Outcome::Complete);
        let times: Vec<f64> = tally.frames.iter().map(|f| f.0).collect();
        let want = [0.0, 1e-4, 2e-4, 3e-4];
        assert_eq!(times.len(), want.len(), "{times:?}");
        for (t, w) in times.iter().zip(want) {
            assert!((t - w).abs() <= 1e-15, "{times:?}");
        }
        assert_eq!(tally.frames[1].1, DVec3::ZERO);
        assert_eq!(tally.frames[2].1, DVec3::new(0.0, 0.0, 0.3));
        assert_eq!(tally.ends, 1);
        // Stopped after 2 steps: a stop, no end reached.
        let mut sim = s.simulation(start);
        let mut tally = Tally {
            frames: Vec::new(),
            ends: 0,
            steps: 0,
            stop_after: 2,
        };
        let end = drive(&mut sim, &mut Protocol::new(&s, 0), &mut tally).unwrap();
        assert_eq!((end, tally.steps, tally.ends), (Outcome::Stopped, 2, 0));
    }
}
