#!/usr/bin/env python3
"""Byte budgets on the banded route: time, peak memory and certificate (design note
large-traverses.md, "Byte budgets").

For each evidence kind (discrete `obs`, soft `lik_<state>`) and each length T a model is drawn as in
large_cli.py (by default d = 3 states, stay 0.97 on the transition diagonal, accuracy 0.8 on the
emission diagonal, the rest from a seeded Dirichlet; `--symmetric` spreads it evenly), a traverse
is sampled from it, and every image gets a size in bytes like a JPEG's: log-uniform over 10-60 kB
(`--dist uniform`: uniform), from a seeded RNG. The budget is a tenth of the total size
(`--fraction`). `downlink select --method optimal --cost-budget B --cost-column cost --json` plans it
under `/usr/bin/time -v` (auto route: the exact cost DP would need (B/g + 1)(T + 1) cells), and
`downlink evaluate --subset-file` scores the returned subset. Prints T, evidence, seconds, peak MiB,
route, band, band_stop, gap_bits, tolerance_bits (1e-6 x prior ER), the images and bytes left
unspent, and whether the reported ER equals evaluate's.

Usage: python3 bench/byte_budget.py [--bin target/release/downlink] [--sizes 1e5,1e6] [--seed 7]
       [--model 3,0.97,0.8] [--symmetric] [--dist uniform] [--fraction 0.1] [--evidence soft]
Needs NumPy. Exits 1 when a check fails (gap above tolerance, ER mismatch, budget exceeded).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import large_cli  # noqa: E402


def jpeg_sizes(rng, length, dist):
    """Sizes in bytes over 10-60 kB: log-uniform, or uniform."""
    if dist == "uniform":
        return rng.integers(10_000, 60_001, length)
    return np.exp(rng.uniform(np.log(10_000), np.log(60_000), length)).astype(np.int64)


def write_case(tmp, rng, soft, length, symmetric, spec):
    """The model (drawn as in large_cli.py, or symmetric) and a traverse sampled from it."""
    d, stay, acc = spec.split(",")
    d, stay, acc = int(d), float(stay), float(acc)
    if not symmetric:
        return large_cli.write_case(tmp, rng, d, stay, acc, soft, length)
    init = np.full(d, 1 / d)
    trans = np.full((d, d), (1 - stay) / (d - 1)) + np.eye(d) * (stay - (1 - stay) / (d - 1))
    emis = np.full((d, d), (1 - acc) / (d - 1)) + np.eye(d) * (acc - (1 - acc) / (d - 1))
    _, obs = large_cli.sample(rng, init, trans, emis, length)
    model, trav = os.path.join(tmp, "model.toml"), os.path.join(tmp, "traverse.csv")
    large_cli.write_model(model, init, trans, emis)
    large_cli.write_traverse(trav, rng, obs, emis, soft)
    return model, trav


def add_costs(trav, sizes):
    """Appends a `cost` column to the traverse CSV."""
    lines = open(trav).read().splitlines()
    with open(trav, "w") as f:
        f.write(lines[0] + ",cost\n")
        f.write("".join(f"{l},{c}\n" for l, c in zip(lines[1:], sizes)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="target/release/downlink")
    ap.add_argument("--sizes", default="1e5,1e6")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--evidence", default="discrete,soft")
    ap.add_argument("--dist", default="loguniform", help="loguniform or uniform sizes")
    ap.add_argument("--model", default="3,0.97,0.8", help="states,stay,accuracy")
    ap.add_argument("--fraction", type=float, default=0.1, help="budget / total size")
    ap.add_argument("--symmetric", action="store_true",
                    help="the symmetric model (equal off-diagonals) instead of a drawn one")
    ap.add_argument("--keep", default=None, help="write the files into this directory and keep them")
    ap.add_argument("--verbose", action="store_true", help="print select's stderr")
    ap.add_argument("--extra", default="", help="extra arguments for select, space-separated")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    failed = False
    print("T\tevidence\tseconds\tpeak_mib\troute\tband\tband_stop\tgap_bits\ttolerance_bits\t"
          "images\tunspent_bytes\ter_matches_evaluate")
    with tempfile.TemporaryDirectory() as scratch:
        tmp = args.keep or scratch
        for length in (int(float(s)) for s in args.sizes.split(",")):
            for soft in (e == "soft" for e in args.evidence.split(",")):
                model, trav = write_case(tmp, rng, soft, length, args.symmetric, args.model)
                sizes = jpeg_sizes(rng, length, args.dist)
                add_costs(trav, sizes)
                if args.keep:
                    tag = f"{length}_{'soft' if soft else 'discrete'}"
                    os.replace(trav, trav := os.path.join(tmp, f"traverse_{tag}.csv"))
                    os.replace(model, model := os.path.join(tmp, f"model_{tag}.toml"))
                budget = int(sizes.sum() * args.fraction)
                cmd = [args.bin, "select", trav, "--model", model, "--method", "optimal",
                       "--cost-budget", str(budget), "--cost-column", "cost", "--json"]
                cmd += args.extra.split()
                proc, seconds, peak = large_cli.timed(cmd)
                if proc.returncode != 0:
                    print(f"select failed: {proc.stderr.strip()}", file=sys.stderr)
                    failed = True
                    continue
                out = json.loads(proc.stdout)
                if args.verbose:  # select's own messages (warnings), without time's report
                    sys.stderr.write(proc.stderr.split("\tCommand being timed")[0])
                subset = os.path.join(tmp, "subset.txt")
                with open(subset, "w") as f:
                    f.write("\n".join(str(i) for i in out["selected"]) + "\n")
                ev = subprocess.run(
                    [args.bin, "evaluate", trav, "--model", model, "--subset-file", subset,
                     "--json"],
                    capture_output=True, text=True, check=True,
                )
                er = json.loads(ev.stdout)["expected_residual_entropy_bits"]
                reported = out["expected_residual_entropy_bits"]
                tol = 1e-6 * out["prior_residual_entropy_bits"]
                matches = abs(er - reported) <= 1e-9 * max(1.0, abs(er))
                spent = int(sizes[out["selected"]].sum())
                ok = matches and out["gap_bits"] <= tol and spent <= budget
                failed |= not ok
                route = "exact" if out["exact"] else "banded"
                print(f"{length}\t{'soft' if soft else 'discrete'}\t{seconds:.2f}\t{peak:.0f}\t"
                      f"{route}\t{out['band']}\t{out['band_stop']}\t{out['gap_bits']:.3g}\t"
                      f"{tol:.3g}\t{len(out['selected'])}\t{budget - spent}\t"
                      f"{'yes' if matches else 'NO'}", flush=True)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
