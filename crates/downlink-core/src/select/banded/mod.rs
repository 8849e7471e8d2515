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
