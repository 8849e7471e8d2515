#!/usr/bin/env python3
"""Large traverses through the CLI: 10^5 and 10^6 images.

For each case a model is drawn (d states, a stay probability on the diagonal, the rest of each row
and the emission confusion from a seeded RNG), a traverse of T images is sampled from it, written as
a CSV (discrete `obs`, or soft `lik_<state>` columns) and planned with
`downlink select --method optimal --budget k --json` under `/usr/bin/time -v`. Then
`downlink evaluate --subset-file` scores the returned subset. Each row reports wall time, peak
memory (max RSS), the route, band, gap, the tolerance (1e-6 x prior residual entropy) and whether
the reported ER equals `evaluate` of the subset.

Then, for each model of the grid at T = 3,000 (k = 300), `--route banded` is set against
`--route exact`: the banded route's `lower_bound_bits` must not exceed the exact optimum and its
ER must lie within `gap_bits` of it.

Usage: python3 bench/large_cli.py [--bin target/release/downlink] [--sizes 1e5,1e6] [--quick]
Needs NumPy. Exits 1 when a check fails (gap above tolerance, ER mismatch, a bound crossed).
"""

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

import numpy as np


def draw_model(rng, d, stay, accuracy):
    """A row-stochastic model with `stay` on the transition diagonal and `accuracy` on the
    emission diagonal; off-diagonal mass spread by a Dirichlet draw."""
    trans = np.zeros((d, d))
    emis = np.zeros((d, d))
    for i in range(d):
        off = rng.dirichlet(np.ones(d - 1))
        trans[i, [j for j in range(d) if j != i]] = (1 - stay) * off
        trans[i, i] = stay
        off = rng.dirichlet(np.ones(d - 1))
        emis[i, [j for j in range(d) if j != i]] = (1 - accuracy) * off
        emis[i, i] = accuracy
    init = rng.dirichlet(np.ones(d) * 2)
    return init, trans, emis


def sample(rng, init, trans, emis, length):
    d = len(init)
    states = np.empty(length, dtype=np.int64)
    u = rng.random(length)
    cum_t = np.cumsum(trans, axis=1)
    s = int(np.searchsorted(np.cumsum(init), rng.random()))
    for t in range(length):
        states[t] = s
        s = min(int(np.searchsorted(cum_t[s], u[t])), d - 1)
    cum_e = np.cumsum(emis, axis=1)
    v = rng.random(length)
    obs = np.minimum((v[:, None] > cum_e[states]).sum(axis=1), d - 1)
    return states, obs


def write_model(path, init, trans, emis):
    d = len(init)
    names = ", ".join(f'"s{i}"' for i in range(d))

    def row(r):
        # Renormalise after printing to 17 significant digits so rows sum to 1 within 1e-12.
        return "[" + ", ".join(f"{x:.17g}" for x in r / r.sum()) + "]"

    with open(path, "w") as f:
        f.write(f"states = [{names}]\nsymbols = [{names}]\n")
        f.write(f"initial = {row(init)}\n")
        f.write("transition = [" + ", ".join(row(r) for r in trans) + "]\n")
        f.write("emission = [" + ", ".join(row(r) for r in emis) + "]\n")


def write_traverse(path, rng, obs, emis, soft):
    d = emis.shape[0]
    with open(path, "w") as f:
        if soft:
            # Soft evidence: the emission column of the observed symbol, each entry times
            # independent Gamma(4, 1/4) noise (mean 1), floored at 1e-6.
            lik = emis[:, obs].T * rng.gamma(4.0, 0.25, size=(len(obs), d))
            lik = np.maximum(lik, 1e-6)
            f.write(",".join(f"lik_s{i}" for i in range(d)) + "\n")
            np.savetxt(f, lik, fmt="%.6g", delimiter=",")
        else:
            f.write("obs\n")
            f.write("\n".join(f"s{o}" for o in obs) + "\n")


def timed(cmd):
    full = ["/usr/bin/time", "-v"] + cmd
    proc = subprocess.run(full, capture_output=True, text=True)
    wall = re.search(r"Elapsed \(wall clock\) time.*: (?:(\d+):)?(\d+):([\d.]+)", proc.stderr)
    h = float(wall.group(1) or 0)
    seconds = h * 3600 + float(wall.group(2)) * 60 + float(wall.group(3))
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr).group(1))
    return proc, seconds, rss / 1024.0


def write_case(tmp, rng, d, stay, accuracy, soft, length):
    """Draws a model and a traverse of `length` images from it and writes both into `tmp`:
    the paths of MODEL.toml and the traverse CSV."""
    init, trans, emis = draw_model(rng, d, stay, accuracy)
    _, obs = sample(rng, init, trans, emis, length)
    model = os.path.join(tmp, "model.toml")
    trav = os.path.join(tmp, "traverse.csv")
    write_model(model, init, trans, emis)
    write_traverse(trav, rng, obs, emis, soft)
    return model, trav


def banded_against_exact(binary, trav, model, budget_args):
    """Plans `trav` with `--route exact` and `--route banded` under the same budget; returns the
    exact optimum, the banded route's JSON and whether its certificate holds (lower bound not
    above the optimum, ER not below it and within gap_bits of it)."""
    outs = {}
    for route in ("exact", "banded"):
        proc = subprocess.run(
            [binary, "select", trav, "--model", model, *budget_args, "--route", route, "--json"],
            capture_output=True, text=True, check=True,
        )
        outs[route] = json.loads(proc.stdout)
    opt = outs["exact"]["expected_residual_entropy_bits"]
    b = outs["banded"]
    er, lb, gap = b["expected_residual_entropy_bits"], b["lower_bound_bits"], b["gap_bits"]
    return opt, b, lb <= opt + 1e-9 and er >= opt - 1e-9 and er - opt <= gap + 1e-9


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="target/release/downlink")
    ap.add_argument("--sizes", default="1e5,1e6")
    ap.add_argument("--quick", action="store_true", help="one model per size")
    ap.add_argument("--seed", type=int, default=12)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    grid = [
        (2, 0.99, 0.8, False),
        (3, 0.8, 0.7, True),
        (3, 0.95, 0.85, False),
        (3, 0.99, 0.6, True),
        (4, 0.9, 0.75, False),
        (4, 0.99, 0.9, True),
    ]
    sizes = [int(float(s)) for s in args.sizes.split(",")]
    failed = False
    print("T\tk\td\tstay\taccuracy\tevidence\tseconds\tpeak_mib\troute\tband\tgap_bits\ttolerance_bits\ter_matches_evaluate")
    with tempfile.TemporaryDirectory() as tmp:
        for length in sizes:
            cases = grid[2:3] if args.quick else grid
            if length >= 1_000_000 and not args.quick:
                cases = [grid[2], grid[3], grid[5]]
            for d, stay, accuracy, soft in cases:
                model, trav = write_case(tmp, rng, d, stay, accuracy, soft, length)
                k = length // 10
                proc, seconds, peak = timed(
                    [args.bin, "select", trav, "--model", model, "--budget", str(k), "--json"]
                )
                if proc.returncode != 0:
                    print(f"select failed: {proc.stderr.strip().splitlines()[-1]}", file=sys.stderr)
                    failed = True
                    continue
                out = json.loads(proc.stdout)
                subset = os.path.join(tmp, "subset.txt")
                with open(subset, "w") as f:
                    f.write("\n".join(str(i) for i in out["selected"]) + "\n")
                ev = subprocess.run(
                    [args.bin, "evaluate", trav, "--model", model, "--subset-file", subset, "--json"],
                    capture_output=True, text=True, check=True,
                )
                er = json.loads(ev.stdout)["expected_residual_entropy_bits"]
                reported = out["expected_residual_entropy_bits"]
                tol = 1e-6 * out["prior_residual_entropy_bits"]
                matches = abs(er - reported) <= 1e-9 * max(1.0, abs(er))
                ok = matches and out["gap_bits"] <= tol and len(out["selected"]) == k
                failed |= not ok
                route = "exact" if out["exact"] else "banded"
                print(
                    f"{length}\t{k}\t{d}\t{stay}\t{accuracy}\t{'soft' if soft else 'discrete'}\t"
                    f"{seconds:.2f}\t{peak:.0f}\t{route}\t{out['band']}\t{out['gap_bits']:.3g}\t"
                    f"{tol:.3g}\t{'yes' if matches else 'NO'}",
                    flush=True,
                )
        print("\nT = 3000, k = 300: banded route against the exact optimum")
        print("d\tstay\taccuracy\tevidence\texact_bits\tbanded_bits\tlower_bound_bits\tgap_bits\tcertified")
        for d, stay, accuracy, soft in grid:
            model, trav = write_case(tmp, rng, d, stay, accuracy, soft, 3000)
            opt, b, ok = banded_against_exact(args.bin, trav, model, ["--budget", "300"])
            er, lb, gap = b["expected_residual_entropy_bits"], b["lower_bound_bits"], b["gap_bits"]
            failed |= not ok
            print(
                f"{d}\t{stay}\t{accuracy}\t{'soft' if soft else 'discrete'}\t{opt:.6f}\t{er:.6f}\t"
                f"{lb:.6f}\t{gap:.3g}\t{'yes' if ok else 'NO'}",
                flush=True,
            )
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
