//! Work without the GIL that Ctrl-C can interrupt: the work runs on a thread of its own while
//! the calling thread waits in slices of 50 ms, checking Python's signals between them.

use crate::errors::computation_error;
use pyo3::prelude::*;
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::time::Duration;

/// How often a waiting call looks for Ctrl-C.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// Runs `work` on a thread of its own without the GIL and returns its result. A
/// `KeyboardInterrupt` (or any exception a signal handler raises) returns at once; the
/// abandoned work then finishes in the background and its result is dropped.
pub fn interruptible<R: Send + 'static>(
    py: Python<'_>,
    work: impl FnOnce() -> R + Send + 'static,
) -> PyResult<R> {
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        let _ = tx.send(work());
    });
    let mut rx = rx;
    loop {
        // The receiver travels into the GIL-free wait and back (it is Send, not Sync).
        let (received, back) = py.allow_threads(move || (rx.recv_timeout(SIGNAL_POLL), rx));
        rx = back;
        match received {
            Ok(result) => return Ok(result),
            Err(RecvTimeoutError::Timeout) => py.check_signals()?,
            Err(RecvTimeoutError::Disconnected) => {
                return Err(computation_error(
                    "the computation stopped with an internal error (its message is on stderr)",
                ))
            }
        }
    }
}
