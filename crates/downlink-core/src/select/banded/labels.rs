//! The exact bound under a cost budget, by label setting: `min { bound(S) : cost(S) <= B }`
//! over all subsets, with labels pruned by the Lagrangian completion bound (design note
//! `large-traverses.md`, "Closing the price gap").

use super::super::segment_costs::SegmentCost;
use super::nodes::Nodes;

/// Most successor evaluations, summed over the nodes (`sum (f(n) - n)`, `f(n)` the next required
/// node or the end): the label setting is tried only below it, on traverses of up to about
/// 28,000 images (`T^2 / 2` evaluations with no required image, a few seconds).
pub(super) const LABEL_WORK: u128 = 400_000_000;

/// Bytes per label created, as [`least_bound`] counts them against its memory: a pending
/// label (24 bytes) and its kept copy with its node (32).
pub(super) const LABEL_BYTES: u64 = 56;

/// One label: a partial subset ending at a node.
#[derive(Clone, Copy)]
struct Label {
    /// Size of its images (at most the budget, so within `u64`).
    cost: u64,
    /// Its bound so far.
    value: f64,
    /// Its parent in the arena (`u32::MAX` for the start).
    parent: u32,
}

/// The least bound of a subset within the budget, `OPT_L = min { bound(S) : cost(S) <= B }`, as
/// a proven lower bound `OPT_L - delta` (`delta` covers rounding), and the subset attaining it
/// when its bound is below `ub`; `None` when the search exceeds [`LABEL_WORK`] or would create
/// more than `max_labels` labels (`memory / LABEL_BYTES` for a memory allowance).
///
/// `ub` must be the bound of a subset within the budget (so `OPT_L <= ub`), and `lam >= 0`.
///
/// # Method
/// Labels `(node n, cost c, value b)` are partial subsets ending at `n`, created in node order
/// (every segment runs forward, so a node's labels are complete when it is reached). With the
/// backward priced values `g(n) = min over completions from n of (their bound + lam x their
/// size)`, any completion within the remaining budget `B - c` has bound at least
/// `g(n) - lam (B - c)`, so `key = b + lam c + g(n) - lam B` bounds every subset through the
/// label; a label with `key >= ub` is dropped (its subsets are no better than `ub`), and one with
/// both a larger cost and a larger value than another at its node is dominated. Extending a label
/// from `n` to `m` adds `s(n, m) = bound(n, m) + lam size(m) + g(m) - g(n) >= 0` to its key, so
/// each node scans its successors once, sorted by `s`, and each label stops at the first that
/// its slack `ub - key` does not cover. What is left at the end node is `OPT_L` when below `ub`;
/// otherwise `OPT_L >= ub`, and `OPT_L = ub`.
///
/// # Complexity
/// `O(sum (f(n) - n))` for `g` and the successor lists (at most [`LABEL_WORK`]), plus
/// `O(N log N)` for `N` labels (at most `max_labels`); `O(T + N)` memory.
pub(super) fn least_bound(
    costs: &impl SegmentCost,
    nodes: &Nodes,
    lam: f64,
    ub: f64,
    max_labels: usize,
) -> Option<(f64, Option<Vec<usize>>)> {
    let end = nodes.prob.t_len + 1;
    let budget = nodes.budget;
    // Parents are `u32` indices into the kept labels.
    let max_labels = max_labels.min(u32::MAX as usize - 1);
    let usable = |m: usize| m == end || nodes.cand[m];
    // The next required node after each node (or the end): no segment jumps over it.
    let mut next_forced = vec![end; end + 1];
    for n in (0..end).rev() {
        next_forced[n] =
            if nodes.forced[n + 1] && n + 1 < end { n + 1 } else { next_forced[n + 1] };
    }
    let work: u128 =
        (0..end).filter(|&n| n == 0 || nodes.cand[n]).map(|n| (next_forced[n] - n) as u128).sum();
    if work > LABEL_WORK {
        return None;
    }
    // Rounding: sums of at most T + 1 segment values, each within an ulp or so.
    let delta = 4.0 * (end + 1) as f64 * f64::EPSILON * ub.abs().max(1.0);
    let cut = ub + delta;
    let mut g = vec![f64::INFINITY; end + 1];
    g[end] = 0.0;
    for n in (0..end).rev() {
        if n > 0 && !nodes.cand[n] {
            continue;
        }
        g[n] = (n + 1..=next_forced[n])
            .filter(|&m| usable(m) && g[m] < f64::INFINITY)
            .map(|m| costs.node_cost(n, m) + lam * nodes.unit[m] as f64 + g[m])
            .fold(f64::INFINITY, f64::min);
    }
    let b_price = lam * budget as f64;
    let key = |n: usize, l: &Label| l.value + lam * l.cost as f64 + g[n] - b_price;
    let mut pending: Vec<Vec<Label>> = vec![Vec::new(); end + 1];
    pending[0].push(Label { cost: 0, value: 0.0, parent: u32::MAX });
    let mut arena: Vec<(usize, Label)> = Vec::new();
    let mut created = 1usize;
    let mut succ: Vec<(f64, usize)> = Vec::new();
    let mut best_end: Option<(f64, usize)> = None;
    for n in 0..=end {
        let mut here = std::mem::take(&mut pending[n]);
        if here.is_empty() {
            continue;
        }
        here.sort_by(|a, b| a.cost.cmp(&b.cost).then(a.value.total_cmp(&b.value)));
        let mut least = f64::INFINITY;
        here.retain(|l| {
            let keep = l.value < least && key(n, l) < cut;
            least = least.min(l.value);
            keep
        });
        if here.is_empty() {
            continue;
        }
        let first = arena.len();
        arena.extend(here.iter().map(|&l| (n, l)));
        if n == end {
            let (i, l) = here
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.value.total_cmp(&b.1.value))
                .expect("not empty");
            best_end = Some((l.value, first + i));
            break;
        }
        let widest = here.iter().map(|l| cut - key(n, l)).fold(f64::NEG_INFINITY, f64::max);
        succ.clear();
        for m in (n + 1..=next_forced[n]).filter(|&m| usable(m) && g[m] < f64::INFINITY) {
            let s = costs.node_cost(n, m) + lam * nodes.unit[m] as f64 + g[m] - g[n];
            if s < widest {
                succ.push((s, m));
            }
        }
        succ.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for (i, l) in here.iter().enumerate() {
            let slack = cut - key(n, l);
            for &(s, m) in &succ {
                if s >= slack {
                    break;
                }
                let cost = u128::from(l.cost) + nodes.unit[m];
                if cost > budget {
                    continue;
                }
                let cost = cost as u64; // at most the budget, a u64
                let value = l.value + costs.node_cost(n, m);
                pending[m].push(Label { cost, value, parent: (first + i) as u32 });
                created += 1;
            }
            if created > max_labels {
                return None;
            }
        }
    }
    let Some((value, mut at)) = best_end.filter(|b| b.0 < ub) else {
        return Some((ub - delta, None));
    };
    let mut images = Vec::new();
    while arena[at].1.parent != u32::MAX {
        at = arena[at].1.parent as usize;
        if arena[at].0 > 0 {
            images.push(arena[at].0 - 1);
        }
    }
    images.reverse();
    Some((value - delta, Some(images)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hmm::Hmm;
    use crate::select::banded::bounds::BandedBounds;
    use crate::select::problem::Problem;
    use crate::select::{expected_residual_entropy, optimal, Budget, Constraints, SegmentCosts};
    use rand::{Rng, SeedableRng};

    /// On the exact table the label setting finds the exact cost DP's optimum (value and a
    /// subset within the budget attaining it), with required and excluded images, from an upper
    /// bound above it; on a narrow band its value is a lower bound on that optimum; with the
    /// optimum itself as `ub` it returns no subset and the optimum as the bound.
    #[test]
    fn label_setting_finds_the_least_bound() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(31);
        for case in 0..40 {
            let d = 2 + case % 2;
            let hmm = Hmm::symmetric(d, 0.9, 0.8).unwrap();
            let t_len = rng.gen_range(4..60);
            let chain = super::super::random_chain(&hmm, &mut rng, t_len);
            let costs: Vec<u64> = (0..t_len).map(|_| rng.gen_range(1..9)).collect();
            let b = costs.iter().sum::<u64>() * rng.gen_range(1..5) / 10 + 8;
            let budget = Budget::Cost { costs: costs.clone(), budget: b };
            let cons = if case % 3 == 0 {
                Constraints { must: vec![t_len / 2], must_not: vec![t_len / 3] }
            } else {
                Constraints::default()
            };
            let exact = SegmentCosts::compute(&chain);
            let opt = optimal(&exact, &budget, &cons).unwrap().expected_residual_entropy_bits;
            let prob = Problem::new(chain.known(), &budget, &cons).unwrap();
            let nodes = Nodes::new(&prob);
            let lam = rng.gen_range(0.0..0.3);
            let ub = opt + 1.0;
            let (lb, path) = least_bound(&exact, &nodes, lam, ub, 1 << 20).unwrap();
            assert!((lb - opt).abs() < 1e-9, "case {case}: {lb} vs {opt}");
            let path = path.unwrap();
            assert!(prob.fits(&budget, &path), "case {case}");
            assert!(cons.must.iter().all(|m| path.contains(m)), "case {case}");
            assert!(cons.must_not.iter().all(|m| !path.contains(m)), "case {case}");
            let er = expected_residual_entropy(&chain, &path).unwrap();
            assert!((er - opt).abs() < 1e-9, "case {case}: {er} vs {opt}");
            let (at_opt, none) = least_bound(&exact, &nodes, lam, opt, 1 << 20).unwrap();
            assert!(none.is_none() && at_opt <= opt && at_opt > opt - 1e-9, "case {case}");
            let band = BandedBounds::compute(&chain, 1 + case % 3);
            let (narrow, _) = least_bound(&band, &nodes, lam, ub, 1 << 20).unwrap();
            assert!(narrow <= opt + 1e-12, "case {case}: {narrow} above {opt}");
        }
    }
}
