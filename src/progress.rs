//! Progress of long waits: a bar on a terminal, whole lines every few seconds in a log file
//! (no `\r` redraws where nobody sees them redrawn), nothing when quiet.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Seconds between the lines of progress written to a non-terminal.
const LINE_INTERVAL_S: f64 = 10.0;

/// A progress display: a bar of `len` steps, or lines.
#[derive(Clone)]
pub struct Progress {
    bar: ProgressBar,
    /// Line mode: the time of the last line, if one was written (None: bar mode or quiet).
    lines: Option<Arc<Mutex<Option<Instant>>>>,
    /// What the line mode prints before each message.
    label: String,
}

impl Progress {
    /// A bar of `len` positions drawn with `template` on a terminal; lines labelled `label`
    /// on another stderr; nothing when `quiet`.
    pub fn new(quiet: bool, len: u64, template: &str, label: &str) -> Progress {
        let terminal = std::io::stderr().is_terminal();
        let bar = if quiet || !terminal {
            ProgressBar::hidden()
        } else {
            ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr_with_hz(4))
        };
        bar.set_style(ProgressStyle::with_template(template).expect("valid template"));
        let lines = (!quiet && !terminal).then(|| Arc::new(Mutex::new(None)));
        Progress {
            bar,
            lines,
            label: label.into(),
        }
    }

    /// Sets the position and the message; in line mode prints the message as a line at most
    /// every [`LINE_INTERVAL_S`] seconds.
    pub fn set(&self, pos: u64, msg: String) {
        self.bar.set_position(pos);
        self.message(msg);
    }

    /// Sets the message alone (in line mode: a line at most every [`LINE_INTERVAL_S`] s).
    pub fn message(&self, msg: String) {
        if let Some(last) = &self.lines {
            let mut last = last.lock().unwrap_or_else(|p| p.into_inner());
            if last.is_none_or(|t| t.elapsed().as_secs_f64() >= LINE_INTERVAL_S) {
                *last = Some(Instant::now());
                eprintln!("{}{msg}", self.label);
            }
        } else {
            self.bar.set_message(msg);
        }
    }

    /// A line above the bar (or a line of its own).
    pub fn println(&self, line: String) {
        if self.lines.is_some() {
            eprintln!("{line}");
        } else {
            self.bar.println(line);
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }

    /// Leaves the bar as it is (a stopped run).
    pub fn abandon(&self) {
        self.bar.abandon();
    }
}

/// Where a run reports its progress as a short line (`t = … s of … s`), for a caller that
/// shows it beside its own (a sweep's bar, design's lines).
pub type Reporter = Arc<dyn Fn(&str) + Send + Sync>;
