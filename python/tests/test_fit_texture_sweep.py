"""Fitting, the texture classifier and the sweep."""

import numpy as np
import pytest
from conftest import png

import downlink


def test_fit_supervised_counts():
    # The library's doc example: transitions 0->0, 0->1 and 1->1, first labels 0 and 1.
    hmm = downlink.fit_supervised([[0, 0, 1], [1, 1]], None, pseudocount=1.0)
    np.testing.assert_allclose(hmm.transition, [[0.5, 0.5], [1 / 3, 2 / 3]], atol=1e-15)
    np.testing.assert_allclose(hmm.initial, [0.5, 0.5], atol=1e-15)
    assert hmm.emission is None


def test_fit_supervised_with_symbols_matches_numpy_counts(rng):
    states = [rng.integers(0, 3, size=n) for n in (30, 12, 50)]
    obs = [rng.integers(0, 4, size=len(s)) for s in states]
    c = 0.5
    hmm = downlink.fit_supervised(states, obs, pseudocount=c)
    a = np.zeros((3, 3))
    b = np.zeros((3, 4))
    pi = np.zeros(3)
    for s, y in zip(states, obs):
        pi[s[0]] += 1
        np.add.at(a, (s[:-1], s[1:]), 1)
        np.add.at(b, (s, y), 1)
    norm = lambda m: (m + c) / (m + c).sum(axis=-1, keepdims=True)  # noqa: E731
    np.testing.assert_allclose(hmm.transition, norm(a), atol=1e-14)
    np.testing.assert_allclose(hmm.emission, norm(b), atol=1e-14)
    np.testing.assert_allclose(hmm.initial, norm(pi), atol=1e-14)
    one = downlink.fit_supervised(np.concatenate(states), np.concatenate(obs), n_states=4,
                                  n_symbols=5)
    assert (one.n_states, one.n_symbols) == (4, 5)


def test_baum_welch_reports_the_likelihood_of_its_model(rng):
    true = downlink.Hmm.symmetric(2, 0.9, 0.85)
    seqs = [true.sample(200, seed=s)[1] for s in range(3)]
    fit = downlink.baum_welch(seqs, 2, restarts=3, seed=5)
    hmm, ll = fit.hmm, fit.log_likelihood
    assert hmm.n_states == 2 and hmm.n_symbols == 2
    total = sum(hmm.posterior(obs=s).log_likelihood for s in seqs)
    assert abs(total - ll) < 1e-6 * abs(ll)
    again = downlink.baum_welch(seqs, 2, restarts=3, seed=5)
    assert again == fit
    again, ll2 = again.hmm, again.log_likelihood
    assert again == hmm and ll2 == ll
    hmmlearn_hmm = pytest.importorskip("hmmlearn.hmm")
    ref = hmmlearn_hmm.CategoricalHMM(n_components=2, init_params="", params="")
    ref.startprob_, ref.transmat_, ref.emissionprob_ = hmm.initial, hmm.transition, hmm.emission
    ref.n_features = 2
    assert abs(ref.score(np.concatenate(seqs).reshape(-1, 1), [200] * 3) - ll) < 1e-6 * abs(ll)


def test_texture_classifier_files_and_arrays_agree(tmp_path, rng):
    clf = downlink.TextureClassifier.default()
    assert clf.classes == ["bedrock", "sand", "soil"]
    assert clf.emission.shape == (3, 3) and 0 < clf.accuracy <= 1
    imgs = [rng.integers(0, 256, size=(48, 64)).astype(np.uint8),
            (np.add.outer(np.arange(40), np.arange(56)) * 3 % 256).astype(np.uint8)]
    paths = []
    for i, img in enumerate(imgs):
        paths.append(tmp_path / f"img{i}.png")
        png(paths[-1], img)
    labels, probs = clf.classify(paths)
    assert len(labels) == 2 and probs.shape == (2, 3) and probs.dtype == np.float64
    assert all(lab in clf.classes for lab in labels)
    np.testing.assert_allclose(probs.sum(axis=1), 1.0, atol=1e-9)
    labels2, probs2 = clf.classify(imgs)
    assert labels2 == labels
    np.testing.assert_array_equal(probs2, probs)
    labels3, probs3 = clf.classify([imgs[0] / 255.0, str(paths[1])])
    assert labels3 == labels
    np.testing.assert_allclose(probs3, probs, atol=1e-12)
    fortran = np.asfortranarray(imgs[0])
    np.testing.assert_array_equal(clf.classify([fortran])[1], probs[:1])
    np.testing.assert_array_equal(clf.classify(imgs[0])[1], probs[:1])
    empty_labels, empty = clf.classify([])
    assert empty_labels == [] and empty.shape == (0, 3)


def test_texture_classifier_matches_cli(cli, tmp_path, rng):
    import csv
    import subprocess

    clf = downlink.TextureClassifier.default()
    folder = tmp_path / "images"
    folder.mkdir()
    paths = []
    for i in range(3):
        paths.append(folder / f"img{i}.png")
        png(paths[-1], rng.integers(0, 256, size=(40, 40)))
    labels, probs = clf.classify(paths)
    out = tmp_path / "pred.csv"
    subprocess.run([cli, "texture", "classify", "--images", str(folder), "--out", str(out)],
                   check=True, capture_output=True)
    with open(out) as f:
        rows = list(csv.DictReader(f))
    assert [r["predicted"] for r in rows] == labels
    theirs = np.array([[float(r[f"p_{c}"]) for c in clf.classes] for r in rows])
    np.testing.assert_allclose(theirs, probs, atol=5e-7)  # printed to 6 decimals


def test_sweep_columns():
    cols = downlink.sweep(length=12, budget=3, switch=0.2, error=[0.1, 0.3], trials=4, seed=2)
    assert cols["method"].tolist() == ["optimal", "periodic"] * 2
    assert cols["trials"].dtype == np.int64 and cols["switch"].dtype == np.float64
    assert cols["switch"].tolist() == [0.2] * 4
    assert cols["error"].tolist() == [0.1, 0.1, 0.3, 0.3]
    assert set(cols) >= {"gap_variance_mean", "expected_residual_entropy_bits_mean",
                         "label_error_mean", "boundary_trials"}
    # The optimum never has a higher mean ER than periodic sampling on the same traverses.
    er = cols["expected_residual_entropy_bits_mean"]
    assert er[0] <= er[1] + 1e-12 and er[2] <= er[3] + 1e-12
    again = downlink.sweep(length=12, budget=3, switch=0.2, error=[0.1, 0.3], trials=4, seed=2)
    for k in cols:
        assert cols[k].dtype == again[k].dtype
        assert list(cols[k]) == list(again[k]) or np.array_equal(cols[k], again[k],
                                                                 equal_nan=True)
