#!/usr/bin/env python3
"""The banded route on byte budgets: its gap, and why it stops (design note large-traverses.md).

Traverses of T images (two states, stay 0.95, accuracy 0.8, symbols drawn uniformly: a seeded
RNG) with sizes drawn uniformly from 50-200 kB and a budget of 12,500 bytes per image are planned
with `downlink select --method optimal --cost-budget B --json` (auto route: the exact cost DP
would need (B + 1)(T + 1) cells, far above its limit). Prints T, seconds, the route, band,
band_stop, gap, gap / ER, gap / prior ER and the tolerance; and the periodic baseline's time.

Then, where the exact route can answer (T = 3,000, sizes 1-5, budget 900: 2.7 million DP cells),
`--route banded` against `--route exact` on models of large_cli.py's kind: how far the banded
subset is above the optimum (`ER - OPT`) and the bound below it (`OPT - LB`), which splits the
gap into the subset's part and the bound's part. Exits 1 if a bound crosses the optimum.

Usage: python3 bench/cost_budget_gap.py [--bin target/release/downlink] [--sizes 1e4,1e5]
Needs NumPy.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

MODEL = (
    'states = ["a", "b"]\nsymbols = ["a", "b"]\ninitial = [0.5, 0.5]\n'
    "transition = [[0.95, 0.05], [0.05, 0.95]]\nemission = [[0.8, 0.2], [0.2, 0.8]]\n"
)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="target/release/downlink")
    ap.add_argument("--sizes", default="1e4,1e5")
    ap.add_argument("--seed", type=int, default=5)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    print("T\tmethod\tseconds\troute\tband\tband_stop\tgap_bits\tgap/ER\tgap/prior\ttolerance_bits")
    with tempfile.TemporaryDirectory() as tmp:
        model = os.path.join(tmp, "model.toml")
        with open(model, "w") as f:
            f.write(MODEL)
        for t_len in (int(float(s)) for s in args.sizes.split(",")):
            obs = rng.integers(0, 2, t_len)
            cost = rng.integers(50_000, 200_000, t_len)
            trav = os.path.join(tmp, "traverse.csv")
            with open(trav, "w") as f:
                f.write("obs,cost\n")
                f.write("".join(f"{'ab'[o]},{c}\n" for o, c in zip(obs, cost)))
            budget = 12_500 * t_len
            for method in ("optimal", "periodic"):
                start = time.perf_counter()
                proc = subprocess.run(
                    [args.bin, "select", trav, "--model", model, "--cost-budget", str(budget),
                     "--method", method, "--json"],
                    capture_output=True, text=True,
                )
                seconds = time.perf_counter() - start
                if proc.returncode != 0:
                    print(f"select failed: {proc.stderr.strip()}", file=sys.stderr)
                    sys.exit(1)
                out = json.loads(proc.stdout)
                er, prior = out["expected_residual_entropy_bits"], out["prior_residual_entropy_bits"]
                if method == "optimal":
                    gap = out["gap_bits"]
                    route = "exact" if out["exact"] else "banded"
                    print(f"{t_len}\t{method}\t{seconds:.2f}\t{route}\t{out['band']}\t"
                          f"{out['band_stop']}\t{gap:.3g}\t{gap / er:.2g}\t{gap / prior:.2g}\t"
                          f"{1e-6 * prior:.3g}", flush=True)
                else:
                    print(f"{t_len}\t{method}\t{seconds:.2f}\t-\t-\t-\t-\t-\t-\t-", flush=True)
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        import large_cli

        print("\nT = 3000, sizes 1-5, budget 900: banded route against the exact optimum")
        print("d\tstay\taccuracy\tevidence\texact_bits\tER-OPT\tOPT-LB\tgap_bits\tband_stop\tcertified")
        failed = False
        for case in range(8):
            d, stay = [2, 3, 4][case % 3], [0.8, 0.95, 0.99][case % 3]
            acc, soft = [0.6, 0.8, 0.9][(case // 3) % 3], case % 2 == 1
            model, trav = large_cli.write_case(tmp, rng, d, stay, acc, soft, 3000)
            lines = open(trav).read().splitlines()
            sizes = rng.integers(1, 6, len(lines) - 1)
            with open(trav, "w") as f:
                f.write(lines[0] + ",cost\n")
                f.write("".join(f"{l},{c}\n" for l, c in zip(lines[1:], sizes)))
            opt, b, ok = large_cli.banded_against_exact(
                args.bin, trav, model, ["--cost-budget", "900"]
            )
            er, lb, gap = b["expected_residual_entropy_bits"], b["lower_bound_bits"], b["gap_bits"]
            failed |= not ok
            print(f"{d}\t{stay}\t{acc}\t{'soft' if soft else 'discrete'}\t{opt:.6f}\t"
                  f"{er - opt:.3g}\t{opt - lb:.3g}\t{gap:.3g}\t{b['band_stop']}\t"
                  f"{'yes' if ok else 'NO'}", flush=True)
        sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
