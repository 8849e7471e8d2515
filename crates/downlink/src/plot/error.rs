use thiserror::Error;

/// Errors of drawing a figure.
///
/// The first variants are about the data handed in (checked before anything is drawn, so a bad
/// input never panics and never yields a half-drawn figure); the last three are run-time
/// failures of the drawing or encoding itself. Fields are named as in [`TraverseFigure`] and
/// [`Heatmap`]; indices in messages are 0-based, like the image indices they refer to.
///
/// ```
/// use downlink::plot::PlotError;
/// let e = PlotError::LengthMismatch { field: "classification".into(), expected: 30, got: 29 };
/// assert_eq!(e.to_string(), "classification: expected 30 entries (one per image), got 29");
/// ```
///
/// [`TraverseFigure`]: super::TraverseFigure
/// [`Heatmap`]: super::Heatmap
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum PlotError {
    /// A field that must not be empty is empty (no images, no states, no grid columns...).
    #[error("{field}: empty, nothing to draw")]
    Empty {
        /// The field, e.g. `posterior` or `xs`.
        field: String,
    },
    /// A field has the wrong number of entries.
    #[error("{field}: expected {expected} entries (one per {per}), got {got}", per = per(field))]
    LengthMismatch {
        /// The field, e.g. `classification`, `posterior columns` or `values[3]`.
        field: String,
        /// The length implied by the rest of the figure.
        expected: usize,
        /// The length found.
        got: usize,
    },
    /// An image or state index is out of range.
    #[error("{field}[{position}] = {value} is out of range: expected less than {limit}")]
    IndexOutOfRange {
        /// The field, e.g. `selected` or `truth`.
        field: String,
        /// Position of the bad entry inside the field.
        position: usize,
        /// The index found.
        value: usize,
        /// The exclusive upper bound (number of images or of states).
        limit: usize,
    },
    /// A number is NaN, infinite or outside its allowed range.
    #[error("{field}: value {value} is invalid, expected {expected}")]
    InvalidValue {
        /// Where the value is, e.g. `posterior[4][1]` or `values[2][0]`.
        field: String,
        /// The value found.
        value: f64,
        /// What was expected, e.g. `a probability in [0, 1]`.
        expected: &'static str,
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
    /// More states than the figure has distinguishable colours for.
    #[error("{states} states to draw, at most {max} are supported")]
    TooManyStates {
        /// Number of states asked for.
        states: usize,
        /// The most this module draws.
        max: usize,
    },
    /// The bundled font could not be loaded (a build problem, not an input problem).
    #[error("the bundled DejaVu font could not be loaded")]
    Font,
    /// The drawing backend failed.
    #[error("drawing failed: {message}")]
    Draw {
        /// The backend's message.
        message: String,
    },
    /// PNG encoding failed.
    #[error("PNG encoding failed: {message}")]
    Encode {
        /// The encoder's message.
        message: String,
    },
}

/// What one entry of a field stands for, for [`PlotError::LengthMismatch`] messages.
fn per(field: &str) -> &'static str {
    if field.starts_with("posterior columns") {
        "state"
    } else if field.starts_with("values[") {
        "column of xs"
    } else if field == "values" {
        "row of ys"
    } else {
        "image"
    }
}

/// Converts a plotters drawing error.
pub(crate) fn draw_err<E: std::error::Error + Send + Sync>(
    e: plotters::drawing::DrawingAreaErrorKind<E>,
) -> PlotError {
    PlotError::Draw { message: e.to_string() }
}
