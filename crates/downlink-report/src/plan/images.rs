//! From a folder of images to a plan, in one call: [`from_images`] classifies every image of a
//! manifest (or of a folder, in file-name order) with a texture classifier, turns the
//! classifications into evidence for a model whose states are the classifier's classes, places
//! the images on a unit map when one is given, and makes the [`Plan`] with the thumbnails of the
//! report. The command line's `run` and Python's `plan_images` are this call; it is
//! [`classify_table`] followed by [`plan_classified`], which Python's `downlink.dask.write_plans`
//! calls on classifications made on a cluster.
//!
//! # Complexity
//! Classification is `O(T P)` for `T` images of `P` pixels (parallel over images); the plan is
//! that of [`make_plan`].

use super::{make_plan, Plan, PlanError, PlanInput, PlanMapInput, PlanNovelty, SkippedImage};
use crate::report::thumbnail;
use downlink_core::eval::{bootstrap_fit, envelope_fit, flatten_misfit, Envelope, FitCheckParams};
use downlink_core::hmm::{adapt_transitions, AdaptParams, Evidence, Hmm};
use downlink_core::io::Table;
use downlink_core::select::{Budget, Constraints, Method};
use downlink_map::{
    apply_map_evidence, MapEvidence, MapTrust, PositionParams, Positions, ProjectedMap, Track,
    UnitMap,
};
use downlink_texture::texture::pipeline::{Analysed, TextureClassifier};
use downlink_texture::texture::Mr8;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// How classifications become evidence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EvidenceKind {
    /// The classifier's probabilities divided by the training class frequencies: likelihoods
    /// `e_t(x) = max(p_t(x), 1e-6) / prior(x)` ([`Evidence::from_class_probabilities`]).
    #[default]
    Soft,
    /// The predicted class through the model's emission matrix (the seed paper's route).
    Hard,
}

impl EvidenceKind {
    /// Lower-case name: `soft` or `hard`.
    pub fn name(self) -> &'static str {
        match self {
            EvidenceKind::Soft => "soft",
            EvidenceKind::Hard => "hard",
        }
    }
}

/// What may be returned, before the manifest is read: a count, or a total of a cost column.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum BudgetSpec {
    /// At most `k` images.
    Count(usize),
    /// At most `budget` in total of the positive integers of column `column` (e.g. bytes).
    Cost {
        /// The manifest's cost column.
        column: String,
        /// The total allowed.
        budget: u64,
    },
}

impl BudgetSpec {
    /// The budget for the rows of `table`.
    ///
    /// # Errors
    /// [`PlanError::Io`] for a missing cost column or a cost that is not a positive integer.
    pub fn resolve(&self, table: &Table) -> Result<Budget, PlanError> {
        Ok(match self {
            BudgetSpec::Count(k) => Budget::Count(*k),
            BudgetSpec::Cost { column, budget } => {
                Budget::Cost { costs: table.costs(column)?, budget: *budget }
            }
        })
    }

    /// The cost column, if any.
    pub fn cost_column(&self) -> Option<String> {
        match self {
            BudgetSpec::Count(_) => None,
            BudgetSpec::Cost { column, .. } => Some(column.clone()),
        }
    }
}

/// A unit map and where in the manifest each image's position is.
#[derive(Debug, Clone)]
pub struct MapSource {
    /// The map.
    pub map: UnitMap,
    /// The position columns and the localisation sigma.
    pub positions: PositionParams,
    /// The weight of the map's evidence (default [`downlink_map::DEFAULT_MAP_TRUST`]).
    pub trust: MapTrust,
}

/// The decision's parameters of [`from_images`]; [`Default`] gives the command line's defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct ImagePlanParams {
    /// The budget (default: 10 images).
    pub budget: BudgetSpec,
    /// Soft or hard evidence (default soft).
    pub evidence: EvidenceKind,
    /// The method whose subset is returned (default optimal).
    pub method: Method,
    /// Methods scored at the same budget (default periodic and random).
    pub baselines: Vec<Method>,
    /// Required and excluded images (default none).
    pub constraints: Constraints,
    /// Seed of the random method (default 0).
    pub seed: u64,
    /// Manifest column with the true labels, used when present (default `label`).
    pub label_column: String,
    /// Column whose runs of equal values are separate traverses (default none).
    pub segment_column: Option<String>,
    /// Re-estimate the transitions on the traverse (default `None`: the model's).
    pub adapt: Option<AdaptParams>,
    /// Leave out images that are missing or cannot be decoded, listing them in the plan
    /// (default `false`: the first is the error).
    pub skip_bad_images: bool,
    /// Longest side of the report's thumbnails in pixels (default 96; 0: none).
    pub thumbnail: u32,
    /// The novelty budget of the optimum: a count of images, or a share of a cost budget
    /// (default 0: none; needs a classifier with a novelty model).
    pub novelty_budget: f64,
    /// Images whose novelty percentile is above this get uninformative evidence (a missing
    /// observation; default `None`: off).
    pub novel_evidence_above: Option<f64>,
    /// The model-fit check of the classifications (default `None`: none).
    pub fit: Option<PlanFit>,
}

/// The model-fit check of a plan ([`ImagePlanParams::fit`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanFit {
    /// Its parameters.
    pub params: FitCheckParams,
    /// The training envelope to test against; `None`: the parametric bootstrap.
    pub envelope: Option<Envelope>,
    /// Temper the evidence of the windows outside the envelope when the traverse is
    /// ([`flatten_misfit`]).
    pub flatten: bool,
    /// Join the novelty test of the images against the classifier's training traverses
    /// ([`TextureClassifier::novelty_fit`], [`ModelFit::with_novelty`](downlink_core::eval::ModelFit::with_novelty)) when the classifier
    /// has what it needs.
    pub novelty: bool,
}

/// Longest side of the large copies of the first and last returned images, in pixels.
pub const LARGE_THUMBNAIL: u32 = 320;

impl Default for ImagePlanParams {
    fn default() -> Self {
        Self {
            budget: BudgetSpec::Count(10),
            evidence: EvidenceKind::Soft,
            method: Method::Optimal,
            baselines: vec![Method::Periodic, Method::Random],
            constraints: Constraints::default(),
            seed: 0,
            label_column: "label".into(),
            segment_column: None,
            adapt: None,
            skip_bad_images: false,
            thumbnail: 96,
            novelty_budget: 0.0,
            novel_evidence_above: None,
            fit: None,
        }
    }
}

/// A classified traverse: the manifest's rows that could be read, with what the classifier said.
#[derive(Debug, Clone)]
pub struct Classified {
    /// The manifest (rows of skipped images removed).
    pub table: Table,
    /// Each image's path.
    pub paths: Vec<PathBuf>,
    /// Predicted class per image (a state and symbol index of the model).
    pub obs: Vec<usize>,
    /// Class probabilities per image (classifier order = model state order).
    pub probs: Vec<Vec<f64>>,
    /// True state per image, when the manifest has the label column.
    pub truth: Option<Vec<usize>>,
    /// The classifier's feature vector per image, when it has a novelty model (empty
    /// otherwise): what the novelty and DEMUD's picks are computed from.
    pub features: Vec<Vec<f64>>,
    /// Images left out as unreadable, in manifest order.
    pub skipped: Vec<SkippedImage>,
}

/// Checks that `hmm`'s states and symbols are the classes of `clf`, in the same order.
///
/// # Errors
/// [`PlanError::Mismatch`] naming both lists.
pub fn check_classes(clf: &TextureClassifier, hmm: &Hmm) -> Result<(), PlanError> {
    let classes = clf.classes();
    if hmm.states() != classes || hmm.symbols() != classes {
        return Err(PlanError::Mismatch(format!(
            "model states [{}] and symbols [{}] do not match the classifier's classes [{}]; fit \
             the model with `downlink fit --from-classifier`",
            hmm.states().join(", "),
            hmm.symbols().join(", "),
            classes.join(", ")
        )));
    }
    Ok(())
}

/// Classifies every image of `table` (column `file`, relative to `images`) in row order.
///
/// With `skip_bad`, an image that is missing or cannot be decoded is left out (its row dropped
/// from the table) and listed in [`Classified::skipped`]; without it the first such image is the
/// error. `progress` is called with the number of images done since its last call.
///
/// # Errors
/// [`PlanError`] for a bad manifest, an unreadable image (without `skip_bad`), no readable
/// image at all, or a label that is not a state of `hmm`.
pub fn classify_table(
    clf: &TextureClassifier,
    hmm: &Hmm,
    images: &Path,
    mut table: Table,
    label_column: &str,
    skip_bad: bool,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Classified, PlanError> {
    check_classes(clf, hmm)?;
    let mr8 = Mr8::rfs();
    let (paths, out, skipped) = if skip_bad {
        classify_each(clf, &mr8, &mut table, images, progress)?
    } else {
        let rows: Vec<usize> = (0..table.len()).collect();
        let paths = table.image_paths(images, &rows)?;
        let out = clf.analyse_images(&mr8, &paths, progress)?;
        (paths, out, Vec::new())
    };
    let truth = truth_of(&table, label_column, hmm)?;
    let keep = clf.novelty().is_some();
    let (mut obs, mut probs, mut features) = (Vec::new(), Vec::new(), Vec::new());
    for a in out {
        obs.push(a.predicted);
        probs.push(a.proba);
        if keep {
            features.push(a.features);
        }
    }
    Ok(Classified { table, paths, obs, probs, truth, features, skipped })
}

/// The true state of every row from the manifest's `label_column`, when it has one.
fn truth_of(table: &Table, label_column: &str, hmm: &Hmm) -> Result<Option<Vec<usize>>, PlanError> {
    Ok(match table.column(label_column) {
        Some(_) => Some(table.indices_of(label_column, hmm.states())?),
        None => None,
    })
}

/// Checks that `c` has one path, classification and probability vector per row (and one
/// feature vector per row, or none), with classes of `clf`.
fn check_classified(c: &Classified, clf: &TextureClassifier) -> Result<(), PlanError> {
    let n = c.table.len();
    let k = clf.classes().len();
    let mismatch = |what: String| Err(PlanError::Mismatch(format!("{}: {what}", c.table.file)));
    if c.paths.len() != n || c.obs.len() != n || c.probs.len() != n {
        return mismatch(format!(
            "{n} rows, {} paths, {} classifications and {} probability vectors; expected one \
             of each per row",
            c.paths.len(),
            c.obs.len(),
            c.probs.len()
        ));
    }
    if !(c.features.is_empty() || c.features.len() == n) {
        return mismatch(format!("{n} rows and {} feature vectors", c.features.len()));
    }
    if let Some(t) = c.obs.iter().position(|&o| o >= k) {
        return mismatch(format!("row {t}: class {} of a classifier of {k} classes", c.obs[t]));
    }
    if let Some(t) = c.probs.iter().position(|p| p.len() != k) {
        return mismatch(format!("row {t}: {} probabilities for {k} classes", c.probs[t].len()));
    }
    Ok(())
}

/// Predicted class, class probabilities and feature vector of one image.
type Prediction = Analysed;

/// The readable images' paths and predictions, and the skipped ones.
type Sorted = (Vec<PathBuf>, Vec<Prediction>, Vec<SkippedImage>);

/// Classifies the images of `table` one by one, drops the rows whose image is missing or
/// unreadable, and returns the paths and predictions of the others with the skipped ones.
fn classify_each(
    clf: &TextureClassifier,
    mr8: &Mr8,
    table: &mut Table,
    base: &Path,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Sorted, PlanError> {
    let files = table.values("file")?.into_iter().map(str::to_owned).collect::<Vec<_>>();
    let results: Vec<Result<(PathBuf, Prediction), String>> = (0..table.len())
        .into_par_iter()
        .map(|i| {
            let path = table.image_paths(base, &[i]).map_err(|e| e.to_string())?.remove(0);
            let mut out = clf
                .analyse_images(mr8, std::slice::from_ref(&path), progress)
                .map_err(|e| e.to_string())?;
            Ok((path, out.remove(0)))
        })
        .collect();
    let (mut paths, mut preds, mut skipped, mut keep) = (vec![], vec![], vec![], vec![]);
    for (i, (r, file)) in results.into_iter().zip(files).enumerate() {
        match r {
            Ok((p, pred)) => {
                paths.push(p);
                preds.push(pred);
                keep.push(i);
            }
            Err(error) => skipped.push(SkippedImage { file, error }),
        }
    }
    if paths.is_empty() {
        return Err(PlanError::NoReadableImage {
            file: table.file.clone(),
            skipped: skipped.len(),
        });
    }
    table.records = keep.iter().map(|&i| std::mem::take(&mut table.records[i])).collect();
    table.lines = keep.iter().map(|&i| table.lines[i]).collect();
    Ok((paths, preds, skipped))
}

impl Classified {
    /// The rows of `input.table` with classifications made elsewhere (by `input.classifier`,
    /// e.g. on the workers of a cluster): each row's path under `input.images`, the truth of
    /// `input.params.label_column` when the manifest has it, and the feature vectors when the
    /// classifier has a novelty model (dropped otherwise); no image is skipped. What
    /// [`plan_classified`] plans, as it plans [`classify_table`]'s.
    ///
    /// # Errors
    /// [`PlanError`] for a manifest without `file`, or a label that is not a state of the model.
    pub fn of_table(
        input: &ImagePlanInput<'_>,
        obs: Vec<usize>,
        probs: Vec<Vec<f64>>,
        features: Vec<Vec<f64>>,
    ) -> Result<Classified, PlanError> {
        let table = input.table.clone();
        let all: Vec<usize> = (0..table.len()).collect();
        let paths = table.image_paths(&input.images, &all)?;
        let truth = truth_of(&table, &input.params.label_column, input.hmm)?;
        let features = if input.classifier.novelty().is_some() { features } else { Vec::new() };
        Ok(Classified { table, paths, obs, probs, truth, features, skipped: Vec::new() })
    }

    /// Evidence of every image (soft: class probabilities over the training class frequencies
    /// of `clf`; hard: the predicted class through the emission matrix of `hmm`), with the
    /// labels of the manifest's `known` column where it has one.
    ///
    /// # Errors
    /// [`PlanError`] for a `known` value that is not a state of `hmm`.
    pub fn evidence(
        &self,
        clf: &TextureClassifier,
        hmm: &Hmm,
        kind: EvidenceKind,
    ) -> Result<Evidence, PlanError> {
        let mut ev = match kind {
            EvidenceKind::Hard => Evidence::from_symbols(hmm, &self.obs)?,
            EvidenceKind::Soft => {
                let prior = clf.cv().confusion().class_frequencies();
                Evidence::from_class_probabilities(hmm, &self.probs, &prior)?
            }
        };
        if let Some(k) = self.table.column("known") {
            for (i, r) in self.table.records.iter().enumerate() {
                let v = &r[k];
                if v.is_empty() {
                    continue;
                }
                let x = hmm.state_index(v).ok_or_else(|| {
                    self.table.error_at(i, "known", format!("{v:?} is not a state of the model"))
                })?;
                ev.set_known(i, x)?;
            }
        }
        Ok(ev)
    }

    /// The `file` column.
    ///
    /// # Errors
    /// [`PlanError::Io`] when the table has no `file` column.
    pub fn files(&self) -> Result<Vec<String>, PlanError> {
        Ok(self.table.values("file")?.into_iter().map(str::to_owned).collect())
    }
}

/// What [`from_images`] plans from.
#[derive(Debug, Clone)]
pub struct ImagePlanInput<'a> {
    /// The texture classifier.
    pub classifier: &'a TextureClassifier,
    /// The model; its states and symbols are the classifier's classes.
    pub hmm: &'a Hmm,
    /// The folder the manifest's `file` column is relative to.
    pub images: PathBuf,
    /// The manifest (`file`; optional `known`, the label column, a cost column, positions), or
    /// [`Table::image_folder`] of `images`.
    pub table: Table,
    /// The unit map, if any.
    pub map: Option<MapSource>,
    /// Provenance of the inputs, for the plan (the classifier and model, say); the images, the
    /// manifest, the evidence, the transitions, skipped images and the map are added.
    pub inputs: Vec<(String, String)>,
    /// The decision's parameters.
    pub params: ImagePlanParams,
}

/// A plan made from images, with what it was made of.
#[derive(Debug, Clone)]
pub struct ImagePlan {
    /// The plan (thumbnails included).
    pub plan: Plan,
    /// Each planned image's path, in plan order.
    pub paths: Vec<PathBuf>,
    /// The map's evidence, when a map was given.
    pub map: Option<MapEvidence>,
}

/// The images' novelty for the plan, when the classifier has a novelty model; with
/// `novel_evidence_above`, the evidence of every image above that percentile made
/// uninformative.
///
/// # Errors
/// [`PlanError::Invalid`] for a novelty budget or `--novel-evidence-above` without a novelty
/// model (naming `texture train`, which adds one), or a percentile outside `[0, 100]`.
fn plan_novelty<'a>(
    clf: &'a TextureClassifier,
    c: &Classified,
    p: &ImagePlanParams,
    evidence: &mut Evidence,
) -> Result<Option<PlanNovelty<'a>>, PlanError> {
    let wanted = p.novelty_budget > 0.0
        || p.novel_evidence_above.is_some()
        || p.method == Method::Demud
        || p.baselines.contains(&Method::Demud);
    if let Some(q) = p.novel_evidence_above {
        if !(0.0..=100.0).contains(&q) {
            return Err(PlanError::invalid(
                "--novel-evidence-above",
                format!("expected a percentile in [0, 100], got {q}"),
            ));
        }
    }
    let Some(basis) = clf.novelty() else {
        if wanted {
            return Err(PlanError::invalid(
                "--novelty-budget",
                "demud, a novelty budget and --novel-evidence-above need a classifier with a \
                 novelty model; retrain it with `downlink texture train`, which adds one",
            ));
        }
        return Ok(None);
    };
    let novelty: Vec<_> = c.features.iter().filter_map(|x| clf.novelty_of(x, 3)).collect();
    if let Some(q) = p.novel_evidence_above {
        for (t, v) in novelty.iter().enumerate() {
            if v.percentile > q {
                evidence.set_missing(t)?;
            }
        }
    }
    Ok(Some(PlanNovelty { basis, features: c.features.clone(), novelty, budget: p.novelty_budget }))
}

/// The traverse placed on the map, and the evidence the map gave.
struct Placed {
    map: ProjectedMap,
    positions: Positions,
    used: MapEvidence,
}

/// Classifies the images, makes the evidence (with the map's, when given) and the plan, with
/// thumbnails; see the module docs. `progress` is called as images are classified.
///
/// # Errors
/// [`PlanError`] for anything [`classify_table`], the map or [`make_plan`] refuses; no image is
/// decoded twice.
pub fn from_images(
    input: &ImagePlanInput<'_>,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<ImagePlan, PlanError> {
    let (clf, hmm, p) = (input.classifier, input.hmm, &input.params);
    let c = classify_table(
        clf,
        hmm,
        &input.images,
        input.table.clone(),
        &p.label_column,
        p.skip_bad_images,
        progress,
    )?;
    plan_classified(input, c)
}

/// The second half of [`from_images`]: the plan of a traverse already classified (by
/// [`classify_table`], or by the same classifier elsewhere, e.g. on the workers of a cluster).
/// `input.table` and `input.params.skip_bad_images` are not used: the rows, the paths and the
/// skipped images are those of `c`. Given what [`classify_table`] returns for `input`, the plan
/// is [`from_images`]'s, field for field.
///
/// # Errors
/// [`PlanError`] for anything the evidence, the novelty, the model-fit check, the map or
/// [`make_plan`] refuses; [`PlanError::Mismatch`] when `c` has not one classification per row.
pub fn plan_classified(input: &ImagePlanInput<'_>, c: Classified) -> Result<ImagePlan, PlanError> {
    let (clf, hmm, p) = (input.classifier, input.hmm, &input.params);
    check_classes(clf, hmm)?;
    check_classified(&c, clf)?;
    let mut inputs = input.inputs.clone();
    inputs.extend(provenance(input, &c));
    let budget = p.budget.resolve(&c.table)?;
    let mut evidence = c.evidence(clf, hmm, p.evidence)?;
    let novelty = plan_novelty(clf, &c, p, &mut evidence)?;
    let model_fit = match &p.fit {
        Some(f) => {
            let mut fit = match &f.envelope {
                Some(e) => envelope_fit(hmm, &c.obs, &f.params, e)?,
                None => bootstrap_fit(hmm, &c.obs, &f.params)?,
            };
            if f.novelty && c.features.len() == c.obs.len() {
                if let Some(n) = clf.novelty_fit(&c.features, &f.params)? {
                    fit = fit.with_novelty(&n)?;
                }
            }
            if f.flatten && fit.misfit() {
                flatten_misfit(&mut evidence, &fit)?;
            }
            Some(fit)
        }
        None => None,
    };
    let placed = match &input.map {
        Some(m) => Some(place(m, &c.table, &mut evidence, hmm.states())?),
        None => None,
    };
    if let Some(pl) = &placed {
        let how = if pl.used.fitted { " (fitted to the traverse)" } else { "" };
        let file = input.map.as_ref().map_or("", |m| m.map.file());
        inputs.push(("map".into(), format!("{file} at trust {:.3}{how}", pl.used.trust)));
    }
    let adapted = match &p.adapt {
        Some(a) => Some(adapt_transitions(hmm, &evidence, a)?.hmm),
        None => None,
    };
    let plan_input = PlanInput {
        files: c.files()?,
        classification: c.obs.clone(),
        class_probabilities: c.probs.clone(),
        truth: c.truth.clone(),
        budget,
        cost_column: p.budget.cost_column(),
        method: p.method,
        baselines: p.baselines.clone(),
        constraints: p.constraints.clone(),
        seed: p.seed,
        title: String::new(),
        inputs,
        segments: match &p.segment_column {
            Some(col) => c.table.values(col)?.into_iter().map(str::to_owned).collect(),
            None => Vec::new(),
        },
        map: placed.as_ref().map(|pl| PlanMapInput {
            map: &pl.map,
            positions: &pl.positions,
            trust: pl.used.trust,
            trust_fitted: pl.used.fitted,
        }),
        novelty,
        ..PlanInput::new(adapted.as_ref().unwrap_or(hmm), evidence)
    };
    let mut plan = make_plan(&plan_input)
        .map_err(|e| PlanError::In { file: c.table.file.clone(), source: Box::new(e) })?;
    plan.model_fit = model_fit;
    let source = Path::new(&c.table.file).file_name().map(|n| n.to_string_lossy());
    plan.title = format!("{} ({})", plan.title, source.as_deref().unwrap_or(&c.table.file));
    add_thumbnails(&mut plan, &c.paths, p.thumbnail);
    plan.skipped_images = c.skipped;
    Ok(ImagePlan { plan, paths: c.paths, map: placed.map(|pl| pl.used) })
}

/// The provenance lines of a classified traverse: the images, the manifest, the evidence route
/// and the transitions (as in the model, or adapted).
pub fn input_provenance(
    images: &Path,
    manifest: &str,
    evidence: EvidenceKind,
    adapt: Option<&AdaptParams>,
) -> Vec<(String, String)> {
    let transitions = match adapt {
        Some(a) => format!("adapted to the traverse (MAP-EM, prior strength {})", a.prior_strength),
        None => "as in the model".to_owned(),
    };
    vec![
        ("images".into(), images.display().to_string()),
        ("manifest".into(), manifest.to_owned()),
        ("evidence".into(), evidence.name().to_owned()),
        ("transitions".into(), transitions),
    ]
}

/// The provenance lines [`from_images`] adds: [`input_provenance`] and the skipped images.
fn provenance(input: &ImagePlanInput<'_>, c: &Classified) -> Vec<(String, String)> {
    let p = &input.params;
    let mut out = input_provenance(&input.images, &c.table.file, p.evidence, p.adapt.as_ref());
    if !c.skipped.is_empty() {
        let list: Vec<String> =
            c.skipped.iter().map(|s| format!("{} ({})", s.file, s.error)).collect();
        out.push(("skipped images".into(), format!("{}: {}", list.len(), list.join("; "))));
    }
    out
}

/// Places the rows of `table` on the map and multiplies the map's evidence into `evidence`.
fn place(
    m: &MapSource,
    table: &Table,
    evidence: &mut Evidence,
    states: &[String],
) -> Result<Placed, PlanError> {
    let track = Track::from_table(table, m.map.crs(), &m.positions)?;
    let (map, positions) = m.map.place(&track)?;
    let used = apply_map_evidence(&map, &positions, evidence, states, m.trust)?;
    Ok(Placed { map, positions, used })
}

/// Thumbnails of every image (longest side `side`; none when 0), and large copies of the first
/// and last returned images for the report's view of the ends. An image that cannot be read
/// again simply has none.
fn add_thumbnails(plan: &mut Plan, paths: &[PathBuf], side: u32) {
    if side == 0 {
        return;
    }
    let thumbs: Vec<_> = paths.par_iter().map(|p| thumbnail(p, side).ok()).collect();
    plan.images.iter_mut().zip(thumbs).for_each(|(im, t)| im.thumbnail = t);
    for s in [plan.selected.first(), plan.selected.last()].into_iter().flatten().copied() {
        plan.images[s].large_thumbnail = thumbnail(&paths[s], LARGE_THUMBNAIL).ok();
    }
}
