//! `downlink texture ...`: the onboard texture classifier.

pub mod classify;
pub mod manifest;
pub mod split;
pub mod train;

use anyhow::Result;
use clap::{Args, Subcommand};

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
