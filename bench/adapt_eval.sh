#!/usr/bin/env bash
# Real-data check of transition adaptation (hmm::adapt_transitions) on held-out AI4Mars sites:
# posterior accuracy and mean ln P(true label) with the fixed training model (kappa = inf) and
# with transitions adapted to each held-out site / window of 50 images, for hard evidence
# (emission row of the predicted class) and soft evidence (p_class / training label frequency).
# Usage: bash bench/adapt_eval.sh [DATA_DIR] [WORK_DIR]
# DATA_DIR defaults to $DOWNLINK_DATA or ../shared/data; WORK_DIR to a fresh temporary folder.
# SEEDS (default "1") lists the split/training seeds to run, e.g. SEEDS="1 2 3".
set -euo pipefail
cd "$(dirname "$0")/.."
DATA="${1:-${DOWNLINK_DATA:-../shared/data}}"
WORK="${2:-$(mktemp -d)}"
cargo build --release -q --workspace --examples
D="$PWD/target/release/downlink"
E="$PWD/target/release/examples/adapt_eval"
A="$DATA/ai4mars"
mkdir -p "$WORK"
echo "work folder: $WORK"
for seed in ${SEEDS:-1}; do
  W="$WORK/seed$seed"
  mkdir -p "$W"
  echo "== seed $seed: split by site, 25% of sites held out, big_rock excluded =="
  "$D" texture split --manifest "$A/manifest.csv" --segment-column site --test-fraction 0.25 \
    --exclude-label big_rock --seed "$seed" --train-out "$W/train.csv" --test-out "$W/test.csv"
  "$D" texture train --images "$A/images" --manifest "$W/train.csv" --segment-column site --preset seed \
    --seed "$seed" --out "$W/clf.json" > "$W/train.log"
  "$D" fit --from-classifier "$W/clf.json" --labels "$W/train.csv" --order-column sclk \
    --segment-column site --out "$W/model.toml" > "$W/fit.log"
  "$D" texture classify --classifier "$W/clf.json" --images "$A/images" \
    --manifest "$W/test.csv" --out "$W/pred.csv" > "$W/classify.log"
  "$E" "$W"
done
