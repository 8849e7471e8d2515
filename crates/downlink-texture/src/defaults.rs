//! The texture classifier and the traverse model that ship with downlink, so that a folder of
//! Navcam images plans with no training at all.
//!
//! Both are trained by the committed script `bench/train_default.sh` from the AI4Mars
//! Curiosity Navcam terrain labels (Swan et al., "AI4MARS: A Dataset for Terrain-Aware
//! Autonomous Driving on Mars", CVPR Workshops 2021): every site, the classes with at least 20
//! images (bedrock, sand, soil; `big_rock`, 2 images, is left out). The classifier is the
//! configuration of the descriptor search of [`crate::texture::search`] (descriptor families,
//! kernel, C and gamma) with the best 10-fold cross-validated accuracy, folds grouped by site:
//! MR8 textons (64, Hellinger), local binary patterns and co-occurrence statistics. The model's
//! emissions are the classifier's cross-validated (out-of-fold) confusion matrix and its
//! transitions are counted over the label sequences of the sites (in spacecraft-clock order).
//! The files are compiled into the library (`crates/downlink-texture/models/ai4mars-navcam/`), read and
//! checked like any other file on first use.
//!
//! ```
//! let clf = downlink_texture::defaults::classifier().unwrap();
//! let hmm = downlink_texture::defaults::model().unwrap();
//! assert_eq!(clf.classes(), hmm.states()); // one state per class, in the same order
//! assert_eq!(clf.classes(), ["bedrock", "sand", "soil"]);
//! let about = downlink_texture::defaults::provenance(&clf);
//! assert!(about.iter().any(|(k, v)| k == "classifier" && v.starts_with(downlink_texture::defaults::NAME)));
//! ```

use crate::texture::pipeline::{PipelineError, TextureClassifier};
use downlink_core::hmm::Hmm;
use downlink_core::io::{parse_model, IoError};

/// Name of the shipped classifier and model.
pub const NAME: &str = "ai4mars-navcam";

/// Version of the shipped pair; raised whenever `bench/train_default.sh` is rerun with other
/// data or settings.
pub const VERSION: &str = "3";

/// What the shipped pair was trained on.
pub const TRAINING_DATA: &str = "AI4Mars Curiosity Navcam terrain labels (Swan et al. 2021): \
     2,600 images of 64 sites, classes bedrock, sand, soil (big_rock, 2 images, excluded)";

const CLASSIFIER_JSON: &str = include_str!("../models/ai4mars-navcam/classifier.json");
const MODEL_TOML: &str = include_str!("../models/ai4mars-navcam/model.toml");

/// The shipped texture classifier.
///
/// # Errors
/// Only if the compiled-in file were corrupt (a test reads it).
pub fn classifier() -> Result<TextureClassifier, PipelineError> {
    TextureClassifier::from_json(CLASSIFIER_JSON, "built-in classifier")
}

/// The shipped traverse model: its states and symbols are the classifier's classes.
///
/// # Errors
/// Only if the compiled-in file were corrupt (a test reads it).
pub fn model() -> Result<Hmm, IoError> {
    parse_model(MODEL_TOML, "built-in model")
}

/// The shipped model with the envelope of its training traverses
/// ([`parse_model_file`](downlink_core::io::parse_model_file)).
///
/// # Errors
/// As [`model`].
pub fn model_file() -> Result<downlink_core::io::ModelFile, IoError> {
    downlink_core::io::parse_model_file(MODEL_TOML, "built-in model")
}

/// How outputs name the shipped classifier or model: `ai4mars-navcam vN (built in)`.
pub fn label() -> String {
    format!("{NAME} v{VERSION} (built in)")
}

/// The provenance of the shipped pair for plans and reports: `classifier` (name and version),
/// `training data`, and the classifier's [`provenance`](TextureClassifier::provenance) (its
/// descriptors and cross-validated accuracy).
pub fn provenance(clf: &TextureClassifier) -> Vec<(String, String)> {
    let mut out = vec![
        ("classifier".into(), label()),
        ("model".into(), label()),
        ("training data".into(), TRAINING_DATA.into()),
    ];
    out.extend(clf.provenance());
    out
}

/// The provenance of a classifier and a model as plans and reports show it: [`provenance`] when
/// both are the built-in pair (`None`), else the names given (the built-in one's [`label`] for a
/// `None`), then the classifier's [`provenance`](TextureClassifier::provenance).
pub fn models_provenance(
    clf: &TextureClassifier,
    classifier: Option<String>,
    model: Option<String>,
) -> Vec<(String, String)> {
    if classifier.is_none() && model.is_none() {
        return provenance(clf);
    }
    let mut out = vec![
        ("classifier".into(), classifier.unwrap_or_else(label)),
        ("model".into(), model.unwrap_or_else(label)),
    ];
    out.extend(clf.provenance());
    out
}
