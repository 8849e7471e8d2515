#!/usr/bin/env python3
"""Forward-backward against hmmlearn: agreement and speed.

Builds the seed paper's symmetric model (3 states, stay 0.95, classifier accuracy 0.8), draws a
traverse with NumPy (seeded), and

* agreement: runs `downlink posterior --json` on the same classifications (T = 20,000) and
  compares the log-likelihood and every posterior marginal with hmmlearn's CategoricalHMM;
* speed, side by side in one run: hmmlearn's `score_samples` (log-likelihood and posteriors)
  for T = 1,000,000 with its fast `implementation="scaling"` and `target/release/examples/bench --case
  posterior --runs N` (forward-backward with marginals, T = 1,000,000, the same model) in
  --rounds alternating rounds of --repeats runs each, so that both sides see the same load (the
  shared development machine's speed changes within minutes); the median of the round
  medians, and the ratio within each round; then hmmlearn's default `"log"` implementation
  against our median.

Usage: python bench/hmm_hmmlearn.py [--bench target/release/examples/bench]
(venv: python3 -m venv /tmp/mr8-bench-venv && /tmp/mr8-bench-venv/bin/pip install numpy hmmlearn)
"""
import argparse
import json
import os
import statistics
import subprocess
import tempfile
import time

import numpy as np
from hmmlearn.hmm import CategoricalHMM


def model(d=3, stay=0.95, acc=0.8, implementation="log"):
    a = np.full((d, d), (1 - stay) / (d - 1))
    np.fill_diagonal(a, stay)
    b = np.full((d, d), (1 - acc) / (d - 1))
    np.fill_diagonal(b, acc)
    m = CategoricalHMM(n_components=d, init_params="", params="", implementation=implementation)
    m.startprob_ = np.full(d, 1.0 / d)
    m.transmat_ = a
    m.emissionprob_ = b
    m.n_features = d
    return m


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--downlink", default="target/release/downlink")
    ap.add_argument("--bench", default="target/release/examples/bench",
                    help="the benchmark harness (cargo build --release -p downlink --example bench)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=5, help="alternating rounds (scaling vs ours)")
    args = ap.parse_args()
    m = model()
    obs, _ = m.sample(20_000, random_state=1)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "traverse.csv")
        with open(path, "w") as f:
            f.write("obs\n" + "".join(f"{int(y)}\n" for y in obs[:, 0]))
        out = subprocess.run(
            [args.downlink, "posterior", "--states", "3", "--stay", "0.95", "--accuracy", "0.8",
             "--json", path],
            check=True, capture_output=True, text=True).stdout
    ours = json.loads(out)
    ll, post = m.score_samples(obs)
    diff = np.abs(np.array(ours["marginals"]) - post).max()
    print(f"T = 20,000: ln P(Y) downlink {ours['log_likelihood']:.10f}, hmmlearn {ll:.10f}, "
          f"difference {abs(ours['log_likelihood'] - ll):.2e}; max |marginal difference| {diff:.2e}")
    big, _ = m.sample(1_000_000, random_state=2)
    def hmmlearn_median(impl):
        mi = model(implementation=impl)
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            mi.score_samples(big)
            times.append(time.perf_counter() - t0)
        return statistics.median(times), min(times)

    def ours_median():
        out = subprocess.run(
            [args.bench, "--case", "posterior", "--runs", str(args.repeats),
             "--json"], check=True, capture_output=True, text=True).stdout
        return json.loads(out)[0]["median_seconds"]

    rounds = []
    for _ in range(args.rounds):
        theirs, best = hmmlearn_median("scaling")
        rounds.append((theirs, best, ours_median()))
    scaling = statistics.median(r[0] for r in rounds)
    ours = statistics.median(r[2] for r in rounds)
    print(f"hmmlearn score_samples (scaling), T = 1,000,000, 3 states: median of round medians "
          f"{scaling:.3f} s (best {min(r[1] for r in rounds):.3f} s, {args.rounds} rounds of "
          f"{args.repeats} runs)")
    log, log_best = hmmlearn_median("log")
    print(f"hmmlearn score_samples (log), T = 1,000,000, 3 states: median {log:.3f} s "
          f"(best {log_best:.3f} s, {args.repeats} runs)")
    print(f"downlink forward-backward + marginals, T = 1,000,000, 3 states: median of round "
          f"medians {ours:.3f} s ({args.rounds} rounds of {args.repeats} runs); hmmlearn/downlink: "
          f"{scaling / ours:.2f}x (scaling), {log / ours:.2f}x (log)")
    ratios = sorted(r[0] / r[2] for r in rounds)
    print(f"ratio within each round (scaling / downlink): min {ratios[0]:.2f}x, median "
          f"{statistics.median(ratios):.2f}x, max {ratios[-1]:.2f}x")


if __name__ == "__main__":
    main()
