#!/usr/bin/env bash
# Reproduces the texture-classification figures of the README (Table I analogue and KTH-TIPS).
# Usage: bash bench/texture_eval.sh [DATA_DIR] [WORK_DIR]
# DATA_DIR defaults to $DOWNLINK_DATA or ../shared/data; WORK_DIR to a fresh temporary folder.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA="${1:-${DOWNLINK_DATA:-../shared/data}}"
WORK="${2:-$(mktemp -d)}"
cargo build --release -q
D="$PWD/target/release/downlink"
A="$DATA/ai4mars"
K="$DATA/kth-tips"
mkdir -p "$WORK"
echo "work folder: $WORK"

echo "== AI4Mars (Curiosity Navcam), split by site, big_rock (2 images) excluded =="
"$D" texture split --manifest "$A/manifest.csv" --segment-column site --test-fraction 0.25 \
  --exclude-label big_rock --seed 1 --train-out "$WORK/ai4mars_train.csv" --test-out "$WORK/ai4mars_test.csv"
start=$(date +%s.%N)
"$D" texture train --images "$A/images" --manifest "$WORK/ai4mars_train.csv" --segment-column site \
  --folds 10 --preset seed --seed 1 --out "$WORK/ai4mars.json"
end=$(date +%s.%N)
echo "training wall time: $(echo "$end - $start" | bc) s"
"$D" texture classify --classifier "$WORK/ai4mars.json" --images "$A/images" \
  --manifest "$WORK/ai4mars_test.csv" --out "$WORK/ai4mars_pred.csv"

echo "== KTH-TIPS, 40 training images per class, the rest for testing, 5 seeded splits =="
"$D" texture manifest --images "$K" --out "$WORK/kth.csv"
cvs=()
accs=()
for seed in 1 2 3 4 5; do
  "$D" texture split --manifest "$WORK/kth.csv" --train-per-class 40 --seed "$seed" \
    --train-out "$WORK/kth_train_$seed.csv" --test-out "$WORK/kth_test_$seed.csv" > /dev/null
  cv=$("$D" texture train --images "$K" --manifest "$WORK/kth_train_$seed.csv" --crop full \
    --preset seed --min-class-images 2 --seed "$seed" --out "$WORK/kth_$seed.json" --json | grep -m1 '"cv_accuracy"' | tr -d ' ,')
  acc=$("$D" texture classify --classifier "$WORK/kth_$seed.json" --images "$K" \
    --manifest "$WORK/kth_test_$seed.csv" --out "$WORK/kth_pred_$seed.csv" --json | grep -m1 '"accuracy"' | tr -d ' ,')
  echo "split $seed: $cv $acc"
  cvs+=("$(echo "$cv" | tr -dc '0-9.')")
  accs+=("$(echo "$acc" | tr -dc '0-9.')")
done
# Mean and sample standard deviation over the splits.
summary() {
  printf '%s\n' "${@:2}" | awk -v name="$1" '{ s += $1; q += $1 * $1; n++ }
    END { m = s / n; printf "%s over %d splits: mean %.2f%%, sd %.2f points\n", name, n, 100 * m, 100 * sqrt((q - n * m * m) / (n - 1)) }'
}
summary "KTH-TIPS cross-validated accuracy" "${cvs[@]}"
summary "KTH-TIPS test accuracy" "${accs[@]}"

echo "== AI4Mars held-out sites: --preset seed against the default model search, split seeds 1-3 =="
for seed in 1 2 3; do
  "$D" texture split --manifest "$A/manifest.csv" --segment-column site --test-fraction 0.25 \
    --exclude-label big_rock --seed "$seed" --train-out "$WORK/a_train_$seed.csv" --test-out "$WORK/a_test_$seed.csv" > /dev/null
  for preset in seed search; do
    cv=$("$D" texture train --images "$A/images" --manifest "$WORK/a_train_$seed.csv" --segment-column site \
      --folds 10 --preset "$preset" --seed 1 --out "$WORK/a_${preset}_$seed.json" --json | grep -m1 '"cv_accuracy"' | tr -d ' ,')
    acc=$("$D" texture classify --classifier "$WORK/a_${preset}_$seed.json" --images "$A/images" \
      --manifest "$WORK/a_test_$seed.csv" --out "$WORK/a_pred_${preset}_$seed.csv" --json | grep -m1 '"accuracy"' | tr -d ' ,')
    echo "split $seed, preset $preset: $cv $acc"
  done
done
