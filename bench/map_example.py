#!/usr/bin/env python3
"""A field-like run on a map, from real Curiosity Navcam images.

The AI4Mars images (DATA/ai4mars, their real terrain classes, in traverse order) are laid along a
synthetic track heading east, 2 m apart with a gentle meander; each position is measured with a
Gaussian error of 3 m. The "true" geology is the images' own classes. The geologists' map is drawn
at orbital scale: runs of one class shorter than 15 images are inclusions too small for it, so
they are merged into their neighbours, and every mapped boundary is put 10 m (5 images) east of
where the classes really change: a hypothesised boundary offset from the true one.

The sites are split in two: three of every four (in site order) make the training traverse, the
fourth the held-out traverse, each with its own track and map. Then, with the CLI built from this
checkout:

1. label-from-map: the training images get their labels from the map and the positions (images
   within 2 sigma of a mapped boundary stay unlabelled);
2. texture train (the seed paper's configuration) on those labels;
3. fit --from-classifier: transitions from the map's label sequence;
4. evaluate-traverses on the held-out traverse (windows of 50, 10 returned) without the map and
   with it at several trusts (0.25 is the default), against the images' real classes;
5. run --map on the first 160 held-out images, and plot plan.json: the report and map.png.

Usage: python3 bench/map_example.py [--data DATA] [--work DIR] [--figure PATH]
Writes the figures' numbers to stdout (bench/map_example.sh keeps them in bench/map_example.txt)
and, with --figure, copies map.png there (the README's picture).
"""

import argparse
import csv
import json
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SPACING = 2.0      # metres between images
SIGMA = 3.0        # localisation error (metres)
MIN_RUN = 15       # runs shorter than this are not on the map
OFFSET = 10.0      # the map's boundaries sit this far east of the true ones (metres)
SEED = 7


def downlink(*args, quiet=False):
    exe = os.path.join(ROOT, "target", "release", "downlink")
    out = subprocess.run([exe, *args], capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"downlink {' '.join(args)}: {out.stderr.strip()}")
    if not quiet:
        sys.stderr.write(out.stderr)
    return out.stdout


def merged_runs(labels):
    """The label sequence at orbital scale: runs shorter than MIN_RUN take the unit of the
    longer neighbour, repeated until every run is long enough (or only one is left)."""
    runs = []
    for lab in labels:
        if runs and runs[-1][0] == lab:
            runs[-1][1] += 1
        else:
            runs.append([lab, 1])
    while len(runs) > 1:
        short = min(range(len(runs)), key=lambda i: (runs[i][1], i))
        if runs[short][1] >= MIN_RUN:
            break
        left = runs[short - 1] if short > 0 else None
        right = runs[short + 1] if short + 1 < len(runs) else None
        into = left if right is None or (left is not None and left[1] >= right[1]) else right
        into[1] += runs[short][1]
        del runs[short]
        # Neighbours of one unit merge.
        merged = []
        for r in runs:
            if merged and merged[-1][0] == r[0]:
                merged[-1][1] += r[1]
            else:
                merged.append(r)
        runs = merged
    out = []
    for lab, n in runs:
        out.extend([lab] * n)
    return out


def lay_out(rows, rng, offset):
    """Positions along the track (true and measured), the true classes, and the map."""
    n = len(rows)
    true_xy = [(SPACING * t, 6.0 * math.sin(t / 15.0)) for t in range(n)]
    measured = [(x + rng.gauss(0, SIGMA), y + rng.gauss(0, SIGMA)) for x, y in true_xy]
    classes = [r["label"] for r in rows]
    mapped = merged_runs(classes)
    edges = [-1000.0]
    units = [mapped[0]]
    for t in range(1, n):
        if mapped[t] != mapped[t - 1]:
            edges.append(SPACING * (t - 0.5) + offset)
            units.append(mapped[t])
    edges.append(SPACING * n + 1000.0)
    features = [
        {
            "type": "Feature",
            "properties": {"unit": u},
            "geometry": {
                "type": "Polygon",
                "coordinates": [[[a, -300.0], [b, -300.0], [b, 300.0], [a, 300.0], [a, -300.0]]],
            },
        }
        for u, a, b in zip(units, edges, edges[1:])
    ]
    # The map's unit at each image's true position, against the image's class.
    def unit_at(x):
        return next(u for u, a, b in zip(units, edges, edges[1:]) if a <= x < b)
    right = sum(1 for t in range(n) if unit_at(true_xy[t][0]) == classes[t]) / n
    return measured, {"type": "FeatureCollection", "features": features}, right


def write_traverse(path, rows, measured):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["file", "sclk", "site", "label", "easting", "northing"])
        for r, (x, y) in zip(rows, measured):
            w.writerow([r["file"], r["sclk"], r["site"], r["label"], f"{x:.3f}", f"{y:.3f}"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=os.environ.get("DOWNLINK_DATA", os.path.join(ROOT, "..", "shared", "data")))
    ap.add_argument("--work", default=None, help="keep the files here (default: a temporary folder)")
    ap.add_argument("--figure", default=None, help="copy map.png here")
    ap.add_argument("--offset", type=float, default=OFFSET,
                    help="metres east of the true boundaries where the map puts them")
    ap.add_argument("--trusts", default="0.25,0.5,0.9,auto", help="trust weights to compare")
    args = ap.parse_args()
    a = os.path.join(args.data, "ai4mars")
    images = os.path.join(a, "images")
    with open(os.path.join(a, "manifest.csv")) as f:
        rows = [r for r in csv.DictReader(f) if r["label"] != "big_rock"]
    sites = sorted({int(r["site"]) for r in rows})
    held_sites = set(sites[3::4])
    train = [r for r in rows if int(r["site"]) not in held_sites]
    held = [r for r in rows if int(r["site"]) in held_sites]
    work = args.work or tempfile.mkdtemp(prefix="map-example-")
    os.makedirs(work, exist_ok=True)
    rng = random.Random(SEED)
    j = lambda name: os.path.join(work, name)

    m_train, map_train, right_train = lay_out(train, rng, args.offset)
    m_held, map_held, right_held = lay_out(held, rng, args.offset)
    write_traverse(j("train.csv"), train, m_train)
    write_traverse(j("held.csv"), held, m_held)
    for name, m in (("train.geojson", map_train), ("held.geojson", map_held)):
        with open(j(name), "w") as f:
            json.dump(m, f)
    print(f"training traverse: {len(train)} images of {len(sites) - len(held_sites)} sites; "
          f"held-out: {len(held)} images of {len(held_sites)} sites")
    print(f"the map is right for {right_train:.3f} (training) and {right_held:.3f} (held-out) "
          f"of the images; boundaries {args.offset:g} m east of the true ones; sigma {SIGMA:g} m")

    # 1. Labels from the map.
    out = downlink("label-from-map", "--map", j("train.geojson"), "--positions", j("train.csv"),
                   "--position-sigma", str(SIGMA), "--margin", "2", "--label-column", "map_label",
                   "--out", j("labelled.csv"), "--json")
    s = json.loads(out)
    print(f"label-from-map: {s['labelled']} labelled, {s['ambiguous']} ambiguous, "
          f"{s['outside']} outside")
    with open(j("labelled.csv")) as f:
        lab = list(csv.DictReader(f))
    agree = [r for r in lab if r["map_label"]]
    print(f"map labels equal to the images' classes: "
          f"{sum(r['map_label'] == r['label'] for r in agree) / len(agree):.3f} of the labelled")

    # 2-3. Classifier and model from the map's labels.
    downlink("texture", "train", "--images", images, "--manifest", j("labelled.csv"),
             "--label-column", "map_label", "--segment-column", "site", "--preset", "seed",
             "--seed", "1", "--out", j("classifier.json"), quiet=True)
    downlink("fit", "--from-classifier", j("classifier.json"), "--labels", j("labelled.csv"),
             "--label-column", "map_label", "--segment-column", "site", "--out", j("model.toml"),
             quiet=True)

    # 4. The field protocol on the held-out traverse, without and with the map.
    common = ["evaluate-traverses", "--images", images, "--manifest", j("held.csv"),
              "--classifier", j("classifier.json"), "--model", j("model.toml"),
              "--segment-column", "site", "--window", "50", "--budget", "10",
              "--methods", "optimal,periodic", "--json"]
    print("\nheld-out windows of 50, 10 returned (state estimation: Viterbi accuracy):")
    print(f"{'map':<16} {'accuracy':>9} {'ER opt':>8} {'realised opt':>13} {'realised per':>13} {'bdry m opt':>11}")
    conditions = [("none", [])] + [(f"trust {w}", ["--map-trust", w]) for w in args.trusts.split(",")]
    for label, extra in conditions:
        flags = [] if not extra else ["--map", j("held.geojson"), "--position-sigma", str(SIGMA), *extra]
        s = json.loads(downlink(*common, *flags, "--out", j("eval-" + label.replace(" ", "-")), quiet=True))
        o, p = s["methods"]["optimal"], s["methods"]["periodic"]
        bm = o.get("boundary_distance_m")
        print(f"{label:<16} {s['viterbi_accuracy']:>9.4f} {o['expected_residual_entropy_bits']:>8.3f} "
              f"{o['realised_residual_entropy_bits']:>13.3f} {p['realised_residual_entropy_bits']:>13.3f} "
              f"{'-' if bm is None else format(bm, '.1f'):>11}")
        if "crossings" in s and label == "trust 0.25":
            offs = [c["estimate"]["offset_m"] for c in s["crossings"] if c["estimate"]["offset_m"] is not None]
            if offs:
                mean = sum(offs) / len(offs)
                print(f"{'':<16} {len(s['crossings'])} mapped crossings; the posterior places them "
                      f"{mean:+.1f} m from the map on average (the map is {args.offset:+g} m off)")

    # 5. The plan and its report on the first 160 held-out images.
    with open(j("held.csv")) as f:
        lines = f.readlines()
    with open(j("held160.csv"), "w") as f:
        f.writelines(lines[:161])
    downlink("run", "--images", images, "--manifest", j("held160.csv"),
             "--classifier", j("classifier.json"), "--model", j("model.toml"), "--budget", "10",
             "--map", j("held.geojson"), "--position-sigma", str(SIGMA), "--out", j("plan"),
             quiet=True)
    downlink("plot", j("plan/plan.json"), "--out", j("plot"), quiet=True)
    same = open(j("plan/report.html"), "rb").read() == open(j("plot/report.html"), "rb").read()
    print(f"\nrun --map on 160 held-out images: report.html redrawn from plan.json "
          f"{'byte for byte' if same else 'DIFFERENTLY'}")
    if args.figure:
        shutil.copyfile(j("plot/map.png"), args.figure)
        print(f"map panel: {os.path.relpath(args.figure, ROOT)}")
    if not args.work:
        shutil.rmtree(work)


if __name__ == "__main__":
    main()
