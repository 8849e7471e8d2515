use thiserror::Error;

/// Errors of selection and evaluation.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SelectError {
    /// The count budget exceeds the number of images that can be returned.
    #[error(
        "budget {budget} exceeds the {candidates} images that can be returned \
         ({images} images, {known} with known labels, {excluded} excluded)"
    )]
    BudgetExceedsCandidates {
        /// Requested count.
        budget: usize,
        /// Images available.
        candidates: usize,
        /// Traverse length.
        images: usize,
        /// Images with known labels.
        known: usize,
        /// Images excluded by `must_not`.
        excluded: usize,
    },
    /// More images must be returned than the budget allows.
    #[error("{must} images must be returned but the budget allows only {budget}")]
    MustExceedsBudget {
        /// Number (or total cost) of the forced images.
        must: u64,
        /// The budget.
        budget: u64,
    },
    /// An image index outside the traverse.
    #[error("image index {index} is out of range (the traverse has {len} images)")]
    IndexOutOfRange {
        /// The index.
        index: usize,
        /// Traverse length.
        len: usize,
    },
    /// The same image listed twice.
    #[error("image {0} is listed more than once")]
    Duplicate(usize),
    /// An image both required and excluded, or required although its label is known.
    #[error("image {index} cannot be returned: {reason}")]
    Conflict {
        /// The image.
        index: usize,
        /// Why.
        reason: &'static str,
    },
    /// Costs of the wrong length, or a zero cost.
    #[error("costs: {0}")]
    BadCosts(String),
    /// A method name that is none of [`super::Method::EVERY`].
    #[error(
        "unknown method {0:?}; expected optimal, periodic, random, uncertainty, greedy or demud"
    )]
    UnknownMethod(String),
    /// DEMUD or a novelty budget without what they need, or an invalid novelty budget.
    #[error("{0}")]
    Novelty(String),
    /// A cost budget too large for the exact pseudo-polynomial DP.
    #[error(
        "cost budget {budget} needs a {cells}-cell table, above the limit of {limit}; \
         express the costs in a coarser unit"
    )]
    CostBudgetTooLarge {
        /// Budget after dividing by the gcd of the costs.
        budget: u64,
        /// Table size needed.
        cells: u128,
        /// The limit.
        limit: u128,
    },
    /// The exact route was asked for but its table does not fit the memory limit.
    #[error(
        "the exact route needs about {} for {images} images, above the memory limit of {}; \
         use the banded route or raise the limit",
        crate::limits::human_bytes(*needed), crate::limits::human_bytes(*limit)
    )]
    ExactTooLarge {
        /// Estimated bytes of the exact route.
        needed: u64,
        /// Traverse length.
        images: usize,
        /// The limit.
        limit: u64,
    },
    /// An option out of its range.
    #[error("{0}")]
    BadOption(String),
    /// The machine refused the memory of the exact route's table.
    #[error(
        "the exact route's table of about {} for {images} images could not be allocated; \
         use the banded route or a smaller memory limit",
        crate::limits::human_bytes(*needed)
    )]
    OutOfMemory {
        /// Estimated bytes of the exact route.
        needed: u64,
        /// Traverse length.
        images: usize,
    },
    /// Work or memory above the shared limits ([`crate::limits`]).
    #[error(transparent)]
    Limit(#[from] crate::limits::LimitError),
}
