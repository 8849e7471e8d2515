//! The private calls of `downlink.dask.write_plans`: the plan of a traverse classified
//! elsewhere (on the workers of a cluster) by the library's `plan::plan_classified`, so that it
//! is `downlink run`'s plan of the same images; and the staging and commit of the folder of
//! plans as a whole (`downlink::io::stage_folder`, `commit_folder`).

use crate::convert::{error, matrix, path_arg, str_arg, u64_arg};
use crate::interrupt::interruptible;
use crate::plan::{
    budget_spec, classifier_arg, evidence_arg, methods_arg, model_arg, models_provenance, Plan,
};
use crate::selection::method_arg;
use downlink::eval::FitCheckParams;
use downlink::io::{commit_folder, read_table, stage_folder, ModelFile};
use downlink::plan::{self as lib, Classified, ImagePlanInput, ImagePlanParams, PlanFit};
use pyo3::prelude::*;

/// The classifications given for the manifest's rows: class index, probabilities and (when
/// given) feature vector per row.
struct Rows {
    predicted: Vec<usize>,
    probabilities: Vec<Vec<f64>>,
    features: Option<Vec<Vec<f64>>>,
}

/// The rows of an (n, c) float array.
fn rows_of(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<Vec<f64>>> {
    let m = matrix(obj, name)?;
    Ok((0..m.rows()).map(|t| m.row(t).to_vec()).collect())
}

/// The plan of one traverse from its classifications, as `downlink run --images IMAGES
/// --manifest MANIFEST` makes it with the same options (the default model-fit check included);
/// `manifest_name` is how the plan names the manifest (where it will be once written).
/// Without `features` (an (n, f) array) the images are classified again when the classifier
/// has a novelty model (the novelty and its fit need the features): `run`'s own call.
#[pyfunction]
#[pyo3(signature = (images, manifest, manifest_name, predicted, probabilities, features,
                    classifier, model, budget, cost_budget, cost_column, evidence, method,
                    baselines, seed, label_column, thumbnail))]
#[allow(clippy::too_many_arguments)]
pub fn _plan_classified(
    py: Python<'_>,
    images: &Bound<'_, PyAny>,
    manifest: &Bound<'_, PyAny>,
    manifest_name: String,
    predicted: Vec<usize>,
    probabilities: &Bound<'_, PyAny>,
    features: Option<&Bound<'_, PyAny>>,
    classifier: Option<&Bound<'_, PyAny>>,
    model: Option<&Bound<'_, PyAny>>,
    budget: Option<&Bound<'_, PyAny>>,
    cost_budget: Option<&Bound<'_, PyAny>>,
    cost_column: &Bound<'_, PyAny>,
    evidence: &Bound<'_, PyAny>,
    method: &Bound<'_, PyAny>,
    baselines: &Bound<'_, PyAny>,
    seed: &Bound<'_, PyAny>,
    label_column: String,
    thumbnail: u32,
) -> PyResult<Plan> {
    let images = path_arg(images, "images")?;
    let manifest = path_arg(manifest, "manifest")?;
    let (classifier, clf_name) = classifier_arg(classifier)?;
    let (ModelFile { hmm, envelope }, model_name) = model_arg(model)?;
    let params = ImagePlanParams {
        budget: budget_spec(budget, cost_budget, cost_column)?,
        evidence: evidence_arg(evidence)?,
        method: method_arg(method, "method")?,
        baselines: methods_arg(baselines, "baselines")?,
        seed: u64_arg(seed, "seed")?,
        label_column,
        thumbnail,
        fit: Some(PlanFit {
            params: FitCheckParams::default(),
            envelope,
            flatten: false,
            novelty: true,
        }),
        ..ImagePlanParams::default()
    };
    let rows = Rows {
        predicted,
        probabilities: rows_of(probabilities, "probabilities")?,
        features: features.map(|f| rows_of(f, "features")).transpose()?,
    };
    let inputs = models_provenance(&classifier, clf_name, model_name);
    let plan = interruptible(py, move || {
        let mut table = read_table(&manifest).map_err(|e| e.to_string())?;
        table.file = manifest_name;
        let input = ImagePlanInput {
            classifier: &classifier,
            hmm: &hmm,
            images,
            table,
            map: None,
            inputs,
            params,
        };
        let reclassify = rows.features.is_none() && classifier.novelty().is_some();
        let made = if reclassify {
            lib::from_images(&input, &|_| {})
        } else {
            let features = rows.features.unwrap_or_default();
            Classified::of_table(&input, rows.predicted, rows.probabilities, features)
                .and_then(|c| lib::plan_classified(&input, c))
        };
        made.map(|m| m.plan).map_err(|e| e.to_string())
    })?
    .map_err(error)?;
    Ok(Plan::wrap(plan))
}

/// A fresh staging folder next to `folder` (`downlink::io::stage_folder`).
#[pyfunction]
pub fn _stage_folder(folder: &Bound<'_, PyAny>) -> PyResult<String> {
    let dir = path_arg(folder, "folder")?;
    let st = stage_folder(&dir).map_err(error)?;
    Ok(st.display().to_string())
}

/// Puts the staged tree in the place of `folder` as a whole (`downlink::io::commit_folder`):
/// `folder` must be absent, empty or hold `marker`.
#[pyfunction]
pub fn _commit_folder(
    staging: &Bound<'_, PyAny>,
    folder: &Bound<'_, PyAny>,
    marker: &Bound<'_, PyAny>,
) -> PyResult<()> {
    let (st, dir) = (path_arg(staging, "staging")?, path_arg(folder, "folder")?);
    let marker = str_arg(marker, "marker")?;
    commit_folder(&st, &dir, &marker).map_err(error)
}
