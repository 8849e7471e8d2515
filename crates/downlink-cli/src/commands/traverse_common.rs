//! Shared by `run` and `evaluate-traverses`: classify a manifest's images in traverse order and
//! turn them into evidence for a model whose states are the classifier's classes.

use crate::output::progress_bar;
use anyhow::{bail, Result};
use downlink::hmm::{Evidence, Hmm};
use downlink::io::{read_model, read_table, Table};
use downlink::texture::pipeline::TextureClassifier;
use downlink::texture::Mr8;
use std::path::{Path, PathBuf};

/// The classifier, the model and the image folder, shared by `run` and `evaluate-traverses`.
#[derive(clap::Args, Debug)]
pub struct ClassifierInputs {
    /// classifier.json written by `texture train`
    #[arg(long)]
    pub classifier: PathBuf,
    /// MODEL.toml whose states are the classifier's classes (`fit --from-classifier`)
    #[arg(long)]
    pub model: PathBuf,
    /// Folder the manifest's `file` column is relative to
    #[arg(long)]
    pub images: PathBuf,
    /// Column with the true labels, if the manifest has them (for the realised errors)
    #[arg(long, default_value = "label")]
    pub label_column: String,
}

impl ClassifierInputs {
    /// Inputs and their provenance, for plans and summaries.
    pub fn provenance(&self, manifest: &str) -> Vec<(String, String)> {
        vec![
            ("classifier".into(), self.classifier.display().to_string()),
            ("model".into(), self.model.display().to_string()),
            ("images".into(), self.images.display().to_string()),
            ("manifest".into(), manifest.to_owned()),
        ]
    }
}

/// A classified traverse.
pub struct Classified {
    pub table: Table,
    pub paths: Vec<PathBuf>,
    pub hmm: Hmm,
    /// Predicted class per image, as a model state (and symbol) index.
    pub obs: Vec<usize>,
    /// Class probabilities per image (classifier order = model state order).
    pub probs: Vec<Vec<f64>>,
    /// True state per image, when the manifest has the label column.
    pub truth: Option<Vec<usize>>,
}

/// Checks that the model's states and symbols are the classifier's classes, in the same order.
fn check_match(
    clf: &TextureClassifier,
    hmm: &Hmm,
    clf_path: &Path,
    model_path: &Path,
) -> Result<()> {
    let classes = clf.classes();
    if hmm.states() != classes || hmm.symbols() != classes {
        bail!(
            "{}: model states [{}] and symbols [{}] do not match the classes of {} [{}]; \
             fit the model with `downlink fit --from-classifier`",
            model_path.display(),
            hmm.states().join(", "),
            hmm.symbols().join(", "),
            clf_path.display(),
            classes.join(", ")
        );
    }
    Ok(())
}

/// Reads everything and classifies every image of the manifest (rows in file order), or of the
/// folder in file-name order without a manifest.
pub fn classify_manifest(inputs: &ClassifierInputs, manifest: Option<&Path>) -> Result<Classified> {
    let clf = TextureClassifier::load(&inputs.classifier)?;
    let hmm = read_model(&inputs.model)?;
    check_match(&clf, &hmm, &inputs.classifier, &inputs.model)?;
    let table = match manifest {
        Some(m) => read_table(m)?,
        None => folder_table(&inputs.images)?,
    };
    let rows: Vec<usize> = (0..table.len()).collect();
    let paths = table.image_paths(&inputs.images, &rows)?;
    let truth = match table.column(&inputs.label_column) {
        Some(_) => Some(table.indices_of(&inputs.label_column, hmm.states())?),
        None => None,
    };
    let bar = progress_bar(paths.len() as u64, "images");
    let out = clf.predict_images(&Mr8::rfs(), &paths, &|n| bar.inc(n))?;
    bar.finish_and_clear();
    let (obs, probs): (Vec<usize>, Vec<Vec<f64>>) = out.into_iter().unzip();
    Ok(Classified { table, paths, hmm, obs, probs, truth })
}

impl Classified {
    /// Evidence of every image: the classifications through the model's emission matrix, with
    /// the `known` labels of the manifest's `known` column when present.
    pub fn evidence(&self) -> Result<Evidence> {
        let mut ev = Evidence::from_symbols(&self.hmm, &self.obs)?;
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

/// Without a manifest: every .png/.jpg/.jpeg in `images`, in file-name order (the traverse
/// order for names with a running number or a clock count).
pub fn folder_table(images: &Path) -> Result<Table> {
    let mut files: Vec<String> = std::fs::read_dir(images)
        .map_err(|e| anyhow::anyhow!("{}: cannot read the folder: {e}", images.display()))?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file() && super::texture::manifest::is_image(&e.path()))
        .filter_map(|e| e.file_name().to_str().map(str::to_owned))
        .collect();
    files.sort();
    if files.is_empty() {
        bail!("{}: no .png or .jpg images", images.display());
    }
    Ok(Table {
        file: images.display().to_string(),
        header_line: 1,
        header: vec!["file".into()],
        lines: (2..files.len() + 2).collect(),
        records: files.into_iter().map(|f| vec![f]).collect(),
    })
}
