"""The type stubs (downlink/__init__.pyi) describe the runtime exactly: the same public names,
the same signatures (parameter names, kinds and defaults), a docstring on every public item;
and the defaults the signatures show are the ones the functions use."""

import inspect
import types

import numpy as np
import pytest
from conftest import ROOT

import downlink

STUB = ROOT / "python" / "downlink" / "__init__.pyi"


def load_stub():
    """The stub executed as a module (its bodies are `...` or docstrings, so it runs)."""
    module = types.ModuleType("downlink_stub")
    exec(compile(STUB.read_text(), str(STUB), "exec"), module.__dict__)
    return module


STUBS = load_stub()


def public(names):
    return sorted(n for n in names if not n.startswith("_"))


def stub_names():
    """The names the stub defines for users (not its imports and private aliases)."""
    own = [n for n, v in vars(STUBS).items() if getattr(v, "__module__", None) == "downlink_stub"]
    return public(own)


def comparable(sig, method):
    """(name, kind, default) per parameter; a method's `self` left out (the runtime marks it
    positional-only, the stub does not)."""
    params = list(sig.parameters.values())
    if method:
        assert params[0].name == "self"
        params = params[1:]
    return [(p.name, p.kind, p.default) for p in params]


def test_the_stub_names_what_the_package_exports():
    assert stub_names() == public(downlink.__all__)
    assert "__version__" in downlink.__all__ and isinstance(downlink.__version__, str)


FUNCTIONS = [n for n in public(downlink.__all__) if inspect.isroutine(getattr(downlink, n))]
CLASSES = [n for n in public(downlink.__all__) if inspect.isclass(getattr(downlink, n))]


@pytest.mark.parametrize("name", FUNCTIONS)
def test_function_signatures_equal_the_stub(name):
    ours = inspect.signature(getattr(downlink, name))
    stub = inspect.signature(getattr(STUBS, name))
    assert comparable(ours, False) == comparable(stub, False), f"{name}: {ours} vs stub {stub}"
    assert getattr(STUBS, name).__doc__, f"{name} has no docstring in the stub"
    assert getattr(downlink, name).__doc__


def members(cls):
    return public(vars(cls))


@pytest.mark.parametrize("name", CLASSES)
def test_class_members_and_signatures_equal_the_stub(name):
    ours, stub = getattr(downlink, name), getattr(STUBS, name)
    assert stub.__doc__, f"{name} has no docstring in the stub"
    assert members(ours) == members(stub), name
    if "__init__" in vars(stub):
        assert comparable(inspect.signature(ours), False) == comparable(
            inspect.signature(stub), False
        )
    for member in members(stub):
        theirs = inspect.getattr_static(stub, member)
        runtime = inspect.getattr_static(ours, member)
        if isinstance(theirs, property):
            assert (inspect.isgetsetdescriptor(runtime) or inspect.ismemberdescriptor(runtime)
                    or isinstance(runtime, property)), member
            assert theirs.__doc__, f"{name}.{member} has no docstring in the stub"
            assert runtime.__doc__, f"{name}.{member} has no docstring"
            continue
        is_class = isinstance(theirs, classmethod)
        assert is_class == isinstance(runtime, classmethod), f"{name}.{member}"
        is_static = isinstance(theirs, staticmethod) or is_class
        assert is_static == isinstance(runtime, (staticmethod, classmethod)), f"{name}.{member}"
        fn_stub, fn_ours = getattr(stub, member), getattr(ours, member)
        assert fn_stub.__doc__, f"{name}.{member} has no docstring in the stub"
        got = comparable(inspect.signature(fn_ours), not is_static)
        want = comparable(inspect.signature(fn_stub), not is_static)
        assert got == want, f"{name}.{member}: {inspect.signature(fn_ours)} vs stub"
        assert fn_ours.__doc__, f"{name}.{member} has no docstring"


def stub_defaults(fn):
    """The defaults the stub gives the parameters of `fn` (a stub function), as keywords."""
    sig = inspect.signature(fn)
    return {p.name: p.default for p in sig.parameters.values() if p.default is not p.empty}


def same_selection(a, b):
    assert a.selected.tolist() == b.selected.tolist()
    assert a.expected_residual_entropy_bits == b.expected_residual_entropy_bits
    assert a.method == b.method and a.exact == b.exact and a.map_trust == b.map_trust


def test_the_defaults_shown_are_the_defaults_used(tmp_path):
    """Writing out every default the signature shows changes nothing."""
    hmm = downlink.Hmm.symmetric(3, 0.9, 0.8)
    _, obs = hmm.sample(40, seed=5)
    shown = stub_defaults(STUBS.select)
    assert shown["method"] == "optimal" and shown["route"] == "auto"
    same_selection(downlink.select(hmm, obs=obs, budget=4),
                   downlink.select(hmm, **{**shown, "obs": obs, "budget": 4}))
    shown = stub_defaults(STUBS.evaluate)
    assert downlink.evaluate(hmm, [3, 9], obs=obs) == downlink.evaluate(hmm, [3, 9],
                                                                       **{**shown, "obs": obs})
    shown = stub_defaults(STUBS.Hmm.posterior)
    a, b = hmm.posterior(obs=obs), hmm.posterior(**{**shown, "obs": obs})
    np.testing.assert_array_equal(a.marginals, b.marginals)
    assert stub_defaults(STUBS.Hmm.sample) == {"seed": 0}
    for x, y in zip(hmm.sample(10), hmm.sample(10, seed=0)):
        np.testing.assert_array_equal(x, y)
    seqs = [obs[:20].tolist(), obs[20:].tolist()]
    shown = stub_defaults(STUBS.baum_welch)
    fit_a = downlink.baum_welch(seqs, 2)
    fit_b = downlink.baum_welch(seqs, 2, **shown)
    assert fit_a == fit_b and fit_a.iterations > 0
    shown = stub_defaults(STUBS.fit_supervised)
    labels = [[0, 0, 1, 1, 2], [2, 2, 1]]
    symbols = [[0, 1, 1, 1, 2], [2, 0, 1]]
    assert downlink.fit_supervised(labels, symbols) == downlink.fit_supervised(
        **{**shown, "labels": labels, "obs": symbols})
    shown = stub_defaults(STUBS.sweep)
    for name in ["switch", "error"]:
        assert shown.pop(name) is None
    small = {"switch": [0.1], "error": [0.1], "trials": 3}
    a = downlink.sweep(**small)
    b = downlink.sweep(**{**shown, **small})
    assert list(a) == list(b)
    for name in a:
        assert list(a[name]) == list(b[name]), name
    assert stub_defaults(STUBS.TextureClassifier.classify) == {"batch_size": 64}
    assert stub_defaults(STUBS.CategoricalHMM.__init__) == {
        k: v for k, v in CategoricalHMM_DEFAULTS.items()}


def test_map_defaults_shown_are_the_defaults_used():
    text = ('{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": '
            '{"unit": "a"}, "geometry": {"type": "Polygon", "coordinates": '
            '[[[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]]}}]}')
    for loader, source in [(STUBS.UnitMap.load, None), (STUBS.UnitMap.from_geojson, text)]:
        shown = stub_defaults(loader)
        assert shown == {"unit_property": "unit", "crs": "planar", "body_radius_m": 3396190.0}
    plain = downlink.UnitMap.from_geojson(text)
    assert plain == downlink.UnitMap.from_geojson(text, **shown)
    assert (plain.unit_property, plain.crs, plain.body_radius_m) == ("unit", "planar", 3396190.0)
    pts = np.array([[5.0, 5.0], [9.0, 5.0], [3.5, 5.0]])
    assert stub_defaults(STUBS.label_from_map) == {"margin": 2.0}
    a = downlink.label_from_map(plain, pts, 1.0)
    b = downlink.label_from_map(plain, pts, 1.0, margin=2.0)
    assert a.label == b.label == ["a", None, "a"] and a.margin == 2.0


CategoricalHMM_DEFAULTS = {
    "n_components": 1, "startprob_prior": 1.0, "transmat_prior": 1.0, "emissionprob_prior": 1.0,
    "n_features": None, "algorithm": "viterbi", "random_state": None, "n_iter": 10, "tol": 1e-2,
    "verbose": False, "params": "ste", "init_params": "ste", "implementation": "log"}


def test_the_estimator_signature_is_hmmlearns():
    """CategoricalHMM's constructor and methods take hmmlearn's parameters (names, kinds and
    defaults), so that code written for hmmlearn runs unchanged."""
    hmm = pytest.importorskip("hmmlearn.hmm")
    ours, theirs = downlink.CategoricalHMM, hmm.CategoricalHMM
    assert comparable(inspect.signature(ours), False) == comparable(inspect.signature(theirs),
                                                                    False)
    for method in ["fit", "predict", "predict_proba", "score", "score_samples", "decode",
                   "sample", "get_params", "aic", "bic", "get_stationary_distribution"]:
        got = comparable(inspect.signature(getattr(ours, method)), True)
        want = comparable(inspect.signature(getattr(theirs, method)), True)
        assert got == want, method


def test_every_pyo3_signature_is_real():
    """The defaults inspect shows for the compiled functions are the values they use: leaving an
    argument out equals passing the default shown (checked above), and passing None where the
    signature shows a value is refused, not read as the default."""
    hmm = downlink.Hmm.symmetric(2, 0.9, 0.8)
    with pytest.raises(downlink.DownlinkError, match="seed"):
        hmm.sample(5, seed=None)
    with pytest.raises(downlink.DownlinkError, match="restarts"):
        downlink.baum_welch([[0, 1, 1, 0]], 2, restarts=None)
    with pytest.raises(downlink.DownlinkError, match="pseudocount"):
        downlink.fit_supervised([[0, 1]], pseudocount=None)
    with pytest.raises(downlink.DownlinkError, match="trials"):
        downlink.sweep(switch=[0.1], error=[0.1], trials=None)
    with pytest.raises(downlink.DownlinkError, match="crs"):
        downlink.UnitMap.from_geojson("{}", crs=None)
    with pytest.raises(downlink.DownlinkError, match="batch_size"):
        downlink.TextureClassifier.default().classify([], batch_size=None)
    for name in ["method", "seed", "must", "must_not", "route", "max_memory", "map_trust"]:
        with pytest.raises(downlink.DownlinkError, match=name):
            downlink.select(hmm, obs=[0, 1, 1], budget=1, **{name: None})
    with pytest.raises(downlink.DownlinkError, match="map_trust"):
        downlink.evaluate(hmm, [1], obs=[0, 1, 1], map_trust=None)
