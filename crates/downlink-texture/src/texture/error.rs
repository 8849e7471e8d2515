use std::path::PathBuf;
use thiserror::Error;

/// Errors of the texture features: reading images, building filter banks and filtering.
///
/// Each message is one line carrying the numbers that were wrong:
///
/// ```
/// use downlink_texture::texture::{Crop, GreyImage, TextureError};
/// let img = GreyImage::new(4, 2, vec![0.0; 8]).unwrap();
/// let e = img.crop(Crop::Rows { top: 1, bottom: 3 }).unwrap_err();
/// assert_eq!(e.to_string(), "crop rows 1..3 do not fit in an image of height 2");
/// let e = GreyImage::new(4, 2, vec![0.0; 7]).unwrap_err();
/// assert!(matches!(e, TextureError::DataLength { expected: 8, got: 7, .. }));
/// ```
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum TextureError {
    /// The operating system could not read an image file.
    #[error("{}: cannot read: {source}", .path.display())]
    Io {
        /// The file, as given by the caller.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// An image file could be read but not decoded (corrupt, truncated or unsupported format).
    #[error("{}: cannot decode image: {message}", .path.display())]
    Decode {
        /// The file, as given by the caller.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
    /// An image with no pixels.
    #[error("image is empty ({width}x{height} pixels)")]
    EmptyImage {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
    },
    /// The pixel buffer does not hold `width * height` values (or that product overflows).
    #[error("a {width}x{height} image needs {expected} pixel values, got {got}")]
    DataLength {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
        /// `width * height` (saturated at `usize::MAX` on overflow).
        expected: usize,
        /// The length of the buffer.
        got: usize,
    },
    /// A pixel value is NaN or infinite.
    #[error("pixel (row {row}, column {col}) is not finite: {value}")]
    NonFinitePixel {
        /// 0-based row (row 0 is the top).
        row: usize,
        /// 0-based column.
        col: usize,
        /// The value.
        value: f64,
    },
    /// [`Crop::BottomFraction`](crate::texture::Crop::BottomFraction) outside `(0, 1]`.
    #[error("crop fraction must be in (0, 1], got {fraction}")]
    CropFraction {
        /// The fraction given.
        fraction: f64,
    },
    /// [`Crop::Rows`](crate::texture::Crop::Rows) that is empty or extends below the image.
    #[error("crop rows {top}..{bottom} do not fit in an image of height {height}")]
    CropRows {
        /// First kept row (inclusive).
        top: usize,
        /// End of the kept rows (exclusive).
        bottom: usize,
        /// Height of the image.
        height: usize,
    },
    /// A filter bank file or buffer of the wrong size.
    #[error(
        "filter bank: {got} bytes is not {filters} square filters of odd support in float64 \
         ({expected})"
    )]
    FilterBankLength {
        /// Number of filters expected.
        filters: usize,
        /// What a valid length would be, e.g. `729904 bytes for support 49`.
        expected: String,
        /// The number of bytes given.
        got: usize,
    },
    /// A filter coefficient is NaN or infinite.
    #[error("filter {filter}: coefficient {index} is not finite: {value}")]
    NonFiniteCoefficient {
        /// 0-based filter index.
        filter: usize,
        /// 0-based row-major index inside the filter.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A filter that is not a `support x support` square with odd `support`.
    #[error(
        "filter has {len} coefficients, expected support x support with odd support {support}"
    )]
    FilterShape {
        /// The support given.
        support: usize,
        /// The number of coefficients given.
        len: usize,
    },
    /// An image file whose header claims more pixels than [`MAX_IMAGE_SIDE`] on a side or
    /// [`MAX_IMAGE_PIXELS`] in all: refused before anything is decoded.
    ///
    /// [`MAX_IMAGE_SIDE`]: super::limits::MAX_IMAGE_SIDE
    /// [`MAX_IMAGE_PIXELS`]: super::limits::MAX_IMAGE_PIXELS
    #[error(
        "{}: image of {width}x{height} pixels is larger than the limit of {} pixels on a side \
         and {} pixels in all; downscale it first",
        .path.display(), super::limits::MAX_IMAGE_SIDE, super::limits::MAX_IMAGE_PIXELS
    )]
    ImageDimensions {
        /// The file, as given by the caller.
        path: PathBuf,
        /// Width in pixels, as the file's header states it.
        width: u32,
        /// Height in pixels, as the file's header states it.
        height: u32,
    },
    /// The image is too large for the FFT buffers (their sizes overflow `usize`).
    #[error("image of {width}x{height} pixels is too large to filter")]
    ImageTooLarge {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
    },
}
