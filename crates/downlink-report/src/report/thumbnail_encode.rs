//! Encodes thumbnails: decode an image file, downscale it, re-encode it as JPEG or PNG, and embed
//! it as a `data:` URL.

use super::ReportError;
use image::codecs::jpeg::JpegEncoder;
use image::codecs::png::PngEncoder;
use image::imageops::FilterType;
use image::{ColorType, DynamicImage, ImageEncoder};
use std::path::Path;

/// JPEG quality of thumbnails (libjpeg scale, 1-100): small files, no visible blocking at
/// thumbnail size.
const JPEG_QUALITY: u8 = 80;

/// A small encoded image to embed in the report.
///
/// `bytes` is a complete JPEG or PNG file (as `mime` says) of `width x height` pixels; the
/// report embeds it as a `data:` URL ([`Thumbnail::data_url`]), so the page needs no other file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Thumbnail {
    /// `"image/jpeg"` or `"image/png"`; anything else is rejected by the report.
    pub mime: &'static str,
    /// The encoded file.
    pub bytes: Vec<u8>,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl Thumbnail {
    /// The image as a `data:` URL, `data:<mime>;base64,<bytes in base64>` (RFC 2397, with the
    /// standard base64 alphabet and padding of RFC 4648), safe to put in an HTML attribute.
    ///
    /// ```
    /// use downlink_report::report::Thumbnail;
    /// let t = Thumbnail { mime: "image/png", bytes: b"Man".to_vec(), width: 1, height: 1 };
    /// // RFC 4648 section 4: "Man" encodes to "TWFu".
    /// assert_eq!(t.data_url(), "data:image/png;base64,TWFu");
    /// ```
    pub fn data_url(&self) -> String {
        format!("data:{};base64,{}", self.mime, base64(&self.bytes))
    }
}

/// Reads a PNG or JPEG file and makes a thumbnail whose longer side is `max_side` pixels.
///
/// The format is guessed from the content, then the name. The image is scaled down with a
/// triangle (bilinear) filter keeping its aspect ratio (the shorter side is rounded, at least
/// 1 pixel); an image no larger than `max_side` is kept at its size (never enlarged). Opaque
/// images are encoded as JPEG at quality 80, and as single-channel JPEG when every pixel is grey
/// (R = G = B, as in the Navcam frames); images with transparency as PNG.
///
/// # Errors
/// [`ReportError::ThumbnailSize`] for `max_side = 0`; [`ReportError::Io`] when the file cannot
/// be read, [`ReportError::Decode`] when it is not a decodable image (corrupt, truncated,
/// unsupported format) and
/// [`ReportError::Encode`] when encoding fails; all three name the file.
///
/// # Complexity
/// Decoding the file plus `O(w h)` for the downscale.
///
/// ```
/// use downlink_report::report::{thumbnail, ReportError};
/// let dir = std::env::temp_dir().join(format!("downlink-doc-thumb-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let path = dir.join("wide.png");
/// image::RgbImage::from_pixel(200, 100, image::Rgb([200, 120, 40])).save(&path).unwrap();
/// let t = thumbnail(&path, 50).unwrap();
/// assert_eq!((t.width, t.height, t.mime), (50, 25, "image/jpeg"));
/// assert_eq!(&t.bytes[..2], &[0xFF, 0xD8]); // JPEG start-of-image marker
/// // Decoding the thumbnail gives back the size it claims.
/// let back = image::load_from_memory(&t.bytes).unwrap();
/// assert_eq!((back.width(), back.height()), (50, 25));
/// std::fs::write(&path, b"not an image").unwrap();
/// assert!(matches!(thumbnail(&path, 50), Err(ReportError::Decode { .. })));
/// std::fs::remove_dir_all(&dir).unwrap();
/// ```
pub fn thumbnail(path: &Path, max_side: u32) -> Result<Thumbnail, ReportError> {
    if max_side == 0 {
        return Err(ReportError::ThumbnailSize { max_side });
    }
    let io_err = |source| ReportError::Io { path: path.to_path_buf(), source };
    let reader = image::io::Reader::open(path).map_err(io_err)?;
    let reader = reader.with_guessed_format().map_err(io_err)?;
    let decoded = reader.decode().map_err(|e| match e {
        // A file cut short surfaces as an I/O error of the decoder: it is bad content.
        image::ImageError::IoError(source)
            if !matches!(
                source.kind(),
                std::io::ErrorKind::UnexpectedEof | std::io::ErrorKind::InvalidData
            ) =>
        {
            io_err(source)
        }
        other => ReportError::Decode { path: path.to_path_buf(), message: other.to_string() },
    })?;
    let (w, h) = scaled_size(decoded.width(), decoded.height(), max_side);
    let small = if (w, h) == (decoded.width(), decoded.height()) {
        decoded
    } else {
        decoded.resize_exact(w, h, FilterType::Triangle)
    };
    encode(&small).map_err(|message| ReportError::Encode { path: path.to_path_buf(), message })
}

/// The size fitting `max_side` with the aspect ratio kept, never larger than the original.
fn scaled_size(width: u32, height: u32, max_side: u32) -> (u32, u32) {
    let long = width.max(height);
    if long <= max_side {
        return (width, height);
    }
    let scale = f64::from(max_side) / f64::from(long);
    let fit = |v: u32| ((f64::from(v) * scale).round() as u32).clamp(1, max_side);
    if width >= height {
        (max_side, fit(height))
    } else {
        (fit(width), max_side)
    }
}

/// Encodes as PNG (with alpha) or JPEG (opaque; one channel when grey).
fn encode(img: &DynamicImage) -> Result<Thumbnail, String> {
    let (width, height) = (img.width(), img.height());
    let mut bytes = Vec::new();
    if img.color().has_alpha() {
        let rgba = img.to_rgba8();
        PngEncoder::new(&mut bytes)
            .write_image(rgba.as_raw(), width, height, ColorType::Rgba8)
            .map_err(|e| e.to_string())?;
        return Ok(Thumbnail { mime: "image/png", bytes, width, height });
    }
    let rgb = img.to_rgb8();
    let grey = rgb.pixels().all(|p| p[0] == p[1] && p[1] == p[2]);
    let mut enc = JpegEncoder::new_with_quality(&mut bytes, JPEG_QUALITY);
    if grey {
        let luma: Vec<u8> = rgb.pixels().map(|p| p[0]).collect();
        enc.encode(&luma, width, height, ColorType::L8).map_err(|e| e.to_string())?;
    } else {
        enc.encode(rgb.as_raw(), width, height, ColorType::Rgb8).map_err(|e| e.to_string())?;
    }
    Ok(Thumbnail { mime: "image/jpeg", bytes, width, height })
}

/// Standard base64 (RFC 4648 section 4) with `=` padding.
pub(crate) fn base64(data: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for chunk in data.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(char::from(ALPHABET[((n >> (18 - 6 * i)) & 63) as usize]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc_4648_test_vectors() {
        // RFC 4648 section 10.
        let cases = [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ];
        for (input, expected) in cases {
            assert_eq!(base64(input.as_bytes()), expected, "{input:?}");
        }
        assert_eq!(base64(&[0xFF, 0xFE, 0xFD]), "//79");
    }

    #[test]
    fn scaled_size_keeps_aspect_and_never_enlarges() {
        assert_eq!(scaled_size(256, 256, 96), (96, 96));
        assert_eq!(scaled_size(1024, 768, 128), (128, 96));
        assert_eq!(scaled_size(100, 400, 50), (13, 50)); // 12.5 rounds away from zero
        assert_eq!(scaled_size(1000, 1, 10), (10, 1)); // at least one pixel
        assert_eq!(scaled_size(40, 30, 96), (40, 30));
    }
}
