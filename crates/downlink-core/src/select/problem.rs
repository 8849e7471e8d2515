//! The candidate set shared by every selection method.

use super::evaluate::sorted_subset;
use super::{Budget, Constraints, SelectError};

/// Candidates (images that may be returned: not known, not excluded), in traverse order, and
/// which of them must be returned.
#[derive(Debug, Clone)]
pub(crate) struct Problem {
    pub t_len: usize,
    pub cands: Vec<usize>,
    pub forced: Vec<bool>,
    pub n_forced: usize,
    /// Per-candidate cost (1 for a count budget), and the budget in the same unit.
    pub cost: Vec<u64>,
    pub budget: u64,
    pub is_count: bool,
}

impl Problem {
    pub fn new(
        known: &[bool],
        budget: &Budget,
        constraints: &Constraints,
    ) -> Result<Self, SelectError> {
        let t_len = known.len();
        let must = sorted_subset(&constraints.must, t_len)?;
        let must_not = sorted_subset(&constraints.must_not, t_len)?;
        for &m in &must {
            if must_not.binary_search(&m).is_ok() {
                return Err(SelectError::Conflict {
                    index: m,
                    reason: "it is both required and excluded",
                });
            }
            if known[m] {
                return Err(SelectError::Conflict {
                    index: m,
                    reason: "its label is already known",
                });
            }
        }
        let cands: Vec<usize> =
            (0..t_len).filter(|&t| !known[t] && must_not.binary_search(&t).is_err()).collect();
        let forced: Vec<bool> = cands.iter().map(|t| must.binary_search(t).is_ok()).collect();
        let n_forced = must.len();
        let (cost, budget_units, is_count) = match budget {
            Budget::Count(k) => {
                if *k > cands.len() {
                    return Err(SelectError::BudgetExceedsCandidates {
                        budget: *k,
                        candidates: cands.len(),
                        images: t_len,
                        known: known.iter().filter(|k| **k).count(),
                        excluded: must_not.iter().filter(|&&t| !known[t]).count(),
                    });
                }
                if n_forced > *k {
                    return Err(SelectError::MustExceedsBudget {
                        must: n_forced as u64,
                        budget: *k as u64,
                    });
                }
                (vec![1; cands.len()], *k as u64, true)
            }
            Budget::Cost { costs, budget } => {
                if costs.len() != t_len {
                    return Err(SelectError::BadCosts(format!(
                        "{} costs for {} images",
                        costs.len(),
                        t_len
                    )));
                }
                if let Some(t) = costs.iter().position(|&c| c == 0) {
                    return Err(SelectError::BadCosts(format!(
                        "image {t} has cost 0; costs must be positive integers"
                    )));
                }
                let cost: Vec<u64> = cands.iter().map(|&t| costs[t]).collect();
                // In u128: costs near 2^64 must not wrap around to an affordable total.
                let must_cost: u128 = must.iter().map(|&t| u128::from(costs[t])).sum();
                if must_cost > u128::from(*budget) {
                    return Err(SelectError::MustExceedsBudget {
                        must: u64::try_from(must_cost).unwrap_or(u64::MAX),
                        budget: *budget,
                    });
                }
                (cost, *budget, false)
            }
        };
        Ok(Self { t_len, cands, forced, n_forced, cost, budget: budget_units, is_count })
    }

    /// For candidate row `p`, the first admissible predecessor column: columns are `0` (virtual
    /// start) and `q = p' + 1` for candidate `p'`. A path may not jump over a forced candidate.
    /// Entry `P` is for the virtual end.
    pub fn first_columns(&self) -> Vec<usize> {
        let mut out = Vec::with_capacity(self.cands.len() + 1);
        let mut last = 0;
        for (p, &f) in self.forced.iter().enumerate() {
            out.push(last);
            if f {
                last = p + 1;
            }
        }
        out.push(last);
        out
    }

    /// Graph node of column `q` (`0` = virtual start, image `t` = node `t + 1`).
    #[inline]
    pub fn col_node(&self, q: usize) -> usize {
        if q == 0 {
            0
        } else {
            self.cands[q - 1] + 1
        }
    }

    /// Total cost of a subset of images given the per-image costs of the budget.
    pub fn fits(&self, budget: &Budget, chosen: &[usize]) -> bool {
        match budget {
            Budget::Count(k) => chosen.len() <= *k,
            Budget::Cost { costs, budget } => {
                chosen.iter().map(|&t| u128::from(costs[t])).sum::<u128>() <= u128::from(*budget)
            }
        }
    }

    /// Images that must be returned.
    pub fn must(&self) -> Vec<usize> {
        self.cands.iter().zip(&self.forced).filter(|(_, f)| **f).map(|(t, _)| *t).collect()
    }
}

/// `spent + c` if it stays within `budget` (never wrapping around).
pub(crate) fn within(spent: u64, c: u64, budget: u64) -> Option<u64> {
    spent.checked_add(c).filter(|&s| s <= budget)
}
