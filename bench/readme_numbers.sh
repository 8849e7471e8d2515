#!/usr/bin/env bash
# Regenerates every number that README.md, docs/results.md and docs/benchmarks.md quote and
# writes them to bench/readme_numbers.txt (committed), one block per section, each headed by
# the date, the commit, the processor, the cores and the load average; then renders
# docs/benchmarks.md from those blocks.
#
# Usage: bash bench/readme_numbers.sh [SECTION...]
#   SECTION: tests demo bench criterion sweep simulate texture traverse descriptors run defaults train python
#            large (default: all), or docs (only render docs/benchmarks.md from the blocks
#            already in bench/readme_numbers.txt; measures nothing).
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
ALL=(tests demo bench criterion sweep simulate texture traverse descriptors run defaults train python classify large)
OUT="$ROOT/bench/readme_numbers.txt"
DOCS="$ROOT/docs/benchmarks.md"

# docs/benchmarks.md from the blocks of $OUT: the speed tables, the side-by-side comparisons with
# hmmlearn and SciPy, each with the processor, date and commit its block records.
render_docs() {
  python3 - "$OUT" "$DOCS" <<'EOF'
import re, sys

src, dst = sys.argv[1], sys.argv[2]
text = open(src, encoding="utf-8").read()

# Blocks: "#### NAME", a header "# DATE, commit C[, CPU], N cores, load average at start L1 L2 L3".
blocks = {}
for part in re.split(r"^#### ", text, flags=re.M)[1:]:
    name, _, body = part.partition("\n")
    blocks[name.strip()] = body
HEAD = re.compile(r"^# (\S+)Z?, commit (\S+), (?:(.+?), )?(\d+) cores, load average at start (\S+)")


def meta(name):
    """One line naming when, where and at which commit a section was measured."""
    m = HEAD.match(blocks[name])
    if not m:
        return f"_section `{name}` of `bench/readme_numbers.txt`_"
    date, commit, cpu, cores, load = m.groups()
    date = date.rstrip("Z").replace("T", " ")[:16]
    cpu = cpu or "processor not recorded"
    return (f"_Section `{name}`: {date} UTC, commit `{commit}`, {cpu}, {cores} cores, "
            f"load average {load} at the start._")


def lines(name):
    return [l for l in blocks[name].splitlines()[1:] if not l.startswith("# section")]


def raw(name):
    return "```text\n" + "\n".join(l for l in lines(name) if l.strip()) + "\n```\n"


def find(name, pattern, group=1):
    for l in lines(name):
        m = re.search(pattern, l)
        if m:
            return m.group(group)
    raise ValueError(f"{name}: no line matches {pattern!r}")


def table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def tsv_tables(name):
    """The tab-separated tables of a section, each under the line that introduces it."""
    out, rows, intro = [], [], None
    def flush():
        if rows:
            if intro:
                out.append(intro + "\n")
            out.append(table(rows[0], rows[1:]))
    for l in lines(name):
        if "\t" in l:
            rows.append(l.split("\t"))
        else:
            flush()
            rows = []
            intro = None if not l.strip() else (
                f"`{l[2:]}`:" if l.startswith("$ ") else l.strip() + ":")
    flush()
    return "\n".join(out)


def sec_bench():
    ls = lines("bench")
    i = next(k for k, l in enumerate(ls) if l.split()[:2] == ["case", "T"])
    rows = []
    for l in ls[i + 1:]:
        if not l.strip() or l.startswith("("):
            break
        f = l.split()
        note = " ".join(f[7:])
        rows.append([f[0], f"{int(f[1]):,}", f[2], f[3] if f[3] == "-" else f"{int(f[3]):,}",
                     f"{float(f[4]):.4g} s", f"{float(f[5]):.0f} MiB", (f[6] + (" " + note if note else ""))])
    notes = [l for l in ls[i + 1:] if l.startswith("(")]
    return (meta("bench") + "\n\n" + "`" + ls[0][2:] + "`\n\n"
            + table(["case", "T", "d", "k", "median time", "peak memory", "result"], rows)
            + ("\n" + notes[0].strip("()") + ".\n" if notes else ""))


def sec_hmmlearn():
    n = "python"
    agree = re.search(r"T = ([\d,]+): ln P\(Y\) downlink (\S+), hmmlearn (\S+), difference (\S+); "
                      r"max \|marginal difference\| (\S+)",
                      next(l for l in lines(n) if "ln P(Y) downlink" in l))
    scal = find(n, r"score_samples \(scaling\).*median of round medians (\S+ s)")
    log = find(n, r"score_samples \(log\).*median (\S+ s)")
    ours = find(n, r"downlink forward-backward.*median of round medians (\S+ s)")
    ratios = find(n, r"hmmlearn/downlink: (.*)$")
    within = find(n, r"ratio within each round \(scaling / downlink\): (.*)$")
    return (meta(n) + "\n\n" + versions() +
            "`bench/hmm_hmmlearn.py`: the seed paper's symmetric model, 3 states, stay 0.95, "
            "accuracy 0.8; forward-backward with every posterior marginal, one thread each, "
            "in alternating rounds.\n\n"
            + table(["T = 1,000,000, 3 states", "downlink", "hmmlearn", "hmmlearn / downlink"],
                    [["forward-backward + marginals, `implementation=\"scaling\"`", ours, scal,
                      ratios.split(",")[0].replace(" (scaling)", "") + f" (within rounds: {within})"],
                     ["the same, hmmlearn's default `\"log\"`", ours, log,
                      ratios.split(",")[1].replace("(log)", "").strip()]])
            + f"\nAgreement on {agree.group(1)} classifications: ln P(Y) {agree.group(2)} against "
              f"{agree.group(3)} (difference {agree.group(4)}); largest difference of a posterior "
              f"marginal {agree.group(5)}.\n")


def versions():
    v = [l.split() for l in lines("python") if re.match(r"^(numpy|scipy|hmmlearn|downlink) +\S+$", l)]
    py = [l for l in lines("python") if l.startswith("python ")]
    s = ", ".join(f"{a} {b}" for a, b in v)
    return f"Python packages: {s}" + (f" ({py[0].split(',')[0]})" if py else "") + ".\n\n"


def criterion_in(name):
    """Criterion's benchmarks of a section: name -> (low, median, high) time and throughput."""
    out, cur = {}, None
    for l in lines(name):
        if l.startswith("$ "):
            cur = None
            continue
        m = re.match(r"^(\S+)?\s*time: \[(\S+ \S+) (\S+ \S+) (\S+ \S+)\]", l)
        if re.match(r"^[A-Za-z0-9_/]+$", l):
            cur = l
        elif m:
            key = m.group(1) or cur
            out[key] = {"time": m.group(3), "range": f"{m.group(2)} - {m.group(4)}"}
        else:
            m = re.match(r"^\s*thrpt: \[(\S+) elem/s (\S+) elem/s (\S+) elem/s\]", l)
            if m and cur in out:
                out[cur]["thrpt"] = m.group(2)
    return out


def sec_scipy():
    n = "python"
    side = next(l for l in lines(n) if l.startswith("side by side"))
    sp = re.search(r"scipy fftconvolve x38 median (\S+ ms)", side).group(1)
    us = re.search(r"median of round medians (\S+ ms)", side).group(1)
    ratio = re.search(r"ratio (\S+)$", side).group(1)
    within = find(n, r"ratio within each round \(scipy.*\): (.*)$")
    cached = find(n, r"numpy cached spectra\s+\S+:\s+(\S+ ms)/image")
    batch = {p: find(n, rf"batch of 64, {p} process\(es\):\s+(\S+) images/s") for p in ("1", "2")}
    crit = criterion_in(n)
    b1 = crit.get("mr8_256x128_batch64/threads/1", {}).get("thrpt", "-")
    b2 = crit.get("mr8_256x128_batch64/threads/2", {}).get("thrpt", "-")
    one = crit.get("mr8_256x128/single_image_1_thread", {}).get("time", "-")
    return (meta(n) + "\n\n"
            "`bench/mr8_scipy.py`: MR8 responses of a 256x128 foreground with the 38 filters of "
            "the reference bank, `scipy.signal.fftconvolve` per filter against downlink's FFT "
            "route ([design/mr8.md](design/mr8.md)); single images in 10 alternating rounds, "
            "batches of 64 images on 1 and 2 threads (downlink, criterion) or worker processes "
            "(SciPy).\n\n"
            + table(["MR8, 256x128", "downlink", "SciPy", "SciPy / downlink"],
                    [["one image, one thread, alternating rounds", us, sp,
                      f"{ratio} (within rounds: {within})"],
                     ["one image, one thread, criterion right after", one, "", ""],
                     ["batch of 64, 1 thread / process", f"{float(b1):.1f} images/s" if b1 != "-" else "-",
                      f"{batch['1']} images/s", ""],
                     ["batch of 64, 2 threads / processes", f"{float(b2):.1f} images/s" if b2 != "-" else "-",
                      f"{batch['2']} images/s", ""]])
            + f"\nA NumPy version with cached filter spectra took {cached} per image.\n")


def sec_python_select():
    n = "python"
    head = find(n, r"^(select, T = .*)$")
    py = find(n, r"Python downlink.select\s+median (\S+ s)")
    lib = find(n, r"library \(select_time\)\s+median (\S+ s)")
    ratio = find(n, r"ratio Python / library\s+(.*)$")
    er = find(n, r"ER of the optimum: (.*)$")
    return (meta(n) + "\n\n`bench/python_select.py`: " + head + "; the library side is the example "
            "`select_time` (the same work from the observations to the plan).\n\n"
            + table(["", "median"], [["Python `downlink.select`", py], ["the library alone", lib]])
            + f"\nRatio Python / library: {ratio}. ER of the optimum: {er}.\n")


def sec_criterion():
    crit = criterion_in("criterion")
    rows = [[f"`{k}`", v["time"], v["range"], (f"{float(v['thrpt']):.1f} images/s" if "thrpt" in v else "")]
            for k, v in crit.items()]
    cmds = [l[2:] for l in lines("criterion") if l.startswith("$ ")]
    return (meta("criterion") + "\n\n" + ", ".join(f"`{c}`" for c in cmds) + "\n\n"
            + table(["benchmark", "estimate", "interval", "throughput"], rows))


def sec_commands():
    rows = []
    if "tests" in blocks:
        rows.append(["`cargo test --release --workspace` (" + find("tests", r"^(\d+ passed.*)$") + ")",
                     find("tests", r"wall time after the build: (\S+ s)") + " after the build",
                     meta("tests").split(": ", 1)[1].rstrip("._")])
    if "sweep" in blocks:
        rows.append(["`downlink sweep`, " + find("sweep", r"^(\d+ cells x \d+ traverses x \d+ methods)"),
                     find("sweep", r" in (\S+ s) on") + f" ({find('sweep', r'figures included: (.*)$')} with the 48 figures)",
                     meta("sweep").split(": ", 1)[1].rstrip("._")])
    if "texture" in blocks:
        rows.append(["`texture train --preset seed`, 1,909 AI4Mars images, 10 grouped folds",
                     find("texture", r"in (\S+ s)$"), meta("texture").split(": ", 1)[1].rstrip("._")])
    if "train" in blocks:
        rows.append(["`texture train`, the default search, " + find("train", r"\(default search, (.*)\)") ,
                     find("train", r"rows\): (\S+ s)"), meta("train").split(": ", 1)[1].rstrip("._")])
    return table(["command", "wall time", "measured"], rows)


parts = [
    "# Benchmarks\n",
    "<!-- Generated by bench/readme_numbers.sh from bench/readme_numbers.txt; do not edit. "
    "Regenerate with: bash bench/readme_numbers.sh docs -->\n",
    "Every figure on this page is one section of "
    "[`bench/readme_numbers.txt`](../bench/readme_numbers.txt), written by "
    "[`bench/readme_numbers.sh`](../bench/readme_numbers.sh) with the commands and seeds it ran; "
    "each section names the processor, the cores, the date, the commit and the load average when "
    "it started. The machine is shared with other work, so absolute times move with its load; "
    "the side-by-side ratios, measured in alternating rounds, are steadier. Results (accuracies, "
    "entropies) are in [results.md](results.md).\n",
    "The core timings come from the benchmark harness, "
    "`cargo run --release -p downlink --example bench -- [--quick] [--runs N] [--json] [--case NAME]` "
    "(median of the runs, 21 for mr8; inputs drawn from a seeded symmetric model with stay 0.95 "
    "and accuracy 0.8 outside the timed region; peak resident memory of the process for that case).\n",
]
for title, fn, need in [
    ("Core algorithms", sec_bench, "bench"),
    ("Against hmmlearn: forward-backward", sec_hmmlearn, "python"),
    ("Against SciPy: MR8 filter responses", sec_scipy, "python"),
    ("The Python package beside the library", sec_python_select, "python"),
    ("Criterion benchmarks", sec_criterion, "criterion"),
    ("Classification throughput: where the time goes, and against SciPy + scikit-learn",
     lambda: meta("classify") + "\n\n`texture classify` with the built-in classifier "
     "(textons + LBP + co-occurrence) on the first 200 AI4Mars images (256x256 JPEGs, 256x128 "
     "foregrounds): the stages of one image on one thread "
     "(`crates/downlink-texture/examples/classify_stages.rs`), then the whole command against "
     "`bench/classify_python.py` (Pillow, `scipy.signal.fftconvolve` MR8, NumPy nearest "
     "texton, scikit-image LBP and co-occurrence, scikit-learn `SVC`) on 1 and 2 threads or "
     "processes, in alternating rounds; last, `downlink.dask.classify_archive` on a "
     "`LocalCluster` of 1 and 2 single-threaded worker processes beside the command on 1 and 2 "
     "threads (`bench/classify_dask.py`).\n\n" + raw("classify"), "classify"),
]:
    if need not in blocks:
        continue
    parts.append(f"## {title}\n")
    try:
        parts.append(fn())
    except (ValueError, StopIteration, AttributeError, IndexError, KeyError) as e:
        print(f"benchmarks.md: section {need} shown as printed ({e})", file=sys.stderr)
        parts.append(meta(need) + "\n\n" + raw(need))
if "large" in blocks:
    parts.append("## Long traverses through the command line\n")
    parts.append(meta("large") + "\n\n`bench/large_cli.py` draws a model per case, samples a "
                 "traverse, plans it with `downlink select --method optimal --budget T/10 --json` "
                 "and scores the subset with `downlink evaluate --subset-file`; "
                 "`bench/cost_budget_gap.py` does the same with sizes in bytes and a cost budget, "
                 "`bench/byte_budget.py` with JPEG-like sizes (10-60 kB) and a budget of a tenth "
                 "of the total. "
                 "The route is described in [design/large-traverses.md](design/large-traverses.md).\n")
    parts.append(tsv_tables("large"))
parts.append("## Whole commands\n")
parts.append(sec_commands())
open(dst, "w", encoding="utf-8").write("\n".join(p if p.endswith("\n") else p + "\n" for p in parts))
print(f"wrote {dst}", file=sys.stderr)
EOF
}

SECTIONS=()
RENDER_ONLY=1
for s in "$@"; do
  if [ "$s" = docs ]; then continue; fi
  RENDER_ONLY=0
  SECTIONS+=("$s")
done
if [ $# -gt 0 ] && [ "$RENDER_ONLY" = 1 ]; then
  render_docs
  exit 0
fi
[ ${#SECTIONS[@]} -eq 0 ] && SECTIONS=("${ALL[@]}")
for s in "${SECTIONS[@]}"; do
  [[ " ${ALL[*]} " == *" $s "* ]] || { echo "unknown section '$s' (one of: ${ALL[*]} docs)" >&2; exit 2; }
done

DATA="${DOWNLINK_DATA:-../shared/data}"
if [ -d "$DATA" ]; then DATA="$(cd "$DATA" && pwd)"; fi
if [ -z "${WORK:-}" ]; then
  WORK="$(mktemp -d)"
  trap 'rm -rf "$WORK"' EXIT
fi
mkdir -p "$WORK"
NEW="$WORK/blocks"
mkdir -p "$NEW"

cargo build --release -q
cargo build --release -q -p downlink --example bench
D="$ROOT/target/release/downlink"
# The processor, as the kernel names it (the block headers record it).
CPU="$(sed -n 's/^model name[[:space:]]*: *//p' /proc/cpuinfo 2>/dev/null | head -n 1 | tr -d ',')"
CPU="${CPU:-$(uname -m)}"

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

# The benchmark harness, an example of the downlink crate.
bench_harness() {
  echo "\$ cargo run --release -q -p downlink --example bench -- $*"
  cargo run --release -q -p downlink --example bench -- "$@"
}

sec_bench() {
  bench_harness --runs 3
}

# Criterion's own summary lines of `cargo bench -p downlink-$2 --bench $1`: benchmark name and
# [low estimate high] time (criterion's change-against-the-last-run lines are left out).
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

sec_descriptors() {
  need_data descriptors
  show bash bench/descriptors_eval.sh "$DATA" "$WORK/descriptors" 1 2 3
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
d = c.get("descriptors", {}).get("set", "textons")
print(f"built-in classifier: descriptors {d}, classes {cv['confusion']['classes']}, {cv['folds']} "
      f"folds grouped by {cv['grouped_by']}, C = {cv['c']}, gamma = {cv['gamma']}, "
      f"cross-validated accuracy {cv['accuracy']:.4f}")
print("confusion (rows true, columns predicted):", cv["confusion"]["counts"])
for r in c.get("search", []):
    print(f"  {r.get('descriptors', 'textons'):<22} {r['textons']:>3} textons  {r['normalisation']:<10} "
          f"{r['kernel']:<13} C {r['c']:<6} gamma {r['gamma']}  CV accuracy {r['cv_accuracy']:.4f}")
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
  "${PY[@]}" bench/hmm_hmmlearn.py --downlink "$D" --bench "$ROOT/target/release/examples/bench"
  bench_harness --runs 5
  echo "\$ python bench/mr8_scipy.py --data DATA --bench target/release/examples/bench"
  "${PY[@]}" bench/mr8_scipy.py --data "$DATA" --bench "$ROOT/target/release/examples/bench"
  # The Rust MR8 right after the SciPy one, so that the two see the same load.
  criterion mr8 texture
  cargo build --release -q -p downlink-core --example select_time
  echo "\$ python bench/python_select.py --runs 2 --rounds 20"
  "${PY[@]}" bench/python_select.py --runs 2 --rounds 20
}

# Throughput of `texture classify`: where one image's time goes (one thread), then the command
# against a SciPy + scikit-image + scikit-learn pipeline of the same computation, side by side.
sec_classify() {
  bench_venv || return 0
  if ! "$V/bin/pip" install -q pillow scikit-image scikit-learn >/dev/null 2>&1; then
    echo "skipped: pip install pillow scikit-image scikit-learn failed"
    return 0
  fi
  "$V/bin/pip" list 2>/dev/null | grep -iE '^(numpy|scipy|scikit-image|scikit-learn|pillow) '
  cargo build --release -q -p downlink-texture --example classify_stages
  echo "\$ cargo run --release -p downlink-texture --example classify_stages -- DATA/ai4mars/images 200"
  "$ROOT/target/release/examples/classify_stages" "$DATA/ai4mars/images" 200
  echo "\$ python bench/classify_python.py --images 200 --rounds 3"
  "$V/bin/python" bench/classify_python.py --downlink "$D" --data "$DATA" --images 200 --rounds 3
  # The Python package from this checkout, with Dask, for bench/classify_dask.py.
  if ! "$V/bin/pip" install -q --disable-pip-version-check "$ROOT/python[dask]" >/dev/null 2>&1; then
    echo "skipped: pip install ./python[dask] failed"
    return 0
  fi
  "$V/bin/pip" list 2>/dev/null | grep -iE '^(dask|distributed|downlink) '
  echo "\$ python bench/classify_dask.py --images 200 --rounds 3"
  "$V/bin/python" bench/classify_dask.py --downlink "$D" --data "$DATA" --images 200 --rounds 3
}

# Large traverses through the CLI (10^5 and 10^6 images): drawn models, time, peak memory,
# gap against the tolerance, reported ER against `evaluate`.
sec_large() {
  bench_venv || return 0
  echo "\$ python bench/large_cli.py --sizes 1e5,1e6"
  "$V/bin/python" bench/large_cli.py --bin "$D" --sizes 1e5,1e6
  echo "\$ python bench/cost_budget_gap.py --sizes 1e4,1e5"
  "$V/bin/python" bench/cost_budget_gap.py --bin "$D" --sizes 1e4,1e5
  echo "\$ python bench/byte_budget.py --sizes 1e5,1e6"
  "$V/bin/python" bench/byte_budget.py --bin "$D" --sizes 1e5,1e6
}

for s in "${SECTIONS[@]}"; do
  case "$s" in texture | traverse | run | train | python | classify) need_data "$s" ;; esac
done

# --- run the chosen sections, then merge their blocks into $OUT ------------------------------

for s in "${SECTIONS[@]}"; do
  echo "== $s" >&2
  start=$(date +%s)
  {
    echo "#### $s"
    echo "# $(date -u +%Y-%m-%dT%H:%M:%SZ), commit $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- crates/*/src crates/*/benches crates/*/examples || echo '+changes'), $CPU, $(nproc) cores, load average at start $(cut -d' ' -f1-3 /proc/loadavg)"
    "sec_$s" 2>&1 | sed -e "s#$WORK#WORK#g" -e "s#$DATA#DATA#g" -e "s#$ROOT/##g"
    echo "# section $s took $(( $(date +%s) - start )) s"
    echo
  } > "$NEW/$s.txt"
  tail -n 2 "$NEW/$s.txt" >&2
done

merged="$WORK/merged.txt"
{
  echo "# Numbers quoted in README.md and docs/, written by bench/readme_numbers.sh (do not edit by hand)."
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
render_docs
