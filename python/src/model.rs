//! `downlink.Hmm` and `downlink.Posterior`.

use crate::convert::{
    error, evidence, f64_arg, indices_out, matrix, matrix_out, names, path_arg, u64_arg, usize_arg,
    vector,
};
use crate::map::MapArgs;
use downlink::entropy::entropy_bits;
use downlink::hmm::{self, forward_backward, viterbi};
use downlink::io::{model_to_toml, read_model, write_model};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use rand::SeedableRng;

/// A hidden Markov model over a traverse: initial distribution `initial` (d), transition matrix
/// `transition` (d x d, rows = from state) and emission matrix `emission` (d x m, rows = state,
/// columns = observed symbol; None for a model used with soft evidence only). Every row must sum
/// to 1 (within 1e-6). `states` and `symbols` name the states and symbols (default "0".."d-1"
/// and "0".."m-1"). Raises DownlinkError for an invalid model.
#[pyclass(name = "Hmm", module = "downlink", frozen)]
pub struct Hmm {
    pub inner: hmm::Hmm,
}

impl Hmm {
    /// Wraps a library model.
    pub fn wrap(inner: hmm::Hmm) -> Self {
        Self { inner }
    }
}

/// A new int64 array.
type Ints<'py> = Bound<'py, PyArray1<i64>>;

/// The `Hmm` behind a Python argument.
pub fn hmm_arg<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, Hmm>> {
    obj.cast::<Hmm>().cloned().map_err(|_| {
        let t = obj.get_type().name().map_or_else(|_| "object".into(), |n| n.to_string());
        error(format!("hmm: expected a downlink.Hmm, got {t}"))
    })
}

#[pymethods]
impl Hmm {
    #[new]
    #[pyo3(signature = (initial, transition, emission, states=None, symbols=None))]
    fn new(
        initial: &Bound<'_, PyAny>,
        transition: &Bound<'_, PyAny>,
        emission: Option<&Bound<'_, PyAny>>,
        states: Option<&Bound<'_, PyAny>>,
        symbols: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let pi = vector(initial, "initial")?;
        let a = matrix(transition, "transition")?;
        let states = names(states, "states", a.rows())?;
        let emission = match emission {
            Some(e) => {
                let b = matrix(e, "emission")?;
                Some((names(symbols, "symbols", b.cols())?, b))
            }
            None if symbols.is_some_and(|s| !s.is_none()) => {
                return Err(error("symbols given without an emission matrix"))
            }
            None => None,
        };
        hmm::Hmm::new(states, pi, a, emission).map(Self::wrap).map_err(error)
    }

    /// The seed paper's symmetric model over d states named "0".."d-1" (and the same symbols):
    /// uniform initial distribution, stay in the same state with probability `stay` (else move
    /// to one of the others uniformly), classifier right with probability `accuracy`.
    #[staticmethod]
    fn symmetric(
        d: &Bound<'_, PyAny>,
        stay: &Bound<'_, PyAny>,
        accuracy: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let d = usize_arg(d, "d")?;
        let (stay, accuracy) = (f64_arg(stay, "stay")?, f64_arg(accuracy, "accuracy")?);
        hmm::Hmm::symmetric(d, stay, accuracy).map(Self::wrap).map_err(error)
    }

    /// Reads a model file (MODEL.toml, the format of the command line's --model).
    #[staticmethod]
    fn load(path: &Bound<'_, PyAny>) -> PyResult<Self> {
        let path = path_arg(path, "path")?;
        read_model(&path).map(Self::wrap).map_err(error)
    }

    /// A fitted hmmlearn CategoricalHMM (its startprob_, transmat_ and emissionprob_), with
    /// states "0".."d-1" and symbols "0".."m-1".
    #[staticmethod]
    fn from_hmmlearn(model: &Bound<'_, PyAny>) -> PyResult<Self> {
        let get = |attr: &str| {
            model.getattr(attr).map_err(|_| {
                error(format!(
                    "from_hmmlearn: the model has no {attr} (a fitted hmmlearn CategoricalHMM is \
                     needed)"
                ))
            })
        };
        let pi = vector(&get("startprob_")?, "startprob_")?;
        let a = matrix(&get("transmat_")?, "transmat_")?;
        let b = matrix(&get("emissionprob_")?, "emissionprob_")?;
        let states = names(None, "states", a.rows())?;
        let symbols = names(None, "symbols", b.cols())?;
        hmm::Hmm::new(states, pi, a, Some((symbols, b))).map(Self::wrap).map_err(error)
    }

    /// Writes the model to a file in the MODEL.toml format (read back exactly by Hmm.load and by
    /// the command line's --model).
    fn save(&self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = path_arg(path, "path")?;
        write_model(&path, &self.inner).map_err(error)
    }

    /// The model as MODEL.toml text.
    fn to_toml(&self) -> String {
        model_to_toml(&self.inner)
    }

    /// Initial distribution (d,) float64.
    #[getter]
    fn initial<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.initial())
    }

    /// Transition matrix (d, d) float64, rows = from state.
    #[getter]
    fn transition<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix_out(py, self.inner.transition())
    }

    /// Emission matrix (d, m) float64 (rows = state, columns = symbol), or None.
    #[getter]
    fn emission<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        self.inner.emission().map(|b| matrix_out(py, b)).transpose()
    }

    /// State names.
    #[getter]
    fn states(&self) -> Vec<String> {
        self.inner.states().to_vec()
    }

    /// Symbol names (empty without an emission matrix).
    #[getter]
    fn symbols(&self) -> Vec<String> {
        self.inner.symbols().to_vec()
    }

    /// Number of states d.
    #[getter]
    fn n_states(&self) -> usize {
        self.inner.n_states()
    }

    /// Number of symbols m (0 without an emission matrix).
    #[getter]
    fn n_symbols(&self) -> usize {
        self.inner.symbols().len()
    }

    /// Posterior marginals, Viterbi path, log-likelihood and marginal entropies of a traverse.
    /// Give `obs` (symbol indices or names, one per image) or `lik` (T x d likelihoods); `known`
    /// (T entries, -1 where unknown, else a state index) conditions on labels already known.
    /// With `map` (a `UnitMap`), `positions` (T x 2) and `sigma`, the map's evidence enters
    /// mixed with uniform by `map_trust` (a weight in [0, 1], or "auto"), as in select.
    #[pyo3(
        signature = (obs=None, lik=None, known=None, map=None, positions=None, sigma=None,
                     map_trust=None),
        text_signature = "($self, obs=None, lik=None, known=None, map=None, positions=None, \
                          sigma=None, map_trust=0.25)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn posterior(
        &self,
        py: Python<'_>,
        obs: Option<&Bound<'_, PyAny>>,
        lik: Option<&Bound<'_, PyAny>>,
        known: Option<&Bound<'_, PyAny>>,
        map: Option<&Bound<'_, PyAny>>,
        positions: Option<&Bound<'_, PyAny>>,
        sigma: Option<&Bound<'_, PyAny>>,
        map_trust: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Posterior> {
        let hmm = &self.inner;
        let mut ev = evidence(hmm, obs, lik, known)?;
        let map_args = MapArgs { map, positions, sigma, trust: map_trust };
        let used = map_args.apply(py, hmm.states(), &mut ev)?;
        let (fb, path) = py
            .detach(|| Ok::<_, hmm::HmmError>((forward_backward(hmm, &ev)?, viterbi(hmm, &ev)?)))
            .map_err(error)?;
        let marginals = fb.marginals();
        let entropy: Vec<f64> =
            (0..marginals.rows()).map(|t| entropy_bits(marginals.row(t))).collect();
        Ok(Posterior {
            marginals: matrix_out(py, &marginals)?.unbind(),
            viterbi: indices_out(py, &path.states).unbind(),
            log_likelihood: fb.log_likelihood,
            viterbi_log_joint: path.log_joint,
            entropy_bits: PyArray1::from_vec(py, entropy).unbind(),
            map_trust: used.map(|u| u.trust),
        })
    }

    /// Draws a traverse of `length` images from the model (a ChaCha8 generator seeded with
    /// `seed`, as the library and `downlink bench` do): (states, symbols), two int64 arrays.
    #[pyo3(signature = (length, seed=None), text_signature = "($self, length, seed=0)")]
    fn sample<'py>(
        &self,
        py: Python<'py>,
        length: &Bound<'py, PyAny>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Ints<'py>, Ints<'py>)> {
        let length = usize_arg(length, "length")?;
        let seed = seed.map_or(Ok(0), |s| u64_arg(s, "seed"))?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let s = hmm::sample(&self.inner, length, &mut rng).map_err(error)?;
        Ok((indices_out(py, &s.states), indices_out(py, &s.symbols)))
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<Hmm>().is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        format!("Hmm(states={:?}, symbols={:?})", self.inner.states(), self.inner.symbols())
    }
}

/// What Hmm.posterior returns.
#[pyclass(module = "downlink", frozen)]
pub struct Posterior {
    /// Posterior marginals P(X_t = x | evidence), (T, d) float64; each row sums to 1.
    #[pyo3(get)]
    marginals: Py<PyArray2<f64>>,
    /// The most probable state sequence, (T,) int64.
    #[pyo3(get)]
    viterbi: Py<PyArray1<i64>>,
    /// ln P(evidence) in nats (as hmmlearn's score).
    #[pyo3(get)]
    log_likelihood: f64,
    /// ln P(viterbi path, evidence) in nats.
    #[pyo3(get)]
    viterbi_log_joint: f64,
    /// Marginal entropies H(X_t | evidence) in bits, (T,) float64.
    #[pyo3(get)]
    entropy_bits: Py<PyArray1<f64>>,
    /// With a map: the trust weight its evidence entered with (fitted to the traverse for
    /// map_trust="auto"); None without a map.
    #[pyo3(get)]
    map_trust: Option<f64>,
}

#[pymethods]
impl Posterior {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "Posterior(images={}, log_likelihood={})",
            self.viterbi.bind(py).len().unwrap_or(0),
            self.log_likelihood
        )
    }
}
