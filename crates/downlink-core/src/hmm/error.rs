use thiserror::Error;

/// Errors of model construction and inference.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum HmmError {
    /// Fewer than two states.
    #[error("a model needs at least 2 states, got {0}")]
    TooFewStates(usize),
    /// A matrix or vector has the wrong shape.
    #[error("{what}: expected {expected}, got {got}")]
    Shape {
        /// Which table.
        what: &'static str,
        /// Expected size description.
        expected: String,
        /// What was found.
        got: String,
    },
    /// A probability is negative, NaN or infinite.
    #[error(
        "{matrix} row {row} column {col}: probability must be a finite number >= 0, got {}",
        crate::field::number(*.value)
    )]
    BadProbability {
        /// Which table.
        matrix: &'static str,
        /// Row (0-based).
        row: usize,
        /// Column (0-based).
        col: usize,
        /// The offending value.
        value: f64,
    },
    /// A row of a stochastic matrix (or the initial distribution) does not sum to 1.
    #[error("{matrix} row {row} sums to {}, expected 1 (within 1e-6)", crate::field::sum_text(*.sum))]
    RowNotStochastic {
        /// Which table.
        matrix: &'static str,
        /// Row (0-based; 0 for the initial distribution).
        row: usize,
        /// The row sum.
        sum: f64,
    },
    /// Two state or symbol names coincide.
    #[error("duplicate {what} name {name:?}")]
    DuplicateName {
        /// `state` or `symbol`.
        what: &'static str,
        /// The name.
        name: String,
    },
    /// A symbol index outside the model's alphabet.
    #[error("image {t}: symbol index {symbol} is not in the model ({symbols} symbols)")]
    UnknownSymbol {
        /// Image index.
        t: usize,
        /// The index.
        symbol: usize,
        /// Alphabet size.
        symbols: usize,
    },
    /// A state index outside the model.
    #[error("image {t}: state index {state} is not in the model ({states} states)")]
    UnknownState {
        /// Image index.
        t: usize,
        /// The index.
        state: usize,
        /// Number of states.
        states: usize,
    },
    /// The model has no emission matrix but symbols were given.
    #[error("the model has no emission matrix, so discrete observations cannot be used")]
    NoEmission,
    /// Soft evidence that is negative, NaN, infinite, or zero for every state.
    #[error("image {t}: likelihood vector must be finite, >= 0 and not all zero")]
    BadLikelihood {
        /// Image index.
        t: usize,
    },
    /// The evidence has probability zero under the model from image `t` on (for example a known
    /// label that the classifier's emission matrix says could not have produced the observation).
    #[error("impossible evidence: the observations up to image {t} have probability zero under the model")]
    ImpossibleEvidence {
        /// First image at which the running likelihood became zero.
        t: usize,
    },
    /// An empty sequence.
    #[error("empty sequence: at least one image is needed")]
    EmptySequence,
    /// Invalid estimation parameters.
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// What was wrong.
        reason: String,
    },
    /// Work or memory above the shared limits ([`crate::limits`]).
    #[error(transparent)]
    Limit(#[from] crate::limits::LimitError),
}
