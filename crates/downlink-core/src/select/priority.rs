//! The order in which to send a returned set, so that a pass cut short still brings home as
//! much as it can.
//!
//! # Method
//! Let `S = {s_1 < ... < s_k}` be the returned set and `P_j` the first `j` images of an order
//! of `S` (`P_0` empty). A pass cut after `j` images leaves `ER(P_j)` bits expected, so every
//! prefix should have a small `ER`. On a chain `ER` is a sum of segment costs between
//! consecutive returned images (virtual ends `-1` and `T` included; [`super`]), so adding `s`
//! to `P` between its neighbours `a < s < b` in `P` changes it by exactly
//!
//! ```text
//! ER(P ∪ {s}) = ER(P) - c(a, b) + c(a, s) + c(s, b),
//! ```
//!
//! three look-ups. The order is built greedily on that gain: with `w(s) = 1` for a count
//! budget and `w(s)` the image's size for a cost budget,
//!
//! ```text
//! o_j = argmax_{s in S \ P_{j-1}} [ER(P_{j-1}) - ER(P_{j-1} ∪ {s})] / w(s),
//! ```
//!
//! ties (within `1e-12` relative) to the smaller index. A pass cut short by size delivers the
//! longest prefix that fits, so an image is worth its drop in `ER` per unit of the budget it
//! uses (the density rule of budgeted greedy maximisation: Khuller, Moss and Naor 1999; Krause
//! and Guestrin 2005); with equal sizes it is the drop itself.
//!
//! **Required images first.** The images of [`Constraints::must`] come first, in the same
//! greedy order among themselves, then the others: every prefix of at least `|M|` images then
//! meets the constraints and is a valid plan of its size.
//!
//! **The best subset of every size.** With the segment-cost table and a count budget, the exact
//! optimum `OPT(j) = min { ER(A) : |A| = j, A admissible }` ([`optimal`] with
//! `Budget::Count(j)` and the same constraints) is computed for every `j <= k` and reported
//! beside `ER(P_j)`; `ER(P_j) >= OPT(j)` always, with equality at `j = k` when `S` is the
//! optimum. The optimal subsets of consecutive sizes are not nested in general (one image is
//! best in the middle of a run without evidence, two near its quarters), so no order need
//! reach `OPT(j)` at every `j`; [`PriorityOrder::optima_nested`] says whether they are. Where
//! they are nested and inside `S`, the greedy order meets them: if `P_{j-1} = A_{j-1}` (the
//! optimal `(j-1)`-subset) and `A_j = A_{j-1} ∪ {e}` with `e` in `S`, then `e` is the best
//! single addition to `P_{j-1}` among all images, so among `S` too, and greedy takes it (up to
//! ties); from `A_{|M|} = M` on, every prefix of such a run is optimal, and all of them are
//! when the optima are nested up to `k` and `S` is the optimum.
//!
//! # Complexity
//! Greedy: `O(k^2)` segment-cost look-ups. The costs come from the [`SegmentCosts`] table
//! ([`priority_order`], `O(1)` a look-up) or, without it, from the posterior chain
//! ([`priority_order_chain`]): the `(k + 2)(k + 1) / 2` costs between the returned images are
//! computed in `O(k T d^3)` time and `O(k^2 + T)` memory. The optima are `k + 1` runs of
//! [`optimal`], `O(min(T^2 + j T, j T log T))` each, made only when their estimated work
//! (`sum_j min(T^2 / 2 + 2 j T, j T log2 T)` additions) is at most [`OPTIMA_MAX_WORK`].
//!
//! # References
//! * D. R. Thompson, T. Smith, D. Wettergreen, ICRA 2008 (the seed paper): `ER(S)`.
//! * A. Krause, C. Guestrin, "Optimal nonmyopic value of information in graphical models",
//!   IJCAI 2005 (the chain decomposition), and "A note on the budgeted maximization of
//!   submodular functions", CMU-CALD-05-103, 2005.
//! * S. Khuller, A. Moss, J. Naor, "The budgeted maximum coverage problem", Information
//!   Processing Letters 70, 1999.
//!
//! ```
//! use downlink_core::hmm::{posterior_chain, Evidence, Hmm};
//! use downlink_core::select::{optimal, priority_order, Budget, Constraints, SegmentCosts};
//! use downlink_core::Matrix;
//! // Twelve images whose classifications say nothing (every likelihood 0.5).
//! let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
//! let ev = Evidence::from_likelihoods(&hmm, Matrix::from_vec(12, 2, vec![0.5; 24]).unwrap());
//! let costs = SegmentCosts::compute(&posterior_chain(&hmm, &ev.unwrap()).unwrap());
//! let none = Constraints::default();
//! let budget = Budget::Count(2);
//! let best = optimal(&costs, &budget, &none).unwrap();
//! let order = priority_order(&costs, &best.selected, &budget, &none).unwrap();
//! // One image is best in the middle, two near the quarters: the optima are not nested.
//! assert_eq!(optimal(&costs, &Budget::Count(1), &none).unwrap().selected, vec![5]);
//! assert_eq!(best.selected, vec![3, 9]);
//! assert_eq!(order.optima_nested, Some(false));
//! let last = order.prefix.last().unwrap();
//! assert!((last.er_bits - best.expected_residual_entropy_bits).abs() < 1e-9);
//! // So the first image sent cannot be as good as the best single image.
//! let first = &order.prefix[1];
//! assert!(first.er_bits > first.optimal_er_bits.unwrap() + 0.1);
//! ```

use super::evaluate::sorted_subset;
use super::segment_costs::g_row_upto;
use super::{optimal, segment_entropies, Budget, Constraints, Prepared, SegmentCosts};
use super::{SelectError, Selection};
use crate::hmm::PosteriorChain;
use serde::{Deserialize, Serialize};

/// The most estimated additions spent on the optimum of every prefix size; above it
/// [`PrefixPoint::optimal_er_bits`] is `None`. Measured at 3 to 8 ns an estimated addition
/// (`T` = 2,000 to 10,000), this is about a second on one core: `T = 5,000, k = 50` is within
/// it (`8e7`), `T = 8,000, k = 100` is not (`5e8`).
pub const OPTIMA_MAX_WORK: f64 = 2e8;

/// Relative margin within which two scores count as tied (then the smaller index wins).
const TIE: f64 = 1e-12;

/// One point of the prefix curve: the first `images` images of the order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PrefixPoint {
    /// `j`, the number of images sent.
    pub images: usize,
    /// `ER(P_j)` in bits: the expected residual entropy if the pass stops after them.
    pub er_bits: f64,
    /// `OPT(j)` in bits: the least `ER` of any admissible `j`-image subset, when computed
    /// (count budget, segment-cost table, within [`OPTIMA_MAX_WORK`]) and when one exists (not
    /// below the number of required images).
    pub optimal_er_bits: Option<f64>,
    /// Total size of the first `j` images, for a cost budget (`None` for a count budget).
    pub cost: Option<u64>,
}

/// An order of the returned set and its prefix curve ([module documentation](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct PriorityOrder {
    /// The returned images in the order to send them.
    pub order: Vec<usize>,
    /// `k + 1` points, `j = 0..=k`: `ER(P_0) = ER({})` first, `ER(S)` last.
    pub prefix: Vec<PrefixPoint>,
    /// Whether the optimal subsets of consecutive sizes (from the number of required images up
    /// to `k`) are nested, as [`optimal`] returns them; `None` when they were not computed.
    pub optima_nested: Option<bool>,
}

impl PriorityOrder {
    /// The 1-based rank of every image of a traverse of `len` images (1 = send first), `None`
    /// for the images not returned (and for ranks of images at or beyond `len`). `O(len + k)`.
    pub fn ranks(&self, len: usize) -> Vec<Option<usize>> {
        let mut out = vec![None; len];
        for (r, &t) in self.order.iter().enumerate() {
            if let Some(slot) = out.get_mut(t) {
                *slot = Some(r + 1);
            }
        }
        out
    }
}

/// The priority order of `selected` (any order, no duplicates) from the segment-cost table,
/// with the optimum of every prefix size for a count budget (see the
/// [module documentation](self)). `budget` gives the images' sizes (a count budget: all 1);
/// its total is not used, the order is of `selected` whatever its size.
///
/// # Errors
/// [`SelectError`] for an index out of range or listed twice (in `selected` or the
/// constraints), a required image missing from `selected` or an excluded one in it, costs of
/// the wrong length or a zero cost.
///
/// # Complexity
/// `O(k^2)` look-ups, plus the optima (at most [`OPTIMA_MAX_WORK`] additions).
pub fn priority_order(
    costs: &SegmentCosts,
    selected: &[usize],
    budget: &Budget,
    constraints: &Constraints,
) -> Result<PriorityOrder, SelectError> {
    let setup = Setup::new(costs.len(), selected, budget, constraints)?;
    let optima = match budget {
        Budget::Count(_) => optima(costs, setup.sorted.len(), constraints),
        Budget::Cost { .. } => None,
    };
    let table = NodeCosts::Table { costs, images: &setup.sorted };
    Ok(setup.order(&table, optima))
}

/// The priority order of `selected` without the segment-cost table: the costs between the
/// returned images only, from the posterior chain, and no optima
/// ([`PrefixPoint::optimal_er_bits`] is `None`). Same order and values as [`priority_order`]
/// (to rounding) when that one has no optima to use.
///
/// # Errors
/// As [`priority_order`].
///
/// # Complexity
/// `O(k T d^3)` time, `O(k^2 + T)` memory, then `O(k^2)`.
pub fn priority_order_chain(
    chain: &PosteriorChain,
    selected: &[usize],
    budget: &Budget,
    constraints: &Constraints,
) -> Result<PriorityOrder, SelectError> {
    let setup = Setup::new(chain.len(), selected, budget, constraints)?;
    let table = NodeCosts::Restricted(restricted_costs(chain, &setup.sorted));
    Ok(setup.order(&table, None))
}

impl Prepared<'_> {
    /// The priority order of `selected`: [`priority_order`] on the segment-cost table when it
    /// has been built (by `optimal` or `greedy` on the exact route), otherwise
    /// [`priority_order_chain`], so that a traverse on the banded route never builds it.
    ///
    /// # Errors
    /// As [`priority_order`].
    pub fn priority_order(
        &self,
        selected: &[usize],
        budget: &Budget,
        constraints: &Constraints,
    ) -> Result<PriorityOrder, SelectError> {
        if self.costs_built() {
            priority_order(self.costs(), selected, budget, constraints)
        } else {
            priority_order_chain(self.chain(), selected, budget, constraints)
        }
    }
}

/// The checked inputs: the returned set sorted, and per node (`0` = virtual start, `i + 1` =
/// image `sorted[i]`, `k + 1` = virtual end) whether it is required and its size.
struct Setup {
    sorted: Vec<usize>,
    forced: Vec<bool>,
    weight: Vec<u64>,
    cost_budget: bool,
}

impl Setup {
    fn new(
        len: usize,
        selected: &[usize],
        budget: &Budget,
        constraints: &Constraints,
    ) -> Result<Self, SelectError> {
        let sorted = sorted_subset(selected, len)?;
        let must = sorted_subset(&constraints.must, len)?;
        let must_not = sorted_subset(&constraints.must_not, len)?;
        if let Some(&index) = must.iter().find(|m| sorted.binary_search(m).is_err()) {
            return Err(SelectError::Conflict {
                index,
                reason: "it is required but not in the returned set",
            });
        }
        if let Some(&index) = must_not.iter().find(|m| sorted.binary_search(m).is_ok()) {
            return Err(SelectError::Conflict {
                index,
                reason: "it is excluded but in the returned set",
            });
        }
        if let Budget::Cost { costs, .. } = budget {
            if costs.len() != len {
                return Err(SelectError::BadCosts(format!(
                    "{} costs for {len} images",
                    costs.len()
                )));
            }
            if let Some(t) = costs.iter().position(|&c| c == 0) {
                return Err(SelectError::BadCosts(format!(
                    "image {t} has cost 0; costs must be positive integers"
                )));
            }
        }
        let mut forced = vec![false; sorted.len() + 2];
        let mut weight = vec![1; sorted.len() + 2];
        for (i, &s) in sorted.iter().enumerate() {
            forced[i + 1] = must.binary_search(&s).is_ok();
            weight[i + 1] = budget.image_cost(s);
        }
        Ok(Self { sorted, forced, weight, cost_budget: matches!(budget, Budget::Cost { .. }) })
    }

    /// The order and its prefix curve on `costs`, with the optima when given.
    fn order(
        &self,
        costs: &NodeCosts<'_>,
        optima: Option<Vec<Option<Selection>>>,
    ) -> PriorityOrder {
        let k = self.sorted.len();
        let mut taken = Prefix::new(costs, k);
        let mut best = Vec::with_capacity(k);
        self.greedy(&mut taken, &mut best, true);
        self.greedy(&mut taken, &mut best, false);
        let prior = costs.get(0, k + 1);
        let mut prefix = Vec::with_capacity(k + 1);
        let mut spent = 0u64;
        let optimum = |j: usize| {
            let sel = optima.as_ref().and_then(|o| o.get(j)).and_then(Option::as_ref);
            sel.map(|s| s.expected_residual_entropy_bits)
        };
        let cost = |spent: u64| self.cost_budget.then_some(spent);
        prefix.push(PrefixPoint {
            images: 0,
            er_bits: prior,
            optimal_er_bits: optimum(0),
            cost: cost(0),
        });
        for (j, &(v, er)) in best.iter().enumerate() {
            spent = spent.saturating_add(self.weight[v]);
            prefix.push(PrefixPoint {
                images: j + 1,
                er_bits: er,
                optimal_er_bits: optimum(j + 1),
                cost: cost(spent),
            });
        }
        let optima_nested = optima.as_deref().map(nested);
        PriorityOrder {
            order: best.iter().map(|&(v, _)| self.sorted[v - 1]).collect(),
            prefix,
            optima_nested,
        }
    }

    /// Adds images to `prefix` greedily (required images only with `forced_only`), recording
    /// each node with the `ER` after it.
    fn greedy(&self, prefix: &mut Prefix<'_>, steps: &mut Vec<(usize, f64)>, forced_only: bool) {
        let k = self.sorted.len();
        loop {
            let mut best: Option<(usize, f64)> = None;
            for v in 1..=k {
                if prefix.taken[v] || (forced_only && !self.forced[v]) {
                    continue;
                }
                let score = prefix.gain(v) / self.weight[v] as f64;
                if best.is_none_or(|(_, b)| score > b + TIE * (1.0 + b.abs())) {
                    best = Some((v, score));
                }
            }
            let Some((v, _)) = best else { return };
            let er = prefix.take(v);
            steps.push((v, er));
        }
    }
}

/// Whether every two optimal subsets of consecutive sizes (both existing) are nested.
fn nested(optima: &[Option<Selection>]) -> bool {
    optima.windows(2).all(|w| match (&w[0], &w[1]) {
        (Some(a), Some(b)) => a.selected.iter().all(|s| b.selected.binary_search(s).is_ok()),
        _ => true,
    })
}

/// `OPT(j)` for `j = 0..=k` by [`optimal`] (`None` where no subset is admissible), or `None`
/// when the estimated work exceeds [`OPTIMA_MAX_WORK`].
fn optima(
    costs: &SegmentCosts,
    k: usize,
    constraints: &Constraints,
) -> Option<Vec<Option<Selection>>> {
    let n = costs.len() as f64;
    let log = n.max(2.0).log2();
    let work: f64 =
        (1..=k).map(|j| j as f64).map(|j| (n * n / 2.0 + 2.0 * j * n).min(j * n * log)).sum();
    if work > OPTIMA_MAX_WORK {
        return None;
    }
    Some((0..=k).map(|j| optimal(costs, &Budget::Count(j), constraints).ok()).collect())
}

/// Segment costs between nodes (`0` = virtual start, `i + 1` = image `images[i]`, `k + 1` =
/// virtual end).
enum NodeCosts<'a> {
    /// Look-ups in the full table.
    Table { costs: &'a SegmentCosts, images: &'a [usize] },
    /// The costs between nodes only, packed by end node ([`restricted_costs`]).
    Restricted(Vec<f64>),
}

impl NodeCosts<'_> {
    /// `c` between nodes `u < v`.
    fn get(&self, u: usize, v: usize) -> f64 {
        match self {
            NodeCosts::Table { costs, images } => {
                let image = |n: usize| n.checked_sub(1).and_then(|i| images.get(i).copied());
                costs.cost(image(u), image(v))
            }
            NodeCosts::Restricted(c) => c[packed(u, v)],
        }
    }
}

/// Offset of the pair `u < v` in a triangle packed by end node.
fn packed(u: usize, v: usize) -> usize {
    v * (v - 1) / 2 + u
}

/// A prefix `P` of the order: which nodes it holds, each other node's neighbours in it, and
/// `ER(P)`.
struct Prefix<'a> {
    costs: &'a NodeCosts<'a>,
    taken: Vec<bool>,
    left: Vec<usize>,
    right: Vec<usize>,
    er: f64,
}

impl<'a> Prefix<'a> {
    /// The empty prefix over `k` images: `ER = c(-1, T)`.
    fn new(costs: &'a NodeCosts<'a>, k: usize) -> Self {
        let mut taken = vec![false; k + 2];
        taken[0] = true;
        taken[k + 1] = true;
        Self {
            costs,
            taken,
            left: vec![0; k + 2],
            right: vec![k + 1; k + 2],
            er: costs.get(0, k + 1),
        }
    }

    /// `ER(P) - ER(P ∪ {v})` for a node `v` not in `P`.
    fn gain(&self, v: usize) -> f64 {
        let (a, b) = (self.left[v], self.right[v]);
        self.costs.get(a, b) - self.costs.get(a, v) - self.costs.get(v, b)
    }

    /// Adds node `v` and returns the new `ER(P)`. `O(b - a)` for its neighbours `a < v < b`.
    fn take(&mut self, v: usize) -> f64 {
        let (a, b) = (self.left[v], self.right[v]);
        self.er = (self.er - self.gain(v)).max(0.0);
        self.right[a + 1..v].fill(v);
        self.left[v + 1..b].fill(v);
        self.taken[v] = true;
        self.er
    }
}

/// The segment costs between the nodes of `images` (sorted), packed by end node, from the
/// chain: with `G(a, t) = H(X_t | X_a, C)` and `R(t, b) = H(X_t | X_b, C)`,
///
/// ```text
/// c(a, b)  = sum_{a<t<b} G(a, t) + sum_{a<t<b} G(t, b) - (b - a - 1) G(a, b),
/// G(t, b)  = R(t, b) + H(X_b | C) - H(X_t | C)                       (Bayes),
/// c(-1, b) = sum_{t<b} R(t, b),   c(a, T) = sum_{a<t<T} G(a, t),   c(-1, T) = sum_t H(X_t | C),
/// ```
///
/// `R(., b)` from [`segment_entropies`] without a left end, `G(a, .)` by forward propagation.
/// `O(k T d^3)` time, `O(k^2 + T)` memory.
fn restricted_costs(chain: &PosteriorChain, images: &[usize]) -> Vec<f64> {
    let t_len = chain.len();
    let k = images.len();
    let ent = chain.marginal_entropies();
    let mut c = vec![0.0; packed(0, k + 1) + k + 1];
    for v in 1..=k {
        let b = images[v - 1];
        let r = segment_entropies(chain, None, Some(b));
        let (mut back, mut from_start) = (0.0, 0.0);
        let mut u = v - 1;
        for t in (0..b).rev() {
            if u >= 1 && images[u - 1] == t {
                c[packed(u, v)] = back;
                u -= 1;
            }
            back += r[t] + ent[b] - ent[t];
            from_start += r[t];
        }
        c[packed(0, v)] = from_start.max(0.0);
    }
    for u in 1..=k {
        let a = images[u - 1];
        let g = g_row_upto(chain, &ent, a, t_len);
        let mut forward = 0.0;
        let mut next = a + 1;
        for v in u + 1..=k {
            let b = images[v - 1];
            for t in next..b {
                forward += g[t - a - 1];
            }
            next = b;
            let cost = c[packed(u, v)] + forward - (b - a - 1) as f64 * g[b - a - 1];
            c[packed(u, v)] = cost.max(0.0);
        }
        forward += g[next - a - 1..].iter().sum::<f64>();
        c[packed(u, k + 1)] = forward.max(0.0);
    }
    c[packed(0, k + 1)] = ent.iter().sum();
    c
}
