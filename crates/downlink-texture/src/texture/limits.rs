//! The largest image files that are decoded: a leaf, read by the loader ([`super::image`]) and
//! by the error that refuses a larger file ([`super::TextureError`]).

/// Longest side, in pixels, of an image file that [`GreyImage::load`](super::GreyImage::load) decodes.
///
/// Together with [`MAX_IMAGE_PIXELS`] this keeps one image's classification (the decoded
/// raster, its `f64` copy, the MR8 responses and the FFT buffers, about 175 bytes per pixel)
/// below 1 GiB: a 389 KB PNG can claim 20000x20000 pixels, and decoding it would need tens of
/// gigabytes. Navcam frames are 1024x1024.
pub const MAX_IMAGE_SIDE: u32 = 4096;

/// Most pixels (width times height) of an image file that [`GreyImage::load`](super::GreyImage::load) decodes:
/// 4,194,304, a 2048x2048 image. See [`MAX_IMAGE_SIDE`].
pub const MAX_IMAGE_PIXELS: u64 = 4_194_304;

/// Whether an image of `width` x `height` pixels is within [`MAX_IMAGE_SIDE`] and
/// [`MAX_IMAGE_PIXELS`].
///
/// ```
/// use downlink_texture::texture::image_size_allowed;
/// assert!(image_size_allowed(1024, 1024));
/// assert!(image_size_allowed(4096, 1024));
/// assert!(!image_size_allowed(4097, 1));
/// assert!(!image_size_allowed(2049, 2048));
/// assert!(!image_size_allowed(20000, 20000));
/// ```
pub fn image_size_allowed(width: u32, height: u32) -> bool {
    width <= MAX_IMAGE_SIDE
        && height <= MAX_IMAGE_SIDE
        && u64::from(width) * u64::from(height) <= MAX_IMAGE_PIXELS
}
