#!/usr/bin/env bash
# Images per second of `texture classify` on the AI4Mars Navcam images, for the built-in
# classifier (textons + LBP + co-occurrence) and for the texton-only built-in classifier it
# replaced (ai4mars-navcam v2, read from git history at commit 23c73a5), in one run of the same
# binary; three runs each, the median reported.
# Usage: bash bench/classify_speed.sh [DATA_DIR] [IMAGES]   (IMAGES: how many, default 691)
set -euo pipefail
cd "$(dirname "$0")/.."
DATA="${1:-${DOWNLINK_DATA:-../shared/data}}"
N="${2:-691}"
A="$DATA/ai4mars"
[ -f "$A/manifest.csv" ] || { echo "no $A/manifest.csv: give the shared data folder" >&2; exit 2; }
cargo build --release -q
D="$PWD/target/release/downlink"
W="$(mktemp -d)"
trap 'rm -rf "$W"' EXIT
head -n "$((N + 1))" "$A/manifest.csv" > "$W/manifest.csv"
git show 23c73a5:crates/downlink-texture/models/ai4mars-navcam/classifier.json > "$W/v2.json"
echo "commit $(git rev-parse --short HEAD); $(date -u '+%Y-%m-%d %H:%M UTC'); $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores; load average $(cut -d' ' -f1-3 /proc/loadavg)"
for c in built-in v2; do
  args=()
  [ "$c" = v2 ] && args=(--classifier "$W/v2.json")
  times=()
  for _ in 1 2 3; do
    t0=$(date +%s.%N)
    "$D" texture classify "${args[@]}" --images "$A/images" --manifest "$W/manifest.csv" \
      --out "$W/pred.csv" > /dev/null
    t1=$(date +%s.%N)
    times+=("$(echo "$t1 - $t0" | bc)")
  done
  median=$(printf '%s\n' "${times[@]}" | sort -g | sed -n 2p)
  echo "$c: $N images, median of 3 runs $median s, $(echo "scale=1; $N / $median" | bc) images/s"
done
