use crate::entropy::entropy_bits;
use crate::hmm::PosteriorChain;
use rayon::prelude::*;

/// All segment costs `c(a, b)` of a posterior chain, for `-1 <= a < b <= T` (nodes `-1` and `T`
/// are the virtual ends), stored as a packed triangle over the `T + 2` nodes, by end node.
///
/// # Method
/// With `G(a, t) = H(X_t | X_a, C)` for `a < t`, the Markov property gives, for `a < t < b`,
///
/// ```text
/// H(X_t | X_a, X_b, C) = G(a, t) + G(t, b) - G(a, b),
/// c(a, b)  = sum_{a<t<b} G(a, t) + sum_{a<t<b} G(t, b) - (b - a - 1) G(a, b),
/// c(-1, b) = sum_{t<b} [H(X_t | C) + G(t, b) - H(X_b | C)],     c(a, T) = sum_{a<t<T} G(a, t).
/// ```
///
/// Row `a` of `G` comes from propagating the `d x d` matrix `P(X_t | X_a = i, C)` forward with
/// the posterior kernels (`O(d^3)` a step). Rows are produced from `a = T-1` down to `0`, so the
/// column sums `sum_{a<t<b} G(t, b)` accumulate as they go and `G` itself is never stored:
/// memory is the cost table alone. Rows are computed in parallel (rayon) in fixed blocks and
/// folded sequentially, so the result does not depend on the thread count.
///
/// # Complexity
/// `O(T^2 d^3)` time (`O(T^2 d^2)` logarithms), `O(T^2)` memory: `(T+2)(T+1)/2` values,
/// 400 MB for `T = 10,000`. The textbook route (clamp both ends, run forward-backward per
/// segment) is `O(T^3 d^2)`.
#[derive(Debug, Clone)]
pub struct SegmentCosts {
    t_len: usize,
    /// Packed triangle over nodes `0..T+2` (node `n` = image `n - 1`), by end node.
    costs: Vec<f64>,
    entropies: Vec<f64>,
    known: Vec<bool>,
}

/// Rows of `G` computed per parallel block.
const BLOCK: usize = 64;

/// End nodes per tile when a block of rows is written out by end node.
const TILE: usize = 64;

/// Chains up to this length build their table on one thread.
const PARALLEL_MIN: usize = 256;

impl SegmentCosts {
    /// Computes every segment cost of `chain`.
    pub fn compute(chain: &PosteriorChain) -> Self {
        let t_len = chain.len();
        let n = t_len + 2;
        let mut costs = vec![0.0; n * (n - 1) / 2];
        let entropies = chain.marginal_entropies();
        // colacc[b] = sum_{a<t<b} G(t, b) for the current row a.
        let mut colacc = vec![0.0; t_len];
        let mut block = Vec::new();
        let mut hi = t_len;
        while hi > 0 {
            let lo = hi.saturating_sub(BLOCK);
            // Short chains are not worth the threads (and are often already inside a parallel
            // loop, e.g. a sweep).
            let rows: Vec<Vec<f64>> = if t_len <= PARALLEL_MIN {
                (lo..hi).map(|a| g_row(chain, &entropies, a)).collect()
            } else {
                (lo..hi).into_par_iter().map(|a| g_row(chain, &entropies, a)).collect()
            };
            // The block's costs row by row (image columns a+1..T), then written out by end
            // node, where the block's rows are contiguous.
            let width = t_len + 1 - lo;
            block.clear();
            block.resize((hi - lo) * width, 0.0);
            for a in (lo..hi).rev() {
                let g = &rows[a - lo];
                let out = &mut block[(a - lo) * width..(a - lo + 1) * width];
                let mut rowacc = 0.0;
                for b in a + 1..t_len {
                    let gab = g[b - a - 1];
                    let c = rowacc + colacc[b] - (b - a - 1) as f64 * gab;
                    out[b - lo] = c.max(0.0);
                    rowacc += gab;
                }
                out[t_len - lo] = rowacc.max(0.0);
                for b in a + 1..t_len {
                    colacc[b] += g[b - a - 1];
                }
            }
            // In tiles of TILE end nodes, so that reads and writes both stay in cache.
            let mut b0 = lo + 1;
            while b0 <= t_len {
                let b1 = (b0 + TILE).min(t_len + 1);
                for a in lo..hi {
                    let row = &block[(a - lo) * width..(a - lo + 1) * width];
                    for b in b0.max(a + 1)..b1 {
                        costs[index(n, a + 1, b + 1)] = row[b - lo];
                    }
                }
                b0 = b1;
            }
            hi = lo;
        }
        // Virtual start: c(-1, b) = sum_{t<b} H_t + sum_{t<b} G(t, b) - b H_b.
        let mut prefix = 0.0;
        for b in 0..t_len {
            let c = prefix + colacc[b] - b as f64 * entropies[b];
            costs[index(n, 0, b + 1)] = c.max(0.0);
            prefix += entropies[b];
        }
        costs[index(n, 0, n - 1)] = prefix;
        Self { t_len, costs, entropies, known: chain.known().to_vec() }
    }

    /// Number of images `T`.
    pub fn len(&self) -> usize {
        self.t_len
    }

    /// Always false for a computed table.
    pub fn is_empty(&self) -> bool {
        self.t_len == 0
    }

    /// `c(a, b)` in bits for `a < b`, where `None` is the virtual start (as `a`) or end (as
    /// `b`).
    #[inline]
    pub fn cost(&self, a: Option<usize>, b: Option<usize>) -> f64 {
        let na = a.map_or(0, |a| a + 1);
        let nb = b.map_or(self.t_len + 1, |b| b + 1);
        self.node_cost(na, nb)
    }

    /// `c` between nodes (`0` = virtual start, `t + 1` = image `t`, `T + 1` = virtual end).
    #[inline]
    pub(crate) fn node_cost(&self, a: usize, b: usize) -> f64 {
        debug_assert!(a < b && b < self.t_len + 2);
        self.costs[index(self.t_len + 2, a, b)]
    }

    /// `c(a, node)` for every start node `a < node`, indexed by `a` (nodes as in
    /// [`Self::node_cost`]).
    #[inline]
    pub(crate) fn ending_at(&self, node: usize) -> &[f64] {
        let base = index(self.t_len + 2, 0, node);
        &self.costs[base..base + node]
    }

    /// `ER({}) = sum_t H(X_t | C)`, the expected entropy with nothing returned.
    pub fn prior_residual_entropy_bits(&self) -> f64 {
        self.node_cost(0, self.t_len + 1)
    }

    /// Marginal entropies `H(X_t | C)` in bits.
    pub fn marginal_entropies(&self) -> &[f64] {
        &self.entropies
    }

    /// Which images have known labels.
    pub fn known(&self) -> &[bool] {
        &self.known
    }

    /// `ER(S)` for a sorted, duplicate-free subset, from the table: `O(|S|)`.
    pub(crate) fn path_value(&self, sorted: &[usize]) -> f64 {
        SegmentCost::path_value(self, sorted)
    }
}

/// A provider of segment costs between the nodes of a traverse (`0` = virtual start, `t + 1` =
/// image `t`, `T + 1` = virtual end): the exact table [`SegmentCosts`] or the lower bounds
/// [`BandedBounds`](super::BandedBounds). The searches that only add up segment costs (the
/// local moves of the banded route) are written once against it.
pub(crate) trait SegmentCost {
    /// Number of images `T`.
    fn images(&self) -> usize;

    /// The cost of the segment between nodes `a < b <= T + 1`, in bits.
    fn node_cost(&self, a: usize, b: usize) -> f64;

    /// The cost summed over the segments of a sorted, duplicate-free subset of images (its
    /// `ER` for exact costs, a lower bound on it for bounds): `O(|S|)`.
    fn path_value(&self, sorted: &[usize]) -> f64 {
        let mut prev = 0;
        let mut total = 0.0;
        for &s in sorted {
            total += self.node_cost(prev, s + 1);
            prev = s + 1;
        }
        total + self.node_cost(prev, self.images() + 1)
    }
}

impl SegmentCost for SegmentCosts {
    fn images(&self) -> usize {
        self.t_len
    }

    #[inline]
    fn node_cost(&self, a: usize, b: usize) -> f64 {
        SegmentCosts::node_cost(self, a, b)
    }
}

/// Offset of pair `(a, b)`, `a < b < n`, in the triangle packed by end node: the costs of all
/// segments ending at `b` are contiguous, which is the order in which the DP scans them.
#[inline]
fn index(_n: usize, a: usize, b: usize) -> usize {
    b * (b - 1) / 2 + a
}

/// `G(a, t) = H(X_t | X_a, C)` for `t = a+1..T-1`; `ent` holds the marginal entropies.
pub(crate) fn g_row(chain: &PosteriorChain, ent: &[f64], a: usize) -> Vec<f64> {
    g_row_upto(chain, ent, a, chain.len())
}

/// `G(a, t) = H(X_t | X_a, C)` for `t = a+1..end` (`end <= T`): `O((end - a) d^3)` at most.
///
/// # Forgetting
/// For `d <= 4`, once every row `P(X_t | X_a = i, C)` of positive weight agrees with the
/// marginal `P(X_t | C)` to a relative `1e-8` in every entry, the rest of the row is the
/// marginal entropies `H(X_t | C)`: the value dropped is the mutual information
/// `I(X_a; X_t | C) <= sum_i gamma_a(i) log2(1 + chi^2(m_i, gamma_t)) <= 1e-16 / ln 2` bits
/// (each `chi^2 <= (1e-8)^2`), and it only shrinks further along the row (data processing). On a chain that forgets in `r` steps a row
/// costs `O(r d^3)` propagation instead of `O(T d^3)`.
pub(crate) fn g_row_upto(chain: &PosteriorChain, ent: &[f64], a: usize, end: usize) -> Vec<f64> {
    match chain.n_states() {
        2 => g_row_fixed::<2>(chain, ent, a, end),
        3 => g_row_fixed::<3>(chain, ent, a, end),
        4 => g_row_fixed::<4>(chain, ent, a, end),
        _ => g_row_dyn(chain, a, end),
    }
}

/// Relative agreement with the marginal at which a row of `G` is taken as forgotten.
const FORGOTTEN: f64 = 1e-8;

fn g_row_fixed<const D: usize>(
    chain: &PosteriorChain,
    ent: &[f64],
    a: usize,
    t_len: usize,
) -> Vec<f64> {
    let gamma = chain.marginals().row(a);
    let live: Vec<usize> = (0..D).filter(|&i| gamma[i] > 0.0).collect();
    let mut m = [[0.0f64; D]; D];
    for i in 0..D {
        m[i][i] = 1.0;
    }
    let mut out = Vec::with_capacity(t_len.saturating_sub(a + 1));
    for t in a + 1..t_len {
        let k = chain.kernel(t);
        let mut g = 0.0;
        for &i in &live {
            let mut row = [0.0f64; D];
            for (u, &miu) in m[i].iter().enumerate() {
                if miu != 0.0 {
                    for v in 0..D {
                        row[v] += miu * k[u * D + v];
                    }
                }
            }
            m[i] = row;
            g += gamma[i] * entropy_bits(&row);
        }
        out.push(g);
        let gt = chain.marginals().row(t);
        let forgotten = live
            .iter()
            .all(|&i| m[i].iter().zip(gt).all(|(&x, &y)| (x - y).abs() <= FORGOTTEN * y));
        if forgotten {
            out.extend_from_slice(&ent[t + 1..t_len]);
            break;
        }
    }
    out
}

fn g_row_dyn(chain: &PosteriorChain, a: usize, t_len: usize) -> Vec<f64> {
    let d = chain.n_states();
    let gamma = chain.marginals().row(a);
    let mut m = vec![0.0; d * d];
    for i in 0..d {
        m[i * d + i] = 1.0;
    }
    let mut row = vec![0.0; d];
    let mut out = Vec::with_capacity(t_len.saturating_sub(a + 1));
    for t in a + 1..t_len {
        let k = chain.kernel(t);
        let mut g = 0.0;
        for i in 0..d {
            if gamma[i] <= 0.0 {
                continue;
            }
            row.fill(0.0);
            for u in 0..d {
                let miu = m[i * d + u];
                if miu != 0.0 {
                    for v in 0..d {
                        row[v] += miu * k[u * d + v];
                    }
                }
            }
            m[i * d..(i + 1) * d].copy_from_slice(&row);
            g += gamma[i] * entropy_bits(&row);
        }
        out.push(g);
    }
    out
}
