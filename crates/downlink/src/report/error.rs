use std::path::PathBuf;
use thiserror::Error;

/// Errors of building a report.
///
/// The first variants are about the data handed to [`render_html`] (checked before anything is
/// written, so bad input never panics and never yields half a page); the last three are
/// failures of [`thumbnail`] reading, decoding or encoding an image, and name the file. Fields
/// are named as in [`ReportData`]; `image` is the position in [`ReportData::images`] (0-based),
/// not the image's traverse index, unless a message says `index`.
///
/// ```
/// use downlink::report::ReportError;
/// let e = ReportError::LengthMismatch {
///     field: "images[3].posterior".into(),
///     expected: 3,
///     got: 2,
/// };
/// assert_eq!(e.to_string(), "images[3].posterior: expected 3 entries (one per state), got 2");
/// ```
///
/// [`render_html`]: super::render_html
/// [`thumbnail`]: super::thumbnail()
/// [`ReportData`]: super::ReportData
/// [`ReportData::images`]: super::ReportData::images
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ReportError {
    /// A field that must not be empty is empty (no images, no states).
    #[error("{field}: empty, nothing to report")]
    Empty {
        /// The field, `images` or `states`.
        field: String,
    },
    /// More states than the report has distinguishable colours for.
    #[error("{states} states to report, at most {max} are supported (one colour each)")]
    TooManyStates {
        /// Number of states given.
        states: usize,
        /// The most this module colours.
        max: usize,
    },
    /// A per-state vector has the wrong number of entries.
    #[error("{field}: expected {expected} entries (one per state), got {got}")]
    LengthMismatch {
        /// The field, e.g. `images[3].posterior` or `images[0].class_probabilities`.
        field: String,
        /// The number of states.
        expected: usize,
        /// The length found.
        got: usize,
    },
    /// A state index is out of range.
    #[error("{field} = {value} is out of range: expected a state index below {limit}")]
    StateOutOfRange {
        /// The field, e.g. `images[7].viterbi` or `images[7].truth`.
        field: String,
        /// The index found.
        value: usize,
        /// The number of states.
        limit: usize,
    },
    /// A number is NaN, infinite or outside its allowed range.
    #[error("{field}: value {value} is invalid, expected {expected}")]
    InvalidValue {
        /// Where the value is, e.g. `images[4].posterior[1]` or `scores[2].label_error`.
        field: String,
        /// The value found.
        value: f64,
        /// What was expected, e.g. `a probability in [0, 1]`.
        expected: String,
    },
    /// A probability vector does not sum to 1.
    #[error("{field}: probabilities sum to {sum}, expected 1 (within {tolerance})")]
    NotNormalised {
        /// The field, e.g. `images[4].posterior`.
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
        /// Position of the offending image in `images`.
        position: usize,
        /// Its index.
        index: usize,
        /// The index of the image before it.
        previous: usize,
    },
    /// A method's selection names an image index that is not in the report.
    #[error("scores[{score}] ({method}): selected image index {index} is not among the images")]
    UnknownImage {
        /// Position of the score in `scores`.
        score: usize,
        /// Its method name.
        method: String,
        /// The image index that was not found.
        index: usize,
    },
    /// The reported method's score lists other images than those flagged `selected`.
    #[error(
        "method {method}: scores list {in_scores} returned images, the images flag \
         {in_images} (first difference at image index {first_difference})"
    )]
    SelectionMismatch {
        /// The reported method.
        method: String,
        /// Number of images in its score's `selected`.
        in_scores: usize,
        /// Number of images with `selected = true`.
        in_images: usize,
        /// The smallest image index in one set and not the other.
        first_difference: usize,
    },
    /// A thumbnail claims a format other than JPEG or PNG, or has no pixels.
    #[error("images[{image}].thumbnail: {reason}")]
    InvalidThumbnail {
        /// Position of the image in `images`.
        image: usize,
        /// What is wrong.
        reason: String,
    },
    /// [`thumbnail`](super::thumbnail()) was asked for a size of 0 pixels.
    #[error("thumbnail size must be at least 1 pixel, got {max_side}")]
    ThumbnailSize {
        /// The size asked for.
        max_side: u32,
    },
    /// An image file could not be opened or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An image file could not be decoded as PNG or JPEG.
    #[error("{}: not a decodable PNG or JPEG image: {message}", path.display())]
    Decode {
        /// The file.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
    /// A thumbnail could not be encoded.
    #[error("{}: thumbnail encoding failed: {message}", path.display())]
    Encode {
        /// The source file of the thumbnail.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
}
