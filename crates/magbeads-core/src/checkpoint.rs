//! The checkpoint of a run (`checkpoint.json`, or `checkpoint.bin` with
//! `run.checkpoint_encoding = "binary"`, in its folder): everything needed to continue it bit
//! for bit. The binary form is 8 magic bytes, the layout version as a little-endian u32, and
//! the same fields as CBOR (RFC 8949: self-describing, every f64 exact). Written by
//! `magbeads run` at a stop and at the end, and by the Python binding's
//! `Simulation.save_checkpoint`; read by `magbeads run --resume` and `Simulation.resume`.

use crate::dynamics::State;
use crate::run::{check_state, Protocol};
use crate::scenario::{self, CheckpointEncoding, Scenario};
use serde::{Deserialize, Serialize};

/// File name of the checkpoint in a run folder (JSON).
pub const CHECKPOINT_FILE: &str = "checkpoint.json";
/// File name of the binary checkpoint in a run folder.
pub const CHECKPOINT_BINARY_FILE: &str = "checkpoint.bin";
/// First bytes of a binary checkpoint.
const BINARY_MAGIC: &[u8; 8] = b"MAGBCKPT";
/// Layout version of the checkpoint (both encodings).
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
        Self::checked(cp, origin)
    }

    /// The checkpoint's file name in a run folder for `encoding`.
    pub fn file_name(encoding: CheckpointEncoding) -> &'static str {
        match encoding {
            CheckpointEncoding::Json => CHECKPOINT_FILE,
            CheckpointEncoding::Binary => CHECKPOINT_BINARY_FILE,
        }
    }

    /// The checkpoint's bytes in `encoding`.
    pub fn encode(&self, encoding: CheckpointEncoding) -> Vec<u8> {
        match encoding {
            CheckpointEncoding::Json => self.to_json().into_bytes(),
            CheckpointEncoding::Binary => {
                let mut bytes = BINARY_MAGIC.to_vec();
                bytes.extend_from_slice(&self.format.to_le_bytes());
                ciborium::into_writer(self, &mut bytes).expect("a state serialises into memory");
                bytes
            }
        }
    }

    /// Parses a checkpoint in either encoding (binary by its magic bytes, else JSON text) and
    /// checks it as [`Checkpoint::parse`] does. A binary checkpoint of another layout version
    /// is refused with that version named, before its body is read.
    pub fn parse_bytes(bytes: &[u8], origin: &str) -> Result<(Scenario, Checkpoint), String> {
        let Some(rest) = bytes.strip_prefix(BINARY_MAGIC) else {
            let text = std::str::from_utf8(bytes).map_err(|_| {
                format!("{origin}: not a magbeads checkpoint (neither binary nor JSON text)")
            })?;
            return Self::parse(text, origin);
        };
        let (version, body) = rest
            .split_first_chunk::<4>()
            .ok_or_else(|| format!("{origin}: a binary checkpoint cut short"))?;
        let version = u32::from_le_bytes(*version);
        if version != CHECKPOINT_FORMAT {
            return Err(format!(
                "{origin}: format: binary checkpoint format {version} (this magbeads reads {CHECKPOINT_FORMAT}); start the run over"
            ));
        }
        let cp: Checkpoint = ciborium::from_reader(body)
            .map_err(|e| format!("{origin}: not a readable binary checkpoint: {e}"))?;
        Self::checked(cp, origin)
    }

    /// `cp` with its scenario, checked; errors name `origin` and the field.
    fn checked(cp: Checkpoint, origin: &str) -> Result<(Scenario, Checkpoint), String> {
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

    /// The binary form holds the JSON form's checkpoint exactly (the same JSON when written
    /// again), is smaller, and a binary checkpoint of another version or cut short is refused,
    /// naming the version.
    #[test]
    fn a_binary_checkpoint_is_the_json_one_and_other_versions_are_named() {
        let s = scenario::load(DEFAULT_TOML, "default", &["run.bead_count=40".into()]).unwrap();
        let mut sim = s.simulation(s.random_positions().unwrap());
        for _ in 0..5 {
            sim.step(1e-3).unwrap();
        }
        let cp = Checkpoint::of_state(&s, sim.state.clone(), 1.5);
        let bytes = cp.encode(CheckpointEncoding::Binary);
        let json = cp.encode(CheckpointEncoding::Json);
        assert!(
            bytes.len() < json.len() * 3 / 4,
            "{} against {}",
            bytes.len(),
            json.len()
        );
        let (_, from_binary) = Checkpoint::parse_bytes(&bytes, "cp.bin").unwrap();
        let (_, from_json) = Checkpoint::parse_bytes(&json, "cp.json").unwrap();
        assert_eq!(from_binary.to_json(), cp.to_json());
        assert_eq!(from_json.to_json(), cp.to_json());
        let mut other = bytes.clone();
        other[8..12].copy_from_slice(&2u32.to_le_bytes());
        let e = Checkpoint::parse_bytes(&other, "cp.bin").unwrap_err();
        assert!(
            e.starts_with("cp.bin: format: binary checkpoint format 2 (this magbeads reads 1)"),
            "{e}"
        );
        let e = Checkpoint::parse_bytes(&bytes[..10], "cp.bin").unwrap_err();
        assert!(e.contains("cut short"), "{e}");
        let e = Checkpoint::parse_bytes(&bytes[..bytes.len() / 2], "cp.bin").unwrap_err();
        assert!(e.contains("not a readable binary checkpoint"), "{e}");
        let e = Checkpoint::parse_bytes(&[0xff, 0xfe, 0], "cp").unwrap_err();
        assert!(e.contains("neither binary nor JSON"), "{e}");
        assert_eq!(
            Checkpoint::file_name(CheckpointEncoding::Binary),
            "checkpoint.bin"
        );
    }
}
