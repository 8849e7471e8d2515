"""Hmm construction and posteriors, against hmmlearn and against enumeration."""

import numpy as np
import pytest
from conftest import likelihoods, random_model

import downlink

hmmlearn_hmm = pytest.importorskip("hmmlearn.hmm")


def hmmlearn_model(pi, a, b, implementation):
    m = hmmlearn_hmm.CategoricalHMM(
        n_components=len(pi), init_params="", params="", implementation=implementation)
    m.startprob_ = pi
    m.transmat_ = a
    m.emissionprob_ = b
    m.n_features = b.shape[1]
    return m


def log_joint(pi, a, b, x, y):
    """ln P(X = x, Y = y)."""
    return (np.log(pi[x[0]]) + np.log(b[x, y]).sum() + np.log(a[x[:-1], x[1:]]).sum())


@pytest.mark.parametrize("implementation", ["log", "scaling"])
@pytest.mark.parametrize("d", [2, 3, 4, 5])
def test_posterior_matches_hmmlearn(rng, d, implementation):
    for trial in range(5):
        m_symbols = d + trial % 2
        pi, a, b = random_model(rng, d, m_symbols)
        ref = hmmlearn_model(pi, a, b, implementation)
        t_len = int(rng.integers(1, 300))
        obs = rng.integers(0, m_symbols, size=t_len)
        post = downlink.Hmm(pi, a, b).posterior(obs=obs)
        ll, gamma = ref.score_samples(obs.reshape(-1, 1))
        np.testing.assert_allclose(post.marginals, gamma, rtol=0, atol=1e-9)
        assert abs(post.log_likelihood - ll) < 1e-9 * max(1.0, abs(ll))
        logprob, path = ref.decode(obs.reshape(-1, 1), algorithm="viterbi")
        # Paths may differ where two are exactly as likely; their log-joints may not.
        ours = log_joint(pi, a, b, post.viterbi, obs)
        assert abs(ours - logprob) < 1e-9 * max(1.0, abs(logprob))
        assert abs(post.viterbi_log_joint - logprob) < 1e-9 * max(1.0, abs(logprob))
        h = -np.sum(np.where(gamma > 0, gamma * np.log2(np.where(gamma > 0, gamma, 1)), 0), axis=1)
        np.testing.assert_allclose(post.entropy_bits, h, rtol=0, atol=1e-9)
        assert post.marginals.dtype == np.float64 and post.marginals.shape == (t_len, d)
        assert post.viterbi.dtype == np.int64 and post.entropy_bits.dtype == np.float64


def test_from_hmmlearn_and_column_observations(rng):
    pi, a, b = random_model(rng, 3)
    ref = hmmlearn_model(pi, a, b, "log")
    hmm = downlink.Hmm.from_hmmlearn(ref)
    np.testing.assert_array_equal(hmm.transition, a)
    np.testing.assert_array_equal(hmm.emission, b)
    np.testing.assert_array_equal(hmm.initial, pi)
    obs, _ = ref.sample(50, random_state=3)  # hmmlearn's (T, 1) layout
    ll, gamma = ref.score_samples(obs)
    post = hmm.posterior(obs=obs)
    np.testing.assert_allclose(post.marginals, gamma, rtol=0, atol=1e-9)
    assert abs(post.log_likelihood - ll) < 1e-9 * abs(ll)


def test_from_hmmlearn_needs_a_categorical_model():
    class NotFitted:
        startprob_ = np.array([0.5, 0.5])
        transmat_ = np.eye(2)

    with pytest.raises(downlink.DownlinkError, match="emissionprob_"):
        downlink.Hmm.from_hmmlearn(NotFitted())


@pytest.mark.parametrize("d", [2, 3, 4])
def test_soft_evidence_and_known_labels_match_enumeration(rng, d):
    for _ in range(4):
        pi, a, b = random_model(rng, d)
        hmm = downlink.Hmm(pi, a, b)
        t_len = int(rng.integers(1, 7))
        lik = rng.random((t_len, d)) + 0.01
        known = np.full(t_len, -1)
        known[rng.random(t_len) < 0.3] = rng.integers(0, d)
        post = hmm.posterior(lik=lik, known=known)
        xs, p = likelihoods(pi, a, lik, known)
        marg = np.zeros((t_len, d))
        for t in range(t_len):
            np.add.at(marg[t], xs[:, t], p)
        np.testing.assert_allclose(post.marginals, marg / p.sum(), rtol=0, atol=1e-12)
        assert abs(post.log_likelihood - np.log(p.sum())) < 1e-9
        assert post.viterbi.tolist() == xs[np.argmax(p)].tolist()


def test_names_properties_and_symbol_names(rng):
    pi, a, b = random_model(rng, 2, 3)
    hmm = downlink.Hmm(pi, a, b, state_names=["rock", "sand"],
                       symbol_names=["dark", "mid", "light"])
    assert hmm.state_names == ["rock", "sand"] and hmm.symbol_names == ["dark", "mid", "light"]
    assert (hmm.n_states, hmm.n_symbols) == (2, 3)
    by_name = hmm.posterior(obs=["dark", "light", "mid", "mid"])
    by_index = hmm.posterior(obs=[0, 2, 1, 1])
    np.testing.assert_array_equal(by_name.marginals, by_index.marginals)
    by_state = hmm.posterior(obs=[0, 2, 1, 1], known=[None, "sand", -1, "rock"])
    by_state_index = hmm.posterior(obs=[0, 2, 1, 1], known=[-1, 1, -1, 0])
    np.testing.assert_array_equal(by_state.marginals, by_state_index.marginals)
    default = downlink.Hmm.symmetric(3, 0.9, 0.8)
    assert default.state_names == ["0", "1", "2"] and default.symbol_names == ["0", "1", "2"]
    assert abs(default.transition[0, 1] - 0.05) < 1e-15


def test_model_without_emission_takes_soft_evidence(rng):
    pi, a, _ = random_model(rng, 2)
    hmm = downlink.Hmm(pi, a, None)
    assert hmm.emission is None and hmm.symbol_names == []
    post = hmm.posterior(lik=[[0.9, 0.1], [0.2, 0.8]])
    assert post.marginals.shape == (2, 2)
    with pytest.raises(downlink.DownlinkError, match="no emission matrix"):
        hmm.posterior(obs=[0, 1])


def test_save_and_load_round_trip(tmp_path, rng):
    pi, a, b = random_model(rng, 3, 4)
    hmm = downlink.Hmm(pi, a, b, state_names=["a", "b", "c"], symbol_names=["w", "x", "y", "z"])
    path = tmp_path / "MODEL.toml"
    hmm.save(path)
    back = downlink.Hmm.load(str(path))
    assert back == hmm
    np.testing.assert_array_equal(back.transition, a)  # bit for bit
    assert "transition" in hmm.to_toml()


def test_sample_is_seeded():
    hmm = downlink.Hmm.symmetric(3, 0.95, 0.8)
    s1, y1 = hmm.sample(100, seed=1)
    s2, y2 = hmm.sample(100, seed=1)
    assert s1.tolist() == s2.tolist() and y1.tolist() == y2.tolist()
    assert s1.dtype == np.int64 and len(y1) == 100
