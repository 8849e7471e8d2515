//! The public types of the banded route: which route ([`Route`]), its options
//! ([`RouteOptions`]), its result ([`Certified`]) and why it stopped ([`BandStop`]).

use super::super::{SelectError, Selection};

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

/// Default [`RouteOptions::max_memory`]: 2 GiB, the exact route's table for about 23,000
/// images.
pub(crate) const DEFAULT_MAX_MEMORY: u64 = 2 << 30;

/// Default [`RouteOptions::initial_band`]: 16 images. The first bounds cost `2w = 32` values per
/// image, cheap at any length, and the band doubles from there while the gap stays open, so any
/// width is reached in `log2(T / 16)` doublings.
pub(crate) const DEFAULT_INITIAL_BAND: usize = 16;

/// Default relative tolerance: the gap accepted is `1e-6` times the prior residual entropy
/// `ER({})`: the optimum is then known to six significant digits of the prior entropy.
pub(crate) const DEFAULT_RELATIVE_TOLERANCE: f64 = 1e-6;

impl Default for RouteOptions {
    fn default() -> Self {
        Self {
            route: Route::Auto,
            max_memory: DEFAULT_MAX_MEMORY,
            tolerance_bits: None,
            initial_band: DEFAULT_INITIAL_BAND,
        }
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
        self.tolerance_bits.unwrap_or(DEFAULT_RELATIVE_TOLERANCE * prior_bits)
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

/// Why [`optimal_banded`](super::optimal_banded) stopped widening its band.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BandStop {
    /// The gap is within the tolerance.
    WithinTolerance,
    /// The band reached the widest that `max_memory` allows, below the whole traverse: a larger
    /// memory limit may shrink the gap.
    MemoryLimit,
    /// The band covers the whole traverse, or doubling it no longer shrank the gap: a wider band
    /// does not close what is left, which lies between the lower bound (the price, Lagrangian,
    /// bound; under a cost budget on a traverse of up to about 28,000 images, the least bound within
    /// the budget by label setting) and the best subset found. Under a cost budget the first is
    /// the price's own gap: the sizes of the images chosen at a price rarely add up to the
    /// budget.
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
