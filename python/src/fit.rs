//! `downlink.fit_supervised`, `downlink.baum_welch` and `downlink.BaumWelchResult`.

use crate::args;
use crate::convert::{error, f64_arg, indices, u64_arg, usize_arg};
use crate::interrupt::interruptible;
use crate::model::Hmm;
use downlink::hmm::estimate::{self, BaumWelchParams, LabelledSequence, SupervisedParams};
use downlink::limits::{self, FitSize};
use numpy::{PyArray1, PyArrayDescrMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rand::SeedableRng;

/// Sequences of non-negative integers: with `lengths`, one flat sequence (or an `(n, 1)`
/// column, hmmlearn's `X`) cut into pieces of those lengths; without, a list (or tuple) of
/// sequences, one per segment, or a single flat sequence of integers (one segment); a 2-D
/// array is one segment per row.
pub fn sequences(
    obj: &Bound<'_, PyAny>,
    name: &str,
    lengths: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<Vec<usize>>> {
    if let Some(lengths) = lengths.filter(|l| !l.is_none()) {
        return split(obj, name, lengths);
    }
    let py = obj.py();
    // One flat sequence of integers, or a rectangular 2-D array.
    if let Ok(arr) = py.import("numpy")?.call_method1("asarray", (obj,)) {
        if let Ok(arr) = arr.cast::<PyUntypedArray>() {
            let kind = arr.dtype().kind();
            if matches!(kind, b'i' | b'u') && arr.ndim() == 1 {
                return Ok(vec![indices(obj, name)?]);
            }
            if matches!(kind, b'i' | b'u') && arr.ndim() == 2 {
                return (0..arr.shape()[0])
                    .map(|i| indices(&arr.get_item(i)?, &format!("{name}[{i}]")))
                    .collect();
            }
        }
    }
    let iter = obj.try_iter().map_err(|_| {
        error(format!(
            "{name}: expected a list of integer sequences (one per segment), or one sequence \
             with lengths"
        ))
    })?;
    iter.enumerate().map(|(i, s)| indices(&s?, &format!("{name}[{i}]"))).collect()
}

/// A flat sequence (or `(n, 1)` column) cut into pieces of `lengths`, as hmmlearn's
/// `X, lengths`.
fn split(
    obj: &Bound<'_, PyAny>,
    name: &str,
    lengths: &Bound<'_, PyAny>,
) -> PyResult<Vec<Vec<usize>>> {
    let arr = crate::convert::asarray(obj, name)?;
    let flat = if arr.ndim() == 2 && arr.shape()[1] == 1 {
        arr.call_method1("reshape", (-1,))?
    } else {
        arr.into_any()
    };
    let all = indices(&flat, name)?;
    let lengths = indices(lengths, "lengths")?;
    let total = lengths.iter().try_fold(0usize, |acc, &n| acc.checked_add(n));
    if total != Some(all.len()) {
        return Err(error(format!(
            "lengths: they sum to {}, but {name} has {} entries",
            total.map_or_else(|| "more than 2^64".to_string(), |t| t.to_string()),
            all.len()
        )));
    }
    let mut out = Vec::with_capacity(lengths.len());
    let mut at = 0;
    for n in lengths {
        out.push(all[at..at + n].to_vec());
        at += n;
    }
    Ok(out)
}

/// `"0".."n-1"`.
fn numbered(n: usize) -> Vec<String> {
    (0..n).map(|i| i.to_string()).collect()
}

/// One more than the largest entry, or 0.
fn count(seqs: &[Vec<usize>]) -> usize {
    seqs.iter().flatten().max().map_or(0, |m| m + 1)
}

/// A model counted from labelled sequences (the seed paper's empirical counts): `labels` holds
/// the true state indices, one integer sequence per segment (no transition is counted across
/// segments), or one flat sequence cut by `lengths` (hmmlearn's `X, lengths`); `obs` the
/// observed symbol indices in the same layout, or None for a model without an emission matrix.
/// `pseudocount` is added to every count before the rows are normalised. States are named
/// "0".."n_states-1" (default: one more than the largest label), symbols "0".."n_symbols-1"
/// (default: one more than the largest symbol); a model larger than the library's limit
/// (downlink::limits) is refused before it is made. (The former keyword `states=` for `labels` still works, with a DeprecationWarning.)
#[pyfunction]
#[pyo3(
    signature = (labels=None, obs=None, n_states=None, n_symbols=None,
                 pseudocount=args::float(1.0), lengths=None, **renamed),
    text_signature = "(labels, obs=None, n_states=None, n_symbols=None, pseudocount=1.0, \
                      lengths=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn fit_supervised(
    py: Python<'_>,
    labels: Option<&Bound<'_, PyAny>>,
    obs: Option<&Bound<'_, PyAny>>,
    n_states: Option<&Bound<'_, PyAny>>,
    n_symbols: Option<&Bound<'_, PyAny>>,
    pseudocount: Py<PyAny>,
    lengths: Option<&Bound<'_, PyAny>>,
    renamed: Option<&Bound<'_, PyDict>>,
) -> PyResult<Hmm> {
    let old = args::renamed(py, "fit_supervised", renamed, &[("states", "labels")])?;
    let labels = args::either(labels, old[0].as_ref(), "labels", "states")?;
    let labels = sequences(args::required(labels, "fit_supervised", "labels")?, "labels", lengths)?;
    let symbols = obs.filter(|o| !o.is_none()).map(|o| sequences(o, "obs", lengths)).transpose()?;
    if let Some(s) = &symbols {
        if s.len() != labels.len() {
            return Err(error(format!(
                "obs: {} sequences for {} sequences of labels",
                s.len(),
                labels.len()
            )));
        }
    }
    let d = match n_states.filter(|n| !n.is_none()) {
        Some(n) => usize_arg(n, "n_states")?,
        None => count(&labels),
    };
    let m = match (n_symbols.filter(|n| !n.is_none()), &symbols) {
        (Some(n), _) => Some(usize_arg(n, "n_symbols")?),
        (None, Some(s)) => Some(count(s)),
        (None, None) => None,
    };
    // Before the names of d states and m symbols are made.
    limits::check_model_size(d, m.unwrap_or(0) as u128).map_err(error)?;
    let pseudocount = f64_arg(pseudocount.bind(py), "pseudocount")?;
    let seqs: Vec<LabelledSequence> = match symbols {
        Some(s) => labels
            .into_iter()
            .zip(s)
            .map(|(x, y)| LabelledSequence { states: x, symbols: Some(y) })
            .collect(),
        None => labels.into_iter().map(|x| LabelledSequence { states: x, symbols: None }).collect(),
    };
    let params = SupervisedParams { pseudocount };
    py.detach(|| estimate::fit_supervised(numbered(d), m.map(numbered), &seqs, &params))
        .map(Hmm::wrap)
        .map_err(error)
}

/// A model fitted to unlabelled observations by Baum-Welch EM: `obs` holds symbol indices, one
/// integer sequence per segment (or one flat sequence, cut by `lengths` when given, as
/// hmmlearn's `X, lengths`); `n_states` hidden states; `restarts` random starting points drawn
/// from a ChaCha8 generator seeded with `seed` (the best final log-likelihood wins, as in
/// `downlink fit --baum-welch`). Returns a BaumWelchResult. Symbols are "0".."n_symbols-1"
/// (default: one more than the largest symbol). The library's limits on states, restarts,
/// iterations, model cells and work (downlink::limits, as for `downlink fit`) are checked before
/// anything of that size is made.
#[pyfunction]
#[pyo3(
    signature = (obs, n_states, restarts=args::int(5), seed=args::int(0), n_symbols=None,
                 max_iter=args::int(500), tolerance=args::float(1e-8),
                 pseudocount=args::float(0.0), lengths=None),
    text_signature = "(obs, n_states, restarts=5, seed=0, n_symbols=None, max_iter=500, \
                      tolerance=1e-08, pseudocount=0.0, lengths=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn baum_welch(
    py: Python<'_>,
    obs: &Bound<'_, PyAny>,
    n_states: &Bound<'_, PyAny>,
    restarts: Py<PyAny>,
    seed: Py<PyAny>,
    n_symbols: Option<&Bound<'_, PyAny>>,
    max_iter: Py<PyAny>,
    tolerance: Py<PyAny>,
    pseudocount: Py<PyAny>,
    lengths: Option<&Bound<'_, PyAny>>,
) -> PyResult<BaumWelchResult> {
    let seqs = sequences(obs, "obs", lengths)?;
    let params = BaumWelchParams {
        n_states: usize_arg(n_states, "n_states")?,
        restarts: usize_arg(restarts.bind(py), "restarts")?,
        max_iter: usize_arg(max_iter.bind(py), "max_iter")?,
        tolerance: f64_arg(tolerance.bind(py), "tolerance")?,
        pseudocount: f64_arg(pseudocount.bind(py), "pseudocount")?,
    };
    let m = match n_symbols.filter(|n| !n.is_none()) {
        Some(n) => usize_arg(n, "n_symbols")?,
        None => count(&seqs),
    };
    // Before the names of m symbols and the starting models are made.
    limits::check_baum_welch(&FitSize {
        states: vec![params.n_states],
        restarts: params.restarts,
        max_iter: params.max_iter,
        images: seqs.iter().map(Vec::len).sum(),
        symbols: m,
    })
    .map_err(error)?;
    let seed = u64_arg(seed.bind(py), "seed")?;
    let fit = interruptible(py, move || {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        estimate::baum_welch(numbered(m), &seqs, &params, &mut rng)
    })?
    .map_err(error)?;
    Ok(BaumWelchResult {
        hmm: Py::new(py, Hmm::wrap(fit.hmm))?,
        log_likelihood: fit.log_likelihood,
        iterations: fit.iterations,
        converged: fit.converged,
        history: fit.trace,
        restart_log_likelihoods: fit.restart_log_likelihoods,
    })
}

/// What baum_welch returns: the fitted model and how EM went. Unpacking it as the former
/// `(hmm, log_likelihood)` tuple still works, with a DeprecationWarning.
#[pyclass(module = "downlink", frozen)]
pub struct BaumWelchResult {
    /// The fitted model (of the winning restart), states named "0".."n_states-1".
    #[pyo3(get)]
    hmm: Py<Hmm>,
    /// ln P(obs | hmm) in nats, summed over the sequences (as hmmlearn's score).
    #[pyo3(get)]
    log_likelihood: f64,
    /// EM re-estimations of the winning restart.
    #[pyo3(get)]
    iterations: usize,
    /// Whether the winning restart stopped on the tolerance rather than on max_iter.
    #[pyo3(get)]
    converged: bool,
    history: Vec<f64>,
    restart_log_likelihoods: Vec<f64>,
}

/// The pickled state of a BaumWelchResult.
type FitState = (Py<Hmm>, f64, usize, bool, Vec<f64>, Vec<f64>);

impl BaumWelchResult {
    /// The former tuple, with a DeprecationWarning.
    fn old_tuple(&self, py: Python<'_>) -> PyResult<(Py<Hmm>, f64)> {
        args::deprecated(
            py,
            "baum_welch returns a BaumWelchResult: use .hmm and .log_likelihood (unpacking it \
             as a tuple will be removed)",
        )?;
        Ok((self.hmm.clone_ref(py), self.log_likelihood))
    }
}

#[pymethods]
impl BaumWelchResult {
    /// Log-likelihood of the winning restart at its random start and after each
    /// re-estimation, (iterations + 1,) float64; its last entry is log_likelihood.
    #[getter]
    fn history<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.history)
    }

    /// Final log-likelihood of every restart, in the order the starting points were drawn,
    /// (restarts,) float64.
    #[getter]
    fn restart_log_likelihoods<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.restart_log_likelihoods)
    }

    /// Deprecated: `hmm, ll = baum_welch(...)` (iterates over (hmm, log_likelihood)).
    fn __iter__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let t = self.old_tuple(py)?;
        t.into_pyobject(py)?.try_iter().map(Bound::into_any)
    }

    /// Deprecated: `result[0]` is hmm, `result[1]` log_likelihood.
    fn __getitem__<'py>(&self, py: Python<'py>, i: isize) -> PyResult<Bound<'py, PyAny>> {
        let t = self.old_tuple(py)?.into_pyobject(py)?;
        t.as_any().get_item(i)
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<BaumWelchResult>().is_ok_and(|o| {
            let o = o.get();
            o.hmm.get().inner == self.hmm.get().inner
                && o.log_likelihood.to_bits() == self.log_likelihood.to_bits()
                && o.iterations == self.iterations
                && o.converged == self.converged
                && o.history == self.history
                && o.restart_log_likelihoods == self.restart_log_likelihoods
        })
    }

    #[staticmethod]
    #[pyo3(name = "_from_state")]
    fn from_state(state: FitState) -> Self {
        let (hmm, log_likelihood, iterations, converged, history, restarts) = state;
        Self {
            hmm,
            log_likelihood,
            iterations,
            converged,
            history,
            restart_log_likelihoods: restarts,
        }
    }

    /// Pickles as its model and numbers.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (FitState,))> {
        let make = py.get_type::<BaumWelchResult>().getattr("_from_state")?;
        let state = (
            self.hmm.clone_ref(py),
            self.log_likelihood,
            self.iterations,
            self.converged,
            self.history.clone(),
            self.restart_log_likelihoods.clone(),
        );
        Ok((make, (state,)))
    }

    fn __repr__(&self) -> String {
        format!(
            "BaumWelchResult(n_states={}, log_likelihood={}, iterations={}, converged={})",
            self.hmm.get().inner.n_states(),
            self.log_likelihood,
            self.iterations,
            self.converged
        )
    }
}
