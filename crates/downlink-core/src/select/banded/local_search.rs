//! Local search under a cost budget: shifts of one image between its neighbours and exchanges
//! of one image for another, on any segment costs ([`SegmentCost`]).

use super::super::segment_costs::SegmentCost;
use super::nodes::Nodes;

/// Most passes of [`shift_moves`]. A pass moves each image at most once, within its own gap, and
/// the passes stop as soon as one changes nothing; 16 bounds the work at `16 T` node visits when
/// they keep finding small gains.
pub(super) const SHIFT_PASSES: usize = 16;

/// Work budget of [`exchange_moves`]: at most `EXCHANGE_WORK / T` rounds (each round scans the
/// whole traverse, `O(T)`), so the search visits about `2e7` nodes whatever `T`.
pub(super) const EXCHANGE_WORK: usize = 20_000_000;

/// Fewest and most rounds of [`exchange_moves`], whatever [`EXCHANGE_WORK`] gives: a long
/// traverse still gets 16 rounds, and a short one stops after 1,000 (each round applies every
/// disjoint exchange it finds, so few rounds are usually needed).
pub(super) const EXCHANGE_ROUNDS: (usize, usize) = (16, 1_000);

/// Gaps whose best insertion [`Exchange::BestPerGap`] tries against every removal: the 32
/// largest gains. Enough to find a gap not adjacent to the removed image, few enough that a
/// round stays `O(T + k)`.
pub(super) const BEST_GAPS: usize = 32;

/// Smallest gain, relative to the value it improves (at least 1 bit), for which a move is
/// taken: below it the gain may be rounding, and taking it could cycle.
pub(super) const MIN_RELATIVE_GAIN: f64 = 1e-12;

/// Local improvement of a feasible subset (ascending images) under a cost budget, on the
/// bounds: each image not required in turn moves to the candidate between its two neighbours
/// that lowers `bound(l, n) + bound(n, r)` most while the budget still holds; passes repeat
/// until one changes nothing (at most [`SHIFT_PASSES`]). The subset stays feasible and ascending, and its
/// bound never rises. `O(T)` per pass (each gap between neighbours is scanned twice).
pub(super) fn shift_moves(costs: &impl SegmentCost, nodes: &Nodes, sel: &mut [usize]) {
    let end = nodes.prob.t_len + 1;
    let budget = nodes.budget;
    let mut spent: u128 = sel.iter().map(|&x| nodes.unit[x + 1]).sum();
    for _ in 0..SHIFT_PASSES {
        let mut changed = false;
        for i in 0..sel.len() {
            let n = sel[i] + 1;
            if nodes.forced[n] {
                continue;
            }
            let l = if i == 0 { 0 } else { sel[i - 1] + 1 };
            let r = if i + 1 == sel.len() { end } else { sel[i + 1] + 1 };
            let rest = spent - nodes.unit[n];
            let current = costs.node_cost(l, n) + costs.node_cost(n, r);
            let mut best = (current, n);
            for m in l + 1..r {
                if m == n || !nodes.cand[m] || nodes.unit[m] > budget - rest {
                    continue;
                }
                let v = costs.node_cost(l, m) + costs.node_cost(m, r);
                if v < best.0 {
                    best = (v, m);
                }
            }
            // Moves that gain less than rounding are not taken (no cycling).
            if best.1 != n && best.0 < current - MIN_RELATIVE_GAIN * current.abs().max(1.0) {
                sel[i] = best.1 - 1;
                spent = rest + nodes.unit[best.1];
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
}

/// Exchanges on the bounds under a cost budget: one image (not required) out of its place and
/// one candidate into a gap elsewhere, when the bound the second saves exceeds what removing
/// the first costs and the budget still holds. Each round applies the best exchanges found that
/// touch disjoint gaps (so their gains add up), and the rounds repeat until none gains (at most
/// [`EXCHANGE_WORK`]` / T` rounds, clamped to [`EXCHANGE_ROUNDS`]). Two searches, which end in
/// different local optima: [`Exchange::Pareto`] sets every removal
/// against the best insertion that fits its room, from each gap's gain-size Pareto front (so a
/// small image can replace a small one anywhere); [`Exchange::BestPerGap`] only each gap's
/// best insertion, of the [`BEST_GAPS`] best gaps, against every removal. The subset stays feasible and
/// ascending and its bound never rises. `O(T + (F + k) log F)` per round, `F <= T` the
/// insertions kept.
pub(super) fn exchange_moves(
    costs: &impl SegmentCost,
    nodes: &Nodes,
    sel: &mut Vec<usize>,
    how: Exchange,
) {
    let t_len = nodes.prob.t_len;
    let end = t_len + 1;
    let budget = nodes.budget;
    let rounds = (EXCHANGE_WORK / t_len.max(1)).clamp(EXCHANGE_ROUNDS.0, EXCHANGE_ROUNDS.1);
    for _ in 0..rounds {
        let spent: u128 = sel.iter().map(|&x| nodes.unit[x + 1]).sum();
        let mut path = Vec::with_capacity(sel.len() + 2);
        path.push(0);
        path.extend(sel.iter().map(|&x| x + 1));
        path.push(end);
        // The largest size an insertion can have: the unspent budget plus the largest size of
        // an image that may go out.
        let out_max = sel.iter().filter(|&&x| !nodes.forced[x + 1]).map(|&x| nodes.unit[x + 1]);
        let cap = (budget - spent).saturating_add(out_max.max().unwrap_or(0));
        // Insertions (gain, size, node, gap), largest gain first.
        let mut ins: Vec<(f64, u128, usize, usize)> = Vec::new();
        let mut gap_ins: Vec<(u128, f64, usize)> = Vec::new();
        for (g, w) in path.windows(2).enumerate() {
            let (p, q) = (w[0], w[1]);
            let whole = costs.node_cost(p, q);
            gap_ins.clear();
            for m in p + 1..q {
                if nodes.cand[m] && nodes.unit[m] <= cap {
                    let gain = whole - costs.node_cost(p, m) - costs.node_cost(m, q);
                    if gain > 0.0 {
                        gap_ins.push((nodes.unit[m], gain, m));
                    }
                }
            }
            match how {
                Exchange::Pareto => {
                    gap_ins.sort_by(|a, b| a.0.cmp(&b.0).then(b.1.total_cmp(&a.1)));
                    let mut best_gain = f64::NEG_INFINITY;
                    for &(size, gain, m) in &gap_ins {
                        if gain > best_gain {
                            best_gain = gain;
                            ins.push((gain, size, m, g));
                        }
                    }
                }
                Exchange::BestPerGap => {
                    let best = gap_ins.iter().fold(None, |b: Option<&(u128, f64, usize)>, e| {
                        if b.is_none_or(|b| e.1 > b.1) {
                            Some(e)
                        } else {
                            b
                        }
                    });
                    if let Some(&(size, gain, m)) = best {
                        ins.push((gain, size, m, g));
                    }
                }
            }
        }
        // What taking each image out costs: (loss, index in `sel`).
        let mut outs: Vec<(f64, usize)> = (0..sel.len())
            .filter(|&i| !nodes.forced[path[i + 1]])
            .map(|i| {
                let (p, n, q) = (path[i], path[i + 1], path[i + 2]);
                let loss = costs.node_cost(p, q) - costs.node_cost(p, n) - costs.node_cost(n, q);
                (loss, i)
            })
            .collect();
        // Exchanges that gain more than rounding: (net gain, out index, in node, in gap).
        let eps = MIN_RELATIVE_GAIN * costs.path_value(sel).abs().max(1.0);
        let mut found: Vec<(f64, usize, usize, usize)> = Vec::new();
        let mut consider = |gain: f64, loss: f64, i: usize, m: usize, g: usize| {
            if gain - loss > eps {
                found.push((gain - loss, i, m, g));
            }
        };
        match how {
            Exchange::Pareto => {
                // Every removal against the best insertion of size <= its room: the insertions
                // sorted by size, with the three best of distinct gaps among each prefix (one
                // of them is not adjacent to the removed image). O((F + k) log F).
                ins.sort_by_key(|e| e.1);
                let mut top: Vec<[Option<(f64, usize, usize)>; 3]> = Vec::with_capacity(ins.len());
                let mut cur: [Option<(f64, usize, usize)>; 3] = [None; 3];
                for &(gain, _, m, g) in &ins {
                    if let Some(k) = cur.iter().position(|c| c.is_some_and(|c| c.2 == g)) {
                        if cur[k].is_some_and(|c| gain > c.0) {
                            cur[k] = Some((gain, m, g));
                        }
                    } else if cur[2].is_none_or(|c| gain > c.0) {
                        cur[2] = Some((gain, m, g));
                    }
                    let key =
                        |c: &Option<(f64, usize, usize)>| c.map_or(f64::NEG_INFINITY, |c| c.0);
                    cur.sort_by(|a, b| key(b).total_cmp(&key(a)));
                    top.push(cur);
                }
                for &(loss, i) in &outs {
                    let room = budget - spent + nodes.unit[path[i + 1]];
                    let n_fit = ins.partition_point(|e| e.1 <= room);
                    if n_fit == 0 {
                        continue;
                    }
                    // Gaps g = i and g = i + 1 touch image i: a move within them is a shift.
                    let pick = top[n_fit - 1].iter().flatten().find(|c| c.2 != i && c.2 != i + 1);
                    if let Some(&(gain, m, g)) = pick {
                        consider(gain, loss, i, m, g);
                    }
                }
            }
            Exchange::BestPerGap => {
                ins.sort_by(|a, b| b.0.total_cmp(&a.0));
                ins.truncate(BEST_GAPS);
                outs.sort_by(|a, b| a.0.total_cmp(&b.0));
                for &(loss, i) in &outs {
                    let room = budget - spent + nodes.unit[path[i + 1]];
                    for &(gain, size, m, g) in &ins {
                        if gain <= loss {
                            break;
                        }
                        if size <= room && g != i && g != i + 1 {
                            consider(gain, loss, i, m, g);
                            break;
                        }
                    }
                }
            }
        }
        if found.is_empty() {
            break;
        }
        // Apply the best exchanges that touch disjoint gaps (removing image i merges gaps i and
        // i + 1; inserting splits gap g), so that their gains add up, while the budget holds.
        found.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut touched = vec![false; path.len() - 1];
        let mut out = vec![false; sel.len()];
        let mut added = Vec::new();
        let mut spent = spent;
        for &(_, i, m, g) in &found {
            let (size_out, size_in) = (nodes.unit[path[i + 1]], nodes.unit[m]);
            if touched[i] || touched[i + 1] || touched[g] || spent - size_out + size_in > budget {
                continue;
            }
            touched[i] = true;
            touched[i + 1] = true;
            touched[g] = true;
            out[i] = true;
            added.push(m - 1);
            spent = spent - size_out + size_in;
        }
        let mut next: Vec<usize> =
            sel.iter().zip(&out).filter(|(_, &o)| !o).map(|(&x, _)| x).collect();
        next.extend(added);
        next.sort_unstable();
        *sel = next;
    }
}

/// The two searches of [`exchange_moves`].
#[derive(Clone, Copy)]
pub(super) enum Exchange {
    Pareto,
    BestPerGap,
}
#[cfg(test)]
mod tests {
    use super::*;
    use crate::hmm::Hmm;
    use crate::select::banded::bounds::BandedBounds;
    use crate::select::problem::Problem;
    use crate::select::{expected_residual_entropy, Budget, Constraints, SegmentCosts};
    use rand::{Rng, SeedableRng};

    /// The same moves on the exact table ([`SegmentCosts`], the other [`SegmentCost`]): the
    /// subset stays feasible with its required image, and its exact `ER` never rises (the
    /// table's path value is the `ER` that `expected_residual_entropy` computes).
    #[test]
    fn local_moves_on_the_exact_table_lower_the_exact_er() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let mut lowered = 0;
        for case in 0..30 {
            let hmm = Hmm::symmetric(2 + case % 2, 0.9, 0.8).unwrap();
            let t_len = rng.gen_range(6..120);
            let chain = super::super::random_chain(&hmm, &mut rng, t_len);
            let costs: Vec<u64> = (0..t_len).map(|_| rng.gen_range(1..6)).collect();
            let budget = Budget::Cost { costs: costs.clone(), budget: t_len as u64 };
            let cons = Constraints { must: vec![t_len / 2], must_not: vec![] };
            let prob = Problem::new(chain.known(), &budget, &cons).unwrap();
            let nodes = Nodes::new(&prob);
            let exact = SegmentCosts::compute(&chain);
            let mut sel = super::super::spaced_start(&costs, t_len as u64, 4, t_len / 2, None);
            let before = expected_residual_entropy(&chain, &sel).unwrap();
            shift_moves(&exact, &nodes, &mut sel);
            let how = if case % 2 == 0 { Exchange::Pareto } else { Exchange::BestPerGap };
            exchange_moves(&exact, &nodes, &mut sel, how);
            let after = expected_residual_entropy(&chain, &sel).unwrap();
            assert!((exact.path_value(&sel) - after).abs() < 1e-9, "case {case}");
            assert!(after <= before + 1e-9, "case {case}: {before} -> {after}");
            assert!(prob.fits(&budget, &sel) && sel.contains(&(t_len / 2)), "case {case}");
            lowered += usize::from(after < before - 1e-9);
        }
        assert!(lowered > 15, "only {lowered} of 30 lowered");
    }

    /// `shift_moves` and both exchange searches keep a subset feasible, ascending, free of excluded
    /// images and with its required ones, and never raise its bound; on random chains from an
    /// evenly spaced start they usually lower it.
    #[test]
    fn local_moves_only_improve_feasible_subsets() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut lowered = 0;
        for case in 0..60 {
            let hmm = Hmm::symmetric(2 + case % 3, 0.9, 0.75).unwrap();
            let t_len = rng.gen_range(5..300);
            let chain = super::super::random_chain(&hmm, &mut rng, t_len);
            let costs: Vec<u64> = (0..t_len).map(|_| rng.gen_range(1..9)).collect();
            let budget = Budget::Cost { costs: costs.clone(), budget: 4 * t_len as u64 / 3 };
            let must = vec![t_len / 2];
            let must_not = vec![t_len / 3];
            let cons = Constraints { must: must.clone(), must_not: must_not.clone() };
            let prob = Problem::new(chain.known(), &budget, &cons).unwrap();
            let nodes = Nodes::new(&prob);
            let bounds = BandedBounds::compute(&chain, 1 + case % 5);
            // A feasible start: the required image, then every third free image while it fits.
            let mut sel = super::super::spaced_start(
                &costs,
                4 * t_len as u64 / 3,
                3,
                must[0],
                Some(must_not[0]),
            );
            let before = bounds.subset_bound(&sel);
            match case % 3 {
                0 => shift_moves(&bounds, &nodes, &mut sel),
                1 => exchange_moves(&bounds, &nodes, &mut sel, Exchange::Pareto),
                _ => exchange_moves(&bounds, &nodes, &mut sel, Exchange::BestPerGap),
            }
            let after = bounds.subset_bound(&sel);
            assert!(after <= before + 1e-12, "case {case}: {before} -> {after}");
            assert!(prob.fits(&budget, &sel), "case {case}");
            assert!(sel.windows(2).all(|w| w[0] < w[1]), "case {case}");
            assert!(sel.contains(&must[0]) && !sel.contains(&must_not[0]), "case {case}");
            lowered += usize::from(after < before - 1e-9);
        }
        assert!(lowered > 30, "only {lowered} of 60 lowered");
    }
}
