//! The per-node view of a [`Problem`] that the priced DP and the local search read.

use super::super::problem::Problem;

/// Per-node data of the DP over the bounds.
pub(super) struct Nodes<'a> {
    pub(super) cand: Vec<bool>,
    pub(super) forced: Vec<bool>,
    pub(super) unit: Vec<u64>,
    pub(super) prob: &'a Problem,
}

impl<'a> Nodes<'a> {
    pub(super) fn new(prob: &'a Problem) -> Self {
        let t = prob.t_len;
        let mut cand = vec![false; t + 2];
        let mut forced = vec![false; t + 2];
        let mut unit = vec![0u64; t + 2];
        for (p, &img) in prob.cands.iter().enumerate() {
            cand[img + 1] = true;
            forced[img + 1] = prob.forced[p];
            unit[img + 1] = prob.cost[p];
        }
        Self { cand, forced, unit, prob }
    }
}
