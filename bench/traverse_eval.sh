#!/usr/bin/env bash
# Reproduces the README's end-to-end figures on AI4Mars: for each split seed, train the texture
# classifier on the training sites, fit the HMM from the classifier and the training label
# sequences, and run the seed paper's field protocol on the held-out sites.
# Usage: bash bench/traverse_eval.sh [DATA_DIR] [WORK_DIR] [SEEDS...]
set -euo pipefail
cd "$(dirname "$0")/.."
DATA="${1:-${DOWNLINK_DATA:-../shared/data}}"
WORK="${2:-$(mktemp -d)}"
shift 2 || true
SEEDS=("${@:-1}")
cargo build --release -q
D="$PWD/target/release/downlink"
A="$DATA/ai4mars"
mkdir -p "$WORK"
for seed in "${SEEDS[@]}"; do
  W="$WORK/seed$seed"
  mkdir -p "$W"
  echo "== split seed $seed =="
  "$D" texture split --manifest "$A/manifest.csv" --segment-column site --test-fraction 0.25 \
    --exclude-label big_rock --seed "$seed" --train-out "$W/train.csv" --test-out "$W/test.csv"
  "$D" texture train --images "$A/images" --manifest "$W/train.csv" --segment-column site --preset seed \
    --seed "$seed" --out "$W/classifier.json" | sed -n 2p
  "$D" fit --from-classifier "$W/classifier.json" --labels "$W/train.csv" --order-column sclk \
    --segment-column site --out "$W/model.toml" > /dev/null
  # The seed paper's route (hard labels through the confusion matrix), then the default (soft:
  # the classifier's probabilities over the training class frequencies).
  for stride in 50 25; do
    echo "-- windows of 50, stride $stride, 10 returned, hard evidence --"
    "$D" evaluate-traverses --classifier "$W/classifier.json" --model "$W/model.toml" \
      --images "$A/images" --manifest "$W/test.csv" --segment-column site --window 50 \
      --stride "$stride" --budget 10 --seed "$seed" --evidence hard --out "$W/eval$stride"
  done
  echo "-- windows of 50, stride 50, 10 returned, soft evidence (the default) --"
  "$D" evaluate-traverses --classifier "$W/classifier.json" --model "$W/model.toml" \
    --images "$A/images" --manifest "$W/test.csv" --segment-column site --window 50 \
    --budget 10 --seed "$seed" --evidence soft --out "$W/soft50"
  # The new default: the classifier of the default model search, soft evidence.
  "$D" texture train --images "$A/images" --manifest "$W/train.csv" --segment-column site \
    --seed "$seed" --out "$W/classifier_search.json" | grep '^chosen'
  "$D" fit --from-classifier "$W/classifier_search.json" --labels "$W/train.csv" --order-column sclk \
    --segment-column site --out "$W/model_search.toml" > /dev/null
  echo "-- windows of 50, stride 50, 10 returned, default search classifier, soft evidence --"
  "$D" evaluate-traverses --classifier "$W/classifier_search.json" --model "$W/model_search.toml" \
    --images "$A/images" --manifest "$W/test.csv" --segment-column site --window 50 \
    --budget 10 --seed "$seed" --out "$W/search50"
  python3 - "$W/search50/windows.csv" <<'PY'
import csv, sys
w = {}
for r in csv.DictReader(open(sys.argv[1])):
    w.setdefault(r["window"], {})[r["method"]] = float(r["realised_residual_entropy_bits"])
n = sum(1 for v in w.values() if v["optimal"] < v["periodic"] and v["optimal"] < v["random"])
print(f"windows where optimal leaves less realised entropy than periodic and random: {n} of {len(w)}")
PY
done
