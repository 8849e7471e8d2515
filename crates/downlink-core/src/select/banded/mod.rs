//! The certified banded route: a subset of a traverse of any length in `O(T w)` memory, with a
//! proven lower bound on the optimum (design note `large-traverses.md`).
//!
//! * `bounds`: the lower bounds [`BandedBounds`] on every segment cost;
//! * `route`: the public options and results ([`Route`], [`RouteOptions`], [`Certified`],
//!   [`BandStop`]);
//! * `priced`: the DP over the bounds at a price per image, and the search over the price;
//! * `local_search`: shifts and exchanges under a cost budget, on any segment costs;
//! * `certify`: [`optimal_banded`], which puts them together.

mod bounds;
mod certify;
mod knapsack;
mod labels;
mod local_search;
mod nodes;
mod priced;
mod route;

pub use bounds::BandedBounds;
pub use certify::optimal_banded;
pub use route::{BandStop, Certified, Route, RouteOptions};

/// A chain of `hmm` with `t_len` symbols drawn uniformly from `rng`: the random traverses of
/// this module's tests.
#[cfg(test)]
fn random_chain(
    hmm: &crate::hmm::Hmm,
    rng: &mut impl rand::Rng,
    t_len: usize,
) -> crate::hmm::PosteriorChain {
    use crate::hmm::{posterior_chain, Evidence};
    let symbols: Vec<usize> = (0..t_len).map(|_| rng.gen_range(0..hmm.n_states())).collect();
    posterior_chain(hmm, &Evidence::from_symbols(hmm, &symbols).unwrap()).unwrap()
}

/// A feasible start for the local moves of this module's tests: the required image `must`, then
/// every `step`-th image from the first (not `must_not`) while the costs stay within `budget`;
/// ascending.
#[cfg(test)]
fn spaced_start(
    costs: &[u64],
    budget: u64,
    step: usize,
    must: usize,
    must_not: Option<usize>,
) -> Vec<usize> {
    let mut sel = vec![must];
    let mut spent = costs[must];
    for t in (0..costs.len()).step_by(step) {
        if t != must && Some(t) != must_not && spent + costs[t] <= budget {
            sel.push(t);
            spent += costs[t];
        }
    }
    sel.sort_unstable();
    sel
}
