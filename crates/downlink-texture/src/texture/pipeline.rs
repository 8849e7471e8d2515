//! The seed paper's onboard classifier, end to end: foreground crop -> MR8 responses -> texton
//! map -> texton histogram (L1, or its square root: [`Normalisation`]) -> SVM (RBF,
//! chi-squared or intersection kernel) -> noisy label `Y_t` with class probabilities. The
//! number of textons, the normalisation, the kernel and `(C, gamma)` can be chosen together by
//! grouped cross-validation ([`super::search`], which also holds [`train`]).
//!
//! * [`learn_textons`]: k-means++ over pixels sampled from the responses of a seeded subset of
//!   the training images.
//! * [`histograms`]: the descriptor of every image, in parallel, in input order.
//! * [`train`]: textons, cross-validated choice of `(C, gamma)` (folds optionally grouped, e.g.
//!   by site), the final SVM, and the cross-validated confusion matrix `P(predicted | true)`,
//!   which is the HMM emission matrix.
//! * [`TextureClassifier`]: everything needed to classify new images; serialisable (the
//!   `classifier.json` of the CLI).
//!
//! # Complexity
//! Per image `O(N log N)` for the MR8 responses (`N` padded pixels, 19 complex FFTs) and
//! `O(N k)` for the texton map; k-means `O(n k I)` over `n` sampled pixels; the SVM grid search
//! as in [`crate::classify::cross_validate`].
//!
//! # References
//! * M. Varma, A. Zisserman, IJCV 62(1-2), 2005 (MR8, textons, histograms).
//! * D. R. Thompson, T. Smith, D. Wettergreen, ICRA 2008 (bottom half of each navigation image,
//!   16 textons, RBF SVM; the confusion matrix as the emission model).

use super::describe::{describe, describe_images, Needs, RawDescriptors};
use super::descriptors::{
    Descriptor, DescriptorParams, DescriptorSet, Standardiser, StandardiserRaw,
};
pub use super::search::{train, SearchSpace};
use super::textons::{kmeans, KMeansError, KMeansParams, Textons, TextonsRaw};
use super::types::SearchResultRaw;
pub use super::types::{ExcludedClass, Normalisation, SearchResult};
use super::{Crop, GreyImage, Mr8, TextureError, MR8_CHANNELS};
use crate::classify::{ClassifyError, ConfusionMatrix, ConfusionRaw, CvReport};
use crate::classify::{Svm, SvmRaw};
use downlink_core::field::{positive, stochastic_rows, unit_interval, FieldError};
use downlink_core::hmm::STOCHASTIC_TOLERANCE;
use downlink_core::io::{one_line, quoted_list};
use downlink_core::novelty::NoveltyBasis;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Errors of the texture pipeline.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// An image could not be read or filtered (the message names the file).
    #[error(transparent)]
    Texture(#[from] TextureError),
    /// An image failed further down, with its file.
    #[error("{}: {message}", .path.display())]
    Image {
        /// The image file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// Texton learning failed.
    #[error(transparent)]
    KMeans(#[from] KMeansError),
    /// Training or applying the SVM failed.
    #[error(transparent)]
    Classify(#[from] ClassifyError),
    /// Invalid parameters.
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// What was wrong.
        reason: String,
    },
    /// An invalid field of a parameter struct ([`FeatureParams`]), with its path.
    #[error("invalid parameter {0}")]
    Invalid(#[source] FieldError),
    /// A classifier file that cannot be read: the operating system's error, binary data, a
    /// file over [`downlink_core::io::MAX_TEXT_BYTES`] or invalid UTF-8.
    #[error(transparent)]
    ClassifierRead(#[from] downlink_core::io::IoError),
    /// A classifier file that is not JSON of the classifier's layout (a syntax error, a missing
    /// or unknown field, a value of the wrong type): the field path and the line and column.
    #[error("{file}: {message}")]
    ClassifierSyntax {
        /// The file, as given by the caller.
        file: String,
        /// `path: what serde_json said, at line L column C`.
        message: String,
    },
    /// A classifier file whose values break an invariant of the classifier (see
    /// [`TextureClassifier`]), with the field path.
    #[error("{file}: {source}")]
    ClassifierInvalid {
        /// The file, as given by the caller.
        file: String,
        /// The field at fault and what was expected.
        #[source]
        source: FieldError,
    },
}

/// The foreground crop as stored in a classifier file: `"full"`, `"bottom:F"` (the bottom
/// fraction `F` of the rows, `0 < F <= 1`) or `"rows:TOP:BOTTOM"` (`TOP < BOTTOM`).
///
/// ```
/// use downlink_texture::texture::pipeline::{crop_from_spec, crop_to_spec};
/// use downlink_texture::texture::Crop;
/// assert_eq!(crop_from_spec("bottom:0.5").unwrap(), Crop::BottomFraction(0.5));
/// assert_eq!(crop_to_spec(&Crop::Rows { top: 3, bottom: 9 }), "rows:3:9");
/// assert!(crop_from_spec("middle").is_err());
/// assert!(crop_from_spec("rows:9:3").is_err());
/// ```
pub fn crop_from_spec(spec: &str) -> Result<Crop, PipelineError> {
    let bad = || PipelineError::InvalidParameter {
        name: "crop",
        reason: format!("expected full, bottom:FRACTION or rows:TOP:BOTTOM, got {spec:?}"),
    };
    let parts: Vec<&str> = spec.trim().split(':').collect();
    let crop = match parts.as_slice() {
        ["full"] => Crop::Full,
        ["bottom", f] => Crop::BottomFraction(f.parse().map_err(|_| bad())?),
        ["rows", t, b] => {
            Crop::Rows { top: t.parse().map_err(|_| bad())?, bottom: b.parse().map_err(|_| bad())? }
        }
        _ => return Err(bad()),
    };
    match crop {
        Crop::BottomFraction(f) if !(f > 0.0 && f <= 1.0) => Err(bad()),
        Crop::Rows { top, bottom } if top >= bottom => Err(bad()),
        _ => Ok(crop),
    }
}

/// The inverse of [`crop_from_spec`].
pub fn crop_to_spec(crop: &Crop) -> String {
    match crop {
        Crop::Full => "full".into(),
        Crop::BottomFraction(f) => format!("bottom:{f}"),
        Crop::Rows { top, bottom } => format!("rows:{top}:{bottom}"),
    }
}

/// Parameters of the feature stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FeatureParams {
    /// Foreground crop (default `"bottom:0.5"`, the seed paper's bottom half).
    pub crop: String,
    /// Number of textons and k-means iteration cap (default 16 textons, 100 iterations).
    pub kmeans: KMeansParams,
    /// Training images whose responses feed k-means (default 200, drawn with the seed).
    pub texton_images: usize,
    /// Pixels sampled per such image (default 2,000).
    pub samples_per_image: usize,
    /// Seed of the image and pixel draws and of k-means++.
    pub seed: u64,
    /// How a texton histogram becomes the SVM's feature vector (default [`Normalisation::L1`];
    /// also when the field is missing from a file written before it existed).
    #[serde(default)]
    pub normalisation: Normalisation,
}

impl Default for FeatureParams {
    fn default() -> Self {
        Self {
            crop: "bottom:0.5".into(),
            kmeans: KMeansParams::default(),
            texton_images: 200,
            samples_per_image: 2000,
            seed: 0,
            normalisation: Normalisation::L1,
        }
    }
}

impl FeatureParams {
    /// Checks every field (the one place where they are checked, for training and for a
    /// classifier file alike): 2 to 65535 textons, at least one texton image and one sample per
    /// image, and a crop that [`crop_from_spec`] accepts. Returns the crop.
    ///
    /// ```
    /// use downlink_texture::texture::pipeline::FeatureParams;
    /// let mut p = FeatureParams::default();
    /// assert!(p.validate().is_ok());
    /// p.kmeans.k = 1;
    /// let e = p.validate().unwrap_err();
    /// assert_eq!(e.to_string(), "invalid parameter kmeans.k: expected 2 to 65535 textons, got 1");
    /// ```
    pub fn validate(&self) -> Result<Crop, PipelineError> {
        self.check().map_err(PipelineError::Invalid)
    }

    fn check(&self) -> Result<Crop, FieldError> {
        if self.kmeans.k < 2 || self.kmeans.k > u16::MAX as usize {
            return Err(FieldError::expected("kmeans.k", "2 to 65535 textons", self.kmeans.k));
        }
        for (name, v) in
            [("texton_images", self.texton_images), ("samples_per_image", self.samples_per_image)]
        {
            if v == 0 {
                return Err(FieldError::expected(name, "at least 1", 0));
            }
        }
        crop_from_spec(&self.crop).map_err(|_| {
            FieldError::expected(
                "crop",
                "full, bottom:FRACTION (0 < FRACTION <= 1) or rows:TOP:BOTTOM (TOP < BOTTOM)",
                format!("{:?}", self.crop),
            )
        })
    }
}

/// The cropped foreground of an image file.
pub fn load_foreground(path: &Path, crop: Crop) -> Result<GreyImage, PipelineError> {
    let img = GreyImage::load(path)?;
    img.crop(crop)
        .map_err(|e| PipelineError::Image { path: path.to_owned(), message: e.to_string() })
}

fn responses_of(mr8: &Mr8, path: &Path, crop: Crop) -> Result<super::Responses, PipelineError> {
    let fg = load_foreground(path, crop)?;
    mr8.responses(&fg)
        .map_err(|e| PipelineError::Image { path: path.to_owned(), message: e.to_string() })
}

/// Learns textons from pixels sampled (seeded) from up to `texton_images` of `images`.
/// `progress` is called once per image processed.
pub fn learn_textons(
    mr8: &Mr8,
    images: &[PathBuf],
    params: &FeatureParams,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Textons, PipelineError> {
    let mut sets = learn_texton_sets(mr8, images, params, &[params.kmeans.k], progress)?;
    sets.pop().ok_or_else(|| PipelineError::InvalidParameter {
        name: "textons",
        reason: "no texton count given".into(),
    })
}

/// Learns one set of textons per entry of `counts` from the same pixel sample (the responses
/// of each sampled image are computed once): the pixels are drawn as in [`learn_textons`], and
/// every k-means++ run starts from the random state left after the draw, so the set of count
/// `params.kmeans.k` is exactly the one [`learn_textons`] returns. `progress` is called once per
/// image processed.
///
/// # Complexity
/// One MR8 pass over at most `texton_images` images, then `O(n k D I)` per count `k`.
pub fn learn_texton_sets(
    mr8: &Mr8,
    images: &[PathBuf],
    params: &FeatureParams,
    counts: &[usize],
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<Textons>, PipelineError> {
    let crop = params.validate()?;
    for &k in counts {
        FeatureParams { kmeans: KMeansParams { k, ..params.kmeans }, ..params.clone() }
            .validate()?;
    }
    if images.is_empty() {
        return Err(PipelineError::InvalidParameter {
            name: "images",
            reason: "no training images".into(),
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let mut chosen: Vec<usize> = (0..images.len()).collect();
    chosen.shuffle(&mut rng);
    chosen.truncate(params.texton_images);
    chosen.sort_unstable();
    // One seed per image, drawn up front, so the samples do not depend on scheduling.
    let seeds: Vec<u64> = chosen.iter().map(|_| rng.gen()).collect();
    let samples = chosen
        .par_iter()
        .zip(&seeds)
        .map(|(&i, &s)| {
            let r = responses_of(mr8, &images[i], crop)?;
            let n = r.width * r.height;
            let mut prng = ChaCha8Rng::seed_from_u64(s);
            let m = params.samples_per_image.min(n);
            let mut out = Vec::with_capacity(m * 8);
            for p in rand::seq::index::sample(&mut prng, n, m) {
                out.extend_from_slice(&r.data[p * 8..p * 8 + 8]);
            }
            progress(1);
            Ok(out)
        })
        .collect::<Vec<Result<Vec<f64>, PipelineError>>>();
    let samples = super::first_error_in_order(samples)?;
    let points: Vec<f64> = samples.concat();
    counts
        .iter()
        .map(|&k| {
            let mut r = rng.clone();
            Ok(kmeans(&points, 8, &KMeansParams { k, ..params.kmeans }, &mut r)?)
        })
        .collect()
}

/// Texton histograms of `images` (parallel, in input order); `progress` once per image.
pub fn histograms(
    mr8: &Mr8,
    textons: &Textons,
    crop: Crop,
    images: &[PathBuf],
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<Vec<f64>>, PipelineError> {
    let mut sets = histogram_sets(mr8, std::slice::from_ref(textons), crop, images, progress)?;
    Ok(sets.pop().unwrap_or_default())
}

/// The texton histograms of `images` under each set of textons, `[set][image]`, from one MR8
/// pass: the responses of every image are computed once and assigned to every set (parallel
/// over images, in input order); `progress` once per image.
///
/// # Complexity
/// `O(N log N)` per image for the responses plus `O(N D sum_s k_s)` for the assignments.
pub fn histogram_sets(
    mr8: &Mr8,
    sets: &[Textons],
    crop: Crop,
    images: &[PathBuf],
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<Vec<Vec<f64>>>, PipelineError> {
    let needs = Needs::textons(mr8, sets);
    let per_image = describe_images(images, crop, &needs, progress)?;
    let mut out: Vec<Vec<Vec<f64>>> =
        sets.iter().map(|_| Vec::with_capacity(images.len())).collect();
    for raw in per_image {
        for (o, h) in out.iter_mut().zip(raw.textons) {
            o.push(h);
        }
    }
    Ok(out)
}

/// Summary of the cross-validation stored with a classifier: at least 2 folds, accuracies in
/// `[0, 1]`, `C` and `gamma` finite and `> 0` (at the chosen point and over the grid), and a
/// valid [`ConfusionMatrix`]. Deserialisation checks all of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "CvSummaryRaw")]
pub struct CvSummary {
    folds: usize,
    grouped_by: Option<String>,
    accuracy: f64,
    c: f64,
    gamma: f64,
    grid: Vec<(f64, f64, f64)>,
    confusion: ConfusionMatrix,
}

/// The serialised form of a [`CvSummary`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CvSummaryRaw {
    folds: usize,
    grouped_by: Option<String>,
    accuracy: f64,
    c: f64,
    gamma: f64,
    grid: Vec<(f64, f64, f64)>,
    confusion: ConfusionRaw,
}

impl TryFrom<CvSummaryRaw> for CvSummary {
    type Error = FieldError;

    fn try_from(r: CvSummaryRaw) -> Result<Self, FieldError> {
        let cv = CvSummary {
            folds: r.folds,
            grouped_by: r.grouped_by,
            accuracy: r.accuracy,
            c: r.c,
            gamma: r.gamma,
            grid: r.grid,
            confusion: ConfusionMatrix::try_from(r.confusion).map_err(|e| e.within("confusion"))?,
        };
        cv.check()?;
        Ok(cv)
    }
}

impl CvSummary {
    /// The checks of the type's docs (the confusion matrix is valid by its type).
    fn check(&self) -> Result<(), FieldError> {
        if self.folds < 2 {
            return Err(FieldError::expected("folds", "at least 2", self.folds));
        }
        unit_interval("accuracy", self.accuracy)?;
        positive("c", self.c)?;
        positive("gamma", self.gamma)?;
        for (i, &(c, gamma, accuracy)) in self.grid.iter().enumerate() {
            let at = |e: FieldError| e.within_index(i).within("grid");
            positive("[0]", c).map_err(at)?;
            positive("[1]", gamma).map_err(at)?;
            unit_interval("[2]", accuracy).map_err(at)?;
        }
        Ok(())
    }

    /// Folds used.
    pub fn folds(&self) -> usize {
        self.folds
    }

    /// Column the folds were grouped by, if any.
    pub fn grouped_by(&self) -> Option<&str> {
        self.grouped_by.as_deref()
    }

    /// Cross-validated accuracy at the chosen parameters.
    pub fn accuracy(&self) -> f64 {
        self.accuracy
    }

    /// Chosen `C`.
    pub fn c(&self) -> f64 {
        self.c
    }

    /// Chosen `gamma`.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// `(C, gamma, accuracy)` over the grid.
    pub fn grid(&self) -> &[(f64, f64, f64)] {
        &self.grid
    }

    /// Out-of-fold confusion counts `[true][predicted]`.
    pub fn confusion(&self) -> &ConfusionMatrix {
        &self.confusion
    }
}

/// A trained texture classifier: crop, textons, SVM, and the cross-validated confusion
/// matrix as the HMM emission matrix `emission[true][predicted] = P(predicted | true)`.
///
/// Built by [`train`]; read by [`TextureClassifier::from_json`] and [`TextureClassifier::load`]
/// (or any serde deserialiser), which check what [`train`] guarantees, so that no file content
/// can make classification panic or fail late:
///
/// * `format` is [`FORMAT`]; `features` pass [`FeatureParams::validate`];
/// * the [`Textons`] are valid, of dimension [`MR8_CHANNELS`] (the responses they are applied
///   to), and as many as `features.kmeans.k`;
/// * the [`Svm`] is valid and takes histograms of one bin per texton;
/// * the [`CvSummary`] is valid and its confusion matrix has the SVM's classes;
/// * `emission` has one row per class, each of one probability per class (finite, `>= 0`),
///   summing to 1 within [`STOCHASTIC_TOLERANCE`].
///
/// Every error names the field, e.g. `textons.dim: expected at least 1, got 0`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "TextureClassifierRaw")]
pub struct TextureClassifier {
    pub(super) format: String,
    pub(super) features: FeatureParams,
    /// The descriptors beside (or instead of) the textons; none for a texton-only classifier.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) descriptors: Option<CombinedDescriptors>,
    /// The textons; none for a classifier whose descriptors leave them out.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) textons: Option<Textons>,
    pub(super) svm: Svm,
    pub(super) cv: CvSummary,
    pub(super) emission: Vec<Vec<f64>>,
    /// Classes left out of training as too rare (empty in files written before the field).
    #[serde(default)]
    pub(super) excluded_classes: Vec<ExcludedClass>,
    /// Every configuration the model search tried (empty in files written before the field).
    #[serde(default)]
    pub(super) search: Vec<SearchResult>,
    /// The novelty model of the feature space (none in files written before the field).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) novelty: Option<NoveltyBasis>,
    /// The out-of-fold classifications of the training images, traverse by traverse (empty in
    /// files written before the field).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(super) training_traverses: Vec<TrainingTraverse>,
}

/// The out-of-fold classifications of one training traverse (a run of consecutive training
/// images of one group, in the training manifest's order): what the cross-validated classifier
/// said of images it had not seen, the material of the model-fit envelope.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingTraverse {
    /// The group (e.g. the site), or empty without groups.
    pub group: String,
    /// The out-of-fold predicted class of each image, in order (indices into the classes).
    pub predicted: Vec<usize>,
    /// The out-of-fold novelty percentile of each image, in order (empty for a classifier
    /// written without them): the null of the novelty half of the model-fit check
    /// ([`downlink_core::eval::novelty_fit`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub novelty: Vec<f64>,
}

/// The serialised form of a [`TextureClassifier`]; its parts are in their serialised forms too,
/// so that the checks of each part report the full path of the field at fault.
#[derive(Deserialize)]
#[serde(deny_unknown_fields, expecting = "a texture classifier (a JSON object)")]
struct TextureClassifierRaw {
    format: String,
    features: FeatureParams,
    #[serde(default)]
    descriptors: Option<CombinedDescriptorsRaw>,
    #[serde(default)]
    textons: Option<TextonsRaw>,
    svm: SvmRaw,
    cv: CvSummaryRaw,
    emission: Vec<Vec<f64>>,
    #[serde(default)]
    excluded_classes: Vec<ExcludedClass>,
    #[serde(default)]
    search: Vec<SearchResultRaw>,
    #[serde(default)]
    novelty: Option<NoveltyBasis>,
    #[serde(default)]
    training_traverses: Vec<TrainingTraverse>,
}

impl TryFrom<TextureClassifierRaw> for TextureClassifier {
    type Error = FieldError;

    fn try_from(r: TextureClassifierRaw) -> Result<Self, FieldError> {
        let clf = TextureClassifier {
            format: r.format,
            features: r.features,
            descriptors: r
                .descriptors
                .map(CombinedDescriptors::try_from)
                .transpose()
                .map_err(|e| e.within("descriptors"))?,
            textons: r
                .textons
                .map(Textons::try_from)
                .transpose()
                .map_err(|e| e.within("textons"))?,
            svm: Svm::try_from(r.svm).map_err(|e| e.within("svm"))?,
            cv: CvSummary::try_from(r.cv).map_err(|e| e.within("cv"))?,
            emission: r.emission,
            excluded_classes: r.excluded_classes,
            search: r
                .search
                .into_iter()
                .enumerate()
                .map(|(i, e)| {
                    SearchResult::try_from(e).map_err(|e| e.within_index(i).within("search"))
                })
                .collect::<Result<_, _>>()?,
            novelty: r.novelty,
            training_traverses: r.training_traverses,
        };
        clf.check()?;
        Ok(clf)
    }
}

/// The format tag of [`TextureClassifier`] files whose feature vector is the texton histogram
/// alone.
pub const FORMAT: &str = "downlink-texture-classifier/1";

/// The format tag of [`TextureClassifier`] files with [`CombinedDescriptors`] (a reader of
/// [`FORMAT`] files alone would not know the `descriptors` field).
pub const FORMAT_DESCRIPTORS: &str = "downlink-texture-classifier/2";

/// The serialised form of [`CombinedDescriptors`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CombinedDescriptorsRaw {
    set: DescriptorSet,
    params: DescriptorParams,
    standardiser: StandardiserRaw,
}

impl TryFrom<CombinedDescriptorsRaw> for CombinedDescriptors {
    type Error = FieldError;

    fn try_from(r: CombinedDescriptorsRaw) -> Result<Self, FieldError> {
        Ok(CombinedDescriptors {
            set: r.set,
            params: r.params,
            standardiser: Standardiser::try_from(r.standardiser)
                .map_err(|e| e.within("standardiser"))?,
        })
    }
}

/// The descriptors of a classifier whose feature vector is not the texton histogram alone: the
/// families, their parameters and the [`Standardiser`] of the combined vector (see
/// [`descriptors`](super::descriptors)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CombinedDescriptors {
    /// The families, e.g. `"textons+lbp+grey"`.
    pub set: DescriptorSet,
    /// The LBP and grey-level parameters.
    pub params: DescriptorParams,
    /// The scaling fitted on the training images.
    pub standardiser: Standardiser,
}

/// Pseudocount added to every confusion cell before normalising it into the emission matrix.
pub const EMISSION_PSEUDOCOUNT: f64 = 0.5;

impl TextureClassifier {
    /// The checks across parts listed in the type's docs (each part is valid by its type).
    fn check(&self) -> Result<(), FieldError> {
        let format = if self.descriptors.is_some() { FORMAT_DESCRIPTORS } else { FORMAT };
        if self.format != format {
            return Err(FieldError::expected(
                "format",
                format!("{format:?}"),
                format!("{:?}", self.format),
            ));
        }
        self.features.check().map_err(|e| e.within("features"))?;
        let wants_textons = self.set().contains(Descriptor::Textons);
        match (&self.textons, wants_textons) {
            (Some(t), true) => self.check_textons(t)?,
            (None, false) => {}
            (None, true) => {
                return Err(FieldError::expected(
                    "textons",
                    "the textons of the descriptors",
                    "none",
                ))
            }
            (Some(_), false) => {
                return Err(FieldError::expected(
                    "textons",
                    "none (the descriptors leave them out)",
                    "textons",
                ))
            }
        }
        let dim = match &self.descriptors {
            None => self.textons.as_ref().map_or(0, Textons::k),
            Some(c) => self.check_combined(c)?,
        };
        if self.svm.dim() != dim {
            return Err(FieldError::expected(
                "svm.dim",
                format!("{dim} (the length of the feature vector)"),
                self.svm.dim(),
            ));
        }
        let classes = self.svm.classes();
        if self.cv.confusion().classes() != classes {
            return Err(FieldError::expected(
                "cv.confusion.classes",
                format!("the SVM's classes [{}]", quoted_list(classes)),
                format!("[{}]", quoted_list(self.cv.confusion().classes())),
            ));
        }
        let k = classes.len();
        stochastic_rows("emission", &self.emission, k, k, STOCHASTIC_TOLERANCE)?;
        if let Some(n) = &self.novelty {
            if n.dim() != dim {
                return Err(FieldError::expected(
                    "novelty.mean",
                    format!("{dim} numbers (the length of the feature vector)"),
                    n.dim(),
                ));
            }
        }
        for (i, t) in self.training_traverses.iter().enumerate() {
            if let Some(j) = t.predicted.iter().position(|&c| c >= k) {
                return Err(FieldError::expected(
                    "predicted",
                    format!("class indices below {k}"),
                    t.predicted[j],
                )
                .within_index(i)
                .within("training_traverses"));
            }
            let n = &t.novelty;
            let at = |f: FieldError| f.within_index(i).within("training_traverses");
            if !n.is_empty() && n.len() != t.predicted.len() {
                return Err(at(FieldError::expected(
                    "novelty",
                    format!("{} percentiles (one per image) or none", t.predicted.len()),
                    n.len(),
                )));
            }
            if let Some(v) = n.iter().find(|v| !(0.0..=100.0).contains(*v)) {
                return Err(at(FieldError::expected("novelty", "percentiles in [0, 100]", v)));
            }
        }
        for (i, e) in self.excluded_classes.iter().enumerate() {
            let at = |f: FieldError| f.within_index(i).within("excluded_classes");
            if e.class.is_empty() || classes.contains(&e.class) {
                return Err(at(FieldError::expected(
                    "class",
                    "a non-empty name that is not one of the classes",
                    format!("{:?}", e.class),
                )));
            }
            if self.excluded_classes[..i].iter().any(|o| o.class == e.class) {
                return Err(at(FieldError::expected(
                    "class",
                    "a class excluded once",
                    format!("{:?} again", e.class),
                )));
            }
        }
        Ok(())
    }

    /// The texton checks: MR8 dimension, as many as `features.kmeans.k`.
    fn check_textons(&self, t: &Textons) -> Result<(), FieldError> {
        if t.dim() != MR8_CHANNELS {
            return Err(FieldError::expected(
                "textons.dim",
                format!("{MR8_CHANNELS} (the MR8 responses per pixel)"),
                t.dim(),
            ));
        }
        if t.k() != self.features.kmeans.k {
            return Err(FieldError::expected(
                "textons.centres",
                format!("{} centres (features.kmeans.k)", self.features.kmeans.k),
                t.k(),
            ));
        }
        Ok(())
    }

    /// The checks of combined descriptors: valid parameters, a standardiser whose blocks are
    /// those of the set. Returns the length of the feature vector.
    fn check_combined(&self, c: &CombinedDescriptors) -> Result<usize, FieldError> {
        c.params.check().map_err(|e| e.within("params").within("descriptors"))?;
        if c.set.is_textons_only() {
            return Err(FieldError::expected(
                "descriptors.set",
                "a set other than textons alone (a texton-only classifier has no descriptors field)",
                "textons",
            ));
        }
        let k = self.textons.as_ref().map_or(0, Textons::k);
        let blocks: Vec<usize> =
            c.set.families().iter().map(|&d| c.params.block_len(d, k)).collect();
        if c.standardiser.blocks() != blocks {
            return Err(FieldError::expected(
                "descriptors.standardiser.blocks",
                format!("{blocks:?} (the block sizes of {})", c.set),
                format!("{:?}", c.standardiser.blocks()),
            ));
        }
        Ok(c.standardiser.dim())
    }

    /// The descriptor families of the feature vector (the texton histogram alone for a
    /// classifier without [`CombinedDescriptors`]).
    pub fn set(&self) -> DescriptorSet {
        self.descriptors.as_ref().map_or_else(DescriptorSet::textons, |c| c.set.clone())
    }

    /// The combined descriptors, for a classifier whose feature vector is not the texton
    /// histogram alone.
    pub fn descriptors(&self) -> Option<&CombinedDescriptors> {
        self.descriptors.as_ref()
    }

    /// The SVM's feature vector of one foreground (the crop already taken): the texton
    /// histogram under the classifier's normalisation, or the standardised combined vector of
    /// its descriptors. The MR8 responses are computed only when the descriptors include the
    /// textons.
    ///
    /// # Errors
    /// The MR8 filtering's, for a foreground too large to filter.
    pub fn feature_vector(&self, mr8: &Mr8, fg: &GreyImage) -> Result<Vec<f64>, TextureError> {
        let set = self.set();
        Ok(self.finish(&describe(fg, &self.needs(mr8, &set))?, &set))
    }

    /// What [`describe`] must compute for this classifier's descriptor families `set`.
    fn needs<'a>(&'a self, mr8: &'a Mr8, set: &DescriptorSet) -> Needs<'a> {
        match &self.descriptors {
            None => Needs::textons(mr8, self.textons.as_slice()),
            Some(c) => Needs {
                mr8,
                textons: self.textons.as_slice(),
                lbp: set.contains(Descriptor::Lbp),
                grey: set.contains(Descriptor::Grey),
                glcm: set.contains(Descriptor::Glcm),
                params: &c.params,
            },
        }
    }

    /// The SVM's feature vector of raw descriptors: the blocks of `set` (the texton block under
    /// the classifier's normalisation), standardised when the classifier has descriptors.
    fn finish(&self, raw: &RawDescriptors, set: &DescriptorSet) -> Vec<f64> {
        let mut v = raw.combined(set, 0, self.features.normalisation);
        if let Some(c) = &self.descriptors {
            c.standardiser.apply(&mut v);
        }
        v
    }

    /// The descriptors in words, as plans and reports show them: `textons (64, hellinger)`,
    /// `textons+lbp+grey (64 textons, hellinger)`, `lbp+grey`.
    pub fn descriptors_summary(&self) -> String {
        let set = self.set();
        match &self.textons {
            Some(t) if set.is_textons_only() => {
                format!("textons ({}, {})", t.k(), self.features.normalisation)
            }
            Some(t) => format!("{set} ({} textons, {})", t.k(), self.features.normalisation),
            None => set.to_string(),
        }
    }

    /// The provenance lines every plan and report shows of a classifier: its `descriptors`
    /// ([`Self::descriptors_summary`]) and its `cross-validated accuracy` (4 decimals).
    pub fn provenance(&self) -> Vec<(String, String)> {
        vec![
            ("descriptors".into(), self.descriptors_summary()),
            ("cross-validated accuracy".into(), format!("{:.4}", self.cv.accuracy())),
        ]
    }

    /// Records classes left out of training (see [`ExcludedClass`]).
    ///
    /// # Errors
    /// [`PipelineError::InvalidParameter`] for an empty name, a name among the classifier's
    /// classes, or a name given twice.
    pub fn with_excluded_classes(
        mut self,
        excluded: Vec<ExcludedClass>,
    ) -> Result<Self, PipelineError> {
        self.excluded_classes = excluded;
        self.check().map_err(|e| PipelineError::InvalidParameter {
            name: "excluded_classes",
            reason: e.to_string(),
        })?;
        Ok(self)
    }

    /// Classes left out of training as too rare.
    pub fn excluded_classes(&self) -> &[ExcludedClass] {
        &self.excluded_classes
    }

    /// The configurations tried by the model search, in the order tried, with their
    /// cross-validated accuracies (empty for files written before the search existed).
    pub fn search(&self) -> &[SearchResult] {
        &self.search
    }

    /// Reads and checks a classifier from the JSON text of a classifier file; `file` names it in
    /// error messages.
    ///
    /// # Errors
    /// [`PipelineError::ClassifierSyntax`] for text that is not JSON of the classifier's layout
    /// (with the field path, line and column), [`PipelineError::ClassifierInvalid`] for values
    /// that break the invariants of the type's docs (with the field path).
    ///
    /// ```
    /// use downlink_texture::texture::pipeline::TextureClassifier;
    /// let e = TextureClassifier::from_json("{\"format\": 3}", "classifier.json").unwrap_err();
    /// assert_eq!(
    ///     e.to_string(),
    ///     "classifier.json: format: invalid type: integer `3`, expected a string at line 1 column 12"
    /// );
    /// ```
    pub fn from_json(text: &str, file: &str) -> Result<Self, PipelineError> {
        let syntax = |message: String| PipelineError::ClassifierSyntax {
            file: file.to_owned(),
            message: one_line(&message),
        };
        let mut de = serde_json::Deserializer::from_str(text);
        let raw: TextureClassifierRaw =
            serde_path_to_error::deserialize(&mut de).map_err(|e| match e.path().to_string() {
                root if root == "." => syntax(e.inner().to_string()),
                path => syntax(format!("{path}: {}", e.inner())),
            })?;
        de.end().map_err(|e| syntax(e.to_string()))?;
        TextureClassifier::try_from(raw)
            .map_err(|source| PipelineError::ClassifierInvalid { file: file.to_owned(), source })
    }

    /// Reads and checks a classifier file (see [`TextureClassifier::from_json`]); errors name
    /// the file as given.
    ///
    /// # Errors
    /// [`PipelineError::ClassifierRead`] when the file cannot be read (or is binary, too large
    /// or not UTF-8), otherwise as
    /// [`TextureClassifier::from_json`].
    pub fn load(path: &Path) -> Result<Self, PipelineError> {
        let file = path.display().to_string();
        let text = downlink_core::io::read_text_file(path)?;
        Self::from_json(&text, &file)
    }

    /// File format tag ([`FORMAT`]).
    pub fn format(&self) -> &str {
        &self.format
    }

    /// Feature parameters used in training.
    pub fn features(&self) -> &FeatureParams {
        &self.features
    }

    /// The textons (none when the descriptors leave them out).
    pub fn textons(&self) -> Option<&Textons> {
        self.textons.as_ref()
    }

    /// The SVM trained on every training image at the chosen parameters.
    pub fn svm(&self) -> &Svm {
        &self.svm
    }

    /// Cross-validation summary.
    pub fn cv(&self) -> &CvSummary {
        &self.cv
    }

    /// `P(predicted | true)` from the out-of-fold predictions, with a pseudocount of
    /// [`EMISSION_PSEUDOCOUNT`] per cell so that no confusion is impossible; rows = true class,
    /// columns = predicted.
    pub fn emission(&self) -> &[Vec<f64>] {
        &self.emission
    }

    /// Class names, in the SVM's order.
    pub fn classes(&self) -> &[String] {
        self.svm.classes()
    }

    /// The foreground crop.
    pub fn crop(&self) -> Result<Crop, PipelineError> {
        crop_from_spec(&self.features.crop)
    }

    /// The SVM's feature vector of an L1 texton histogram (as [`histograms`] gives) for a
    /// texton-only classifier: the histogram under [`FeatureParams::normalisation`]. (A
    /// classifier with [`CombinedDescriptors`] needs the image: [`Self::feature_vector`].)
    pub fn features_of(&self, h: &[f64]) -> Vec<f64> {
        let mut v = h.to_vec();
        self.features.normalisation.apply(&mut v);
        v
    }

    /// Class probabilities of one L1 texton histogram (the classifier's normalisation is
    /// applied first), the same as [`TextureClassifier::predict_images`] gives: the predicted
    /// class is a most probable one.
    ///
    /// # Errors
    /// [`PipelineError::InvalidParameter`] for a classifier with [`CombinedDescriptors`], whose
    /// feature vector is not a function of the texton histogram; the SVM's errors for a
    /// histogram of the wrong length.
    pub fn classify_histogram(&self, h: &[f64]) -> Result<Vec<f64>, PipelineError> {
        if let Some(c) = &self.descriptors {
            return Err(PipelineError::InvalidParameter {
                name: "classifier",
                reason: format!(
                    "its descriptors are {}, not the texton histogram alone: classify images",
                    c.set
                ),
            });
        }
        Ok(self.svm.predict_with_proba(&self.features_of(h))?.1)
    }

    /// The feature vector of every image file (parallel, in input order; `progress` once per
    /// image; the first error in input order).
    fn vectors(
        &self,
        mr8: &Mr8,
        images: &[PathBuf],
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<Vec<Vec<f64>>, PipelineError> {
        let set = self.set();
        let raw = describe_images(images, self.crop()?, &self.needs(mr8, &set), progress)?;
        Ok(raw.iter().map(|r| self.finish(r, &set)).collect())
    }

    /// The predicted class (the SVM's one-vs-one vote, the decision the cross-validated
    /// confusion matrix scores) and the class probabilities of images (parallel, in input
    /// order), in which the predicted class is always a most probable one
    /// ([`Svm::predict_with_proba`](crate::classify::Svm::predict_with_proba)).
    pub fn predict_images(
        &self,
        mr8: &Mr8,
        images: &[PathBuf],
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<Vec<(usize, Vec<f64>)>, PipelineError> {
        let v = self.vectors(mr8, images, progress)?;
        v.iter().map(|v| Ok(self.svm.predict_with_proba(v)?)).collect()
    }

    /// The predicted class, the class probabilities and the SVM's feature vector of images
    /// (parallel, in input order): [`Self::predict_images`] with the vectors that the novelty
    /// of each image ([`Self::novelty`]) is computed from.
    ///
    /// # Errors
    /// As [`Self::predict_images`].
    pub fn analyse_images(
        &self,
        mr8: &Mr8,
        images: &[PathBuf],
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<Vec<Analysed>, PipelineError> {
        let v = self.vectors(mr8, images, progress)?;
        v.into_iter()
            .map(|features| {
                let (predicted, proba) = self.svm.predict_with_proba(&features)?;
                Ok(Analysed { predicted, proba, features })
            })
            .collect()
    }

    /// The novelty model of the feature space ([`downlink_core::novelty`]): fitted on the
    /// training images' feature vectors by [`train`] and calibrated against their out-of-fold
    /// scores; none for a classifier file written without it.
    pub fn novelty(&self) -> Option<&NoveltyBasis> {
        self.novelty.as_ref()
    }

    /// The novelty half of the model-fit check of images with these feature vectors (one per
    /// image, in traverse order) against the training traverses' out-of-fold novelty
    /// ([`downlink_core::eval::novelty_fit`]); none without a novelty model or without the
    /// training traverses' percentiles (a classifier trained before they were recorded).
    ///
    /// # Errors
    /// As [`downlink_core::eval::novelty_fit`].
    pub fn novelty_fit(
        &self,
        features: &[Vec<f64>],
        params: &downlink_core::eval::FitCheckParams,
    ) -> Result<Option<downlink_core::eval::NoveltyFit>, downlink_core::eval::EvalError> {
        let Some(basis) = self.novelty.as_ref() else { return Ok(None) };
        let t = &self.training_traverses;
        if t.is_empty() || t.iter().any(|t| t.novelty.is_empty()) {
            return Ok(None);
        }
        let training: Vec<&[f64]> = t.iter().map(|t| t.novelty.as_slice()).collect();
        let u: Vec<f64> = features.iter().map(|x| basis.percentile(basis.score(x))).collect();
        downlink_core::eval::novelty_fit(&u, &training, params).map(Some)
    }

    /// The novelty of one image's feature vector (as [`Self::analyse_images`] gives it): its
    /// score, its percentile among the training images' out-of-fold scores, and the `top`
    /// features with the largest shares of its residual, by name ([`Self::feature_names`]);
    /// none without a novelty model.
    pub fn novelty_of(&self, features: &[f64], top: usize) -> Option<Novelty> {
        let basis = self.novelty.as_ref()?;
        let names = self.feature_names();
        let score = basis.score(features);
        let name = |j: usize| names.get(j).cloned().unwrap_or_else(|| format!("feature {j}"));
        Some(Novelty {
            score,
            percentile: basis.percentile(score),
            explanation: basis
                .explain(features, top)
                .into_iter()
                .map(|(j, s)| (name(j), s))
                .collect(),
        })
    }

    /// The out-of-fold classifications of the training traverses (empty for a classifier file
    /// written without them).
    pub fn training_traverses(&self) -> &[TrainingTraverse] {
        &self.training_traverses
    }

    /// A short name of every number of the feature vector, in order: `texton 12`,
    /// `lbp P8 R1 code 3` (`non-uniform` for the last code), `grey z -0.38 to 0.00`, `grey mean`,
    /// `grey sd`, `glcm contrast d1`.
    pub fn feature_names(&self) -> Vec<String> {
        let set = self.set();
        let k = self.textons.as_ref().map_or(0, Textons::k);
        let params = self.descriptors.as_ref().map(|c| &c.params);
        let mut names = Vec::new();
        for &d in set.families() {
            match (d, params) {
                (Descriptor::Textons, _) => names.extend((0..k).map(|j| format!("texton {j}"))),
                (Descriptor::Lbp, Some(p)) => {
                    for sc in &p.lbp_scales {
                        for c in 0..sc.bins() {
                            let code = if c + 1 == sc.bins() {
                                "non-uniform".to_owned()
                            } else {
                                format!("code {c}")
                            };
                            names.push(format!("lbp P{} R{} {code}", sc.points, sc.radius));
                        }
                    }
                }
                (Descriptor::Grey, Some(p)) => {
                    let z = super::descriptors::grey::GREY_Z_RANGE;
                    let w = 2.0 * z / p.grey_bins as f64;
                    for b in 0..p.grey_bins {
                        let lo = -z + w * b as f64;
                        names.push(format!("grey z {lo:.2} to {:.2}", lo + w));
                    }
                    names.push("grey mean".into());
                    names.push("grey sd".into());
                }
                (Descriptor::Glcm, Some(p)) => {
                    for dist in &p.glcm.distances {
                        for prop in super::descriptors::glcm::GLCM_PROPERTIES {
                            names.push(format!("glcm {prop} d{dist}"));
                        }
                    }
                }
                (_, None) => {}
            }
        }
        names
    }

    /// Class probabilities of images (parallel, in input order).
    pub fn classify_images(
        &self,
        mr8: &Mr8,
        images: &[PathBuf],
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<Vec<Vec<f64>>, PipelineError> {
        let v = self.vectors(mr8, images, progress)?;
        v.iter().map(|v| Ok(self.svm.predict_with_proba(v)?.1)).collect()
    }
}

/// The novelty of one image ([`TextureClassifier::novelty_of`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Novelty {
    /// The squared residual of the feature vector on the training basis.
    pub score: f64,
    /// Its percentile among the training images' out-of-fold scores, in `[0, 100]`.
    pub percentile: f64,
    /// The features with the largest shares of the residual, largest first: `(name, share)`.
    pub explanation: Vec<(String, f64)>,
}

impl Novelty {
    /// The explanation in one line: `texton 5 41%; lbp P8 R1 code 3 20%`.
    pub fn why(&self) -> String {
        let parts: Vec<String> =
            self.explanation.iter().map(|(n, s)| format!("{n} {:.0}%", 100.0 * s)).collect();
        parts.join("; ")
    }
}

/// What [`TextureClassifier::analyse_images`] gives of one image.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysed {
    /// The predicted class (the SVM's one-vs-one vote).
    pub predicted: usize,
    /// The class probabilities, in the classifier's class order.
    pub proba: Vec<f64>,
    /// The SVM's feature vector.
    pub features: Vec<f64>,
}

/// Builds the classifier from its parts and checks it.
pub(super) fn assemble(
    features: FeatureParams,
    descriptors: Option<CombinedDescriptors>,
    textons: Option<Textons>,
    svm: Svm,
    report: &CvReport,
    grouped_by: Option<&str>,
    search: Vec<SearchResult>,
) -> Result<TextureClassifier, PipelineError> {
    let emission = report.confusion.row_normalised(EMISSION_PSEUDOCOUNT)?;
    let summary = CvSummary {
        folds: report.folds.iter().max().map_or(0, |m| m + 1),
        grouped_by: grouped_by.map(str::to_owned),
        accuracy: report.accuracy,
        c: report.best.c,
        gamma: report.best.gamma,
        grid: report.grid.clone(),
        confusion: report.confusion.clone(),
    };
    let format = if descriptors.is_some() { FORMAT_DESCRIPTORS } else { FORMAT };
    let clf = TextureClassifier {
        format: format.into(),
        features,
        descriptors,
        textons,
        svm,
        cv: summary,
        emission,
        excluded_classes: Vec::new(),
        search,
        novelty: None,
        training_traverses: Vec::new(),
    };
    clf.check().map_err(|e| PipelineError::InvalidParameter {
        name: "classifier",
        reason: format!("training gave an inconsistent classifier: {e}"),
    })?;
    Ok(clf)
}
