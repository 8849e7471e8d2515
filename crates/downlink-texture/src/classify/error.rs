use thiserror::Error;

/// Errors of classifier training, cross-validation and prediction.
///
/// Parameter errors ([`ClassifyError::InvalidParameter`]) are separate from errors in the data
/// (every other variant). Non-convergence of the SMO solver is not an error: it is reported by
/// [`Svm::converged`](super::Svm::converged) and [`CvReport::unconverged`](super::CvReport).
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ClassifyError {
    /// A negative feature given to a kernel defined on non-negative vectors (histograms).
    #[error("sample {sample}: feature {feature} is {value}; the {kernel} kernel needs non-negative features")]
    NegativeFeature {
        /// Sample index (0 for a single vector given to prediction).
        sample: usize,
        /// Feature index.
        feature: usize,
        /// The value.
        value: f64,
        /// The kernel's name.
        kernel: &'static str,
    },
    /// A parameter is out of its range.
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// What was wrong, with the value.
        reason: String,
    },
    /// No samples, or feature vectors of length zero.
    #[error("empty input: {what}")]
    EmptyInput {
        /// What is empty.
        what: &'static str,
    },
    /// Two inputs that must have one entry per sample (or per class) differ in length.
    #[error("{what}: expected {expected} entries, got {got}")]
    LengthMismatch {
        /// Which input.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A feature vector has a different length from the first one (or from the model's).
    #[error("sample {sample}: feature vector has {got} entries, expected {expected}")]
    RaggedFeatures {
        /// Sample index (0 for a single vector given to prediction).
        sample: usize,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A feature is NaN or infinite.
    #[error("sample {sample} feature {feature}: value must be finite, got {value}")]
    NonFiniteFeature {
        /// Sample index (0 for a single vector given to prediction).
        sample: usize,
        /// Feature index.
        feature: usize,
        /// The value.
        value: f64,
    },
    /// A label is not the index of a class.
    #[error("sample {sample}: label {label} is out of range ({classes} classes)")]
    LabelOutOfRange {
        /// Sample index.
        sample: usize,
        /// The label.
        label: usize,
        /// Number of classes.
        classes: usize,
    },
    /// Fewer than two classes were named.
    #[error("a classifier needs at least 2 classes, got {classes}")]
    TooFewClasses {
        /// Number of class names.
        classes: usize,
    },
    /// Two class names coincide.
    #[error("duplicate class name {name:?}")]
    DuplicateClassName {
        /// The name.
        name: String,
    },
    /// A class has too few samples for the requested operation.
    #[error("class {class:?} has {count} samples, at least {needed} are needed ({reason})")]
    ClassTooSmall {
        /// Class name.
        class: String,
        /// Its number of samples.
        count: usize,
        /// The minimum.
        needed: usize,
        /// Why that many are needed.
        reason: &'static str,
    },
    /// Grouped cross-validation needs at least two distinct groups.
    #[error("grouped cross-validation needs at least 2 distinct groups, got {groups}")]
    TooFewGroups {
        /// Number of distinct groups.
        groups: usize,
    },
    /// A stored model is inconsistent (for example a support-vector index out of range).
    #[error("invalid model: {reason}")]
    InvalidModel {
        /// What was wrong.
        reason: String,
    },
}
