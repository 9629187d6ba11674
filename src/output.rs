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
        draw(&tmp).with_context(|| format!("cannot draw {}", target.display()))?;
        std::fs::rename(&tmp, &target)
            .with_context(|| format!("cannot rename to {}", target.display()))?;
        Ok(())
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
    std::fs::write(&tmp, bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, target)
        .with_context(|| format!("cannot rename to {}", target.display()))?;
    Ok(())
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
