use super::problem::Problem;
use super::{Budget, Constraints, SegmentCosts, SelectError, Selection};

/// Largest table the cost-budget DP will allocate (cells of `(B + 1) x (T + 1)`).
const MAX_COST_CELLS: u128 = 60_000_000;

/// Bytes the exact route needs for `t_len` images and `budget`: the packed cost table
/// (`(T + 2)(T + 1) / 2` values) and the DP's back-pointers (`k T` for a count budget,
/// `(B + 1) T` for a cost budget after dividing by the gcd of the costs).
///
/// ```
/// use downlink::select::{exact_memory_bytes, Budget};
/// // T = 10,000, k = 1,000: 400 MB of costs and 40 MB of back-pointers.
/// let bytes = exact_memory_bytes(10_000, &Budget::Count(1_000));
/// assert!(bytes > 440_000_000 && bytes < 441_000_000);
/// ```
pub fn exact_memory_bytes(t_len: usize, budget: &Budget) -> u64 {
    let t = t_len as u128;
    let table = 8 * (t + 2) * (t + 1) / 2;
    let dp = match budget {
        Budget::Count(k) => 4 * (*k as u128) * t + 16 * (t + 2),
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
/// `selection.md`), the leftmost argmin of each layer is non-decreasing in `b`, and each layer is
/// solved by divide and conquer over the rows (Galil and Park 1992). More images never raise ER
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
/// After the `O(T^2 d^3)` [`SegmentCosts`]: count budget `O(k T log T)` time and `O(k T)`
/// memory (back-pointers); cost budget `O(B T^2)` time and `O(B T)` memory (pseudo-polynomial;
/// refused above 60 million table cells).
///
/// ```
/// use downlink::hmm::{posterior_chain, Evidence, Hmm};
/// use downlink::select::{optimal, Budget, Constraints, SegmentCosts};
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
    solve(costs, budget, constraints, Search::MongeDivideAndConquer)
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

#[derive(Clone, Copy)]
enum Search {
    Exhaustive,
    MongeDivideAndConquer,
}

fn count_dp(costs: &SegmentCosts, prob: &Problem, search: Search) -> Selection {
    let k = prob.budget as usize;
    let n_cands = prob.cands.len();
    let end = prob.t_len + 1;
    let first = prob.first_columns();
    let col_nodes: Vec<usize> = (0..=n_cands).map(|q| prob.col_node(q)).collect();
    // prev[q]: best value of a path with j - 1 picks ending at column q.
    let mut prev = vec![f64::INFINITY; n_cands + 1];
    prev[0] = 0.0;
    let mut cur = vec![f64::INFINITY; n_cands + 1];
    let mut back: Vec<Vec<u32>> = Vec::with_capacity(k);
    for j in 1..=k {
        cur.fill(f64::INFINITY);
        let mut arg = vec![0u32; n_cands];
        // Row p (candidate p as the j-th pick) needs j - 1 candidates before and k - j after.
        let rows = (j - 1)..(n_cands - (k - j));
        let layer = Layer { costs, prob, first: &first, prev: &prev, col_nodes: &col_nodes };
        match search {
            Search::Exhaustive => {
                for p in rows {
                    let (v, q) = layer.best(p, first[p], p);
                    cur[p + 1] = v;
                    arg[p] = q as u32;
                }
            }
            Search::MongeDivideAndConquer => {
                if !rows.is_empty() {
                    layer.solve(rows.start, rows.end - 1, 0, n_cands, &mut cur, &mut arg);
                }
            }
        }
        back.push(arg);
        std::mem::swap(&mut prev, &mut cur);
    }
    // Last edge into the virtual end.
    let mut best = f64::INFINITY;
    let mut q_best = 0;
    for q in first[n_cands]..=n_cands {
        let v = prev[q] + costs.node_cost(prob.col_node(q), end);
        if v < best {
            best = v;
            q_best = q;
        }
    }
    let mut selected = Vec::with_capacity(k);
    let mut q = q_best;
    for j in (0..k).rev() {
        let p = q - 1;
        selected.push(prob.cands[p]);
        q = back[j][p] as usize;
    }
    selected.reverse();
    Selection { selected, expected_residual_entropy_bits: best }
}

struct Layer<'a> {
    costs: &'a SegmentCosts,
    prob: &'a Problem,
    first: &'a [usize],
    prev: &'a [f64],
    /// Graph node of each column ([`Problem::col_node`]).
    col_nodes: &'a [usize],
}

impl Layer<'_> {
    /// Leftmost minimum of `prev[q] + c(col q, cand p)` over `q in lo..=hi`.
    #[inline]
    fn best(&self, p: usize, lo: usize, hi: usize) -> (f64, usize) {
        let node = self.prob.cands[p] + 1;
        // The costs of all segments ending at `node`, indexed by start node.
        let col = self.costs.ending_at(node);
        let mut best = f64::INFINITY;
        let mut arg = lo;
        for (q, &w) in self.prev.iter().enumerate().take(hi + 1).skip(lo) {
            let v = w + col[self.col_nodes[q]];
            if v < best {
                best = v;
                arg = q;
            }
        }
        (best, arg)
    }

    /// Rows `p_lo..=p_hi` whose argmins lie in `q_lo..=q_hi` (monotone argmins).
    fn solve(
        &self,
        p_lo: usize,
        p_hi: usize,
        q_lo: usize,
        q_hi: usize,
        cur: &mut [f64],
        arg: &mut [u32],
    ) {
        let mid = (p_lo + p_hi) / 2;
        let lo = q_lo.max(self.first[mid]);
        let hi = q_hi.min(mid);
        let (v, q) = if lo <= hi { self.best(mid, lo, hi) } else { (f64::INFINITY, lo.min(q_hi)) };
        cur[mid + 1] = v;
        arg[mid] = q as u32;
        if mid > p_lo {
            self.solve(p_lo, mid - 1, q_lo, q.max(q_lo), cur, arg);
        }
        if mid < p_hi {
            self.solve(mid + 1, p_hi, q.min(q_hi), q_hi, cur, arg);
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
