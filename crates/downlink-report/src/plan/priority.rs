//! The send order of a plan: the priority and reason of every returned image and the prefix
//! curve ([`downlink_core::select::priority`], [`downlink_core::eval::reasons()`]), made with the
//! plan and checked with it.

use super::input::PlanInput;
use super::{Plan, PlanError};
use downlink_core::eval::reasons;
use downlink_core::hmm::{Evidence, PosteriorChain};
use downlink_core::select::{PrefixPoint, Prepared};

/// Tolerance of the prefix curve's identities (bits), as in the rest of the plan's checks.
const TOL: f64 = 1e-6;

/// What the send order adds to a plan: per image its priority and reason (`None` for the images
/// not returned), and the prefix curve.
pub(crate) struct SendOrder {
    pub priority: Vec<Option<usize>>,
    pub reason: Vec<Option<String>>,
    pub curve: Vec<PrefixPoint>,
}

/// The send order of `selected` on the prepared chain: the priority order (on the segment-cost
/// table when the selection built it, otherwise from the chain) and one reason per returned
/// image in the model's state names.
pub(crate) fn send_order(
    input: &PlanInput<'_>,
    prepared: &Prepared<'_>,
    chain: &PosteriorChain,
    evidence: &Evidence,
    selected: &[usize],
) -> Result<SendOrder, PlanError> {
    let n = chain.len();
    let order = prepared.priority_order(selected, &input.budget, &input.constraints)?;
    let why = reasons(chain, evidence.segment_starts(), &input.classification, selected)?;
    let mut reason = vec![None; n];
    for r in why {
        reason[r.image] = Some(r.describe(input.hmm.states()));
    }
    Ok(SendOrder { priority: order.ranks(n), reason, curve: order.prefix })
}

impl Plan {
    /// The send order's rules, for a plan that has one (a plan written before it has no
    /// priorities, reasons or curve, and passes): every returned image has a priority, the
    /// priorities are `1..=k`, each once, and a one-line reason, and no other image has either;
    /// the curve has `k + 1` points, point `j` for `j` images, starting at `ER({})` and ending
    /// at `ER(S)`, never rising, each optimum at most its point; the cumulative cost present
    /// exactly under a cost budget and equal to the sizes of the first `j` images sent.
    /// Tolerance `1e-6 (1 + ER({}))` bits.
    pub(crate) fn check_send_order(&self) -> Result<(), PlanError> {
        let has = self.images.iter().any(|im| im.priority.is_some() || im.reason.is_some());
        if !has && self.priority_curve.is_empty() {
            return Ok(());
        }
        let k = self.selected.len();
        let mut by_rank = vec![None; k];
        for (t, im) in self.images.iter().enumerate() {
            let at = |f: &str| format!("images[{t}].{f}");
            match (im.selected, im.priority) {
                (true, Some(p)) if (1..=k).contains(&p) => {
                    if by_rank[p - 1].replace(t).is_some() {
                        return Err(PlanError::invalid(
                            at("priority"),
                            format!("{p} is given twice"),
                        ));
                    }
                }
                (true, p) => {
                    return Err(PlanError::invalid(
                        at("priority"),
                        format!("expected 1 to {k} for a returned image, got {p:?}"),
                    ))
                }
                (false, Some(_)) => {
                    return Err(PlanError::invalid(at("priority"), "set for an image not returned"))
                }
                (false, None) => {}
            }
            match (&im.reason, im.selected) {
                (Some(r), true) if !r.is_empty() && !r.chars().any(char::is_control) => {}
                (Some(_), true) => {
                    return Err(PlanError::invalid(at("reason"), "expected one line of text"))
                }
                (None, true) => {
                    return Err(PlanError::invalid(at("reason"), "missing for a returned image"))
                }
                (Some(_), false) => {
                    return Err(PlanError::invalid(at("reason"), "set for an image not returned"))
                }
                (None, false) => {}
            }
        }
        self.check_curve(&by_rank)
    }

    /// The curve's rules; `by_rank[r]` is the image sent `r + 1`-th.
    fn check_curve(&self, by_rank: &[Option<usize>]) -> Result<(), PlanError> {
        let curve = &self.priority_curve;
        let k = by_rank.len();
        if curve.len() != k + 1 {
            return Err(PlanError::invalid(
                "priority_curve",
                format!("expected {} points (0 to {k} images), got {}", k + 1, curve.len()),
            ));
        }
        let prior = self.prior_residual_entropy_bits;
        let tol = TOL * (1.0 + prior.abs());
        let cost_budget = self.cost_column.is_some();
        let mut spent: u128 = 0;
        for (j, p) in curve.iter().enumerate() {
            let at = |f: &str| format!("priority_curve[{j}].{f}");
            if p.images != j {
                return Err(PlanError::invalid(
                    at("images"),
                    format!("expected {j}, got {}", p.images),
                ));
            }
            if !(p.er_bits.is_finite() && p.er_bits >= 0.0 && p.er_bits <= prior + tol) {
                return Err(PlanError::invalid(
                    at("er_bits"),
                    format!("expected a number in [0, {prior}], got {}", p.er_bits),
                ));
            }
            if j > 0 && p.er_bits > curve[j - 1].er_bits + tol {
                return Err(PlanError::invalid(
                    at("er_bits"),
                    "rises: sending one more image never raises the expected residual entropy",
                ));
            }
            if let Some(o) = p.optimal_er_bits {
                if !(o.is_finite() && o >= 0.0 && o <= p.er_bits + tol) {
                    return Err(PlanError::invalid(
                        at("optimal_er_bits"),
                        format!("expected a number in [0, {}], got {o}", p.er_bits),
                    ));
                }
            }
            if j > 0 {
                let image = by_rank[j - 1].map_or(0, |t| self.images[t].cost.unwrap_or(0));
                spent += u128::from(image);
            }
            match (cost_budget, p.cost) {
                (true, Some(c)) if u128::from(c) == spent => {}
                (false, None) => {}
                (true, c) => {
                    return Err(PlanError::invalid(
                        at("cost"),
                        format!(
                            "expected {spent}, the size of the first {j} images sent, got {c:?}"
                        ),
                    ))
                }
                (false, Some(_)) => {
                    return Err(PlanError::invalid(at("cost"), "set without a cost budget"))
                }
            }
        }
        let ends = [(0, prior, "ER({})"), (k, self.expected_residual_entropy_bits, "ER(selected)")];
        for (j, want, name) in ends {
            if (curve[j].er_bits - want).abs() > tol {
                return Err(PlanError::invalid(
                    format!("priority_curve[{j}].er_bits"),
                    format!("expected {name} = {want}, got {}", curve[j].er_bits),
                ));
            }
        }
        Ok(())
    }
}
