//! `downlink texture train`.

use super::{image_paths, progress_bar};
use anyhow::{bail, Result};
use clap::Args;
use downlink::classify::CvParams;
use downlink::io::{read_table, write_atomic};
use downlink::texture::pipeline::{self, FeatureParams};
use downlink::texture::textons::KMeansParams;
use downlink::texture::Mr8;
use serde_json::json;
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
    #[arg(long)]
    pub group_column: Option<String>,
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
    #[arg(long, value_name = "LIST")]
    pub classes: Option<String>,
    /// C values to try (comma-separated; default 0.5, 2, 8, ..., 512)
    #[arg(long, value_name = "LIST")]
    pub c_grid: Option<String>,
    /// gamma values to try (comma-separated)
    #[arg(long, value_name = "LIST")]
    pub gamma_grid: Option<String>,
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

fn parse_list(text: &str, what: &str) -> Result<Vec<f64>> {
    text.split(',')
        .map(|s| {
            let v: f64 =
                s.trim().parse().map_err(|_| anyhow::anyhow!("{what}: {s:?} is not a number"))?;
            if !(v > 0.0 && v.is_finite()) {
                bail!("{what}: values must be positive, got {v}");
            }
            Ok(v)
        })
        .collect()
}

pub fn run(a: TrainArgs) -> Result<()> {
    let start = Instant::now();
    let table = read_table(&a.manifest)?;
    let l = table.require(&a.label_column)?;
    let wanted: Option<Vec<String>> =
        a.classes.as_ref().map(|c| c.split(',').map(|s| s.trim().to_owned()).collect());
    let rows: Vec<usize> = (0..table.len())
        .filter(|&i| wanted.as_ref().is_none_or(|w| w.contains(&table.records[i][l])))
        .collect();
    for &i in &rows {
        if table.records[i][l].is_empty() {
            return Err(table
                .error_at(i, &a.label_column, "empty label: expected a class name")
                .into());
        }
    }
    let classes: Vec<String> = match &wanted {
        Some(w) => w.clone(),
        None => rows
            .iter()
            .map(|&i| table.records[i][l].clone())
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect(),
    };
    if classes.len() < 2 {
        bail!(
            "{}: column '{}' has {} class(es); a classifier needs at least 2",
            table.file,
            a.label_column,
            classes.len()
        );
    }
    let labels: Vec<usize> = rows
        .iter()
        .map(|&i| classes.iter().position(|c| *c == table.records[i][l]).expect("filtered"))
        .collect();
    let groups: Option<Vec<String>> = match &a.group_column {
        Some(g) => {
            let j = table.require(g)?;
            Some(rows.iter().map(|&i| table.records[i][j].clone()).collect())
        }
        None => None,
    };
    let paths = image_paths(&table, &a.images, &rows)?;
    let features = FeatureParams {
        crop: a.crop.clone(),
        kmeans: KMeansParams { k: a.textons, ..KMeansParams::default() },
        texton_images: a.texton_images,
        seed: a.seed,
        ..FeatureParams::default()
    };
    let mut cv = CvParams { folds: a.folds, seed: a.seed, ..CvParams::default() };
    if let Some(c) = &a.c_grid {
        cv.c_grid = parse_list(c, "--c-grid")?;
    }
    if let Some(g) = &a.gamma_grid {
        cv.gamma_grid = parse_list(g, "--gamma-grid")?;
    }
    let mr8 = Mr8::rfs();
    let passes = (a.texton_images.min(paths.len()) + paths.len()) as u64;
    let bar = progress_bar(passes, "images");
    let (clf, report, _) = pipeline::train(
        &mr8,
        &paths,
        &labels,
        &classes,
        a.group_column.as_deref().zip(groups.as_deref()),
        &features,
        &cv,
        &|n| bar.inc(n),
    )?;
    bar.finish_and_clear();
    let text = serde_json::to_string(&clf)?;
    write_atomic(&a.out, text.as_bytes())?;
    let seconds = start.elapsed().as_secs_f64();
    if a.json {
        let out = json!({
            "classifier": a.out.display().to_string(),
            "images": paths.len(),
            "classes": classes,
            "cv_accuracy": report.accuracy,
            "folds": clf.cv().folds(),
            "grouped_by": a.group_column,
            "c": report.best.c,
            "gamma": report.best.gamma,
            "confusion": report.confusion.counts(),
            "emission": clf.emission(),
            "seconds": seconds,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "{} images, {} classes, {} textons; {}-fold cross-validation{}",
        paths.len(),
        classes.len(),
        a.textons,
        clf.cv().folds(),
        a.group_column.as_ref().map_or(String::new(), |g| format!(" grouped by '{g}'"))
    );
    println!(
        "chosen C = {}, gamma = {}: cross-validated accuracy {:.2}%",
        report.best.c,
        report.best.gamma,
        100.0 * report.accuracy
    );
    println!("\nconfusion (rows = true, columns = predicted), out-of-fold:\n{}", report.confusion);
    println!("wrote {} in {:.1} s", a.out.display(), seconds);
    Ok(())
}
