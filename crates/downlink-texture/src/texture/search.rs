//! Model search: the descriptor families, the number of textons, the histogram normalisation,
//! the kernel and `(C, gamma)` chosen together by (grouped) cross-validation.
//!
//! # Search spaces
//! [`SearchSpace::default`], the descriptor search (`texture train`'s default), tries every
//! non-empty subset of the four descriptor families ([`Descriptor`]: MR8 textons, LBP,
//! grey-level statistics, co-occurrence statistics), 15 sets:
//!
//! * the texton histogram alone (64 textons, Hellinger) with the RBF kernel, `C` in `{16, 64}`
//!   and `gamma` in `{1, 4}` (the texton search below chose 64 textons, Hellinger, RBF, `C = 64`,
//!   `gamma = 1` on every AI4Mars site);
//! * every other set standardised ([`Standardiser`]: every block of unit total variance, so two
//!   images of `B` blocks are `2B` apart in squared distance on average), with the RBF kernel,
//!   `C` in `{16, 64, 256}` and `gamma` in `{1/128, 1/64, 1/32}` (on AI4Mars, grouped
//!   cross-validation over a wider `5 x 6` grid, `C` from 1/4 to 64 and `gamma` from 1/64 to
//!   1/2, peaked along the ridge `C gamma ~ 1` towards large `C`).
//!
//! `4 + 14 x 9 = 130` grid points over `2 + 14 x 3 = 44` Gram matrices.
//!
//! [`SearchSpace::textons`], the texton search, is the product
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
//! on the texton histogram alone: `3 x 2 x (3 + 3 + 1) = 42` Gram matrices and `42 x 3 = 126`
//! grid points. [`SearchSpace::seed`] is the seed paper's configuration: 16 textons, L1, RBF
//! and the `6 x 6` grid of [`CvParams::default`].
//!
//! # Cost
//! The textons of every count are learned from one pixel sample (one MR8 pass over the texton
//! images, only when a set has the textons), and every descriptor of every image from one pass
//! ([`describe_images`]: one decode, one MR8 filtering shared by every texton set): the
//! filtering, which dominates, is done once whatever the size of the space. Each configuration
//! then costs one [`cross_validate`](crate::classify::cross_validate).
//!
//! # Choice
//! The configuration with the highest cross-validated accuracy wins; ties go to the one tried
//! first: sets in the order of the space's list (by default smaller sets first), then texton
//! count, normalisation and kernel in the order of theirs (so, in the texton search, to fewer
//! textons, L1, RBF: the simpler model). Within a configuration `(C, gamma)` ties go to the
//! smaller `C`, then the smaller `gamma`.
//!
//! # Standardisation and cross-validation
//! The standardiser of a configuration, like the textons, is fitted on all the training images
//! before the folds are cut: both are unsupervised (they see no label), and refitting them per
//! fold would cost one MR8 pass per fold. The cross-validated accuracy is therefore that of the
//! SVM given these features, as in the seed paper's protocol.
//!
//! # References
//! * D. R. Thompson, T. Smith, D. Wettergreen, ICRA 2008 (16 textons, RBF SVM).
//! * J. Zhang, M. Marszalek, S. Lazebnik, C. Schmid, IJCV 73(2), 2007 (chi-squared kernel).
//! * S. Maji, A. C. Berg, J. Malik, CVPR 2008 (intersection kernel).
//! * C.-W. Hsu, C.-C. Chang, C.-J. Lin, "A practical guide to support vector classification",
//!   2003 (model selection by cross-validation; features scaled before the RBF kernel).
//! * T. Ojala, M. Pietikainen, T. Maenpaa, IEEE PAMI 24(7), 2002 (multi-scale LBP).
//! * R. M. Haralick, K. Shanmugam, I. Dinstein, IEEE SMC 3(6), 1973 (co-occurrence).

use super::describe::{describe_images, Needs, RawDescriptors};
use super::descriptors::{Descriptor, DescriptorParams, DescriptorSet, Standardiser};
use super::pipeline::{
    assemble, learn_texton_sets, CombinedDescriptors, FeatureParams, PipelineError,
    TextureClassifier, TrainingTraverse,
};
use super::textons::KMeansParams;
use super::types::Normalisation;
pub use super::types::{ExcludedClass, SearchResult};
use super::Mr8;
use crate::classify::{self, CvParams, CvReport, Kernel};
use downlink_core::novelty::{NoveltyBasis, NoveltyParams};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The configurations [`train_search`] tries (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SearchSpace {
    /// Numbers of textons (each 2 to 65535), for every set with the textons.
    pub textons: Vec<usize>,
    /// Histogram normalisations, for every set with the textons.
    pub normalisations: Vec<Normalisation>,
    /// Kernels of the texton histogram alone (the other sets use the RBF kernel).
    pub kernels: Vec<Kernel>,
    /// Values of `C` (for every kernel of the texton histogram alone).
    pub c_grid: Vec<f64>,
    /// Values of `gamma` for the RBF kernel on the texton histogram alone.
    pub rbf_gamma_grid: Vec<f64>,
    /// Values of `gamma` for the chi-squared kernel.
    pub chi2_gamma_grid: Vec<f64>,
    /// The descriptor sets to try, in order (default of [`SearchSpace::textons`] and
    /// [`SearchSpace::seed`]: the texton histogram alone).
    #[serde(default = "textons_only")]
    pub descriptor_sets: Vec<DescriptorSet>,
    /// Parameters of the LBP and grey-level descriptors.
    #[serde(default)]
    pub descriptor_params: DescriptorParams,
    /// Values of `C` for the standardised sets (every set but the texton histogram alone).
    #[serde(default = "standardised_c")]
    pub standardised_c_grid: Vec<f64>,
    /// Values of the RBF `gamma` for the standardised sets.
    #[serde(default = "standardised_gamma")]
    pub standardised_gamma_grid: Vec<f64>,
    /// The novelty model fitted on the chosen configuration's features (default
    /// [`NoveltyParams::default`]: the components explaining 90% of the variance).
    #[serde(default)]
    pub novelty: NoveltyParams,
}

fn textons_only() -> Vec<DescriptorSet> {
    vec![DescriptorSet::textons()]
}

fn standardised_c() -> Vec<f64> {
    pow_grid(4.0, 0, 3)
}

fn standardised_gamma() -> Vec<f64> {
    pow_grid(2.0, -4, 3)
}

fn pow_grid(base: f64, first: i32, n: i32) -> Vec<f64> {
    (0..n).map(|i| base.powi(first + i)).collect()
}

impl Default for SearchSpace {
    /// The descriptor search: every non-empty subset of textons (64, Hellinger), LBP,
    /// grey-level and co-occurrence statistics; the texton histogram alone with the RBF kernel,
    /// `C` in `{16, 64}` and `gamma` in `{1, 4}`, the standardised sets with the RBF kernel, `C`
    /// in `{16, 64, 256}` and `gamma` in `{1/128, 1/64, 1/32}`.
    fn default() -> Self {
        Self {
            textons: vec![64],
            normalisations: vec![Normalisation::Hellinger],
            kernels: vec![Kernel::Rbf],
            c_grid: vec![16.0, 64.0],
            rbf_gamma_grid: vec![1.0, 4.0],
            descriptor_sets: DescriptorSet::all_subsets(&Descriptor::ALL),
            standardised_c_grid: vec![16.0, 64.0, 256.0],
            standardised_gamma_grid: vec![1.0 / 128.0, 1.0 / 64.0, 1.0 / 32.0],
            novelty: NoveltyParams::default(),
            ..Self::textons()
        }
    }
}

impl SearchSpace {
    /// The texton search: 16, 32 or 64 textons, L1 or Hellinger histograms, the RBF,
    /// chi-squared or intersection kernel, each with its grids (see the [module docs](self)),
    /// on the texton histogram alone.
    ///
    /// ```
    /// use downlink_texture::texture::search::SearchSpace;
    /// let s = SearchSpace::textons();
    /// assert_eq!(s.textons, [16, 32, 64]);
    /// assert_eq!(s.size(), 42);
    /// assert_eq!(s.chi2_gamma_grid, [0.5, 2.0, 8.0]);
    /// let d = SearchSpace::default();
    /// assert_eq!((d.descriptor_sets.len(), d.size()), (15, 44));
    /// ```
    pub fn textons() -> Self {
        Self {
            textons: vec![16, 32, 64],
            normalisations: Normalisation::ALL.to_vec(),
            kernels: Kernel::ALL.to_vec(),
            c_grid: pow_grid(8.0, 1, 3),
            rbf_gamma_grid: pow_grid(8.0, 0, 3),
            chi2_gamma_grid: pow_grid(4.0, 0, 3).iter().map(|g| g / 2.0).collect(),
            descriptor_sets: textons_only(),
            descriptor_params: DescriptorParams::default(),
            standardised_c_grid: standardised_c(),
            standardised_gamma_grid: standardised_gamma(),
            novelty: NoveltyParams::default(),
        }
    }

    /// The preset of `texture train --preset NAME`: `descriptors` ([`SearchSpace::default`]),
    /// `textons` or `search` ([`SearchSpace::textons`]), `seed` ([`SearchSpace::seed`]); `None`
    /// for any other name.
    ///
    /// ```
    /// use downlink_texture::texture::search::SearchSpace;
    /// assert_eq!(SearchSpace::preset("search"), Some(SearchSpace::textons()));
    /// assert!(SearchSpace::preset("gabor").is_none());
    /// ```
    pub fn preset(name: &str) -> Option<SearchSpace> {
        match name {
            "descriptors" => Some(SearchSpace::default()),
            "textons" | "search" => Some(SearchSpace::textons()),
            "seed" => Some(SearchSpace::seed()),
            _ => None,
        }
    }

    /// The seed configuration: 16 textons, L1, RBF, the grids of [`CvParams::default`].
    ///
    /// ```
    /// use downlink_texture::texture::search::SearchSpace;
    /// let s = SearchSpace::seed();
    /// assert_eq!(s.textons, [16]);
    /// assert_eq!(s.rbf_gamma_grid, [0.5, 2.0, 8.0, 32.0, 128.0, 512.0]);
    /// ```
    pub fn seed() -> Self {
        Self::single(&FeatureParams::default(), &CvParams::default())
    }

    /// The single texton configuration of `features` (textons, normalisation) and `cv`
    /// (kernel, grids; `cv.gamma_grid` serves the RBF and chi-squared kernels alike).
    pub fn single(features: &FeatureParams, cv: &CvParams) -> Self {
        Self {
            textons: vec![features.kmeans.k],
            normalisations: vec![features.normalisation],
            kernels: vec![cv.svm.kernel],
            c_grid: cv.c_grid.clone(),
            rbf_gamma_grid: cv.gamma_grid.clone(),
            chi2_gamma_grid: cv.gamma_grid.clone(),
            ..Self::textons()
        }
    }

    /// The gamma grid of a kernel on the texton histogram alone (one nominal `1.0` for the
    /// intersection, which ignores it).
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
        let texton_configs = self.textons.len() * self.normalisations.len();
        self.descriptor_sets
            .iter()
            .map(|s| {
                let t = if s.contains(Descriptor::Textons) { texton_configs } else { 1 };
                if s.is_textons_only() {
                    t * per
                } else {
                    t * self.standardised_gamma_grid.len()
                }
            })
            .sum()
    }

    /// Whether any set needs the textons.
    fn needs(&self, d: Descriptor) -> bool {
        self.descriptor_sets.iter().any(|s| s.contains(d))
    }

    /// Checks non-empty lists without repeats, 2 to 65535 textons, grids of finite values
    /// `> 0` (the grids of kernels and sets not in the space are not checked), and the
    /// descriptor parameters.
    pub fn validate(&self) -> Result<(), PipelineError> {
        let bad =
            |name: &'static str, reason: String| PipelineError::InvalidParameter { name, reason };
        fn repeats<T: PartialEq>(v: &[T]) -> bool {
            v.iter().enumerate().any(|(i, x)| v[..i].contains(x))
        }
        if self.descriptor_sets.is_empty() || repeats(&self.descriptor_sets) {
            return Err(bad("descriptor_sets", "must be a non-empty list without repeats".into()));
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
        let alone = self.descriptor_sets.iter().any(DescriptorSet::is_textons_only);
        if alone && (self.kernels.is_empty() || repeats(&self.kernels)) {
            return Err(bad("kernels", "must be a non-empty list without repeats".into()));
        }
        let mut grids = Vec::new();
        if alone {
            grids.push(("c_grid", &self.c_grid));
            if self.kernels.contains(&Kernel::Rbf) {
                grids.push(("rbf_gamma_grid", &self.rbf_gamma_grid));
            }
            if self.kernels.contains(&Kernel::Chi2) {
                grids.push(("chi2_gamma_grid", &self.chi2_gamma_grid));
            }
        }
        if self.descriptor_sets.iter().any(|s| !s.is_textons_only()) {
            grids.push(("standardised_c_grid", &self.standardised_c_grid));
            grids.push(("standardised_gamma_grid", &self.standardised_gamma_grid));
        }
        for (name, grid) in grids {
            if grid.is_empty() {
                return Err(bad(name, "must not be empty".into()));
            }
            if let Some(v) = grid.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                return Err(bad(name, format!("values must be finite and > 0, got {v}")));
            }
        }
        self.novelty.validate().map_err(|e| bad("novelty", e.to_string()))?;
        self.descriptor_params.check().map_err(|e| PipelineError::Invalid(e.within("descriptors")))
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

/// The outcome of [`search_features`] and [`search_descriptors`].
#[derive(Debug, Clone)]
pub struct FeatureSearch {
    /// The winning descriptor set.
    pub descriptors: DescriptorSet,
    /// Index of the winning texton set (none for a set without textons).
    pub set: Option<usize>,
    /// The winning normalisation (of the texton block).
    pub normalisation: Normalisation,
    /// The winner's standardiser (none for the texton histogram alone).
    pub standardiser: Option<Standardiser>,
    /// The cross-validation report of the winner (its `best` holds the kernel, `C`, `gamma`).
    pub report: CvReport,
    /// The winner's feature vectors.
    pub features: Vec<Vec<f64>>,
    /// Every configuration, in the order tried.
    pub results: Vec<SearchResult>,
}

/// The search of [`train_search`] on given L1 texton histograms alone: `sets` holds, per
/// texton count, the count and one histogram per sample; every normalisation and kernel of
/// `space` is cross-validated (`space.textons` and `space.descriptor_sets` are not used: the
/// counts come with the sets) and the best kept (ties to the first tried).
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
    let n = sets.first().map_or(0, |s| s.1.len());
    let raw: Vec<RawDescriptors> = (0..n)
        .map(|i| RawDescriptors {
            textons: sets.iter().map(|s| s.1.get(i).cloned().unwrap_or_default()).collect(),
            ..RawDescriptors::default()
        })
        .collect();
    let counts: Vec<usize> = sets.iter().map(|s| s.0).collect();
    let space = SearchSpace { descriptor_sets: textons_only(), ..space.clone() };
    search_descriptors(&raw, &counts, labels, class_names, groups, &space, cv)
}

/// One configuration: the set, its texton set and normalisation.
struct Config<'a> {
    descriptors: &'a DescriptorSet,
    set: Option<usize>,
    norm: Normalisation,
}

/// The search of [`train_search`] on given raw descriptors (`counts[s]` textons in texton set
/// `s` of every [`RawDescriptors::textons`]): every set of `space.descriptor_sets`, in order,
/// and within it every texton count and normalisation (for a set with the textons), every
/// kernel (texton histogram alone) or the RBF (standardised sets), each with its grids, by
/// [`cross_validate`](crate::classify::cross_validate); the best kept (ties to the first
/// tried). The standardiser of each standardised configuration is fitted on all `raw` (the
/// standardisation is unsupervised; see the [module docs](self)).
///
/// # Errors
/// As [`search_features`]; also an invalid descriptor value (not finite).
///
/// # Complexity
/// One [`cross_validate`](crate::classify::cross_validate) per configuration, plus `O(n d)` per
/// standardised configuration.
pub fn search_descriptors(
    raw: &[RawDescriptors],
    counts: &[usize],
    labels: &[usize],
    class_names: &[String],
    groups: Option<&[String]>,
    space: &SearchSpace,
    cv: &CvParams,
) -> Result<FeatureSearch, PipelineError> {
    space.validate()?;
    let problem = Problem { raw, counts, labels, class_names, groups, space, cv };
    let mut results = Vec::new();
    let mut best: Option<FeatureSearch> = None;
    for descriptors in &space.descriptor_sets {
        let texton_sets: Vec<Option<usize>> = if descriptors.contains(Descriptor::Textons) {
            (0..counts.len()).map(Some).collect()
        } else {
            vec![None]
        };
        let norms = if descriptors.contains(Descriptor::Textons) {
            space.normalisations.clone()
        } else {
            vec![Normalisation::L1]
        };
        for &set in &texton_sets {
            for &norm in &norms {
                let config = Config { descriptors, set, norm };
                try_config(&problem, &config, &mut results, &mut best)?;
            }
        }
    }
    let mut best = best.ok_or_else(|| PipelineError::InvalidParameter {
        name: "search",
        reason: "no configurations (no texton sets or descriptor sets)".into(),
    })?;
    best.results = results;
    Ok(best)
}

/// The arguments of [`search_descriptors`] that every configuration shares.
struct Problem<'a> {
    raw: &'a [RawDescriptors],
    counts: &'a [usize],
    labels: &'a [usize],
    class_names: &'a [String],
    groups: Option<&'a [String]>,
    space: &'a SearchSpace,
    cv: &'a CvParams,
}

/// Cross-validates one configuration under every kernel it takes, appending each result to
/// `results` and keeping it in `best` when its accuracy is higher than the best so far.
fn try_config(
    p: &Problem,
    config: &Config,
    results: &mut Vec<SearchResult>,
    best: &mut Option<FeatureSearch>,
) -> Result<(), PipelineError> {
    let Problem { raw, counts, labels, class_names, groups, space, cv } = *p;
    let mut x: Vec<Vec<f64>> = raw
        .iter()
        .map(|r| r.combined(config.descriptors, config.set.unwrap_or(0), config.norm))
        .collect();
    let standardised = !config.descriptors.is_textons_only();
    let standardiser = if standardised {
        let k = config.set.map_or(0, |s| counts[s]);
        let blocks: Vec<usize> = config
            .descriptors
            .families()
            .iter()
            .map(|&d| space.descriptor_params.block_len(d, k))
            .collect();
        let s = Standardiser::fit(&x, &blocks)
            .map_err(|reason| PipelineError::InvalidParameter { name: "descriptors", reason })?;
        x.iter_mut().for_each(|v| s.apply(v));
        Some(s)
    } else {
        None
    };
    let kernels = if standardised { vec![Kernel::Rbf] } else { space.kernels.clone() };
    for kernel in kernels {
        let (c_grid, gamma_grid) = if standardised {
            (space.standardised_c_grid.clone(), space.standardised_gamma_grid.clone())
        } else {
            (space.c_grid.clone(), space.gamma_grid(kernel))
        };
        let params = CvParams {
            c_grid,
            gamma_grid,
            svm: classify::SvmParams { kernel, ..cv.svm.clone() },
            ..cv.clone()
        };
        let report = classify::cross_validate(&x, labels, class_names, groups, &params)?;
        results.push(SearchResult {
            descriptors: config.descriptors.clone(),
            textons: config.set.map_or(0, |s| counts[s]),
            normalisation: config.norm,
            kernel,
            c: report.best.c,
            gamma: report.best.gamma,
            cv_accuracy: report.accuracy,
        });
        if best.as_ref().is_none_or(|b| report.accuracy > b.report.accuracy) {
            *best = Some(FeatureSearch {
                descriptors: config.descriptors.clone(),
                set: config.set,
                normalisation: config.norm,
                standardiser: standardiser.clone(),
                report,
                features: x.clone(),
                results: Vec::new(),
            });
        }
    }
    Ok(())
}

/// Learns textons of every count in `space` (one pixel sample; only when a set has the
/// textons), computes every image's descriptors in one pass ([`describe_images`]),
/// cross-validates every configuration of `space` (folds as in `cv`, grouped by `groups` when
/// given), and trains the final SVM of the best one on all images (see the
/// [module docs](self) for the space and the choice).
///
/// `features` gives the crop, texton images, pixel samples, k-means iteration cap and seed (its
/// `kmeans.k` and `normalisation` are replaced by each configuration's); `cv` the folds, their
/// seed and the SVM settings (its grids and kernel are replaced by the space's). `progress` is
/// called once per image in each image pass (the texton pass only when textons are learned).
///
/// Deterministic: the result depends on the inputs and seeds only, not on the thread count.
///
/// # Errors
/// [`PipelineError::InvalidParameter`] for an invalid space, the errors of the texton and
/// descriptor passes ([`PipelineError::Texture`], [`PipelineError::Image`],
/// [`PipelineError::KMeans`]) and of the SVM ([`PipelineError::Classify`]).
///
/// # Complexity
/// One MR8 pass over the texton images (when textons are learned) and one descriptor pass over
/// all images, then per configuration a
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
    let sets = if space.needs(Descriptor::Textons) {
        learn_texton_sets(mr8, images, features, &space.textons, progress)?
    } else {
        Vec::new()
    };
    let needs = Needs {
        mr8,
        textons: &sets,
        lbp: space.needs(Descriptor::Lbp),
        grey: space.needs(Descriptor::Grey),
        glcm: space.needs(Descriptor::Glcm),
        params: &space.descriptor_params,
    };
    let raw = describe_images(images, crop, &needs, progress)?;
    let best = search_descriptors(
        &raw,
        &space.textons,
        labels,
        class_names,
        groups.map(|g| g.1),
        space,
        cv,
    )?;
    let svm = classify::train(&best.features, labels, class_names, &best.report.best)?;
    let chosen = match best.set {
        Some(s) => FeatureParams {
            kmeans: KMeansParams { k: space.textons[s], ..features.kmeans },
            normalisation: best.normalisation,
            ..features.clone()
        },
        None => features.clone(),
    };
    let textons = best.set.and_then(|s| sets.into_iter().nth(s));
    let descriptors = best.standardiser.map(|standardiser| CombinedDescriptors {
        set: best.descriptors.clone(),
        params: space.descriptor_params.clone(),
        standardiser,
    });
    let mut classifier = assemble(
        chosen,
        descriptors,
        textons,
        svm,
        &best.report,
        groups.map(|g| g.0),
        best.results.clone(),
    )?;
    let (basis, scores) =
        NoveltyBasis::fit_scored(&best.features, Some(&best.report.folds), &space.novelty)
            .map_err(|e| PipelineError::InvalidParameter {
                name: "novelty",
                reason: e.to_string(),
            })?;
    let percentiles: Vec<f64> = scores.iter().map(|&s| basis.percentile(s)).collect();
    classifier.novelty = Some(basis);
    classifier.training_traverses =
        training_traverses(&best.report.predictions, &percentiles, groups.map(|g| g.1));
    Ok(Searched { classifier, report: best.report, features: best.features, results: best.results })
}

/// The out-of-fold predictions and novelty percentiles cut into runs of consecutive images of
/// one group (one run of every image without groups).
fn training_traverses(
    predicted: &[usize],
    novelty: &[f64],
    groups: Option<&[String]>,
) -> Vec<TrainingTraverse> {
    let mut out: Vec<TrainingTraverse> = Vec::new();
    for (i, (&p, &u)) in predicted.iter().zip(novelty).enumerate() {
        let group = groups.map_or("", |g| g[i].as_str());
        match out.last_mut() {
            Some(t) if t.group == group => {
                t.predicted.push(p);
                t.novelty.push(u);
            }
            _ => out.push(TrainingTraverse {
                group: group.to_owned(),
                predicted: vec![p],
                novelty: vec![u],
            }),
        }
    }
    out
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
