#!/usr/bin/env bash
# Level and power of the model-fit check of `downlink posterior` (the traverse-level p_value of
# model_fit in --json): for symmetric models (d = 2, 3, 4; stay 0.9, 0.95; accuracy 0.8, 0.9)
# written as MODEL.toml, traverses drawn by `downlink simulate` from five worlds (the model
# itself; the off-diagonal transition mass times 4 and times 2; the classifier 20 and 10 points
# less accurate, its errors spread evenly) at T = 50, 100, 200, each checked with
# `downlink posterior --model MODEL.toml TRAVERSE.csv --json`; the rate of p_value < alpha per
# cell with its binomial standard error, then the averages over models. The p-value of the mean
# predictive log-likelihood alone (the first component) is reported beside it for comparison.
# Usage: bash bench/model_fit_power.sh [OUT.txt]   (default: bench/model_fit_power.txt)
# N (default 100) worlds per cell, REPLICATES (default 999), ALPHA (default 0.05), JOBS
# processes at a time (default: twice the number of cores; the draws wait on the disk), WORK
# (default: a temporary folder).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-bench/model_fit_power.txt}"
cargo build --release -q -p downlink-cli
D="${CARGO_TARGET_DIR:-$PWD/target}/release/downlink"
if [ -z "${WORK:-}" ]; then
  WORK="$(mktemp -d)"
  trap 'rm -rf "$WORK"' EXIT
fi
mkdir -p "$WORK"
started=$(date +%s)
{
  echo "# Output of bench/model_fit_power.sh, $(date -u '+%Y-%m-%d %H:%M UTC'), commit $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- crates || echo ' (modified)')"
  echo "# cpu: $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(nproc) cores"
  echo "# N=${N:-100} worlds per cell, REPLICATES=${REPLICATES:-999}, ALPHA=${ALPHA:-0.05}"
  BIN="$D" WORK="$WORK" N="${N:-100}" REPLICATES="${REPLICATES:-999}" ALPHA="${ALPHA:-0.05}" \
    JOBS="${JOBS:-$(( 2 * $(nproc) ))}" python3 - <<'EOF'
import concurrent.futures as cf
import json
import math
import os
import shutil
import subprocess

BIN, WORK = os.environ["BIN"], os.environ["WORK"]
N, B = int(os.environ["N"]), int(os.environ["REPLICATES"])
ALPHA, JOBS = float(os.environ["ALPHA"]), int(os.environ["JOBS"])
MODELS = [(d, stay, acc) for d in (2, 3, 4) for stay in (0.9, 0.95) for acc in (0.8, 0.9)]
LENGTHS = (50, 100, 200)
# world name -> (stay, accuracy) of the world, from the model's
WORLDS = {
    "model": lambda s, a: (s, a),
    "x4 switching": lambda s, a: (1 - 4 * (1 - s), a),
    "x2 switching": lambda s, a: (1 - 2 * (1 - s), a),
    "-20 points": lambda s, a: (s, a - 0.2),
    "-10 points": lambda s, a: (s, a - 0.1),
}
env = dict(os.environ, RAYON_NUM_THREADS="1")  # one process per core instead


def model_toml(d, stay, acc):
    """The symmetric model as a MODEL.toml."""
    names = ", ".join(f'"{i}"' for i in range(d))
    row = lambda i, diag: "[" + ", ".join(
        repr(diag if j == i else (1 - diag) / (d - 1)) for j in range(d)) + "]"
    rows = lambda diag: "[" + ",\n  ".join(row(i, diag) for i in range(d)) + "]"
    return (f"states = [{names}]\nsymbols = [{names}]\ninitial = [{', '.join([repr(1 / d)] * d)}]\n"
            f"transition = {rows(stay)}\nemission = {rows(acc)}\n")


def check(task):
    """Draw one world's traverse and check it: (min-p p_value, mean-L p_value)."""
    model, d, stay, acc, t, seed = task
    out = os.path.join(WORK, f"w{seed}")
    subprocess.run([BIN, "simulate", "--states", str(d), "--length", str(t), "--stay", repr(stay),
                    "--accuracy", repr(acc), "--seed", str(seed), "--json", "--out", out],
                   check=True, stdout=subprocess.DEVNULL, env=env)
    res = subprocess.run([BIN, "posterior", "--model", model, os.path.join(out, "traverse.csv"),
                          "--json", "--fit-replicates", str(B), "--fit-seed", str(seed)],
                         check=True, capture_output=True, text=True, env=env)
    shutil.rmtree(out)
    fit = json.loads(res.stdout)["model_fit"]
    return fit["p_value"], fit["components"][0]["p_value"]


cells, tasks, seed = [], [], 1
for d, stay, acc in MODELS:
    path = os.path.join(WORK, f"model_d{d}_s{stay}_a{acc}.toml")
    with open(path, "w") as f:
        f.write(model_toml(d, stay, acc))
    for t in LENGTHS:
        for name, world in WORLDS.items():
            ws, wa = world(stay, acc)
            cells.append(((d, stay, acc), t, name, len(tasks)))
            for _ in range(N):
                tasks.append((path, d, round(ws, 12), round(wa, 12), t, seed))
                seed += 1
with cf.ThreadPoolExecutor(JOBS) as pool:
    results = list(pool.map(check, tasks))

rate = {}
for m, t, name, start in cells:
    ps = results[start:start + N]
    rate[(m, t, name)] = tuple(sum(p[k] < ALPHA for p in ps) / N for k in (0, 1))
se = lambda p, n: math.sqrt(p * (1 - p) / n)
names = list(WORLDS)
print(f"# {len(tasks)} traverses; rate of p_value < {ALPHA} (binomial standard error)")
print()
print("traverse-level p_value (min-p of the three components), per model")
print(f"{'d':>2} {'stay':>5} {'acc':>5} {'T':>4}  " + "".join(f"{n:>15}" for n in names))
for m in MODELS:
    for t in LENGTHS:
        cols = "".join(f"{rate[(m, t, n)][0]:>8.2f} ({se(rate[(m, t, n)][0], N):.2f})" for n in names)
        print(f"{m[0]:>2} {m[1]:>5} {m[2]:>5} {t:>4}  {cols}")
for k, title in ((0, "traverse-level p_value (min-p)"),
                 (1, "the mean predictive log-likelihood alone (components[0].p_value)")):
    print()
    print(f"averages over the {len(MODELS)} models: {title}")
    print(f"{'T':>4}  " + "".join(f"{n:>15}" for n in names))
    for t in LENGTHS:
        cols = ""
        for n in names:
            r = [rate[(m, t, n)][k] for m in MODELS]
            avg = sum(r) / len(r)
            err = math.sqrt(sum(p * (1 - p) / N for p in r)) / len(r)
            cols += f"{avg:>8.3f} ({err:.3f})"
        print(f"{t:>4}  {cols}")
print()
worst = {n: min(rate[(m, 200, n)][0] for m in MODELS) for n in names[1:]}
print("T = 200, lowest rate over models: " + ", ".join(f"{n} {v:.2f}" for n, v in worst.items())
      + f"; highest false-alarm rate {max(rate[(m, 200, 'model')][0] for m in MODELS):.2f}")
EOF
  echo "# wall time $(( $(date +%s) - started )) s"
} | tee "$OUT"
