//! The knapsack step of the banded route under a cost budget: many small, independent changes of
//! a subset, chosen together by an exact multiple-choice knapsack DP so that their size changes
//! use the unspent budget at the least rise of the bound (design note `large-traverses.md`,
//! "Spending the budget to the byte").

use super::super::segment_costs::SegmentCost;
use super::nodes::Nodes;

/// Windows whose options enter one knapsack: those with the cheapest options at the price.
/// Subset sums of a hundred size changes of tens of kB are dense at the byte, so more windows
/// add work, not reach.
pub(super) const KNAPSACK_WINDOWS: usize = 64;

/// Options kept per window (from its front of size change against bound change).
pub(super) const WINDOW_OPTIONS: usize = 8;

/// Most cells of the knapsack's offset axis. Offsets are kept to the byte while the range of
/// offsets fits; beyond it they are counted in coarser units, rounded up (never infeasible).
pub(super) const KNAPSACK_CELLS: usize = 1 << 18;

/// Most cells per group of the knapsack: a few groups (a short traverse) get a coarser axis
/// rather than [`KNAPSACK_CELLS`] each.
pub(super) const GROUP_CELLS: usize = 4096;

/// Most size decrease the knapsack's offsets cover below zero, in units of the largest size
/// change of one option; lower offsets are held at the bottom (rounded up, never infeasible).
pub(super) const FREED_SPANS: u128 = 2;

/// Widest window, in nodes, whose pairs of images are tried (`O(width^2)` options); wider
/// windows (sparse budgets) get the removal and the single positions only.
pub(super) const PAIR_WIDTH: usize = 96;

/// Rounds of [`knapsack_moves`]: each round alternates which selected images are free to
/// change, and the rounds stop early when one gains nothing.
pub(super) const KNAPSACK_ROUNDS: usize = 8;

/// One way to rewrite a window: its size change, bound change and images.
#[derive(Clone, Copy, Debug)]
struct Opt {
    dc: i128,
    db: f64,
    /// Priced change `db + lam dc`, by which windows and options are ranked.
    rho: f64,
    /// The window's new images (nodes; `0` = none).
    m: [usize; 2],
}

/// Rewrites a feasible subset (ascending images) under a cost budget by rounds of
/// multiple-choice knapsacks, on any segment costs. In a round every other selected image
/// that is not required (`parity` alternating by round) is the middle `n` of a window
/// `(l, n, r)` between its fixed neighbours; the windows share no segment, so their bound
/// changes add up. A window may be left alone, lose `n`, move it to any candidate between `l`
/// and `r`, or hold any two candidates there instead (a window at most [`PAIR_WIDTH`] wide).
/// Options whose priced change `db + lam dc` is at least `limit` are dropped (at a price
/// `lam` where the subset is a priced minimiser no set of changes with a larger one can bring
/// the bound within `limit` of the Lagrangian bound); each window keeps the front of size change
/// against bound change, at most [`WINDOW_OPTIONS`], and the [`KNAPSACK_WINDOWS`] windows with
/// the smallest priced changes enter an exact DP over the total size change (in bytes, or a
/// coarser unit rounded up when the range exceeds [`KNAPSACK_CELLS`]): the least total bound
/// change whose size change fits the unspent budget. The subset stays feasible and ascending, its
/// required images stay, and its bound never rises.
///
/// `O(k P + G C W)` per round: `k` selected images, `P <= PAIR_WIDTH^2` options per window,
/// `G` windows of `W` options over `C` cells; `O(G C)` memory for the back-pointers.
pub(super) fn knapsack_moves(
    costs: &impl SegmentCost,
    nodes: &Nodes,
    lam: f64,
    limit: f64,
    sel: &mut Vec<usize>,
) {
    let end = nodes.prob.t_len + 1;
    let budget = nodes.budget;
    let mut quiet = 0;
    for round in 0..KNAPSACK_ROUNDS {
        let spent: u128 = sel.iter().map(|&x| nodes.unit[x + 1]).sum();
        let Some(unspent) = budget.checked_sub(spent) else { return };
        let mut path = Vec::with_capacity(sel.len() + 2);
        path.push(0);
        path.extend(sel.iter().map(|&x| x + 1));
        path.push(end);
        // Windows (index of the middle in `path`, options), cheapest first.
        let mut windows: Vec<(f64, usize, Vec<Opt>)> = Vec::new();
        let mut opts = Vec::new();
        for p in (1 + round % 2..path.len() - 1).step_by(2) {
            let (l, n, r) = (path[p - 1], path[p], path[p + 1]);
            if nodes.forced[n] {
                continue;
            }
            window_options(costs, nodes, lam, limit, (l, n, r), &mut opts);
            if let Some(best) = opts.iter().map(|o| o.rho).min_by(f64::total_cmp) {
                windows.push((best, p, opts.clone()));
            }
        }
        windows.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        windows.truncate(KNAPSACK_WINDOWS);
        // Traverse order, so that the DP (and its ties) do not depend on the ranking's ties.
        windows.sort_by_key(|w| w.1);
        let groups: Vec<&[Opt]> = windows.iter().map(|w| w.2.as_slice()).collect();
        let Some(choice) = solve(&groups, unspent) else {
            quiet += 1;
            if quiet == 2 {
                return;
            }
            continue;
        };
        quiet = 0;
        let mut gone = vec![false; path.len()];
        let mut added = Vec::new();
        for (w, c) in windows.iter().zip(choice) {
            if let Some(c) = c {
                let o = w.2[c];
                gone[w.1] = true;
                added.extend(o.m.iter().filter(|&&m| m > 0).map(|&m| m - 1));
            }
        }
        let mut next: Vec<usize> =
            (1..path.len() - 1).filter(|&p| !gone[p]).map(|p| path[p] - 1).collect();
        next.extend(added);
        next.sort_unstable();
        *sel = next;
    }
}

/// The options of window `(l, n, r)`: its front of size change against bound change among
/// those with priced change below `limit`, at most [`WINDOW_OPTIONS`] (the cheapest by priced
/// change). `O(width^2)` for a window at most [`PAIR_WIDTH`] wide, `O(width)` otherwise.
fn window_options(
    costs: &impl SegmentCost,
    nodes: &Nodes,
    lam: f64,
    limit: f64,
    (l, n, r): (usize, usize, usize),
    out: &mut Vec<Opt>,
) {
    out.clear();
    let now = costs.node_cost(l, n) + costs.node_cost(n, r);
    let size = |m: usize| nodes.unit[m] as i128;
    let base = size(n);
    let mut push = |db: f64, dc: i128, m: [usize; 2]| {
        let rho = db + lam * dc as f64;
        if rho < limit && (dc != 0 || db < 0.0) {
            out.push(Opt { dc, db, rho, m });
        }
    };
    push(costs.node_cost(l, r) - now, -base, [0, 0]);
    let pairs = r - l <= PAIR_WIDTH;
    for m1 in (l + 1..r).filter(|&m| nodes.cand[m]) {
        let left = costs.node_cost(l, m1);
        if m1 != n {
            push(left + costs.node_cost(m1, r) - now, size(m1) - base, [m1, 0]);
        }
        if pairs {
            for m2 in (m1 + 1..r).filter(|&m| nodes.cand[m]) {
                let db = left + costs.node_cost(m1, m2) + costs.node_cost(m2, r) - now;
                push(db, size(m1) + size(m2) - base, [m1, m2]);
            }
        }
    }
    // The front: by size change, each option lowering the bound below every smaller one.
    out.sort_by(|a, b| a.dc.cmp(&b.dc).then(a.db.total_cmp(&b.db)));
    let mut best = f64::INFINITY;
    out.retain(|o| {
        let keep = o.db < best;
        best = best.min(o.db);
        keep
    });
    if out.len() > WINDOW_OPTIONS {
        out.sort_by(|a, b| a.rho.total_cmp(&b.rho).then(a.dc.cmp(&b.dc)));
        out.truncate(WINDOW_OPTIONS);
    }
}

/// The multiple-choice knapsack: one option (or none) per group, the least total bound change
/// with total size change at most `unspent`. Returns the choice per group, or `None` when no
/// choice lowers the bound by more than rounding.
///
/// Offsets run over `[-D, unspent + D]`, `D` = the options' total size decrease, at most
/// [`FREED_SPANS`] times the largest size change of one option, in units of `q` bytes (1 while
/// the range fits [`KNAPSACK_CELLS`], or [`GROUP_CELLS`] per group when fewer), each option's
/// change rounded up to a whole unit; the answer is the best offset up to `unspent`. An offset
/// below `-D` is kept at `-D` (its true offset is lower), one above `unspent + D` is dropped
/// (later options cannot bring it back within the budget when `D` is the whole decrease): every
/// choice the DP takes as fitting fits in bytes, and the DP is exact when the decrease is at
/// most `D` and `q = 1`. `O(G C W)` time, `O(G C)` memory.
fn solve(groups: &[&[Opt]], unspent: u128) -> Option<Vec<Option<usize>>> {
    let span = groups.iter().flat_map(|g| g.iter()).map(|o| o.dc.unsigned_abs()).max()?;
    let freed: u128 =
        groups.iter().map(|g| g.iter().map(|o| (-o.dc).max(0) as u128).max().unwrap_or(0)).sum();
    let down = freed.min(span.saturating_mul(FREED_SPANS));
    let range = down.saturating_mul(2).saturating_add(unspent);
    let most = KNAPSACK_CELLS.min(GROUP_CELLS * groups.len()) as u128;
    let q = range.div_ceil(most - 1).max(1);
    let low = down.div_ceil(q) as usize; // cell of offset 0
    let top = low + (unspent / q) as usize; // cell of offset `unspent`
    let cells = top + down.div_ceil(q) as usize + 1;
    let unit = |dc: i128| -> isize {
        // ceil(dc / q) for either sign.
        let q = q as i128;
        (if dc >= 0 { (dc + q - 1) / q } else { -((-dc) / q) }) as isize
    };
    let mut cur = vec![f64::INFINITY; cells];
    let mut next = cur.clone();
    cur[low] = 0.0;
    let mut back = vec![u8::MAX; groups.len() * cells];
    // Where the bottom cell of each group came from, when an option took it there from below.
    let mut floor_from = vec![usize::MAX; groups.len()];
    for (g, opts) in groups.iter().enumerate() {
        next.copy_from_slice(&cur);
        let row = &mut back[g * cells..(g + 1) * cells];
        for (k, o) in opts.iter().enumerate() {
            let d = unit(o.dc);
            if d >= 0 {
                let d = (d as usize).min(cells);
                for (i, j) in (0..cells - d).zip(d..cells) {
                    let v = cur[i] + o.db;
                    if v < next[j] {
                        next[j] = v;
                        row[j] = k as u8;
                    }
                }
            } else {
                let d = ((-d) as usize).min(cells - 1);
                // Cells 0..=d land at or below the bottom: the best of them is kept there.
                let (arg, val) = cur[..=d]
                    .iter()
                    .enumerate()
                    .min_by(|a, b| a.1.total_cmp(b.1).then(a.0.cmp(&b.0)))
                    .map(|(i, &v)| (i, v))
                    .unwrap_or((0, f64::INFINITY));
                if val + o.db < next[0] {
                    next[0] = val + o.db;
                    row[0] = k as u8;
                    floor_from[g] = arg;
                }
                for (i, j) in (d + 1..cells).zip(1..cells) {
                    let v = cur[i] + o.db;
                    if v < next[j] {
                        next[j] = v;
                        row[j] = k as u8;
                    }
                }
            }
        }
        if row[0] == u8::MAX || unit(opts[row[0] as usize].dc) >= 0 {
            floor_from[g] = usize::MAX;
        }
        std::mem::swap(&mut cur, &mut next);
    }
    let (mut cell, &best) =
        cur[..=top].iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1).then(a.0.cmp(&b.0)))?;
    let scale: f64 = groups.iter().flat_map(|g| g.iter()).map(|o| o.db.abs()).sum();
    if best >= -super::local_search::MIN_RELATIVE_GAIN * scale.max(1.0) {
        return None;
    }
    let mut choice = vec![None; groups.len()];
    for g in (0..groups.len()).rev() {
        let k = back[g * cells + cell];
        if k != u8::MAX {
            choice[g] = Some(k as usize);
            cell = if cell == 0 && floor_from[g] != usize::MAX {
                floor_from[g]
            } else {
                (cell as isize - unit(groups[g][k as usize].dc)) as usize
            };
        }
    }
    Some(choice)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hmm::Hmm;
    use crate::select::banded::bounds::BandedBounds;
    use crate::select::problem::Problem;
    use crate::select::{Budget, Constraints};
    use rand::{Rng, SeedableRng};

    /// Every choice of one option or none per group, by enumeration: the least total bound
    /// change whose size change fits.
    fn brute(groups: &[Vec<Opt>], unspent: i128) -> f64 {
        let mut best = 0.0f64;
        let mut idx = vec![0usize; groups.len()];
        loop {
            let (mut dc, mut db) = (0i128, 0.0);
            for (g, &i) in groups.iter().zip(&idx) {
                if i > 0 {
                    dc += g[i - 1].dc;
                    db += g[i - 1].db;
                }
            }
            if dc <= unspent {
                best = best.min(db);
            }
            let mut g = 0;
            while g < groups.len() && idx[g] == groups[g].len() {
                idx[g] = 0;
                g += 1;
            }
            if g == groups.len() {
                return best;
            }
            idx[g] += 1;
        }
    }

    /// The DP finds the enumerated optimum when offsets fit the cells (to the byte), and a
    /// feasible choice no better than it when they are counted in coarser units.
    #[test]
    fn the_knapsack_matches_enumeration() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        let mut exact_hits = 0;
        for case in 0..300 {
            let scale: i128 = if case % 3 == 2 { 1_000_000 } else { 1 };
            let groups: Vec<Vec<Opt>> = (0..rng.gen_range(1..6))
                .map(|_| {
                    (0..rng.gen_range(1..4))
                        .map(|_| Opt {
                            dc: rng.gen_range(-20i128..=20) * scale + rng.gen_range(0..scale),
                            db: rng.gen_range(-1.0..1.0),
                            rho: 0.0,
                            m: [0, 0],
                        })
                        .collect()
                })
                .collect();
            let unspent = rng.gen_range(0..30u128) * scale as u128;
            let want = brute(&groups, unspent as i128);
            let refs: Vec<&[Opt]> = groups.iter().map(|g| g.as_slice()).collect();
            match solve(&refs, unspent) {
                None => assert!(want > -1e-9, "case {case}: missed {want}"),
                Some(choice) => {
                    let picked = groups.iter().zip(&choice).filter_map(|(g, c)| c.map(|c| g[c]));
                    let (dc, db) = picked.fold((0i128, 0.0), |a, o| (a.0 + o.dc, a.1 + o.db));
                    assert!(dc <= unspent as i128, "case {case}: {dc} > {unspent}");
                    assert!(db >= want - 1e-12 && db < 0.0, "case {case}: {db} vs {want}");
                    let span = groups.iter().flatten().map(|o| o.dc.abs()).max().unwrap();
                    let freed: i128 = groups
                        .iter()
                        .map(|g| g.iter().map(|o| (-o.dc).max(0)).max().unwrap())
                        .sum();
                    if scale == 1 && freed <= 2 * span {
                        assert!((db - want).abs() < 1e-12, "case {case}: {db} vs {want}");
                        exact_hits += 1;
                    }
                }
            }
        }
        assert!(exact_hits > 100, "only {exact_hits} exact cases lowered the bound");
    }

    /// On random chains with sizes in bytes, the rounds keep a subset feasible, ascending, with
    /// its required image and without the excluded one, never raise its bound, and from a
    /// greedy start that leaves bytes unspent usually lower it.
    #[test]
    fn knapsack_rounds_only_improve_feasible_subsets() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(22);
        let mut lowered = 0;
        for case in 0..40 {
            let hmm = Hmm::symmetric(2 + case % 2, 0.95, 0.8).unwrap();
            let t_len = rng.gen_range(20..400);
            let chain = super::super::random_chain(&hmm, &mut rng, t_len);
            let costs: Vec<u64> = (0..t_len).map(|_| rng.gen_range(10_000..60_000)).collect();
            let b: u64 = costs.iter().sum::<u64>() / 8;
            let budget = Budget::Cost { costs: costs.clone(), budget: b };
            let (must, must_not) = (t_len / 2, t_len / 3);
            let cons = Constraints { must: vec![must], must_not: vec![must_not] };
            let prob = Problem::new(chain.known(), &budget, &cons).unwrap();
            let nodes = Nodes::new(&prob);
            let bounds = BandedBounds::compute(&chain, 1 + case % 6);
            let mut sel = super::super::spaced_start(&costs, b, 7, must, Some(must_not));
            let before = bounds.subset_bound(&sel);
            knapsack_moves(&bounds, &nodes, 1e-5, f64::INFINITY, &mut sel);
            let after = bounds.subset_bound(&sel);
            assert!(after <= before + 1e-12, "case {case}: {before} -> {after}");
            assert!(prob.fits(&budget, &sel), "case {case}");
            assert!(sel.windows(2).all(|w| w[0] < w[1]), "case {case}");
            assert!(sel.contains(&must) && !sel.contains(&must_not), "case {case}");
            lowered += usize::from(after < before - 1e-9);
        }
        assert!(lowered > 30, "only {lowered} of 40 lowered");
    }
}
