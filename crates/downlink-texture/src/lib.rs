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
//! The shipped classifier: three classes, 94.3 % accurate in 10-fold cross-validation grouped by
//! site, and its emission matrix `P(Y | X)`, the confusion matrix of that cross-validation (sand
//! is the hardest: 68.1 % of sand images are classified sand, 18.3 % bedrock):
//!
//! ```
//! use downlink_texture::defaults;
//! let clf = defaults::classifier().unwrap();
//! assert_eq!(clf.classes(), ["bedrock", "sand", "soil"]);
//! assert_eq!((clf.cv().folds(), clf.cv().grouped_by()), (10, Some("site")));
//! assert!((clf.cv().accuracy() - 0.9427).abs() < 5e-5);
//! let b = clf.emission();
//! assert!((b[1][1] - 0.6812).abs() < 5e-5 && (b[1][0] - 0.1826).abs() < 5e-5);
//! // The model shipped beside it has the same three states.
//! assert_eq!(defaults::model().unwrap().n_states(), 3);
//! ```
#![deny(missing_docs)]
#![warn(clippy::float_cmp)]
// Index loops mirror the recurrences in the docs (alpha_t(v) = sum_u ...).
#![allow(clippy::needless_range_loop)]

pub mod classify;
pub mod defaults;
pub mod texture;
