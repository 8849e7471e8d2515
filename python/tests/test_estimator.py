"""downlink.CategoricalHMM against hmmlearn.hmm.CategoricalHMM: the same script gives the same
answers (to 1e-9) whichever import it runs with."""

import pickle

import numpy as np
import pytest
from conftest import random_model

import downlink

hmmlearn_hmm = pytest.importorskip("hmmlearn.hmm")
from compare_hmmlearn import joint  # noqa: E402 (it needs hmmlearn)

TOL = 1e-9


SCRIPT = """
model = CategoricalHMM(n_components=len(startprob), init_params="", n_iter=50, tol=1e-6)
model.startprob_ = startprob.copy()
model.transmat_ = transmat.copy()
model.emissionprob_ = emissionprob.copy()
model.fit(X, lengths)
result = {
    "startprob_": model.startprob_,
    "transmat_": model.transmat_,
    "emissionprob_": model.emissionprob_,
    "predict": model.predict(X, lengths),
    "score": model.score(X, lengths),
    "predict_proba": model.predict_proba(X, lengths),
    "converged": model.monitor_.converged,
    "iter": model.monitor_.iter,
    "history": np.array(model.monitor_.history),
}
"""


def docs_script(import_line, startprob, transmat, emissionprob, X, lengths):
    """hmmlearn's documented use of a CategoricalHMM from a fixed starting point (fit on X and
    lengths, then predict, score and predict_proba), run after `import_line`: the one line that
    differs."""
    scope = {"np": np, "startprob": startprob, "transmat": transmat,
             "emissionprob": emissionprob, "X": X, "lengths": lengths}
    exec(import_line + "\n" + SCRIPT, scope)
    return scope["result"]


def data(rng, d, m, n_seq=3):
    """Random (startprob, transmat, emissionprob) and X, lengths drawn from another model."""
    pi, a, b = random_model(rng, d, m)
    lengths = rng.integers(20, 80, size=n_seq)
    true = downlink.Hmm(*random_model(rng, d, m))
    X = np.concatenate([true.sample(int(n), seed=int(s))[1] for s, n in enumerate(lengths)])
    return pi, a, b, X.reshape(-1, 1), lengths


@pytest.mark.parametrize("d,m", [(2, 2), (2, 4), (3, 3), (4, 6)])
def test_the_docs_script_gives_hmmlearns_answers(rng, d, m):
    pi, a, b, X, lengths = data(rng, d, m)
    ours = docs_script("from downlink import CategoricalHMM", pi, a, b, X, lengths)
    theirs = docs_script("from hmmlearn.hmm import CategoricalHMM", pi, a, b, X, lengths)
    assert ours["iter"] == theirs["iter"] and ours["converged"] == theirs["converged"]
    for key in ["startprob_", "transmat_", "emissionprob_", "score", "predict_proba",
                "history"]:
        np.testing.assert_allclose(ours[key], theirs[key], rtol=0, atol=TOL, err_msg=key)
    # Viterbi paths agree but for exact ties, where both are most probable.
    fitted = (ours["startprob_"], ours["transmat_"], ours["emissionprob_"])
    assert abs(joint(*fitted, X, ours["predict"], lengths)
               - joint(*fitted, X, theirs["predict"], lengths)) < TOL


def test_the_stopping_rule_is_hmmlearns(rng):
    """EM stops once an iteration gains less than tol (and re-estimates once more), or after
    n_iter iterations."""
    pi, a, b, X, lengths = data(rng, 3, 4)
    for n_iter, tol in [(1, 1e-2), (5, 1e-12), (100, 1.0), (100, 1e-3)]:
        models = []
        for cls in (downlink.CategoricalHMM, hmmlearn_hmm.CategoricalHMM):
            model = cls(n_components=3, n_iter=n_iter, tol=tol, init_params="")
            model.startprob_, model.transmat_, model.emissionprob_ = pi, a, b
            models.append(model.fit(X, lengths))
        ours, theirs = models
        assert ours.monitor_.iter == theirs.monitor_.iter, (n_iter, tol)
        assert ours.monitor_.converged == theirs.monitor_.converged
        np.testing.assert_allclose(ours.transmat_, theirs.transmat_, rtol=0, atol=TOL)


@pytest.mark.parametrize("seed", range(8))
def test_inference_with_given_parameters_equals_hmmlearn(seed):
    rng = np.random.default_rng(seed)
    d, m = int(rng.integers(1, 6)), int(rng.integers(2, 7))
    pi, a, b = random_model(rng, d, m)
    lengths = rng.integers(1, 50, size=int(rng.integers(1, 5)))
    X = rng.integers(0, m, size=(int(lengths.sum()), 1))
    models = []
    for cls in (downlink.CategoricalHMM, hmmlearn_hmm.CategoricalHMM):
        model = cls(n_components=d)
        model.startprob_, model.transmat_, model.emissionprob_ = pi, a, b
        model.n_features = m
        models.append(model)
    ours, theirs = models
    assert abs(ours.score(X, lengths) - theirs.score(X, lengths)) < TOL
    lp, post = ours.score_samples(X, lengths)
    lp2, post2 = theirs.score_samples(X, lengths)
    assert abs(lp - lp2) < TOL
    np.testing.assert_allclose(post, post2, rtol=0, atol=TOL)
    np.testing.assert_allclose(ours.predict_proba(X), theirs.predict_proba(X), rtol=0, atol=TOL)
    for algorithm in ["viterbi", "map"]:
        lp, states = ours.decode(X, lengths, algorithm=algorithm)
        lp2, states2 = theirs.decode(X, lengths, algorithm=algorithm)
        assert abs(lp - lp2) < TOL, algorithm
        assert states.shape == states2.shape
        if algorithm == "viterbi":
            assert abs(joint(pi, a, b, X, states, lengths)
                       - joint(pi, a, b, X, states2, lengths)) < TOL
    assert ours.predict(X[:, 0]).shape == (len(X),)  # a 1-D X is one column


def test_random_starts_and_samples_are_hmmlearns_for_a_seed(rng):
    """init_params draws the starting point from NumPy's RandomState as hmmlearn does, and
    sample draws as hmmlearn does: a seeded random_state gives hmmlearn's numbers."""
    _, _, _, X, lengths = data(rng, 3, 4)
    ours = downlink.CategoricalHMM(n_components=3, random_state=11, n_iter=20).fit(X, lengths)
    theirs = hmmlearn_hmm.CategoricalHMM(n_components=3, random_state=11, n_iter=20).fit(X,
                                                                                       lengths)
    for name in ["startprob_", "transmat_", "emissionprob_"]:
        np.testing.assert_allclose(getattr(ours, name), getattr(theirs, name), rtol=0, atol=TOL)
    Xs, states = ours.sample(50, random_state=5)
    Xt, states_t = theirs.sample(50, random_state=5)
    np.testing.assert_array_equal(Xs, Xt)
    np.testing.assert_array_equal(states, states_t)
    assert Xs.shape == (50, 1)


def test_conversions(rng):
    pi, a, b, X, lengths = data(rng, 2, 3)
    theirs = hmmlearn_hmm.CategoricalHMM(n_components=2, init_params="", n_iter=5)
    theirs.startprob_, theirs.transmat_, theirs.emissionprob_ = pi, a, b
    theirs.fit(X, lengths)
    ours = downlink.CategoricalHMM.from_hmmlearn(theirs)
    assert ours.get_params() == theirs.get_params() or ours.n_iter == theirs.n_iter
    assert abs(ours.score(X, lengths) - theirs.score(X, lengths)) < TOL
    assert list(ours.monitor_.history) == list(theirs.monitor_.history)
    back = ours.to_hmmlearn()
    np.testing.assert_array_equal(back.transmat_, theirs.transmat_)
    hmm = ours.to_hmm()
    assert isinstance(hmm, downlink.Hmm) and hmm.n_states == 2 and hmm.n_symbols == 3
    total = sum(hmm.posterior(obs=s).log_likelihood
                for s in np.split(X[:, 0], np.cumsum(lengths)[:-1]))
    assert abs(total - ours.score(X, lengths)) < TOL
    assert downlink.Hmm.from_hmmlearn(ours) == hmm
    np.testing.assert_allclose(ours.get_stationary_distribution(),
                               theirs.get_stationary_distribution(), rtol=0, atol=TOL)
    assert abs(ours.aic(X, lengths) - theirs.aic(X, lengths)) < TOL
    assert abs(ours.bic(X, lengths) - theirs.bic(X, lengths)) < TOL
    again = pickle.loads(pickle.dumps(ours))
    assert again.score(X, lengths) == ours.score(X, lengths)
    np.testing.assert_array_equal(again.emissionprob_, ours.emissionprob_)


def test_errors_are_one_line_downlink_errors(rng):
    model = downlink.CategoricalHMM(n_components=2)
    cases = [
        (lambda: model.score([[0], [1]]), "not fitted"),
        (lambda: model.fit(np.array([[0.5], [1.0]])), "integers"),
        (lambda: model.fit([[0], [-1]]), "non-negative"),
        (lambda: model.fit(np.zeros((4, 2), dtype=int)), "(n_samples, 1)"),
        (lambda: model.fit([[0], [1], [1]], lengths=[2, 2]), "lengths: they sum to 4"),
        (lambda: downlink.CategoricalHMM(n_components=0).fit([[0], [1]]), "n_components"),
        (lambda: downlink.CategoricalHMM(n_components=2, n_features=2).fit([[0], [5]]),
         "largest symbol is 5"),
        (lambda: downlink.CategoricalHMM(random_state="x").fit([[0], [1]]), "random_state"),
    ]
    fitted = downlink.CategoricalHMM(n_components=2, init_params="")
    fitted.startprob_, fitted.transmat_ = np.array([0.5, 0.5]), np.eye(2)
    fitted.emissionprob_ = np.array([[0.5, 0.6], [0.5, 0.5]])
    cases += [
        (lambda: fitted.score([[0], [1]]), "emissionprob_: rows must sum to 1"),
    ]
    good = downlink.CategoricalHMM(n_components=2)
    good.startprob_, good.transmat_ = np.array([0.5, 0.5]), np.eye(2)
    good.emissionprob_ = np.array([[0.4, 0.6], [0.5, 0.5]])
    cases += [(lambda: good.decode([[0]], algorithm="best"), "unknown decoder"),
              (lambda: good.score([[0], [2]]), "symbol index 2 is not in the model")]
    for call, match in cases:
        with pytest.raises(downlink.DownlinkError) as info:
            call()
        assert match in str(info.value) and "\n" not in str(info.value), str(info.value)
