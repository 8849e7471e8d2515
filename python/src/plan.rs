//! `downlink.plan_images` and `downlink.Plan`: the command line's `run` as one call of the
//! library's `plan::from_images`, and the plan it makes.

use crate::args;
use crate::convert::{
    bool_arg, error, f64_arg, indices_out, is_path, matrix_out, path_arg, str_arg, u64_arg,
    usize_arg,
};
use crate::interrupt::interruptible;
use crate::map::{trust_arg, UnitMap};
use crate::model::Hmm;
use crate::selection::{constraints_arg, method_arg};
use crate::texture::TextureClassifier;
use downlink::defaults;
use downlink::eval::FitCheckParams;
use downlink::hmm::{self, AdaptParams};
use downlink::io::{read_model_file, read_table, write_set, ModelFile, Table};
use downlink::map::PositionParams;
use downlink::plan::{
    self as lib, BudgetSpec, EvidenceKind, ImagePlanInput, ImagePlanParams, PlanFit,
};
use downlink::select::Method;
use downlink::texture::pipeline;
use downlink::Matrix;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::path::{Path, PathBuf};

/// The name plan.json is read and shown by.
const PLAN_JSON: &str = "plan.json";

/// A downlink plan: what plan_images decided about a traverse and everything the report shows
/// (one row per image: classification, posterior, entropies before and after the return, the
/// send order). Written by write(folder) as plan.csv, plan.json and report.html, as `downlink
/// run` writes them; read back from plan.json text with Plan.from_json. Pickles as its JSON.
#[pyclass(module = "downlink", frozen)]
pub struct Plan {
    inner: lib::Plan,
}

/// An (n, cols) array of rows (rows shorter than `cols` are NaN-padded).
fn rows_out<'py>(
    py: Python<'py>,
    rows: &[&[f64]],
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let mut m = Matrix::zeros(rows.len(), cols);
    for (t, r) in rows.iter().enumerate() {
        let out = m.row_mut(t);
        out.fill(f64::NAN);
        out[..r.len().min(cols)].copy_from_slice(&r[..r.len().min(cols)]);
    }
    matrix_out(py, &m)
}

/// Refuses an output folder that exists and is not a folder (a file, a FIFO, a device), as
/// `run` does before any work.
fn check_folder(dir: &Path) -> Result<(), String> {
    match std::fs::metadata(dir) {
        Ok(m) if !m.is_dir() => Err(format!(
            "{}: exists and is not a folder; give the folder to write into",
            dir.display()
        )),
        _ => Ok(()),
    }
}

/// plan.csv, plan.json and report.html of `plan` written into `dir` all together
/// (`downlink::io::write_set`, as `run` writes them).
pub(crate) fn write_plan(plan: &lib::Plan, dir: &Path) -> Result<(), String> {
    check_folder(dir)?;
    let html = plan.render_report().map_err(|e| e.to_string())?;
    let (csv, json) = (plan.to_csv(), plan.to_json());
    let files: [(&str, &[u8]); 3] =
        [("plan.csv", &csv), (PLAN_JSON, json.as_bytes()), ("report.html", html.as_bytes())];
    write_set(dir, &files).map_err(|e| e.to_string())
}

impl Plan {
    /// The Python object of a library plan.
    pub(crate) fn wrap(inner: lib::Plan) -> Self {
        Self { inner }
    }
}

#[pymethods]
impl Plan {
    /// A plan from plan.json text (as Plan.to_json gives and `downlink run` writes), every field
    /// checked; messages name it "plan.json".
    #[staticmethod]
    fn from_json(text: &Bound<'_, PyAny>) -> PyResult<Self> {
        let text = str_arg(text, "text")?;
        lib::Plan::from_json(&text, PLAN_JSON).map(|inner| Self { inner }).map_err(error)
    }

    /// The plan as plan.json text (byte for byte what `downlink run` writes for the same
    /// inputs).
    fn to_json(&self) -> String {
        self.inner.to_json()
    }

    /// The plan as plan.csv text (one row per image).
    fn to_csv(&self) -> PyResult<String> {
        String::from_utf8(self.inner.to_csv()).map_err(|e| error(format!("plan.csv: {e}")))
    }

    /// The ground report as one self-contained HTML page (report.html).
    fn render_report(&self, py: Python<'_>) -> PyResult<String> {
        let plan = self.inner.clone();
        interruptible(py, move || plan.render_report().map_err(|e| e.to_string()))?.map_err(error)
    }

    /// Writes plan.csv, plan.json and report.html into `folder` (created if needed) so that
    /// readers see the old set or the new one, never a mix, as `downlink run --out` does; other
    /// files in the folder are kept.
    fn write(&self, py: Python<'_>, folder: &Bound<'_, PyAny>) -> PyResult<()> {
        let dir = path_arg(folder, "folder")?;
        let plan = self.inner.clone();
        interruptible(py, move || write_plan(&plan, &dir))?.map_err(error)
    }

    /// The returned images, (k,) int64, 0-based, ascending.
    #[getter]
    fn selected<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        indices_out(py, &self.inner.selected)
    }

    /// Their files, as the manifest (or folder) names them.
    #[getter]
    fn selected_files(&self) -> Vec<String> {
        self.inner.selected_files.clone()
    }

    /// Every planned image's file, in traverse order (skipped images left out).
    #[getter]
    fn files(&self) -> Vec<String> {
        self.inner.images.iter().map(|i| i.file.clone()).collect()
    }

    /// Names of the states (the classifier's classes), in column order.
    #[getter]
    fn state_names(&self) -> Vec<String> {
        self.inner.states.clone()
    }

    /// The method whose subset is returned.
    #[getter]
    fn method(&self) -> &'static str {
        self.inner.method.name()
    }

    /// The budget: a number of images, or a total in the unit of budget_unit.
    #[getter]
    fn budget(&self) -> u64 {
        self.inner.budget
    }

    /// "images", or the cost column of a cost budget.
    #[getter]
    fn budget_unit(&self) -> String {
        self.inner.budget_unit.clone()
    }

    /// ER(selected) in bits.
    #[getter]
    fn expected_residual_entropy_bits(&self) -> f64 {
        self.inner.expected_residual_entropy_bits
    }

    /// ER of returning nothing (the sum of the marginal entropies), in bits.
    #[getter]
    fn prior_residual_entropy_bits(&self) -> f64 {
        self.inner.prior_residual_entropy_bits
    }

    /// prior_residual_entropy_bits - expected_residual_entropy_bits, in bits.
    #[getter]
    fn information_gain_bits(&self) -> f64 {
        self.inner.information_gain_bits
    }

    /// ln P(classifications) under the model, in nats.
    #[getter]
    fn log_likelihood(&self) -> f64 {
        self.inner.log_likelihood
    }

    /// Each image's novelty percentile among the training images' out-of-fold scores, (T,)
    /// float64; None when the classifier has no novelty model.
    #[getter]
    fn novelty<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        let v: Option<Vec<f64>> =
            self.inner.images.iter().map(|i| i.novelty.as_ref().map(|n| n.percentile)).collect();
        v.map(|v| PyArray1::from_vec(py, v))
    }

    /// Why each image is novel: the features with the largest shares of its residual, one
    /// line per image ("texton 5 41%; ..."); None without a novelty model.
    #[getter]
    fn novelty_features(&self) -> Option<Vec<String>> {
        self.inner.images.iter().map(|i| i.novelty.as_ref().map(|n| n.why())).collect()
    }

    /// The returned images picked for their novelty (DEMUD's picks, or the novelty budget's),
    /// (r,) int64, ascending.
    #[getter]
    fn novel<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let v: Vec<usize> = self.inner.images.iter().filter(|i| i.novel).map(|i| i.index).collect();
        indices_out(py, &v)
    }

    /// The onboard classification of each image (a state name).
    #[getter]
    fn classification(&self) -> Vec<String> {
        self.inner.images.iter().map(|i| i.classification.clone()).collect()
    }

    /// The classifier's class probabilities, (T, d) float64 (NaN where it gave none).
    #[getter]
    fn class_probabilities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<&[f64]> =
            self.inner.images.iter().map(|i| i.class_probabilities.as_slice()).collect();
        rows_out(py, &rows, self.inner.states.len())
    }

    /// The posterior marginals P(X_t | all classifications), (T, d) float64.
    #[getter]
    fn posterior<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<&[f64]> = self.inner.images.iter().map(|i| i.posterior.as_slice()).collect();
        rows_out(py, &rows, self.inner.states.len())
    }

    /// The Viterbi state of each image, (T,) int64.
    #[getter]
    fn viterbi<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let v: Vec<usize> = self.inner.images.iter().map(|i| i.viterbi).collect();
        indices_out(py, &v)
    }

    /// H(X_t | classifications) before the return, bits, (T,) float64.
    #[getter]
    fn entropy_before_bits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.inner.images.iter().map(|i| i.entropy_before_bits))
    }

    /// E[H(X_t | returned labels, classifications)] after the return, bits, (T,) float64 (0
    /// for a returned image).
    #[getter]
    fn entropy_after_bits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.inner.images.iter().map(|i| i.entropy_after_bits))
    }

    /// The returned images in the order to send them (first = most informative), (k,) int64.
    #[getter]
    fn send_order<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let order: Vec<usize> = self.sent().iter().map(|i| i.index).collect();
        indices_out(py, &order)
    }

    /// Why each image of send_order was chosen, one line each, in that order.
    #[getter]
    fn send_reasons(&self) -> Vec<Option<String>> {
        self.sent().iter().map(|i| i.reason.clone()).collect()
    }

    /// Images left out as unreadable (skip_bad_images=True), in manifest order: (file, error)
    /// pairs.
    #[getter]
    fn skipped_images(&self) -> Vec<(String, String)> {
        self.inner.skipped_images.iter().map(|s| (s.file.clone(), s.error.clone())).collect()
    }

    /// ER in bits of the chosen method and of each baseline at the same budget, by method name
    /// (the chosen method first).
    #[getter]
    fn comparison<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        for o in &self.inner.comparison {
            out.set_item(o.method.name(), o.expected_residual_entropy_bits)?;
        }
        Ok(out)
    }

    /// Fraction of images classified as their true state, when the manifest has the labels.
    #[getter]
    fn classification_accuracy(&self) -> Option<f64> {
        self.inner.classification_accuracy
    }

    /// Fraction of images whose Viterbi state is the truth, when the manifest has the labels.
    #[getter]
    fn viterbi_accuracy(&self) -> Option<f64> {
        self.inner.viterbi_accuracy
    }

    /// The inputs and their provenance, in order: (name, value) pairs.
    #[getter]
    fn inputs(&self) -> Vec<(String, String)> {
        self.inner.inputs.clone()
    }

    /// The report's title.
    #[getter]
    fn title(&self) -> String {
        self.inner.title.clone()
    }

    /// Number of planned images.
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<Plan>().is_ok_and(|o| o.get().inner == self.inner)
    }

    /// Pickles as plan.json text.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_json = py.get_type::<Plan>().getattr("from_json")?;
        Ok((from_json, (self.inner.to_json(),)))
    }

    fn __repr__(&self) -> String {
        format!(
            "Plan(images={}, method={:?}, selected={:?}, expected_residual_entropy_bits={})",
            self.inner.len(),
            self.inner.method.name(),
            self.inner.selected,
            self.inner.expected_residual_entropy_bits
        )
    }
}

impl Plan {
    /// The returned images by priority.
    fn sent(&self) -> Vec<&lib::PlanImage> {
        let mut out: Vec<&lib::PlanImage> =
            self.inner.images.iter().filter(|i| i.priority.is_some()).collect();
        out.sort_by_key(|i| i.priority);
        out
    }
}

/// The classifier: None (the built-in one), a TextureClassifier, or a classifier.json path;
/// with how outputs name it (None for the built-in one).
pub(crate) fn classifier_arg(
    obj: Option<&Bound<'_, PyAny>>,
) -> PyResult<(pipeline::TextureClassifier, Option<String>)> {
    let Some(obj) = obj else { return Ok((defaults::classifier().map_err(error)?, None)) };
    if let Ok(c) = obj.cast::<TextureClassifier>() {
        return Ok(((*c.get().inner).clone(), Some("a downlink.TextureClassifier".into())));
    }
    if !is_path(obj) {
        return Err(error(
            "classifier: expected a downlink.TextureClassifier or the path of a classifier.json",
        ));
    }
    let p = path_arg(obj, "classifier")?;
    let clf = pipeline::TextureClassifier::load(&p).map_err(error)?;
    Ok((clf, Some(p.display().to_string())))
}

/// The model: None (the built-in one), a downlink.Hmm, or a MODEL.toml path; with how outputs
/// name it.
/// A model file's training envelope comes with it (a downlink.Hmm has none).
pub(crate) fn model_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<(ModelFile, Option<String>)> {
    let Some(obj) = obj else { return Ok((defaults::model_file().map_err(error)?, None)) };
    if let Ok(h) = obj.cast::<Hmm>() {
        let file = ModelFile { hmm: h.get().inner.clone(), envelope: None };
        return Ok((file, Some("a downlink.Hmm".into())));
    }
    if !is_path(obj) {
        return Err(error("model: expected a downlink.Hmm or the path of a MODEL.toml"));
    }
    let p = path_arg(obj, "model")?;
    Ok((read_model_file(&p).map_err(error)?, Some(p.display().to_string())))
}

/// The classifier's and the model's provenance, as the command line gives it: the built-in
/// pair's name, version and training data, else the two; then the classifier's descriptors and
/// cross-validated accuracy.
pub(crate) fn models_provenance(
    clf: &pipeline::TextureClassifier,
    clf_name: Option<String>,
    model_name: Option<String>,
) -> Vec<(String, String)> {
    defaults::models_provenance(clf, clf_name, model_name)
}

/// Method names: one str (names separated by commas, as on the command line) or an iterable of
/// str.
pub(crate) fn methods_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<Method>> {
    if let Ok(s) = obj.cast::<PyString>() {
        let s = s.to_cow()?;
        return s
            .split(',')
            .filter(|m| !m.trim().is_empty())
            .map(|m| m.trim().parse::<Method>().map_err(|e| error(format!("{name}: {e}"))))
            .collect();
    }
    let it = obj.try_iter().map_err(|_| error(format!("{name}: expected method names")))?;
    it.map(|m| method_arg(&m?, name)).collect()
}

/// "soft" or "hard".
pub(crate) fn evidence_arg(obj: &Bound<'_, PyAny>) -> PyResult<EvidenceKind> {
    match str_arg(obj, "evidence")?.as_str() {
        "soft" => Ok(EvidenceKind::Soft),
        "hard" => Ok(EvidenceKind::Hard),
        other => Err(error(format!("evidence: expected \"soft\" or \"hard\", got {other:?}"))),
    }
}

/// The budget before the manifest is read.
pub(crate) fn budget_spec(
    budget: Option<&Bound<'_, PyAny>>,
    cost_budget: Option<&Bound<'_, PyAny>>,
    cost_column: &Bound<'_, PyAny>,
) -> PyResult<BudgetSpec> {
    match (budget, cost_budget) {
        (Some(_), Some(_)) => {
            Err(error("give budget (a number of images) or cost_budget, not both"))
        }
        (Some(k), None) => Ok(BudgetSpec::Count(usize_arg(k, "budget")?)),
        (None, Some(b)) => Ok(BudgetSpec::Cost {
            column: str_arg(cost_column, "cost_column")?,
            budget: u64_arg(b, "cost_budget")?,
        }),
        (None, None) => Err(error(
            "no budget: give budget (a number of images) or cost_budget (a total of the \
             manifest's cost_column)",
        )),
    }
}

/// The map arguments of plan_images: the map, where the positions are, and the trust.
struct MapOptions<'a, 'py> {
    map: Option<&'a Bound<'py, PyAny>>,
    trust: &'a Bound<'py, PyAny>,
    position_columns: Option<&'a Bound<'py, PyAny>>,
    sigma_column: Option<&'a Bound<'py, PyAny>>,
    position_sigma: Option<&'a Bound<'py, PyAny>>,
}

impl MapOptions<'_, '_> {
    /// The map source, as the command line's --map and its options make it.
    fn source(&self) -> PyResult<Option<lib::MapSource>> {
        let trust = trust_arg(Some(self.trust))?;
        let Some(map) = self.map else {
            if self.position_columns.is_some()
                || self.sigma_column.is_some()
                || self.position_sigma.is_some()
            {
                return Err(error(
                    "position_columns, sigma_column and position_sigma are used with map; give \
                     map too, or leave them out",
                ));
            }
            return Ok(None);
        };
        let map = map.cast::<UnitMap>().map_err(|_| {
            error("map: expected a downlink.UnitMap (read one with UnitMap.load(path))")
        })?;
        let position_columns = match self.position_columns {
            None => None,
            Some(c) => {
                let (x, y): (String, String) = c
                    .extract()
                    .map_err(|_| error("position_columns: expected two column names (x, y)"))?;
                Some((x, y))
            }
        };
        let (sigma_column, position_sigma_m) = match (self.sigma_column, self.position_sigma) {
            (Some(_), Some(_)) => {
                return Err(error("give position_sigma or sigma_column, not both"));
            }
            (None, None) => {
                return Err(error(
                    "give the positions' localisation uncertainty: position_sigma (metres) or \
                     sigma_column (a column of the manifest)",
                ))
            }
            (c, s) => (
                c.map(|c| str_arg(c, "sigma_column")).transpose()?,
                s.map(|s| f64_arg(s, "position_sigma")).transpose()?,
            ),
        };
        Ok(Some(lib::MapSource {
            map: map.get().inner.clone(),
            positions: PositionParams { position_columns, sigma_column, position_sigma_m },
            trust,
        }))
    }
}

/// Everything from_images needs, owned (for the worker thread).
struct Request {
    classifier: pipeline::TextureClassifier,
    hmm: hmm::Hmm,
    images: PathBuf,
    table: Table,
    map: Option<lib::MapSource>,
    inputs: Vec<(String, String)>,
    params: ImagePlanParams,
    out: Option<PathBuf>,
}

impl Request {
    /// The plan (`plan::from_images`), written into `out` when given.
    fn run(self) -> Result<lib::Plan, String> {
        let input = ImagePlanInput {
            classifier: &self.classifier,
            hmm: &self.hmm,
            images: self.images,
            table: self.table,
            map: self.map,
            inputs: self.inputs,
            params: self.params,
        };
        let plan = lib::from_images(&input, &|_| {}).map_err(|e| e.to_string())?.plan;
        if let Some(dir) = &self.out {
            write_plan(&plan, dir)?;
        }
        Ok(plan)
    }
}

/// From a folder of traverse images to a downlink plan, as `downlink run` does (the same
/// library call, defaults and plan.json): every image of `manifest` (a CSV in traverse order:
/// `file`, relative to `images`; optional `known`, the `label_column`, a cost column and
/// position columns), or without one every image of the folder `images` in file-name order, is
/// classified by `classifier` (a TextureClassifier or a classifier.json path; None: the built-in
/// one), its classification becomes `evidence` ("soft": the class probabilities over the
/// training frequencies; "hard": the predicted class through the emission matrix) for `model`
/// (a downlink.Hmm or a MODEL.toml path whose states are the classes; None: the built-in one),
/// and `method` chooses `budget` images (or at most `cost_budget` of `cost_column`), `baselines`
/// being scored at the same budget. `must`/`must_not` are 0-based images to return or not;
/// `segment_column` (with a manifest) splits the traverse into chains sharing the budget;
/// `adapt_transitions` re-estimates the transitions on the traverse (MAP-EM, prior worth
/// `prior_strength` transitions per state); `skip_bad_images` leaves out unreadable images
/// (listed in skipped_images) instead of failing; `thumbnail` is the report's thumbnail side in
/// pixels. `novelty_budget` returns that many of the most novel images first (DEMUD's picks;
/// with `cost_budget`, the share of it they may use) and `novel_evidence_above` makes the
/// evidence of images above that novelty percentile uninformative, as `downlink run` does.
/// With `map` (a UnitMap) the map's evidence enters, weighted by `map_trust`, at the
/// manifest's positions (`position_columns`, default easting,northing, else x,y, else lon,lat)
/// with the localisation sigma `position_sigma` (metres) or `sigma_column`. With `out`, the plan
/// is also written there (see Plan.write). Returns a Plan. The work runs in another thread;
/// Ctrl-C interrupts the call at once.
#[pyfunction]
#[pyo3(
    signature = (images, budget=None, cost_budget=None, *, manifest=None,
                 cost_column=args::text("cost"), classifier=None, model=None,
                 evidence=args::text("soft"), method=args::text("optimal"),
                 baselines=args::texts(&["periodic", "random"]), seed=args::int(0),
                 must=args::texts(&[]), must_not=args::texts(&[]),
                 label_column=args::text("label"), segment_column=None,
                 adapt_transitions=args::boolean(false),
                 prior_strength=args::float(AdaptParams::default().prior_strength),
                 skip_bad_images=args::boolean(false), thumbnail=args::int(96), map=None,
                 map_trust=args::float(0.25), position_columns=None, sigma_column=None,
                 position_sigma=None, novelty_budget=args::float(0.0),
                 novel_evidence_above=None, out=None),
    text_signature = "(images, budget=None, cost_budget=None, *, manifest=None, \
                      cost_column=\"cost\", classifier=None, model=None, evidence=\"soft\", \
                      method=\"optimal\", baselines=(\"periodic\", \"random\"), seed=0, \
                      must=(), must_not=(), label_column=\"label\", segment_column=None, \
                      adapt_transitions=False, prior_strength=100.0, skip_bad_images=False, \
                      thumbnail=96, map=None, map_trust=0.25, position_columns=None, \
                      sigma_column=None, position_sigma=None, novelty_budget=0.0, \
                      novel_evidence_above=None, out=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn plan_images(
    py: Python<'_>,
    images: &Bound<'_, PyAny>,
    budget: Option<&Bound<'_, PyAny>>,
    cost_budget: Option<&Bound<'_, PyAny>>,
    manifest: Option<&Bound<'_, PyAny>>,
    cost_column: Py<PyAny>,
    classifier: Option<&Bound<'_, PyAny>>,
    model: Option<&Bound<'_, PyAny>>,
    evidence: Py<PyAny>,
    method: Py<PyAny>,
    baselines: Py<PyAny>,
    seed: Py<PyAny>,
    must: Py<PyAny>,
    must_not: Py<PyAny>,
    label_column: Py<PyAny>,
    segment_column: Option<&Bound<'_, PyAny>>,
    adapt_transitions: Py<PyAny>,
    prior_strength: Py<PyAny>,
    skip_bad_images: Py<PyAny>,
    thumbnail: Py<PyAny>,
    map: Option<&Bound<'_, PyAny>>,
    map_trust: Py<PyAny>,
    position_columns: Option<&Bound<'_, PyAny>>,
    sigma_column: Option<&Bound<'_, PyAny>>,
    position_sigma: Option<&Bound<'_, PyAny>>,
    novelty_budget: Py<PyAny>,
    novel_evidence_above: Option<&Bound<'_, PyAny>>,
    out: Option<&Bound<'_, PyAny>>,
) -> PyResult<Plan> {
    let given = args::given;
    let images = path_arg(images, "images")?;
    let manifest = given(manifest).map(|m| path_arg(m, "manifest")).transpose()?;
    let segment_column = given(segment_column).map(|c| str_arg(c, "segment_column")).transpose()?;
    if segment_column.is_some() && manifest.is_none() {
        return Err(error("segment_column is a column of the manifest: give manifest too"));
    }
    let adapt = bool_arg(adapt_transitions.bind(py), "adapt_transitions")?;
    let prior_strength = f64_arg(prior_strength.bind(py), "prior_strength")?;
    let thumbnail = usize_arg(thumbnail.bind(py), "thumbnail")?;
    let params = ImagePlanParams {
        budget: budget_spec(given(budget), given(cost_budget), cost_column.bind(py))?,
        evidence: evidence_arg(evidence.bind(py))?,
        method: method_arg(method.bind(py), "method")?,
        baselines: methods_arg(baselines.bind(py), "baselines")?,
        constraints: constraints_arg(must.bind(py), must_not.bind(py))?,
        seed: u64_arg(seed.bind(py), "seed")?,
        label_column: str_arg(label_column.bind(py), "label_column")?,
        segment_column,
        adapt: adapt.then(|| AdaptParams::with_strength(prior_strength)),
        skip_bad_images: bool_arg(skip_bad_images.bind(py), "skip_bad_images")?,
        thumbnail: u32::try_from(thumbnail)
            .map_err(|_| error(format!("thumbnail: {thumbnail} pixels is too large")))?,
        novelty_budget: f64_arg(novelty_budget.bind(py), "novelty_budget")?,
        novel_evidence_above: given(novel_evidence_above)
            .map(|v| f64_arg(v, "novel_evidence_above"))
            .transpose()?,
        fit: None,
    };
    let map = MapOptions {
        map: given(map),
        trust: map_trust.bind(py),
        position_columns: given(position_columns),
        sigma_column: given(sigma_column),
        position_sigma: given(position_sigma),
    }
    .source()?;
    let out = given(out).map(|o| path_arg(o, "out")).transpose()?;
    out.as_deref().map(check_folder).transpose().map_err(error)?;
    let (classifier, clf_name) = classifier_arg(given(classifier))?;
    let (ModelFile { hmm, envelope }, model_name) = model_arg(given(model))?;
    // The model-fit check `downlink run` makes by default: the envelope when the model has one.
    let params = ImagePlanParams {
        fit: Some(PlanFit {
            params: FitCheckParams::default(),
            envelope,
            flatten: false,
            novelty: true,
        }),
        ..params
    };
    let inputs = models_provenance(&classifier, clf_name, model_name);
    let plan = interruptible(py, move || {
        let table = match &manifest {
            Some(m) => read_table(m),
            None => Table::image_folder(&images),
        }
        .map_err(|e| e.to_string())?;
        Request { classifier, hmm, images, table, map, inputs, params, out }.run()
    })?
    .map_err(error)?;
    Ok(Plan { inner: plan })
}
