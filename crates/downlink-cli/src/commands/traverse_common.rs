//! Shared by `run` and `evaluate-traverses`: classify a manifest's images in traverse order and
//! turn them into evidence for a model whose states are the classifier's classes.

use crate::args::{EvidenceKind, Switch};
use crate::output::progress_bar;
use anyhow::{bail, Result};
use downlink::defaults;
use downlink::hmm::{AdaptParams, Hmm};
use downlink::io::{read_model, read_table, Table};
use downlink::plan::{classify_table, input_provenance, Classified};
use downlink::texture::pipeline::TextureClassifier;
use std::path::{Path, PathBuf};

/// The classifier, the model and the image folder, shared by `run` and `evaluate-traverses`.
#[derive(clap::Args, Debug)]
pub struct ClassifierInputs {
    /// classifier.json written by `texture train` (default: the built-in AI4Mars Navcam
    /// classifier)
    #[arg(long)]
    pub classifier: Option<PathBuf>,
    /// MODEL.toml whose states are the classifier's classes, from `fit --from-classifier`
    /// (default: the built-in model of the built-in classifier)
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// How classifications become evidence: soft (probabilities over training frequencies) or
    /// hard (the predicted class through the confusion matrix)
    #[arg(long, value_enum, default_value = "soft")]
    pub evidence: EvidenceKind,
    /// Re-estimate the transitions on the traverse being planned (MAP-EM, the model's
    /// transitions as a Dirichlet prior worth --prior-strength transitions per state)
    #[arg(long, value_enum, default_value = "off")]
    pub adapt_transitions: Switch,
    /// With --adapt-transitions on: the prior's strength (inf = no adaptation)
    #[arg(long, value_name = "KAPPA", default_value_t = AdaptParams::default().prior_strength)]
    pub prior_strength: f64,
    /// Folder the manifest's `file` column is relative to
    #[arg(long, display_order = 1)]
    pub images: PathBuf,
    /// Column with the true labels, if the manifest has them (for the realised errors)
    #[arg(long, default_value = "label")]
    pub label_column: String,
}

impl ClassifierInputs {
    /// The classifier and the model: the files given, or the built-in pair.
    pub fn load(&self) -> Result<(TextureClassifier, Hmm)> {
        let clf = match &self.classifier {
            Some(p) => TextureClassifier::load(p)?,
            None => defaults::classifier()?,
        };
        let hmm = match &self.model {
            Some(p) => read_model(p)?,
            None => defaults::model()?,
        };
        check_match(&clf, &hmm, &shown(&self.classifier), &shown(&self.model))?;
        Ok((clf, hmm))
    }

    /// The classifier's and the model's provenance: name, version and training data for the
    /// built-in pair, else the files, and the classifier's descriptors and cross-validated accuracy.
    pub fn models_provenance(&self, clf: &TextureClassifier) -> Vec<(String, String)> {
        let name = |p: &Option<PathBuf>| p.as_ref().map(|p| p.display().to_string());
        defaults::models_provenance(clf, name(&self.classifier), name(&self.model))
    }

    /// Inputs and their provenance, for summaries: [`Self::models_provenance`], then the
    /// images, the manifest, the evidence route and the transitions.
    pub fn provenance(&self, clf: &TextureClassifier, manifest: &str) -> Vec<(String, String)> {
        let mut out = self.models_provenance(clf);
        let adapt = self.adapt();
        out.extend(input_provenance(&self.images, manifest, self.evidence.into(), adapt.as_ref()));
        out
    }

    /// The training envelope of the model file (or of the built-in model), if it has one.
    pub fn envelope(&self) -> Result<Option<downlink::eval::Envelope>> {
        Ok(match &self.model {
            Some(p) => downlink::io::read_model_file(p)?.envelope,
            None => defaults::model_file()?.envelope,
        })
    }

    /// The adaptation of the transitions asked for, if any.
    pub fn adapt(&self) -> Option<AdaptParams> {
        (self.adapt_transitions == Switch::On)
            .then(|| AdaptParams::with_strength(self.prior_strength))
    }
}

/// A classifier or model file as outputs name it, or the built-in one.
fn shown(path: &Option<PathBuf>) -> String {
    path.as_ref().map_or_else(defaults::label, |p| p.display().to_string())
}

/// Checks that the model's states and symbols are the classifier's classes, in the same order.
fn check_match(clf: &TextureClassifier, hmm: &Hmm, clf_name: &str, model_name: &str) -> Result<()> {
    let classes = clf.classes();
    if hmm.states() != classes || hmm.symbols() != classes {
        bail!(
            "{}: model states [{}] and symbols [{}] do not match the classes of {} [{}]; \
             fit the model with `downlink fit --from-classifier`",
            model_name,
            hmm.states().join(", "),
            hmm.symbols().join(", "),
            clf_name,
            classes.join(", ")
        );
    }
    Ok(())
}

/// Reads everything and classifies every image of the manifest (rows in file order), or of the
/// folder in file-name order without a manifest ([`classify_table`], with a progress bar).
///
/// With `foreign_truth`, a true label that is no class of the classifier is allowed and read as
/// the index `d` ([`Table::indices_or_foreign`]); without it, it is an error.
pub fn classify_manifest(
    inputs: &ClassifierInputs,
    manifest: Option<&Path>,
    skip_bad: bool,
    foreign_truth: bool,
) -> Result<(TextureClassifier, Hmm, Classified)> {
    let (clf, hmm) = inputs.load()?;
    let table = read_manifest(inputs, manifest)?;
    let bar = progress_bar(table.len() as u64, "images");
    // With foreign labels, the truth is read leniently below, not by classify_table.
    let label = if foreign_truth { "" } else { inputs.label_column.as_str() };
    let mut c =
        classify_table(&clf, &hmm, &inputs.images, table, label, skip_bad, &|n| bar.inc(n))?;
    bar.finish_and_clear();
    if foreign_truth && c.table.column(&inputs.label_column).is_some() {
        c.truth = Some(c.table.indices_or_foreign(&inputs.label_column, hmm.states())?);
    }
    Ok((clf, hmm, c))
}

/// The manifest, or the image folder's files in name order.
pub fn read_manifest(inputs: &ClassifierInputs, manifest: Option<&Path>) -> Result<Table> {
    Ok(match manifest {
        Some(m) => read_table(m)?,
        None => Table::image_folder(&inputs.images)?,
    })
}
