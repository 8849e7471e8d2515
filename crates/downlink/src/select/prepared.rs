//! A traverse prepared for selection: the posterior chain, with its segment costs built at most
//! once and shared by every method that needs them.

use super::{greedy, optimal, periodic, random, uncertainty};
use super::{Budget, Constraints, Method, SegmentCosts, SelectError, Selection};
use crate::hmm::PosteriorChain;
use rand::SeedableRng;
use std::sync::OnceLock;

/// A posterior chain ready for selection by any [`Method`].
///
/// The `O(T^2 d^3)` [`SegmentCosts`] are computed on the first call of a method that needs
/// them (`optimal`, `greedy`) and reused by every later call, so comparing five methods on one
/// traverse costs one table, not two. The value is `Sync`: threads may share it.
///
/// ```
/// use downlink::hmm::{posterior_chain, Evidence, Hmm};
/// use downlink::select::{Budget, Constraints, Method, Prepared};
/// let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
/// let ev = Evidence::from_symbols(&hmm, &[0, 0, 0, 1, 1, 1, 1]).unwrap();
/// let chain = posterior_chain(&hmm, &ev).unwrap();
/// let prepared = Prepared::new(&chain);
/// let none = Constraints::default();
/// let best = prepared.run(Method::Optimal, &Budget::Count(2), &none, 0).unwrap();
/// let greedy = prepared.run(Method::Greedy, &Budget::Count(2), &none, 0).unwrap();
/// assert_eq!(best.selected, vec![2, 3]); // both sides of the likely boundary
/// assert!(greedy.expected_residual_entropy_bits >= best.expected_residual_entropy_bits - 1e-12);
/// assert!(prepared.costs_built()); // built once, for both
/// ```
#[derive(Debug)]
pub struct Prepared<'a> {
    chain: &'a PosteriorChain,
    costs: OnceLock<SegmentCosts>,
}

impl<'a> Prepared<'a> {
    /// Wraps `chain`; nothing is computed yet.
    pub fn new(chain: &'a PosteriorChain) -> Self {
        Self { chain, costs: OnceLock::new() }
    }

    /// Wraps `chain` with costs already computed for it (e.g. by a benchmark).
    pub fn with_costs(chain: &'a PosteriorChain, costs: SegmentCosts) -> Self {
        let cell = OnceLock::new();
        let _ = cell.set(costs);
        Self { chain, costs: cell }
    }

    /// The posterior chain.
    pub fn chain(&self) -> &'a PosteriorChain {
        self.chain
    }

    /// The segment costs, computed now if they were not yet.
    ///
    /// # Complexity
    /// `O(T^2 d^3)` time and `O(T^2)` memory the first time, `O(1)` after.
    pub fn costs(&self) -> &SegmentCosts {
        self.costs.get_or_init(|| SegmentCosts::compute(self.chain))
    }

    /// Whether the segment costs have been computed.
    pub fn costs_built(&self) -> bool {
        self.costs.get().is_some()
    }

    /// `ER({}) = sum_t H(X_t | C)` in bits, without building the costs.
    pub fn prior_residual_entropy_bits(&self) -> f64 {
        self.chain.marginal_entropies().iter().sum()
    }

    /// Runs `method` within `budget` and `constraints`; `seed` feeds `random` only (a ChaCha8
    /// generator seeded with it), so the same seed gives the same subset.
    ///
    /// # Errors
    /// [`SelectError`] for a budget or constraints the traverse cannot meet.
    pub fn run(
        &self,
        method: Method,
        budget: &Budget,
        constraints: &Constraints,
        seed: u64,
    ) -> Result<Selection, SelectError> {
        match method {
            Method::Optimal => optimal(self.costs(), budget, constraints),
            Method::Greedy => greedy(self.costs(), budget, constraints),
            Method::Periodic => periodic(self.chain, budget, constraints),
            Method::Random => {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
                random(self.chain, budget, constraints, &mut rng)
            }
            Method::Uncertainty => uncertainty(self.chain, budget, constraints),
        }
    }
}
