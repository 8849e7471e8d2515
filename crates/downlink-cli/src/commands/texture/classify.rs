//! `downlink texture classify`.

use super::{image_paths, progress_bar};
use anyhow::Result;
use clap::Args;
use downlink::classify::ConfusionMatrix;
use downlink::io::{read_table, write_atomic};
use downlink::texture::pipeline::TextureClassifier;
use downlink::texture::Mr8;
use serde_json::json;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
#[command(about = "Classify images; write file, predicted, p_<class>... (plus the manifest's \
                   other columns), and report accuracy when the manifest has labels")]
pub struct ClassifyArgs {
    /// classifier.json written by `texture train`
    #[arg(long)]
    pub classifier: PathBuf,
    /// Folder the manifest's `file` column is relative to
    #[arg(long)]
    pub images: PathBuf,
    /// CSV with a `file` column (other columns are copied through)
    #[arg(long)]
    pub manifest: PathBuf,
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

/// Reads and checks a classifier file.
pub fn load_classifier(path: &Path) -> Result<TextureClassifier> {
    Ok(TextureClassifier::load(path)?)
}

pub fn run(a: ClassifyArgs) -> Result<()> {
    let clf = load_classifier(&a.classifier)?;
    let table = read_table(&a.manifest)?;
    let rows: Vec<usize> = (0..table.len()).collect();
    let paths = image_paths(&table, &a.images, &rows)?;
    let classes = clf.classes().to_vec();
    // True labels, when the manifest has them: every one must be a class of the classifier.
    let truth: Option<Vec<usize>> = match table.column(&a.label_column) {
        Some(l) => Some(
            rows.iter()
                .map(|&i| {
                    let v = &table.records[i][l];
                    classes.iter().position(|c| c == v).ok_or_else(|| {
                        anyhow::Error::from(table.error_at(
                            i,
                            &a.label_column,
                            format!(
                                "class {v:?} is not one of the classifier's ({})",
                                classes.join(", ")
                            ),
                        ))
                    })
                })
                .collect::<Result<_>>()?,
        ),
        None => None,
    };
    let mr8 = Mr8::rfs();
    let bar = progress_bar(paths.len() as u64, "images");
    let out = clf.predict_images(&mr8, &paths, &|n| bar.inc(n))?;
    bar.finish_and_clear();
    let (predicted, probs): (Vec<usize>, Vec<Vec<f64>>) = out.into_iter().unzip();
    let mut w = csv::Writer::from_writer(Vec::new());
    let f = table.require("file")?;
    let mut header = vec!["file".to_owned(), "predicted".to_owned()];
    header.extend(classes.iter().map(|c| format!("p_{c}")));
    let others: Vec<usize> = (0..table.header.len()).filter(|&j| j != f).collect();
    header.extend(others.iter().map(|&j| table.header[j].clone()));
    w.write_record(&header)?;
    for (k, &i) in rows.iter().enumerate() {
        let mut rec = vec![table.records[i][f].clone(), classes[predicted[k]].clone()];
        rec.extend(probs[k].iter().map(|p| format!("{p:.6}")));
        rec.extend(others.iter().map(|&j| table.records[i][j].clone()));
        w.write_record(&rec)?;
    }
    write_atomic(&a.out, &w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?)?;
    let confusion = match &truth {
        Some(t) => Some(ConfusionMatrix::from_predictions(classes.clone(), t, &predicted)?),
        None => None,
    };
    if a.json {
        let out = json!({
            "images": paths.len(),
            "classes": classes,
            "predictions": a.out.display().to_string(),
            "accuracy": confusion.as_ref().map(|c| c.accuracy()),
            "confusion": confusion.as_ref().map(|c| c.counts().to_vec()),
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!("{} images classified -> {}", paths.len(), a.out.display());
    if let Some(c) = confusion {
        println!(
            "accuracy {:.2}%\n\nconfusion (rows = true, columns = predicted):\n{c}",
            100.0 * c.accuracy()
        );
    }
    Ok(())
}
