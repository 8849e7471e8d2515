"""downlink.CategoricalHMM: an estimator in the shape of hmmlearn's CategoricalHMM.

The same constructor, methods, attributes and stopping rule as ``hmmlearn.hmm.CategoricalHMM``
(hmmlearn 0.3), so that code written for hmmlearn runs with ``from downlink import
CategoricalHMM`` and gives the same answers: forward-backward, Viterbi and the E-step of
Baum-Welch are the library's (``downlink._downlink``); the M-step is hmmlearn's Dirichlet-prior
update; random draws (the starting parameters of ``init_params``, ``sample``) come from NumPy's
``RandomState`` exactly as hmmlearn draws them, so a seeded ``random_state`` gives hmmlearn's
numbers as well. ``implementation`` is accepted for compatibility: both values compute with the
library's scaled recursions.
"""

import logging
import numbers
import sys
from collections import deque

import numpy as np

from . import _downlink
from ._downlink import DownlinkError, Hmm

_log = logging.getLogger("downlink")

_DECODERS = ("viterbi", "map")


def _check_random_state(seed, name="random_state"):
    """A ``numpy.random.RandomState`` from None (NumPy's global one), an int seed or a
    RandomState, as hmmlearn (scikit-learn's ``check_random_state``) takes it."""
    if seed is None or seed is np.random:
        return np.random.mtrand._rand
    if isinstance(seed, numbers.Integral) and not isinstance(seed, bool):
        return np.random.RandomState(seed)
    if isinstance(seed, np.random.RandomState):
        return seed
    raise DownlinkError(f"{name}: expected None, an int seed or a numpy.random.RandomState, "
                        f"got {type(seed).__name__}")


def _normalize(a, axis=None):
    """Normalises in place to sum 1 (along ``axis``; an all-zero row stays zero), as hmmlearn."""
    a_sum = a.sum(axis)
    if axis and a.ndim > 1:
        a_sum[a_sum == 0] = 1
        shape = list(a.shape)
        shape[axis] = 1
        a_sum.shape = shape
    a /= a_sum


class ConvergenceMonitor:
    """How EM went, as hmmlearn's ``ConvergenceMonitor``: ``history`` holds the log-likelihood
    (nats) of the data under the parameters of each iteration's E-step, ``iter`` the iterations
    made; EM has ``converged`` when ``n_iter`` iterations are done or the last one gained less
    than ``tol``. With ``verbose``, each iteration is reported on stderr."""

    _template = "{iter:>10d} {log_prob:>16.8f} {delta:>+16.8f}"

    def __init__(self, tol, n_iter, verbose):
        """A monitor stopping after ``n_iter`` iterations or a gain below ``tol``."""
        self.tol = tol
        self.n_iter = n_iter
        self.verbose = verbose
        self.history = deque()
        self.iter = 0

    def __repr__(self):
        params = sorted(dict(vars(self), history=list(self.history)).items())
        return "ConvergenceMonitor(" + ", ".join(f"{k}={v!r}" for k, v in params) + ")"

    def _reset(self):
        self.iter = 0
        self.history.clear()

    def report(self, log_prob):
        """Records the log-likelihood of one iteration (and prints it when ``verbose``)."""
        if self.verbose:
            delta = log_prob - self.history[-1] if self.history else np.nan
            print(self._template.format(iter=self.iter + 1, log_prob=log_prob, delta=delta),
                  file=sys.stderr)
        precision = np.finfo(float).eps ** 0.5
        if self.history and (log_prob - self.history[-1]) < -precision:
            _log.warning("Model is not converging: %s is below %s", log_prob, self.history[-1])
        self.history.append(log_prob)
        self.iter += 1

    @property
    def converged(self):
        """Whether EM stopped: ``n_iter`` iterations made, or the last gain below ``tol``."""
        return (self.iter == self.n_iter
                or (len(self.history) >= 2 and self.history[-1] - self.history[-2] < self.tol))


_PARAMS = ("n_components", "startprob_prior", "transmat_prior", "emissionprob_prior",
           "n_features", "algorithm", "random_state", "n_iter", "tol", "verbose", "params",
           "init_params", "implementation")


class CategoricalHMM:
    """A hidden Markov model with categorical (discrete) emissions, in hmmlearn's shape.

    The constructor, ``fit``, ``predict``, ``predict_proba``, ``score``, ``score_samples``,
    ``decode`` and ``sample`` take and return what ``hmmlearn.hmm.CategoricalHMM`` does:
    ``X`` an (n_samples, 1) array of non-negative integer symbols (a 1-D array is taken as
    one column), ``lengths`` the lengths of the sequences concatenated in ``X``. Fitted
    attributes: ``startprob_`` (n_components,), ``transmat_`` (n_components, n_components),
    ``emissionprob_`` (n_components, n_features), ``n_features`` and ``monitor_`` (a
    ConvergenceMonitor: ``converged``, ``iter``, ``history``). ``fit`` runs Baum-Welch from
    the parameters ``init_params`` leaves (set them yourself and give ``init_params=""`` to
    start from your own), re-estimating those in ``params`` under Dirichlet priors, for at
    most ``n_iter`` iterations, stopping once an iteration gains less than ``tol`` in
    log-likelihood: hmmlearn's rule, with hmmlearn's answers (to rounding).

    Errors are DownlinkError (a ValueError) with one line. ``to_hmm()`` gives the model as a
    ``downlink.Hmm`` for ``select``; ``from_hmmlearn`` and ``to_hmmlearn`` convert.
    """

    def __init__(self, n_components=1, startprob_prior=1.0, transmat_prior=1.0, *,
                 emissionprob_prior=1.0, n_features=None, algorithm="viterbi",
                 random_state=None, n_iter=10, tol=1e-2, verbose=False, params="ste",
                 init_params="ste", implementation="log"):
        """Parameters as hmmlearn's CategoricalHMM (see the class docstring)."""
        self.n_components = n_components
        self.startprob_prior = startprob_prior
        self.transmat_prior = transmat_prior
        self.emissionprob_prior = emissionprob_prior
        self.n_features = n_features
        self.algorithm = algorithm
        self.random_state = random_state
        self.n_iter = n_iter
        self.tol = tol
        self.verbose = verbose
        self.params = params
        self.init_params = init_params
        self.implementation = implementation
        self.monitor_ = ConvergenceMonitor(tol, n_iter, verbose)

    # scikit-learn's estimator protocol ------------------------------------------------------

    def get_params(self, deep=True):
        """The constructor's parameters, as a dict (scikit-learn's protocol)."""
        return {name: getattr(self, name) for name in _PARAMS}

    def set_params(self, **params):
        """Sets constructor parameters by name; returns self (scikit-learn's protocol)."""
        for name, value in params.items():
            if name not in _PARAMS:
                raise DownlinkError(f"set_params: CategoricalHMM has no parameter {name!r}")
            setattr(self, name, value)
        return self

    def __repr__(self):
        defaults = CategoricalHMM().get_params()
        shown = [f"{k}={v!r}" for k, v in self.get_params().items()
                 if not (isinstance(v, type(defaults[k])) and _same(v, defaults[k]))]
        return "CategoricalHMM(" + ", ".join(shown) + ")"

    # checks ---------------------------------------------------------------------------------

    def _samples(self, X, lengths):
        """X as a flat int64 array and lengths as a list, checked."""
        X = np.asarray(X)
        if X.ndim == 2 and X.shape[1] == 1:
            X = X[:, 0]
        elif X.ndim != 1:
            raise DownlinkError(f"X: expected an (n_samples, 1) array of symbols, got shape "
                                f"{X.shape}")
        if X.size == 0:
            raise DownlinkError("X: no samples")
        if not np.issubdtype(X.dtype, np.integer):
            raise DownlinkError(f"X: symbols must be integers, got dtype {X.dtype}")
        if X.min() < 0:
            raise DownlinkError(f"X: symbols must be non-negative, got {X.min()}")
        if X.dtype == np.uint64 and X.max() > np.iinfo(np.int64).max:
            raise DownlinkError(f"X: symbol {X.max()} is too large")
        X = X.astype(np.int64)
        if lengths is None:
            lengths = [len(X)]
        else:
            lengths = np.asarray(lengths)
            if lengths.ndim != 1 or not np.issubdtype(lengths.dtype, np.integer):
                raise DownlinkError("lengths: expected a 1-D sequence of integers")
            if (lengths <= 0).any():
                raise DownlinkError("lengths: every sequence needs at least one sample")
            if lengths.sum() != len(X):
                raise DownlinkError(f"lengths: they sum to {lengths.sum()}, but X has "
                                    f"{len(X)} samples")
            lengths = [int(n) for n in lengths]
        return X, lengths

    def _check_and_set_n_features(self, X):
        if self.n_features is not None:
            if self.n_features - 1 < X.max():
                raise DownlinkError(f"X: the largest symbol is {X.max()} but the model only "
                                    f"emits symbols up to {self.n_features - 1}")
        else:
            self.n_features = int(X.max()) + 1
        # The library's limit on model cells, before the arrays are made.
        _downlink._check_model_size(self.n_components, self.n_features)

    def _check_sizes(self):
        n = self.n_components
        if not isinstance(n, numbers.Integral) or isinstance(n, bool) or n < 1:
            raise DownlinkError(f"n_components: expected a positive integer, got {n!r}")

    def _check(self):
        """Checks the parameters against each other (shapes, rows summing to 1)."""
        self._check_sizes()
        if not hasattr(self, "startprob_"):
            raise DownlinkError("This CategoricalHMM is not fitted yet: call fit, or set "
                                "startprob_, transmat_ and emissionprob_")
        n = self.n_components
        self.startprob_ = np.asarray(self.startprob_, dtype=float)
        self.transmat_ = np.asarray(self.transmat_, dtype=float)
        self.emissionprob_ = np.atleast_2d(np.asarray(self.emissionprob_, dtype=float))
        if self.n_features is None:
            self.n_features = self.emissionprob_.shape[1]
        for name, shape in [("startprob_", (n,)), ("transmat_", (n, n)),
                            ("emissionprob_", (n, self.n_features))]:
            value = getattr(self, name)
            if value.shape != shape:
                raise DownlinkError(f"{name}: expected shape {shape}, got {value.shape}")
            s = value.sum(axis=-1)
            if not np.allclose(s, 1):
                raise DownlinkError(f"{name}: {'rows must sum' if s.ndim else 'must sum'} to 1 "
                                    f"(got {s})")

    def _needs_init(self, code, name):
        if code in self.init_params:
            if hasattr(self, name):
                _log.warning("%s is set but init_params contains %r: it is overwritten", name,
                             code)
            return True
        return not hasattr(self, name)

    def _init(self, X):
        self._check_sizes()
        self._check_and_set_n_features(X)
        n = self.n_components
        init = 1.0 / n
        random_state = _check_random_state(self.random_state)
        if self._needs_init("s", "startprob_"):
            self.startprob_ = random_state.dirichlet(np.full(n, init))
        if self._needs_init("t", "transmat_"):
            self.transmat_ = random_state.dirichlet(np.full(n, init), size=n)
        self.random_state = _check_random_state(self.random_state)
        if self._needs_init("e", "emissionprob_"):
            self.emissionprob_ = self.random_state.rand(n, self.n_features)
            _normalize(self.emissionprob_, axis=1)

    def _model(self):
        """(startprob, transmat, emissionprob) for the library, which needs 2 states or more:
        one state gets an unreachable twin (start and transition probability 0), which
        changes no likelihood, posterior or path of the real one."""
        pi, a, b = self.startprob_, self.transmat_, self.emissionprob_
        if self.n_components > 1:
            return pi, a, b
        return (np.array([pi[0], 0.0]), np.array([[a[0, 0], 0.0], [1.0, 0.0]]),
                np.vstack([b, b]))

    # inference ------------------------------------------------------------------------------

    def score_samples(self, X, lengths=None):
        """(log_prob, posteriors): ln P(X) in nats summed over the sequences, and the
        (n_samples, n_components) state posteriors."""
        self._check()
        X, lengths = self._samples(X, lengths)
        log_prob, post = _downlink._categorical_score(self._model(), X, lengths, True)
        return log_prob, post[:, :self.n_components]

    def score(self, X, lengths=None):
        """ln P(X) in nats, summed over the sequences (the forward algorithm)."""
        self._check()
        X, lengths = self._samples(X, lengths)
        return _downlink._categorical_score(self._model(), X, lengths, False)[0]

    def decode(self, X, lengths=None, algorithm=None):
        """(log_prob, states): with "viterbi", the most probable state sequence of each
        sequence and the sum of their ln P(path, X); with "map", each sample's most probable
        state and the sum of their posteriors' maxima (hmmlearn's figure). ``algorithm``
        defaults to the estimator's."""
        self._check()
        algorithm = algorithm or self.algorithm
        if algorithm not in _DECODERS:
            raise DownlinkError(f"algorithm: unknown decoder {algorithm!r} (viterbi or map)")
        X, lengths = self._samples(X, lengths)
        if algorithm == "viterbi":
            return _downlink._categorical_viterbi(self._model(), X, lengths)
        _, post = _downlink._categorical_score(self._model(), X, lengths, True)
        post = post[:, :self.n_components]
        return np.max(post, axis=1).sum(), np.argmax(post, axis=1)

    def predict(self, X, lengths=None):
        """The decoded state of every sample, (n_samples,) int."""
        return self.decode(X, lengths)[1]

    def predict_proba(self, X, lengths=None):
        """State posteriors, (n_samples, n_components) float64."""
        return self.score_samples(X, lengths)[1]

    def sample(self, n_samples=1, random_state=None, currstate=None):
        """(X, states): ``n_samples`` symbols as an (n_samples, 1) int array and their states,
        drawn as hmmlearn draws them (from ``random_state``, else the estimator's), starting
        from ``currstate`` when given."""
        self._check()
        if random_state is None:
            random_state = self.random_state
        random_state = _check_random_state(random_state)
        transmat_cdf = np.cumsum(self.transmat_, axis=1)
        emission_cdf = np.cumsum(self.emissionprob_, axis=1)
        if currstate is None:
            currstate = (np.cumsum(self.startprob_) > random_state.rand()).argmax()
        states = [currstate]
        X = [[(emission_cdf[currstate] > random_state.rand()).argmax()]]
        for _ in range(n_samples - 1):
            currstate = (transmat_cdf[currstate] > random_state.rand()).argmax()
            states.append(currstate)
            X.append([(emission_cdf[currstate] > random_state.rand()).argmax()])
        return np.atleast_2d(X), np.array(states, dtype=int)

    # fitting --------------------------------------------------------------------------------

    def fit(self, X, lengths=None):
        """Baum-Welch EM on X (hmmlearn's ``fit``): initialises what ``init_params`` asks,
        then alternates the library's E-step and the M-step of the parameters in ``params``
        until an iteration gains less than ``tol`` or ``n_iter`` iterations are made. Returns
        self."""
        X, lengths = self._samples(X, lengths)
        self._init(X)
        self._check()
        self.monitor_._reset()
        for _ in range(self.n_iter):
            start, trans, obs, log_prob = _downlink._categorical_estep(self._model(), X,
                                                                       lengths)
            n = self.n_components
            self._do_mstep(start[:n], trans[:n, :n], obs[:n])
            self.monitor_.report(log_prob)
            if self.monitor_.converged:
                break
        return self

    def _do_mstep(self, start, trans, obs):
        # hmmlearn's update; a row without expected counts (a state never left, or never
        # seen) keeps its previous value, as in the library's Baum-Welch, where hmmlearn would
        # leave a row of zeros that its own checks then refuse.
        if "s" in self.params:
            startprob = np.maximum(self.startprob_prior - 1 + start, 0)
            startprob = np.where(self.startprob_ == 0, 0, startprob)
            if startprob.sum() > 0:
                self.startprob_ = startprob
                _normalize(self.startprob_)
        if "t" in self.params:
            transmat = np.maximum(self.transmat_prior - 1 + trans, 0)
            transmat = np.where(self.transmat_ == 0, 0, transmat)
            self.transmat_ = _normalized_or_kept(transmat, self.transmat_)
        if "e" in self.params:
            emission = np.maximum(self.emissionprob_prior - 1 + obs, 0)
            self.emissionprob_ = _normalized_or_kept(emission, self.emissionprob_)

    def get_stationary_distribution(self):
        """The stationary distribution of the states: the left eigenvector of transmat_ for
        its largest eigenvalue (1), normalised to sum 1."""
        if not hasattr(self, "transmat_"):
            raise DownlinkError("This CategoricalHMM is not fitted yet: call fit, or set "
                                "transmat_")
        eigvals, eigvecs = np.linalg.eig(np.asarray(self.transmat_, dtype=float).T)
        eigvec = np.real_if_close(eigvecs[:, np.argmax(eigvals)])
        return eigvec / eigvec.sum()

    def _n_free_parameters(self):
        n, m = self.n_components, self.n_features
        sizes = {"s": n - 1, "t": n * (n - 1), "e": n * (m - 1)}
        return sum(sizes[p] for p in self.params if p in sizes)

    def aic(self, X, lengths=None):
        """Akaike's criterion -2 ln P(X) + 2 p, p the free parameters in ``params``."""
        return -2 * self.score(X, lengths) + 2 * self._n_free_parameters()

    def bic(self, X, lengths=None):
        """Schwarz's criterion -2 ln P(X) + p ln(n_samples)."""
        n = len(self._samples(X, lengths)[0])
        return -2 * self.score(X, lengths) + self._n_free_parameters() * np.log(n)

    # conversions ----------------------------------------------------------------------------

    @classmethod
    def from_hmmlearn(cls, model):
        """A CategoricalHMM with the parameters and fitted arrays of an hmmlearn
        CategoricalHMM (and its monitor's history)."""
        try:
            params = {name: getattr(model, name) for name in _PARAMS}
        except AttributeError as e:
            raise DownlinkError(f"from_hmmlearn: expected an hmmlearn CategoricalHMM ({e})") \
                from None
        out = cls(**params)
        for name in ("startprob_", "transmat_", "emissionprob_"):
            if hasattr(model, name):
                setattr(out, name, np.array(getattr(model, name), dtype=float))
        monitor = getattr(model, "monitor_", None)
        if monitor is not None:
            out.monitor_ = ConvergenceMonitor(monitor.tol, monitor.n_iter, monitor.verbose)
            out.monitor_.history = deque(monitor.history)
            out.monitor_.iter = monitor.iter
        return out

    def to_hmmlearn(self):
        """The same model as an hmmlearn CategoricalHMM (hmmlearn must be installed)."""
        try:
            from hmmlearn.hmm import CategoricalHMM as HmmlearnCategoricalHMM
        except ImportError:
            raise DownlinkError("to_hmmlearn needs hmmlearn (pip install hmmlearn), which is "
                                "absent") from None
        out = HmmlearnCategoricalHMM(**self.get_params())
        for name in ("startprob_", "transmat_", "emissionprob_"):
            if hasattr(self, name):
                setattr(out, name, np.array(getattr(self, name), dtype=float))
        out.monitor_.history = deque(self.monitor_.history)
        out.monitor_.iter = self.monitor_.iter
        return out

    def to_hmm(self, state_names=None, symbol_names=None):
        """The model as a downlink.Hmm (for select, evaluate and posterior), states
        "0".."n_components-1" and symbols "0".."n_features-1" unless named."""
        self._check()
        return Hmm(self.startprob_, self.transmat_, self.emissionprob_,
                   state_names=state_names, symbol_names=symbol_names)


def _normalized_or_kept(new, previous):
    """Rows of ``new`` normalised to sum 1; an all-zero row is the row of ``previous``."""
    empty = new.sum(axis=1) == 0
    _normalize(new, axis=1)
    new[empty] = previous[empty]
    return new


def _same(a, b):
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return False
