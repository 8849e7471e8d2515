//! [`PlanInput`]: what a plan is made from, with its defaults and checks.

use super::map::PlanMapInput;
use super::PlanError;
use downlink_core::hmm::{Evidence, Hmm};
use downlink_core::novelty::NoveltyBasis;
use downlink_core::select::{Budget, Constraints, Method};
use downlink_texture::texture::pipeline::Novelty;

/// What a plan is made from: the model, the evidence of every image, what the classifier said,
/// and the decision's parameters. [`PlanInput::new`] fills in the defaults.
#[derive(Debug, Clone)]
pub struct PlanInput<'a> {
    /// The model; its states name the classes.
    pub hmm: &'a Hmm,
    /// Evidence per image (hard or soft), with any known labels.
    pub evidence: Evidence,
    /// File of each image (default: `0`, `1`, ...).
    pub files: Vec<String>,
    /// The classifier's label of each image, a state index (default: the most likely state of
    /// each evidence row).
    pub classification: Vec<usize>,
    /// The classifier's probability of each state per image; may be empty (default).
    pub class_probabilities: Vec<Vec<f64>>,
    /// The true state of each image, when known (default `None`).
    pub truth: Option<Vec<usize>>,
    /// The budget (default: 10 images, or all of them if fewer).
    pub budget: Budget,
    /// Name of the cost column, for a cost budget (default `None`).
    pub cost_column: Option<String>,
    /// The method whose subset is returned (default [`Method::Optimal`]).
    pub method: Method,
    /// Methods scored at the same budget for comparison (default periodic and random); the
    /// chosen method is never repeated.
    pub baselines: Vec<Method>,
    /// Required and excluded images (default none).
    pub constraints: Constraints,
    /// Seed of the random method (default 0).
    pub seed: u64,
    /// Title of the report (default: `Downlink plan: k of T images`).
    pub title: String,
    /// Inputs and their provenance, in order (default none).
    pub inputs: Vec<(String, String)>,
    /// The traverse (e.g. the site) of each image, or empty for one traverse (default). Each
    /// run of equal names is an independent chain ([`Evidence::set_segment_starts`]); one
    /// budget is shared by all.
    pub segments: Vec<String>,
    /// Where the images were taken, when known (default `None`): the plan then carries the
    /// map, each image's position and where the posterior places every mapped crossing.
    pub map: Option<PlanMapInput<'a>>,
    /// The images' novelty, when the classifier has a novelty model (default `None`): each
    /// image's novelty is in the plan, and DEMUD and the novelty budget can run.
    pub novelty: Option<PlanNovelty<'a>>,
}

/// The novelty of a plan's images ([`PlanInput::novelty`]).
#[derive(Debug, Clone)]
pub struct PlanNovelty<'a> {
    /// The classifier's novelty model.
    pub basis: &'a NoveltyBasis,
    /// Each image's feature vector.
    pub features: Vec<Vec<f64>>,
    /// Each image's novelty (score, percentile, explanation).
    pub novelty: Vec<Novelty>,
    /// The novelty budget of the optimum: a count, or a share of a cost budget (0: none).
    pub budget: f64,
}

impl<'a> PlanInput<'a> {
    /// The defaults above for `evidence` under `hmm`.
    pub fn new(hmm: &'a Hmm, evidence: Evidence) -> Self {
        let n = evidence.len();
        let classification = (0..n)
            .map(|t| {
                let row = evidence.likelihoods().row(t);
                (0..row.len()).fold(0, |b, x| if row[x] > row[b] { x } else { b })
            })
            .collect();
        Self {
            hmm,
            files: (0..n).map(|t| t.to_string()).collect(),
            classification,
            class_probabilities: Vec::new(),
            truth: None,
            budget: Budget::Count(n.min(10)),
            cost_column: None,
            method: Method::Optimal,
            baselines: vec![Method::Periodic, Method::Random],
            constraints: Constraints::default(),
            seed: 0,
            title: String::new(),
            inputs: Vec::new(),
            segments: Vec::new(),
            map: None,
            novelty: None,
            evidence,
        }
    }

    /// Checks the lengths of the per-image lists and the state indices against the model.
    pub(super) fn check(&self) -> Result<(), PlanError> {
        let n = self.evidence.len();
        let d = self.hmm.n_states();
        let len = |field: &str, got: usize| {
            if got == n {
                Ok(())
            } else {
                Err(PlanError::invalid(
                    field,
                    format!("expected {n} entries (one per image), got {got}"),
                ))
            }
        };
        len("files", self.files.len())?;
        len("classification", self.classification.len())?;
        if let Some(t) = &self.truth {
            len("truth", t.len())?;
        }
        if !self.segments.is_empty() {
            len("segments", self.segments.len())?;
        }
        if !self.class_probabilities.is_empty() {
            len("class_probabilities", self.class_probabilities.len())?;
        }
        for (t, row) in self.class_probabilities.iter().enumerate() {
            if row.len() != d {
                return Err(PlanError::invalid(
                    format!("class_probabilities[{t}]"),
                    format!("expected {d} probabilities (one per state), got {}", row.len()),
                ));
            }
        }
        let labels = self.classification.iter().chain(self.truth.iter().flatten());
        if let Some(x) = labels.copied().find(|&x| x >= d) {
            return Err(PlanError::invalid(
                "classification",
                format!("state {x} of a {d}-state model"),
            ));
        }
        Ok(())
    }
}
