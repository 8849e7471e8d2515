#!/usr/bin/env bash
# Trains the classifier and model that ship inside downlink (crates/downlink-texture/models/ai4mars-navcam/)
# from the AI4Mars Curiosity Navcam data: every site, every class with at least 20 images
# (big_rock, 2 images, is left out and named in classifier.json's provenance below).
#
# Usage: bash bench/train_default.sh [DATA]   (DATA: the shared data folder, default ../shared/data)
# Reproducible: the same data and seed give the same files byte for byte.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA="${1:-${DOWNLINK_DATA:-../shared/data}}"
A="$DATA/ai4mars"
[ -f "$A/manifest.csv" ] || { echo "no $A/manifest.csv: give the shared data folder" >&2; exit 2; }
OUT=crates/downlink-texture/models/ai4mars-navcam
W="$(mktemp -d)"
trap 'rm -rf "$W"' EXIT
cargo build --release -q
D=target/release/downlink
# The default model search (textons, normalisation, kernel, C, gamma by grouped CV); classes
# below --min-class-images 20 are left out with a warning and recorded in the file.
"$D" texture train --images "$A/images" --manifest "$A/manifest.csv" --segment-column site \
  --folds 10 --min-class-images 20 --seed 1 --out "$OUT/classifier.json"
grep -v ',big_rock,' "$A/manifest.csv" > "$W/train.csv"   # the excluded class's rows
"$D" fit --from-classifier "$OUT/classifier.json" --labels "$W/train.csv" --order-column sclk \
  --segment-column site --out "$W/model.toml"
# The model file's comment names the command; keep it free of temporary paths.
sed -e "s#$W/##g" -e "s#$DATA#DATA#g" "$W/model.toml" > "$OUT/model.toml"
sed -i -e "s#$DATA#DATA#g" "$OUT/classifier.json"
echo "wrote $OUT/classifier.json and $OUT/model.toml"
