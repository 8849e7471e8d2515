//! `downlink texture manifest`: a manifest from a folder with one sub-folder per class.

use crate::output::{emit, Output};
use anyhow::{bail, Context, Result};
use clap::Args;
use downlink::io::{is_image, write_atomic};
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
#[command(about = "Write a manifest (file,label) for a folder with one sub-folder of images per \
                   class (e.g. KTH-TIPS)")]
pub struct ManifestArgs {
    /// The folder of class folders
    #[arg(long)]
    pub images: PathBuf,
    /// Where to write the manifest
    #[arg(long)]
    pub out: PathBuf,
    /// Print a JSON summary instead of text
    #[arg(long)]
    pub json: bool,
}

/// What `texture manifest` prints.
#[derive(Serialize)]
struct Manifest {
    images: usize,
    classes: usize,
    out: String,
}

impl Output for Manifest {
    fn text(&self) -> String {
        format!("{} images in {} classes -> {}\n", self.images, self.classes, self.out)
    }
}

pub fn run(a: ManifestArgs) -> Result<()> {
    let read = |p: &Path| -> Result<Vec<PathBuf>> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(p)
            .with_context(|| format!("{}: cannot read the folder", p.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        v.sort();
        Ok(v)
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["file", "label"])?;
    let mut n = 0;
    let mut classes = 0;
    for dir in read(&a.images)?.into_iter().filter(|p| p.is_dir()) {
        let label = dir.file_name().and_then(|s| s.to_str()).unwrap_or_default().to_owned();
        let mut any = false;
        for f in read(&dir)?.into_iter().filter(|p| p.is_file() && is_image(p)) {
            let rel = f.strip_prefix(&a.images).expect("listed inside the folder");
            w.write_record([rel.to_string_lossy().as_ref(), label.as_str()])?;
            n += 1;
            any = true;
        }
        classes += usize::from(any);
    }
    if n == 0 {
        bail!("{}: no class folders with .png or .jpg images", a.images.display());
    }
    write_atomic(&a.out, &w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?)?;
    emit(&Manifest { images: n, classes, out: a.out.display().to_string() }, a.json)
}
