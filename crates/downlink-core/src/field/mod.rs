//! [`FieldError`]: a value that breaks an invariant of its type, with the path of the field at
//! fault, and the checks shared by the types that are read from files.
//!
//! Every type read from a file (a [`Matrix`](crate::Matrix) here; the textons, the SVM and the
//! texture classifier of `downlink-texture`, ...) has one checking
//! function, used by its constructor and by deserialisation alike. A value nested in another is
//! checked by the outer type, which prefixes its own field name with [`FieldError::within`]; so
//! the message names the full path from the top of the file:
//!
//! ```
//! use downlink_core::FieldError;
//! let e = FieldError::expected("dim", "at least 1", 0).within("textons");
//! assert_eq!(e.to_string(), "textons.dim: expected at least 1, got 0");
//! let e = FieldError::expected("", "16 entries", 18).within_index(3).within("support_vectors");
//! assert_eq!(e.path(), "support_vectors[3]");
//! ```
//!
//! The error type is in `error.rs`, the shared checks in `checks.rs`; both are re-exported
//! here.

mod checks;
mod error;

pub use checks::{
    all_finite, count, distribution, finite, number, positive, stochastic_rows, sum_text,
    unique_names, unit_interval,
};
pub use error::FieldError;
