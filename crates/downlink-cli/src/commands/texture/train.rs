//! `downlink texture train`.

use crate::output::{emit, progress_bar, Output};
use anyhow::{bail, Result};
use clap::Args;
use downlink::classify::{CvParams, Kernel};
use downlink::io::{read_table, write_atomic, Table};
use downlink::texture::descriptors::{Descriptor, DescriptorSet};
use downlink::texture::pipeline::{ExcludedClass, FeatureParams, Normalisation};
use downlink::texture::search::{self, SearchResult, SearchSpace};
use downlink::texture::Mr8;
use serde::Serialize;
use std::collections::BTreeSet;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
#[command(about = "Learn descriptors and an SVM from labelled images (descriptor families, \
                   textons, kernel, C and gamma by cross-validation); write classifier.json \
                   with the cross-validated confusion matrix P(predicted | true), the HMM \
                   emission matrix")]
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
    /// Configurations to search: `descriptors` (every combination of 64-texton Hellinger
    /// histograms, LBP and grey-level statistics, RBF kernel, C and gamma grids), `textons`
    /// (16, 32, 64 textons x l1, hellinger x rbf, chi2, intersection, with C and gamma grids)
    /// or `seed` (16 textons, l1, rbf: the seed paper's classifier); the best by
    /// cross-validated accuracy
    #[arg(long, value_enum, default_value_t = Preset::Descriptors)]
    pub preset: Preset,
    /// Descriptor sets to try, each families joined by '+' (e.g. `lbp+grey,textons+lbp+grey`;
    /// comma-separated; replaces the preset's)
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub descriptors: Vec<DescriptorSet>,
    /// Numbers of textons to try (comma-separated; replaces the preset's)
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub textons: Vec<usize>,
    /// Kernels to try: rbf, chi2, intersection (comma-separated; replaces the preset's)
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub kernel: Vec<Kernel>,
    /// Histogram normalisations to try: l1, hellinger (comma-separated; replaces the preset's)
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub normalisation: Vec<Normalisation>,
    /// Classes with fewer training images are left out (with a warning) and recorded in the
    /// classifier as excluded
    #[arg(long, default_value_t = 20)]
    pub min_class_images: usize,
    /// Training images used to learn the textons
    #[arg(long, default_value_t = 200)]
    pub texton_images: usize,
    /// Foreground crop: full, bottom:FRACTION or rows:TOP:BOTTOM
    #[arg(long, default_value = "bottom:0.5")]
    pub crop: String,
    /// Only these classes (comma-separated); rows of other classes are left out
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub classes: Vec<String>,
    /// C values to try, for every kernel and descriptor set (comma-separated; default: the
    /// preset's)
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub c_grid: Vec<f64>,
    /// gamma values to try for the rbf and chi2 kernels, for every descriptor set
    /// (comma-separated; default: the preset's)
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

/// The configurations `texture train` searches.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// The default search, over descriptor families.
    Descriptors,
    /// The search over texton configurations alone.
    #[value(alias = "search")]
    Textons,
    /// The seed paper's configuration.
    Seed,
}

impl Preset {
    fn name(self) -> &'static str {
        match self {
            Preset::Descriptors => "descriptors",
            Preset::Textons => "textons",
            Preset::Seed => "seed",
        }
    }
}

/// What `texture train` prints.
#[derive(Serialize)]
struct Trained {
    classifier: String,
    preset: &'static str,
    images: usize,
    classes: Vec<String>,
    excluded_classes: Vec<ExcludedClass>,
    descriptors: DescriptorSet,
    textons: usize,
    normalisation: Normalisation,
    kernel: Kernel,
    cv_accuracy: f64,
    folds: usize,
    grouped_by: Option<String>,
    c: f64,
    gamma: f64,
    confusion: Vec<Vec<usize>>,
    emission: Vec<Vec<f64>>,
    search: Vec<SearchResult>,
    seconds: f64,
    #[serde(skip)]
    confusion_table: String,
}

impl Trained {
    /// The chosen descriptors in words: `64 textons, hellinger histograms` for the texton
    /// histogram alone, the families (with the textons' configuration) otherwise.
    fn chosen(&self) -> String {
        let textons = format!("{} textons, {} histograms", self.textons, self.normalisation);
        if self.descriptors.is_textons_only() {
            textons
        } else if self.descriptors.contains(Descriptor::Textons) {
            format!("descriptors {} ({textons})", self.descriptors)
        } else {
            format!("descriptors {}", self.descriptors)
        }
    }
}

impl Output for Trained {
    fn text(&self) -> String {
        let grouped =
            self.grouped_by.as_ref().map_or(String::new(), |g| format!(" grouped by '{g}'"));
        let mut table = String::from(
            "descriptors             textons  histogram  kernel        C        gamma      CV accuracy\n",
        );
        for r in &self.search {
            let gamma = if r.kernel.uses_gamma() { r.gamma.to_string() } else { "-".into() };
            let with_textons = r.descriptors.contains(Descriptor::Textons);
            let (textons, hist) = if with_textons {
                (r.textons.to_string(), r.normalisation.name())
            } else {
                ("-".into(), "-")
            };
            table += &format!(
                "{:<22}  {:>7}  {:<9}  {:<12}  {:<7}  {:<9}  {:>6.2}%\n",
                r.descriptors.to_string(),
                textons,
                hist,
                r.kernel.name(),
                r.c,
                gamma,
                100.0 * r.cv_accuracy
            );
        }
        format!(
            "{} images, {} classes; {}-fold cross-validation{grouped}, preset {}\n\n{table}\n\
             chosen {}, {} kernel, C = {}, gamma = {}: cross-validated accuracy {:.2}%\n\n\
             confusion (rows = true, columns = predicted), out-of-fold:\n{}\n\
             wrote {} in {:.1} s\n",
            self.images,
            self.classes.len(),
            self.folds,
            self.preset,
            self.chosen(),
            self.kernel,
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
    // Unlabelled rows (an empty label: e.g. images that label-from-map left ambiguous) are
    // not trained on.
    let rows: Vec<usize> = (0..table.len())
        .filter(|&i| !labels[i].is_empty())
        .filter(|&i| a.classes.is_empty() || a.classes.iter().any(|c| c == labels[i]))
        .collect();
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

/// Leaves out the classes with fewer than `min` rows, with one warning line naming them.
fn exclude_rare(
    rows: Vec<usize>,
    labels: Vec<usize>,
    classes: Vec<String>,
    min: usize,
) -> (Vec<usize>, Vec<usize>, Vec<String>, Vec<ExcludedClass>) {
    let mut counts = vec![0usize; classes.len()];
    for &l in &labels {
        counts[l] += 1;
    }
    let keep: Vec<bool> = counts.iter().map(|&n| n >= min).collect();
    let excluded: Vec<ExcludedClass> = classes
        .iter()
        .zip(&counts)
        .filter(|&(_, &n)| n < min)
        .map(|(c, &n)| ExcludedClass { class: c.clone(), images: n })
        .collect();
    if excluded.is_empty() {
        return (rows, labels, classes, excluded);
    }
    let names: Vec<String> = excluded
        .iter()
        .map(|e| format!("{} ({} images < --min-class-images {min})", e.class, e.images))
        .collect();
    let noun = if excluded.len() == 1 { "class" } else { "classes" };
    eprintln!("downlink: warning: excluded {noun} {}", names.join(", "));
    let mut new_code = vec![usize::MAX; classes.len()];
    let mut kept = Vec::new();
    for (c, name) in classes.into_iter().enumerate() {
        if keep[c] {
            new_code[c] = kept.len();
            kept.push(name);
        }
    }
    let (rows, labels) = rows
        .into_iter()
        .zip(labels)
        .filter(|&(_, l)| keep[l])
        .map(|(r, l)| (r, new_code[l]))
        .unzip();
    (rows, labels, kept, excluded)
}

/// The search space of the preset, with the grids given on the command line in place of its own.
fn search_space(a: &TrainArgs) -> Result<SearchSpace> {
    let mut space = SearchSpace::preset(a.preset.name()).unwrap_or_default();
    if !a.descriptors.is_empty() {
        space.descriptor_sets = a.descriptors.clone();
    }
    for (name, given) in [("--c-grid", &a.c_grid), ("--gamma-grid", &a.gamma_grid)] {
        if let Some(&v) = given.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
            bail!("{name}: values must be positive, got {v}");
        }
    }
    if !a.c_grid.is_empty() {
        space.c_grid = a.c_grid.clone();
        space.standardised_c_grid = a.c_grid.clone();
    }
    if !a.gamma_grid.is_empty() {
        space.rbf_gamma_grid = a.gamma_grid.clone();
        space.chi2_gamma_grid = a.gamma_grid.clone();
        space.standardised_gamma_grid = a.gamma_grid.clone();
    }
    if !a.textons.is_empty() {
        space.textons = a.textons.clone();
    }
    if !a.kernel.is_empty() {
        space.kernels = a.kernel.clone();
    }
    if !a.normalisation.is_empty() {
        space.normalisations = a.normalisation.clone();
    }
    Ok(space)
}

/// The --segment-column value of every training row, when given.
fn group_values(a: &TrainArgs, table: &Table, rows: &[usize]) -> Result<Option<Vec<String>>> {
    Ok(match &a.segment_column {
        Some(g) => {
            let v = table.values(g)?;
            Some(rows.iter().map(|&i| v[i].to_owned()).collect())
        }
        None => None,
    })
}

/// A classifier needs at least two classes with --min-class-images images.
fn check_class_count(a: &TrainArgs, table: &Table, classes: usize) -> Result<()> {
    if classes < 2 {
        bail!(
            "{}: {classes} class(es) with at least --min-class-images {} images; a classifier \
             needs at least 2",
            table.file,
            a.min_class_images
        );
    }
    Ok(())
}

pub fn run(a: TrainArgs) -> Result<()> {
    let start = Instant::now();
    let table = read_table(&a.manifest)?;
    let (rows, labels, classes) = labelled_rows(&a, &table)?;
    let (rows, labels, classes, excluded) = exclude_rare(rows, labels, classes, a.min_class_images);
    check_class_count(&a, &table, classes.len())?;
    let groups = group_values(&a, &table, &rows)?;
    let paths = table.image_paths(&a.images, &rows)?;
    let features = FeatureParams {
        crop: a.crop.clone(),
        texton_images: a.texton_images,
        seed: a.seed,
        ..FeatureParams::default()
    };
    let cv = CvParams { folds: a.folds, seed: a.seed, ..CvParams::default() };
    let space = search_space(&a)?;
    let learns_textons = space.descriptor_sets.iter().any(|s| s.contains(Descriptor::Textons));
    let texton_pass = if learns_textons { a.texton_images.min(paths.len()) } else { 0 };
    let passes = (texton_pass + paths.len()) as u64;
    let bar = progress_bar(passes, "images");
    let groups = a.segment_column.as_deref().zip(groups.as_deref());
    let found = search::train_search(
        &Mr8::rfs(),
        &paths,
        &labels,
        &classes,
        groups,
        &features,
        &space,
        &cv,
        &|n| bar.inc(n),
    )?;
    bar.finish_and_clear();
    let report = found.report;
    let clf = found.classifier.with_excluded_classes(excluded.clone())?;
    write_atomic(&a.out, serde_json::to_string(&clf)?.as_bytes())?;
    let out = Trained {
        classifier: a.out.display().to_string(),
        preset: a.preset.name(),
        images: paths.len(),
        classes,
        excluded_classes: excluded,
        descriptors: clf.set(),
        textons: clf.textons().map_or(0, |t| t.k()),
        normalisation: clf.features().normalisation,
        kernel: report.best.kernel,
        cv_accuracy: report.accuracy,
        folds: clf.cv().folds(),
        grouped_by: a.segment_column.clone(),
        c: report.best.c,
        gamma: report.best.gamma,
        confusion_table: report.confusion.to_string(),
        confusion: report.confusion.counts().to_vec(),
        emission: clf.emission().to_vec(),
        search: found.results,
        seconds: start.elapsed().as_secs_f64(),
    };
    emit(&out, a.json)
}
