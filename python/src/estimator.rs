//! The compiled steps of `downlink.CategoricalHMM` (python/downlink/_estimator.py): scores,
//! posteriors, Viterbi paths and the E-step of Baum-Welch, on the library's forward-backward
//! and Viterbi, for a model given as hmmlearn's arrays and sequences given as hmmlearn's `X,
//! lengths`.
//!
//! The library's Baum-Welch (`estimate::baum_welch`) starts from random models and stops on
//! its own rule; an hmmlearn estimator starts from the parameters it holds and stops when an
//! iteration gains less than `tol`, re-estimating once more. So the E-step is here, written on
//! the library's `forward_backward` like the library's own, and the M-step (hmmlearn's
//! Dirichlet-prior update) in Python.

use crate::convert::{error, matrix, matrix_out, vector};
use crate::fit::sequences;
use crate::interrupt::interruptible;
use downlink::hmm::estimate::expected_counts;
use downlink::hmm::{forward_backward, viterbi, Evidence, Hmm, HmmError};
use downlink::Matrix;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

/// hmmlearn's `startprob_`, `transmat_` and `emissionprob_`.
type Arrays<'py> = (Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>);

/// The library model of hmmlearn's arrays, and the symbol sequences of `X` (a flat int64
/// array) cut by `lengths`.
fn inputs(
    model: &Arrays<'_>,
    x: &Bound<'_, PyAny>,
    lengths: &Bound<'_, PyAny>,
) -> PyResult<(Hmm, Vec<Vec<usize>>)> {
    let pi = vector(&model.0, "startprob_")?;
    let a = matrix(&model.1, "transmat_")?;
    let b = matrix(&model.2, "emissionprob_")?;
    let states = (0..a.rows()).map(|i| i.to_string()).collect();
    let symbols = (0..b.cols()).map(|i| i.to_string()).collect();
    let hmm = Hmm::new(states, pi, a, Some((symbols, b))).map_err(error)?;
    Ok((hmm, sequences(x, "X", Some(lengths))?))
}

/// A (T, d) float64 array.
type Floats2<'py> = Bound<'py, PyArray2<f64>>;

/// `(log_likelihood, posteriors)`: ln P(X) summed over the sequences, and the (n, d) state
/// posteriors of every sample (when `posteriors`), as hmmlearn's `score_samples`.
#[pyfunction]
pub fn _categorical_score<'py>(
    py: Python<'py>,
    model: Arrays<'py>,
    x: &Bound<'py, PyAny>,
    lengths: &Bound<'py, PyAny>,
    posteriors: bool,
) -> PyResult<(f64, Option<Floats2<'py>>)> {
    let (hmm, seqs) = inputs(&model, x, lengths)?;
    let (ll, post) = interruptible(py, move || {
        let d = hmm.n_states();
        let total: usize = seqs.iter().map(Vec::len).sum();
        let mut out = Matrix::zeros(if posteriors { total } else { 0 }, d);
        let mut ll = 0.0;
        let mut row = 0;
        for seq in &seqs {
            let fb = forward_backward(&hmm, &Evidence::from_symbols(&hmm, seq)?)?;
            ll += fb.log_likelihood;
            if posteriors {
                let m = fb.marginals();
                for t in 0..m.rows() {
                    out.row_mut(row).copy_from_slice(m.row(t));
                    row += 1;
                }
            }
        }
        Ok::<_, HmmError>((ll, out))
    })?
    .map_err(error)?;
    let post = if posteriors { Some(matrix_out(py, &post)?) } else { None };
    Ok((ll, post))
}

/// `(log_prob, states)`: the Viterbi path of every sequence, concatenated, and the sum of their
/// ln P(path, X), as hmmlearn's `decode(algorithm="viterbi")`.
#[pyfunction]
pub fn _categorical_viterbi<'py>(
    py: Python<'py>,
    model: Arrays<'py>,
    x: &Bound<'py, PyAny>,
    lengths: &Bound<'py, PyAny>,
) -> PyResult<(f64, Bound<'py, PyArray1<i64>>)> {
    let (hmm, seqs) = inputs(&model, x, lengths)?;
    let (lp, states) = interruptible(py, move || {
        let mut lp = 0.0;
        let mut states = Vec::new();
        for seq in &seqs {
            let path = viterbi(&hmm, &Evidence::from_symbols(&hmm, seq)?)?;
            lp += path.log_joint;
            states.extend(path.states.iter().map(|&s| s as i64));
        }
        Ok::<_, HmmError>((lp, states))
    })?
    .map_err(error)?;
    Ok((lp, PyArray1::from_vec(py, states)))
}

/// The E-step's expected counts: `start` (d,), the posteriors of the first sample of every
/// sequence summed; `trans` (d, d), the expected transitions summed over every sequence of at
/// least 2 samples; `obs` (d, m), the posteriors summed per symbol; and ln P(X).
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn _categorical_estep<'py>(
    py: Python<'py>,
    model: Arrays<'py>,
    x: &Bound<'py, PyAny>,
    lengths: &Bound<'py, PyAny>,
) -> PyResult<(Bound<'py, PyArray1<f64>>, Floats2<'py>, Floats2<'py>, f64)> {
    let (hmm, seqs) = inputs(&model, x, lengths)?;
    let c = interruptible(py, move || expected_counts(&hmm, &seqs))?.map_err(error)?;
    Ok((
        PyArray1::from_vec(py, c.pi),
        matrix_out(py, &c.a)?,
        matrix_out(py, &c.b)?,
        c.log_likelihood,
    ))
}

/// Refuses a model of `states` and `symbols` above the library's limit on model cells
/// (`downlink::limits::check_model_size`), before its arrays are made.
#[pyfunction]
pub fn _check_model_size(states: usize, symbols: u128) -> PyResult<()> {
    downlink::limits::check_model_size(states, symbols).map_err(error)
}
