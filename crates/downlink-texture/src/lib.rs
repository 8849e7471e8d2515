//! # downlink-texture
//!
//! The texture layer of `downlink`: the onboard classification `Y_t` of each image, as in the
//! seed paper (Thompson, Smith and Wettergreen, ICRA 2008), from the MR8 filter bank (Varma and
//! Zisserman 2005) through textons and histograms to a support vector machine, and the
//! classifier and traverse model that ship with downlink.
//!
//! * [`texture`]: images, the MR8 filter bank, textons, histograms, the whole pipeline and the
//!   grouped search over its configurations;
//! * [`classify`]: SVMs (SMO), kernels, Platt probabilities, confusion matrices and
//!   cross-validation;
//! * [`defaults`]: the shipped classifier and model, trained on AI4Mars Navcam images.
//!
//! ```
//! use downlink_texture::defaults;
//! let clf = defaults::classifier().unwrap();
//! assert_eq!(clf.classes(), ["bedrock", "sand", "soil"]);
//! ```
#![deny(missing_docs)]
#![warn(clippy::float_cmp)]
// Index loops mirror the recurrences in the docs (alpha_t(v) = sum_u ...).
#![allow(clippy::needless_range_loop)]

pub mod classify;
pub mod defaults;
pub mod texture;
