use thiserror::Error;

/// What is wrong with the data handed to a chart (traverse chart or heat map).
///
/// Checked before anything is drawn, so bad input never panics and never yields half a
/// picture. `field` names the place in the caller's terms, e.g. `posterior[4]` for a
/// [`TraverseFigure`](crate::plot::TraverseFigure) or `images[4].posterior` for a
/// [`ReportData`](crate::report::ReportData); positions are 0-based.
///
/// ```
/// use downlink_report::chart::ChartError;
/// let e = ChartError::LengthMismatch {
///     field: "classification".into(),
///     expected: 30,
///     got: 29,
///     per: "image",
/// };
/// assert_eq!(e.to_string(), "classification: expected 30 entries (one per image), got 29");
/// ```
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ChartError {
    /// A field that must not be empty is empty (no images, no states, no grid columns).
    #[error("{field}: empty, nothing to draw")]
    Empty {
        /// The field, e.g. `posterior`, `images` or `xs`.
        field: String,
    },
    /// More states than there are distinguishable colours for.
    #[error("{states} states to draw, at most {max} are supported (one colour each)")]
    TooManyStates {
        /// Number of states given.
        states: usize,
        /// The most that are drawn.
        max: usize,
    },
    /// A field has the wrong number of entries.
    #[error("{field}: expected {expected} entries (one per {per}), got {got}")]
    LengthMismatch {
        /// The field, e.g. `classification`, `posterior[3]` or `values[2]`.
        field: String,
        /// The length implied by the rest of the data.
        expected: usize,
        /// The length found.
        got: usize,
        /// What one entry stands for: `image`, `state`, `column of xs`, `row of ys`.
        per: &'static str,
    },
    /// A state index is out of range.
    #[error("{field} = {value} is out of range: expected a state index below {limit}")]
    IndexOutOfRange {
        /// The entry, e.g. `truth[7]` or `images[7].viterbi`.
        field: String,
        /// Position of the image (0-based).
        position: usize,
        /// The index found.
        value: usize,
        /// The number of states.
        limit: usize,
    },
    /// A selection names an image that is not drawn.
    #[error("{field}[{position}] = {index}: no such image")]
    UnknownImage {
        /// The selection, e.g. `selected`, `comparison` or `scores[2].selected`.
        field: String,
        /// Position of the entry in the selection.
        position: usize,
        /// The image index found.
        index: usize,
    },
    /// A number is NaN, infinite or outside its allowed range.
    #[error("{field}: value {value} is invalid, expected {expected}")]
    InvalidValue {
        /// Where the value is, e.g. `posterior[4][1]` or `images[2].entropy_after_bits`.
        field: String,
        /// The value found.
        value: f64,
        /// What was expected, e.g. `a probability in [0, 1]`.
        expected: String,
    },
    /// A probability vector does not sum to 1.
    #[error("{field}: probabilities sum to {sum}, expected 1 (within {tolerance})")]
    NotNormalised {
        /// The field, e.g. `posterior[4]`.
        field: String,
        /// The sum found.
        sum: f64,
        /// The tolerance allowed.
        tolerance: f64,
    },
    /// Image indices are not strictly ascending (the images must be in traverse order).
    #[error(
        "images[{position}].index = {index} does not follow {previous}: images must be in \
         traverse order with distinct indices"
    )]
    NotInTraverseOrder {
        /// Position of the offending image.
        position: usize,
        /// Its index.
        index: usize,
        /// The index of the image before it.
        previous: usize,
    },
    /// Grid coordinates are not strictly ascending.
    #[error("{field}: not strictly ascending at index {index} ({previous} then {value})")]
    NotAscending {
        /// `xs` or `ys`.
        field: String,
        /// Index of the first entry not above its predecessor.
        index: usize,
        /// The entry before it.
        previous: f64,
        /// The entry itself.
        value: f64,
    },
    /// Every value of a heat map is NaN (no data), so there is no colour scale to draw.
    #[error("{field}: all {cells} cells are NaN (no data), nothing to colour")]
    NoData {
        /// The field, `values`.
        field: String,
        /// Number of cells in the grid.
        cells: usize,
    },
}
