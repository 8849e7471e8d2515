"""The Python conventions: one word per meaning (the former names warn), X and lengths, result
objects, pickling, images from generators, typed sweep columns, soft evidence, and the limits
checked before the library allocates."""

import os
import pickle
import sys
import threading
import warnings

import numpy as np
import pytest
from conftest import ROOT, random_model
from test_fit_texture_sweep import png

import downlink

HMM = downlink.Hmm.symmetric(2, 0.9, 0.8)


PI, A, B = [0.5, 0.5], [[0.9, 0.1], [0.2, 0.8]], [[0.7, 0.2, 0.1], [0.1, 0.3, 0.6]]
NAMED = downlink.Hmm(PI, A, B, state_names=["rock", "sand"], symbol_names=["x", "y", "z"])
SQUARE = ('{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": '
          '{"unit": "a"}, "geometry": {"type": "Polygon", "coordinates": '
          '[[[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]]}}]}')
SMALL_SWEEP = {"switch": [0.2], "error": [0.1], "trials": 2, "length": 10, "budget": 2}
FIT = downlink.baum_welch([[0, 1, 1, 0, 1, 1, 1]], 2, restarts=2)


def sweep_er(cols):
    return cols["expected_residual_entropy_bits_mean"].tolist()


# Each former name: (the call with it, the call with the new name, how to compare, the warning).
ALIASES = {
    "Hmm(states=)": (lambda: downlink.Hmm(PI, A, B, states=["rock", "sand"]).state_names,
                     lambda: NAMED.state_names, "state_names="),
    "Hmm(symbols=)": (lambda: downlink.Hmm(PI, A, B, symbols=["x", "y", "z"]).symbol_names,
                      lambda: NAMED.symbol_names, "symbol_names="),
    "Hmm.states": (lambda: NAMED.states, lambda: NAMED.state_names, "Hmm.state_names"),
    "Hmm.symbols": (lambda: NAMED.symbols, lambda: NAMED.symbol_names, "Hmm.symbol_names"),
    "Hmm.symmetric(d=)": (lambda: downlink.Hmm.symmetric(d=3, stay=0.9, accuracy=0.8),
                          lambda: downlink.Hmm.symmetric(n_states=3, stay=0.9, accuracy=0.8),
                          "n_states="),
    "fit_supervised(states=)": (lambda: downlink.fit_supervised(states=[[0, 0, 1], [1, 0]]),
                                lambda: downlink.fit_supervised(labels=[[0, 0, 1], [1, 0]]),
                                "labels="),
    "sweep(states=)": (lambda: sweep_er(downlink.sweep(states=3, **SMALL_SWEEP)),
                       lambda: sweep_er(downlink.sweep(n_states=3, **SMALL_SWEEP)), "n_states="),
    "map_state_probabilities(states=)": (
        lambda: downlink.map_state_probabilities(downlink.UnitMap.from_geojson(SQUARE),
                                                 [[5.0, 5.0]], 1.0, states=["a", "b"]).tolist(),
        lambda: downlink.map_state_probabilities(downlink.UnitMap.from_geojson(SQUARE),
                                                 [[5.0, 5.0]], 1.0, state_names=["a", "b"])
        .tolist(), "state_names="),
    "hmm, ll = baum_welch(...)": (lambda: tuple(FIT), lambda: (FIT.hmm, FIT.log_likelihood),
                                  "BaumWelchResult"),
    "baum_welch(...)[1]": (lambda: FIT[1], lambda: FIT.log_likelihood, "BaumWelchResult"),
}


@pytest.mark.parametrize("alias", sorted(ALIASES))
def test_each_former_name_warns_and_still_works(alias):
    old, new, match = ALIASES[alias]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        expected = new()  # the new name does not warn
    with pytest.warns(DeprecationWarning, match=match):
        got = old()
    assert got == expected


def test_a_name_and_its_former_name_together_are_refused():
    with pytest.raises(downlink.DownlinkError, match="not both"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            downlink.Hmm(PI, A, B, state_names=["p", "q"], states=["p", "q"])
    with pytest.raises(downlink.DownlinkError, match="not both n_states and states"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            downlink.sweep(n_states=4, states=3, **SMALL_SWEEP)
    with pytest.raises(TypeError, match="unexpected keyword argument 'stats'"):
        downlink.Hmm(PI, A, B, stats=["p", "q"])
    with pytest.raises(TypeError, match="missing required argument: 'labels'"):
        downlink.fit_supervised(obs=[[0, 1]])


def test_baum_welch_result():
    seqs = [HMM.sample(60, seed=s)[1] for s in range(3)]
    fit = downlink.baum_welch(seqs, 2, restarts=2, seed=1)
    assert isinstance(fit, downlink.BaumWelchResult)
    assert fit.history.shape == (fit.iterations + 1,) and fit.history[-1] == fit.log_likelihood
    assert fit.restart_log_likelihoods.shape == (2,) and isinstance(fit.converged, bool)
    assert fit.log_likelihood == max(fit.restart_log_likelihoods)


def test_sequences_as_x_and_lengths(rng):
    states = [rng.integers(0, 3, size=n) for n in (30, 12, 50)]
    obs = [rng.integers(0, 4, size=len(s)) for s in states]
    lengths = [len(s) for s in states]
    listed = downlink.fit_supervised(states, obs)
    flat = downlink.fit_supervised(np.concatenate(states), np.concatenate(obs).reshape(-1, 1),
                                   lengths=lengths)
    assert flat == listed
    a = downlink.baum_welch(obs, 2, restarts=2, seed=3)
    b = downlink.baum_welch(np.concatenate(obs).reshape(-1, 1), 2, restarts=2, seed=3,
                            lengths=lengths)
    assert a == b
    with pytest.raises(downlink.DownlinkError, match="lengths: they sum to 3"):
        downlink.baum_welch([0, 1, 1, 0], 2, lengths=[1, 2])


def same_posterior(a, b):
    np.testing.assert_array_equal(a.marginals, b.marginals)
    np.testing.assert_array_equal(a.viterbi, b.viterbi)
    np.testing.assert_array_equal(a.entropy_bits, b.entropy_bits)
    assert (a.log_likelihood, a.viterbi_log_joint, a.map_trust) == \
        (b.log_likelihood, b.viterbi_log_joint, b.map_trust)


def test_pickling_round_trips_equal(rng, tmp_path):
    pi, a, b = random_model(rng, 3, 4)
    hmm = downlink.Hmm(pi, a, b, state_names=["p", "q", "r"])
    assert pickle.loads(pickle.dumps(hmm)) == hmm
    assert downlink.Hmm.from_toml(hmm.to_toml()) == hmm
    post = hmm.posterior(obs=[0, 3, 2, 1, 1])
    same_posterior(pickle.loads(pickle.dumps(post)), post)
    fit = downlink.baum_welch([[0, 1, 1, 0, 1, 1, 1]], 2, restarts=2)
    assert pickle.loads(pickle.dumps(fit)) == fit
    clf = downlink.TextureClassifier.default()
    again = pickle.loads(pickle.dumps(clf))
    assert again.to_json() == clf.to_json() and again.classes == clf.classes
    img = rng.integers(0, 256, size=(40, 48)).astype(np.uint8)
    np.testing.assert_array_equal(again.classify(img)[1], clf.classify(img)[1])
    text = ('{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": '
            '{"unit": "a"}, "geometry": {"type": "Polygon", "coordinates": '
            '[[[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]]}}]}')
    path = tmp_path / "map.geojson"
    path.write_text(text)
    for unit_map in [downlink.UnitMap.from_geojson(text, crs="planar"),
                     downlink.UnitMap.load(path, unit_property="unit")]:
        back = pickle.loads(pickle.dumps(unit_map))
        assert back == unit_map and back.file == unit_map.file
    labels = downlink.label_from_map(unit_map, [[5.0, 5.0], [9.5, 5.0], [20.0, 1.0]], 1.0)
    back = pickle.loads(pickle.dumps(labels))
    for name in ["unit", "label", "labelled", "ambiguous", "outside", "margin"]:
        assert getattr(back, name) == getattr(labels, name), name
    np.testing.assert_array_equal(back.boundary_distance_m, labels.boundary_distance_m)
    np.testing.assert_array_equal(back.label_probability, labels.label_probability)
    model = downlink.CategoricalHMM(n_components=2, random_state=0).fit([[0], [1], [1], [0]])
    back = pickle.loads(pickle.dumps(model))
    np.testing.assert_array_equal(back.transmat_, model.transmat_)
    assert list(back.monitor_.history) == list(model.monitor_.history)


def test_default_model_is_the_shipped_one():
    """The model `downlink run` uses without --model: the committed model.toml."""
    hmm = downlink.default_model()
    shipped = ROOT / "crates" / "downlink-texture" / "models" / "ai4mars-navcam" / "model.toml"
    assert hmm == downlink.Hmm.load(shipped)
    clf = downlink.TextureClassifier.default()
    assert hmm.state_names == clf.classes == ["bedrock", "sand", "soil"]
    assert hmm.symbol_names == clf.classes


def test_soft_evidence_divides_out_the_training_frequencies():
    clf = downlink.TextureClassifier.default()
    freq = clf.class_frequencies
    assert freq.shape == (3,) and abs(freq.sum() - 1) < 1e-12 and (freq > 0).all()
    p = np.array([[0.7, 0.2, 0.1], [0.0, 0.5, 0.5]])
    lik = downlink.soft_evidence(p, freq)
    np.testing.assert_allclose(lik, np.maximum(p, 1e-6) / freq, rtol=1e-15)
    # Probabilities equal to the training frequencies are no evidence at all.
    flat = downlink.soft_evidence([freq], freq)
    np.testing.assert_allclose(flat, 1.0, rtol=1e-12)
    with pytest.raises(downlink.DownlinkError, match="frequencies"):
        downlink.soft_evidence(p, [0.5, 0.5, 0.0])
    with pytest.raises(downlink.DownlinkError, match="2 columns for 3"):
        downlink.soft_evidence(p[:, :2], freq)
    with pytest.raises(downlink.DownlinkError, match="image 1"):
        downlink.soft_evidence([[0.5, 0.3, 0.2], [0.5, -0.1, 0.6]], freq)


def test_classify_takes_generators_in_batches(tmp_path, rng):
    clf = downlink.TextureClassifier.default()
    imgs = [rng.integers(0, 256, size=(40, 40)).astype(np.uint8) for _ in range(7)]
    labels, probs = clf.classify(imgs)
    pulled = []

    def gen():
        for i, img in enumerate(imgs):
            pulled.append(i)
            yield img

    labels2, probs2 = clf.classify(gen(), batch_size=3)
    assert labels2 == labels
    np.testing.assert_array_equal(probs2, probs)
    # classify_iter takes one batch at a time from the generator, as it is consumed.
    pulled.clear()
    it = clf.classify_iter(gen(), batch_size=3)
    first = next(it)
    assert pulled == [0, 1, 2]
    assert first[0] == labels[0]
    np.testing.assert_array_equal(first[1], probs[0])
    rest = list(it)
    assert [r[0] for r in rest] == labels[1:] and pulled == list(range(7))
    # A stack (n, h, w) is n images.
    np.testing.assert_array_equal(clf.classify(np.stack(imgs[:2]))[1], probs[:2])
    with pytest.raises(downlink.DownlinkError, match="batch_size"):
        clf.classify(imgs, batch_size=0)
    with pytest.raises(downlink.DownlinkError, match=r"images\[4\]"):
        clf.classify(iter(imgs[:4] + [np.zeros((4, 4), dtype=np.int64)]), batch_size=2)


def test_rgb_arrays_are_bt601_grey_like_rgb_files(tmp_path, rng):
    clf = downlink.TextureClassifier.default()
    rgb = rng.integers(0, 256, size=(40, 48, 3)).astype(np.uint8)
    grey = (0.299 * rgb[..., 0] + 0.587 * rgb[..., 1] + 0.114 * rgb[..., 2]) / 255.0
    labels, probs = clf.classify(rgb)
    assert len(labels) == 1  # one image, not 40 slivers
    np.testing.assert_array_equal(probs, clf.classify(grey)[1])
    np.testing.assert_array_equal(clf.classify([rgb, grey])[1][1], probs[0])
    rgb_png = tmp_path / "rgb.png"
    png(rgb_png, rgb)
    np.testing.assert_allclose(clf.classify(rgb_png)[1], probs, atol=1e-12)
    with pytest.raises(downlink.DownlinkError, match="neither one RGB image"):
        clf.classify(np.zeros((40, 48, 4), dtype=np.uint8))


def test_oversized_arrays_are_refused_before_any_copy():
    clf = downlink.TextureClassifier.default()
    # A broadcast view claims 4097 x 1024 pixels without holding them; no copy is made.
    huge = np.broadcast_to(np.uint8(0), (4097, 1024))
    with pytest.raises(downlink.DownlinkError, match="larger than an image may be"):
        clf.classify(huge)
    wide = np.broadcast_to(np.float32(0), (2049, 2048, 3))
    with pytest.raises(downlink.DownlinkError, match="4194304"):
        clf.classify(wide)


@pytest.mark.skipif(sys.platform == "win32", reason="no FIFOs")
def test_a_fifo_or_device_path_is_refused_without_blocking(tmp_path):
    clf = downlink.TextureClassifier.default()
    fifo = tmp_path / "pipe.png"
    os.mkfifo(fifo)
    result = {}

    def run():
        try:
            clf.classify([fifo])
        except downlink.DownlinkError as e:
            result["error"] = str(e)

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(10)
    assert not worker.is_alive(), "classify blocked on a FIFO"
    assert "FIFO" in result["error"] and "pipe.png" in result["error"]
    with pytest.raises(downlink.DownlinkError, match="FIFO or device"):
        clf.classify("/dev/null")
    with pytest.raises(downlink.DownlinkError, match="a folder"):
        clf.classify([tmp_path])


def test_sweep_columns_are_typed_arrays_or_a_frame():
    small = {"switch": [0.1, 0.2], "error": [0.1], "trials": 3, "length": 12, "budget": 3}
    cols = downlink.sweep(**small)
    assert all(isinstance(v, np.ndarray) for v in cols.values())
    assert cols["method"].dtype.kind == "U" and cols["seed"].dtype == np.uint64
    assert cols["trials"].dtype == np.int64 and cols["boundary_trials"].dtype == np.int64
    assert cols["label_error_mean"].dtype == np.float64
    pd = pytest.importorskip("pandas")
    frame = downlink.sweep(**small, as_frame=True)
    assert isinstance(frame, pd.DataFrame) and list(frame.columns) == list(cols)
    np.testing.assert_array_equal(frame["label_error_mean"].to_numpy(), cols["label_error_mean"])
    with pytest.raises(downlink.DownlinkError, match="as_frame: expected True or False"):
        downlink.sweep(**small, as_frame="yes")


def test_mixed_and_wrapping_observations_are_refused():
    with pytest.raises(downlink.DownlinkError, match="mixes integers and names"):
        HMM.posterior(obs=[0, "1", 1])
    with pytest.raises(downlink.DownlinkError, match="mixes integers and names"):
        downlink.select(HMM, obs=["0", 1, 1], budget=1)
    big = np.array([0, 2**63, 1], dtype=np.uint64)
    with pytest.raises(downlink.DownlinkError, match=r"obs\[1\]: 9223372036854775808 is too "):
        HMM.posterior(obs=big)
    with pytest.raises(downlink.DownlinkError, match="too large"):
        downlink.fit_supervised([big])
    ok = np.array([0, 1, 1], dtype=np.uint64)
    np.testing.assert_array_equal(HMM.posterior(obs=ok).marginals,
                                  HMM.posterior(obs=[0, 1, 1]).marginals)


LIMITS = [
    (lambda: downlink.fit_supervised([[0, 10**12]], None),
     "a model of 1000000000001 states and 0 symbols"),
    (lambda: downlink.fit_supervised([[0, 1]], [[0, 10**12]]), "2 states and 1000000000001 symbols"),
    (lambda: downlink.fit_supervised([[0, 1]], None, n_states=10**6), "1000000 states"),
    (lambda: downlink.baum_welch([[0, 10**15]], 2), "1000000000000001 symbols"),
    (lambda: downlink.baum_welch([[0, 1]], 2, n_symbols=2**40), "1099511627776 symbols"),
    (lambda: downlink.baum_welch([[0, 1]], 2, restarts=10**9), "restarts, got 1000000000"),
    (lambda: downlink.baum_welch([[0, 1]], 5000), "hidden states, got 5000"),
    (lambda: downlink.CategoricalHMM(n_components=3).fit([[0], [10**12]]),
     "3 states and 1000000000001 symbols"),
]


@pytest.mark.parametrize("case", range(len(LIMITS)))
def test_huge_sizes_are_refused_before_allocating(case):
    call, match = LIMITS[case]
    with pytest.raises(downlink.DownlinkError) as info:
        call()
    assert match in str(info.value) and "\n" not in str(info.value), str(info.value)
