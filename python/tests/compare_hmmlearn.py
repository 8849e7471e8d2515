"""Largest differences between downlink.CategoricalHMM and hmmlearn.hmm.CategoricalHMM on random
models and data: score, predict_proba, decode (Viterbi and MAP log-probabilities), fit from the
same starting point (init_params="") and fit from a seeded random start, with the iteration
counts and samples compared exactly.

    python python/tests/compare_hmmlearn.py [--cases 200] [--seed 1]

Prints one line per quantity: the maximum absolute difference over the cases, and how many
Viterbi paths differed where both are equally probable (exact ties).
"""

import argparse
import logging
import platform
import warnings

import numpy as np
from hmmlearn.hmm import CategoricalHMM as Theirs

from downlink import CategoricalHMM as Ours


def stochastic(rng, rows, cols):
    m = rng.random((rows, cols)) + 0.05
    return m / m.sum(axis=1, keepdims=True)


def joint(pi, a, b, X, states, lengths):
    """ln P(states, X) summed over the sequences."""
    total, at = 0.0, 0
    for n in lengths:
        x, s = X[at:at + n, 0], states[at:at + n]
        at += n
        total += np.log(pi[s[0]]) + np.log(b[s, x]).sum() + np.log(a[s[:-1], s[1:]]).sum()
    return total


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    logging.getLogger("hmmlearn").setLevel(logging.ERROR)
    rng = np.random.default_rng(args.seed)
    worst, ties = {}, 0

    def record(name, value):
        worst[name] = max(worst.get(name, 0.0), float(value))

    for case in range(args.cases):
        d, m = int(rng.integers(1, 6)), int(rng.integers(2, 8))
        pi, a, b = stochastic(rng, 1, d)[0], stochastic(rng, d, d), stochastic(rng, d, m)
        lengths = rng.integers(5, 80, size=int(rng.integers(1, 6)))
        X = rng.integers(0, m, size=(int(lengths.sum()), 1))
        models = []
        for cls in (Ours, Theirs):
            model = cls(n_components=d, init_params="", n_iter=30, tol=1e-6)
            model.startprob_, model.transmat_, model.emissionprob_ = pi.copy(), a.copy(), b.copy()
            model.n_features = m
            models.append(model)
        ours, theirs = models
        record("score", abs(ours.score(X, lengths) - theirs.score(X, lengths)))
        record("predict_proba",
               np.abs(ours.predict_proba(X, lengths) - theirs.predict_proba(X, lengths)).max())
        for algorithm in ("viterbi", "map"):
            lp, s = ours.decode(X, lengths, algorithm=algorithm)
            lp2, s2 = theirs.decode(X, lengths, algorithm=algorithm)
            record(f"decode {algorithm} log_prob", abs(lp - lp2))
            if not np.array_equal(s, s2):
                assert abs(joint(pi, a, b, X, s, lengths) - joint(pi, a, b, X, s2, lengths)) < 1e-9
                ties += 1
        ours.fit(X, lengths)
        theirs.fit(X, lengths)
        assert ours.monitor_.iter == theirs.monitor_.iter, case
        assert ours.monitor_.converged == theirs.monitor_.converged, case
        for name in ("startprob_", "transmat_", "emissionprob_"):
            record(f"fit {name}", np.abs(getattr(ours, name) - getattr(theirs, name)).max())
        record("fit monitor_.history",
               np.abs(np.array(ours.monitor_.history) - np.array(theirs.monitor_.history)).max())
        seeded = [cls(n_components=d, random_state=case, n_iter=15).fit(X, lengths)
                  for cls in (Ours, Theirs)]
        record("seeded fit parameters", max(
            np.abs(getattr(seeded[0], n) - getattr(seeded[1], n)).max()
            for n in ("startprob_", "transmat_", "emissionprob_")))
        xs = [model.sample(40, random_state=case) for model in seeded]
        assert np.array_equal(xs[0][0], xs[1][0]) and np.array_equal(xs[0][1], xs[1][1])
    print(f"{args.cases} random cases (seed {args.seed}), Python {platform.python_version()}, "
          f"NumPy {np.__version__}")
    for name, value in worst.items():
        print(f"  {name:28s} max |difference| {value:.3e}")
    print(f"  Viterbi paths differing on exact ties: {ties} (equal ln P(path, X) to 1e-9); "
          "iteration counts, convergence and samples identical")


if __name__ == "__main__":
    main()
