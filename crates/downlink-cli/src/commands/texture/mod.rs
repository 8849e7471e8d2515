//! `downlink texture ...`: the onboard texture classifier.

pub mod classify;
pub mod manifest;
pub mod split;
pub mod train;

use anyhow::Result;
use clap::{Args, Subcommand};
use downlink::io::Table;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
#[command(about = "Texture classification of navigation images: MR8 filter bank, textons, RBF SVM")]
pub struct TextureArgs {
    #[command(subcommand)]
    pub command: TextureCommand,
}

#[derive(Subcommand, Debug)]
pub enum TextureCommand {
    /// Learn textons and an RBF SVM from labelled images; store the cross-validated confusion
    /// matrix as the HMM emission matrix
    Train(train::TrainArgs),
    /// Classify images with a trained classifier
    Classify(classify::ClassifyArgs),
    /// Split a manifest into train and test sets by whole groups (sites)
    Split(split::SplitArgs),
    /// Write a manifest for a folder with one sub-folder per class
    Manifest(manifest::ManifestArgs),
}

pub fn run(a: TextureArgs) -> Result<()> {
    match a.command {
        TextureCommand::Train(a) => train::run(a),
        TextureCommand::Classify(a) => classify::run(a),
        TextureCommand::Split(a) => split::run(a),
        TextureCommand::Manifest(a) => manifest::run(a),
    }
}

/// The image paths of a manifest's `file` column, each checked to exist (an error names the
/// manifest line).
pub fn image_paths(table: &Table, images: &Path, rows: &[usize]) -> Result<Vec<PathBuf>> {
    let f = table.require("file")?;
    rows.iter()
        .map(|&i| {
            let rel = &table.records[i][f];
            let p = images.join(rel);
            if rel.is_empty() {
                return Err(table.error_at(i, "file", "empty file name").into());
            }
            if !p.is_file() {
                return Err(table
                    .error_at(i, "file", format!("no such image: {}", p.display()))
                    .into());
            }
            Ok(p)
        })
        .collect()
}

/// A progress bar on stderr, hidden when stderr is not a terminal.
pub fn progress_bar(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {what} ({{eta}} left)"
        ))
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar
}
