//! Choosing which images to return.
//!
//! Returning a subset `S` reveals the true labels `X_S`. The objective (seed paper, eq. 3;
//! design note `selection.md`) is the expected residual entropy, in bits,
//!
//! ```text
//! ER(S) = E_{x_S ~ P(X_S | C)} [ sum_{t not in S} H(X_t | X_S = x_S, C) ].
//! ```
//!
//! On a chain it decomposes over consecutive returned images (`s_0 = -1`, `s_{m+1} = T` are
//! virtual ends):
//!
//! ```text
//! ER(S) = sum_{i=0..m} c(s_i, s_{i+1}),   c(a, b) = sum_{a<t<b} H(X_t | X_a, X_b, C),
//! ```
//!
//! so the best fixed subset is a shortest path in a DAG (Krause and Guestrin 2005).
//!
//! * [`SegmentCosts`]: every `c(a, b)` in `O(T^2 d^3)` by the Markov identity
//!   `H(X_t | X_a, X_b, C) = H(X_t | X_a, C) + H(X_b | X_t, C) - H(X_b | X_a, C)`.
//! * [`optimal`]: the exact optimum for a count budget (`O(T^2 + k T)` after the costs, by the
//!   Knuth-Yao speed-up on the Monge cost matrix, or `O(k T log T)` by divide and conquer per
//!   layer when `k` is small) or a cost budget (`O(B T^2)`);
//!   [`optimal_reference`] is the plain `O(k T^2)` DP kept as an oracle.
//! * [`optimal_banded`]: the certified route for traverses of any length, in `O(T w)` memory:
//!   lower bounds [`BandedBounds`] on every segment cost, one DP over them per price per image,
//!   and the exact `ER` of the subset it returns, with a proven lower bound on the optimum and
//!   the gap between them. [`Prepared::optimal`] chooses between the two routes
//!   ([`RouteOptions`]).
//! * [`expected_residual_entropy`]: ER of any given subset in `O(T d^3)`, the common scale on
//!   which every method is scored.
//! * Baselines: [`periodic`], [`random`], [`uncertainty`], [`greedy`].
//! * [`priority_order`]: the order in which to send a returned set, so that every prefix of it
//!   has a small `ER`, with the optimum of every prefix size beside it.
//!
//! # References
//! * D. R. Thompson, T. Smith, D. Wettergreen, "Information-optimal selective data return for
//!   autonomous rover traverse science and survey", ICRA 2008.
//! * A. Krause, C. Guestrin, "Optimal nonmyopic value of information in graphical models:
//!   efficient algorithms and theoretical limits", IJCAI 2005.
//! * D. E. Knuth, "Optimum binary search trees", Acta Informatica 1, 1971, and F. F. Yao,
//!   "Efficient dynamic programming using quadrangle inequalities", STOC 1980 (argmins
//!   monotone in both indices under the quadrangle inequality).
//! * Z. Galil, K. Park, "Dynamic programming with convexity, concavity and sparsity",
//!   Theoretical Computer Science 92, 1992 (monotone argmins of Monge matrices).

mod banded;
mod baselines;
mod dp;
mod error;
mod evaluate;
mod novel;
mod outcome;
mod prepared;
pub mod priority;
mod problem;
mod segment_costs;

pub use banded::{optimal_banded, BandStop, BandedBounds, Certified, Route, RouteOptions};
pub use baselines::{greedy, greedy_banded, periodic, random, uncertainty};
pub use dp::{exact_memory_bytes, optimal, optimal_reference};
pub use error::SelectError;
pub use evaluate::{
    expected_residual_entropy, residual_entropies, segment_cost, segment_entropies,
};
pub use novel::{run_with_novelty, NovelSelection, NoveltyInput};
pub use outcome::{BandedReason, Certificate, Outcome};
pub use prepared::Prepared;
pub use priority::{
    priority_order, priority_order_chain, PrefixPoint, PriorityOrder, OPTIMA_MAX_WORK,
};
pub use segment_costs::SegmentCosts;

use serde::{Deserialize, Serialize};

/// How much may be returned.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum Budget {
    /// At most `k` images (the optimum always uses exactly `k`: more images never raise ER).
    Count(usize),
    /// Images have integer sizes `costs[t] >= 1` (bytes, kilobytes, ...); the total size of
    /// the returned images may not exceed `budget`.
    Cost {
        /// Size of each image, one per image.
        costs: Vec<u64>,
        /// The total allowed.
        budget: u64,
    },
}

impl Budget {
    /// What image `t` spends of this budget: 1 for a count budget, its size for a cost budget.
    pub(crate) fn image_cost(&self, t: usize) -> u64 {
        match self {
            Budget::Count(_) => 1,
            Budget::Cost { costs, .. } => costs[t],
        }
    }
}

/// Images that must or must not be returned. Images whose label is already known (see
/// [`crate::hmm::Evidence::set_known`]) are never candidates: returning them would tell
/// nothing new.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Constraints {
    /// Images that must be in the returned set (they count against the budget).
    pub must: Vec<usize>,
    /// Images that must not be returned.
    pub must_not: Vec<usize>,
}

impl Constraints {
    /// No constraints for a traverse of `len` images.
    pub fn none(_len: usize) -> Self {
        Self::default()
    }
}

/// A chosen subset and its score.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// Returned images, 0-based, ascending.
    pub selected: Vec<usize>,
    /// `ER(selected)` in bits.
    pub expected_residual_entropy_bits: f64,
}

/// The selection methods, for callers that pick one by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The exact optimum ([`optimal`]).
    Optimal,
    /// Evenly spaced images ([`periodic`]).
    Periodic,
    /// A seeded uniformly random subset ([`random`]).
    Random,
    /// The images with the largest marginal entropy `H(X_t | C)` ([`uncertainty`]).
    Uncertainty,
    /// Greedy: repeatedly add the image with the largest drop in ER ([`greedy`]).
    Greedy,
    /// DEMUD: the most novel images, the novelty basis updated after each pick
    /// ([`run_with_novelty`]; needs the images' feature vectors).
    Demud,
}

impl Method {
    /// The methods that need only the posterior chain, in the order above ([`Method::Demud`],
    /// which needs the images' feature vectors, is not among them).
    pub const ALL: [Method; 5] =
        [Method::Optimal, Method::Periodic, Method::Random, Method::Uncertainty, Method::Greedy];

    /// Every method, [`Method::ALL`] then [`Method::Demud`].
    pub const EVERY: [Method; 6] = [
        Method::Optimal,
        Method::Periodic,
        Method::Random,
        Method::Uncertainty,
        Method::Greedy,
        Method::Demud,
    ];

    /// Lower-case name, as used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Method::Optimal => "optimal",
            Method::Periodic => "periodic",
            Method::Random => "random",
            Method::Uncertainty => "uncertainty",
            Method::Greedy => "greedy",
            Method::Demud => "demud",
        }
    }

    /// Parses a lower-case name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::EVERY.into_iter().find(|m| m.name() == name)
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = SelectError;

    /// Parses a lower-case name ([`Method::name`]).
    fn from_str(s: &str) -> Result<Self, SelectError> {
        Self::from_name(s).ok_or_else(|| SelectError::UnknownMethod(s.to_owned()))
    }
}

/// Runs `method` on `chain`: [`Prepared::run`] on a freshly prepared chain. To run several
/// methods on one traverse, make one [`Prepared`] and call it for each, so the segment costs
/// are built once.
pub fn run(
    method: Method,
    chain: &crate::hmm::PosteriorChain,
    budget: &Budget,
    constraints: &Constraints,
    seed: u64,
) -> Result<Selection, SelectError> {
    Prepared::new(chain).run(method, budget, constraints, seed)
}
