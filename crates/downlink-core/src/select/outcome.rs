//! One call per selection decision: [`Prepared::select`] runs a method, and for the optimal
//! method takes the route, keeps the certificate and says why the route was taken, so that a
//! front end (the command line, Python) only prints the [`Outcome`].

use super::dp::exact_table_within_limit;
use super::{exact_memory_bytes, BandStop, Budget, Constraints, Method, Prepared, Route};
use super::{SelectError, Selection};
use crate::limits::{check_selection_work, Work};
use serde::{Deserialize, Serialize};

/// Why the optimal method took the banded route instead of the exact table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "reason")]
pub enum BandedReason {
    /// The caller asked for it ([`Route::Banded`]).
    Requested,
    /// The exact table's memory estimate is above the memory limit.
    ExactMemory {
        /// [`exact_memory_bytes`] of the traverse and budget.
        needed: u64,
        /// [`super::RouteOptions::max_memory`].
        limit: u64,
    },
    /// The exact cost-budget DP would exceed its table limit (a budget in a fine unit, such as
    /// bytes, over many images).
    CostTable,
}

/// The certificate of an optimal selection: how close to the optimum it is proven to be, and
/// which route found it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Certificate {
    /// Whether the exact route answered (then the subset is optimal up to rounding).
    pub exact: bool,
    /// A proven lower bound on the optimal `ER` within the budget, in bits.
    pub lower_bound_bits: f64,
    /// `ER(selected) - lower_bound_bits`: no subset within the budget is better by more.
    pub gap_bits: f64,
    /// The gap accepted ([`super::RouteOptions::tolerance_for`] of the prior residual entropy).
    pub tolerance_bits: f64,
    /// The final band half-width `w` of the banded route (`None` on the exact route).
    pub band: Option<usize>,
    /// Why the banded route stopped widening its band (`None` on the exact route).
    pub band_stop: Option<BandStop>,
    /// Why the banded route was taken (`None` on the exact route).
    pub banded_reason: Option<BandedReason>,
    /// The exact route's memory estimate in bytes (segment-cost table plus DP), whichever route
    /// answered.
    pub exact_memory_bytes: u64,
}

impl Certificate {
    /// Whether the banded route ended with a gap above the tolerance (the subset is still within
    /// `gap_bits` of the optimum).
    pub fn gap_above_tolerance(&self) -> bool {
        !self.exact && self.gap_bits > self.tolerance_bits
    }
}

/// What [`Prepared::select`] returns: the subset, its score, the prior residual entropy, and
/// for the optimal method its [`Certificate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// The method that chose the subset.
    pub method: Method,
    /// The subset and its exact `ER` in bits.
    pub selection: Selection,
    /// `ER({}) = sum_t H(X_t | C)` in bits.
    pub prior_residual_entropy_bits: f64,
    /// The optimal method's certificate (`None` for the other methods).
    pub certificate: Option<Certificate>,
}

impl Outcome {
    /// `ER({}) - ER(selected)` in bits.
    pub fn information_gain_bits(&self) -> f64 {
        self.prior_residual_entropy_bits - self.selection.expected_residual_entropy_bits
    }
}

impl Prepared<'_> {
    /// Why the optimal method would take the banded route for `budget` (`None`: the exact
    /// route). The same rule as [`Prepared::uses_exact`].
    ///
    /// # Errors
    /// [`SelectError::ExactTooLarge`] when [`Route::Exact`] is forced but does not fit.
    pub fn banded_reason(&self, budget: &Budget) -> Result<Option<BandedReason>, SelectError> {
        if self.uses_exact(budget)? {
            return Ok(None);
        }
        let needed = exact_memory_bytes(self.chain().len(), budget);
        let limit = self.options().max_memory;
        Ok(Some(match self.options().route {
            Route::Banded => BandedReason::Requested,
            _ if !self.costs_built() && needed > limit => {
                BandedReason::ExactMemory { needed, limit }
            }
            _ => {
                debug_assert!(!exact_table_within_limit(self.chain().len(), budget));
                BandedReason::CostTable
            }
        }))
    }

    /// Runs `method` within `budget` and `constraints` (`seed` feeds `random` only) and returns
    /// the subset with everything a report of it needs: its `ER`, the prior residual entropy and,
    /// for [`Method::Optimal`], the certificate and the route.
    ///
    /// The work is checked first ([`crate::limits::check_selection_work`]), so a call that
    /// would run for hours is refused at once.
    ///
    /// ```
    /// use downlink_core::hmm::{posterior_chain, Evidence, Hmm};
    /// use downlink_core::select::{BandedReason, Budget, Constraints, Method, Prepared};
    /// use downlink_core::select::{Route, RouteOptions};
    /// let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
    /// let ev = Evidence::from_symbols(&hmm, &[0, 0, 0, 1, 1, 1, 1]).unwrap();
    /// let chain = posterior_chain(&hmm, &ev).unwrap();
    /// let opts = RouteOptions { route: Route::Banded, ..RouteOptions::default() };
    /// let out = Prepared::with_options(&chain, opts)
    ///     .select(Method::Optimal, &Budget::Count(2), &Constraints::default(), 0)
    ///     .unwrap();
    /// assert_eq!(out.selection.selected, vec![2, 3]);
    /// let cert = out.certificate.unwrap();
    /// assert_eq!(cert.banded_reason, Some(BandedReason::Requested));
    /// assert!(cert.gap_bits <= cert.tolerance_bits && !cert.gap_above_tolerance());
    /// ```
    ///
    /// # Errors
    /// [`SelectError`] for a budget or constraints the traverse cannot meet, bad options, work
    /// above the limits, or a forced exact route that does not fit.
    pub fn select(
        &self,
        method: Method,
        budget: &Budget,
        constraints: &Constraints,
        seed: u64,
    ) -> Result<Outcome, SelectError> {
        let chain = self.chain();
        check_selection_work(chain.len(), chain.n_states(), Work::Select)?;
        let prior = self.prior_residual_entropy_bits();
        if method != Method::Optimal {
            let selection = self.run(method, budget, constraints, seed)?;
            return Ok(Outcome {
                method,
                selection,
                prior_residual_entropy_bits: prior,
                certificate: None,
            });
        }
        let banded_reason = self.banded_reason(budget)?;
        let c = self.optimal(budget, constraints)?;
        let certificate = Certificate {
            exact: c.exact,
            lower_bound_bits: c.lower_bound_bits,
            gap_bits: c.gap_bits,
            tolerance_bits: self.options().tolerance_for(prior),
            band: c.band,
            band_stop: c.band_stop,
            banded_reason: banded_reason.filter(|_| !c.exact),
            exact_memory_bytes: exact_memory_bytes(chain.len(), budget),
        };
        Ok(Outcome {
            method,
            selection: c.selection,
            prior_residual_entropy_bits: prior,
            certificate: Some(certificate),
        })
    }
}
