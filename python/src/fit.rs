//! `downlink.fit_supervised` and `downlink.baum_welch`.

use crate::convert::{error, f64_arg, indices, u64_arg, usize_arg};
use crate::model::Hmm;
use downlink::hmm::estimate::{self, BaumWelchParams, LabelledSequence, SupervisedParams};
use numpy::{PyArrayDescrMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use rand::SeedableRng;

/// Sequences of non-negative integers: a list (or tuple) of sequences, one per segment, or a
/// single flat sequence of integers (one segment); a 2-D array is one segment per row.
fn sequences(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<Vec<usize>>> {
    let py = obj.py();
    // One flat sequence of integers, or a rectangular 2-D array.
    if let Ok(arr) = py.import("numpy")?.call_method1("asarray", (obj,)) {
        if let Ok(arr) = arr.cast::<PyUntypedArray>() {
            let kind = arr.dtype().kind();
            if matches!(kind, b'i' | b'u') && arr.ndim() == 1 {
                return Ok(vec![indices(obj, name)?]);
            }
            if matches!(kind, b'i' | b'u') && arr.ndim() == 2 {
                let rows = arr.call_method0("tolist")?;
                return rows
                    .try_iter()?
                    .enumerate()
                    .map(|(i, r)| indices(&r?, &format!("{name}[{i}]")))
                    .collect();
            }
        }
    }
    let iter = obj.try_iter().map_err(|_| {
        error(format!("{name}: expected a list of integer sequences (one per segment)"))
    })?;
    iter.enumerate().map(|(i, s)| indices(&s?, &format!("{name}[{i}]"))).collect()
}

/// `"0".."n-1"`.
fn numbered(n: usize) -> Vec<String> {
    (0..n).map(|i| i.to_string()).collect()
}

/// One more than the largest entry, or 0.
fn count(seqs: &[Vec<usize>]) -> usize {
    seqs.iter().flatten().max().map_or(0, |m| m + 1)
}

/// A model counted from labelled sequences (the seed paper's empirical counts): `states` holds
/// the true state indices, one integer sequence per segment (no transition is counted across
/// segments); `obs` the observed symbol indices in the same layout, or None for a model without
/// an emission matrix. `pseudocount` is added to every count before the rows are normalised.
/// States are named "0".."n_states-1" (default: one more than the largest label), symbols
/// "0".."n_symbols-1" (default: one more than the largest symbol).
#[pyfunction]
#[pyo3(
    signature = (states, obs, n_states=None, n_symbols=None, pseudocount=None),
    text_signature = "(states, obs, n_states=None, n_symbols=None, pseudocount=1.0)"
)]
pub fn fit_supervised(
    py: Python<'_>,
    states: &Bound<'_, PyAny>,
    obs: Option<&Bound<'_, PyAny>>,
    n_states: Option<&Bound<'_, PyAny>>,
    n_symbols: Option<&Bound<'_, PyAny>>,
    pseudocount: Option<&Bound<'_, PyAny>>,
) -> PyResult<Hmm> {
    let labels = sequences(states, "states")?;
    let symbols = obs.map(|o| sequences(o, "obs")).transpose()?;
    if let Some(s) = &symbols {
        if s.len() != labels.len() {
            return Err(error(format!(
                "obs: {} sequences for {} sequences of states",
                s.len(),
                labels.len()
            )));
        }
    }
    let d = match n_states {
        Some(n) => usize_arg(n, "n_states")?,
        None => count(&labels),
    };
    let m = match (n_symbols, &symbols) {
        (Some(n), _) => Some(usize_arg(n, "n_symbols")?),
        (None, Some(s)) => Some(count(s)),
        (None, None) => None,
    };
    let pseudocount = pseudocount.map_or(Ok(1.0), |p| f64_arg(p, "pseudocount"))?;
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
/// integer sequence per segment (or one flat sequence); `n_states` hidden states; `restarts`
/// random starting points drawn from a ChaCha8 generator seeded with `seed` (the best final
/// log-likelihood wins, as in `downlink fit --baum-welch`). Returns (Hmm, log_likelihood in
/// nats). Symbols are "0".."n_symbols-1" (default: one more than the largest symbol).
#[pyfunction]
#[pyo3(
    signature = (obs, n_states, restarts=None, seed=None, n_symbols=None, max_iter=None,
                 tolerance=None, pseudocount=None),
    text_signature = "(obs, n_states, restarts=5, seed=0, n_symbols=None, max_iter=500, \
                      tolerance=1e-8, pseudocount=0.0)"
)]
#[allow(clippy::too_many_arguments)]
pub fn baum_welch(
    py: Python<'_>,
    obs: &Bound<'_, PyAny>,
    n_states: &Bound<'_, PyAny>,
    restarts: Option<&Bound<'_, PyAny>>,
    seed: Option<&Bound<'_, PyAny>>,
    n_symbols: Option<&Bound<'_, PyAny>>,
    max_iter: Option<&Bound<'_, PyAny>>,
    tolerance: Option<&Bound<'_, PyAny>>,
    pseudocount: Option<&Bound<'_, PyAny>>,
) -> PyResult<(Hmm, f64)> {
    let seqs = sequences(obs, "obs")?;
    let defaults = BaumWelchParams::default();
    let params = BaumWelchParams {
        n_states: usize_arg(n_states, "n_states")?,
        restarts: restarts.map_or(Ok(defaults.restarts), |r| usize_arg(r, "restarts"))?,
        max_iter: max_iter.map_or(Ok(defaults.max_iter), |r| usize_arg(r, "max_iter"))?,
        tolerance: tolerance.map_or(Ok(defaults.tolerance), |t| f64_arg(t, "tolerance"))?,
        pseudocount: pseudocount.map_or(Ok(defaults.pseudocount), |p| f64_arg(p, "pseudocount"))?,
    };
    let m = match n_symbols {
        Some(n) => usize_arg(n, "n_symbols")?,
        None => count(&seqs),
    };
    let seed = seed.map_or(Ok(0), |s| u64_arg(s, "seed"))?;
    let fit = py
        .detach(|| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            estimate::baum_welch(numbered(m), &seqs, &params, &mut rng)
        })
        .map_err(error)?;
    Ok((Hmm::wrap(fit.hmm), fit.log_likelihood))
}
