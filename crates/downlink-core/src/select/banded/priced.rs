//! The priced DP over the bounds, `V(lam) = min_S sum L(segments of S) + lam cost(S)`, and the
//! search over the price `lam` that gives the lower bound and the candidate subsets.

use super::bounds::BandedBounds;
use super::nodes::Nodes;

/// First step of the price bracket, relative to the previous band's price: the price moves
/// little between bands, so a step of a thousandth of it brackets the budget in a few DP runs.
/// With no previous band the first step is 1 (bits per image), the scale of a segment cost.
const HINT_STEP: f64 = 1e-3;

/// Smallest first step of the bracket (a previous price of 0 must still move).
const MIN_STEP: f64 = 1e-9;

/// Largest bracket step: past it the price already dwarfs any sum of bounds, and the side found
/// so far is taken as the bracket's end.
const MAX_STEP: f64 = 1e300;

/// Most bisection steps of the price: each halves the bracket, and 200 halvings take any
/// bracket in `f64` to adjacent numbers.
const BISECTIONS: usize = 200;

/// The bisection stops when the lower bound can rise by at most this fraction of the tolerance
/// (so the bound is within a thousandth of the tolerance of the best price).
const BOUND_SLACK: f64 = 1e-3;

/// The bisection stops when the bracket is this many `f64` epsilons of the price wide.
const BRACKET_EPSILONS: f64 = 4.0;

/// One solution of the priced problem `min_S sum L(segments of S) + lam cost(S)`.
#[derive(Debug, Clone)]
struct Priced {
    lam: f64,
    /// `V(lam)`.
    value: f64,
    /// Selected images, ascending.
    images: Vec<usize>,
    /// `|S|` (count budget) or `cost(S)`.
    used: u128,
}

/// Reused buffers of the priced DP.
struct Dp {
    value: Vec<f64>,
    used: Vec<u128>,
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
                // With no finite predecessor the node is unreachable; pointing it at the last
                // forced node still keeps any path through it from jumping over that node.
                (f64::INFINITY, floor)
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
            self.used[b] = self.used[arg] + unit;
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
pub(super) struct BandOutcome {
    pub(super) candidates: Vec<Vec<usize>>,
    pub(super) lower_bound: f64,
    /// The price at which `lower_bound` was found.
    pub(super) lb_lam: f64,
    pub(super) lam: f64,
}

/// Splices `few` (used below the target) and `many` (above it): `few` before `v`, `many` from
/// `v` on, for the first image `v` of `many` at which the spliced use is within `target`.
/// For a count budget the use falls by at most one per step, so it hits `target` exactly; on a
/// Monge cost the splice of two paths optimal at one price is optimal at it too (uncrossing
/// nested edges does not raise the cost).
fn splice(nodes: &Nodes, few: &[usize], many: &[usize], target: u128) -> Option<Vec<usize>> {
    let unit = |x: usize| nodes.unit[x + 1];
    let mut suffix: u128 = many.iter().map(|&x| unit(x)).sum();
    let mut prefix: u128 = 0;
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
pub(super) fn search_price(
    bounds: &BandedBounds,
    nodes: &Nodes,
    tol: f64,
    hint: Option<f64>,
) -> BandOutcome {
    let prob = nodes.prob;
    let target = nodes.budget;
    let is_count = prob.is_count;
    let mut dp = Dp::new(bounds.t_len);
    // The best lower bound so far and its price.
    let mut lb = (f64::NEG_INFINITY, 0.0);
    let mut eval = |lam: f64, lb: &mut (f64, f64)| {
        let r = dp.solve(bounds, nodes, lam);
        let v = r.value - lam * target as f64;
        if v > lb.0 {
            *lb = (v, lam);
        }
        r
    };
    // At `used == target` the minimiser meets the budget exactly and `LB = L(S)`.
    let hits = |r: &Priced| r.used == target;
    // Bracket: `lo` uses more than the target, `hi` at most (for a count budget, less).
    let step0 = hint.map_or(1.0, |h| (h.abs() * HINT_STEP).max(MIN_STEP));
    let start = hint.unwrap_or(if is_count { 1.0 } else { 0.0 });
    let start = if is_count { start } else { start.max(0.0) };
    let r0 = eval(start, &mut lb);
    if hits(&r0) || (!is_count && start == 0.0 && r0.used <= target) {
        return BandOutcome {
            candidates: vec![r0.images],
            lower_bound: lb.0,
            lb_lam: lb.1,
            lam: start,
        };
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
            if step > MAX_STEP {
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
                return BandOutcome {
                    candidates: vec![hi.images],
                    lower_bound: lb.0,
                    lb_lam: lb.1,
                    lam: 0.0,
                };
            }
            if step > MAX_STEP {
                lo = hi.clone();
                break;
            }
        }
    }
    for _ in 0..BISECTIONS {
        if hits(&lo) {
            return BandOutcome {
                candidates: vec![lo.images],
                lower_bound: lb.0,
                lb_lam: lb.1,
                lam: lo.lam,
            };
        }
        if hits(&hi) {
            return BandOutcome {
                candidates: vec![hi.images],
                lower_bound: lb.0,
                lb_lam: lb.1,
                lam: hi.lam,
            };
        }
        let width = hi.lam - lo.lam;
        // Within the bracket the concave LB(lam) can rise by at most width * (used spread).
        let spread = lo.used.saturating_sub(hi.used) as f64;
        let scale = lo.lam.abs().max(hi.lam.abs()).max(1e-300);
        if width * spread <= tol * BOUND_SLACK || width <= BRACKET_EPSILONS * f64::EPSILON * scale {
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
    BandOutcome { candidates, lower_bound: lb.0, lb_lam: lb.1, lam: hi.lam }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hmm::{posterior_chain, Evidence, Hmm};
    use crate::select::problem::Problem;
    use crate::select::{Budget, Constraints};

    /// At a price so high that every priced value is infinite (`lam` times a size near `2^64`
    /// overflows `f64`), the DP's minimiser still holds the required image: a node with no
    /// finite predecessor points at the last required node, not at the virtual start.
    #[test]
    fn an_infinite_price_keeps_the_required_images() {
        let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
        let ev = Evidence::from_symbols(&hmm, &[0, 1, 1, 0, 0, 1, 0, 1]).unwrap();
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let budget = Budget::Cost { costs: vec![u64::MAX / 8; 8], budget: u64::MAX };
        let cons = Constraints { must: vec![2, 5], must_not: vec![] };
        let prob = Problem::new(chain.known(), &budget, &cons).unwrap();
        let nodes = Nodes::new(&prob);
        for w in [1, 2, 4] {
            let bounds = BandedBounds::compute(&chain, w);
            let r = Dp::new(8).solve(&bounds, &nodes, f64::MAX);
            assert!(r.images.contains(&2) && r.images.contains(&5), "w {w}: {:?}", r.images);
        }
    }
}
