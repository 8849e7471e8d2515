use crate::hmm::HmmError;
use crate::select::SelectError;
use thiserror::Error;

/// Errors of scoring returns against the truth.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum EvalError {
    /// The model or the evidence.
    #[error(transparent)]
    Model(#[from] HmmError),
    /// The budget or constraints.
    #[error(transparent)]
    Select(#[from] SelectError),
    /// A parameter of the protocol.
    #[error("{name}: {reason}")]
    InvalidParameter {
        /// The parameter, as the CLI spells it (e.g. `--window`).
        name: &'static str,
        /// What was wrong.
        reason: String,
    },
    /// Inputs of different lengths, or labels outside the model.
    #[error("{what}: expected {expected}, got {got}")]
    Shape {
        /// Which input.
        what: &'static str,
        /// What was expected.
        expected: String,
        /// What was given.
        got: String,
    },
}
