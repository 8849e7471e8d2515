//! The certified banded route: a subset of a traverse of any length in `O(T w)` memory, with a
//! proven lower bound on the optimum (design note `large-traverses.md`).

use super::evaluate::expected_residual_entropy;
use super::problem::Problem;
use super::segment_costs::g_row_upto;
use super::{Budget, Constraints, SelectError, Selection};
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
    t_len: usize,
    w: usize,
    /// `2 w`.
    s: usize,
    /// By end node: `short[(b - 1) s + (b - a - 1)] = c(a, b)` for `1 <= b - a <= s`.
    short: Vec<f64>,
    left: Vec<f64>,
    right: Vec<f64>,
    /// `mpre[n] = sum_{m < n} M(m)`.
    mpre: Vec<f64>,
}

/// Rows of the band computed per parallel block.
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
        let mut prev = 0;
        let mut total = 0.0;
        for &x in sorted {
            total += self.node_bound(prev, x + 1);
            prev = x + 1;
        }
        total + self.node_bound(prev, self.t_len + 1)
    }

    /// Bytes [`BandedBounds::compute`] allocates for `t_len` images and half-width `w`.
    pub fn memory_bytes(t_len: usize, w: usize) -> u64 {
        let t = t_len as u64;
        // The band, left/right/M/colacc/prefix, and the DP's values, counts and back-pointers.
        8 * (2 * w as u64) * (t + 1) + 8 * 6 * (t + 3) + 20 * (t + 2)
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

/// Which route computes the optimum.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Route {
    /// The exact table when its memory estimate fits the limit, the banded route otherwise.
    #[default]
    Auto,
    /// Always the exact `O(T^2)` table (an error if it does not fit the limit).
    Exact,
    /// Always the certified banded route.
    Banded,
}

impl Route {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Route::Auto => "auto",
            Route::Exact => "exact",
            Route::Banded => "banded",
        }
    }
}

impl std::str::FromStr for Route {
    type Err = SelectError;

    /// `"auto"`, `"exact"` or `"banded"`.
    fn from_str(s: &str) -> Result<Self, SelectError> {
        [Route::Auto, Route::Exact, Route::Banded].into_iter().find(|r| r.name() == s).ok_or_else(
            || {
                SelectError::BadOption(format!(
                    "route: expected \"auto\", \"exact\" or \"banded\", got \"{}\"",
                    crate::io::clip(s)
                ))
            },
        )
    }
}

/// Options of the optimal selection: the route and its limits.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RouteOptions {
    /// Which route (default [`Route::Auto`]).
    pub route: Route,
    /// Memory the exact route may use, in bytes (default 2 GiB); the banded route's widest band
    /// is also kept within it.
    pub max_memory: u64,
    /// Largest accepted gap between the banded route's `ER` and its lower bound, in bits;
    /// `None` (the default) means `1e-6` times the prior residual entropy `ER({})`.
    pub tolerance_bits: Option<f64>,
    /// First band half-width of the banded route (default 16); it doubles until the gap is
    /// within the tolerance.
    pub initial_band: usize,
}

impl Default for RouteOptions {
    fn default() -> Self {
        Self { route: Route::Auto, max_memory: 2 << 30, tolerance_bits: None, initial_band: 16 }
    }
}

impl RouteOptions {
    /// Checks the options.
    ///
    /// # Errors
    /// [`SelectError::BadOption`] for a negative or non-finite tolerance or a zero band.
    pub fn validate(&self) -> Result<(), SelectError> {
        if let Some(tol) = self.tolerance_bits {
            if !tol.is_finite() || tol < 0.0 {
                return Err(SelectError::BadOption(format!(
                    "tolerance must be a finite number of bits >= 0, got {tol}"
                )));
            }
        }
        if self.initial_band == 0 {
            return Err(SelectError::BadOption("the initial band must be at least 1".into()));
        }
        Ok(())
    }

    /// The gap accepted for a traverse whose prior residual entropy is `prior_bits`:
    /// `tolerance_bits`, or `1e-6 prior_bits` when it is `None`.
    pub fn tolerance_for(&self, prior_bits: f64) -> f64 {
        self.tolerance_bits.unwrap_or(1e-6 * prior_bits)
    }
}

/// An optimal selection with its certificate.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Certified {
    /// The subset and its exact `ER`.
    pub selection: Selection,
    /// Whether the exact route produced it (then the subset is optimal up to rounding).
    pub exact: bool,
    /// A proven lower bound on the optimal `ER` within the budget, in bits (equal to the `ER`
    /// on the exact route).
    pub lower_bound_bits: f64,
    /// `ER(selected) - lower_bound_bits`: no subset within the budget is better by more.
    pub gap_bits: f64,
    /// The final band half-width `w` of the banded route (`None` on the exact route).
    pub band: Option<usize>,
    /// Why the banded route stopped widening the band (`None` on the exact route).
    #[serde(default)]
    pub band_stop: Option<BandStop>,
}

/// Why [`optimal_banded`] stopped widening its band.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BandStop {
    /// The gap is within the tolerance.
    WithinTolerance,
    /// The band reached the widest that `max_memory` allows, below the whole traverse: a larger
    /// memory limit may shrink the gap.
    MemoryLimit,
    /// The band covers the whole traverse, or doubling it no longer shrank the gap: a wider band
    /// does not close what is left, which lies between the price (Lagrangian) bound and the best
    /// subset found from the priced solutions. Typical of cost budgets, where the sizes of the
    /// images chosen at a price rarely add up to the budget.
    Stalled,
}

impl BandStop {
    /// Short name for reports and JSON: `tolerance`, `memory` or `stalled`.
    pub fn name(self) -> &'static str {
        match self {
            BandStop::WithinTolerance => "tolerance",
            BandStop::MemoryLimit => "memory",
            BandStop::Stalled => "stalled",
        }
    }
}

/// Per-node data of the DP over the bounds.
struct Nodes<'a> {
    cand: Vec<bool>,
    forced: Vec<bool>,
    unit: Vec<u64>,
    prob: &'a Problem,
}

impl<'a> Nodes<'a> {
    fn new(prob: &'a Problem) -> Self {
        let t = prob.t_len;
        let mut cand = vec![false; t + 2];
        let mut forced = vec![false; t + 2];
        let mut unit = vec![0u64; t + 2];
        for (p, &img) in prob.cands.iter().enumerate() {
            cand[img + 1] = true;
            forced[img + 1] = prob.forced[p];
            unit[img + 1] = prob.cost[p];
        }
        Self { cand, forced, unit, prob }
    }
}

/// One solution of the priced problem `min_S sum L(segments of S) + lam cost(S)`.
#[derive(Debug, Clone)]
struct Priced {
    lam: f64,
    /// `V(lam)`.
    value: f64,
    /// Selected images, ascending.
    images: Vec<usize>,
    /// `|S|` (count budget) or `cost(S)`.
    used: u64,
}

/// Reused buffers of the priced DP.
struct Dp {
    value: Vec<f64>,
    used: Vec<u64>,
    back: Vec<u32>,
}

impl Dp {
    fn new(t: usize) -> Self {
        Self { value: vec![0.0; t + 2], used: vec![0; t + 2], back: vec![0; t + 2] }
    }

    /// `V(lam)` and a minimiser, by one left-to-right pass: for each node `b` the `2w`
    /// short predecessors are scanned and the long ones are a running minimum of
    /// `W(a) + left(a) - Mpre(a + w + 1)`. A path may not jump over a forced image.
    /// `O(T w)`.
    fn solve(&mut self, bounds: &BandedBounds, nodes: &Nodes, lam: f64) -> Priced {
        let t = bounds.t_len;
        let (s, w) = (bounds.s, bounds.w);
        let end = t + 1;
        let val = &mut self.value;
        val[0] = 0.0;
        self.used[0] = 0;
        let mut floor = 0; // last forced node: no path jumps over it
        let mut long_best = f64::INFINITY;
        let mut long_arg = 0;
        let mut next_a = 0;
        for b in 1..=end {
            if b <= t && !nodes.cand[b] {
                val[b] = f64::INFINITY;
                continue;
            }
            while next_a + s < b {
                let a = next_a;
                if val[a] < f64::INFINITY {
                    let v = val[a] + bounds.left[a] - bounds.mpre[a + w + 1];
                    if v < long_best {
                        long_best = v;
                        long_arg = a;
                    }
                }
                next_a += 1;
            }
            let (mut best, mut arg) = if long_best < f64::INFINITY {
                (long_best + bounds.mpre[b - w] + bounds.right[b], long_arg)
            } else {
                (f64::INFINITY, 0)
            };
            let row = &bounds.short[(b - 1) * s..b * s];
            for a in (floor.max(b.saturating_sub(s))..b).rev() {
                let v = val[a] + row[b - a - 1];
                if v < best {
                    best = v;
                    arg = a;
                }
            }
            let unit = if b <= t { nodes.unit[b] } else { 0 };
            val[b] = best + lam * unit as f64;
            self.back[b] = arg as u32;
            self.used[b] = self.used[arg].saturating_add(unit);
            if b <= t && nodes.forced[b] {
                floor = b;
                long_best = f64::INFINITY;
                next_a = b;
            }
        }
        let mut images = Vec::new();
        let mut n = self.back[end] as usize;
        while n > 0 {
            images.push(n - 1);
            n = self.back[n] as usize;
        }
        images.reverse();
        Priced { lam, value: val[end], images, used: self.used[end] }
    }
}

/// The result of one band: candidates to evaluate exactly and the best lower bound.
struct BandOutcome {
    candidates: Vec<Vec<usize>>,
    lower_bound: f64,
    lam: f64,
}

/// Local improvement of a feasible subset (ascending images) under a cost budget, on the
/// bounds: each image not required in turn moves to the candidate between its two neighbours
/// that lowers `bound(l, n) + bound(n, r)` most while the budget still holds; passes repeat
/// until one changes nothing (at most 16). The subset stays feasible and ascending, and its
/// bound never rises. `O(T)` per pass (each gap between neighbours is scanned twice).
fn shift_moves(bounds: &BandedBounds, nodes: &Nodes, sel: &mut [usize]) {
    let end = nodes.prob.t_len + 1;
    let budget = nodes.prob.budget;
    let mut spent: u64 = sel.iter().map(|&x| nodes.unit[x + 1]).sum();
    for _ in 0..16 {
        let mut changed = false;
        for i in 0..sel.len() {
            let n = sel[i] + 1;
            if nodes.forced[n] {
                continue;
            }
            let l = if i == 0 { 0 } else { sel[i - 1] + 1 };
            let r = if i + 1 == sel.len() { end } else { sel[i + 1] + 1 };
            let rest = spent - nodes.unit[n];
            let current = bounds.node_bound(l, n) + bounds.node_bound(n, r);
            let mut best = (current, n);
            for m in l + 1..r {
                if m == n || !nodes.cand[m] || nodes.unit[m] > budget - rest {
                    continue;
                }
                let v = bounds.node_bound(l, m) + bounds.node_bound(m, r);
                if v < best.0 {
                    best = (v, m);
                }
            }
            // Moves that gain less than rounding are not taken (no cycling).
            if best.1 != n && best.0 < current - 1e-12 * current.abs().max(1.0) {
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
/// `max(16, 2e7 / T)` rounds, at most 1,000). Two searches, which end in different local optima: [`Exchange::Pareto`] sets every removal
/// against the best insertion that fits its room, from each gap's gain-size Pareto front (so a
/// small image can replace a small one anywhere); [`Exchange::BestPerGap`] only each gap's
/// best insertion, of the 32 best gaps, against every removal. The subset stays feasible and
/// ascending and its bound never rises. `O(T + (F + k) log F)` per round, `F <= T` the
/// insertions kept.
fn exchange_moves(bounds: &BandedBounds, nodes: &Nodes, sel: &mut Vec<usize>, how: Exchange) {
    let t_len = nodes.prob.t_len;
    let end = t_len + 1;
    let budget = nodes.prob.budget;
    let rounds = (20_000_000 / t_len.max(1)).clamp(16, 1_000);
    for _ in 0..rounds {
        let spent: u64 = sel.iter().map(|&x| nodes.unit[x + 1]).sum();
        let mut path = Vec::with_capacity(sel.len() + 2);
        path.push(0);
        path.extend(sel.iter().map(|&x| x + 1));
        path.push(end);
        // The largest size an insertion can have: the unspent budget plus the largest size of
        // an image that may go out.
        let out_max = sel.iter().filter(|&&x| !nodes.forced[x + 1]).map(|&x| nodes.unit[x + 1]);
        let cap = (budget - spent).saturating_add(out_max.max().unwrap_or(0));
        // Insertions (gain, size, node, gap), largest gain first.
        let mut ins: Vec<(f64, u64, usize, usize)> = Vec::new();
        let mut gap_ins: Vec<(u64, f64, usize)> = Vec::new();
        for (g, w) in path.windows(2).enumerate() {
            let (p, q) = (w[0], w[1]);
            let whole = bounds.node_bound(p, q);
            gap_ins.clear();
            for m in p + 1..q {
                if nodes.cand[m] && nodes.unit[m] <= cap {
                    let gain = whole - bounds.node_bound(p, m) - bounds.node_bound(m, q);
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
                    let best = gap_ins.iter().fold(None, |b: Option<&(u64, f64, usize)>, e| {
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
                let loss =
                    bounds.node_bound(p, q) - bounds.node_bound(p, n) - bounds.node_bound(n, q);
                (loss, i)
            })
            .collect();
        // Exchanges that gain more than rounding: (net gain, out index, in node, in gap).
        let eps = 1e-12 * bounds.subset_bound(sel).abs().max(1.0);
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
                ins.truncate(32);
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
enum Exchange {
    Pareto,
    BestPerGap,
}

/// Splices `few` (used below the target) and `many` (above it): `few` before `v`, `many` from
/// `v` on, for the first image `v` of `many` at which the spliced use is within `target`.
/// For a count budget the use falls by at most one per step, so it hits `target` exactly; on a
/// Monge cost the splice of two paths optimal at one price is optimal at it too (uncrossing
/// nested edges does not raise the cost).
fn splice(nodes: &Nodes, few: &[usize], many: &[usize], target: u64) -> Option<Vec<usize>> {
    let unit = |x: usize| nodes.unit[x + 1];
    let mut suffix: u64 = many.iter().map(|&x| unit(x)).sum();
    let mut prefix: u64 = 0;
    let mut i = 0;
    for (j, &v) in many.iter().enumerate() {
        while i < few.len() && few[i] < v {
            prefix += unit(few[i]);
            i += 1;
        }
        if prefix + suffix <= target {
            let mut out = few[..i].to_vec();
            out.extend_from_slice(&many[j..]);
            return Some(out);
        }
        suffix -= unit(v);
    }
    None
}

/// Searches the price for one band. `V(lam) - lam * target` is a lower bound on the optimum
/// for every `lam` (every `lam >= 0` for a cost budget); the search keeps the best one.
fn search_price(bounds: &BandedBounds, nodes: &Nodes, tol: f64, hint: Option<f64>) -> BandOutcome {
    let prob = nodes.prob;
    let target = prob.budget;
    let is_count = prob.is_count;
    let mut dp = Dp::new(bounds.t_len);
    let mut lb = f64::NEG_INFINITY;
    let mut eval = |lam: f64, lb: &mut f64| {
        let r = dp.solve(bounds, nodes, lam);
        *lb = lb.max(r.value - lam * target as f64);
        r
    };
    // At `used == target` the minimiser meets the budget exactly and `LB = L(S)`.
    let hits = |r: &Priced| r.used == target;
    // Bracket: `lo` uses more than the target, `hi` at most (for a count budget, less).
    let step0 = hint.map_or(1.0, |h| (h.abs() * 1e-3).max(1e-9));
    let start = hint.unwrap_or(if is_count { 1.0 } else { 0.0 });
    let start = if is_count { start } else { start.max(0.0) };
    let r0 = eval(start, &mut lb);
    if hits(&r0) || (!is_count && start == 0.0 && r0.used <= target) {
        return BandOutcome { candidates: vec![r0.images], lower_bound: lb, lam: start };
    }
    let (mut lo, mut hi);
    let mut step = step0;
    if r0.used > target {
        lo = r0;
        loop {
            let r = eval(lo.lam + step, &mut lb);
            step *= 2.0;
            if r.used <= target {
                hi = r;
                break;
            }
            lo = r;
            if step > 1e300 {
                hi = lo.clone();
                break;
            }
        }
    } else {
        hi = r0;
        loop {
            let mut lam = hi.lam - step;
            if !is_count && lam < 0.0 {
                lam = 0.0;
            }
            step *= 2.0;
            let r = eval(lam, &mut lb);
            if r.used > target {
                lo = r;
                break;
            }
            hi = r;
            if !is_count && lam == 0.0 {
                // Everything the priced problem wants fits at price 0.
                return BandOutcome { candidates: vec![hi.images], lower_bound: lb, lam: 0.0 };
            }
            if step > 1e300 {
                lo = hi.clone();
                break;
            }
        }
    }
    for _ in 0..200 {
        if hits(&lo) {
            return BandOutcome { candidates: vec![lo.images], lower_bound: lb, lam: lo.lam };
        }
        if hits(&hi) {
            return BandOutcome { candidates: vec![hi.images], lower_bound: lb, lam: hi.lam };
        }
        let width = hi.lam - lo.lam;
        // Within the bracket the concave LB(lam) can rise by at most width * (used spread).
        let spread = lo.used.saturating_sub(hi.used) as f64;
        let scale = lo.lam.abs().max(hi.lam.abs()).max(1e-300);
        if width * spread <= tol * 1e-3 || width <= 4.0 * f64::EPSILON * scale {
            break;
        }
        let mid = lo.lam + 0.5 * width;
        let r = eval(mid, &mut lb);
        if r.used > target {
            lo = r;
        } else {
            hi = r;
        }
    }
    let mut candidates = vec![hi.images.clone()];
    if let Some(sp) = splice(nodes, &hi.images, &lo.images, target) {
        candidates.push(sp);
    }
    BandOutcome { candidates, lower_bound: lb, lam: hi.lam }
}

/// The certified banded route: a subset within `budget` with its exact `ER`, a proven lower
/// bound on the optimum and their gap.
///
/// # Method
/// 1. [`BandedBounds`] for a half-width `w`.
/// 2. For a price `lam` per image (per unit of cost for a cost budget), one left-to-right DP
///    gives `V(lam) = min_S sum L(segments of S) + lam |S|`, in `O(T w)`. Weak duality:
///    `V(lam) - lam k <= min_{|S| = k} sum L <= min_{|S| = k} ER(S) = OPT` for every `lam`
///    (every `lam >= 0` against `cost(S) <= B`). Bisection on `lam` finds the price at which
///    the minimiser's count crosses `k`; the two minimisers on either side are spliced into one
///    of exactly `k` images.
/// 3. The returned subset is scored exactly, `ER(S)` in `O(T d^3)`; `OPT` lies in
///    `[LB, ER(S)]`.
/// 4. While the gap exceeds the tolerance, `w` doubles (up to what `max_memory` allows, or the
///    whole traverse), unless doubling stopped shrinking the gap; [`Certified::band_stop`] says
///    which of these ended the search.
///
/// Required, excluded and known images are handled as in [`super::optimal`].
///
/// # Complexity
/// `O(T w d^3)` for the bounds and `O(T w)` per price tried (tens of prices), for each band
/// tried; `O(T w)` memory.
///
/// ```
/// use downlink_core::hmm::{posterior_chain, Evidence, Hmm};
/// use downlink_core::select::{optimal, optimal_banded, Budget, Constraints, RouteOptions, SegmentCosts};
/// let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
/// let ev = Evidence::from_symbols(&hmm, &[0, 0, 1, 1, 1, 0, 1, 1, 0, 0, 0, 1]).unwrap();
/// let chain = posterior_chain(&hmm, &ev).unwrap();
/// let none = Constraints::default();
/// let opts = RouteOptions { tolerance_bits: Some(1e-12), ..RouteOptions::default() };
/// let banded = optimal_banded(&chain, &Budget::Count(3), &none, &opts).unwrap();
/// let exact = optimal(&SegmentCosts::compute(&chain), &Budget::Count(3), &none).unwrap();
/// assert!(banded.lower_bound_bits <= exact.expected_residual_entropy_bits + 1e-12);
/// assert!(banded.gap_bits <= 1e-9);
/// let er = banded.selection.expected_residual_entropy_bits;
/// assert!((er - exact.expected_residual_entropy_bits).abs() < 1e-9);
/// ```
///
/// # Errors
/// [`SelectError`] for a budget or constraints the traverse cannot meet, or bad options.
pub fn optimal_banded(
    chain: &PosteriorChain,
    budget: &Budget,
    constraints: &Constraints,
    options: &RouteOptions,
) -> Result<Certified, SelectError> {
    options.validate()?;
    let prob = Problem::new(chain.known(), budget, constraints)?;
    let t = chain.len();
    let prior: f64 = chain.marginal_entropies().iter().sum();
    let tol = options.tolerance_for(prior);
    let nodes = Nodes::new(&prob);
    // Widest band: the whole traverse (every segment exact), or what the memory limit allows.
    let full = t.div_ceil(2).max(1);
    let mut w_max = full;
    while w_max > 1 && BandedBounds::memory_bytes(t, w_max) > options.max_memory {
        w_max /= 2;
    }
    let mut w = options.initial_band.min(w_max);
    let mut best: Option<(Vec<usize>, f64)> = None;
    let mut lb = 0.0f64; // ER >= 0
    let mut hint = None;
    let mut prev_gap = f64::INFINITY;
    let stop = loop {
        let bounds = BandedBounds::compute(chain, w);
        let out = search_price(&bounds, &nodes, tol, hint);
        hint = Some(out.lam);
        lb = lb.max(out.lower_bound);
        let mut cands = out.candidates;
        // `sel` with images added by greedy on the bounds while they fit the budget.
        let fill = |sel: Vec<usize>| -> Result<Vec<usize>, SelectError> {
            let cons = Constraints { must: sel, must_not: constraints.must_not.clone() };
            Ok(super::greedy_banded(chain, &bounds, budget, &cons)?.selected)
        };
        if prob.is_count {
            // A count budget returns exactly k images: the side with fewer is completed by
            // greedy on the bounds (more images never raise ER).
            for c in cands.iter_mut().filter(|c| (c.len() as u64) < prob.budget) {
                *c = fill(std::mem::take(c))?;
            }
        } else {
            // A cost budget: the splice is not optimal even on exact costs (sizes differ), so each
            // feasible candidate is also improved locally on the bounds: shifts, a fill, then
            // each of the two exchange searches (they land in different local optima; both are
            // kept as candidates) followed by a fill and shifts.
            let mut improved = Vec::new();
            for c in cands.iter().filter(|c| prob.fits(budget, c)) {
                let mut c = c.clone();
                shift_moves(&bounds, &nodes, &mut c);
                let mut c = fill(c)?;
                shift_moves(&bounds, &nodes, &mut c);
                for how in [Exchange::Pareto, Exchange::BestPerGap] {
                    let mut e = c.clone();
                    exchange_moves(&bounds, &nodes, &mut e, how);
                    let mut e = fill(e)?;
                    shift_moves(&bounds, &nodes, &mut e);
                    improved.push(e);
                }
            }
            cands.extend(improved);
        }
        for cand in cands {
            if !prob.fits(budget, &cand) {
                continue;
            }
            let er = expected_residual_entropy(chain, &cand)?;
            if best.as_ref().is_none_or(|(_, b)| er < *b) {
                best = Some((cand, er));
            }
        }
        let (sel, er) = best.as_ref().expect("the feasible side of the bracket fits");
        let gap = (er - lb).max(0.0);
        let slack = er - bounds.subset_bound(sel);
        let stalled = gap > 0.9 * prev_gap && slack < 0.1 * gap;
        if gap <= tol {
            break BandStop::WithinTolerance;
        }
        if stalled || w >= full {
            break BandStop::Stalled;
        }
        if w >= w_max {
            break BandStop::MemoryLimit;
        }
        prev_gap = gap;
        w = (2 * w).min(w_max);
    };
    let (selected, er) = best.expect("at least one band was tried");
    let lower = lb.min(er);
    Ok(Certified {
        selection: Selection { selected, expected_residual_entropy_bits: er },
        exact: false,
        lower_bound_bits: lower,
        gap_bits: er - lower,
        band: Some(w),
        band_stop: Some(stop),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hmm::{posterior_chain, Evidence, Hmm};
    use rand::{Rng, SeedableRng};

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
            let symbols: Vec<usize> = (0..t_len).map(|_| rng.gen_range(0..2 + case % 3)).collect();
            let chain =
                posterior_chain(&hmm, &Evidence::from_symbols(&hmm, &symbols).unwrap()).unwrap();
            let costs: Vec<u64> = (0..t_len).map(|_| rng.gen_range(1..9)).collect();
            let budget = Budget::Cost { costs: costs.clone(), budget: 4 * t_len as u64 / 3 };
            let must = vec![t_len / 2];
            let must_not = vec![t_len / 3];
            let cons = Constraints { must: must.clone(), must_not: must_not.clone() };
            let prob = Problem::new(chain.known(), &budget, &cons).unwrap();
            let nodes = Nodes::new(&prob);
            let bounds = BandedBounds::compute(&chain, 1 + case % 5);
            // A feasible start: the required image, then every third free image while it fits.
            let mut sel = must.clone();
            let mut spent = costs[t_len / 2];
            for t in (0..t_len).step_by(3) {
                if t != t_len / 2 && t != t_len / 3 && spent + costs[t] <= 4 * t_len as u64 / 3 {
                    sel.push(t);
                    spent += costs[t];
                }
            }
            sel.sort_unstable();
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
