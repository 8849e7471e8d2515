//! Long library calls that Ctrl-C stops.
//!
//! [`interruptible`] runs the library's work in a worker thread while the calling thread,
//! with the interpreter released, waits for it in steps of [`POLL`] and between steps lets
//! Python handle its signals (`PyErr_CheckSignals`). A Ctrl-C (or any signal handler that
//! raises) thus ends the call at once with that exception, however long the work would take;
//! the worker runs on to its end in the background and its answer is dropped. The work owns
//! everything it uses (no Python object), so that it can outlive the call.

use pyo3::panic::PanicException;
use pyo3::prelude::*;
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError};
use std::time::Duration;

/// How often the waiting thread checks for signals.
pub const POLL: Duration = Duration::from_millis(50);

/// What the worker sends back: its answer, or the text of its panic.
type Answer<T> = Result<T, String>;

/// Runs `work` in a worker thread and returns its answer; a signal handler's exception (a
/// `KeyboardInterrupt` on Ctrl-C) raised while it runs is returned at once instead. Other
/// Python threads run meanwhile. A panic in `work` is raised as pyo3's `PanicException`.
///
/// # Errors
/// The exception of a signal handler, a panic of the work, or a `DownlinkError` when no
/// thread can be started.
pub fn interruptible<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce() -> T + Send + 'static,
{
    let (tx, rx) = sync_channel::<Answer<T>>(1);
    std::thread::Builder::new()
        .name("downlink-work".into())
        .spawn(move || {
            let answer = std::panic::catch_unwind(std::panic::AssertUnwindSafe(work))
                .map_err(|p| panic_text(p.as_ref()));
            // The caller may have gone (interrupted): then the answer is dropped.
            let _ = tx.send(answer);
        })
        .map_err(|e| crate::convert::error(format!("cannot start a worker thread: {e}")))?;
    let mut rx: Receiver<Answer<T>> = rx;
    loop {
        // The receiver moves in and out: it is Send but not Sync.
        let (got, back) = py.detach(move || (rx.recv_timeout(POLL), rx));
        rx = back;
        match got {
            Ok(Ok(v)) => return Ok(v),
            Ok(Err(text)) => return Err(PanicException::new_err(text)),
            Err(RecvTimeoutError::Timeout) => py.check_signals()?,
            Err(RecvTimeoutError::Disconnected) => {
                return Err(PanicException::new_err("the worker thread ended without an answer"))
            }
        }
    }
}

/// The message of a panic payload.
fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    match (p.downcast_ref::<&str>(), p.downcast_ref::<String>()) {
        (Some(s), _) => (*s).to_owned(),
        (_, Some(s)) => s.clone(),
        _ => "a panic in the library".to_owned(),
    }
}
