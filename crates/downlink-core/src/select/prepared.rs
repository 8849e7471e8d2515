//! A traverse prepared for selection: the posterior chain, with its segment costs built at most
//! once and shared by every method that needs them.

use super::dp::exact_table_within_limit;
use super::{exact_memory_bytes, greedy, greedy_banded, optimal, optimal_banded};
use super::{periodic, random, uncertainty, BandedBounds, Certified, Route, RouteOptions};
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
/// Its [`RouteOptions`] choose between that table and the certified banded route
/// ([`optimal_banded`], [`greedy_banded`]): with [`Route::Auto`] the table is used when its
/// memory estimate ([`exact_memory_bytes`]) fits `max_memory`, the `O(T w)` band otherwise, so
/// every method runs on a traverse of any length.
///
/// ```
/// use downlink_core::hmm::{posterior_chain, Evidence, Hmm};
/// use downlink_core::select::{Budget, Constraints, Method, Prepared};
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
    options: RouteOptions,
}

/// Band half-width of greedy on the banded route.
const GREEDY_BAND: usize = 32;

impl<'a> Prepared<'a> {
    /// Wraps `chain`; nothing is computed yet.
    pub fn new(chain: &'a PosteriorChain) -> Self {
        Self::with_options(chain, RouteOptions::default())
    }

    /// Wraps `chain` with the given route options; nothing is computed yet.
    pub fn with_options(chain: &'a PosteriorChain, options: RouteOptions) -> Self {
        Self { chain, costs: OnceLock::new(), options }
    }

    /// The route options.
    pub fn options(&self) -> &RouteOptions {
        &self.options
    }

    /// Wraps `chain` with costs already computed for it (e.g. by a benchmark).
    pub fn with_costs(chain: &'a PosteriorChain, costs: SegmentCosts) -> Self {
        let cell = OnceLock::new();
        let _ = cell.set(costs);
        Self { chain, costs: cell, options: RouteOptions::default() }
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

    /// Whether the exact route would be used for `budget` under the options' route and memory
    /// limit (always when the table is already built). [`Route::Auto`] also takes the banded
    /// route when a cost budget's DP table would exceed its cell limit (a budget in fine units,
    /// such as bytes, over many images), which the exact route refuses.
    ///
    /// # Errors
    /// [`SelectError::ExactTooLarge`] when [`Route::Exact`] is forced but does not fit.
    pub fn uses_exact(&self, budget: &Budget) -> Result<bool, SelectError> {
        let fits = self.table_fits(budget);
        match self.options.route {
            Route::Auto => Ok(fits && exact_table_within_limit(self.chain.len(), budget)),
            Route::Banded => Ok(false),
            Route::Exact if fits => Ok(true),
            Route::Exact => Err(SelectError::ExactTooLarge {
                needed: exact_memory_bytes(self.chain.len(), budget),
                images: self.chain.len(),
                limit: self.options.max_memory,
            }),
        }
    }

    /// Whether greedy runs on the exact table: as [`Prepared::uses_exact`], except that the cost
    /// DP's cell limit does not apply (greedy reads only the table of segment costs).
    fn greedy_uses_table(&self, budget: &Budget) -> Result<bool, SelectError> {
        match self.options.route {
            Route::Auto => Ok(self.table_fits(budget)),
            _ => self.uses_exact(budget),
        }
    }

    /// Asks the allocator for the exact route's memory before building the table, so that a
    /// limit above what the machine has gives [`SelectError::OutOfMemory`] instead of an abort
    /// halfway through. The reservation is released at once; `O(1)`.
    fn reserve_table(&self, budget: &Budget) -> Result<(), SelectError> {
        if self.costs_built() {
            return Ok(());
        }
        let needed = exact_memory_bytes(self.chain.len(), budget);
        let mut probe: Vec<u8> = Vec::new();
        let bytes = usize::try_from(needed).unwrap_or(usize::MAX);
        probe
            .try_reserve_exact(bytes)
            .map_err(|_| SelectError::OutOfMemory { needed, images: self.chain.len() })
    }

    /// Whether the exact route's memory estimate fits `max_memory` (or the table is built).
    fn table_fits(&self, budget: &Budget) -> bool {
        self.costs_built()
            || exact_memory_bytes(self.chain.len(), budget) <= self.options.max_memory
    }

    /// The optimal subset with its certificate, on the route the options choose: the exact
    /// table ([`optimal`]: `exact`, gap 0) or the banded route ([`optimal_banded`]).
    ///
    /// ```
    /// use downlink_core::hmm::{posterior_chain, Evidence, Hmm};
    /// use downlink_core::select::{Budget, Constraints, Prepared, Route, RouteOptions};
    /// let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
    /// let ev = Evidence::from_symbols(&hmm, &[0, 0, 0, 1, 1, 1, 1]).unwrap();
    /// let chain = posterior_chain(&hmm, &ev).unwrap();
    /// let none = Constraints::default();
    /// let exact = Prepared::new(&chain).optimal(&Budget::Count(2), &none).unwrap();
    /// assert!(exact.exact && exact.gap_bits == 0.0 && exact.band.is_none());
    /// let opts = RouteOptions { route: Route::Banded, ..RouteOptions::default() };
    /// let banded = Prepared::with_options(&chain, opts).optimal(&Budget::Count(2), &none).unwrap();
    /// assert_eq!(banded.selection.selected, vec![2, 3]);
    /// assert!(banded.lower_bound_bits <= exact.lower_bound_bits + 1e-12);
    /// ```
    ///
    /// # Errors
    /// [`SelectError`] for a budget or constraints the traverse cannot meet, bad options, or
    /// [`SelectError::ExactTooLarge`] when the exact route is forced but does not fit.
    pub fn optimal(
        &self,
        budget: &Budget,
        constraints: &Constraints,
    ) -> Result<Certified, SelectError> {
        self.options.validate()?;
        if self.uses_exact(budget)? {
            self.reserve_table(budget)?;
            let sel = optimal(self.costs(), budget, constraints)?;
            let er = sel.expected_residual_entropy_bits;
            Ok(Certified {
                selection: sel,
                exact: true,
                lower_bound_bits: er,
                gap_bits: 0.0,
                band: None,
                band_stop: None,
            })
        } else {
            optimal_banded(self.chain, budget, constraints, &self.options)
        }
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
            Method::Optimal => Ok(self.optimal(budget, constraints)?.selection),
            Method::Greedy if self.greedy_uses_table(budget)? => {
                greedy(self.costs(), budget, constraints)
            }
            Method::Greedy => {
                let mut w = GREEDY_BAND;
                while w > 1
                    && BandedBounds::memory_bytes(self.chain.len(), w) > self.options.max_memory
                {
                    w /= 2;
                }
                let bounds = BandedBounds::compute(self.chain, w);
                greedy_banded(self.chain, &bounds, budget, constraints)
            }
            Method::Periodic => periodic(self.chain, budget, constraints),
            Method::Random => {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
                random(self.chain, budget, constraints, &mut rng)
            }
            Method::Uncertainty => uncertainty(self.chain, budget, constraints),
            Method::Demud => Err(SelectError::Novelty(
                "demud needs the images' feature vectors: run it through run_with_novelty".into(),
            )),
        }
    }
}
