//! Image classification by a multi-class RBF support vector machine with probability outputs,
//! and cross-validated model selection whose confusion matrix becomes the HMM emission matrix.
//!
//! The seed paper classifies each navigation image by its texton histogram with an RBF-kernel
//! SVM trained on images of known unit; the cross-validated confusion matrix
//! `P(predicted | true)` is the emission matrix `B` of the HMM ([`downlink_core::hmm`]). This module
//! provides that pipeline:
//!
//! * [`train`] / [`Svm`]: one-vs-one C-SVC with the kernel `K(x, z) = exp(-gamma ||x - z||^2)`
//!   or, for histograms, the exponential chi-squared or the intersection kernel ([`Kernel`]),
//!   [`Svm::predict`] (one-vs-one vote) and [`Svm::predict_proba`] (coupled Platt
//!   probabilities). The model is serde-serialisable (support vectors, coefficients, offsets,
//!   Platt parameters, `gamma`, `C`, class names) for a JSON classifier file.
//! * [`cross_validate`]: stratified or grouped k-fold cross-validation over a `(C, gamma)`
//!   grid; [`CvReport::confusion`] is a [`ConfusionMatrix`] whose
//!   [`row_normalised`](ConfusionMatrix::row_normalised) form is the emission matrix.
//! * [`smo`]: the binary dual solver, also usable on its own kernel matrix.
//!
//! # Binary machines
//!
//! For classes `a < b`, the samples of `a` get `y = +1` and those of `b` get `y = -1`, and the
//! dual
//!
//! ```text
//! min 1/2 alpha' Q alpha - e' alpha,   Q_ij = y_i y_j K(x_i, x_j),
//! subject to 0 <= alpha_i <= C,  y' alpha = 0
//! ```
//!
//! is solved by SMO with second-order working-set selection ([`smo`]), giving
//! `f_ab(x) = sum_i alpha_i y_i K(x_i, x) - rho_ab`.
//!
//! # Multi-class prediction
//!
//! One-vs-one (Knerr et al. 1990; Hsu and Lin 2002): the `k (k - 1) / 2` machines vote, `f_ab > 0`
//! for `a`, and the class with most votes wins (ties to the smaller index), as libsvm's
//! `svm_predict`.
//!
//! # Probabilities
//!
//! Each decision value is mapped to `r_ab = P(a | a or b, x) = 1 / (1 + exp(A_ab f_ab + B_ab))`
//! (Platt 2000). `(A, B)` minimise the cross-entropy against Platt's regularised targets
//! `t_+ = (N_+ + 1) / (N_+ + 2)`, `t_- = 1 / (N_- + 2)`, by the Newton method with backtracking
//! line search of Lin, Lin and Weng (2007). The decision values they are fitted to come from an
//! internal `probability_folds`-fold cross-validation of each pair (stratified, seeded), as in
//! libsvm, because training decision values are biased towards `|f| >= 1`; with
//! `probability_folds = 0` the training decision values are used (faster, overconfident).
//!
//! The pairwise `r_ab` (clipped to `[1e-7, 1 - 1e-7]`, `r_ba = 1 - r_ab`) are coupled by method
//! 2 of Wu, Lin and Weng (2004):
//!
//! ```text
//! min_p  sum_i sum_{j != i} (r_ji p_i - r_ij p_j)^2   subject to  sum_i p_i = 1,
//! ```
//!
//! whose solution satisfies `Q p = (p' Q p) e` with `Q_ii = sum_{j != i} r_ji^2`,
//! `Q_ij = -r_ji r_ij`; it is found by their fixed-point iteration (at most `max(100, k)` sweeps,
//! stopping when `max_i |(Q p)_i - p' Q p| < 0.005 / k`). For `k = 2`, `p = (r_01, r_10)`.
//!
//! The coupled `p` can rank another class above the vote near a tie, since each pair's Platt
//! offset `B_ab` moves its 50 % point away from `f_ab = 0` (4 of the 2,600 AI4Mars Navcam images
//! under the shipped classifier). The vote stays the classification `Y_t`, as in the seed paper
//! and libsvm's `svm_predict`, because the cross-validated confusion matrix (the HMM's emission
//! matrix) scores it; [`Svm::predict_with_proba`], which the texture pipeline reports, moves `p`
//! to the nearest distribution in which the voted class is a most probable one, so that a
//! printed `predicted` class is never less probable than another. [`Svm::predict_proba`] gives
//! the coupled `p` itself.
//!
//! # Cross-validation and the kernel
//!
//! For each `gamma`, the `n x n` Gram matrix of all samples is computed once and every `(C,
//! fold, pair)` problem reads the rows of its own training samples from it, so a `6 x 6` grid
//! with 10 folds computes 6 Gram matrices, not 360. Work is spread over rayon's threads by
//! `(C, fold, pair)` and gathered in a fixed order; every reduction is sequential within a task,
//! so results do not depend on the number of threads.
//!
//! # Why own code rather than `linfa-svm`
//!
//! `linfa-svm` (0.7/0.8) trains **binary** SVMs; multi-class use goes through linfa's
//! `MultiClassModel` built from one-vs-all fits, which returns the argmax label but no coupled
//! multi-class probabilities (its Platt scaling is per binary model). It takes `ndarray`
//! datasets (`linfa` and `ndarray` as new dependencies, and a copy of the `Vec<Vec<f64>>`
//! features into an `Array2`), and it cannot share one precomputed Gram matrix between the `C`
//! values and folds of a grid search. The pieces needed here (SMO with WSS 3, Platt's sigmoid,
//! pairwise coupling) are each short and well specified by their papers and by libsvm, and are
//! tested (`tests/classify.rs`) against closed forms, the KKT conditions and a
//! projected-gradient dual solver; so they are implemented here, with no new dependency. (The
//! pure-Rust `libsvm-rs` reimplementation has the features, but draws its cross-validation
//! shuffles from a process-global C-style `rand()` state, so reports would depend on call order
//! and threading.)
//!
//! # Complexity
//! See [`train`] and [`cross_validate`]; prediction is `O(s m)` for `s` support vectors of `m`
//! features.
//!
//! # References
//! * C. Cortes, V. Vapnik, "Support-vector networks", Machine Learning 20, 1995.
//! * R.-E. Fan, P.-H. Chen, C.-J. Lin, "Working set selection using second order information
//!   for training support vector machines", JMLR 6, 2005.
//! * J. C. Platt, "Probabilistic outputs for support vector machines and comparisons to
//!   regularized likelihood methods", in Advances in Large Margin Classifiers, MIT Press, 2000.
//! * H.-T. Lin, C.-J. Lin, R. C. Weng, "A note on Platt's probabilistic outputs for support
//!   vector machines", Machine Learning 68, 2007.
//! * T.-F. Wu, C.-J. Lin, R. C. Weng, "Probability estimates for multi-class classification by
//!   pairwise coupling", JMLR 5, 2004.
//! * C.-W. Hsu, C.-J. Lin, "A comparison of methods for multiclass support vector machines",
//!   IEEE Trans. Neural Networks 13(2), 2002.
//! * C.-C. Chang, C.-J. Lin, "LIBSVM: a library for support vector machines", ACM TIST 2(3),
//!   2011.
//! * D. R. Thompson, T. Smith, D. Wettergreen, ICRA 2008 (the seed paper).
//!
//! ```
//! use downlink_texture::classify::{cross_validate, train, CvParams};
//! use approx::assert_abs_diff_eq;
//! // Three classes of 1-D points around 0, 1 and 2, ten of each.
//! let x: Vec<Vec<f64>> =
//!     (0..30).map(|i| vec![(i / 10) as f64 + 0.01 * (i % 10) as f64]).collect();
//! let y: Vec<usize> = (0..30).map(|i| i / 10).collect();
//! let names: Vec<String> = ["basalt", "sand", "soil"].iter().map(|s| s.to_string()).collect();
//! let grid = vec![1.0, 10.0];
//! let cv = CvParams { folds: 5, c_grid: grid.clone(), gamma_grid: grid, ..CvParams::default() };
//! let report = cross_validate(&x, &y, &names, None, &cv).unwrap();
//! assert_abs_diff_eq!(report.accuracy, 1.0, epsilon = 1e-12); // every held-out point right
//! // The emission matrix for the HMM, pseudocount 1: row 0 = (10 + 1, 0 + 1, 0 + 1) / (10 + 3).
//! let b = report.confusion.row_normalised(1.0).unwrap();
//! assert_abs_diff_eq!(b[0][0], 11.0 / 13.0, epsilon = 1e-15);
//! let svm = train(&x, &y, &names, &report.best).unwrap();
//! assert_eq!(svm.predict(&[1.04]).unwrap(), 1);
//! ```

mod confusion;
mod cv;
mod error;
mod kernel;
mod probability;
pub mod smo;
mod svm;

pub use confusion::ConfusionMatrix;
pub(crate) use confusion::ConfusionRaw;
pub use cv::{cross_validate, CvParams, CvReport};
pub use error::ClassifyError;
pub use kernel::Kernel;
pub(crate) use svm::SvmRaw;
pub use svm::{train, Svm, SvmParams};
