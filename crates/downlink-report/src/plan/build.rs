use super::input::PlanInput;
use super::priority::send_order;
use super::{Plan, PlanError, PlanImage, PLAN_FORMAT};
use downlink_core::eval::{agreement, score_methods_with, Scored};
use downlink_core::hmm::{posterior_chain, viterbi};
use downlink_core::select::{residual_entropies, Budget, NoveltyInput, Prepared};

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
    let scored = Scored {
        hmm,
        evidence: ev,
        prepared: &prepared,
        truth,
        budget: &input.budget,
        constraints: &input.constraints,
        seed: input.seed,
    };
    let novelty = input.novelty.as_ref().map(|n| NoveltyInput {
        basis: n.basis,
        features: &n.features,
        budget: n.budget,
        top: 3,
    });
    let comparison = score_methods_with(&scored, &methods, novelty.as_ref())?;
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
    let mut send = send_order(input, &prepared, &chain, ev, &chosen.selected)?;
    let image_novelty = |t: usize| input.novelty.as_ref().and_then(|n| n.novelty.get(t).cloned());
    let mut novel = vec![false; n];
    for &t in &chosen.novel {
        novel[t] = true;
        if let Some(v) = image_novelty(t) {
            let why = format!("novel: percentile {:.1} ({})", v.percentile, v.why());
            send.reason[t] = Some(match send.reason[t].take() {
                Some(r) => format!("{why}; {r}"),
                None => why,
            });
        }
    }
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
            novelty: image_novelty(t),
            novel: novel[t],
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
        novelty_budget: input.novelty.as_ref().map(|n| n.budget).filter(|&r| r > 0.0),
        model_fit: None,
    })
}
