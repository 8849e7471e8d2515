//! `downlink.select`, `downlink.evaluate` and `downlink.Selection`.

use crate::convert::{error, evidence, indices, indices_out, str_arg, u64_arg, usize_arg};
use crate::map::MapArgs;
use crate::model::hmm_arg;
use downlink::hmm::{posterior_chain, HmmError};
use downlink::select::{
    exact_memory_bytes, expected_residual_entropy, Budget, Certified, Constraints, Method,
    Prepared, RouteOptions,
};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;

/// What select returns: the images to return and their score.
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
    /// For "optimal" on the banded route: the band half-width w it ended with; else None.
    #[pyo3(get)]
    band: Option<usize>,
    /// For "optimal" on the banded route: why the band stopped widening, "tolerance" (the gap is
    /// within it), "memory" (max_memory allows no wider band) or "stalled" (a wider band no
    /// longer shrank the gap: the rest is the gap of the price relaxation, common with cost
    /// budgets); else None.
    #[pyo3(get)]
    band_stop: Option<&'static str>,
    /// For "optimal": the exact route's memory estimate in bytes (segment-cost table plus DP),
    /// whichever route answered; the "auto" route takes the exact route when it is at most
    /// max_memory. None for the other methods.
    #[pyo3(get)]
    exact_memory_bytes: Option<u64>,
    /// With a map: the trust weight its evidence entered with (fitted to the traverse for
    /// map_trust="auto"); None without a map.
    #[pyo3(get)]
    map_trust: Option<f64>,
}

#[pymethods]
impl Selection {
    fn __repr__(&self, py: Python<'_>) -> String {
        let sel = self.selected.bind(py).to_vec().unwrap_or_default();
        format!(
            "Selection(method={:?}, selected={:?}, expected_residual_entropy_bits={})",
            self.method, sel, self.expected_residual_entropy_bits
        )
    }
}

/// `Some(obj)` unless it is `None`.
fn given<'a, 'py>(obj: Option<&'a Bound<'py, PyAny>>) -> Option<&'a Bound<'py, PyAny>> {
    obj.filter(|o| !o.is_none())
}

/// Chooses the images to return from a traverse within a budget.
///
/// Give the evidence as `obs` (symbol indices or names) or `lik` (T x d likelihoods), and the
/// budget as `budget` (a number of images) or `cost_budget` with `costs` (one positive integer
/// size per image). `method` is "optimal" (the exact minimum of the expected residual entropy),
/// "periodic", "random" (seeded by `seed`), "uncertainty" or "greedy". `must` and `must_not` are
/// images that must or must not be returned; `known` (T entries, -1 where unknown) gives labels
/// already known, whose images are never returned. For "optimal", `route` ("auto", the default:
/// the exact table when it fits `max_memory` bytes, default 2 GiB, else the certified banded
/// route; "exact"; "banded") and `tolerance` (the largest accepted gap in bits, default 1e-6
/// times the prior residual entropy) choose how; the result's `exact`, `lower_bound_bits`,
/// `gap_bits` and `band` say what was proven. With `map` (a `UnitMap`), `positions` (T x 2, in
/// the map's coordinates) and `sigma` (metres, a number or T), each image's unit probabilities
/// on the map, mixed with uniform by `map_trust` (a weight in [0, 1], or "auto"), multiply its
/// evidence, as the command line's --map does. The interpreter is released while the library
/// works.
#[pyfunction]
#[pyo3(
    signature = (hmm, obs=None, lik=None, budget=None, cost_budget=None, costs=None,
                 method=None, seed=None, must=None, must_not=None, known=None,
                 route=None, max_memory=None, tolerance=None,
                 map=None, positions=None, sigma=None, map_trust=None),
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
    method: Option<&Bound<'_, PyAny>>,
    seed: Option<&Bound<'_, PyAny>>,
    must: Option<&Bound<'_, PyAny>>,
    must_not: Option<&Bound<'_, PyAny>>,
    known: Option<&Bound<'_, PyAny>>,
    route: Option<&Bound<'_, PyAny>>,
    max_memory: Option<&Bound<'_, PyAny>>,
    tolerance: Option<&Bound<'_, PyAny>>,
    map: Option<&Bound<'_, PyAny>>,
    positions: Option<&Bound<'_, PyAny>>,
    sigma: Option<&Bound<'_, PyAny>>,
    map_trust: Option<&Bound<'_, PyAny>>,
) -> PyResult<Selection> {
    let model = hmm_arg(hmm)?;
    let model = &model.get().inner;
    let mut ev = evidence(model, given(obs), given(lik), given(known))?;
    let map_args = MapArgs {
        map: given(map),
        positions: given(positions),
        sigma: given(sigma),
        trust: given(map_trust),
    };
    let used = map_args.apply(py, model.states(), &mut ev)?;
    let budget = match (given(budget), given(cost_budget), given(costs)) {
        (Some(_), Some(_), _) => {
            return Err(error("give budget (a number of images) or cost_budget, not both"))
        }
        (Some(_), None, Some(_)) => {
            return Err(error("costs are used with cost_budget, not with budget"))
        }
        (Some(k), None, None) => Budget::Count(usize_arg(k, "budget")?),
        (None, Some(b), Some(c)) => {
            let costs = indices(c, "costs")?.into_iter().map(|c| c as u64).collect();
            Budget::Cost { costs, budget: u64_arg(b, "cost_budget")? }
        }
        (None, Some(_), None) => {
            return Err(error("cost_budget needs costs (one positive integer size per image)"))
        }
        (None, None, _) => {
            return Err(error(
                "no budget: give budget (a number of images) or cost_budget with costs",
            ))
        }
    };
    let method: Method = match given(method) {
        Some(m) => str_arg(m, "method")?.parse().map_err(error)?,
        None => Method::Optimal,
    };
    let seed = given(seed).map_or(Ok(0), |s| u64_arg(s, "seed"))?;
    let constraints = Constraints {
        must: given(must).map_or(Ok(Vec::new()), |m| indices(m, "must"))?,
        must_not: given(must_not).map_or(Ok(Vec::new()), |m| indices(m, "must_not"))?,
    };
    let mut options = RouteOptions::default();
    if let Some(r) = given(route) {
        options.route = str_arg(r, "route")?.parse().map_err(error)?;
    }
    if let Some(m) = given(max_memory) {
        options.max_memory = u64_arg(m, "max_memory")?;
    }
    if let Some(t) = given(tolerance) {
        let t = t.extract().map_err(|_| error("tolerance: expected a number of bits"))?;
        options.tolerance_bits = Some(t);
    }
    options.validate().map_err(error)?;
    let exact_bytes = (method == Method::Optimal).then(|| exact_memory_bytes(ev.len(), &budget));
    let (sel, cert, prior) = py
        .detach(|| {
            let chain = posterior_chain(model, &ev).map_err(|e| e.to_string())?;
            let prepared = Prepared::with_options(&chain, options);
            let (sel, cert) = if method == Method::Optimal {
                let c: Certified =
                    prepared.optimal(&budget, &constraints).map_err(|e| e.to_string())?;
                (c.selection.clone(), Some(c))
            } else {
                let sel =
                    prepared.run(method, &budget, &constraints, seed).map_err(|e| e.to_string())?;
                (sel, None)
            };
            Ok::<_, String>((sel, cert, prepared.prior_residual_entropy_bits()))
        })
        .map_err(error)?;
    Ok(Selection {
        exact: cert.as_ref().map(|c| c.exact),
        lower_bound_bits: cert.as_ref().map(|c| c.lower_bound_bits),
        gap_bits: cert.as_ref().map(|c| c.gap_bits),
        band: cert.as_ref().and_then(|c| c.band),
        band_stop: cert.as_ref().and_then(|c| c.band_stop).map(|s| s.name()),
        exact_memory_bytes: exact_bytes,
        selected: indices_out(py, &sel.selected).unbind(),
        expected_residual_entropy_bits: sel.expected_residual_entropy_bits,
        prior_residual_entropy_bits: prior,
        information_gain_bits: prior - sel.expected_residual_entropy_bits,
        method: method.name().to_owned(),
        map_trust: used.map(|u| u.trust),
    })
}

/// The expected residual entropy ER(subset) in bits of returning the images `subset` (any
/// order, no repeats) from a traverse with evidence `obs` or `lik` and `known` labels, and the
/// map's evidence with `map`, `positions`, `sigma` and `map_trust` (as in select).
#[pyfunction]
#[pyo3(
    signature = (hmm, subset, obs=None, lik=None, known=None,
                 map=None, positions=None, sigma=None, map_trust=None),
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
    map_trust: Option<&Bound<'_, PyAny>>,
) -> PyResult<f64> {
    let model = hmm_arg(hmm)?;
    let model = &model.get().inner;
    let mut ev = evidence(model, given(obs), given(lik), given(known))?;
    let map_args = MapArgs {
        map: given(map),
        positions: given(positions),
        sigma: given(sigma),
        trust: given(map_trust),
    };
    map_args.apply(py, model.states(), &mut ev)?;
    let subset = indices(subset, "subset")?;
    py.detach(|| {
        let chain = posterior_chain(model, &ev).map_err(|e: HmmError| e.to_string())?;
        expected_residual_entropy(&chain, &subset).map_err(|e| e.to_string())
    })
    .map_err(error)
}
