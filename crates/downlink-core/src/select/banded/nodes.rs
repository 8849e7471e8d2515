//! The per-node view of a [`Problem`] that the priced DP and the local search read. Sizes and
//! the budget are widened to `u128` here, once: a sum of up to `T + 2` sizes below `2^64` never
//! wraps in it, so every total and every remainder of the budget below is exact.

use super::super::problem::Problem;

/// Per-node data of the DP over the bounds (node `t + 1` = image `t`).
pub(super) struct Nodes<'a> {
    /// Whether the node's image may be returned.
    pub(super) cand: Vec<bool>,
    /// Whether it must be.
    pub(super) forced: Vec<bool>,
    /// Its size (1 for a count budget; 0 for the virtual ends and non-candidates).
    pub(super) unit: Vec<u128>,
    /// The budget, in the unit of `unit`.
    pub(super) budget: u128,
    /// The problem.
    pub(super) prob: &'a Problem,
}

impl<'a> Nodes<'a> {
    pub(super) fn new(prob: &'a Problem) -> Self {
        let t = prob.t_len;
        let mut cand = vec![false; t + 2];
        let mut forced = vec![false; t + 2];
        let mut unit = vec![0u128; t + 2];
        for (p, &img) in prob.cands.iter().enumerate() {
            cand[img + 1] = true;
            forced[img + 1] = prob.forced[p];
            unit[img + 1] = u128::from(prob.cost[p]);
        }
        Self { cand, forced, unit, budget: u128::from(prob.budget), prob }
    }
}
