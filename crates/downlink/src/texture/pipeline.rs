//! The seed paper's onboard classifier, end to end: foreground crop -> MR8 responses -> texton
//! map -> texton histogram -> RBF SVM -> noisy label `Y_t` with class probabilities.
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

use super::histogram::histogram;
use super::textons::{kmeans, KMeansError, KMeansParams, Textons};
use super::{Crop, GreyImage, Mr8, TextureError};
use crate::classify::{self, ClassifyError, ConfusionMatrix, CvParams, CvReport, Svm};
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
}

/// The foreground crop as stored in a classifier file: `"full"`, `"bottom:F"` (the bottom
/// fraction `F` of the rows) or `"rows:TOP:BOTTOM"`.
///
/// ```
/// use downlink::texture::pipeline::{crop_from_spec, crop_to_spec};
/// use downlink::texture::Crop;
/// assert_eq!(crop_from_spec("bottom:0.5").unwrap(), Crop::BottomFraction(0.5));
/// assert_eq!(crop_to_spec(&Crop::Rows { top: 3, bottom: 9 }), "rows:3:9");
/// assert!(crop_from_spec("middle").is_err());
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
    if let Crop::BottomFraction(f) = crop {
        if !(f > 0.0 && f <= 1.0) {
            return Err(bad());
        }
    }
    Ok(crop)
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
}

impl Default for FeatureParams {
    fn default() -> Self {
        Self {
            crop: "bottom:0.5".into(),
            kmeans: KMeansParams::default(),
            texton_images: 200,
            samples_per_image: 2000,
            seed: 0,
        }
    }
}

impl FeatureParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<Crop, PipelineError> {
        let bad = |name, reason: String| Err(PipelineError::InvalidParameter { name, reason });
        if self.kmeans.k < 2 || self.kmeans.k > u16::MAX as usize {
            return bad("textons", format!("need 2 to 65535 textons, got {}", self.kmeans.k));
        }
        if self.texton_images == 0 || self.samples_per_image == 0 {
            return bad("texton_images", "need at least one image and one pixel".into());
        }
        crop_from_spec(&self.crop)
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
    let crop = params.validate()?;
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
    let samples: Vec<Vec<f64>> = chosen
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
        .collect::<Result<_, PipelineError>>()?;
    let points: Vec<f64> = samples.concat();
    Ok(kmeans(&points, 8, &params.kmeans, &mut rng)?)
}

/// Texton histograms of `images` (parallel, in input order); `progress` once per image.
pub fn histograms(
    mr8: &Mr8,
    textons: &Textons,
    crop: Crop,
    images: &[PathBuf],
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<Vec<f64>>, PipelineError> {
    images
        .par_iter()
        .map(|p| {
            let r = responses_of(mr8, p, crop)?;
            progress(1);
            Ok(histogram(&r.data, textons))
        })
        .collect()
}

/// Summary of the cross-validation stored with a classifier.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CvSummary {
    /// Folds used.
    pub folds: usize,
    /// Column the folds were grouped by, if any.
    pub grouped_by: Option<String>,
    /// Cross-validated accuracy at the chosen parameters.
    pub accuracy: f64,
    /// Chosen `C`.
    pub c: f64,
    /// Chosen `gamma`.
    pub gamma: f64,
    /// `(C, gamma, accuracy)` over the grid.
    pub grid: Vec<(f64, f64, f64)>,
    /// Out-of-fold confusion counts `[true][predicted]`.
    pub confusion: ConfusionMatrix,
}

/// A trained texture classifier: crop, textons, SVM, and the cross-validated confusion
/// matrix as the HMM emission matrix `emission[true][predicted] = P(predicted | true)`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TextureClassifier {
    /// File format tag.
    pub format: String,
    /// Feature parameters used in training.
    pub features: FeatureParams,
    /// The textons.
    pub textons: Textons,
    /// The SVM trained on every training image at the chosen parameters.
    pub svm: Svm,
    /// Cross-validation summary.
    pub cv: CvSummary,
    /// `P(predicted | true)` from the out-of-fold predictions, with a pseudocount of 0.5 per
    /// cell so that no confusion is impossible; rows = true class, columns = predicted.
    pub emission: Vec<Vec<f64>>,
}

/// The format tag of [`TextureClassifier`] files.
pub const FORMAT: &str = "downlink-texture-classifier/1";

/// Pseudocount added to every confusion cell before normalising it into the emission matrix.
pub const EMISSION_PSEUDOCOUNT: f64 = 0.5;

impl TextureClassifier {
    /// Class names, in the SVM's order.
    pub fn classes(&self) -> &[String] {
        self.svm.classes()
    }

    /// The foreground crop.
    pub fn crop(&self) -> Result<Crop, PipelineError> {
        crop_from_spec(&self.features.crop)
    }

    /// Class probabilities of one texton histogram.
    pub fn classify_histogram(&self, h: &[f64]) -> Result<Vec<f64>, PipelineError> {
        Ok(self.svm.predict_proba(h)?)
    }

    /// The predicted class (the SVM's one-vs-one vote, the decision the cross-validated
    /// confusion matrix scores) and the class probabilities of images (parallel, in input
    /// order).
    pub fn predict_images(
        &self,
        mr8: &Mr8,
        images: &[PathBuf],
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<Vec<(usize, Vec<f64>)>, PipelineError> {
        let h = histograms(mr8, &self.textons, self.crop()?, images, progress)?;
        h.iter().map(|h| Ok((self.svm.predict(h)?, self.svm.predict_proba(h)?))).collect()
    }

    /// Class probabilities of images (parallel, in input order).
    pub fn classify_images(
        &self,
        mr8: &Mr8,
        images: &[PathBuf],
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<Vec<Vec<f64>>, PipelineError> {
        let h = histograms(mr8, &self.textons, self.crop()?, images, progress)?;
        h.iter().map(|h| self.classify_histogram(h)).collect()
    }
}

/// Trains a [`TextureClassifier`]: textons, histograms, cross-validated `(C, gamma)` (folds
/// grouped by `groups` when given), then the final SVM on all images.
/// `progress` is called once per image in each of the two image passes.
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
    let crop = features.validate()?;
    let textons = learn_textons(mr8, images, features, progress)?;
    let x = histograms(mr8, &textons, crop, images, progress)?;
    let report = classify::cross_validate(&x, labels, class_names, groups.map(|g| g.1), cv)?;
    let svm = classify::train(&x, labels, class_names, &report.best)?;
    let emission = report.confusion.row_normalised(EMISSION_PSEUDOCOUNT)?;
    let summary = CvSummary {
        folds: report.folds.iter().max().map_or(0, |m| m + 1),
        grouped_by: groups.map(|g| g.0.to_owned()),
        accuracy: report.accuracy,
        c: report.best.c,
        gamma: report.best.gamma,
        grid: report.grid.clone(),
        confusion: report.confusion.clone(),
    };
    let clf = TextureClassifier {
        format: FORMAT.into(),
        features: features.clone(),
        textons,
        svm,
        cv: summary,
        emission,
    };
    Ok((clf, report, x))
}
