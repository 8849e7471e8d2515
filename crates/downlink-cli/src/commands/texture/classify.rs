//! `downlink texture classify`.

use crate::output::{emit, progress_bar, Output};
use anyhow::Result;
use clap::Args;
use downlink::classify::ConfusionMatrix;
use downlink::io::{read_table, write_atomic, Table};
use downlink::texture::pipeline::{Analysed, TextureClassifier};
use downlink::texture::Mr8;
use serde::Serialize;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(about = "Classify images; write file, predicted, p_<class>... (plus the manifest's \
                   other columns), and report accuracy when the manifest has labels")]
pub struct ClassifyArgs {
    /// classifier.json written by `texture train` (default: the built-in AI4Mars Navcam
    /// classifier)
    #[arg(long)]
    pub classifier: Option<PathBuf>,
    /// Folder the manifest's `file` column is relative to
    #[arg(long)]
    pub images: PathBuf,
    /// CSV with a `file` column (other columns are copied through); without one, every image
    /// of --images in file-name order
    #[arg(long)]
    pub manifest: Option<PathBuf>,
    /// Column with the true class, if present
    #[arg(long, default_value = "label")]
    pub label_column: String,
    /// Where to write the predictions
    #[arg(long, value_name = "predictions.csv")]
    pub out: PathBuf,
    /// Print a JSON summary instead of text
    #[arg(long)]
    pub json: bool,
}

/// What `texture classify` prints.
#[derive(Serialize)]
struct Classified {
    classifier: String,
    descriptors: String,
    cv_accuracy: f64,
    images: usize,
    classes: Vec<String>,
    predictions: String,
    accuracy: Option<f64>,
    /// Per true class, the fraction of its images classified as it (recall).
    class_accuracy: Option<Vec<f64>>,
    confusion: Option<Vec<Vec<usize>>>,
    #[serde(skip)]
    table: Option<String>,
}

impl Output for Classified {
    fn text(&self) -> String {
        let mut s = format!("{} images classified -> {}\n", self.images, self.predictions);
        if let (Some(acc), Some(table)) = (self.accuracy, &self.table) {
            let per: Vec<String> = self
                .classes
                .iter()
                .zip(self.class_accuracy.iter().flatten())
                .map(|(c, a)| format!("{c} {:.2}%", 100.0 * a))
                .collect();
            s += &format!(
                "accuracy {:.2}% ({})\n\nconfusion (rows = true, columns = predicted):\n{table}\n",
                100.0 * acc,
                per.join(", ")
            );
        }
        s
    }
}

/// Per true class (row), the fraction of its images on the diagonal (`NaN`-free: a class with
/// no images gets 0).
fn class_accuracy(c: &ConfusionMatrix) -> Vec<f64> {
    c.counts()
        .iter()
        .enumerate()
        .map(|(i, row)| {
            let n: usize = row.iter().sum();
            if n == 0 {
                0.0
            } else {
                row[i] as f64 / n as f64
            }
        })
        .collect()
}

/// predictions.csv: `file, predicted, p_<class>...`, with a novelty model `novelty,
/// novelty_score, novelty_features`, then the manifest's other columns.
fn predictions_csv(
    table: &Table,
    clf: &TextureClassifier,
    analysed: &[Analysed],
) -> Result<Vec<u8>> {
    let classes = clf.classes();
    let mut w = csv::Writer::from_writer(Vec::new());
    let f = table.require("file")?;
    let mut header = vec!["file".to_owned(), "predicted".to_owned()];
    header.extend(classes.iter().map(|c| format!("p_{c}")));
    let novel = clf.novelty().is_some();
    if novel {
        header.extend(NOVELTY_COLUMNS.iter().map(|c| c.to_string()));
    }
    let others: Vec<usize> = (0..table.header.len()).filter(|&j| j != f).collect();
    header.extend(others.iter().map(|&j| table.header[j].clone()));
    w.write_record(&header)?;
    for (rec, a) in table.records.iter().zip(analysed) {
        let mut row = vec![rec[f].clone(), classes[a.predicted].clone()];
        row.extend(a.proba.iter().map(|p| format!("{p:.6}")));
        if let Some(n) = clf.novelty_of(&a.features, 3) {
            row.extend([format!("{:.2}", n.percentile), format!("{:.6e}", n.score), n.why()]);
        }
        row.extend(others.iter().map(|&j| rec[j].clone()));
        w.write_record(&row)?;
    }
    Ok(w.into_inner()?)
}

/// The novelty columns of predictions.csv: the percentile among the training images'
/// out-of-fold scores, the score, and the features that contribute most to it.
pub const NOVELTY_COLUMNS: [&str; 3] = ["novelty", "novelty_score", "novelty_features"];

pub fn run(a: ClassifyArgs) -> Result<()> {
    let clf = match &a.classifier {
        Some(p) => TextureClassifier::load(p)?,
        None => downlink::defaults::classifier()?,
    };
    let table = match &a.manifest {
        Some(m) => read_table(m)?,
        None => Table::image_folder(&a.images)?,
    };
    let rows: Vec<usize> = (0..table.len()).collect();
    let paths = table.image_paths(&a.images, &rows)?;
    let classes = clf.classes().to_vec();
    // True labels, when the manifest has them: every one must be a class of the classifier.
    let truth = match table.column(&a.label_column) {
        Some(_) => Some(table.indices_of(&a.label_column, &classes)?),
        None => None,
    };
    let bar = progress_bar(paths.len() as u64, "images");
    let analysed = clf.analyse_images(&Mr8::rfs(), &paths, &|n| bar.inc(n))?;
    bar.finish_and_clear();
    let predicted: Vec<usize> = analysed.iter().map(|a| a.predicted).collect();
    write_atomic(&a.out, &predictions_csv(&table, &clf, &analysed)?)?;
    let confusion = match &truth {
        Some(t) => Some(ConfusionMatrix::from_predictions(classes.clone(), t, &predicted)?),
        None => None,
    };
    let out = Classified {
        classifier: a
            .classifier
            .as_ref()
            .map_or_else(downlink::defaults::label, |p| p.display().to_string()),
        descriptors: clf.descriptors_summary(),
        cv_accuracy: clf.cv().accuracy(),
        images: paths.len(),
        classes,
        predictions: a.out.display().to_string(),
        accuracy: confusion.as_ref().map(|c| c.accuracy()),
        class_accuracy: confusion.as_ref().map(class_accuracy),
        table: confusion.as_ref().map(|c| c.to_string()),
        confusion: confusion.map(|c| c.counts().to_vec()),
    };
    emit(&out, a.json)
}
