//! Greyscale images as `f64` rasters: loading, luminance, cropping and normalisation.
//!
//! # References
//! * M. Varma and A. Zisserman, "A statistical approach to texture classification from single
//!   images", IJCV 62(1-2), 2005: images are converted to grey and normalised to zero mean and
//!   unit standard deviation before filtering.
//! * ITU-R Recommendation BT.601: the luma weights `0.299 R + 0.587 G + 0.114 B`.

use super::TextureError;
use std::path::Path;

pub use super::limits::{image_size_allowed, MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE};

/// Most bytes the decoder may allocate for one image (the `image` crate's limit): 8 bytes per
/// pixel of the largest image allowed (16-bit RGBA), plus room for the decoder's own buffers.
const MAX_DECODER_ALLOC: u64 = 8 * MAX_IMAGE_PIXELS + (64 << 20);

/// A greyscale image: `height` rows of `width` values, row-major, row 0 at the top.
///
/// The pixel at row `r`, column `c` is `data[r * width + c]`. Every value is finite and the image
/// has at least one pixel; the constructors check both, so the filtering code never has to.
///
/// ```
/// use downlink_texture::texture::GreyImage;
/// let img = GreyImage::new(3, 2, vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0]).unwrap();
/// assert_eq!((img.width(), img.height()), (3, 2));
/// assert_eq!(img.get(1, 0), 3.0); // row 1 (the bottom row), column 0
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct GreyImage {
    width: usize,
    height: usize,
    data: Vec<f64>,
}

/// Which rows of an image to keep; see [`GreyImage::crop`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Crop {
    /// The whole image.
    Full,
    /// The bottom `fraction` of the rows, `fraction` in `(0, 1]`: `max(1, round(fraction * h))`
    /// rows. The default, `BottomFraction(0.5)`, keeps the terrain just in front of the rover
    /// (the half of a Navcam frame that the AI4Mars labels describe).
    BottomFraction(f64),
    /// Rows `top..bottom` (half-open, 0-based, row 0 at the top); needs `top < bottom <= h`.
    Rows {
        /// First kept row (inclusive).
        top: usize,
        /// End of the kept rows (exclusive).
        bottom: usize,
    },
}

impl Default for Crop {
    /// `Crop::BottomFraction(0.5)`.
    fn default() -> Self {
        Crop::BottomFraction(0.5)
    }
}

impl Crop {
    /// The half-open row range `top..bottom` this crop keeps in an image of `height` rows.
    ///
    /// # Errors
    /// [`TextureError::CropFraction`] for a fraction outside `(0, 1]` (or NaN),
    /// [`TextureError::CropRows`] for an empty range or one that extends below the image.
    ///
    /// ```
    /// use downlink_texture::texture::Crop;
    /// assert_eq!(Crop::default().rows(256).unwrap(), (128, 256));
    /// assert_eq!(Crop::BottomFraction(0.3).rows(10).unwrap(), (7, 10));
    /// assert!(Crop::BottomFraction(0.0).rows(10).is_err());
    /// ```
    pub fn rows(&self, height: usize) -> Result<(usize, usize), TextureError> {
        match *self {
            Crop::Full => Ok((0, height)),
            Crop::BottomFraction(fraction) => {
                if !(fraction > 0.0 && fraction <= 1.0) {
                    return Err(TextureError::CropFraction { fraction });
                }
                // fraction <= 1 keeps the product within 0..=height.
                let kept = ((fraction * height as f64).round() as usize).clamp(1, height.max(1));
                Ok((height - kept, height))
            }
            Crop::Rows { top, bottom } => {
                if top < bottom && bottom <= height {
                    Ok((top, bottom))
                } else {
                    Err(TextureError::CropRows { top, bottom, height })
                }
            }
        }
    }
}

impl GreyImage {
    /// An image from row-major pixel values (row 0 at the top).
    ///
    /// # Errors
    /// [`TextureError::EmptyImage`] when `width` or `height` is 0,
    /// [`TextureError::DataLength`] when `data.len() != width * height`,
    /// [`TextureError::NonFinitePixel`] for a NaN or infinite value.
    pub fn new(width: usize, height: usize, data: Vec<f64>) -> Result<GreyImage, TextureError> {
        if width == 0 || height == 0 {
            return Err(TextureError::EmptyImage { width, height });
        }
        let expected = width.saturating_mul(height);
        if data.len() != expected {
            return Err(TextureError::DataLength { width, height, expected, got: data.len() });
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(TextureError::NonFinitePixel {
                row: i / width,
                col: i % width,
                value: data[i],
            });
        }
        Ok(GreyImage { width, height, data })
    }

    /// The luminance of a decoded image, in `[0, 1]` for integer formats.
    ///
    /// Grey images (`L8`, `La8`, `L16`, `La16`) keep their value divided by the format's maximum
    /// (255 or 65535). Colour images are converted with the ITU-R BT.601 luma weights on the
    /// stored (gamma-encoded) values, `Y = 0.299 R + 0.587 G + 0.114 B` (the weights of MATLAB's
    /// `rgb2gray`, which the reference MR8 code was used with); alpha is ignored. An RGB image
    /// with three equal channels (how the AI4Mars Navcam frames are stored) gives exactly its
    /// grey value, up to rounding, because the weights sum to 1.
    ///
    /// # Errors
    /// [`TextureError::EmptyImage`] for a 0-pixel image, [`TextureError::NonFinitePixel`] for a
    /// float image holding NaN or infinity.
    ///
    /// ```
    /// use downlink_texture::texture::GreyImage;
    /// let rgb = image::RgbImage::from_raw(2, 1, vec![255, 0, 0, 51, 51, 51]).unwrap();
    /// let img = GreyImage::from_dynamic(&image::DynamicImage::ImageRgb8(rgb)).unwrap();
    /// approx::assert_abs_diff_eq!(img.get(0, 0), 0.299, epsilon = 1e-7); // pure red
    /// approx::assert_abs_diff_eq!(img.get(0, 1), 0.2, epsilon = 1e-7); // grey 51/255
    /// ```
    pub fn from_dynamic(img: &::image::DynamicImage) -> Result<GreyImage, TextureError> {
        use ::image::DynamicImage as D;
        let (w, h) = (img.width() as usize, img.height() as usize);
        let data: Vec<f64> = match img {
            D::ImageLuma8(b) => b.as_raw().iter().map(|&v| f64::from(v) / 255.0).collect(),
            D::ImageLumaA8(b) => {
                b.as_raw().chunks_exact(2).map(|p| f64::from(p[0]) / 255.0).collect()
            }
            D::ImageLuma16(b) => b.as_raw().iter().map(|&v| f64::from(v) / 65535.0).collect(),
            D::ImageLumaA16(b) => {
                b.as_raw().chunks_exact(2).map(|p| f64::from(p[0]) / 65535.0).collect()
            }
            D::ImageRgb8(b) => rgb_luma(b.as_raw(), 3, 255.0),
            D::ImageRgba8(b) => rgb_luma(b.as_raw(), 4, 255.0),
            D::ImageRgb16(b) => rgb_luma(b.as_raw(), 3, 65535.0),
            D::ImageRgba16(b) => rgb_luma(b.as_raw(), 4, 65535.0),
            other => rgb_luma(other.to_rgb32f().as_raw(), 3, 1.0),
        };
        GreyImage::new(w, h, data)
    }

    /// Reads and decodes a PNG or JPEG file (format guessed from the content, then the name) and
    /// converts it with [`GreyImage::from_dynamic`].
    ///
    /// The dimensions in the file's header are checked first: an image larger than
    /// [`MAX_IMAGE_SIDE`] on a side or [`MAX_IMAGE_PIXELS`] in all is refused before any pixel
    /// is decoded, and the decoder runs with those limits and an allocation cap as well.
    ///
    /// # Errors
    /// [`TextureError::Io`] when the file cannot be opened or read, [`TextureError::Decode`] when
    /// its content is not a decodable image (corrupt, truncated, unsupported format),
    /// [`TextureError::ImageDimensions`] when it is too large; each names the file. Also the
    /// errors of [`GreyImage::from_dynamic`].
    ///
    /// ```
    /// use downlink_texture::texture::{GreyImage, TextureError};
    /// let dir = std::env::temp_dir().join(format!("downlink-doc-load-{}", std::process::id()));
    /// std::fs::create_dir_all(&dir).unwrap();
    /// let path = dir.join("two.png");
    /// image::GrayImage::from_raw(2, 1, vec![0, 255]).unwrap().save(&path).unwrap();
    /// let img = GreyImage::load(&path).unwrap();
    /// assert_eq!(img.data(), &[0.0, 1.0]);
    /// std::fs::write(&path, b"not a png").unwrap();
    /// assert!(matches!(GreyImage::load(&path), Err(TextureError::Decode { .. })));
    /// std::fs::remove_dir_all(&dir).unwrap();
    /// ```
    pub fn load(path: &Path) -> Result<GreyImage, TextureError> {
        let bytes = std::fs::read(path)
            .map_err(|source| TextureError::Io { path: path.to_path_buf(), source })?;
        if bytes.starts_with(&[0xFF, 0xD8]) {
            return GreyImage::decode_jpeg(path, &bytes);
        }
        let open = || {
            ::image::io::Reader::new(std::io::Cursor::new(&bytes[..]))
                .with_guessed_format()
                .map_err(|source| TextureError::Io { path: path.to_path_buf(), source })
        };
        let image_err = |e: ::image::ImageError| match e {
            ::image::ImageError::IoError(source) => {
                TextureError::Io { path: path.to_path_buf(), source }
            }
            other => TextureError::Decode { path: path.to_path_buf(), message: other.to_string() },
        };
        // The header alone: a decompression bomb is refused before its pixels are allocated.
        let (width, height) = open()?.into_dimensions().map_err(image_err)?;
        if !image_size_allowed(width, height) {
            return Err(TextureError::ImageDimensions { path: path.to_path_buf(), width, height });
        }
        let mut reader = open()?;
        let mut limits = ::image::io::Limits::default();
        limits.max_image_width = Some(MAX_IMAGE_SIDE);
        limits.max_image_height = Some(MAX_IMAGE_SIDE);
        limits.max_alloc = Some(MAX_DECODER_ALLOC);
        reader.limits(limits);
        let decoded = reader.decode().map_err(image_err)?;
        GreyImage::from_dynamic(&decoded)
    }

    /// A JPEG file's content (`bytes`, read from `path`) decoded with `zune-jpeg` and converted
    /// as [`GreyImage::from_dynamic`] converts 8-bit images: a one-component (grey) JPEG is
    /// decoded as luma, any other as RGB and then BT.601 luma. The header is read first and the
    /// size checked against [`image_size_allowed`] before any pixel is decoded.
    ///
    /// `zune-jpeg` rather than the `image` crate's `jpeg-decoder`: about five times faster on
    /// a 256x256 Navcam frame (0.35 ms against 1.7 ms, the latter mostly in the worker threads
    /// it starts for every image above 128x128), and nearer to libjpeg-turbo's output (on the
    /// AI4Mars frames about 0.5 % of the pixels differ from Pillow's by one level, against
    /// 2.5 % for `jpeg-decoder`).
    ///
    /// # Complexity
    /// `O(width * height)`.
    fn decode_jpeg(path: &Path, bytes: &[u8]) -> Result<GreyImage, TextureError> {
        use zune_core::colorspace::ColorSpace;
        use zune_core::options::DecoderOptions;
        let decode_err = |e: zune_jpeg::errors::DecodeErrors| TextureError::Decode {
            path: path.to_path_buf(),
            message: e.to_string(),
        };
        // The header is read with the largest size a JPEG can state, so that a size beyond
        // ours is refused below, with its dimensions, before any pixel is decoded; the decoder
        // then runs with our limits.
        let any = usize::from(u16::MAX);
        let header_options = DecoderOptions::default().set_max_width(any).set_max_height(any);
        let mut decoder = zune_jpeg::JpegDecoder::new_with_options(bytes, header_options);
        decoder.decode_headers().map_err(decode_err)?;
        let (w, h) = decoder.dimensions().unwrap_or((0, 0));
        let (width, height) =
            (u32::try_from(w).unwrap_or(u32::MAX), u32::try_from(h).unwrap_or(u32::MAX));
        if !image_size_allowed(width, height) {
            return Err(TextureError::ImageDimensions { path: path.to_path_buf(), width, height });
        }
        let grey = decoder.get_input_colorspace() == Some(ColorSpace::Luma);
        let out = if grey { ColorSpace::Luma } else { ColorSpace::RGB };
        let side = MAX_IMAGE_SIDE as usize;
        let options = DecoderOptions::default().set_max_width(side).set_max_height(side);
        decoder.set_options(options.jpeg_set_out_colorspace(out));
        let raw = decoder.decode().map_err(decode_err)?;
        let channels = if grey { 1 } else { 3 };
        if raw.len() != w * h * channels {
            return Err(TextureError::Decode {
                path: path.to_path_buf(),
                message: format!("decoded {} bytes for a {w}x{h} image", raw.len()),
            });
        }
        let data = if grey {
            raw.iter().map(|&v| f64::from(v) / 255.0).collect()
        } else {
            rgb_luma(&raw, 3, 255.0)
        };
        GreyImage::new(w, h, data)
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The pixels, row-major, row 0 at the top.
    pub fn data(&self) -> &[f64] {
        &self.data
    }

    /// The pixel buffer, row-major.
    pub fn into_data(self) -> Vec<f64> {
        self.data
    }

    /// The pixel at `row` (0 = top), `col`.
    ///
    /// # Panics
    /// When `row >= height` or `col >= width` (an indexing bug in the caller, not bad data).
    pub fn get(&self, row: usize, col: usize) -> f64 {
        assert!(row < self.height && col < self.width, "pixel ({row}, {col}) out of range");
        self.data[row * self.width + col]
    }

    /// The rows selected by `region`, as a new image of the same width.
    ///
    /// # Errors
    /// Those of [`Crop::rows`].
    ///
    /// # Complexity
    /// `O(width * kept rows)`.
    ///
    /// ```
    /// use downlink_texture::texture::{Crop, GreyImage};
    /// let img = GreyImage::new(2, 4, (0..8).map(f64::from).collect()).unwrap();
    /// let bottom = img.crop(Crop::default()).unwrap();
    /// assert_eq!(bottom.data(), &[4.0, 5.0, 6.0, 7.0]);
    /// let middle = img.crop(Crop::Rows { top: 1, bottom: 2 }).unwrap();
    /// assert_eq!(middle.data(), &[2.0, 3.0]);
    /// ```
    pub fn crop(&self, region: Crop) -> Result<GreyImage, TextureError> {
        let (top, bottom) = region.rows(self.height)?;
        let data = self.data[top * self.width..bottom * self.width].to_vec();
        Ok(GreyImage { width: self.width, height: bottom - top, data })
    }

    /// The image shifted and scaled to zero mean and unit variance,
    /// `I'(p) = (I(p) - mean) / sd` with the population standard deviation
    /// `sd = sqrt(sum_p (I(p) - mean)^2 / N)`.
    ///
    /// A constant image (`sd = 0`, or below `1e-12` times the largest absolute pixel, which is
    /// rounding noise) becomes all zeros: it has no texture, and because every RFS filter has
    /// zero mean its filter responses are zero either way.
    ///
    /// # Complexity
    /// `O(N)` for `N` pixels, two passes (mean, then centred sum of squares).
    ///
    /// # References
    /// Varma and Zisserman, IJCV 2005, section 3 (intensity normalisation before filtering).
    ///
    /// ```
    /// use downlink_texture::texture::GreyImage;
    /// let img = GreyImage::new(4, 1, vec![1.0, 2.0, 3.0, 6.0]).unwrap();
    /// let n = img.normalise_zero_mean_unit_variance();
    /// // mean 3, population variance (4 + 1 + 0 + 9) / 4 = 3.5
    /// let sd = 3.5f64.sqrt();
    /// approx::assert_abs_diff_eq!(n.data()[0], -2.0 / sd, epsilon = 1e-15);
    /// approx::assert_abs_diff_eq!(n.data()[3], 3.0 / sd, epsilon = 1e-15);
    /// ```
    pub fn normalise_zero_mean_unit_variance(&self) -> GreyImage {
        let n = self.data.len() as f64;
        let mean = self.data.iter().sum::<f64>() / n;
        let var = self.data.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
        let sd = var.sqrt();
        let scale = self.data.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let data = if sd > 1e-12 * scale && sd > 0.0 {
            self.data.iter().map(|v| (v - mean) / sd).collect()
        } else {
            vec![0.0; self.data.len()]
        };
        GreyImage { width: self.width, height: self.height, data }
    }
}

/// BT.601 luma of interleaved RGB(A) samples with `stride` channels, divided by `max`.
fn rgb_luma<T: Copy + Into<f64>>(raw: &[T], stride: usize, max: f64) -> Vec<f64> {
    raw.chunks_exact(stride)
        .map(|p| (0.299 * p[0].into() + 0.587 * p[1].into() + 0.114 * p[2].into()) / max)
        .collect()
}
