"""Every bad argument raises DownlinkError (a ValueError) with a one-line message; array layouts
(Fortran order, strided views, other numeric dtypes) give the same answers as C-ordered float64."""

import json

import numpy as np
import pytest

import downlink

GOOD_PI = [0.5, 0.5]
GOOD_A = [[0.9, 0.1], [0.2, 0.8]]
GOOD_B = [[0.8, 0.2], [0.3, 0.7]]
HMM = downlink.Hmm(GOOD_PI, GOOD_A, GOOD_B)
OBS = [0, 1, 1, 0, 0, 1]


def raises(fn, *args, match=None, **kwargs):
    """Calls fn and checks the DownlinkError: one line, not empty, matching `match`."""
    with pytest.raises(downlink.DownlinkError) as info:
        fn(*args, **kwargs)
    msg = str(info.value)
    assert msg and "\n" not in msg, repr(msg)
    assert isinstance(info.value, ValueError)
    if match is not None:
        assert match in msg, msg
    return msg


MODEL_CASES = {
    "row not stochastic": ([0.5, 0.5], [[0.9, 0.2], [0.1, 0.9]], GOOD_B, "transition row 0 sums"),
    "negative": ([0.5, 0.5], [[1.1, -0.1], [0.1, 0.9]], GOOD_B, "probability must be"),
    "nan": ([0.5, 0.5], [[np.nan, 0.1], [0.1, 0.9]], GOOD_B, "probability must be"),
    "initial length": ([1.0], GOOD_A, GOOD_B, "initial"),
    "initial sum": ([0.6, 0.6], GOOD_A, GOOD_B, "initial row 0 sums"),
    "transition shape": (GOOD_PI, [[0.5, 0.5, 0.0], [0.5, 0.5, 0.0]], GOOD_B, "transition"),
    "emission rows": (GOOD_PI, GOOD_A, [[1.0]], "emission"),
    "one state": ([1.0], [[1.0]], [[1.0]], "at least 2 states"),
    "1-D transition": (GOOD_PI, [0.5, 0.5], GOOD_B, "expected a 2-D array"),
    "3-D emission": (GOOD_PI, GOOD_A, np.ones((2, 2, 2)), "expected a 2-D array"),
    "str dtype": (GOOD_PI, [["a", "b"], ["c", "d"]], GOOD_B, "expected real numbers"),
    "complex dtype": (GOOD_PI, np.array(GOOD_A, dtype=complex), GOOD_B, "expected real numbers"),
    "bool dtype": (GOOD_PI, np.eye(2, dtype=bool), GOOD_B, "expected real numbers"),
    "object dtype": (GOOD_PI, [[0.5, None], [0.5, 0.5]], GOOD_B, "expected real numbers"),
    "ragged": (GOOD_PI, [[0.5, 0.5], [1.0]], GOOD_B, "transition"),
    "scalar initial": (0.5, GOOD_A, GOOD_B, "expected a 1-D array"),
}


@pytest.mark.parametrize("case", sorted(MODEL_CASES))
def test_bad_models(case):
    pi, a, b, match = MODEL_CASES[case]
    raises(downlink.Hmm, pi, a, b, match=match)


def test_bad_names():
    raises(downlink.Hmm, GOOD_PI, GOOD_A, GOOD_B, state_names=["x", "x"], match="duplicate state")
    raises(downlink.Hmm, GOOD_PI, GOOD_A, GOOD_B, state_names="ab", match="list of str")
    raises(downlink.Hmm, GOOD_PI, GOOD_A, GOOD_B, state_names=[1, 2], match="state_names[0]")
    raises(downlink.Hmm, GOOD_PI, GOOD_A, GOOD_B, symbol_names=["a"], match="emission")
    raises(downlink.Hmm, GOOD_PI, GOOD_A, None, symbol_names=["a", "b"], match="without an emission")
    raises(downlink.Hmm, GOOD_PI, GOOD_A, GOOD_B, state_names=5, match="list of str")


def test_bad_symmetric():
    raises(downlink.Hmm.symmetric, 1, 0.9, 0.9, match="at least 2 states")
    raises(downlink.Hmm.symmetric, 2, 1.2, 0.9, match="stay")
    raises(downlink.Hmm.symmetric, 2, 0.9, -0.1, match="accuracy")
    raises(downlink.Hmm.symmetric, -2, 0.9, 0.9, match="non-negative integer")
    raises(downlink.Hmm.symmetric, 2.5, 0.9, 0.9, match="non-negative integer")
    raises(downlink.Hmm.symmetric, 2, "x", 0.9, match="expected a number")
    raises(downlink.Hmm.symmetric, 5000, 0.9, 0.9, match="at most 1024")


def test_bad_files(tmp_path):
    raises(downlink.Hmm.load, tmp_path / "absent.toml", match="absent.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("states = [\"a\"\n")
    raises(downlink.Hmm.load, bad, match="bad.toml")
    unstochastic = tmp_path / "unstochastic.toml"
    unstochastic.write_text(HMM.to_toml().replace("0.9", "0.95", 1))
    raises(downlink.Hmm.load, unstochastic, match="unstochastic.toml")
    raises(HMM.save, tmp_path / "no" / "such" / "dir" / "m.toml")
    raises(downlink.Hmm.load, 42, match="path")


EVIDENCE_CASES = {
    "no evidence": ({}, "no evidence"),
    "both": ({"obs": OBS, "lik": np.ones((6, 2))}, "not both"),
    "symbol out of range": ({"obs": [0, 2]}, "image 1: symbol index 2 is not in the model"),
    "negative symbol": ({"obs": [0, -1]}, "negative"),
    "unknown name": ({"obs": ["0", "zz"]}, "unknown symbol \"zz\""),
    "float obs": ({"obs": [0.0, 1.0]}, "expected integers or names"),
    "bool obs": ({"obs": [True, False]}, "expected integers or names"),
    "2-D obs": ({"obs": np.zeros((3, 2), dtype=int)}, "1-D sequence"),
    "scalar obs": ({"obs": 3}, "1-D sequence"),
    "empty obs": ({"obs": []}, "empty sequence"),
    "None in obs": ({"obs": [0, None]}, "None"),
    "lik columns": ({"lik": np.ones((4, 3))}, "likelihoods"),
    "lik 1-D": ({"lik": np.ones(4)}, "2-D array"),
    "lik NaN": ({"lik": [[0.5, np.nan], [1, 1]]}, "image 0: likelihood vector"),
    "lik inf": ({"lik": [[0.5, 0.5], [np.inf, 1]]}, "image 1: likelihood vector"),
    "lik zero row": ({"lik": [[0.5, 0.5], [0, 0]]}, "image 1: likelihood vector"),
    "lik negative": ({"lik": [[0.5, -0.5]]}, "image 0: likelihood vector"),
    "lik str": ({"lik": [["a", "b"]]}, "expected real numbers"),
    "lik empty": ({"lik": np.zeros((0, 2))}, "empty sequence"),
    "known length": ({"obs": OBS, "known": [-1, 0]}, "known: expected 6 entries"),
    "known state": ({"obs": OBS, "known": [-1, 5, -1, -1, -1, -1]}, "state index 5"),
    "known negative": ({"obs": OBS, "known": [-2, -1, -1, -1, -1, -1]}, "negative"),
    "known name": ({"obs": OBS, "known": ["q", -1, -1, -1, -1, -1]}, "unknown state \"q\""),
    "known float": ({"obs": OBS, "known": np.zeros(6)}, "expected integers or names"),
}


@pytest.mark.parametrize("case", sorted(EVIDENCE_CASES))
def test_bad_evidence(case):
    kwargs, match = EVIDENCE_CASES[case]
    raises(HMM.posterior, match=match, **kwargs)
    raises(downlink.select, HMM, budget=1, match=match, **kwargs)
    raises(downlink.evaluate, HMM, [0], match=match, **kwargs)


def test_impossible_evidence():
    hmm = downlink.Hmm(GOOD_PI, GOOD_A, [[1.0, 0.0], [0.0, 1.0]])
    raises(hmm.posterior, obs=[0, 1], known=[1, -1], match="impossible evidence")
    raises(downlink.select, hmm, obs=[0, 1], known=[1, -1], budget=1,
           match="impossible evidence")


SELECT_CASES = {
    "no budget": ({}, "no budget"),
    "both budgets": ({"budget": 1, "cost_budget": 3, "costs": [1] * 6}, "not both"),
    "budget too large": ({"budget": 9}, "budget 9 exceeds the 6 images that can be returned"),
    "negative budget": ({"budget": -1}, "non-negative integer"),
    "float budget": ({"budget": 2.5}, "non-negative integer"),
    "str budget": ({"budget": "2"}, "non-negative integer"),
    "must over budget": ({"budget": 1, "must": [0, 1]}, "2 images must be returned"),
    "must and must_not": ({"budget": 2, "must": [1], "must_not": [1]}, "both required"),
    "must known": ({"budget": 2, "must": [0], "known": [0, -1, -1, -1, -1, -1]},
                   "already known"),
    "must out of range": ({"budget": 2, "must": [6]}, "image index 6 is out of range"),
    "must negative": ({"budget": 2, "must": [-1]}, "non-negative"),
    "must duplicate": ({"budget": 3, "must": [1, 1]}, "listed more than once"),
    "must names": ({"budget": 3, "must": ["a"]}, "expected an integer"),
    "must_not float": ({"budget": 3, "must_not": [1.5]}, "expected integers"),
    "unknown method": ({"budget": 1, "method": "best"}, "unknown method \"best\""),
    "method not str": ({"budget": 1, "method": 3}, "method: expected a str"),
    "negative seed": ({"budget": 1, "seed": -3}, "seed"),
    "costs without cost_budget": ({"budget": 1, "costs": [1] * 6}, "costs are used with"),
    "cost_budget without costs": ({"cost_budget": 4}, "needs costs"),
    "costs length": ({"cost_budget": 4, "costs": [1, 2]}, "costs: 2 costs for 6 images"),
    "zero cost": ({"cost_budget": 4, "costs": [1, 0, 1, 1, 1, 1]}, "image 1 has cost 0"),
    "negative cost": ({"cost_budget": 4, "costs": [1, -1, 1, 1, 1, 1]}, "non-negative"),
    "must over cost budget": ({"cost_budget": 2, "costs": [3, 1, 1, 1, 1, 1], "must": [0]},
                              "must be returned but the budget allows only 2"),
}


@pytest.mark.parametrize("case", sorted(SELECT_CASES))
def test_bad_selections(case):
    kwargs, match = SELECT_CASES[case]
    raises(downlink.select, HMM, obs=OBS, match=match, **kwargs)


def test_bad_hmm_argument():
    raises(downlink.select, "model", obs=OBS, budget=1, match="expected a downlink.Hmm")
    raises(downlink.evaluate, None, [0], obs=OBS, match="expected a downlink.Hmm")


def test_bad_sample_lengths():
    # An absurd length is refused before allocation, not an abort of the interpreter.
    raises(HMM.sample, 10**12, match="at most 100000000 images")
    raises(HMM.sample, 0, match="empty sequence")
    raises(HMM.sample, -1, match="non-negative")


def test_bad_subsets():
    raises(downlink.evaluate, HMM, [1, 1], obs=OBS, match="image 1 is listed more than once")
    raises(downlink.evaluate, HMM, [6], obs=OBS, match="image index 6 is out of range")
    raises(downlink.evaluate, HMM, [-1], obs=OBS, match="non-negative")
    raises(downlink.evaluate, HMM, 3, obs=OBS, match="1-D sequence")


def test_bad_fitting():
    raises(downlink.fit_supervised, [[0, 1]], None, pseudocount=-1, match="pseudocount")
    raises(downlink.fit_supervised, [[0, 3]], None, n_states=2, match="state index 3")
    raises(downlink.fit_supervised, [[0, 0]], None, match="at least 2 states")
    raises(downlink.fit_supervised, [], None, n_states=2, match="empty sequence")
    raises(downlink.fit_supervised, [[0, 1], []], None, match="empty sequence")
    raises(downlink.fit_supervised, [[0, 1]], [[0]], match="symbols")
    raises(downlink.fit_supervised, [[0, 1]], [[0, 1], [1]], match="2 sequences for 1")
    raises(downlink.fit_supervised, [[0, -1]], None, match="non-negative")
    raises(downlink.fit_supervised, 7, None, match="integer sequences")
    raises(downlink.baum_welch, [[0, 1, 1]], 1, match="at least 2 states")
    raises(downlink.baum_welch, [[0, 1, 1]], 2, restarts=0, match="restarts")
    raises(downlink.baum_welch, [[0, 1], []], 2, match="empty sequence")
    raises(downlink.baum_welch, [[0, 1]], 2, tolerance=-1.0, match="tolerance")


def test_bad_textures(tmp_path):
    clf = downlink.TextureClassifier.default()
    raises(downlink.TextureClassifier.load, tmp_path / "none.json", match="none.json")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": 3}))
    raises(downlink.TextureClassifier.load, bad, match="bad.json: format")
    raises(clf.classify, [np.zeros((8, 8), dtype=np.int64)], match="images[0]: expected")
    raises(clf.classify, [np.zeros((8, 8, 4), dtype=np.uint8)], match="or an RGB image")
    raises(clf.classify, np.zeros((8, 8, 4), dtype=np.uint8), match="neither one RGB image")
    raises(clf.classify, [np.full((8, 8), np.nan)], match="not finite")
    raises(clf.classify, [np.zeros((0, 8))], match="empty")
    raises(clf.classify, [tmp_path / "absent.png"], match="absent.png")
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not an image")
    raises(clf.classify, [junk], match="junk.png")
    raises(clf.classify, 3.0, match="images")


def test_bad_sweeps():
    raises(downlink.sweep, length=5, budget=6, switch=[0.1], error=[0.1], trials=2,
           match="6 images cannot be returned from 5")
    raises(downlink.sweep, switch=[1.5], error=[0.1], trials=2, match="switch")
    raises(downlink.sweep, switch=[0.1], error=[0.1], trials=0, match="trials")
    raises(downlink.sweep, switch=[], error=[0.1], trials=2, match="grid")
    raises(downlink.sweep, switch=[0.1], error=[0.1], trials=2, methods=["nope"],
           match="unknown method")


def test_array_layouts_give_the_same_answers(rng):
    d = 3
    a = rng.random((d, d)) + 0.1
    a /= a.sum(axis=1, keepdims=True)
    b = rng.random((d, 4)) + 0.1
    b /= b.sum(axis=1, keepdims=True)
    pi = np.full(d, 1 / d)
    hmm = downlink.Hmm(pi, a, b)
    fortran = downlink.Hmm(np.asfortranarray(pi), np.asfortranarray(a), np.asfortranarray(b))
    assert fortran == hmm
    wide = np.zeros((d, 2 * d))
    wide[:, ::2] = a  # a strided (non-contiguous) view
    assert downlink.Hmm(pi, wide[:, ::2], b) == hmm
    assert downlink.Hmm(list(pi), a.tolist(), b.tolist()) == hmm
    lik = rng.random((40, d)) + 0.01
    ref = downlink.select(hmm, lik=lik, budget=5)
    for variant in (np.asfortranarray(lik), np.repeat(lik, 2, axis=0)[::2], lik.T.copy().T,
                    lik.tolist()):
        sel = downlink.select(hmm, lik=variant, budget=5)
        assert sel.selected.tolist() == ref.selected.tolist()
        assert sel.expected_residual_entropy_bits == ref.expected_residual_entropy_bits
    ints = rng.integers(1, 5, size=(40, d))
    np.testing.assert_array_equal(hmm.posterior(lik=ints).marginals,
                                  hmm.posterior(lik=ints.astype(float)).marginals)
    obs = rng.integers(0, 4, size=40)
    ref = hmm.posterior(obs=obs).marginals
    for variant in (obs.astype(np.uint8), obs.astype(np.int32), np.repeat(obs, 3)[::3],
                    obs.reshape(-1, 1), obs.tolist(), [str(y) for y in obs]):
        np.testing.assert_array_equal(hmm.posterior(obs=variant).marginals, ref)
    sel = downlink.select(hmm, obs=obs, budget=4, must=np.array([3]), must_not=(5, 6))
    assert 3 in sel.selected.tolist()
