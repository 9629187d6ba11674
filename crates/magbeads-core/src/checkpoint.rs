//! The checkpoint of a run (`checkpoint.json` in its folder): everything needed to continue it
//! bit for bit. Written by `magbeads run` at a stop and at the end, and by the Python binding's
//! `Simulation.save_checkpoint`; read by `magbeads run --resume` and `Simulation.resume`.

use crate::dynamics::State;
use crate::run::{check_state, Protocol};
use crate::scenario::{self, Scenario};
use serde::{Deserialize, Serialize};

/// File name of the checkpoint in a run folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.json";
/// Layout version of `checkpoint.json`.
pub const CHECKPOINT_FORMAT: u32 = 1;

/// Everything needed to continue a run exactly where it stopped.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Layout of this file ([`CHECKPOINT_FORMAT`]; 0 in files from before it was recorded).
    #[serde(default)]
    pub format: u32,
    /// Version of the magbeads that wrote it.
    pub magbeads_version: String,
    /// The run's scenario, resolved, as TOML.
    pub scenario_toml: String,
    /// The dynamic state.
    pub state: State,
    /// Frames written so far: (time in s, file relative to the run folder).
    pub frames: Vec<(f64, String)>,
    /// Observables rows written so far (CSV lines).
    pub rows: Vec<String>,
    /// Index of the next frame.
    pub next_frame: usize,
    /// Wall-clock seconds spent before this checkpoint.
    pub wall_s: f64,
}

impl Checkpoint {
    /// A checkpoint of `state` (after at least one step) under scenario `s`, of this version
    /// and format, with no frames written (the next frame is the first one due after the
    /// state's time).
    pub fn of_state(s: &Scenario, state: State, wall_s: f64) -> Checkpoint {
        let t = state.time_s;
        let next_frame = s.run.frame_times().iter().filter(|&&f| f < t).count();
        Checkpoint {
            format: CHECKPOINT_FORMAT,
            magbeads_version: env!("CARGO_PKG_VERSION").into(),
            scenario_toml: s.to_toml(),
            state,
            frames: Vec::new(),
            rows: Vec::new(),
            next_frame,
            wall_s,
        }
    }

    /// Parses the checkpoint `text` of file `origin` (for messages) and checks it against its
    /// own scenario ([`Checkpoint::check`]). The error names the file and the field.
    pub fn parse(text: &str, origin: &str) -> Result<(Scenario, Checkpoint), String> {
        let cp: Checkpoint = serde_json::from_str(text)
            .map_err(|e| format!("{origin}: not a magbeads checkpoint: {e}"))?;
        let s = scenario::load(&cp.scenario_toml, &format!("{origin}: scenario_toml"), &[])
            .map_err(|e| e.to_string())?;
        cp.check(&s)
            .map_err(|(field, msg)| format!("{origin}: {field}: {msg}"))?;
        Ok((s, cp))
    }

    /// The checkpoint as JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a state of finite numbers serialises")
    }

    /// Consistency of a checkpoint with itself and with its scenario: format and version, as
    /// many observables rows as frames, a state the scenario can continue ([`check_state`])
    /// and a frame counter that fits its time. Names the field that is wrong.
    pub fn check(&self, s: &Scenario) -> Result<(), (String, String)> {
        let fail = |field: &str, msg: String| Err((field.to_string(), msg));
        if self.format != CHECKPOINT_FORMAT {
            return fail(
                "format",
                format!(
                    "checkpoint format {} (this magbeads reads {CHECKPOINT_FORMAT}); start the run over",
                    self.format
                ),
            );
        }
        if self.magbeads_version != env!("CARGO_PKG_VERSION") {
            return fail(
                "magbeads_version",
                format!(
                    "written by magbeads {}, this is {}: resume with that version (a bit-for-bit continuation needs the same code), or start over",
                    self.magbeads_version,
                    env!("CARGO_PKG_VERSION")
                ),
            );
        }
        if self.rows.len() != self.frames.len() {
            return fail(
                "rows",
                format!(
                    "{} observables rows for {} frames",
                    self.rows.len(),
                    self.frames.len()
                ),
            );
        }
        check_state(s, &self.state).map_err(|(field, msg)| (format!("state.{field}"), msg))?;
        Protocol::new(s, self.next_frame)
            .check_next_frame(self.state.time_s, self.next_frame)
            .map_err(|msg| ("next_frame".to_string(), msg))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::DEFAULT_TOML;

    #[test]
    fn a_checkpoint_of_a_state_reads_back_and_a_wrong_format_is_named() {
        let s = scenario::load(DEFAULT_TOML, "default", &["run.bead_count=3".into()]).unwrap();
        let mut sim = s.simulation(vec![
            glam::DVec3::new(0.0, -1e-5, 0.0),
            glam::DVec3::new(0.0, 0.0, 0.0),
            glam::DVec3::new(0.0, 1e-5, 0.0),
        ]);
        sim.step(1e-3).unwrap();
        let cp = Checkpoint::of_state(&s, sim.state.clone(), 0.0);
        let (back_s, back) = Checkpoint::parse(&cp.to_json(), "cp.json").unwrap();
        assert_eq!(back_s.to_toml(), s.to_toml());
        assert_eq!(back.state.pos, sim.state.pos);
        assert_eq!(back.next_frame, 1, "the frame at t = 0 lies behind");
        let mut wrong = cp.clone();
        wrong.format = 7;
        let e = Checkpoint::parse(&wrong.to_json(), "cp.json").unwrap_err();
        assert!(e.starts_with("cp.json: format: checkpoint format 7"), "{e}");
    }
}
