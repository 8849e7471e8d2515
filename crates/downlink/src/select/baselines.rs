//! Baseline selection methods, scored on the same scale (`ER`) as the optimum.

use super::evaluate::expected_residual_entropy;
use super::problem::{within, Problem};
use super::{Budget, Constraints, SegmentCosts, SelectError, Selection};
use crate::hmm::PosteriorChain;
use rand::Rng;

/// Images chosen in some preference order, each added while it still fits the budget (for a
/// count budget: the first `k - |must|`).
fn fill_in_order(
    prob: &Problem,
    budget: &Budget,
    order: impl Iterator<Item = usize>,
) -> Vec<usize> {
    let mut chosen = prob.must();
    let mut spent: u64 = match budget {
        Budget::Count(_) => chosen.len() as u64,
        Budget::Cost { costs, .. } => chosen.iter().map(|&t| costs[t]).sum(),
    };
    for t in order {
        let c = match budget {
            Budget::Count(_) => 1,
            Budget::Cost { costs, .. } => costs[t],
        };
        if let Some(s) = within(spent, c, prob.budget) {
            chosen.push(t);
            spent = s;
        }
    }
    chosen.sort_unstable();
    chosen
}

fn free_candidates(prob: &Problem) -> Vec<usize> {
    prob.cands.iter().zip(&prob.forced).filter(|(_, f)| !**f).map(|(t, _)| *t).collect()
}

fn scored(chain: &PosteriorChain, selected: Vec<usize>) -> Result<Selection, SelectError> {
    let er = expected_residual_entropy(chain, &selected)?;
    Ok(Selection { selected, expected_residual_entropy_bits: er })
}

/// `m` evenly spaced images among `free`: the one nearest to each of the targets
/// `(i + 1/2) T / m - 1/2`, `i = 0..m`, taking the nearest still-free candidate (lower index on
/// ties) when the target is taken or excluded.
fn evenly_spaced(t_len: usize, free: &[usize], m: usize) -> Vec<usize> {
    let mut taken = vec![false; free.len()];
    let mut out = Vec::with_capacity(m);
    for i in 0..m {
        let target = (i as f64 + 0.5) * t_len as f64 / m as f64 - 0.5;
        let mut best: Option<(f64, usize)> = None;
        for (j, &t) in free.iter().enumerate() {
            if taken[j] {
                continue;
            }
            let dist = (t as f64 - target).abs();
            if best.is_none_or(|(bd, _)| dist < bd - 1e-9) {
                best = Some((dist, j));
            }
        }
        if let Some((_, j)) = best {
            taken[j] = true;
            out.push(free[j]);
        }
    }
    out
}

/// Periodic sampling: evenly spaced images over the traverse (the seed paper's baseline).
/// For a cost budget, the largest number of evenly spaced images whose total cost fits.
/// Required images are added to the evenly spaced ones.
///
/// # Complexity
/// `O(k T)` to place the images (`O(T^2)` for a cost budget), plus `O(T d^3)` to score.
pub fn periodic(
    chain: &PosteriorChain,
    budget: &Budget,
    constraints: &Constraints,
) -> Result<Selection, SelectError> {
    let prob = Problem::new(chain.known(), budget, constraints)?;
    let free = free_candidates(&prob);
    let mut chosen = prob.must();
    let max_free = match budget {
        Budget::Count(k) => k - prob.n_forced,
        Budget::Cost { .. } => free.len(),
    };
    for m in (0..=max_free.min(free.len())).rev() {
        let mut trial = prob.must();
        trial.extend(evenly_spaced(prob.t_len, &free, m));
        if prob.fits(budget, &trial) {
            chosen = trial;
            break;
        }
    }
    chosen.sort_unstable();
    scored(chain, chosen)
}

/// A uniformly random subset, from the caller's seeded generator: a Fisher-Yates shuffle of the
/// free candidates, taken in order while they fit the budget.
///
/// # Complexity
/// `O(T)` plus `O(T d^3)` to score.
pub fn random<R: Rng + ?Sized>(
    chain: &PosteriorChain,
    budget: &Budget,
    constraints: &Constraints,
    rng: &mut R,
) -> Result<Selection, SelectError> {
    let prob = Problem::new(chain.known(), budget, constraints)?;
    let mut free = free_candidates(&prob);
    for i in (1..free.len()).rev() {
        let j = rng.gen_range(0..=i);
        free.swap(i, j);
    }
    scored(chain, fill_in_order(&prob, budget, free.into_iter()))
}

/// Uncertainty sampling: the images with the largest marginal entropy `H(X_t | C)` (ties to the
/// lower index), taken in that order while they fit the budget.
///
/// # Complexity
/// `O(T log T)` plus `O(T d^3)` to score.
pub fn uncertainty(
    chain: &PosteriorChain,
    budget: &Budget,
    constraints: &Constraints,
) -> Result<Selection, SelectError> {
    let prob = Problem::new(chain.known(), budget, constraints)?;
    let h = chain.marginal_entropies();
    let mut free = free_candidates(&prob);
    free.sort_by(|&a, &b| h[b].total_cmp(&h[a]).then(a.cmp(&b)));
    scored(chain, fill_in_order(&prob, budget, free.into_iter()))
}

/// Greedy: starting from the required images, repeatedly add the image with the largest drop
/// in ER, `c(l, r) - c(l, j) - c(j, r)` with `l`, `r` the returned neighbours of `j` (`O(1)`
/// from the table). `I(S) = ER({}) - ER(S)` is monotone submodular on the chain, so for a count
/// budget greedy reaches at least `(1 - 1/e)` of the optimal gain (Nemhauser, Wolsey and Fisher
/// 1978). For a cost budget it adds the largest drop per unit cost while anything fits, and
/// returns the better of that and the best single image (Krause and Guestrin 2005).
///
/// # Complexity
/// `O(k T)` after the [`SegmentCosts`].
pub fn greedy(
    costs: &SegmentCosts,
    budget: &Budget,
    constraints: &Constraints,
) -> Result<Selection, SelectError> {
    let prob = Problem::new(costs.known(), budget, constraints)?;
    let t_len = prob.t_len;
    let cost_of = |t: usize| match budget {
        Budget::Count(_) => 1,
        Budget::Cost { costs, .. } => costs[t],
    };
    let mut selected = vec![false; t_len];
    // Problem::new checked that the required images fit, so this sum cannot wrap.
    let mut spent: u64 = 0;
    for t in prob.must() {
        selected[t] = true;
        spent += cost_of(t);
    }
    let free = free_candidates(&prob);
    let mut next = vec![0usize; t_len];
    loop {
        // next[t]: node of the first selected image after t (or the virtual end).
        let mut nxt = t_len + 1;
        for t in (0..t_len).rev() {
            next[t] = nxt;
            if selected[t] {
                nxt = t + 1;
            }
        }
        let mut best: Option<(f64, usize)> = None;
        let mut prev_node = 0;
        let mut fi = 0;
        for t in 0..t_len {
            if fi < free.len() && free[fi] == t {
                fi += 1;
                let c = cost_of(t);
                if !selected[t] && within(spent, c, prob.budget).is_some() {
                    let (l, j, r) = (prev_node, t + 1, next[t]);
                    let drop =
                        costs.node_cost(l, r) - costs.node_cost(l, j) - costs.node_cost(j, r);
                    let score = if prob.is_count { drop } else { drop / c as f64 };
                    if best.is_none_or(|(b, _)| score > b) {
                        best = Some((score, t));
                    }
                }
            }
            if selected[t] {
                prev_node = t + 1;
            }
        }
        match best {
            Some((_, t)) => {
                selected[t] = true;
                spent += cost_of(t); // checked to fit above
            }
            None => break,
        }
    }
    let chosen: Vec<usize> = (0..t_len).filter(|&t| selected[t]).collect();
    let mut result =
        Selection { expected_residual_entropy_bits: costs.path_value(&chosen), selected: chosen };
    if !prob.is_count {
        let mut base = prob.must();
        // Problem::new checked that the required images fit, so this sum cannot wrap.
        let base_cost: u64 = base.iter().map(|&t| cost_of(t)).sum();
        let mut best_single: Option<Selection> = None;
        for &t in &free {
            if within(base_cost, cost_of(t), prob.budget).is_some() {
                base.push(t);
                let mut s = base.clone();
                s.sort_unstable();
                base.pop();
                let v = costs.path_value(&s);
                if best_single.as_ref().is_none_or(|b| v < b.expected_residual_entropy_bits) {
                    best_single =
                        Some(Selection { selected: s, expected_residual_entropy_bits: v });
                }
            }
        }
        if let Some(b) = best_single {
            if b.expected_residual_entropy_bits < result.expected_residual_entropy_bits {
                result = b;
            }
        }
    }
    Ok(result)
}
