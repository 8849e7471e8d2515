//! # downlink-texture
//!
//! The texture layer of `downlink`: the onboard classification `Y_t` of each image, as in the
//! seed paper (Thompson, Smith and Wettergreen, ICRA 2008), from the MR8 filter bank (Varma and
//! Zisserman 2005) through textons and histograms to a support vector machine, and the
//! classifier and traverse model that ship with downlink.
//!
//! * [`texture`]: images, the MR8 filter bank, textons, histograms, the other descriptors (local
//!   binary patterns, grey-level and co-occurrence statistics), the whole pipeline and the
//!   grouped search over its configurations;
//! * [`classify`]: SVMs (SMO), kernels, Platt probabilities, confusion matrices and
//!   cross-validation;
//! * [`defaults`]: the shipped classifier and model, trained on AI4Mars Navcam images.
//!
//! The shipped classifier: three classes from MR8 textons, local binary patterns and
//! co-occurrence statistics, 96.3 % accurate in 10-fold cross-validation grouped by site, and its
//! emission matrix `P(Y | X)`, the confusion matrix of that cross-validation (sand is the
//! hardest: 79.1 % of sand images are classified sand, 15.9 % bedrock):
//!
//! ```
//! use downlink_texture::defaults;
//! let clf = defaults::classifier().unwrap();
//! assert_eq!(clf.classes(), ["bedrock", "sand", "soil"]);
//! assert_eq!((clf.cv().folds(), clf.cv().grouped_by()), (10, Some("site")));
//! assert_eq!(clf.set().to_string(), "textons+lbp+glcm");
//! assert!((clf.cv().accuracy() - 0.9627).abs() < 5e-5);
//! let b = clf.emission();
//! assert!((b[1][1] - 0.7913).abs() < 5e-5 && (b[1][0] - 0.1594).abs() < 5e-5);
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
