//! Texture features of rover images: greyscale rasters, the RFS filter bank and MR8 responses.
//!
//! * [`GreyImage`] and [`Crop`]: loading PNG/JPEG images as luminance, choosing rows (by default
//!   the bottom half, the terrain in front of the rover) and intensity normalisation.
//! * [`FilterBank`]: the 38 filters of the Root Filter Set, identical to the Oxford VGG
//!   `makeRFSfilters.m`.
//! * [`Mr8`]: the Maximum Response 8 features (maximum over orientations of edge and bar responses
//!   at three scales, plus a Gaussian and a LoG, Weber-normalised), by cached FFT convolution.
//!
//! ```
//! use downlink_texture::texture::{Crop, GreyImage, Mr8, MR8_CHANNELS};
//! let img = GreyImage::new(16, 12, (0..192).map(|i| ((i * 7) % 11) as f64).collect()).unwrap();
//! let front = img.crop(Crop::default()).unwrap(); // bottom 6 rows
//! let r = Mr8::rfs().responses(&front).unwrap();
//! assert_eq!((r.width, r.height, r.data.len()), (16, 6, 16 * 6 * MR8_CHANNELS));
//! // The six max-|response| channels are non-negative.
//! assert!(r.pixels().all(|f| f[..6].iter().all(|&v| v >= 0.0)));
//! ```
//!
//! # References
//! * M. Varma and A. Zisserman, "A statistical approach to texture classification from single
//!   images", IJCV 62(1-2), 2005.
//! * J.-M. Geusebroek, A. W. M. Smeulders and J. van de Weijer, "Fast anisotropic Gauss
//!   filtering", IEEE Trans. Image Processing 12(8), 2003.

pub mod array;
pub mod describe;
pub mod descriptors;
mod error;
mod fft2;
pub mod filters;
pub mod image;
mod limits;
pub mod mr8;
mod product;
mod strip;
// (textons, histogram, pipeline: added by the pipeline work)
pub mod histogram;
pub mod pipeline;
pub mod search;
pub mod textons;
mod types;
mod weber;

pub use error::TextureError;
pub use filters::{FilterBank, FilterKind};
pub use image::{image_size_allowed, Crop, GreyImage, MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE};
pub use mr8::{contrast_normalise, convolve_direct, Mr8, Responses, MR8_CHANNELS};

/// The per-image results of a parallel map, in input order, or the error of the first image in
/// input order that failed. Collecting a parallel iterator straight into a `Result` stops at
/// whichever error a thread meets first, so which file an error names would depend on
/// scheduling; this waits for every image and reports the first.
pub(crate) fn first_error_in_order<T, E>(results: Vec<Result<T, E>>) -> Result<Vec<T>, E> {
    results.into_iter().collect()
}
