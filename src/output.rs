//! The output folder: created only after all input has been checked; files written atomically
//! (temporary name, then rename) so that no half-written file is left behind.

use crate::input::bad;
use anyhow::Context;
use std::path::{Path, PathBuf};

/// An output folder that exists and can be written to.
pub struct OutDir {
    path: PathBuf,
}

impl OutDir {
    /// Creates the folder (and its parents) if needed and checks that it can be written to; a
    /// failure is the user's input error (exit code 2), naming `--out`.
    pub fn create(path: &Path) -> anyhow::Result<OutDir> {
        let refuse =
            |what: &str, e: std::io::Error| bad(format!("--out {}: {what}: {e}", path.display()));
        std::fs::create_dir_all(path).map_err(|e| refuse("cannot create the folder", e))?;
        let probe = path.join(".magbeads-write-test");
        std::fs::write(&probe, b"").map_err(|e| refuse("cannot write into the folder", e))?;
        let _ = std::fs::remove_file(&probe);
        Ok(OutDir {
            path: path.to_path_buf(),
        })
    }

    /// Refuses a folder `path` that holds anything (exit code 2, naming it): magbeads never
    /// writes into a folder with earlier results. Called before any work is done.
    pub fn refuse_nonempty(path: &Path) -> anyhow::Result<()> {
        if is_nonempty_dir(path) {
            return Err(bad(format!(
                "--out {}: the folder is not empty: choose another --out, or remove what is there first (magbeads does not overwrite results)",
                path.display()
            )));
        }
        Ok(())
    }

    /// [`OutDir::create`] of a folder that must be new or empty ([`OutDir::refuse_nonempty`]).
    pub fn create_new(path: &Path) -> anyhow::Result<OutDir> {
        OutDir::refuse_nonempty(path)?;
        OutDir::create(path)
    }

    /// Path of a file `name` in the folder.
    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// Writes `bytes` to `name` atomically.
    pub fn write(&self, name: &str, bytes: &[u8]) -> anyhow::Result<()> {
        write_atomically(&self.file(name), bytes)
    }

    /// Renders a picture through `draw` into a temporary file, then renames it to `name`.
    pub fn write_png(
        &self,
        name: &str,
        draw: impl FnOnce(&Path) -> anyhow::Result<()>,
    ) -> anyhow::Result<()> {
        let target = self.file(name);
        let tmp = temporary(&target);
        let tmp = tmp.with_extension("tmp.png");
        let drawn = draw(&tmp).with_context(|| format!("cannot draw {}", target.display()));
        rename_or_clean_up(&tmp, &target, drawn)
    }
}

/// Whether `p` is a folder with at least one entry.
pub fn is_nonempty_dir(p: &Path) -> bool {
    std::fs::read_dir(p)
        .map(|mut d| d.next().is_some())
        .unwrap_or(false)
}

/// Writes `bytes` to `target` through a hidden temporary file beside it and a rename.
pub fn write_atomically(target: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let tmp = temporary(target);
    let written =
        std::fs::write(&tmp, bytes).with_context(|| format!("cannot write {}", tmp.display()));
    rename_or_clean_up(&tmp, target, written)
}

/// Renames the temporary file `tmp` to `target` once `made` (its writing) succeeded; removes
/// it when the writing or the rename failed, so that nothing half-made is left behind.
fn rename_or_clean_up(tmp: &Path, target: &Path, made: anyhow::Result<()>) -> anyhow::Result<()> {
    let renamed = made.and_then(|()| {
        std::fs::rename(tmp, target)
            .with_context(|| format!("cannot rename to {}", target.display()))
    });
    if renamed.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    renamed
}

/// A hidden temporary name beside `target`.
fn temporary(target: &Path) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    target.with_file_name(format!(".{name}.tmp"))
}

/// Formats an optional number for CSV (empty when absent).
pub fn csv_opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:e}")).unwrap_or_default()
}

/// The scenario name of an enum value (its serde name, e.g. `spheroid`, `orthogonal-grid`).
pub fn name_of<T: serde::Serialize>(value: &T) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::String(s)) => s,
        Ok(other) => other.to_string(),
        Err(_) => "?".into(),
    }
}

/// A number as a person writes it: an integral value as an integer, anything else in the
/// shortest exponent form that reads back to the same value.
pub fn number(x: f64) -> String {
    if x.is_finite() && x.fract() == 0.0 && x.abs() < 1e15 {
        format!("{x:.0}")
    } else {
        format!("{x:e}")
    }
}

pub use magbeads_core::numbers::tidy;

/// Counts by name as `name n, name n` (or `none`).
pub fn counts<'a>(items: impl IntoIterator<Item = (&'a String, &'a u64)>) -> String {
    let parts: Vec<String> = items.into_iter().map(|(k, v)| format!("{k} {v}")).collect();
    if parts.is_empty() {
        "none".into()
    } else {
        parts.join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_names_read_as_a_person_writes_them() {
        assert_eq!(number(40.0), "40");
        assert_eq!(number(6.0), "6");
        assert_eq!(number(0.15), "1.5e-1");
        assert_eq!(number(1.5e20), "1.5e20");
        assert_eq!(number(f64::NAN), "NaN");
        assert_eq!(
            name_of(&magbeads_core::cell::model::CellDrag::Spheroid),
            "spheroid"
        );
        let mut m = std::collections::BTreeMap::new();
        assert_eq!(counts(&m), "none");
        m.insert("contact".to_string(), 3u64);
        m.insert("approach".to_string(), 1u64);
        assert_eq!(counts(&m), "approach 1, contact 3");
    }

    #[test]
    fn a_failed_rename_leaves_no_temporary_file() {
        // The target is a folder that holds a file: the rename onto it fails.
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("summary.json");
        std::fs::create_dir(&target).unwrap();
        std::fs::write(target.join("inside"), "x").unwrap();
        assert!(write_atomically(&target, b"{}").is_err());
        let names: Vec<String> = std::fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["summary.json"], "only the folder is left");
    }
}
