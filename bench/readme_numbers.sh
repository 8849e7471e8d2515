#!/usr/bin/env bash
# Regenerates every number the top-level README quotes and writes them to
# bench/readme_numbers.txt (committed), one block per section.
#
# Usage: bash bench/readme_numbers.sh [SECTION...]
#   SECTION: tests demo bench criterion sweep simulate texture traverse run defaults train python
#            large (default: all).
#   Re-running some sections replaces only their blocks in bench/readme_numbers.txt.
# Environment:
#   DOWNLINK_DATA  the shared data folder (default ../shared/data beside the checkout); the
#                  texture, traverse, run, train and python sections need it and fail without it.
#   WORK           work folder (default: a fresh temporary folder, removed at the end).
#   DOWNLINK_VENV  Python venv for the python section (default ~/.cache/downlink-bench-venv;
#                  made with `python3 -m venv` and pip install numpy scipy hmmlearn).
#   FIGURES=1      also copy the regenerated simulate/sweep figures into docs/figures/, and
#                  (with chromium) redraw the report screenshot docs/figures/report.png.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT="$PWD"
ALL=(tests demo bench criterion sweep simulate texture traverse run defaults train python large)
SECTIONS=("$@")
[ ${#SECTIONS[@]} -eq 0 ] && SECTIONS=("${ALL[@]}")
for s in "${SECTIONS[@]}"; do
  [[ " ${ALL[*]} " == *" $s "* ]] || { echo "unknown section '$s' (one of: ${ALL[*]})" >&2; exit 2; }
done

DATA="${DOWNLINK_DATA:-../shared/data}"
if [ -d "$DATA" ]; then DATA="$(cd "$DATA" && pwd)"; fi
if [ -z "${WORK:-}" ]; then
  WORK="$(mktemp -d)"
  trap 'rm -rf "$WORK"' EXIT
fi
mkdir -p "$WORK"
OUT="$ROOT/bench/readme_numbers.txt"
NEW="$WORK/blocks"
mkdir -p "$NEW"

cargo build --release -q
D="$ROOT/target/release/downlink"

need_data() {
  if [ ! -f "$DATA/ai4mars/manifest.csv" ] || [ ! -d "$DATA/kth-tips" ] || [ ! -d "$DATA/mr8" ]; then
    echo "section $1 needs the shared data folder (ai4mars/, kth-tips/, mr8/): set DOWNLINK_DATA (now '$DATA')" >&2
    exit 1
  fi
}

# Prints a command, then runs it.
show() {
  echo "\$ $*"
  "$@"
}

# --- sections --------------------------------------------------------------------------------

sec_tests() {
  # The README's test command, timed once its test binaries are built.
  cargo test --release --workspace --no-run -q >/dev/null 2>&1
  local t0
  t0=$(date +%s.%N)
  echo "\$ cargo test --release --workspace"
  cargo test --release --workspace 2>&1 | grep '^test result:' \
    | awk '{ p += $4; f += $6; i += $8 } END { printf "%d passed, %d failed, %d ignored\n", p, f, i }'
  echo "wall time after the build: $(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }') s"
}

sec_demo() {
  show "$D" demo --seed 2
}

sec_bench() {
  show "$D" bench --runs 3
}

# Criterion's own summary lines of `cargo bench -p downlink-$2 --bench $1`: benchmark name and
# [low estimate high] time (the lines with the change since an earlier run are left out).
criterion() {
  echo "\$ cargo bench -p downlink-$2 --bench $1"
  cargo bench -q -p "downlink-$2" --bench "$1" 2>/dev/null \
    | grep -E '^[A-Za-z0-9_/]+ *time:|^[A-Za-z0-9_/]+$|^ +time:|^ +thrpt:' \
    | grep -v '%' | sed -E 's/ +/ /g'
}

sec_criterion() {
  criterion select core
  criterion mr8 texture
}

sec_sweep() {
  local t0
  t0=$(date +%s.%N)
  show "$D" sweep --length 30 --budget 6 --switch 0.02:0.5:0.02 --error 0.02:0.5:0.02 \
    --trials 200 --seed 1 --methods optimal,periodic,random,greedy --out "$WORK/sweep" 2>&1
  echo "wall time of the sweep command, figures included: $(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.2f", b - a }') s"
  echo "figures written: $(find "$WORK/sweep" -name '*.png' | wc -l) PNG, $(find "$WORK/sweep" -name '*.svg' | wc -l) SVG"
  if [ "${FIGURES:-0}" = 1 ]; then
    cp "$WORK/sweep/gap_variance_optimal.png" docs/figures/sweep_gap_variance_optimal.png
    cp "$WORK/sweep/realised_residual_entropy_ratio_optimal_periodic.png" docs/figures/sweep_realised_entropy_ratio.png
    echo "copied to docs/figures/"
  fi
}

sec_simulate() {
  show "$D" simulate --switch 0.1 --error 0.1 --budget 6 --seed 4 --out "$WORK/sim"
  show "$D" simulate --seed 4 --assume-switch 0.33 --assume-error 0.33 --out "$WORK/sim33"
  if [ "${FIGURES:-0}" = 1 ]; then
    cp "$WORK/sim/figure.png" docs/figures/simulate_seed4.png
    echo "copied to docs/figures/"
  fi
}

sec_texture() {
  need_data texture
  show bash bench/texture_eval.sh "$DATA" "$WORK/texture"
}

sec_traverse() {
  need_data traverse
  show bash bench/traverse_eval.sh "$DATA" "$WORK/traverse" 1 2 3
}

sec_defaults() {
  # The built-in classifier (bench/train_default.sh made it): its provenance and its
  # cross-validated accuracy and confusion, as the binary reports them.
  local W="$WORK/defaults"
  mkdir -p "$W/imgs"
  cp "$(ls -d "$DATA"/ai4mars/images/* | head -n 1)" "$W/imgs/"
  show "$D" texture classify --images "$W/imgs" --out "$W/pred.csv" --json
  python3 - "$ROOT/crates/downlink-texture/models/ai4mars-navcam/classifier.json" <<'EOF'
import json, sys
c = json.load(open(sys.argv[1]))
cv = c["cv"]
print(f"built-in classifier: classes {cv['confusion']['classes']}, {cv['folds']} folds grouped by "
      f"{cv['grouped_by']}, C = {cv['c']}, gamma = {cv['gamma']}, "
      f"cross-validated accuracy {cv['accuracy']:.4f}")
print("confusion (rows true, columns predicted):", cv["confusion"]["counts"])
for r in c.get("search", []):
    print(f"  {r['textons']:>3} textons  {r['normalisation']:<10} {r['kernel']:<13} C {r['c']:<6} "
          f"gamma {r['gamma']}  CV accuracy {r['cv_accuracy']:.4f}")
EOF
}

sec_train() {
  # The built-in classifier's training (the command of bench/train_default.sh, into WORK),
  # timed, and compared byte for byte with the shipped file: the default is reproducible.
  need_data train
  local W="$WORK/train" t0 t1
  mkdir -p "$W"
  t0=$(date +%s.%N)
  echo "\$ $D texture train --images $DATA/ai4mars/images --manifest $DATA/ai4mars/manifest.csv --segment-column site --folds 10 --min-class-images 20 --seed 1 --out $W/classifier.json"
  "$D" texture train --images "$DATA/ai4mars/images" --manifest "$DATA/ai4mars/manifest.csv" \
    --segment-column site --folds 10 --min-class-images 20 --seed 1 --out "$W/classifier.json" \
    | grep -E '^(chosen|warning|train)' || true
  t1=$(date +%s.%N)
  echo "wall time of texture train (default search, $(($(wc -l < "$DATA/ai4mars/manifest.csv") - 1)) manifest rows): $(python3 -c "print(f'{$t1 - $t0:.1f}')") s"
  sed -i -e "s#$DATA#DATA#g" "$W/classifier.json"
  if cmp -s "$W/classifier.json" "$ROOT/crates/downlink-texture/models/ai4mars-navcam/classifier.json"; then
    echo "identical to the shipped crates/downlink-texture/models/ai4mars-navcam/classifier.json"
  else
    echo "DIFFERS from the shipped crates/downlink-texture/models/ai4mars-navcam/classifier.json"
  fi
}

sec_run() {
  need_data run
  local A="$DATA/ai4mars" W="$WORK/run"
  mkdir -p "$W"
  show "$D" texture split --manifest "$A/manifest.csv" --segment-column site --test-fraction 0.25 \
    --exclude-label big_rock --seed 1 --train-out "$W/train.csv" --test-out "$W/test.csv"
  show "$D" texture train --images "$A/images" --manifest "$W/train.csv" --segment-column site --preset seed \
    --folds 10 --textons 16 --seed 1 --out "$W/classifier.json" | sed -n 1,3p
  show "$D" fit --from-classifier "$W/classifier.json" --labels "$W/train.csv" --order-column sclk \
    --segment-column site --out "$W/model.toml"
  echo "\$ head -n 81 test.csv > run80.csv   # the first 80 images of the held-out sites"
  head -n 81 "$W/test.csv" > "$W/run80.csv"
  show "$D" run --classifier "$W/classifier.json" --model "$W/model.toml" --images "$A/images" \
    --manifest "$W/run80.csv" --budget 10 --seed 0 --out "$W/tonight"
  python3 - "$W/tonight/plan.json" <<'EOF'
import json, sys
p = json.load(open(sys.argv[1]))
def walk(o, path=""):
    if isinstance(o, dict):
        for k, v in o.items():
            walk(v, f"{path}.{k}" if path else k)
    elif isinstance(o, list) and len(o) > 12:
        print(f"  {path}: [{len(o)} values]")
    else:
        print(f"  {path}: {o}")
walk(p)
EOF
  for f in plan.csv plan.json report.html; do
    [ -s "$W/tonight/$f" ] || { echo "run wrote no $f" >&2; exit 1; }
  done
  show "$D" plot "$W/tonight/plan.json" --out "$W/redrawn"
  if cmp -s "$W/tonight/report.html" "$W/redrawn/report.html"; then
    echo "report.html redrawn from plan.json alone: identical bytes"
  else
    echo "report.html redrawn from plan.json differs" >&2
    exit 1
  fi
  echo "report.html: $(wc -c < "$W/tonight/report.html") bytes"
  if [ "${FIGURES:-0}" = 1 ] && command -v chromium >/dev/null 2>&1; then
    # The README's screenshot: the top of the page in headless Chromium (no network).
    chromium --headless --no-sandbox --disable-gpu --disable-background-networking \
      --disable-component-update --disable-sync --no-first-run --hide-scrollbars \
      --user-data-dir="$W/chromium-profile" --window-size=1280,1400 \
      --screenshot="$ROOT/docs/figures/report.png" "file://$W/tonight/report.html" >/dev/null 2>&1
    echo "screenshot: docs/figures/report.png"
  fi
}

# The benchmark venv ($DOWNLINK_VENV) with NumPy, SciPy and hmmlearn; fails (and says why)
# when it cannot be made.
bench_venv() {
  V="${DOWNLINK_VENV:-$HOME/.cache/downlink-bench-venv}"
  if [ ! -x "$V/bin/python" ]; then
    if ! python3 -m venv "$V" >/dev/null 2>&1; then
      echo "skipped: python3 -m venv failed"
      return 1
    fi
  fi
  if ! "$V/bin/pip" install -q numpy scipy hmmlearn >/dev/null 2>&1; then
    echo "skipped: pip install numpy scipy hmmlearn failed"
    return 1
  fi
}

sec_python() {
  need_data python
  bench_venv || return 0
  local PY=(env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "$V/bin/python")
  # The Python package itself, built from this checkout, for bench/python_select.py.
  if ! "$V/bin/pip" install -q --disable-pip-version-check "$ROOT/python" >/dev/null 2>&1; then
    echo "pip install ./python failed"
    return 1
  fi
  "$V/bin/pip" list 2>/dev/null | grep -iE '^(numpy|scipy|hmmlearn|downlink) '
  echo "\$ python bench/hmm_hmmlearn.py"
  "${PY[@]}" bench/hmm_hmmlearn.py --downlink "$D"
  show "$D" bench --runs 5
  echo "\$ python bench/mr8_scipy.py --data DATA --downlink target/release/downlink"
  "${PY[@]}" bench/mr8_scipy.py --data "$DATA" --downlink "$D"
  # The Rust MR8 right after the SciPy one, so that the two see the same load.
  criterion mr8 texture
  cargo build --release -q -p downlink-core --example select_time
  echo "\$ python bench/python_select.py --runs 2 --rounds 20"
  "${PY[@]}" bench/python_select.py --runs 2 --rounds 20
}

# Large traverses through the CLI (10^5 and 10^6 images): drawn models, time, peak memory,
# gap against the tolerance, reported ER against `evaluate`.
sec_large() {
  bench_venv || return 0
  echo "\$ python bench/large_cli.py --sizes 1e5,1e6"
  "$V/bin/python" bench/large_cli.py --bin "$D" --sizes 1e5,1e6
  echo "\$ python bench/cost_budget_gap.py --sizes 1e4,1e5"
  "$V/bin/python" bench/cost_budget_gap.py --bin "$D" --sizes 1e4,1e5
}

for s in "${SECTIONS[@]}"; do
  case "$s" in texture | traverse | run | train | python) need_data "$s" ;; esac
done

# --- run the chosen sections, then merge their blocks into $OUT ------------------------------

for s in "${SECTIONS[@]}"; do
  echo "== $s" >&2
  start=$(date +%s)
  {
    echo "#### $s"
    echo "# $(date -u +%Y-%m-%dT%H:%M:%SZ), commit $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- crates/*/src crates/*/benches crates/*/examples || echo '+changes'), $(nproc) cores, load average at start $(cut -d' ' -f1-3 /proc/loadavg)"
    "sec_$s" 2>&1 | sed -e "s#$WORK#WORK#g" -e "s#$DATA#DATA#g" -e "s#$ROOT/##g"
    echo "# section $s took $(( $(date +%s) - start )) s"
    echo
  } > "$NEW/$s.txt"
  tail -n 2 "$NEW/$s.txt" >&2
done

merged="$WORK/merged.txt"
{
  echo "# Numbers quoted in README.md, written by bench/readme_numbers.sh (do not edit by hand)."
  echo "# Re-run one part with: bash bench/readme_numbers.sh SECTION (sections: ${ALL[*]})."
  echo
  for s in "${ALL[@]}"; do
    if [ -f "$NEW/$s.txt" ]; then
      cat "$NEW/$s.txt"
    elif [ -f "$OUT" ]; then
      awk -v s="$s" '$0 == "#### " s {on = 1} on && /^#### / && $0 != "#### " s {on = 0} on' "$OUT"
    fi
  done
} > "$merged"
mv "$merged" "$OUT"
echo "wrote $OUT" >&2
