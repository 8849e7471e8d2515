#!/usr/bin/env bash
# The held-out-class protocol: how well novelty finds what the classifier was never shown.
#
# For a site split of AI4Mars (75/25 by site, big_rock left out) and each class in turn
# (bedrock, sand, soil), the classifier is trained without that class (the shipped descriptor
# set, textons+lbp+glcm, C and gamma by 10-fold CV grouped by site) and the model fitted from it
# (`fit --from-classifier`). Then, on the held-out sites:
#   * the share of novelty percentiles above 95 for the known classes and the unseen class;
#   * the field protocol on the held-out sites as they are (windows of 50, 10 returned) by
#     optimal with novelty budgets R = 0, 1, 2, DEMUD, periodic and random: the windows holding
#     the unseen class in which one of its images is returned, the share of its images returned,
#     the realised entropy, and the model-fit alarm rate on windows with and without it;
#   * windows of 48 known-class images with 2 images of the unseen class inserted at seeded
#     random places (`bench/novelty_eval.py insert`; every window drawn 5 times, the
#     figures pooled), 10 returned per window of 50, by optimal
#     with novelty budgets R = 0, 1, 2, DEMUD, periodic and random: the windows in which an
#     inserted image is returned, the share of inserted images returned, the realised entropy.
# Last, the shipped classifier with 2 KTH-TIPS textures (foreign frames) inserted per window.
#
# Usage: bash bench/novelty_eval.sh [DATA_DIR] [WORK_DIR] [SEED]   (default seed 1)
set -euo pipefail
cd "$(dirname "$0")/.."
DATA="${1:-${DOWNLINK_DATA:-../shared/data}}"
WORK="${2:-$(mktemp -d)}"
SEED="${3:-1}"
cargo build --release -q -p downlink-cli
D="$PWD/target/release/downlink"
PY="python3 $PWD/bench/novelty_eval.py"
A="$DATA/ai4mars"
[ -f "$A/manifest.csv" ] || { echo "no $A/manifest.csv: give the shared data folder" >&2; exit 2; }
mkdir -p "$WORK/images"
echo "commit $(git rev-parse --short HEAD); $(date -u '+%Y-%m-%d %H:%M UTC')"
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores"
# One image folder for Navcam frames and KTH-TIPS textures.
ln -sfn "$A/images" "$WORK/images/navcam"
ln -sfn "$DATA/kth-tips" "$WORK/images/kth"
"$D" texture split --manifest "$A/manifest.csv" --segment-column site --test-fraction 0.25 \
  --exclude-label big_rock --seed "$SEED" --train-out "$WORK/train.csv" --test-out "$WORK/test.csv" > /dev/null
# Paths relative to the shared image folder.
for f in train test; do
  awk -F, -v OFS=, 'NR == 1 { print; next } { $1 = "navcam/" $1; print }' "$WORK/$f.csv" > "$WORK/$f.rel.csv"
done
evaluate() {  # classifier model manifest out methods R
  "$D" evaluate-traverses --classifier "$1" --model "$2" --images "$WORK/images" --manifest "$3" \
    --segment-column site --window 50 --budget 10 --methods "$5" --novelty-budget "$6" \
    --seed "$SEED" --out "$4" > /dev/null
}
for unseen in bedrock sand soil; do
  U="$WORK/without_$unseen"
  mkdir -p "$U"
  grep -v ",$unseen," "$WORK/train.rel.csv" > "$U/train.csv"
  "$D" texture train --images "$WORK/images" --manifest "$U/train.csv" --segment-column site \
    --folds 10 --descriptors textons+lbp+glcm --seed "$SEED" --out "$U/classifier.json" > /dev/null
  "$D" fit --from-classifier "$U/classifier.json" --labels "$U/train.csv" --order-column sclk \
    --segment-column site --out "$U/model.toml" > /dev/null
  echo "trained without $unseen:"
  "$D" texture classify --classifier "$U/classifier.json" --images "$WORK/images" \
    --manifest "$WORK/test.rel.csv" --label-column none --out "$U/predictions.csv" > /dev/null
  $PY novelty "$U/predictions.csv" "$unseen"
  echo " held-out sites as they are (windows of 50 inside each site):"
  evaluate "$U/classifier.json" "$U/model.toml" "$WORK/test.rel.csv" "$U/n0" optimal,demud,periodic,random 0
  $PY score "$WORK/test.rel.csv" "$U/n0" "R = 0" "$unseen"
  $PY alarms "$WORK/test.rel.csv" "$U/n0" "$unseen"
  for R in 1 2; do
    evaluate "$U/classifier.json" "$U/model.toml" "$WORK/test.rel.csv" "$U/n$R" optimal "$R"
    $PY score "$WORK/test.rel.csv" "$U/n$R" "R = $R" "$unseen"
  done
  echo " windows of 48 known-class images with 2 $unseen images inserted:"
  grep -e "^file," -e ",$unseen," "$WORK/test.rel.csv" > "$U/foreign.csv"
  $PY insert "$WORK/test.rel.csv" "$U/inserted.csv" "$SEED" "$unseen" "$U/foreign.csv" 5
  evaluate "$U/classifier.json" "$U/model.toml" "$U/inserted.csv" "$U/r0" optimal,demud,periodic,random 0
  $PY score "$U/inserted.csv" "$U/r0" "R = 0" "$unseen"
  for R in 1 2; do
    evaluate "$U/classifier.json" "$U/model.toml" "$U/inserted.csv" "$U/r$R" optimal "$R"
    $PY score "$U/inserted.csv" "$U/r$R" "R = $R" "$unseen"
  done
done
echo "shipped classifier, 2 KTH-TIPS textures inserted per window:"
{ echo "file,label"; find "$DATA/kth-tips" -name '*.png' | sort | sed "s#^$DATA/kth-tips/#kth/#; s#\$#,foreign#"; } > "$WORK/kth.csv"
K="$WORK/kth"
mkdir -p "$K"
$PY insert "$WORK/test.rel.csv" "$K/inserted.csv" "$SEED" none "$WORK/kth.csv" 5
C=crates/downlink-texture/models/ai4mars-navcam
for R in 0 2; do
  evaluate "$C/classifier.json" "$C/model.toml" "$K/inserted.csv" "$K/r$R" optimal,demud,random "$R"
  $PY score "$K/inserted.csv" "$K/r$R" "R = $R" foreign
done
