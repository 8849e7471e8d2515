//! Shared by `run` and `evaluate-traverses`: classify a manifest's images in traverse order and
//! turn them into evidence for a model whose states are the classifier's classes.

use crate::args::{EvidenceKind, Switch};
use crate::output::progress_bar;
use anyhow::{bail, Result};
use downlink::defaults;
use downlink::hmm::{AdaptParams, Evidence, Hmm};
use downlink::io::{read_model, read_table, Table};
use downlink::plan::SkippedImage;
use downlink::texture::pipeline::TextureClassifier;
use downlink::texture::Mr8;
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

    /// Inputs and their provenance, for plans and summaries: the classifier and model (name,
    /// version and training data for the built-in pair), their cross-validated accuracy, the
    /// images, the manifest and the evidence route.
    pub fn provenance(&self, clf: &TextureClassifier, manifest: &str) -> Vec<(String, String)> {
        let mut out = match (&self.classifier, &self.model) {
            (None, None) => defaults::provenance(clf),
            (c, m) => {
                vec![
                    ("classifier".into(), shown(c)),
                    ("model".into(), shown(m)),
                    ("cross-validated accuracy".into(), format!("{:.4}", clf.cv().accuracy())),
                ]
            }
        };
        out.push(("images".into(), self.images.display().to_string()));
        out.push(("manifest".into(), manifest.to_owned()));
        out.push(("evidence".into(), self.evidence.name().to_owned()));
        let transitions = match self.adapt() {
            Some(a) => {
                format!("adapted to the traverse (MAP-EM, prior strength {})", a.prior_strength)
            }
            None => "as in the model".to_owned(),
        };
        out.push(("transitions".into(), transitions));
        out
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

/// A classified traverse.
pub struct Classified {
    pub clf: TextureClassifier,
    pub table: Table,
    pub paths: Vec<PathBuf>,
    pub hmm: Hmm,
    /// Predicted class per image, as a model state (and symbol) index.
    pub obs: Vec<usize>,
    /// Class probabilities per image (classifier order = model state order).
    pub probs: Vec<Vec<f64>>,
    /// True state per image, when the manifest has the label column.
    pub truth: Option<Vec<usize>>,
    /// Images left out as unreadable (`--skip-bad-images`), in manifest order.
    pub skipped: Vec<SkippedImage>,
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
/// folder in file-name order without a manifest.
///
/// With `skip_bad`, an image that is missing or cannot be read or decoded is left out (its row
/// is dropped from the table) and listed in [`Classified::skipped`] instead of ending the run;
/// without it the first such image is the error.
pub fn classify_manifest(
    inputs: &ClassifierInputs,
    manifest: Option<&Path>,
    skip_bad: bool,
) -> Result<Classified> {
    let (clf, hmm) = inputs.load()?;
    let mut table = match manifest {
        Some(m) => read_table(m)?,
        None => Table::image_folder(&inputs.images)?,
    };
    let mr8 = Mr8::rfs();
    let bar = progress_bar(table.len() as u64, "images");
    let (paths, out, skipped) = if skip_bad {
        classify_each(&clf, &mr8, &mut table, &inputs.images, &|n| bar.inc(n))?
    } else {
        let rows: Vec<usize> = (0..table.len()).collect();
        let paths = table.image_paths(&inputs.images, &rows)?;
        let out = clf.predict_images(&mr8, &paths, &|n| bar.inc(n))?;
        (paths, out, Vec::new())
    };
    bar.finish_and_clear();
    let truth = match table.column(&inputs.label_column) {
        Some(_) => Some(table.indices_of(&inputs.label_column, hmm.states())?),
        None => None,
    };
    let (obs, probs): (Vec<usize>, Vec<Vec<f64>>) = out.into_iter().unzip();
    Ok(Classified { clf, table, paths, hmm, obs, probs, truth, skipped })
}

/// Predicted class and class probabilities of one image.
type Prediction = (usize, Vec<f64>);

/// Classifies the images of `table` one by one, drops the rows whose image is missing or
/// unreadable from `table`, and returns the paths and predictions of the others with the
/// skipped ones.
fn classify_each(
    clf: &TextureClassifier,
    mr8: &Mr8,
    table: &mut Table,
    base: &Path,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(Vec<PathBuf>, Vec<Prediction>, Vec<SkippedImage>)> {
    use rayon::prelude::*;
    let files = table.values("file")?.into_iter().map(str::to_owned).collect::<Vec<_>>();
    let results: Vec<Result<(PathBuf, Prediction), String>> = (0..table.len())
        .into_par_iter()
        .map(|i| {
            let path = table.image_paths(base, &[i]).map_err(|e| e.to_string())?.remove(0);
            let mut out = clf
                .predict_images(mr8, std::slice::from_ref(&path), progress)
                .map_err(|e| e.to_string())?;
            Ok((path, out.remove(0)))
        })
        .collect();
    let (mut paths, mut preds, mut skipped, mut keep) = (vec![], vec![], vec![], vec![]);
    for (i, (r, file)) in results.into_iter().zip(files).enumerate() {
        match r {
            Ok((p, pred)) => {
                paths.push(p);
                preds.push(pred);
                keep.push(i);
            }
            Err(error) => skipped.push(SkippedImage { file, error }),
        }
    }
    if paths.is_empty() {
        bail!("{}: no image could be read ({} skipped)", table.file, skipped.len());
    }
    table.records = keep.iter().map(|&i| std::mem::take(&mut table.records[i])).collect();
    table.lines = keep.iter().map(|&i| table.lines[i]).collect();
    Ok((paths, preds, skipped))
}

impl Classified {
    /// Evidence of every image (soft: class probabilities over the training class
    /// frequencies; hard: the predicted class through the emission matrix), with the `known`
    /// labels of the manifest's `known` column when present.
    pub fn evidence(&self, kind: EvidenceKind) -> Result<Evidence> {
        let mut ev = match kind {
            EvidenceKind::Hard => Evidence::from_symbols(&self.hmm, &self.obs)?,
            EvidenceKind::Soft => {
                let prior = self.clf.cv().confusion().class_frequencies();
                Evidence::from_class_probabilities(&self.hmm, &self.probs, &prior)?
            }
        };
        if let Some(k) = self.table.column("known") {
            for (i, r) in self.table.records.iter().enumerate() {
                let v = &r[k];
                if v.is_empty() {
                    continue;
                }
                let x = self.hmm.state_index(v).ok_or_else(|| {
                    self.table.error_at(i, "known", format!("{v:?} is not a state of the model"))
                })?;
                ev.set_known(i, x)?;
            }
        }
        Ok(ev)
    }

    /// The `file` column.
    pub fn files(&self) -> Result<Vec<String>> {
        Ok(self.table.values("file")?.into_iter().map(str::to_owned).collect())
    }
}
