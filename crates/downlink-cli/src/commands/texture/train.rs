//! `downlink texture train`.

use crate::output::{emit, progress_bar, Output};
use anyhow::{bail, Result};
use clap::Args;
use downlink::classify::CvParams;
use downlink::io::{read_table, write_atomic, Table};
use downlink::texture::pipeline::{self, FeatureParams};
use downlink::texture::textons::KMeansParams;
use downlink::texture::Mr8;
use serde::Serialize;
use std::collections::BTreeSet;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
#[command(about = "Learn textons and an RBF SVM from labelled images (C and gamma by \
                   cross-validation); write classifier.json with the cross-validated confusion \
                   matrix P(predicted | true), the HMM emission matrix")]
pub struct TrainArgs {
    /// Folder the manifest's `file` column is relative to
    #[arg(long)]
    pub images: PathBuf,
    /// CSV with a `file` column and a label column
    #[arg(long)]
    pub manifest: PathBuf,
    /// Column with the class of each image
    #[arg(long, default_value = "label")]
    pub label_column: String,
    /// Column whose values must stay together in one fold (e.g. `site`)
    #[arg(long, alias = "group-column")]
    pub segment_column: Option<String>,
    /// Cross-validation folds
    #[arg(long, default_value_t = 10)]
    pub folds: usize,
    /// Number of textons
    #[arg(long, default_value_t = 16)]
    pub textons: usize,
    /// Training images used to learn the textons
    #[arg(long, default_value_t = 200)]
    pub texton_images: usize,
    /// Foreground crop: full, bottom:FRACTION or rows:TOP:BOTTOM
    #[arg(long, default_value = "bottom:0.5")]
    pub crop: String,
    /// Only these classes (comma-separated); rows of other classes are left out
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub classes: Vec<String>,
    /// C values to try (comma-separated; default 0.5, 2, 8, ..., 512)
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub c_grid: Vec<f64>,
    /// gamma values to try (comma-separated)
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub gamma_grid: Vec<f64>,
    /// Seed of texton sampling, k-means++ and the folds
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Where to write the classifier
    #[arg(long, value_name = "classifier.json")]
    pub out: PathBuf,
    /// Print a JSON summary instead of text
    #[arg(long)]
    pub json: bool,
}

/// What `texture train` prints.
#[derive(Serialize)]
struct Trained {
    classifier: String,
    images: usize,
    classes: Vec<String>,
    textons: usize,
    cv_accuracy: f64,
    folds: usize,
    grouped_by: Option<String>,
    c: f64,
    gamma: f64,
    confusion: Vec<Vec<usize>>,
    emission: Vec<Vec<f64>>,
    seconds: f64,
    #[serde(skip)]
    confusion_table: String,
}

impl Output for Trained {
    fn text(&self) -> String {
        let grouped =
            self.grouped_by.as_ref().map_or(String::new(), |g| format!(" grouped by '{g}'"));
        format!(
            "{} images, {} classes, {} textons; {}-fold cross-validation{grouped}\n\
             chosen C = {}, gamma = {}: cross-validated accuracy {:.2}%\n\n\
             confusion (rows = true, columns = predicted), out-of-fold:\n{}\n\
             wrote {} in {:.1} s\n",
            self.images,
            self.classes.len(),
            self.textons,
            self.folds,
            self.c,
            self.gamma,
            100.0 * self.cv_accuracy,
            self.confusion_table,
            self.classifier,
            self.seconds
        )
    }
}

/// The labelled rows to train on: the rows of `classes` (all when none are given), their
/// class indices and the class names (sorted when not given).
fn labelled_rows(a: &TrainArgs, table: &Table) -> Result<(Vec<usize>, Vec<usize>, Vec<String>)> {
    let labels = table.values(&a.label_column)?;
    let rows: Vec<usize> = (0..table.len())
        .filter(|&i| a.classes.is_empty() || a.classes.iter().any(|c| c == labels[i]))
        .collect();
    if let Some(&i) = rows.iter().find(|&&i| labels[i].is_empty()) {
        return Err(table
            .error_at(i, &a.label_column, "empty label: expected a class name")
            .into());
    }
    let classes: Vec<String> = if a.classes.is_empty() {
        rows.iter().map(|&i| labels[i].to_owned()).collect::<BTreeSet<_>>().into_iter().collect()
    } else {
        a.classes.clone()
    };
    if classes.len() < 2 {
        bail!(
            "{}: column '{}' has {} class(es); a classifier needs at least 2",
            table.file,
            a.label_column,
            classes.len()
        );
    }
    let codes =
        rows.iter().map(|&i| classes.iter().position(|c| c == labels[i]).unwrap_or(0)).collect();
    Ok((rows, codes, classes))
}

pub fn run(a: TrainArgs) -> Result<()> {
    let start = Instant::now();
    let table = read_table(&a.manifest)?;
    let (rows, labels, classes) = labelled_rows(&a, &table)?;
    let groups: Option<Vec<String>> = match &a.segment_column {
        Some(g) => {
            let v = table.values(g)?;
            Some(rows.iter().map(|&i| v[i].to_owned()).collect())
        }
        None => None,
    };
    let paths = table.image_paths(&a.images, &rows)?;
    let features = FeatureParams {
        crop: a.crop.clone(),
        kmeans: KMeansParams { k: a.textons, ..KMeansParams::default() },
        texton_images: a.texton_images,
        seed: a.seed,
        ..FeatureParams::default()
    };
    let mut cv = CvParams { folds: a.folds, seed: a.seed, ..CvParams::default() };
    for (grid, given, name) in [
        (&mut cv.c_grid, &a.c_grid, "--c-grid"),
        (&mut cv.gamma_grid, &a.gamma_grid, "--gamma-grid"),
    ] {
        if let Some(&v) = given.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
            bail!("{name}: values must be positive, got {v}");
        }
        if !given.is_empty() {
            *grid = given.clone();
        }
    }
    let passes = (a.texton_images.min(paths.len()) + paths.len()) as u64;
    let bar = progress_bar(passes, "images");
    let groups = a.segment_column.as_deref().zip(groups.as_deref());
    let (clf, report, _) =
        pipeline::train(&Mr8::rfs(), &paths, &labels, &classes, groups, &features, &cv, &|n| {
            bar.inc(n)
        })?;
    bar.finish_and_clear();
    write_atomic(&a.out, serde_json::to_string(&clf)?.as_bytes())?;
    let out = Trained {
        classifier: a.out.display().to_string(),
        images: paths.len(),
        classes,
        textons: a.textons,
        cv_accuracy: report.accuracy,
        folds: clf.cv().folds(),
        grouped_by: a.segment_column.clone(),
        c: report.best.c,
        gamma: report.best.gamma,
        confusion_table: report.confusion.to_string(),
        confusion: report.confusion.counts().to_vec(),
        emission: clf.emission().to_vec(),
        seconds: start.elapsed().as_secs_f64(),
    };
    emit(&out, a.json)
}
