//! `downlink.select`, `downlink.evaluate` and `downlink.Selection`: one call of the library's
//! `Prepared::select` (route, certificate and limits included), run interruptibly.

use crate::args;
use crate::convert::{error, evidence, f64_arg, indices, indices_out, str_arg, u64_arg, usize_arg};
use crate::interrupt::interruptible;
use crate::map::MapArgs;
use crate::model::hmm_arg;
use downlink::hmm::{posterior_chain, Evidence, Hmm};
use downlink::limits::human_bytes;
use downlink::map::MapEvidence;
use downlink::select::{
    expected_residual_entropy, residual_entropies, BandedReason, Budget, Constraints, Method,
    Outcome, Prepared, RouteOptions,
};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;

/// What select returns: the images to return, their score, and for "optimal" its certificate.
/// Pickles as its arrays and numbers.
#[pyclass(module = "downlink", frozen)]
pub struct Selection {
    /// The images to return, (k,) int64, 0-based, ascending.
    #[pyo3(get)]
    selected: Py<PyArray1<i64>>,
    /// ER(selected): the expected entropy left over the traverse after the return, in bits.
    #[pyo3(get)]
    expected_residual_entropy_bits: f64,
    /// ER of returning nothing: the sum of the marginal entropies, in bits.
    #[pyo3(get)]
    prior_residual_entropy_bits: f64,
    /// prior_residual_entropy_bits - expected_residual_entropy_bits, in bits.
    #[pyo3(get)]
    information_gain_bits: f64,
    /// The method that chose them ("optimal", "periodic", "random", "uncertainty", "greedy").
    #[pyo3(get)]
    method: String,
    /// For "optimal": whether the exact route chose them (then they are the optimum); None for
    /// the other methods.
    #[pyo3(get)]
    exact: Option<bool>,
    /// For "optimal": a proven lower bound on the optimal ER in bits (equal to
    /// expected_residual_entropy_bits on the exact route); None for the other methods.
    #[pyo3(get)]
    lower_bound_bits: Option<f64>,
    /// For "optimal": expected_residual_entropy_bits - lower_bound_bits, the most the subset can
    /// be from the optimum; None for the other methods.
    #[pyo3(get)]
    gap_bits: Option<f64>,
    /// For "optimal": the gap accepted in bits (tolerance, or 1e-6 times the prior residual
    /// entropy when tolerance is None); None for the other methods.
    #[pyo3(get)]
    tolerance_bits: Option<f64>,
    /// For "optimal": whether the banded route ended with gap_bits above tolerance_bits (the
    /// subset is still within gap_bits of the optimum; the command line warns); None for the
    /// other methods.
    #[pyo3(get)]
    gap_above_tolerance: Option<bool>,
    /// For "optimal" on the banded route: the band half-width w it ended with; else None.
    #[pyo3(get)]
    band: Option<usize>,
    /// For "optimal" on the banded route: why the band stopped widening, "tolerance" (the gap is
    /// within it), "memory" (max_memory allows no wider band) or "stalled" (a wider band no
    /// longer shrank the gap: the rest is the gap of the price relaxation, common with cost
    /// budgets); else None.
    #[pyo3(get)]
    band_stop: Option<String>,
    /// For "optimal": the exact route's memory estimate in bytes (segment-cost table plus DP),
    /// whichever route answered; the "auto" route takes the exact route when it is at most
    /// max_memory. None for the other methods.
    #[pyo3(get)]
    exact_memory_bytes: Option<u64>,
    /// For "optimal" on the banded route: why that route was taken, one line ("requested", the
    /// exact table's memory above max_memory, or the cost table's limit); else None.
    #[pyo3(get)]
    route_reason: Option<String>,
    /// With a map: the trust weight its evidence entered with (fitted to the traverse for
    /// map_trust="auto"); None without a map.
    #[pyo3(get)]
    map_trust: Option<f64>,
}

/// The numbers of a Selection besides `selected` and `method`, in field order.
type Numbers = (f64, f64, f64, Option<bool>, Option<f64>, Option<f64>, Option<f64>, Option<bool>);

/// The pickled state of a Selection.
type SelectionState = (
    Vec<usize>,
    String,
    Numbers,
    Option<usize>,
    Option<String>,
    Option<u64>,
    Option<String>,
    Option<f64>,
);

/// Why the banded route was taken, in the words of select's arguments.
fn route_reason(r: BandedReason) -> String {
    match r {
        BandedReason::Requested => "requested (route=\"banded\")".to_owned(),
        BandedReason::ExactMemory { needed, limit } => format!(
            "the exact table would need about {}, above max_memory {}",
            human_bytes(needed),
            human_bytes(limit)
        ),
        BandedReason::CostTable => {
            "the exact cost-budget DP would exceed its table limit (sizes in a fine unit)".into()
        }
    }
}

impl Selection {
    /// The Python value of the library's outcome.
    fn new(py: Python<'_>, o: &Outcome, map_trust: Option<f64>) -> Self {
        let c = o.certificate.as_ref();
        Selection {
            selected: indices_out(py, &o.selection.selected).unbind(),
            expected_residual_entropy_bits: o.selection.expected_residual_entropy_bits,
            prior_residual_entropy_bits: o.prior_residual_entropy_bits,
            information_gain_bits: o.information_gain_bits(),
            method: o.method.name().to_owned(),
            exact: c.map(|c| c.exact),
            lower_bound_bits: c.map(|c| c.lower_bound_bits),
            gap_bits: c.map(|c| c.gap_bits),
            tolerance_bits: c.map(|c| c.tolerance_bits),
            gap_above_tolerance: c.map(|c| c.gap_above_tolerance()),
            band: c.and_then(|c| c.band),
            band_stop: c.and_then(|c| c.band_stop).map(|s| s.name().to_owned()),
            exact_memory_bytes: c.map(|c| c.exact_memory_bytes),
            route_reason: c.and_then(|c| c.banded_reason).map(route_reason),
            map_trust,
        }
    }

    fn state(&self, py: Python<'_>) -> PyResult<SelectionState> {
        let selected = self.selected.bind(py).to_vec()?.into_iter().map(|v| v as usize).collect();
        let numbers = (
            self.expected_residual_entropy_bits,
            self.prior_residual_entropy_bits,
            self.information_gain_bits,
            self.exact,
            self.lower_bound_bits,
            self.gap_bits,
            self.tolerance_bits,
            self.gap_above_tolerance,
        );
        Ok((
            selected,
            self.method.clone(),
            numbers,
            self.band,
            self.band_stop.clone(),
            self.exact_memory_bytes,
            self.route_reason.clone(),
            self.map_trust,
        ))
    }
}

#[pymethods]
impl Selection {
    #[staticmethod]
    #[pyo3(name = "_from_state")]
    fn from_state(py: Python<'_>, state: SelectionState) -> Self {
        let (selected, method, n, band, band_stop, exact_memory_bytes, route_reason, map_trust) =
            state;
        Selection {
            selected: indices_out(py, &selected).unbind(),
            expected_residual_entropy_bits: n.0,
            prior_residual_entropy_bits: n.1,
            information_gain_bits: n.2,
            method,
            exact: n.3,
            lower_bound_bits: n.4,
            gap_bits: n.5,
            tolerance_bits: n.6,
            gap_above_tolerance: n.7,
            band,
            band_stop,
            exact_memory_bytes,
            route_reason,
            map_trust,
        }
    }

    /// Pickles as its indices and numbers.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (SelectionState,))> {
        let make = py.get_type::<Selection>().getattr("_from_state")?;
        Ok((make, (self.state(py)?,)))
    }

    fn __eq__(&self, py: Python<'_>, other: &Bound<'_, PyAny>) -> PyResult<bool> {
        let Ok(o) = other.cast::<Selection>() else { return Ok(false) };
        Ok(format!("{:?}", self.state(py)?) == format!("{:?}", o.get().state(py)?))
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let sel = self.selected.bind(py).to_vec().unwrap_or_default();
        format!(
            "Selection(method={:?}, selected={:?}, expected_residual_entropy_bits={})",
            self.method, sel, self.expected_residual_entropy_bits
        )
    }
}

/// The budget: `budget` images, or `cost_budget` with `costs`.
fn budget_arg(
    budget: Option<&Bound<'_, PyAny>>,
    cost_budget: Option<&Bound<'_, PyAny>>,
    costs: Option<&Bound<'_, PyAny>>,
) -> PyResult<Budget> {
    match (budget, cost_budget, costs) {
        (Some(_), Some(_), _) => {
            Err(error("give budget (a number of images) or cost_budget, not both"))
        }
        (Some(_), None, Some(_)) => Err(error("costs are used with cost_budget, not with budget")),
        (Some(k), None, None) => Ok(Budget::Count(usize_arg(k, "budget")?)),
        (None, Some(b), Some(c)) => {
            let costs = indices(c, "costs")?.into_iter().map(|c| c as u64).collect();
            Ok(Budget::Cost { costs, budget: u64_arg(b, "cost_budget")? })
        }
        (None, Some(_), None) => {
            Err(error("cost_budget needs costs (one positive integer size per image)"))
        }
        (None, None, _) => {
            Err(error("no budget: give budget (a number of images) or cost_budget with costs"))
        }
    }
}

/// A method name.
pub fn method_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Method> {
    str_arg(obj, name)?.parse().map_err(error)
}

/// Required and excluded images.
pub fn constraints_arg(
    must: &Bound<'_, PyAny>,
    must_not: &Bound<'_, PyAny>,
) -> PyResult<Constraints> {
    Ok(Constraints { must: indices(must, "must")?, must_not: indices(must_not, "must_not")? })
}

/// Chooses the images to return from a traverse within a budget.
///
/// Give the evidence as `obs` (symbol indices or names) or `lik` (T x d likelihoods), and the
/// budget as `budget` (a number of images) or `cost_budget` with `costs` (one positive integer
/// size per image). `method` is "optimal" (the exact minimum of the expected residual entropy),
/// "periodic", "random" (seeded by `seed`), "uncertainty" or "greedy". `must` and `must_not` are
/// images that must or must not be returned; `known` (T entries, -1 where unknown) gives labels
/// already known, whose images are never returned. For "optimal", `route` ("auto": the exact
/// table when it fits `max_memory` bytes, 2 GiB, else the certified banded route; "exact";
/// "banded") and `tolerance` (the largest accepted gap in bits; None: 1e-6 times the prior
/// residual entropy) choose how; the result's `exact`, `lower_bound_bits`, `gap_bits`, `band`
/// and `route_reason` say what was proven and why. With `map` (a `UnitMap`), `positions` (T x
/// 2, in the map's coordinates) and `sigma` (metres, a number or T), each image's unit
/// probabilities on the map, mixed with uniform by `map_trust` (a weight in [0, 1], or "auto"),
/// multiply its evidence, as the command line's --map does. The library works in another
/// thread with the interpreter released; Ctrl-C interrupts the call at once.
#[pyfunction]
#[pyo3(
    signature = (hmm, obs=None, lik=None, budget=None, cost_budget=None, costs=None,
                 method=args::text("optimal"), seed=args::int(0), must=args::texts(&[]),
                 must_not=args::texts(&[]), known=None, route=args::text("auto"),
                 max_memory=args::int(2147483648), tolerance=None,
                 map=None, positions=None, sigma=None, map_trust=args::float(0.25)),
    text_signature = "(hmm, obs=None, lik=None, budget=None, cost_budget=None, costs=None, \
                      method=\"optimal\", seed=0, must=(), must_not=(), known=None, \
                      route=\"auto\", max_memory=2147483648, tolerance=None, \
                      map=None, positions=None, sigma=None, map_trust=0.25)"
)]
#[allow(clippy::too_many_arguments)]
pub fn select(
    py: Python<'_>,
    hmm: &Bound<'_, PyAny>,
    obs: Option<&Bound<'_, PyAny>>,
    lik: Option<&Bound<'_, PyAny>>,
    budget: Option<&Bound<'_, PyAny>>,
    cost_budget: Option<&Bound<'_, PyAny>>,
    costs: Option<&Bound<'_, PyAny>>,
    method: Py<PyAny>,
    seed: Py<PyAny>,
    must: Py<PyAny>,
    must_not: Py<PyAny>,
    known: Option<&Bound<'_, PyAny>>,
    route: Py<PyAny>,
    max_memory: Py<PyAny>,
    tolerance: Option<&Bound<'_, PyAny>>,
    map: Option<&Bound<'_, PyAny>>,
    positions: Option<&Bound<'_, PyAny>>,
    sigma: Option<&Bound<'_, PyAny>>,
    map_trust: Py<PyAny>,
) -> PyResult<Selection> {
    let given = args::given;
    let map_args = MapArgs::new(given(map), given(positions), given(sigma), map_trust.bind(py));
    let (model, ev, used) = traverse(py, hmm, [given(obs), given(lik), given(known)], &map_args)?;
    let budget = budget_arg(given(budget), given(cost_budget), given(costs))?;
    let method = method_arg(method.bind(py), "method")?;
    let seed = u64_arg(seed.bind(py), "seed")?;
    let constraints = constraints_arg(must.bind(py), must_not.bind(py))?;
    let options = RouteOptions {
        route: str_arg(route.bind(py), "route")?.parse().map_err(error)?,
        max_memory: u64_arg(max_memory.bind(py), "max_memory")?,
        tolerance_bits: given(tolerance)
            .map(|t| {
                f64_arg(t, "tolerance").map_err(|_| error("tolerance: expected a number of bits"))
            })
            .transpose()?,
        ..RouteOptions::default()
    };
    options.validate().map_err(error)?;
    let outcome = interruptible(py, move || {
        let chain = posterior_chain(&model, &ev).map_err(|e| e.to_string())?;
        Prepared::with_options(&chain, options)
            .select(method, &budget, &constraints, seed)
            .map_err(|e| e.to_string())
    })?
    .map_err(error)?;
    Ok(Selection::new(py, &outcome, used.map(|u| u.trust)))
}

/// The model of `hmm` and the traverse's evidence: `[obs, lik, known]` with the map's evidence
/// multiplied in (and what the map gave, with a map).
fn traverse(
    py: Python<'_>,
    hmm: &Bound<'_, PyAny>,
    [obs, lik, known]: [Option<&Bound<'_, PyAny>>; 3],
    map_args: &MapArgs<'_, '_>,
) -> PyResult<(Hmm, Evidence, Option<MapEvidence>)> {
    let model = hmm_arg(hmm)?.get().inner.clone();
    let mut ev = evidence(&model, obs, lik, known)?;
    let used = map_args.apply(py, model.states(), &mut ev)?;
    Ok((model, ev, used))
}

/// The expected residual entropy ER(subset) in bits of returning the images `subset` (any
/// order, no repeats) from a traverse with evidence `obs` or `lik` and `known` labels, and the
/// map's evidence with `map`, `positions`, `sigma` and `map_trust` (as in select).
#[pyfunction]
#[pyo3(
    signature = (hmm, subset, obs=None, lik=None, known=None,
                 map=None, positions=None, sigma=None, map_trust=args::float(0.25)),
    text_signature = "(hmm, subset, obs=None, lik=None, known=None, \
                      map=None, positions=None, sigma=None, map_trust=0.25)"
)]
#[allow(clippy::too_many_arguments)]
pub fn evaluate(
    py: Python<'_>,
    hmm: &Bound<'_, PyAny>,
    subset: &Bound<'_, PyAny>,
    obs: Option<&Bound<'_, PyAny>>,
    lik: Option<&Bound<'_, PyAny>>,
    known: Option<&Bound<'_, PyAny>>,
    map: Option<&Bound<'_, PyAny>>,
    positions: Option<&Bound<'_, PyAny>>,
    sigma: Option<&Bound<'_, PyAny>>,
    map_trust: Py<PyAny>,
) -> PyResult<f64> {
    let given = args::given;
    let map_args = MapArgs::new(given(map), given(positions), given(sigma), map_trust.bind(py));
    let (model, ev, _) = traverse(py, hmm, [given(obs), given(lik), given(known)], &map_args)?;
    let subset = indices(subset, "subset")?;
    interruptible(py, move || {
        let chain = posterior_chain(&model, &ev).map_err(|e| e.to_string())?;
        expected_residual_entropy(&chain, &subset).map_err(|e| e.to_string())
    })?
    .map_err(error)
}

/// Per image, the expected entropy in bits left after the return of `subset`:
/// E[H(X_t | X_subset, evidence)], 0 for the returned images (the values sum to ER(subset)), as
/// a plan's `entropy_after_bits`. Evidence as in evaluate, without a map. `O(T d^3)`.
#[pyfunction]
#[pyo3(
    signature = (hmm, subset, obs=None, lik=None, known=None),
    text_signature = "(hmm, subset, obs=None, lik=None, known=None)"
)]
pub fn _residual_entropies(
    py: Python<'_>,
    hmm: &Bound<'_, PyAny>,
    subset: &Bound<'_, PyAny>,
    obs: Option<&Bound<'_, PyAny>>,
    lik: Option<&Bound<'_, PyAny>>,
    known: Option<&Bound<'_, PyAny>>,
) -> PyResult<Py<PyArray1<f64>>> {
    let given = args::given;
    let model = hmm_arg(hmm)?.get().inner.clone();
    let ev = evidence(&model, given(obs), given(lik), given(known))?;
    let subset = indices(subset, "subset")?;
    let per = interruptible(py, move || {
        let chain = posterior_chain(&model, &ev).map_err(|e| e.to_string())?;
        residual_entropies(&chain, &subset).map_err(|e| e.to_string())
    })?
    .map_err(error)?;
    Ok(PyArray1::from_vec(py, per).unbind())
}
