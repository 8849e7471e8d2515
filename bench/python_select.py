#!/usr/bin/env python3
"""downlink.select from Python beside the library's own time, on the same problem.

The traverse is the one of the benchmark harness (`examples/bench.rs`) (case "optimal"): the symmetric model with 3 states,
stay 0.95 and accuracy 0.8, T = 2,000 images sampled from a ChaCha8 generator seeded with 1
(`Hmm.sample` draws exactly what the library draws); k = 200 images are returned. Both sides time
the same work, from the observations to the plan: the posterior chain, the O(T^2 d^3) segment
costs, the exact optimum and the prior residual entropy.

* Python: `downlink.select(hmm, obs=obs, budget=200)` (arguments converted, the interpreter
  released during the call), `--runs` times per round;
* the library: `target/release/examples/select_time` (built with
  `cargo build --release -p downlink-core --example select_time`), `--runs` times per round, in its
  own process.

Rounds alternate the two so that a change of load on the machine hits both. Prints the median of
every timed call of each side, their ratio, and the ER of both optima (they must be equal).

Usage: python bench/python_select.py [--runs 5] [--rounds 3] [--example PATH]
(needs the package: pip install ./python)
"""

import argparse
import json
import pathlib
import statistics
import subprocess
import time

import downlink

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="timed calls per round and side")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds")
    ap.add_argument("--example", default=str(ROOT / "target/release/examples/select_time"))
    ap.add_argument("-T", type=int, default=2000)
    ap.add_argument("-k", type=int, default=200)
    ap.add_argument("-d", type=int, default=3)
    args = ap.parse_args()
    if not pathlib.Path(args.example).is_file():
        subprocess.run(["cargo", "build", "--release", "-p", "downlink-core", "--example",
                        "select_time"], cwd=ROOT, check=True)
    hmm = downlink.Hmm.symmetric(args.d, 0.95, 0.8)
    _, obs = hmm.sample(args.T, seed=1)
    ours, theirs = [], []
    er_py = er_rs = None
    for _ in range(args.rounds):
        for _ in range(args.runs):
            start = time.perf_counter()
            sel = downlink.select(hmm, obs=obs, budget=args.k)
            ours.append(time.perf_counter() - start)
            er_py = sel.expected_residual_entropy_bits
        out = subprocess.run([args.example, str(args.T), str(args.k), str(args.d),
                              str(args.runs)], check=True, capture_output=True, text=True)
        lib = json.loads(out.stdout)
        theirs.extend(lib["seconds"])
        er_rs = lib["expected_residual_entropy_bits"]
    py_med, rs_med = statistics.median(ours), statistics.median(theirs)
    print(f"select, T = {args.T}, k = {args.k}, d = {args.d}: {len(ours)} calls per side, "
          f"{lib['threads']} threads")
    print(f"  Python downlink.select  median {py_med:.4f} s")
    print(f"  library (select_time)   median {rs_med:.4f} s")
    print(f"  ratio Python / library  {py_med / rs_med:.3f} (medians), "
          f"{min(ours) / min(theirs):.3f} (fastest calls: {min(ours):.4f} s, {min(theirs):.4f} s)")
    print(f"  ER of the optimum: Python {er_py!r} bits, library {er_rs!r} bits"
          f" ({'equal' if er_py == er_rs else 'DIFFERENT'})")
    if er_py != er_rs:
        raise SystemExit("the two sides did not solve the same problem")


if __name__ == "__main__":
    main()
