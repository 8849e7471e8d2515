//! Baseline selection methods, scored on the same scale (`ER`) as the optimum.

use super::evaluate::expected_residual_entropy;
use super::problem::{within, Problem};
use super::segment_costs::SegmentCost;
use super::{BandedBounds, Budget, Constraints, SegmentCosts, SelectError, Selection};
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
    let mut spent: u64 = chosen.iter().map(|&t| budget.image_cost(t)).sum();
    for t in order {
        if let Some(s) = within(spent, budget.image_cost(t), prob.budget) {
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

pub(super) fn scored(
    chain: &PosteriorChain,
    selected: Vec<usize>,
) -> Result<Selection, SelectError> {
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
        // The nearest free candidates below and at-or-above the target, skipping taken ones.
        let p = free.partition_point(|&t| (t as f64) < target);
        let below = (0..p).rev().find(|&j| !taken[j]);
        let above = (p..free.len()).find(|&j| !taken[j]);
        let dist = |j: usize| (free[j] as f64 - target).abs();
        let pick = match (below, above) {
            (Some(l), Some(r)) => Some(if dist(r) < dist(l) - 1e-9 { r } else { l }),
            (l, r) => l.or(r),
        };
        if let Some(j) = pick {
            taken[j] = true;
            out.push(free[j]);
        }
    }
    out
}

/// Periodic sampling: evenly spaced images over the traverse (the seed paper's baseline).
/// Required images are added to the evenly spaced ones.
///
/// For a count budget `k`, the `k - |required|` evenly spaced images. For a cost budget, the
/// number `m` of evenly spaced images is found by bisection between 0 and the most images whose
/// sizes could fit at all (the cheapest ones): `m` evenly spaced images fit and `m + 1` do not.
/// With equal sizes this is the largest `m` that fits; with varying sizes the cost of `m`
/// evenly spaced images need not grow with `m`, and a larger count may also fit (this baseline
/// does not search for it).
///
/// # Complexity
/// `O(k log T)` to place the images (`O(log T)` times for a cost budget, after an
/// `O(T log T)` sort of the sizes), plus `O(T d^3)` to score; `O(T)` memory.
pub fn periodic(
    chain: &PosteriorChain,
    budget: &Budget,
    constraints: &Constraints,
) -> Result<Selection, SelectError> {
    let prob = Problem::new(chain.known(), budget, constraints)?;
    let free = free_candidates(&prob);
    let with = |m: usize| {
        let mut trial = prob.must();
        trial.extend(evenly_spaced(prob.t_len, &free, m));
        trial
    };
    let mut chosen = match budget {
        Budget::Count(k) => with((k - prob.n_forced).min(free.len())),
        Budget::Cost { .. } => {
            // Problem::new checked that the required images fit, so neither sum can wrap.
            let spent: u64 = prob.must().iter().map(|&t| budget.image_cost(t)).sum();
            let mut sizes: Vec<u64> = free.iter().map(|&t| budget.image_cost(t)).collect();
            sizes.sort_unstable();
            let mut room = prob.budget - spent;
            let most = sizes
                .iter()
                .take_while(|&&c| {
                    let fits = c <= room;
                    room = room.saturating_sub(c);
                    fits
                })
                .count();
            let all = with(most);
            if prob.fits(budget, &all) {
                all
            } else {
                // Invariant: `lo` evenly spaced images fit (0 do: the required ones fit), `hi`
                // do not.
                let (mut lo, mut hi) = (0, most);
                while hi - lo > 1 {
                    let mid = lo + (hi - lo) / 2;
                    if prob.fits(budget, &with(mid)) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                with(lo)
            }
        }
    };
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
/// returns the better of that and the best single image (Krause and Guestrin 2005). Ties go to
/// the earliest image.
///
/// # Complexity
/// `O(T log T)` for evenly split segments (`O(k T)` at worst) after the [`SegmentCosts`].
pub fn greedy(
    costs: &SegmentCosts,
    budget: &Budget,
    constraints: &Constraints,
) -> Result<Selection, SelectError> {
    let score = |selected: Vec<usize>| {
        let v = costs.path_value(&selected);
        Ok(Selection { selected, expected_residual_entropy_bits: v })
    };
    greedy_on(costs, costs.known(), budget, constraints, score)
}

/// Greedy in `O(T w)` memory: the same rule as [`greedy`], with the drops
/// `L(l, r) - L(l, j) - L(j, r)` taken from [`BandedBounds`] instead of the `O(T^2)` table
/// (identical to [`greedy`]'s drops whenever `r - l <= 2w`, where the bounds are exact). The
/// returned subset is scored exactly.
///
/// # Complexity
/// `O(T log T)` for evenly split segments (`O(k T)` at worst) after the bounds, plus
/// `O(T d^3)` to score; `O(T w)` memory.
///
/// ```
/// use downlink_core::hmm::{posterior_chain, Evidence, Hmm};
/// use downlink_core::select::{greedy, greedy_banded, BandedBounds, Budget, Constraints, SegmentCosts};
/// let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
/// let ev = Evidence::from_symbols(&hmm, &[0, 0, 1, 1, 1, 0, 1, 1, 0, 0]).unwrap();
/// let chain = posterior_chain(&hmm, &ev).unwrap();
/// let none = Constraints::default();
/// // A band covering the whole traverse makes every drop exact: the same subset as greedy.
/// let banded = greedy_banded(&chain, &BandedBounds::compute(&chain, 6), &Budget::Count(3), &none);
/// let table = greedy(&SegmentCosts::compute(&chain), &Budget::Count(3), &none).unwrap();
/// assert_eq!(banded.unwrap().selected, table.selected);
/// ```
///
/// # Errors
/// [`SelectError`] for a budget or constraints the traverse cannot meet.
pub fn greedy_banded(
    chain: &PosteriorChain,
    bounds: &BandedBounds,
    budget: &Budget,
    constraints: &Constraints,
) -> Result<Selection, SelectError> {
    greedy_on(bounds, chain.known(), budget, constraints, |s| scored(chain, s))
}

/// The greedy of [`greedy`] and [`greedy_banded`] on any segment costs: the best insertion of
/// each current segment sits in a max-heap (by drop, or drop per unit cost; ties to the earliest
/// image), so a step costs the length of the two segments it creates, not `T`. An entry whose
/// image no longer fits the budget left is replaced by its segment's best that does. `score`
/// gives a subset its `ER`.
fn greedy_on<C: SegmentCost>(
    costs: &C,
    known: &[bool],
    budget: &Budget,
    constraints: &Constraints,
    score: impl Fn(Vec<usize>) -> Result<Selection, SelectError>,
) -> Result<Selection, SelectError> {
    let prob = Problem::new(known, budget, constraints)?;
    let t_len = prob.t_len;
    let mut free = vec![false; t_len];
    for t in free_candidates(&prob) {
        free[t] = true;
    }
    let must = prob.must();
    // Problem::new checked that the required images fit, so this sum cannot wrap.
    let mut spent: u64 = must.iter().map(|&t| budget.image_cost(t)).sum();
    // next[n]: the selected node after node n (0 = start, t + 1 = image t, T + 1 = end).
    let mut next = vec![usize::MAX; t_len + 2];
    let mut prev_node = 0;
    for &t in &must {
        next[prev_node] = t + 1;
        prev_node = t + 1;
    }
    next[prev_node] = t_len + 1;
    // Best insertion into segment (l, r) among the free images whose cost fits `room`.
    let best_in = |l: usize, r: usize, room: u64, per_cost: bool| -> Option<(f64, usize)> {
        let whole = costs.node_cost(l, r);
        let mut best: Option<(f64, usize)> = None;
        for n in l + 1..r {
            let t = n - 1;
            if !free[t] || budget.image_cost(t) > room {
                continue;
            }
            let drop = whole - costs.node_cost(l, n) - costs.node_cost(n, r);
            let score = if per_cost { drop / budget.image_cost(t) as f64 } else { drop };
            if best.is_none_or(|(b, _)| score > b) {
                best = Some((score, t));
            }
        }
        best
    };
    let per_cost = !prob.is_count;
    let mut heap = std::collections::BinaryHeap::new();
    let push = |heap: &mut std::collections::BinaryHeap<_>, l: usize, r: usize, room: u64| {
        if let Some((score, t)) = best_in(l, r, room, per_cost) {
            heap.push((Score(score), std::cmp::Reverse(t), l, r));
        }
    };
    let mut l = 0;
    while l <= t_len {
        let r = next[l];
        push(&mut heap, l, r, prob.budget - spent);
        l = r;
    }
    // For a cost budget, the best single image added to the required ones (by the bounds).
    let single = if per_cost {
        heap.iter()
            .filter_map(|e| best_in(e.2, e.3, prob.budget - spent, false))
            .max_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)))
    } else {
        None
    };
    while let Some((_, std::cmp::Reverse(t), l, r)) = heap.pop() {
        if next[l] != r {
            continue; // the segment was split since
        }
        let c = budget.image_cost(t);
        if within(spent, c, prob.budget).is_none() {
            push(&mut heap, l, r, prob.budget - spent);
            continue;
        }
        spent += c;
        let j = t + 1;
        next[l] = j;
        next[j] = r;
        push(&mut heap, l, j, prob.budget - spent);
        push(&mut heap, j, r, prob.budget - spent);
    }
    let mut chosen = Vec::new();
    let mut n = next[0];
    while n <= t_len {
        chosen.push(n - 1);
        n = next[n];
    }
    let mut result = score(chosen)?;
    if let Some((_, t)) = single {
        let mut s = must.clone();
        s.push(t);
        s.sort_unstable();
        let alt = score(s)?;
        if alt.expected_residual_entropy_bits < result.expected_residual_entropy_bits {
            result = alt;
        }
    }
    Ok(result)
}

/// A drop compared by `total_cmp`, for the heap.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Score(f64);

impl Eq for Score {}

impl PartialOrd for Score {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Score {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hmm::{posterior_chain, Evidence, Hmm};
    use rand::SeedableRng;

    /// Periodic under a cost budget: what it returns fits and one more evenly spaced image does
    /// not; with equal sizes the count is the largest that fits (oracle: every count tried).
    #[test]
    fn periodic_cost_budget_is_a_fitting_boundary() {
        let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for case in 0..200 {
            let t_len = rng.gen_range(1..80);
            let symbols: Vec<usize> = (0..t_len).map(|_| rng.gen_range(0..2)).collect();
            let chain =
                posterior_chain(&hmm, &Evidence::from_symbols(&hmm, &symbols).unwrap()).unwrap();
            let equal = case % 2 == 0;
            let costs: Vec<u64> =
                (0..t_len).map(|_| if equal { 7 } else { rng.gen_range(1..20) }).collect();
            let budget = rng.gen_range(0..costs.iter().sum::<u64>() + 5);
            let must = if case % 3 == 0 && costs[0] <= budget { vec![0] } else { vec![] };
            let cons = Constraints { must: must.clone(), must_not: vec![] };
            let b = Budget::Cost { costs: costs.clone(), budget };
            let got = periodic(&chain, &b, &cons).unwrap().selected;
            let cost = |s: &[usize]| s.iter().map(|&t| costs[t]).sum::<u64>();
            assert!(cost(&got) <= budget, "case {case}");
            let prob = Problem::new(chain.known(), &b, &cons).unwrap();
            let free = free_candidates(&prob);
            let m = got.len() - must.len();
            let with = |m: usize| {
                let mut s = must.clone();
                s.extend(evenly_spaced(t_len, &free, m));
                s
            };
            let mut sorted = with(m);
            sorted.sort_unstable();
            assert_eq!(sorted, got, "case {case}");
            if m < free.len() {
                assert!(cost(&with(m + 1)) > budget, "case {case}: m + 1 fit");
            }
            if equal {
                let largest = (0..=free.len()).rev().find(|&m| cost(&with(m)) <= budget).unwrap();
                assert_eq!(m, largest, "case {case}");
            }
        }
    }
}
