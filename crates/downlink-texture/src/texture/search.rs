//! Model search: the number of textons, the histogram normalisation, the kernel and `(C, gamma)`
//! chosen together by (grouped) cross-validation.
//!
//! # Search space
//! [`SearchSpace::default`] is the product
//!
//! * textons `k` in `{16, 32, 64}`,
//! * normalisation in `{l1, hellinger}` ([`Normalisation`]),
//! * kernel in `{rbf, chi2, intersection}` ([`Kernel`]),
//! * `C` in `{8, 64, 512}` (on AI4Mars the seed grid's best points all had `C >= 32`),
//! * `gamma` in `{1, 8, 64}` for the RBF (squared distances between L1 histograms shrink
//!   roughly as `1/k`, so 64 textons need larger widths than 16), in `{0.5, 2, 8}` for
//!   chi-squared (chi-squared distances between L1 histograms lie in `[0, 2]`; Zhang et al.
//!   2007 set `gamma` to the inverse of their mean, of order 1 to 10), and none for the
//!   intersection,
//!
//! `3 x 2 x (3 + 3 + 1) = 42` Gram matrices and `42 x 3 = 126` grid points (the seed grid has 36:
//! the search costs about 3.5 times the seed's cross-validation, plus the shared MR8 passes). [`SearchSpace::seed`] is
//! the seed paper's configuration as trained before the search existed: 16 textons, L1, RBF and
//! the `6 x 6` grid of [`CvParams::default`].
//!
//! # Cost
//! The textons of every count are learned from one pixel sample (one MR8 pass over the texton
//! images), and the histograms of every count from one MR8 pass over the training images
//! ([`learn_texton_sets`], [`histogram_sets`]): the filtering, which dominates, is done once
//! whatever the size of the space. Each configuration then costs one
//! [`cross_validate`](crate::classify::cross_validate) on the histograms.
//!
//! # Choice
//! The configuration with the highest cross-validated accuracy wins; ties go to the one tried
//! first, in the order textons, normalisation, kernel of the space's lists (so, by default, to
//! fewer textons, L1, RBF: the simpler model). Within a configuration `(C, gamma)` ties go to the
//! smaller `C`, then the smaller `gamma`.
//!
//! # References
//! * D. R. Thompson, T. Smith, D. Wettergreen, ICRA 2008 (16 textons, RBF SVM).
//! * J. Zhang, M. Marszalek, S. Lazebnik, C. Schmid, IJCV 73(2), 2007 (chi-squared kernel).
//! * S. Maji, A. C. Berg, J. Malik, CVPR 2008 (intersection kernel).
//! * C.-W. Hsu, C.-C. Chang, C.-J. Lin, "A practical guide to support vector classification",
//!   2003 (model selection by cross-validation).

use super::pipeline::{
    assemble, histogram_sets, learn_texton_sets, FeatureParams, PipelineError, TextureClassifier,
};
use super::textons::KMeansParams;
use super::types::Normalisation;
pub use super::types::{ExcludedClass, SearchResult};
use super::Mr8;
use crate::classify::{self, CvParams, CvReport, Kernel};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The configurations [`train_search`] tries (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SearchSpace {
    /// Numbers of textons (each 2 to 65535).
    pub textons: Vec<usize>,
    /// Histogram normalisations.
    pub normalisations: Vec<Normalisation>,
    /// Kernels.
    pub kernels: Vec<Kernel>,
    /// Values of `C` (for every kernel).
    pub c_grid: Vec<f64>,
    /// Values of `gamma` for the RBF kernel.
    pub rbf_gamma_grid: Vec<f64>,
    /// Values of `gamma` for the chi-squared kernel.
    pub chi2_gamma_grid: Vec<f64>,
}

fn pow_grid(base: f64, first: i32, n: i32) -> Vec<f64> {
    (0..n).map(|i| base.powi(first + i)).collect()
}

impl Default for SearchSpace {
    fn default() -> Self {
        Self {
            textons: vec![16, 32, 64],
            normalisations: Normalisation::ALL.to_vec(),
            kernels: Kernel::ALL.to_vec(),
            c_grid: pow_grid(8.0, 1, 3),
            rbf_gamma_grid: pow_grid(8.0, 0, 3),
            chi2_gamma_grid: pow_grid(4.0, 0, 3).iter().map(|g| g / 2.0).collect(),
        }
    }
}

impl SearchSpace {
    /// The seed configuration: 16 textons, L1, RBF, the grids of [`CvParams::default`].
    ///
    /// ```
    /// use downlink_texture::texture::search::SearchSpace;
    /// let s = SearchSpace::seed();
    /// assert_eq!(s.textons, [16]);
    /// assert_eq!(s.rbf_gamma_grid, [0.5, 2.0, 8.0, 32.0, 128.0, 512.0]);
    /// assert_eq!(SearchSpace::default().size(), 42);
    /// assert_eq!(SearchSpace::default().chi2_gamma_grid, [0.5, 2.0, 8.0]);
    /// ```
    pub fn seed() -> Self {
        Self::single(&FeatureParams::default(), &CvParams::default())
    }

    /// The single configuration of `features` (textons, normalisation) and `cv` (kernel, grids;
    /// `cv.gamma_grid` serves the RBF and chi-squared kernels alike).
    pub fn single(features: &FeatureParams, cv: &CvParams) -> Self {
        Self {
            textons: vec![features.kmeans.k],
            normalisations: vec![features.normalisation],
            kernels: vec![cv.svm.kernel],
            c_grid: cv.c_grid.clone(),
            rbf_gamma_grid: cv.gamma_grid.clone(),
            chi2_gamma_grid: cv.gamma_grid.clone(),
        }
    }

    /// The gamma grid of a kernel (one nominal `1.0` for the intersection, which ignores it).
    pub fn gamma_grid(&self, kernel: Kernel) -> Vec<f64> {
        match kernel {
            Kernel::Rbf => self.rbf_gamma_grid.clone(),
            Kernel::Chi2 => self.chi2_gamma_grid.clone(),
            Kernel::Intersection => vec![1.0],
        }
    }

    /// Number of Gram matrices (configurations times their gamma values).
    pub fn size(&self) -> usize {
        let per: usize = self.kernels.iter().map(|&k| self.gamma_grid(k).len()).sum();
        self.textons.len() * self.normalisations.len() * per
    }

    /// Checks non-empty lists without repeats, 2 to 65535 textons, and grids of finite values
    /// `> 0` (the grids of kernels not in the space are not checked).
    pub fn validate(&self) -> Result<(), PipelineError> {
        let bad =
            |name: &'static str, reason: String| PipelineError::InvalidParameter { name, reason };
        fn repeats<T: PartialEq>(v: &[T]) -> bool {
            v.iter().enumerate().any(|(i, x)| v[..i].contains(x))
        }
        if self.textons.is_empty() || repeats(&self.textons) {
            return Err(bad("textons", "must be a non-empty list without repeats".into()));
        }
        if let Some(k) = self.textons.iter().find(|&&k| !(2..=u16::MAX as usize).contains(&k)) {
            return Err(bad("textons", format!("expected 2 to 65535 textons, got {k}")));
        }
        if self.normalisations.is_empty() || repeats(&self.normalisations) {
            return Err(bad("normalisations", "must be a non-empty list without repeats".into()));
        }
        if self.kernels.is_empty() || repeats(&self.kernels) {
            return Err(bad("kernels", "must be a non-empty list without repeats".into()));
        }
        let mut grids = vec![("c_grid", &self.c_grid)];
        if self.kernels.contains(&Kernel::Rbf) {
            grids.push(("rbf_gamma_grid", &self.rbf_gamma_grid));
        }
        if self.kernels.contains(&Kernel::Chi2) {
            grids.push(("chi2_gamma_grid", &self.chi2_gamma_grid));
        }
        for (name, grid) in grids {
            if grid.is_empty() {
                return Err(bad(name, "must not be empty".into()));
            }
            if let Some(v) = grid.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                return Err(bad(name, format!("values must be finite and > 0, got {v}")));
            }
        }
        Ok(())
    }
}

/// What [`train_search`] returns.
#[derive(Debug, Clone)]
pub struct Searched {
    /// The classifier of the best configuration, trained on every image; its
    /// [`search`](TextureClassifier::search) lists every configuration.
    pub classifier: TextureClassifier,
    /// The cross-validation report of the best configuration.
    pub report: CvReport,
    /// The feature vector of every image under the best configuration.
    pub features: Vec<Vec<f64>>,
    /// Every configuration tried, in order (as in the classifier).
    pub results: Vec<SearchResult>,
}

/// The outcome of [`search_features`].
#[derive(Debug, Clone)]
pub struct FeatureSearch {
    /// Index of the winning histogram set.
    pub set: usize,
    /// The winning normalisation.
    pub normalisation: Normalisation,
    /// The cross-validation report of the winner (its `best` holds the kernel, `C`, `gamma`).
    pub report: CvReport,
    /// The winner's feature vectors.
    pub features: Vec<Vec<f64>>,
    /// Every configuration, in the order tried.
    pub results: Vec<SearchResult>,
}

/// The search of [`train_search`] on given L1 histograms: `sets` holds, per texton count, the
/// count and one histogram per sample; every normalisation and kernel of `space` is
/// cross-validated (`space.textons` is not used: the counts come with the sets) and the best
/// kept (ties to the first tried).
///
/// # Errors
/// [`PipelineError::Classify`] from [`cross_validate`](crate::classify::cross_validate);
/// [`PipelineError::InvalidParameter`] for an invalid space or no sets.
///
/// # Complexity
/// One [`cross_validate`](crate::classify::cross_validate) per configuration.
pub fn search_features(
    sets: &[(usize, &[Vec<f64>])],
    labels: &[usize],
    class_names: &[String],
    groups: Option<&[String]>,
    space: &SearchSpace,
    cv: &CvParams,
) -> Result<FeatureSearch, PipelineError> {
    space.validate()?;
    let mut results = Vec::new();
    let mut best: Option<FeatureSearch> = None;
    for (s, &(k, h)) in sets.iter().enumerate() {
        for &norm in &space.normalisations {
            let mut x = h.to_vec();
            x.iter_mut().for_each(|v| norm.apply(v));
            for &kernel in &space.kernels {
                let params = CvParams {
                    c_grid: space.c_grid.clone(),
                    gamma_grid: space.gamma_grid(kernel),
                    svm: classify::SvmParams { kernel, ..cv.svm.clone() },
                    ..cv.clone()
                };
                let report = classify::cross_validate(&x, labels, class_names, groups, &params)?;
                results.push(SearchResult {
                    textons: k,
                    normalisation: norm,
                    kernel,
                    c: report.best.c,
                    gamma: report.best.gamma,
                    cv_accuracy: report.accuracy,
                });
                if best.as_ref().is_none_or(|b| report.accuracy > b.report.accuracy) {
                    best = Some(FeatureSearch {
                        set: s,
                        normalisation: norm,
                        report,
                        features: x.clone(),
                        results: Vec::new(),
                    });
                }
            }
        }
    }
    let mut best = best.ok_or_else(|| PipelineError::InvalidParameter {
        name: "search",
        reason: "no histogram sets".into(),
    })?;
    best.results = results;
    Ok(best)
}

/// Learns textons of every count in `space` (one pixel sample), the histograms of every count
/// (one MR8 pass), cross-validates every configuration of `space` (folds as in `cv`, grouped by
/// `groups` when given), and trains the final SVM of the best one on all images (see the
/// [module docs](self) for the space and the choice).
///
/// `features` gives the crop, texton images, pixel samples, k-means iteration cap and seed (its
/// `kmeans.k` and `normalisation` are replaced by each configuration's); `cv` the folds, their
/// seed and the SVM settings (its grids and kernel are replaced by the space's). `progress` is
/// called once per image in each of the two image passes.
///
/// Deterministic: the result depends on the inputs and seeds only, not on the thread count.
///
/// # Errors
/// [`PipelineError::InvalidParameter`] for an invalid space, the errors of the texton and
/// histogram passes ([`PipelineError::Texture`], [`PipelineError::Image`],
/// [`PipelineError::KMeans`]) and of the SVM ([`PipelineError::Classify`]).
///
/// # Complexity
/// One MR8 pass over the texton images and one over all images, then per configuration a
/// [`cross_validate`](crate::classify::cross_validate), then one [`train`](crate::classify::train).
#[allow(clippy::too_many_arguments)]
pub fn train_search(
    mr8: &Mr8,
    images: &[PathBuf],
    labels: &[usize],
    class_names: &[String],
    groups: Option<(&str, &[String])>,
    features: &FeatureParams,
    space: &SearchSpace,
    cv: &CvParams,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Searched, PipelineError> {
    space.validate()?;
    let crop = features.validate()?;
    let sets = learn_texton_sets(mr8, images, features, &space.textons, progress)?;
    let hists = histogram_sets(mr8, &sets, crop, images, progress)?;
    let counts: Vec<(usize, &[Vec<f64>])> =
        space.textons.iter().zip(&hists).map(|(&k, h)| (k, h.as_slice())).collect();
    let best = search_features(&counts, labels, class_names, groups.map(|g| g.1), space, cv)?;
    let (s, norm, report, x, results) =
        (best.set, best.normalisation, best.report, best.features, best.results);
    let svm = classify::train(&x, labels, class_names, &report.best)?;
    let chosen = FeatureParams {
        kmeans: KMeansParams { k: space.textons[s], ..features.kmeans },
        normalisation: norm,
        ..features.clone()
    };
    let textons = sets.into_iter().nth(s).ok_or_else(|| PipelineError::InvalidParameter {
        name: "search",
        reason: "internal error: missing texton set".into(),
    })?;
    let classifier = assemble(chosen, textons, svm, &report, groups.map(|g| g.0), results.clone())?;
    Ok(Searched { classifier, report, features: x, results })
}

/// Trains a [`TextureClassifier`]: textons, histograms, cross-validated `(C, gamma)` (folds
/// grouped by `groups` when given), then the final SVM on all images, with
/// `features.kmeans.k` textons, `features.normalisation`, the kernel `cv.svm.kernel` and the
/// grids of `cv`: the [model search](self) over that single configuration.
/// `progress` is called once per image in each of the two image passes. Returns the
/// classifier, the cross-validation report and the feature vector of every image.
#[allow(clippy::too_many_arguments)]
pub fn train(
    mr8: &Mr8,
    images: &[PathBuf],
    labels: &[usize],
    class_names: &[String],
    groups: Option<(&str, &[String])>,
    features: &FeatureParams,
    cv: &CvParams,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(TextureClassifier, CvReport, Vec<Vec<f64>>), PipelineError> {
    let space = SearchSpace::single(features, cv);
    let found =
        train_search(mr8, images, labels, class_names, groups, features, &space, cv, progress)?;
    Ok((found.classifier, found.report, found.features))
}
