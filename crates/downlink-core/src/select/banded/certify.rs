//! [`optimal_banded`]: bounds, priced DP, local search and exact scoring, with the band
//! widened until the certificate closes.

use super::super::evaluate::expected_residual_entropy;
use super::super::problem::Problem;
use super::super::{Budget, Constraints, SelectError, Selection};
use super::bounds::BandedBounds;
use super::knapsack::knapsack_moves;
use super::labels::{least_bound, LABEL_BYTES};
use super::local_search::{exchange_moves, shift_moves, Exchange};
use super::nodes::Nodes;
use super::priced::search_price;
use super::route::{BandStop, Certified, RouteOptions};
use crate::hmm::PosteriorChain;

/// The band is taken as stalled when a doubling left more than this fraction of the gap...
const STALL_GAP: f64 = 0.9;

/// ...and the returned subset's own bound is within this fraction of the gap of its `ER`: what
/// is left of the gap then lies between the price (Lagrangian) bound and the subsets found, which
/// a wider band does not close.
const STALL_SLACK: f64 = 0.1;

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
/// 3. Under a cost budget the candidates are improved on the bounds: shifts, exchanges, and
///    rounds of a multiple-choice knapsack over independent window rewrites that spend the
///    unspent budget at the least rise of the bound. While the gap stays open, and the traverse
///    is short enough (up to about 28,000 images), label setting over (node, size) pruned by the
///    Lagrangian completion bound gives `min { bound(S) : cost(S) <= B }` itself, a lower bound
///    at least `LB`, and a subset attaining it.
/// 4. The returned subset is scored exactly, `ER(S)` in `O(T d^3)`; `OPT` lies in
///    `[LB, ER(S)]`.
/// 5. While the gap exceeds the tolerance, `w` doubles (up to what `max_memory` allows, or the
///    whole traverse), unless doubling stopped shrinking the gap; [`Certified::band_stop`] says
///    which of these ended the search.
///
/// Required, excluded and known images are handled as in [`optimal`](super::super::optimal).
///
/// # Complexity
/// `O(T w d^3)` for the bounds and `O(T w)` per price tried (tens of prices), for each band
/// tried; `O(T w)` memory. Under a cost budget, `O(k P + G C W)` per knapsack round (`k`
/// images, `P <= 96^2 / 2` rewrites per window, `G = 64` windows of `W <= 8` options over
/// `C <= 2^18` cells; at most 8 rounds on two candidates) and, where it runs, `O(sum (f(n) - n)
/// + N log N)` for the label setting (`f(n)` the next required node, `N <= 3e6` labels).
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
    let must = prob.must();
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
    // Keeps `cand` when it is feasible and its exact ER is the best so far. Every candidate
    // holds the required images and fits by construction; one that did not would never be
    // returned.
    let consider = |best: &mut Option<(Vec<usize>, f64)>, cand: Vec<usize>| {
        if !prob.fits(budget, &cand) || must.iter().any(|m| cand.binary_search(m).is_err()) {
            return Ok::<bool, SelectError>(false);
        }
        let er = expected_residual_entropy(chain, &cand)?;
        if best.as_ref().is_none_or(|(_, b)| er < *b) {
            *best = Some((cand, er));
        }
        Ok(true)
    };
    let stop = loop {
        let bounds = BandedBounds::compute(chain, w);
        let out = search_price(&bounds, &nodes, tol, hint);
        hint = Some(out.lam);
        lb = lb.max(out.lower_bound);
        let mut cands = out.candidates;
        // `sel` with images added by greedy on the bounds while they fit the budget.
        let fill = |sel: Vec<usize>| -> Result<Vec<usize>, SelectError> {
            let cons = Constraints { must: sel, must_not: constraints.must_not.clone() };
            Ok(super::super::greedy_banded(chain, &bounds, budget, &cons)?.selected)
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
            // Then the knapsack step on the priced minimiser and on the candidate of least
            // bound: the unspent budget spent to the byte (or freed) at the least bound.
            let feasible: Vec<&Vec<usize>> =
                cands.iter().filter(|c| prob.fits(budget, c)).collect();
            let bound_of = |c: &[usize]| bounds.subset_bound(c);
            let least = feasible.iter().min_by(|a, b| bound_of(a).total_cmp(&bound_of(b)));
            let mut picks: Vec<Vec<usize>> =
                feasible.first().map(|c| (*c).clone()).into_iter().collect();
            if let Some(c) = least {
                picks.push((*c).clone());
            }
            let limit = least.map_or(tol, |c| (bound_of(c) - out.lower_bound).max(tol));
            for mut c in picks {
                knapsack_moves(&bounds, &nodes, out.lb_lam, limit, &mut c);
                shift_moves(&bounds, &nodes, &mut c);
                cands.push(fill(c)?);
            }
        }
        let mut least = f64::INFINITY; // least bound of a feasible candidate
        for cand in cands {
            let bound = bounds.subset_bound(&cand);
            if consider(&mut best, cand)? {
                least = least.min(bound);
            }
        }
        let er = best.as_ref().expect("the feasible side of the bracket fits").1;
        if !prob.is_count && er - lb > tol && least < f64::INFINITY {
            // The price gap is still open: the least bound within the budget by label setting,
            // when the traverse is short enough (a lower bound at least the Lagrangian one).
            // A third of the memory the bounds leave is the labels' allowance (the vectors that
            // hold them may grow to twice their length).
            let room = options.max_memory.saturating_sub(BandedBounds::memory_bytes(t, w)) / 3;
            let max_labels = usize::try_from(room / LABEL_BYTES).unwrap_or(usize::MAX);
            let ls = least_bound(&bounds, &nodes, out.lb_lam, least, max_labels);
            if let Some((exact_lb, path)) = ls {
                lb = lb.max(exact_lb);
                if let Some(path) = path {
                    consider(&mut best, path)?;
                }
            }
        }
        let (sel, er) = best.as_ref().expect("the feasible side of the bracket fits");
        let gap = (er - lb).max(0.0);
        let slack = er - bounds.subset_bound(sel);
        let stalled = gap > STALL_GAP * prev_gap && slack < STALL_SLACK * gap;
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
