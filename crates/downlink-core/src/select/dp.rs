use super::problem::Problem;
use super::{Budget, Constraints, SegmentCosts, SelectError, Selection};

/// Largest table the cost-budget DP will allocate (cells of `(B + 1) x (T + 1)`).
const MAX_COST_CELLS: u128 = 60_000_000;

/// Bytes the exact route needs for `t_len` images and `budget`: the packed cost table
/// (`(T + 2)(T + 1) / 2` values) and the DP's tables (for a count budget `(k + 1)(T + 1)`
/// values and `k T` back-pointers; for a cost budget `(B + 1) T` of each after dividing by the
/// gcd of the costs).
///
/// ```
/// use downlink_core::select::{exact_memory_bytes, Budget};
/// // T = 10,000, k = 1,000: 400 MB of costs, 80 MB of values and 40 MB of back-pointers.
/// let bytes = exact_memory_bytes(10_000, &Budget::Count(1_000));
/// assert!(bytes > 520_000_000 && bytes < 521_000_000);
/// ```
pub fn exact_memory_bytes(t_len: usize, budget: &Budget) -> u64 {
    let t = t_len as u128;
    let table = 8 * (t + 2) * (t + 1) / 2;
    let dp = match budget {
        Budget::Count(k) => {
            let k = *k as u128;
            8 * (k + 1) * (t + 1) + 4 * k * t + 16 * (t + 2)
        }
        Budget::Cost { costs, budget } => {
            let g = costs.iter().copied().fold(0, gcd).max(1);
            let cells = (u128::from(budget / g) + 1) * (t + 1);
            12 * cells.min(MAX_COST_CELLS)
        }
    };
    u64::try_from(table + dp).unwrap_or(u64::MAX)
}

/// The exact optimum: the subset within `budget` that minimises `ER(S)`.
///
/// # Count budget
/// `W_j(b) = min_{a<b} W_{j-1}(a) + c(a, b)`, `W_0(-1) = 0`, answer `W_{k+1}(T)`: a shortest
/// path with `k + 1` edges from the virtual start to the virtual end. Since `c` is Monge
/// (`c(a,b) + c(a',b') <= c(a,b') + c(a',b)` for `a <= a' < b <= b'`, see the design note
/// `selection.md`), the leftmost argmin `opt_j(b)` is non-decreasing in `b` and in `j`
/// (the Knuth-Yao speed-up: Knuth 1971, Yao 1980), so cell `(j, b)` is searched only over
/// `opt_j(b-1) <= a <= opt_{j+1}(b)`. The cells are filled image by image, all layers of one
/// image together (last layer first), which reads one column of the cost table per image. For
/// few picks (`4 k log2 T <= T`) each layer is instead solved on its own by divide and conquer
/// over its rows (Galil and Park 1992), which does less work there. More images never raise ER
/// in expectation, so exactly `k` are returned.
///
/// # Cost budget
/// `W_beta(b) = min_{a<b} W_{beta - L_b}(a) + c(a, b)` with `W_beta(-1) = 0` for every
/// `beta >= 0`: the least ER of a path ending at `b` whose images cost at most `beta` in total.
/// Costs and budget are first divided by the gcd of the costs.
///
/// Images that must be returned are enforced by forbidding edges that jump over them; known and
/// excluded images are never candidates.
///
/// # Complexity
/// After the `O(T^2 d^3)` [`SegmentCosts`]: count budget `O(min(T^2 + k T, k T log T))` time
/// (the windows of one image telescope to `O(T + k)`) and `O(k T)` memory; cost budget `O(B T^2)` time and `O(B T)` memory (pseudo-polynomial;
/// refused above 60 million table cells).
///
/// ```
/// use downlink_core::hmm::{posterior_chain, Evidence, Hmm};
/// use downlink_core::select::{optimal, Budget, Constraints, SegmentCosts};
/// let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
/// let ev = Evidence::from_symbols(&hmm, &[0, 0, 0, 1, 1, 1, 1]).unwrap();
/// let costs = SegmentCosts::compute(&posterior_chain(&hmm, &ev).unwrap());
/// let one = optimal(&costs, &Budget::Count(1), &Constraints::default()).unwrap();
/// let two = optimal(&costs, &Budget::Count(2), &Constraints::default()).unwrap();
/// assert_eq!(two.selected, vec![2, 3]); // both sides of the likely boundary
/// assert!(two.expected_residual_entropy_bits < one.expected_residual_entropy_bits);
/// ```
pub fn optimal(
    costs: &SegmentCosts,
    budget: &Budget,
    constraints: &Constraints,
) -> Result<Selection, SelectError> {
    solve(costs, budget, constraints, Search::Fast)
}

/// The same optimum by the plain `O(k T^2)` (count) DP, without relying on the Monge
/// property: the oracle for [`optimal`]. Cost budgets use the same DP as [`optimal`].
pub fn optimal_reference(
    costs: &SegmentCosts,
    budget: &Budget,
    constraints: &Constraints,
) -> Result<Selection, SelectError> {
    solve(costs, budget, constraints, Search::Exhaustive)
}

fn solve(
    costs: &SegmentCosts,
    budget: &Budget,
    constraints: &Constraints,
    search: Search,
) -> Result<Selection, SelectError> {
    let prob = Problem::new(costs.known(), budget, constraints)?;
    if prob.is_count {
        Ok(count_dp(costs, &prob, search))
    } else {
        cost_dp(costs, &prob)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Search {
    Exhaustive,
    /// [`Search::KnuthWindows`] or [`Search::DivideAndConquer`], whichever does less work.
    Fast,
    KnuthWindows,
    DivideAndConquer,
}

impl Search {
    /// The fast route for `k` picks among `n` candidates: the layer-by-layer divide and conquer
    /// costs about `k n log2 n` additions, the Knuth windows about `n^2 / 2 + 2 k n`, but with
    /// one cost column per image instead of one per cell, which measured about twice as fast
    /// per addition (T = 2,000: k = 20 favours the divide and conquer, k = 200 the windows).
    fn resolve(self, k: usize, n: usize) -> Search {
        match self {
            Search::Fast => {
                let log = (usize::BITS - n.leading_zeros()) as usize;
                if 4 * k * log <= n {
                    Search::DivideAndConquer
                } else {
                    Search::KnuthWindows
                }
            }
            other => other,
        }
    }
}

fn count_dp(costs: &SegmentCosts, prob: &Problem, search: Search) -> Selection {
    let k = prob.budget as usize;
    let n_cands = prob.cands.len();
    let end = prob.t_len + 1;
    let first = prob.first_columns();
    let col_nodes: Vec<usize> = (0..=n_cands).map(|q| prob.col_node(q)).collect();
    // The node of each column, or None when every image is a candidate (column q is node q).
    let gather = (col_nodes.iter().enumerate().any(|(q, &n)| n != q)).then_some(&col_nodes[..]);
    let width = n_cands + 1;
    // value[j * width + q]: least ER of the segments up to column q of a path with j picks whose
    // last pick is column q (column 0 is the virtual start).
    let mut value = vec![f64::INFINITY; (k + 1) * width];
    value[0] = 0.0;
    // back[p * k + j - 1]: the column before candidate p as the j-th pick (by candidate, so
    // that one row of the Knuth sweep writes one contiguous run).
    let mut back = vec![0u32; k * n_cands];
    match search.resolve(k, n_cands) {
        Search::Exhaustive | Search::Fast => {
            for j in 1..=k {
                let (done, rest) = value.split_at_mut(j * width);
                let prev = &done[(j - 1) * width..];
                for p in (j - 1)..(n_cands - (k - j)) {
                    let col = costs.ending_at(prob.cands[p] + 1);
                    let (v, q) = best_in(prev, col, gather, first[p], p);
                    rest[p + 1] = v;
                    back[p * k + j - 1] = q as u32;
                }
            }
        }
        Search::KnuthWindows => knuth_windows(costs, prob, &first, gather, &mut value, &mut back),
        Search::DivideAndConquer => {
            for j in 1..=k {
                let (done, rest) = value.split_at_mut(j * width);
                let layer = Layer {
                    costs,
                    prob,
                    first: &first,
                    prev: &done[(j - 1) * width..],
                    col_nodes: gather,
                    j,
                    k,
                };
                // Row p (candidate p as the j-th pick) needs j - 1 candidates before and
                // k - j after.
                let rows = (j - 1)..(n_cands - (k - j));
                if !rows.is_empty() {
                    layer.solve(
                        rows.start,
                        rows.end - 1,
                        0,
                        n_cands,
                        &mut rest[..width],
                        &mut back,
                    );
                }
            }
        }
    }
    // Last edge into the virtual end.
    let last = &value[k * width..];
    let mut best_v = f64::INFINITY;
    let mut q_best = 0;
    for q in first[n_cands]..=n_cands {
        let v = last[q] + costs.node_cost(col_nodes[q], end);
        if v < best_v {
            best_v = v;
            q_best = q;
        }
    }
    let mut selected = Vec::with_capacity(k);
    let mut q = q_best;
    for j in (0..k).rev() {
        let p = q - 1;
        selected.push(prob.cands[p]);
        q = back[p * k + j] as usize;
    }
    selected.reverse();
    Selection { selected, expected_residual_entropy_bits: best_v }
}

/// One layer `j` of the count DP, solved by divide and conquer over its rows: the leftmost
/// argmin of a Monge matrix's rows is non-decreasing (Galil and Park 1992), so the middle row
/// bounds both halves. `O(n log n)` additions per layer, `O(k n log n)` in all.
struct Layer<'a> {
    costs: &'a SegmentCosts,
    prob: &'a Problem,
    first: &'a [usize],
    /// Values of layer `j - 1`.
    prev: &'a [f64],
    col_nodes: Option<&'a [usize]>,
    j: usize,
    /// Layers in all (the stride of `back`).
    k: usize,
}

impl Layer<'_> {
    /// Rows `p_lo..=p_hi` whose argmins lie in `q_lo..=q_hi`; `cur` is layer `j`'s values.
    fn solve(
        &self,
        p_lo: usize,
        p_hi: usize,
        q_lo: usize,
        q_hi: usize,
        cur: &mut [f64],
        back: &mut [u32],
    ) {
        let mid = (p_lo + p_hi) / 2;
        let lo = q_lo.max(self.first[mid]);
        let hi = q_hi.min(mid);
        let (v, q) = if lo <= hi {
            let col = self.costs.ending_at(self.prob.cands[mid] + 1);
            best_in(self.prev, col, self.col_nodes, lo, hi)
        } else {
            (f64::INFINITY, lo.min(q_hi))
        };
        cur[mid + 1] = v;
        back[mid * self.k + self.j - 1] = q as u32;
        if mid > p_lo {
            self.solve(p_lo, mid - 1, q_lo, q.max(q_lo), cur, back);
        }
        if mid < p_hi {
            self.solve(mid + 1, p_hi, q.min(q_hi), q_hi, cur, back);
        }
    }
}

/// All layers of the count DP, candidate by candidate, each cell searched only between the
/// argmins of its neighbours: `opt(j, p - 1) <= opt(j, p) <= opt(j + 1, p)` (Knuth 1971, Yao
/// 1980: the quadrangle inequality of a Monge cost makes the leftmost argmin non-decreasing in
/// both the row and the layer). For each candidate `p` the layers run from the last down, so
/// both bounds are known; summed over the layers the windows of one row telescope to
/// `O(p + k)`, and over a whole layer the lower bounds to `O(T)`: `O(T^2 + k T)` in all.
///
/// Every cell of one row reads the same column of the cost table (contiguous) and a short
/// window of each layer's values that moves right with `p`, so the work stays in cache, unlike
/// a layer-by-layer sweep that jumps to a new column for every cell.
///
/// A cell is infeasible exactly when fewer picks precede it than there are required images
/// before it (no path may jump over one); those cells are skipped and bound nothing. Should
/// rounding ever leave a feasible cell with an empty window, that cell is searched in full.
fn knuth_windows(
    costs: &SegmentCosts,
    prob: &Problem,
    first: &[usize],
    col_nodes: Option<&[usize]>,
    value: &mut [f64],
    back: &mut [u32],
) {
    let k = prob.budget as usize;
    let n_cands = prob.cands.len();
    let width = n_cands + 1;
    // lower[j]: argmin of the last feasible cell of layer j (a lower bound for later rows).
    let mut lower = vec![0usize; k + 1];
    let mut forced_before = 0;
    for p in 0..n_cands {
        // Row p is in layer j when j - 1 picks fit before it and k - j after it.
        let j_top = k.min(p + 1);
        let j_bottom = (k + p + 1).saturating_sub(n_cands).max(1).max(forced_before + 1);
        let col = costs.ending_at(prob.cands[p] + 1);
        let mut upper = p;
        for j in (j_bottom..=j_top).rev() {
            let base = first[p].max(j - 1);
            let mut lo = base.max(lower[j]);
            let mut hi = upper;
            if lo > hi {
                (lo, hi) = (base, p);
            }
            let prev = &value[(j - 1) * width..j * width];
            let (mut best, mut arg) = best_in(prev, col, col_nodes, lo, hi);
            if best == f64::INFINITY && (lo, hi) != (base, p) {
                (best, arg) = best_in(prev, col, col_nodes, base, p);
            }
            value[j * width + p + 1] = best;
            back[p * k + j - 1] = arg as u32;
            if best < f64::INFINITY {
                lower[j] = arg;
                upper = arg;
            } else {
                upper = p;
            }
        }
        if prob.forced[p] {
            forced_before += 1;
        }
    }
}

/// Leftmost minimum of `prev[q] + col[node(q)]` over `q in lo..=hi`, where `node` is
/// `col_nodes` ([`Problem::col_node`]), or the identity when every image is a candidate (then
/// both slices are read in step, without the gather).
fn best_in(
    prev: &[f64],
    col: &[f64],
    col_nodes: Option<&[usize]>,
    lo: usize,
    hi: usize,
) -> (f64, usize) {
    let mut best = f64::INFINITY;
    let mut arg = lo;
    match col_nodes {
        None => {
            for (i, (&w, &c)) in prev[lo..=hi].iter().zip(&col[lo..=hi]).enumerate() {
                let v = w + c;
                if v < best {
                    best = v;
                    arg = lo + i;
                }
            }
        }
        Some(nodes) => {
            for (i, (&w, &n)) in prev[lo..=hi].iter().zip(&nodes[lo..=hi]).enumerate() {
                let v = w + col[n];
                if v < best {
                    best = v;
                    arg = lo + i;
                }
            }
        }
    }
    (best, arg)
}

/// Whether the exact route's DP table for `budget` is within its size limit: always for a count
/// budget; for a cost budget when `(B / g + 1)(T + 1)` cells (`g` the gcd of the costs) are at
/// most 60 million, the limit above which [`optimal`] refuses with
/// [`SelectError::CostBudgetTooLarge`]. `O(T)`.
pub(crate) fn exact_table_within_limit(t_len: usize, budget: &Budget) -> bool {
    match budget {
        Budget::Count(_) => true,
        Budget::Cost { costs, budget } => {
            let g = costs.iter().copied().fold(0, gcd).max(1);
            (u128::from(budget / g) + 1) * (t_len as u128 + 1) <= MAX_COST_CELLS
        }
    }
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

fn cost_dp(costs: &SegmentCosts, prob: &Problem) -> Result<Selection, SelectError> {
    let n_cands = prob.cands.len();
    let end = prob.t_len + 1;
    let g = prob.cost.iter().copied().fold(0, gcd).max(1);
    let unit: Vec<usize> = prob.cost.iter().map(|&c| (c / g) as usize).collect();
    let budget = prob.budget / g;
    let cells = (budget as u128 + 1) * (n_cands as u128 + 1);
    if cells > MAX_COST_CELLS {
        return Err(SelectError::CostBudgetTooLarge { budget, cells, limit: MAX_COST_CELLS });
    }
    let budget = budget as usize;
    let first = prob.first_columns();
    let width = n_cands + 1;
    // w[beta * width + q]: least ER of a path ending at column q with total cost <= beta.
    let mut w = vec![f64::INFINITY; (budget + 1) * width];
    let mut back = vec![0u32; (budget + 1) * width];
    for beta in 0..=budget {
        w[beta * width] = 0.0;
        for p in 0..n_cands {
            let Some(rest) = beta.checked_sub(unit[p]) else {
                continue;
            };
            let node = prob.cands[p] + 1;
            let row = &w[rest * width..rest * width + width];
            let mut best = f64::INFINITY;
            let mut arg = 0;
            for q in first[p]..=p {
                if row[q] == f64::INFINITY {
                    continue;
                }
                let v = row[q] + costs.node_cost(prob.col_node(q), node);
                if v < best {
                    best = v;
                    arg = q;
                }
            }
            w[beta * width + p + 1] = best;
            back[beta * width + p + 1] = arg as u32;
        }
    }
    let mut best = f64::INFINITY;
    let mut q_best = 0;
    for q in first[n_cands]..=n_cands {
        let v = w[budget * width + q] + costs.node_cost(prob.col_node(q), end);
        if v < best {
            best = v;
            q_best = q;
        }
    }
    if !best.is_finite() {
        // Unreachable after Problem::new's checks (the required images alone always fit), but
        // never answer an empty set that drops them.
        return Err(SelectError::MustExceedsBudget {
            must: prob.budget.saturating_add(1),
            budget: prob.budget,
        });
    }
    let mut selected = Vec::new();
    let (mut q, mut beta) = (q_best, budget);
    while q > 0 {
        let p = q - 1;
        selected.push(prob.cands[p]);
        let prev = back[beta * width + q] as usize;
        beta -= unit[p];
        q = prev;
    }
    selected.reverse();
    Ok(Selection { selected, expected_residual_entropy_bits: best })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hmm::{posterior_chain, sample, Evidence, Hmm};
    use rand::SeedableRng;

    /// Both fast routes equal the plain DP, with and without required and excluded images,
    /// whichever one `Search::Fast` would pick.
    #[test]
    fn both_fast_routes_match_the_plain_dp() {
        for seed in 0..6u64 {
            let hmm = Hmm::symmetric(3, 0.9, 0.75).unwrap();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let obs = sample(&hmm, 160, &mut rng).unwrap().symbols;
            let ev = Evidence::from_symbols(&hmm, &obs).unwrap();
            let costs = SegmentCosts::compute(&posterior_chain(&hmm, &ev).unwrap());
            let cons = if seed % 2 == 0 {
                Constraints::default()
            } else {
                Constraints { must: vec![3, 40, 41, 150], must_not: vec![0, 7, 100] }
            };
            for k in [4, 5, 17, 60, 150] {
                let b = Budget::Count(k);
                let plain = solve(&costs, &b, &cons, Search::Exhaustive).unwrap();
                for search in [Search::KnuthWindows, Search::DivideAndConquer, Search::Fast] {
                    let fast = solve(&costs, &b, &cons, search).unwrap();
                    let (x, y) =
                        (fast.expected_residual_entropy_bits, plain.expected_residual_entropy_bits);
                    assert!((x - y).abs() < 1e-9, "{search:?} k {k}: {x} vs {y}");
                    assert_eq!(fast.selected.len(), k);
                    for m in &cons.must {
                        assert!(fast.selected.contains(m));
                    }
                }
            }
        }
    }
}
