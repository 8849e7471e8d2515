#!/usr/bin/env bash
# The map's measurements: the simulated study (crates/downlink-map/examples/map_study.rs) and the
# field-like run on real AI4Mars images (bench/map_example.py, which also draws
# docs/figures/map_example.png). Writes bench/map_results.txt with the machine, date and commit.
#
# Usage: bash bench/map_results.sh [DATA]   (DATA: the shared data folder, default ../shared/data)
set -euo pipefail
cd "$(dirname "$0")/.."
DATA="${1:-${DOWNLINK_DATA:-../shared/data}}"
[ -f "$DATA/ai4mars/manifest.csv" ] || { echo "no $DATA/ai4mars/manifest.csv: give the shared data folder" >&2; exit 2; }
cargo build --release -q -p downlink-cli
cargo build --release -q -p downlink-map --example map_study
OUT=bench/map_results.txt
{
  echo "# $(date -u +%Y-%m-%d), commit $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- crates || echo '+changes'), $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), $(nproc) cores"
  echo
  echo "\$ target/release/examples/map_study 300 2"
  target/release/examples/map_study 300 2
  for off in 0 10 40; do
    echo
    echo "\$ python3 bench/map_example.py --offset $off"
    if [ "$off" = 10 ]; then
      python3 bench/map_example.py --data "$DATA" --offset "$off" --figure docs/figures/map_example.png 2>/dev/null
    else
      python3 bench/map_example.py --data "$DATA" --offset "$off" 2>/dev/null
    fi
  done
} > "$OUT"
echo "wrote $OUT"
