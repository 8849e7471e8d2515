#!/usr/bin/env bash
# The Table I analogue and the seed paper's field protocol for the three classifier presets of
# `texture train` (seed, textons, descriptors) on AI4Mars, split by site.
#
# For each split seed: the sites are split 75/25 (big_rock, 2 images, left out); each preset is
# trained on the training sites only (its configuration chosen by 10-fold cross-validation
# grouped by site), scored on the held-out sites (accuracy and per-class accuracy), turned into
# a traverse model (`fit --from-classifier`, transitions from the training sites' label
# sequences), and run through `evaluate-traverses` on the held-out sites (windows of 50 images,
# 10 returned, soft evidence: the defaults).
#
# Usage: bash bench/descriptors_eval.sh [DATA_DIR] [WORK_DIR] [SEEDS...]   (default seeds 1 2 3)
# Prints one line per split and preset; the tables of docs/results.md are these lines.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA="${1:-${DOWNLINK_DATA:-../shared/data}}"
WORK="${2:-$(mktemp -d)}"
shift 2 || true
SEEDS=("${@:-1 2 3}")
read -r -a SEEDS <<< "${SEEDS[*]}"
cargo build --release -q
D="$PWD/target/release/downlink"
A="$DATA/ai4mars"
[ -f "$A/manifest.csv" ] || { echo "no $A/manifest.csv: give the shared data folder" >&2; exit 2; }
mkdir -p "$WORK"
echo "work folder: $WORK; commit $(git rev-parse --short HEAD); $(date -u '+%Y-%m-%d %H:%M UTC')"
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores"
for seed in "${SEEDS[@]}"; do
  W="$WORK/seed$seed"
  mkdir -p "$W"
  "$D" texture split --manifest "$A/manifest.csv" --segment-column site --test-fraction 0.25 \
    --exclude-label big_rock --seed "$seed" --train-out "$W/train.csv" --test-out "$W/test.csv" > /dev/null
  for preset in seed textons descriptors; do
    P="$W/$preset"
    mkdir -p "$P"
    start=$(date +%s.%N)
    "$D" texture train --images "$A/images" --manifest "$W/train.csv" --segment-column site \
      --folds 10 --preset "$preset" --seed "$seed" --out "$P/classifier.json" --json > "$P/train.json"
    end=$(date +%s.%N)
    "$D" texture classify --classifier "$P/classifier.json" --images "$A/images" \
      --manifest "$W/test.csv" --out "$P/predictions.csv" --json > "$P/classify.json"
    "$D" fit --from-classifier "$P/classifier.json" --labels "$W/train.csv" --order-column sclk \
      --segment-column site --out "$P/model.toml" > /dev/null
    "$D" evaluate-traverses --classifier "$P/classifier.json" --model "$P/model.toml" \
      --images "$A/images" --manifest "$W/test.csv" --segment-column site --window 50 \
      --budget 10 --seed "$seed" --out "$P/field" > /dev/null
    python3 - "$seed" "$preset" "$P" "$(echo "$end - $start" | bc)" <<'PY'
import csv, json, sys
seed, preset, p, seconds = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
train = json.load(open(f"{p}/train.json"))
cls = json.load(open(f"{p}/classify.json"))
field = json.load(open(f"{p}/field/summary.json"))
field = field.get("summary", field)
methods = field["methods"]
methods = methods if isinstance(methods, dict) else {m: s for m, s in methods}
w = {}
for r in csv.DictReader(open(f"{p}/field/windows.csv")):
    w.setdefault(r["window"], {})[r["method"]] = float(r["realised_residual_entropy_bits"])
below = sum(1 for v in w.values() if v["optimal"] < v["periodic"])
per = ", ".join(f"{c} {100 * a:.1f}%" for c, a in zip(cls["classes"], cls["class_accuracy"]))
def ent(m):
    return methods[m]["realised_residual_entropy_bits"]
def err(m):
    return methods[m]["label_error"]
print(
    f"split {seed} | {preset} | {cls['descriptors']} | CV {100 * train['cv_accuracy']:.1f}% | "
    f"held-out {100 * cls['accuracy']:.1f}% ({per}) | Viterbi {100 * field['viterbi_accuracy']:.1f}% | "
    f"realised entropy optimal/periodic/random {ent('optimal'):.2f}/{ent('periodic'):.2f}/{ent('random'):.2f} | "
    f"label error {100 * err('optimal'):.1f}%/{100 * err('periodic'):.1f}%/{100 * err('random'):.1f}% | "
    f"optimal below periodic in {below} of {len(w)} windows | training {seconds:.0f} s"
)
PY
  done
done
