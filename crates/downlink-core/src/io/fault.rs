//! Fault injection for the writers of [`write_atomic`](super::write_atomic) and
//! [`write_set`](super::write_set): a test arms a fault at the `n`-th file-system step from
//! now, and that step fails, panics or aborts the process instead of running.
//!
//! The steps, in order, are: for [`write_set`](super::write_set), writing each new file into
//! the staging folder (create, write, sync: one step a file), hard-linking each kept file, the
//! exchange of the folders, then the removal of the old set; for
//! [`write_atomic`](super::write_atomic), writing the temporary file, then its rename. The
//! counter is process-wide, so tests that arm it run one at a time (one test binary of their
//! own). The `downlink` binary arms it from the environment variable `DOWNLINK_FAULT=N:MODE`
//! (`MODE` = `error` or `abort`) so that integration tests can kill a real run at any step;
//! unset, nothing is ever injected and each step costs one atomic load.
//!
//! ```
//! use downlink_core::io::fault::{arm, disarm, Fault};
//! let dir = std::env::temp_dir().join(format!("downlink-doc-fault-{}", std::process::id()));
//! let out = dir.join("set");
//! arm(2, Fault::Error); // the second file of the set fails
//! let e = downlink_core::io::write_set(&out, &[("a", b"1".as_slice()), ("b", b"1")]).unwrap_err();
//! assert!(e.to_string().contains("injected fault"), "{e}");
//! assert!(!out.exists()); // nothing half-written
//! disarm();
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```

use std::io;
use std::sync::atomic::{AtomicU64, AtomicU8, Ordering};

/// What an armed step does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Fault {
    /// The step returns an I/O error ("injected fault"), as a full disk would.
    Error,
    /// The step panics: the writer stops where it is and runs no clean-up, as if the process
    /// were killed at that moment (a test catches the unwind and inspects the folder).
    Panic,
    /// The process aborts (`SIGABRT`): a real kill at that step.
    Abort,
}

/// Steps left before the armed one (0 = not armed).
static COUNTDOWN: AtomicU64 = AtomicU64::new(0);
/// The armed [`Fault`], as 0, 1, 2.
static MODE: AtomicU8 = AtomicU8::new(0);

/// Arms `fault` at the `step`-th file-system step from now (1 = the next one); `step = 0`
/// disarms. Only one fault is armed at a time; it fires once.
pub fn arm(step: u64, fault: Fault) {
    let mode = match fault {
        Fault::Error => 0,
        Fault::Panic => 1,
        Fault::Abort => 2,
    };
    MODE.store(mode, Ordering::SeqCst);
    COUNTDOWN.store(step, Ordering::SeqCst);
}

/// Disarms any armed fault.
pub fn disarm() {
    COUNTDOWN.store(0, Ordering::SeqCst);
}

/// Arms a fault from a `N:MODE` specification (`MODE` = `error`, `panic` or `abort`), as the
/// `DOWNLINK_FAULT` environment variable of the binary gives it; `None` for anything else.
///
/// ```
/// use downlink_core::io::fault::{parse, Fault};
/// assert_eq!(parse("3:abort"), Some((3, Fault::Abort)));
/// assert_eq!(parse("1:error"), Some((1, Fault::Error)));
/// assert_eq!(parse("x"), None);
/// ```
pub fn parse(spec: &str) -> Option<(u64, Fault)> {
    let (n, mode) = spec.split_once(':')?;
    let fault = match mode {
        "error" => Fault::Error,
        "panic" => Fault::Panic,
        "abort" => Fault::Abort,
        _ => return None,
    };
    Some((n.trim().parse().ok()?, fault))
}

/// One file-system step named `what`: fails, panics or aborts when it is the armed one.
pub(crate) fn step(what: &str) -> io::Result<()> {
    if COUNTDOWN.load(Ordering::Relaxed) == 0 {
        return Ok(());
    }
    let before = COUNTDOWN.fetch_update(Ordering::SeqCst, Ordering::SeqCst, |c| c.checked_sub(1));
    if before != Ok(1) {
        return Ok(());
    }
    match MODE.load(Ordering::SeqCst) {
        0 => Err(io::Error::other(format!("injected fault at {what}"))),
        1 => panic!("injected fault at {what}"),
        _ => std::process::abort(),
    }
}
