//! [`BandedBounds`]: lower bounds on every segment cost from a band of the conditional
//! entropies, in `O(T w)` memory.

use super::super::segment_costs::{g_row_upto, SegmentCost};
use crate::hmm::PosteriorChain;
use rayon::prelude::*;

/// Lower bounds `L(a, b) <= c(a, b)` on every segment cost of a posterior chain, from
/// conditioning each image on revealed neighbours at most `w` away, in `O(T w)` memory.
///
/// # Method
/// For `a < t < b` and `a <= a' < t < b' <= b`, the Markov property makes `X_t` independent of
/// `(X_a, X_b)` given `(X_a', X_b')`, and conditioning never raises entropy, so
/// `H(X_t | X_a, X_b, C) >= H(X_t | X_a', X_b', C)`. With `a'(t) = max(a, t - w)` and
/// `b'(t) = min(b, t + w)`:
///
/// ```text
/// L(a, b) = sum_{a<t<b} H(X_t | X_a'(t), X_b'(t), C)  <=  c(a, b).
/// ```
///
/// Every term is `G(i, t) + G(t, j) - G(i, j)` with `j - i <= 2w` and
/// `G(i, j) = H(X_j | X_i, C)`, so only the band of `G` is needed. The bound used here is
///
/// * the exact cost `c(a, b)` when `b - a <= 2w` (all its terms are in the band; note
///   `L(a, b) = c(a, b)` already when `b - a <= w + 1`, and `c` is the tighter of the two);
/// * `L(a, b) = left(a) + sum_{a+w<t<b-w} M(t) + right(b)` when `b - a > 2w`, where
///   `left(a) = sum_{a<t<=a+w} H(X_t | X_a, X_{t+w})`,
///   `M(t) = H(X_t | X_{t-w}, X_{t+w})` and `right(b) = sum_{b-w<=t<b} H(X_t | X_{t-w}, X_b)`:
///   no term couples `a` and `b`, so a DP step over all long predecessors is a running minimum.
///
/// The virtual ends fit the same formulas with `G(-1, j) = H(X_j | C)` and `G(i, T) = 0`.
///
/// # Complexity
/// `O(T w d^3)` time (rows of the band in parallel, folded in a fixed order so the result does
/// not depend on the thread count), `O(T w)` memory: `2w (T + 1)` values plus `O(T)`.
#[derive(Debug, Clone)]
pub struct BandedBounds {
    pub(super) t_len: usize,
    pub(super) w: usize,
    /// `2 w`.
    pub(super) s: usize,
    /// By end node: `short[(b - 1) s + (b - a - 1)] = c(a, b)` for `1 <= b - a <= s`.
    pub(super) short: Vec<f64>,
    pub(super) left: Vec<f64>,
    pub(super) right: Vec<f64>,
    /// `mpre[n] = sum_{m < n} M(m)`.
    pub(super) mpre: Vec<f64>,
}

/// Rows of the band computed per parallel block: each row is `O(w d^3)` work, so 512 rows give
/// the threads enough to share, while the block of rows held at once stays `512 * 2w` values.
/// Traverses up to one block long are computed on the calling thread.
const BLOCK: usize = 512;

impl BandedBounds {
    /// Bounds for band half-width `w >= 1` (the terms see revealed images up to `w` away).
    ///
    /// ```
    /// use downlink_core::hmm::{posterior_chain, Evidence, Hmm};
    /// use downlink_core::select::{BandedBounds, SegmentCosts};
    /// let hmm = Hmm::symmetric(3, 0.9, 0.8).unwrap();
    /// let ev = Evidence::from_symbols(&hmm, &[0, 0, 1, 2, 2, 2, 1, 0, 0, 1]).unwrap();
    /// let chain = posterior_chain(&hmm, &ev).unwrap();
    /// let exact = SegmentCosts::compute(&chain);
    /// let band = BandedBounds::compute(&chain, 1);
    /// // Short segments (b - a <= 2w) are exact, long ones are lower bounds.
    /// assert!((band.bound(Some(2), Some(4)) - exact.cost(Some(2), Some(4))).abs() < 1e-12);
    /// assert!(band.bound(None, None) <= exact.cost(None, None) + 1e-12);
    /// assert!(band.bound(Some(0), Some(9)) <= exact.cost(Some(0), Some(9)) + 1e-12);
    /// ```
    ///
    /// # Panics
    /// If `w == 0`.
    pub fn compute(chain: &PosteriorChain, w: usize) -> Self {
        assert!(w >= 1, "the band half-width must be at least 1");
        let t = chain.len();
        let s = 2 * w;
        let nodes = t + 2;
        let ent = chain.marginal_entropies();
        let mut short = vec![0.0; (t + 1) * s];
        let mut left = vec![0.0; nodes];
        let mut right = vec![0.0; nodes];
        let mut m = vec![0.0; nodes];
        // colacc[j] = sum_{n<i<j} G(i, j) for the current row n (valid for j - n <= s).
        let mut colacc = vec![0.0; nodes];
        let slots = s + 1;
        // Rows n..=n+s of G, row i in slot i % slots: ring[slot s + (j - i - 1)] = G(i, j).
        let mut ring = vec![0.0; slots * s];
        let g = |ring: &[f64], i: usize, j: usize| ring[(i % slots) * s + (j - i - 1)];
        let mut hi = t + 1; // rows of nodes 0..=t (node T + 1 has an empty row)
        while hi > 0 {
            let lo = hi.saturating_sub(BLOCK);
            let rows: Vec<Vec<f64>> = if t <= BLOCK {
                (lo..hi).map(|n| band_row(chain, &ent, n, s)).collect()
            } else {
                (lo..hi).into_par_iter().map(|n| band_row(chain, &ent, n, s)).collect()
            };
            for n in (lo..hi).rev() {
                let row = &rows[n - lo];
                if n < t {
                    for j in n + 2..=(n + s).min(t + 1) {
                        colacc[j] += g(&ring, n + 1, j);
                    }
                }
                ring[(n % slots) * s..(n % slots + 1) * s].copy_from_slice(row);
                let mut rowacc = 0.0;
                for sp in 1..=s.min(t + 1 - n) {
                    let j = n + sp;
                    let gnj = row[sp - 1];
                    let c = rowacc + colacc[j] - (sp - 1) as f64 * gnj;
                    short[(j - 1) * s + (sp - 1)] = c.max(0.0);
                    rowacc += gnj;
                }
                if n + s <= t {
                    left[n] = (n + 1..=n + w)
                        .map(|i| g(&ring, n, i) + g(&ring, i, i + w) - g(&ring, n, i + w))
                        .sum();
                }
                if n >= 1 && n + w + w <= t {
                    let c = n + w;
                    m[c] = g(&ring, n, c) + g(&ring, c, c + w) - g(&ring, n, c + w);
                }
                if n >= 1 && n + s <= t + 1 {
                    let b = n + s;
                    right[b] = (b - w..b)
                        .map(|i| g(&ring, i - w, i) + g(&ring, i, b) - g(&ring, i - w, b))
                        .sum();
                }
            }
            hi = lo;
        }
        let mut mpre = vec![0.0; nodes + 1];
        for n in 0..nodes {
            mpre[n + 1] = mpre[n] + m[n];
        }
        Self { t_len: t, w, s, short, left, right, mpre }
    }

    /// Number of images `T`.
    pub fn len(&self) -> usize {
        self.t_len
    }

    /// Always false for a computed band.
    pub fn is_empty(&self) -> bool {
        self.t_len == 0
    }

    /// The band half-width `w`.
    pub fn band(&self) -> usize {
        self.w
    }

    /// The bound on `c(a, b)` in bits for `a < b` (`None` = virtual start as `a`, virtual end
    /// as `b`): exact when `b - a <= 2w`, at most `c(a, b)` always.
    pub fn bound(&self, a: Option<usize>, b: Option<usize>) -> f64 {
        let na = a.map_or(0, |a| a + 1);
        let nb = b.map_or(self.t_len + 1, |b| b + 1);
        self.node_bound(na, nb)
    }

    /// The bound between nodes (`0` = virtual start, `t + 1` = image `t`, `T + 1` = end).
    #[inline]
    pub(crate) fn node_bound(&self, a: usize, b: usize) -> f64 {
        debug_assert!(a < b && b <= self.t_len + 1);
        if b - a <= self.s {
            self.short[(b - 1) * self.s + (b - a - 1)]
        } else {
            self.left[a] + self.mpre[b - self.w] - self.mpre[a + self.w + 1] + self.right[b]
        }
    }

    /// The bound summed over the segments of a sorted subset: a lower bound on its `ER`.
    pub fn subset_bound(&self, sorted: &[usize]) -> f64 {
        self.path_value(sorted)
    }

    /// Bytes [`BandedBounds::compute`] allocates for `t_len` images and half-width `w`.
    pub fn memory_bytes(t_len: usize, w: usize) -> u64 {
        let t = t_len as u64;
        // The band, left/right/M/colacc/prefix, and the DP's values, counts and back-pointers.
        8 * (2 * w as u64) * (t + 1) + 8 * 6 * (t + 3) + 20 * (t + 2)
    }
}

impl SegmentCost for BandedBounds {
    fn images(&self) -> usize {
        self.t_len
    }

    #[inline]
    fn node_cost(&self, a: usize, b: usize) -> f64 {
        self.node_bound(a, b)
    }
}

/// Row `n` of the band over nodes: `G(n, n + s')` for `s' = 1..=s` (zero past the end).
fn band_row(chain: &PosteriorChain, ent: &[f64], n: usize, s: usize) -> Vec<f64> {
    let t = chain.len();
    let mut row = vec![0.0; s];
    if n == 0 {
        for (sp, v) in row.iter_mut().enumerate() {
            if sp < t {
                *v = ent[sp]; // G(-1, j) = H(X_j | C)
            }
        }
    } else {
        let a = n - 1;
        let end = (a + 1 + s).min(t);
        let vals = g_row_upto(chain, ent, a, end);
        row[..vals.len()].copy_from_slice(&vals);
    }
    row
}
