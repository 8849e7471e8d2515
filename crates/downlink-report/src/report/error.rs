use crate::chart::ChartError;
use std::path::PathBuf;
use thiserror::Error;

/// Errors of building a report.
///
/// The first variants are about the data handed to [`render_html`] (checked before anything is
/// written, so bad input never panics and never yields half a page): [`ReportError::Chart`]
/// for everything the chart core checks, then the checks of the report alone. The last three
/// are failures of [`thumbnail`] reading, decoding or encoding an image, and name the file.
/// Fields are named as in [`ReportData`]; `image` is the position in [`ReportData::images`]
/// (0-based), not the image's traverse index, unless a message says `index`.
///
/// ```
/// use downlink_report::chart::ChartError;
/// use downlink_report::report::ReportError;
/// let e = ReportError::from(ChartError::LengthMismatch {
///     field: "images[3].posterior".into(),
///     expected: 3,
///     got: 2,
///     per: "state",
/// });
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
    /// The data of the traverse chart (states, images, posteriors, labels, entropies,
    /// selections) or a number of the header is inconsistent; see [`ChartError`].
    #[error(transparent)]
    Chart(#[from] ChartError),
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
    /// The send order (priorities, reasons or the prefix curve) is inconsistent.
    #[error("{field}: {reason}")]
    SendOrder {
        /// The field, e.g. `images[3].priority` or `priority_curve[2].images`.
        field: String,
        /// What is wrong.
        reason: String,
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
