//! `downlink.train_texture`: the model search of `downlink texture train` from Python.

use crate::convert::error;
use crate::interrupt::interruptible;
use crate::texture::TextureClassifier;
use downlink::classify::CvParams;
use downlink::texture::descriptors::DescriptorSet;
use downlink::texture::pipeline::FeatureParams;
use downlink::texture::search::{train_search, SearchSpace};
use downlink::texture::Mr8;
use pyo3::prelude::*;
use std::collections::BTreeSet;
use std::path::PathBuf;

/// The class names (sorted) and the class index of every label.
fn codes(labels: &[String]) -> PyResult<(Vec<String>, Vec<usize>)> {
    let classes: Vec<String> =
        labels.iter().cloned().collect::<BTreeSet<_>>().into_iter().collect();
    if classes.len() < 2 {
        return Err(error(format!(
            "labels: {} class(es); a classifier needs at least 2",
            classes.len()
        )));
    }
    let codes = labels.iter().map(|l| classes.iter().position(|c| c == l).unwrap_or(0)).collect();
    Ok((classes, codes))
}

/// The search space of `preset`, with `descriptors` (sets such as "textons+lbp") in place of its
/// own when given.
fn space(preset: &str, descriptors: Option<Vec<String>>) -> PyResult<SearchSpace> {
    let mut space = SearchSpace::preset(preset).ok_or_else(|| {
        error(format!("preset: expected descriptors, textons or seed, got {preset:?}"))
    })?;
    if let Some(sets) = descriptors {
        space.descriptor_sets = sets
            .iter()
            .map(|s| s.parse::<DescriptorSet>().map_err(|e| error(format!("descriptors: {e}"))))
            .collect::<PyResult<_>>()?;
    }
    Ok(space)
}

/// Trains a texture classifier from labelled image files by the model search of `downlink
/// texture train` (the same library call, so the same classifier for the same arguments):
/// `images` are paths, `labels` their classes (the classes are the sorted distinct labels),
/// `groups` the values kept together in one fold (e.g. each image's site). `preset` is
/// "descriptors" (every combination of textons, LBP, grey-level and co-occurrence statistics),
/// "textons" (the texton search) or "seed" (the seed paper's classifier); `descriptors` lists
/// the sets to try instead of the preset's. The call can take minutes (Ctrl-C stops it).
#[pyfunction]
#[pyo3(signature = (images, labels, groups=None, *, preset="descriptors", descriptors=None,
    folds=10, seed=0, crop="bottom:0.5", texton_images=200))]
#[allow(clippy::too_many_arguments)]
pub fn train_texture(
    py: Python<'_>,
    images: Vec<PathBuf>,
    labels: Vec<String>,
    groups: Option<Vec<String>>,
    preset: &str,
    descriptors: Option<Vec<String>>,
    folds: usize,
    seed: u64,
    crop: &str,
    texton_images: usize,
) -> PyResult<TextureClassifier> {
    if labels.len() != images.len() {
        return Err(error(format!(
            "labels: expected one per image ({}), got {}",
            images.len(),
            labels.len()
        )));
    }
    if let Some(g) = &groups {
        if g.len() != images.len() {
            return Err(error(format!(
                "groups: expected one per image ({}), got {}",
                images.len(),
                g.len()
            )));
        }
    }
    let (classes, codes) = codes(&labels)?;
    let space = space(preset, descriptors)?;
    let features =
        FeatureParams { crop: crop.to_owned(), texton_images, seed, ..FeatureParams::default() };
    let cv = CvParams { folds, seed, ..CvParams::default() };
    let found = interruptible(py, move || {
        let groups = groups.as_deref().map(|g| ("groups", g));
        train_search(
            &Mr8::rfs(),
            &images,
            &codes,
            &classes,
            groups,
            &features,
            &space,
            &cv,
            &|_| {},
        )
        .map_err(|e| e.to_string())
    })?
    .map_err(error)?;
    Ok(TextureClassifier::wrap(found.classifier))
}
