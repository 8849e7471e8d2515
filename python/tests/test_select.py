"""select and evaluate against a brute-force enumerator of every feasible subset."""

import itertools

import numpy as np
import pytest
from conftest import brute_er, brute_optimum, likelihoods, random_model

import downlink


def evidence_of(rng, hmm, b, t_len, soft):
    """(keyword arguments for downlink, likelihood table for the oracle)."""
    d = hmm.n_states
    if soft:
        lik = rng.random((t_len, d)) + 0.01
        return {"lik": lik}, lik
    obs = rng.integers(0, b.shape[1], size=t_len)
    return {"obs": obs}, b[:, obs].T.copy()


@pytest.mark.parametrize("soft", [False, True])
@pytest.mark.parametrize("d", [2, 3, 4])
def test_optimal_equals_brute_force(rng, d, soft):
    for trial in range(6):
        pi, a, b = random_model(rng, d)
        hmm = downlink.Hmm(pi, a, b)
        t_len = int(rng.integers(2, 8 if d < 4 else 7))
        ev, lik = evidence_of(rng, hmm, b, t_len, soft)
        known = None
        if trial % 2 == 1:
            known = np.full(t_len, -1)
            known[rng.integers(0, t_len)] = rng.integers(0, d)
        xs, p = likelihoods(pi, a, lik, known)
        free = [t for t in range(t_len) if known is None or known[t] < 0]
        must, must_not = [], []
        if trial >= 3 and len(free) >= 3:
            pick = rng.permutation(free)
            must, must_not = [int(pick[0])], [int(pick[1])]
        n_cands = len(free) - len(must_not)
        for k in range(len(must), n_cands + 1):
            sel = downlink.select(hmm, budget=k, must=must, must_not=must_not, known=known, **ev)
            best = brute_optimum(xs, p, d, t_len, k=k, must=must, must_not=must_not, known=known)
            assert abs(sel.expected_residual_entropy_bits - best) < 1e-9
            assert abs(brute_er(xs, p, sel.selected.tolist(), d) - best) < 1e-9
            assert sel.selected.dtype == np.int64 and len(sel.selected) == k
            assert sel.selected.tolist() == sorted(sel.selected.tolist())
            assert set(must) <= set(sel.selected.tolist())
            assert not set(must_not) & set(sel.selected.tolist())
            assert sel.method == "optimal"
            prior = brute_er(xs, p, [], d)
            assert abs(sel.prior_residual_entropy_bits - prior) < 1e-9
            value = downlink.evaluate(hmm, sel.selected, known=known, **ev)
            assert abs(value - sel.expected_residual_entropy_bits) < 1e-9


@pytest.mark.parametrize("d", [2, 3])
def test_cost_budget_equals_brute_force(rng, d):
    for _ in range(6):
        pi, a, b = random_model(rng, d)
        hmm = downlink.Hmm(pi, a, b)
        t_len = int(rng.integers(2, 8))
        ev, lik = evidence_of(rng, hmm, b, t_len, soft=bool(rng.integers(0, 2)))
        costs = rng.integers(1, 5, size=t_len)
        xs, p = likelihoods(pi, a, lik)
        for budget in range(0, int(costs.sum()) + 1, 2):
            sel = downlink.select(hmm, cost_budget=budget, costs=costs, **ev)
            best = brute_optimum(xs, p, d, t_len, costs=costs, cost_budget=budget)
            assert abs(sel.expected_residual_entropy_bits - best) < 1e-9
            assert costs[sel.selected].sum() <= budget


def test_evaluate_equals_brute_force_on_every_subset(rng):
    pi, a, b = random_model(rng, 3)
    hmm = downlink.Hmm(pi, a, b)
    obs = rng.integers(0, 3, size=6)
    xs, p = likelihoods(pi, a, b[:, obs].T.copy())
    for k in range(7):
        for sub in itertools.combinations(range(6), k):
            shuffled = list(rng.permutation(sub)) if sub else []
            assert abs(downlink.evaluate(hmm, shuffled, obs=obs) - brute_er(xs, p, sub, 3)) < 1e-9


@pytest.mark.parametrize("method", ["periodic", "random", "uncertainty", "greedy"])
def test_baselines_are_scored_on_the_same_scale(rng, method):
    pi, a, b = random_model(rng, 3)
    hmm = downlink.Hmm(pi, a, b)
    obs = rng.integers(0, 3, size=40)
    best = downlink.select(hmm, obs=obs, budget=5)
    sel = downlink.select(hmm, obs=obs, budget=5, method=method, seed=7)
    assert sel.method == method and len(sel.selected) == 5
    assert sel.expected_residual_entropy_bits >= best.expected_residual_entropy_bits - 1e-12
    assert abs(downlink.evaluate(hmm, sel.selected, obs=obs)
               - sel.expected_residual_entropy_bits) < 1e-9
    again = downlink.select(hmm, obs=obs, budget=5, method=method, seed=7)
    assert again.selected.tolist() == sel.selected.tolist()


def test_seed_paper_example():
    # The library's doc example: the two images either side of the likely boundary.
    hmm = downlink.Hmm.symmetric(2, 0.9, 0.9)
    sel = downlink.select(hmm, obs=[0, 0, 0, 0, 1, 1, 1, 1], budget=2)
    assert sel.selected.tolist() == [3, 4]
    assert sel.information_gain_bits > 0


def test_routes_report_their_certificate():
    """The exact route proves optimality (gap 0); a forced banded route returns a subset within
    its gap of the exact optimum, with a lower bound never above it; non-optimal methods carry
    no certificate."""
    hmm = downlink.Hmm.symmetric(3, 0.95, 0.8)
    _, obs = hmm.sample(600, seed=3)
    exact = downlink.select(hmm, obs=obs, budget=40, route="exact")
    assert exact.exact is True and exact.band is None
    assert exact.gap_bits == 0.0
    assert exact.lower_bound_bits == exact.expected_residual_entropy_bits
    banded = downlink.select(hmm, obs=obs, budget=40, route="banded", tolerance=1e-9)
    assert banded.exact is False and banded.band >= 1
    assert exact.band_stop is None and banded.band_stop in ("tolerance", "stalled", "memory")
    if banded.band_stop == "tolerance":
        assert banded.gap_bits <= 1e-9
    assert banded.lower_bound_bits <= exact.expected_residual_entropy_bits + 1e-9
    assert banded.expected_residual_entropy_bits <= exact.expected_residual_entropy_bits + banded.gap_bits + 1e-9
    er = downlink.evaluate(hmm, banded.selected, obs=obs)
    assert abs(er - banded.expected_residual_entropy_bits) < 1e-9
    greedy = downlink.select(hmm, obs=obs, budget=40, method="greedy")
    assert greedy.exact is None and greedy.gap_bits is None


def test_byte_budgets_take_the_banded_route():
    """Sizes in bytes over 2,000 images: the exact cost DP would need 2.5e11 cells, so "auto"
    answers on the certified banded route instead of refusing; a forced exact route refuses."""
    hmm = downlink.Hmm.symmetric(2, 0.95, 0.85)
    rng = np.random.default_rng(8)
    obs = rng.integers(0, 2, 2000)
    costs = rng.integers(50_000, 200_000, 2000)
    sel = downlink.select(hmm, obs=obs, cost_budget=25_000_000, costs=costs)
    assert sel.exact is False and sel.band_stop in ("tolerance", "stalled")
    assert costs[sel.selected].sum() <= 25_000_000
    assert sel.lower_bound_bits <= sel.expected_residual_entropy_bits
    with pytest.raises(downlink.DownlinkError, match="coarser unit"):
        downlink.select(hmm, obs=obs, cost_budget=25_000_000, costs=costs, route="exact")


def test_auto_route_goes_banded_beyond_max_memory():
    hmm = downlink.Hmm.symmetric(2, 0.95, 0.85)
    obs = np.random.default_rng(5).integers(0, 2, 3000)
    small = downlink.select(hmm, obs=obs, budget=100, max_memory=4 << 20)
    assert small.exact is False
    assert small.exact_memory_bytes > 4 << 20
    assert small.gap_bits <= 1e-6 * small.prior_residual_entropy_bits
    big = downlink.select(hmm, obs=obs, budget=100)
    assert big.exact is True
    assert big.exact_memory_bytes == small.exact_memory_bytes <= 2 << 30
    assert big.expected_residual_entropy_bits <= small.expected_residual_entropy_bits + 1e-9
    assert small.lower_bound_bits <= big.expected_residual_entropy_bits + 1e-9


@pytest.mark.parametrize(
    "kwargs",
    [dict(route="fastest"), dict(route="exact", max_memory=1024), dict(tolerance=-1.0),
     dict(tolerance=float("nan")), dict(max_memory=-5)],
)
def test_bad_route_options_raise_one_line(kwargs):
    hmm = downlink.Hmm.symmetric(2, 0.9, 0.9)
    with pytest.raises(downlink.DownlinkError) as e:
        downlink.select(hmm, obs=[0, 1] * 50, budget=5, **kwargs)
    assert "\n" not in str(e.value)


def test_route_reason_and_tolerance():
    """The certificate says which gap was accepted and why the banded route was taken: asked
    for, the exact table above max_memory, or a cost table in a fine unit; the exact route and
    the other methods give no reason."""
    hmm = downlink.Hmm.symmetric(2, 0.95, 0.85)
    obs = np.random.default_rng(5).integers(0, 2, 3000)
    exact = downlink.select(hmm, obs=obs, budget=30)
    assert exact.exact is True and exact.route_reason is None
    assert exact.tolerance_bits == pytest.approx(1e-6 * exact.prior_residual_entropy_bits)
    assert exact.gap_above_tolerance is False
    asked = downlink.select(hmm, obs=obs, budget=30, route="banded", tolerance=1e-3)
    assert asked.exact is False and asked.route_reason.startswith("requested")
    assert asked.tolerance_bits == 1e-3
    assert asked.gap_above_tolerance == (asked.gap_bits > 1e-3)
    small = downlink.select(hmm, obs=obs, budget=100, max_memory=4 << 20)
    assert small.exact is False
    assert "above max_memory 4.0 MiB" in small.route_reason
    assert "the exact table would need about" in small.route_reason
    rng = np.random.default_rng(8)
    costs = rng.integers(50_000, 200_000, 2000)
    fine = downlink.select(hmm, obs=obs[:2000], cost_budget=25_000_000, costs=costs)
    assert fine.exact is False and "cost-budget DP" in fine.route_reason
    other = downlink.select(hmm, obs=obs, budget=30, method="periodic")
    assert other.route_reason is None and other.tolerance_bits is None
    assert other.gap_above_tolerance is None


def test_selection_pickles():
    """A pickled Selection reads back equal, every field; different selections are unequal."""
    import pickle

    hmm = downlink.Hmm.symmetric(3, 0.9, 0.8)
    _, obs = hmm.sample(300, seed=2)
    made = [downlink.select(hmm, obs=obs, budget=12),
            downlink.select(hmm, obs=obs, budget=12, route="banded"),
            downlink.select(hmm, obs=obs, budget=12, method="random", seed=3)]
    fields = [n for n in dir(downlink.Selection) if not n.startswith("_")]
    for sel in made:
        back = pickle.loads(pickle.dumps(sel))
        assert back == sel and type(back) is downlink.Selection
        for name in fields:
            a, b = getattr(sel, name), getattr(back, name)
            if isinstance(a, np.ndarray):
                assert a.dtype == b.dtype and a.tolist() == b.tolist(), name
            else:
                assert a == b, name
    assert made[0] != made[2] and made[0] != "a selection"
    # Equal subsets of different methods differ in their fields.
    assert made[0] != made[1] or made[0].exact == made[1].exact


def test_select_errors_are_the_librarys_one_line():
    hmm = downlink.Hmm.symmetric(2, 0.9, 0.9)
    with pytest.raises(downlink.DownlinkError, match="image 0 is listed more than once") as e:
        downlink.select(hmm, obs=[0, 1, 0], budget=5, must=[0, 1, 2, 0])
    assert "\n" not in str(e.value)
    with pytest.raises(downlink.DownlinkError, match="route"):
        downlink.select(hmm, obs=[0, 1, 0], budget=1, route="fastest")
    with pytest.raises(downlink.DownlinkError, match="method"):
        downlink.select(hmm, obs=[0, 1, 0], budget=1, method="best")
