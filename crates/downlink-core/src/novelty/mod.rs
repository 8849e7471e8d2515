//! What is new: the novelty of an image against what the classifier was trained on, and DEMUD's
//! selection of the most novel images (Wagstaff, Lanza, Thompson, Dietterich and Gilmore,
//! "Guiding scientific discovery with explanations using DEMUD", AAAI 2013).
//!
//! # The score
//! The training images' feature vectors `x_1 .. x_n` (whatever vector the classifier sees: the
//! texton histogram or the standardised combination of descriptors) have the mean `mu` and the
//! covariance `C = (1/n) sum_i (x_i - mu)(x_i - mu)^T`, with eigenvalues
//! `lambda_1 >= lambda_2 >= ..` and orthonormal eigenvectors `u_1, u_2, ..` (principal
//! components). The basis `U = [u_1 .. u_k]` keeps the fewest components that explain a share
//! `v` of the variance (`sum_{j <= k} lambda_j >= v sum_j lambda_j`, default `v = 0.9`). An
//! image's residual and novelty score are
//!
//! ```text
//! r(x) = (x - mu) - U U^T (x - mu),     s(x) = |r(x)|^2,
//! ```
//!
//! the squared reconstruction error of DEMUD. Its explanation is the features `j` with the largest
//! shares `r_j^2 / s(x)` of the residual (DEMUD explains a pick by its residual).
//!
//! # Calibration
//! A score is reported as a percentile against scores of training images the basis did not see:
//! with the classifier's cross-validation folds, the basis of the other folds (same rank `k`)
//! scores each fold's images, and `P(s) = 100 (#{c < s} + #{c = s}/2) / n` over these
//! out-of-fold scores `c`. Without folds the in-sample scores are used (which makes every
//! percentile higher than it should be).
//!
//! # DEMUD's selection
//! [`demud`] picks, `R` times, the candidate with the largest residual under the current basis,
//! then adds the pick's normalised residual to the basis, so that a second image of the same kind
//! is no longer novel. DEMUD updates a rank-`k` SVD incrementally (Ross, Lim, Lin and Yang,
//! IJCV 2008) and truncates it back to rank `k`; here the basis grows by one direction per pick
//! and is never truncated, which is the same update without the truncation: a pick's direction
//! is never forgotten, so an exact repeat of a pick scores zero. The mean stays the training
//! mean.
//!
//! # Complexity
//! Fitting: `O(n D^2 + D^3)` for the covariance and its eigendecomposition (`D` features), times
//! `1 + F` with `F` calibration folds. Scoring one image: `O(D k)`. [`demud`] on `T` candidates:
//! `O(R T D (k + R))`.

mod basis;
mod demud;

pub use basis::{NoveltyBasis, NoveltyParams, ORTHONORMAL_TOLERANCE};
pub use demud::{demud, DemudPick};

use thiserror::Error;

/// Errors of the novelty basis and of DEMUD's selection.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum NoveltyError {
    /// A parameter out of range.
    #[error("{name}: {reason}")]
    InvalidParameter {
        /// The parameter, as the command line spells it.
        name: &'static str,
        /// What was wrong.
        reason: String,
    },
    /// Feature vectors that do not fit (lengths, values).
    #[error("{what}: expected {expected}, got {got}")]
    Shape {
        /// Which input.
        what: String,
        /// What was expected.
        expected: String,
        /// What was given.
        got: String,
    },
}

impl NoveltyError {
    fn shape(what: impl Into<String>, expected: impl Into<String>, got: impl ToString) -> Self {
        NoveltyError::Shape { what: what.into(), expected: expected.into(), got: got.to_string() }
    }
}
