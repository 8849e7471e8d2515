use super::map::PlanMapInput;
use super::priority::send_order;
use super::{Plan, PlanError, PlanImage, PLAN_FORMAT};
use downlink_core::eval::{agreement, score_methods};
use downlink_core::hmm::{posterior_chain, viterbi, Evidence, Hmm};
use downlink_core::select::{residual_entropies, Budget, Constraints, Method, Prepared};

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
            evidence,
        }
    }

    fn check(&self) -> Result<(), PlanError> {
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

/// Makes the plan: forward-backward, Viterbi, the chosen method and the baselines on one
/// prepared chain (segment costs built once), the residual entropy of every image after the
/// return, the send order of the returned images with a reason for each
/// ([`Prepared::priority_order`], [`downlink_core::eval::reasons()`]), and, with the truth, the
/// realised figures of every method.
///
/// # Errors
/// [`PlanError::Invalid`] for inputs of the wrong length; model, selection and scoring errors
/// otherwise (e.g. evidence the model rules out, a budget larger than the traverse).
///
/// # Complexity
/// `O(T^2 d^3)` for the segment costs when `optimal` or `greedy` runs, plus each method's
/// selection and, with the truth, one `O(T d^2)` pass per method; the send order costs
/// `O(k^2)` on the table (plus the optimum of every prefix size, see
/// [`downlink_core::select::priority`]) or `O(k T d^3)` without it.
pub fn make_plan(input: &PlanInput<'_>) -> Result<Plan, PlanError> {
    input.check()?;
    let hmm = input.hmm;
    let mut ev = input.evidence.clone();
    let starts: Vec<usize> =
        downlink_core::io::runs(&input.segments).iter().map(|r| r.start).collect();
    ev.set_segment_starts(&starts)?;
    let ev = &ev;
    let chain = posterior_chain(hmm, ev)?;
    let vit = viterbi(hmm, ev)?;
    let mut methods = vec![input.method];
    methods.extend(input.baselines.iter().filter(|&&m| m != input.method));
    let prepared = Prepared::new(&chain);
    let truth = input.truth.as_deref();
    let comparison = score_methods(
        hmm,
        ev,
        &prepared,
        truth,
        &input.budget,
        &input.constraints,
        &methods,
        input.seed,
    )?;
    let chosen = &comparison[0];
    let before = chain.marginal_entropies();
    let after = residual_entropies(&chain, &chosen.selected)?;
    let prior: f64 = before.iter().sum();
    let n = ev.len();
    let mut selected = vec![false; n];
    chosen.selected.iter().for_each(|&s| selected[s] = true);
    let costs = match &input.budget {
        Budget::Cost { costs, .. } => Some(costs),
        Budget::Count(_) => None,
    };
    let send = send_order(input, &prepared, &chain, ev, &chosen.selected)?;
    let names = hmm.states();
    let (map, on_map) = match &input.map {
        Some(m) => {
            let (map, images) = super::map::build(m, &chain, ev.segment_starts(), names)?;
            (Some(map), images.into_iter().map(Some).collect())
        }
        None => (None, vec![None; n]),
    };
    let images = (0..n)
        .map(|t| PlanImage {
            index: t,
            file: input.files[t].clone(),
            classification: names[input.classification[t]].clone(),
            class_probabilities: input.class_probabilities.get(t).cloned().unwrap_or_default(),
            posterior: chain.marginals().row(t).to_vec(),
            viterbi: vit.states[t],
            truth: truth.map(|x| x[t]),
            known: ev.known()[t],
            segment: input.segments.get(t).cloned(),
            cost: costs.and_then(|c| c.get(t).copied()),
            selected: selected[t],
            entropy_before_bits: before[t],
            entropy_after_bits: after[t],
            thumbnail: None,
            priority: send.priority[t],
            reason: send.reason[t].clone(),
            position: on_map[t].as_ref().map(|m| m.position),
            position_sigma_m: on_map[t].as_ref().map(|m| m.sigma_m),
            along_track_m: on_map[t].as_ref().map(|m| m.along_track_m),
            map_unit: on_map[t].as_ref().and_then(|m| m.unit.clone()),
            large_thumbnail: None,
        })
        .collect();
    let (budget, budget_unit) = match &input.budget {
        Budget::Count(k) => (*k as u64, "images".to_owned()),
        Budget::Cost { budget, .. } => {
            (*budget, input.cost_column.clone().unwrap_or_else(|| "cost".to_owned()))
        }
    };
    let title = if input.title.is_empty() {
        format!("Downlink plan: {} of {n} images", chosen.selected.len())
    } else {
        input.title.clone()
    };
    Ok(Plan {
        format: PLAN_FORMAT.to_owned(),
        downlink_version: env!("CARGO_PKG_VERSION").to_owned(),
        title,
        inputs: input.inputs.clone(),
        states: names.to_vec(),
        method: input.method,
        budget,
        budget_unit,
        cost_column: input.cost_column.clone(),
        seed: input.seed,
        selected_files: chosen.selected.iter().map(|&s| input.files[s].clone()).collect(),
        selected: chosen.selected.clone(),
        expected_residual_entropy_bits: chosen.expected_residual_entropy_bits,
        prior_residual_entropy_bits: prior,
        information_gain_bits: prior - chosen.expected_residual_entropy_bits,
        log_likelihood: chain.log_likelihood(),
        classification_accuracy: truth.map(|x| agreement(&input.classification, x)),
        viterbi_accuracy: truth.map(|x| agreement(&vit.states, x)),
        images,
        comparison,
        skipped_images: Vec::new(),
        priority_curve: send.curve,
        map,
    })
}
