//! `downlink.Hmm` and `downlink.Posterior`.

use crate::args;
use crate::convert::{
    error, evidence, f64_arg, indices, indices_out, matrix, matrix_out, names, path_arg, str_arg,
    u64_arg, usize_arg, vector,
};
use crate::interrupt::interruptible;
use crate::map::MapArgs;
use downlink::entropy::entropy_bits;
use downlink::hmm::{self, forward_backward, viterbi};
use downlink::io::{model_to_toml, parse_model, read_model, write_model};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rand::SeedableRng;

/// A hidden Markov model over a traverse: initial distribution `initial` (d), transition matrix
/// `transition` (d x d, rows = from state) and emission matrix `emission` (d x m, rows = state,
/// columns = observed symbol; None for a model used with soft evidence only). Every row must sum
/// to 1 (within 1e-6). `state_names` and `symbol_names` name the states and symbols (default
/// "0".."d-1" and "0".."m-1"; the former keywords `states=` and `symbols=` still work, with a
/// DeprecationWarning). Raises DownlinkError for an invalid model. Pickles as its MODEL.toml
/// text.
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
    #[pyo3(
        signature = (initial, transition, emission, state_names=None, symbol_names=None,
                     **renamed),
        text_signature = "(initial, transition, emission, state_names=None, symbol_names=None)"
    )]
    fn new(
        py: Python<'_>,
        initial: &Bound<'_, PyAny>,
        transition: &Bound<'_, PyAny>,
        emission: Option<&Bound<'_, PyAny>>,
        state_names: Option<&Bound<'_, PyAny>>,
        symbol_names: Option<&Bound<'_, PyAny>>,
        renamed: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let old = args::renamed(
            py,
            "Hmm",
            renamed,
            &[("states", "state_names"), ("symbols", "symbol_names")],
        )?;
        let state_names = args::either(state_names, old[0].as_ref(), "state_names", "states")?;
        let symbol_names = args::either(symbol_names, old[1].as_ref(), "symbol_names", "symbols")?;
        let pi = vector(initial, "initial")?;
        let a = matrix(transition, "transition")?;
        let states = names(state_names, "state_names", a.rows())?;
        let emission = match args::given(emission) {
            Some(e) => {
                let b = matrix(e, "emission")?;
                Some((names(symbol_names, "symbol_names", b.cols())?, b))
            }
            None if symbol_names.is_some() => {
                return Err(error("symbol_names given without an emission matrix"))
            }
            None => None,
        };
        hmm::Hmm::new(states, pi, a, emission).map(Self::wrap).map_err(error)
    }

    /// The seed paper's symmetric model over `n_states` states named "0".."n_states-1" (and
    /// the same symbols): uniform initial distribution, stay in the same state with probability
    /// `stay` (else move to one of the others uniformly), classifier right with probability
    /// `accuracy`. (The former keyword `d=` still works, with a DeprecationWarning.)
    #[staticmethod]
    #[pyo3(
        signature = (n_states=None, stay=None, accuracy=None, **renamed),
        text_signature = "(n_states, stay, accuracy)"
    )]
    fn symmetric(
        py: Python<'_>,
        n_states: Option<&Bound<'_, PyAny>>,
        stay: Option<&Bound<'_, PyAny>>,
        accuracy: Option<&Bound<'_, PyAny>>,
        renamed: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let old = args::renamed(py, "Hmm.symmetric", renamed, &[("d", "n_states")])?;
        let n_states = args::either(n_states, old[0].as_ref(), "n_states", "d")?;
        let f = "Hmm.symmetric";
        let d = usize_arg(args::required(n_states, f, "n_states")?, "n_states")?;
        let stay = f64_arg(args::required(stay, f, "stay")?, "stay")?;
        let accuracy = f64_arg(args::required(accuracy, f, "accuracy")?, "accuracy")?;
        hmm::Hmm::symmetric(d, stay, accuracy).map(Self::wrap).map_err(error)
    }

    /// A model from MODEL.toml text (the format of Hmm.to_toml, Hmm.save and the command
    /// line's --model); messages name it "model".
    #[staticmethod]
    fn from_toml(text: &Bound<'_, PyAny>) -> PyResult<Self> {
        let text = str_arg(text, "text")?;
        parse_model(&text, "model").map(Self::wrap).map_err(error)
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
        let states = names(None, "state_names", a.rows())?;
        let symbols = names(None, "symbol_names", b.cols())?;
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
    fn state_names(&self) -> Vec<String> {
        self.inner.states().to_vec()
    }

    /// Symbol names (empty without an emission matrix).
    #[getter]
    fn symbol_names(&self) -> Vec<String> {
        self.inner.symbols().to_vec()
    }

    /// Deprecated name of state_names (a DeprecationWarning; it will be removed).
    #[getter]
    fn states(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        args::deprecated(py, "Hmm.states is now Hmm.state_names (states will be removed)")?;
        Ok(self.state_names())
    }

    /// Deprecated name of symbol_names (a DeprecationWarning; it will be removed).
    #[getter]
    fn symbols(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        args::deprecated(py, "Hmm.symbols is now Hmm.symbol_names (symbols will be removed)")?;
        Ok(self.symbol_names())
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
    /// Give `obs` (symbol indices or names, one per image, not a mix) or `lik` (T x d
    /// likelihoods P(image | state); a classifier's class probabilities go through
    /// soft_evidence first); `known` (T entries, -1 or None where unknown, else a state index
    /// or name) conditions on labels already known.
    /// With `map` (a `UnitMap`), `positions` (T x 2) and `sigma`, the map's evidence enters
    /// mixed with uniform by `map_trust` (a weight in [0, 1], or "auto"), as in select.
    #[pyo3(
        signature = (obs=None, lik=None, known=None, map=None, positions=None, sigma=None,
                     map_trust=args::float(0.25)),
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
        map_trust: Py<PyAny>,
    ) -> PyResult<Posterior> {
        let map_trust = Some(map_trust.bind(py));
        let hmm = self.inner.clone();
        let mut ev = evidence(&hmm, obs, lik, known)?;
        let map_args = MapArgs { map, positions, sigma, trust: map_trust };
        let used = map_args.apply(py, hmm.states(), &mut ev)?;
        let (fb, path) = interruptible(py, move || {
            Ok::<_, hmm::HmmError>((forward_backward(&hmm, &ev)?, viterbi(&hmm, &ev)?))
        })?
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
    /// `seed`, as the library and its benchmark harness do): (labels, obs), the state index and
    /// the symbol index of each image, two int64 arrays.
    #[pyo3(signature = (length, seed=args::int(0)), text_signature = "($self, length, seed=0)")]
    fn sample<'py>(
        &self,
        py: Python<'py>,
        length: &Bound<'py, PyAny>,
        seed: Py<PyAny>,
    ) -> PyResult<(Ints<'py>, Ints<'py>)> {
        let length = usize_arg(length, "length")?;
        let seed = u64_arg(seed.bind(py), "seed")?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let s = hmm::sample(&self.inner, length, &mut rng).map_err(error)?;
        Ok((indices_out(py, &s.states), indices_out(py, &s.symbols)))
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<Hmm>().is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        format!(
            "Hmm(state_names={:?}, symbol_names={:?})",
            self.inner.states(),
            self.inner.symbols()
        )
    }

    /// Pickles as MODEL.toml text (read back exactly).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_toml = py.get_type::<Hmm>().getattr("from_toml")?;
        Ok((from_toml, (model_to_toml(&self.inner),)))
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
    #[staticmethod]
    #[pyo3(name = "_from_state")]
    fn from_state(
        py: Python<'_>,
        state: (Py<PyAny>, Py<PyAny>, f64, f64, Py<PyAny>, Option<f64>),
    ) -> PyResult<Self> {
        let (marginals, viterbi, log_likelihood, viterbi_log_joint, entropy, map_trust) = state;
        let cast = |o: &Py<PyAny>, name: &str| {
            let m = matrix(o.bind(py), name)?;
            matrix_out(py, &m).map(Bound::unbind)
        };
        Ok(Posterior {
            marginals: cast(&marginals, "marginals")?,
            viterbi: indices_out(py, &indices(viterbi.bind(py), "viterbi")?).unbind(),
            log_likelihood,
            viterbi_log_joint,
            entropy_bits: PyArray1::from_vec(py, vector(entropy.bind(py), "entropy_bits")?)
                .unbind(),
            map_trust,
        })
    }

    /// Pickles as its arrays and numbers.
    #[allow(clippy::type_complexity)]
    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, ((Py<PyAny>, Py<PyAny>, f64, f64, Py<PyAny>, Option<f64>),))>
    {
        let make = py.get_type::<Posterior>().getattr("_from_state")?;
        let state = (
            self.marginals.clone_ref(py).into_any(),
            self.viterbi.clone_ref(py).into_any(),
            self.log_likelihood,
            self.viterbi_log_joint,
            self.entropy_bits.clone_ref(py).into_any(),
            self.map_trust,
        );
        Ok((make, (state,)))
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "Posterior(images={}, log_likelihood={})",
            self.viterbi.bind(py).len().unwrap_or(0),
            self.log_likelihood
        )
    }
}

/// The traverse model that ships with downlink, the one `downlink run` uses when no --model is
/// given: trained on AI4Mars Curiosity Navcam terrain labels, states and symbols bedrock, sand
/// and soil (the classes of TextureClassifier.default(), in the same order).
#[pyfunction]
pub fn default_model() -> PyResult<Hmm> {
    downlink::defaults::model().map(Hmm::wrap).map_err(error)
}

/// Soft evidence from a classifier's class probabilities: the likelihoods `lik` that
/// select, evaluate and Hmm.posterior take. `probabilities` (T, d) holds P(class | image) per
/// image, `frequencies` (d,) the classes' frequencies in the classifier's training set
/// (TextureClassifier.class_frequencies); by Bayes' rule P(image | class) is proportional to
/// P(class | image) / P(class), so row t is max(p_t, 1e-6) / frequencies (the floor keeps a
/// class the classifier all but rules out possible, so that one overconfident image cannot
/// veto its neighbours). Raw probabilities given as `lik` would count the training set's
/// class balance once more at every image. Columns in the order of the model's states.
#[pyfunction]
pub fn soft_evidence<'py>(
    py: Python<'py>,
    probabilities: &Bound<'py, PyAny>,
    frequencies: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let p = matrix(probabilities, "probabilities")?;
    let prior = vector(frequencies, "frequencies")?;
    if p.cols() != prior.len() {
        return Err(error(format!(
            "probabilities: {} columns for {} class frequencies (one column per class)",
            p.cols(),
            prior.len()
        )));
    }
    if prior.len() < 2 {
        return Err(error(format!(
            "frequencies: at least 2 classes are needed, got {}",
            prior.len()
        )));
    }
    args::at_most(prior.len(), hmm::MAX_SYMMETRIC_STATES, "frequencies", "classes")?;
    if prior.iter().any(|f| !(f.is_finite() && *f > 0.0)) {
        return Err(error("frequencies: every class frequency must be a finite number > 0"));
    }
    // A model of the right size only fixes the number of states of the evidence.
    let shape = hmm::Hmm::symmetric(prior.len(), 0.5, 0.5).map_err(error)?;
    let rows: Vec<Vec<f64>> = (0..p.rows()).map(|t| p.row(t).to_vec()).collect();
    let ev =
        hmm::Evidence::from_class_probabilities(&shape, &rows, &prior).map_err(|e| match e {
            hmm::HmmError::BadLikelihood { t } => error(format!(
                "probabilities: image {t}: every probability must be a finite number >= 0"
            )),
            e => error(e),
        })?;
    matrix_out(py, ev.likelihoods())
}
