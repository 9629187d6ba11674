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
    wait_for(py, work, None)
}

/// [`interruptible`] for work that can be asked to stop and then leaves resumable state (a
/// sweep): on a signal `stop` is called, the work is waited for until it has stopped, and the
/// signal's exception is raised then.
pub fn stoppable<R: Send + 'static>(
    py: Python<'_>,
    work: impl FnOnce() -> R + Send + 'static,
    stop: fn(),
) -> PyResult<R> {
    wait_for(py, work, Some(stop))
}

/// Runs `work` on its own thread and waits for it, looking for signals between slices; with
/// `stop`, a signal stops the work instead of abandoning it.
fn wait_for<R: Send + 'static>(
    py: Python<'_>,
    work: impl FnOnce() -> R + Send + 'static,
    stop: Option<fn()>,
) -> PyResult<R> {
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        let _ = tx.send(work());
    });
    let mut rx = rx;
    let mut signalled: Option<PyErr> = None;
    loop {
        // The receiver travels into the GIL-free wait and back (it is Send, not Sync).
        let (received, back) = py.allow_threads(move || (rx.recv_timeout(SIGNAL_POLL), rx));
        rx = back;
        match received {
            Ok(result) => return signalled.map_or(Ok(result), Err),
            Err(RecvTimeoutError::Timeout) if signalled.is_none() => {
                if let Err(e) = py.check_signals() {
                    let Some(stop) = stop else {
                        return Err(e);
                    };
                    stop();
                    signalled = Some(e);
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => {
                return Err(signalled.unwrap_or_else(|| {
                    computation_error(
                        "the computation stopped with an internal error (its message is on stderr)",
                    )
                }))
            }
        }
    }
}
