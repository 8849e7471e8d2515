//! Every method on one traverse, scored in expectation and, when the truth is known, against it.

use super::metrics::{boundary_distance, gap_variance, realised_outcome};
use super::EvalError;
use crate::hmm::{Evidence, Hmm};
use crate::select::{run_with_novelty, Budget, Constraints, Method, NoveltyInput, Prepared};
use serde::{Deserialize, Serialize};

/// One method's return on one traverse and its figures of merit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodOutcome {
    /// The method.
    pub method: Method,
    /// Returned images, 0-based, ascending.
    pub selected: Vec<usize>,
    /// Variance of the gaps between consecutive returned images (images^2; see
    /// [`gap_variance`]).
    pub gap_variance: f64,
    /// `ER(selected)` under the model (bits).
    pub expected_residual_entropy_bits: f64,
    /// `sum_{t not in S} H(X_t | X_S = x*_S, Y)` once the true labels of the returned images are
    /// seen (bits); `None` without the truth.
    pub realised_residual_entropy_bits: Option<f64>,
    /// Fraction of images whose most probable label after the return is wrong; `None` without
    /// the truth.
    pub label_error: Option<f64>,
    /// Mean distance from each true boundary to the nearest returned image (images); `None`
    /// without the truth or without a boundary.
    pub boundary_distance: Option<f64>,
    /// [`boundary_distance`] in metres along the track
    /// ([`boundary_distance_along`](super::metrics::boundary_distance_along)); `None` without
    /// the truth, a boundary or the images' positions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boundary_distance_m: Option<f64>,
    /// The returned images picked for their novelty, in the order picked (all of them for
    /// DEMUD, the novelty budget's for the optimum, none otherwise).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub novel: Vec<usize>,
}

/// Runs every method of `methods` on one prepared traverse (the segment costs are built once
/// for all of them) and scores each: `ER` always, and with `truth` (one true state per image)
/// the realised residual entropy, the label error and the boundary distance. `seed` feeds the
/// random method.
///
/// # Errors
/// [`EvalError::Shape`] when `truth` does not match the evidence; [`EvalError::Select`] for a
/// budget the traverse cannot meet; [`EvalError::Model`] for evidence the model rules out.
///
/// # Complexity
/// `O(T^2 d^3)` for the costs (if `optimal` or `greedy` is among the methods), then per method
/// its selection plus, with the truth, one `O(T d^2)` forward-backward pass.
///
/// ```
/// use downlink_core::eval::score_methods;
/// use downlink_core::hmm::{posterior_chain, Evidence, Hmm};
/// use downlink_core::select::{Budget, Constraints, Method, Prepared};
/// let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
/// let truth = [0, 0, 0, 1, 1, 1];
/// let ev = Evidence::from_symbols(&hmm, &[0, 0, 1, 1, 1, 1]).unwrap();
/// let chain = posterior_chain(&hmm, &ev).unwrap();
/// let out = score_methods(&hmm, &ev, &Prepared::new(&chain), Some(&truth), &Budget::Count(6),
///     &Constraints::default(), &[Method::Optimal], 0).unwrap();
/// // Everything returned: nothing left to be unsure or wrong about.
/// assert_eq!(out[0].realised_residual_entropy_bits, Some(0.0));
/// assert_eq!(out[0].label_error, Some(0.0));
/// assert_eq!(out[0].boundary_distance, Some(0.0));
/// ```
#[allow(clippy::too_many_arguments)]
pub fn score_methods(
    hmm: &Hmm,
    evidence: &Evidence,
    prepared: &Prepared<'_>,
    truth: Option<&[usize]>,
    budget: &Budget,
    constraints: &Constraints,
    methods: &[Method],
    seed: u64,
) -> Result<Vec<MethodOutcome>, EvalError> {
    let problem = Scored { hmm, evidence, prepared, truth, budget, constraints, seed };
    score_methods_with(&problem, methods, None)
}

/// The arguments of [`score_methods`], for [`score_methods_with`].
#[derive(Debug, Clone, Copy)]
pub struct Scored<'a> {
    /// The model.
    pub hmm: &'a Hmm,
    /// The traverse's evidence.
    pub evidence: &'a Evidence,
    /// Its posterior chain, prepared for selection.
    pub prepared: &'a Prepared<'a>,
    /// One true label per image, if known (an index `>= d` is no state of the model).
    pub truth: Option<&'a [usize]>,
    /// The budget.
    pub budget: &'a Budget,
    /// Required and excluded images.
    pub constraints: &'a Constraints,
    /// Seed of the random method.
    pub seed: u64,
}

/// [`score_methods`] with the images' novelty ([`NoveltyInput`]): [`Method::Demud`] can run,
/// and [`Method::Optimal`] spends the novelty budget first
/// ([`run_with_novelty`](crate::select::run_with_novelty)).
///
/// # Errors
/// As [`score_methods`]; [`EvalError::Select`] for DEMUD without novelty or an invalid
/// novelty budget.
pub fn score_methods_with(
    p: &Scored<'_>,
    methods: &[Method],
    novelty: Option<&NoveltyInput<'_>>,
) -> Result<Vec<MethodOutcome>, EvalError> {
    let Scored { hmm, evidence, prepared, truth, budget, constraints, seed } = *p;
    if let Some(t) = truth {
        check_truth(t, evidence.len())?;
    }
    methods
        .iter()
        .map(|&method| {
            let run = run_with_novelty(
                (hmm, evidence),
                prepared,
                method,
                budget,
                constraints,
                seed,
                novelty,
            )?;
            let sel = run.selection;
            let realised = match truth {
                Some(t) => Some(realised_outcome(hmm, evidence, t, &sel.selected)?),
                None => None,
            };
            Ok(MethodOutcome {
                method,
                gap_variance: gap_variance(&sel.selected),
                expected_residual_entropy_bits: sel.expected_residual_entropy_bits,
                realised_residual_entropy_bits: realised.map(|r| r.0),
                label_error: realised.map(|r| r.1),
                boundary_distance: truth.and_then(|t| boundary_distance(t, &sel.selected)),
                boundary_distance_m: None,
                novel: run.novel.iter().map(|p| p.index).collect(),
                selected: sel.selected,
            })
        })
        .collect()
}

/// Checks that `truth` has one label per image. A label `>= d` is allowed: it is no state of
/// the model (a foreign object, a class the model was built without) and counts as a wrong label
/// (see [`realised_outcome`]).
pub(crate) fn check_truth(truth: &[usize], len: usize) -> Result<(), EvalError> {
    if truth.len() != len {
        return Err(EvalError::Shape {
            what: "truth",
            expected: format!("one label per image ({len})"),
            got: format!("{} labels", truth.len()),
        });
    }
    Ok(())
}

/// The fraction of positions where `a` and `b` agree (e.g. classification or Viterbi path
/// against the truth); 0 for empty slices.
pub fn agreement(a: &[usize], b: &[usize]) -> f64 {
    if a.is_empty() {
        return 0.0;
    }
    a.iter().zip(b).filter(|(x, y)| x == y).count() as f64 / a.len() as f64
}
