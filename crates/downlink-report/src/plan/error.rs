use crate::report::ReportError;
use downlink_core::eval::EvalError;
use downlink_core::hmm::HmmError;
use downlink_core::select::SelectError;
use thiserror::Error;

/// Errors of making, reading or rendering a [`super::Plan`].
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum PlanError {
    /// A field of the plan breaks a rule (its path, e.g. `images[3].posterior`, and why).
    #[error("{field}: {reason}")]
    Invalid {
        /// Path of the field, e.g. `images[3].posterior`.
        field: String,
        /// What was expected and what was found.
        reason: String,
    },
    /// `plan.json` is not valid JSON or not a plan (with its line and column).
    #[error("{file}:{line}: not a downlink plan: {message}")]
    Json {
        /// The file.
        file: String,
        /// 1-based line of the problem.
        line: usize,
        /// serde_json's description (includes the column).
        message: String,
    },
    /// The model or the evidence.
    #[error(transparent)]
    Model(#[from] HmmError),
    /// The budget or constraints.
    #[error(transparent)]
    Select(#[from] SelectError),
    /// Scoring against the truth.
    #[error(transparent)]
    Eval(#[from] EvalError),
    /// A manifest, traverse or model file.
    #[error(transparent)]
    Io(#[from] downlink_core::io::IoError),
    /// Decoding or classifying an image.
    #[error(transparent)]
    Classify(#[from] downlink_texture::texture::pipeline::PipelineError),
    /// The unit map or the positions.
    #[error(transparent)]
    Map(#[from] downlink_map::MapError),
    /// A model whose states are not the classifier's classes.
    #[error("{0}")]
    Mismatch(String),
    /// Every image of a manifest was unreadable.
    #[error("{file}: no image could be read ({skipped} skipped)")]
    NoReadableImage {
        /// The manifest (or folder).
        file: String,
        /// Images skipped.
        skipped: usize,
    },
    /// An error of the plan of the traverse in `file`.
    #[error("{file}: {source}")]
    In {
        /// The manifest (or folder).
        file: String,
        /// The error.
        source: Box<PlanError>,
    },
    /// Drawing the report.
    #[error(transparent)]
    Report(#[from] ReportError),
    /// Drawing the traverse figure.
    #[cfg(feature = "plot")]
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
}

impl PlanError {
    pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        PlanError::Invalid { field: field.into(), reason: reason.into() }
    }
}
