"""Helpers of bench/novelty_eval.sh: manifests with foreign frames inserted, and scores.

  insert TEST.csv OUT.csv SEED EXCLUDE FOREIGN.csv [REPEATS]
                                                     windows of 48 consecutive known-class images
                                                     with 2 FOREIGN rows at seeded random places,
                                                     REPEATS (default 1) draws of every window
  novelty PRED.csv UNSEEN                            share of novelty percentiles above 95
  score MANIFEST.csv EVAL_DIR TAG UNSEEN             per method: windows with UNSEEN returned,
                                                     UNSEEN images returned, realised entropy
  alarms MANIFEST.csv EVAL_DIR UNSEEN                model-fit alarm rates on windows with and
                                                     without UNSEEN
"""
import csv
import random
import sys


def insert(test, out, seed, exclude, foreign_csv, repeats=1):
    rows = list(csv.DictReader(open(test)))
    header = list(rows[0].keys())
    foreign = list(csv.DictReader(open(foreign_csv)))
    rng = random.Random(int(seed))
    # The known-class images in traverse order (a window may span two sites).
    rs = [r for r in rows if r["label"] not in (exclude, "big_rock")]
    out_rows = []
    for rep in range(int(repeats)):
        for w, i in enumerate(range(0, len(rs) - 47, 48)):
            win = [dict(r) for r in rs[i:i + 48]]
            for f in rng.sample(foreign, 2):
                win.insert(rng.randint(0, len(win)), {k: f.get(k, "") for k in header})
            for r in win:
                r["site"] = f"d{rep}w{w}"
            out_rows += win
    with open(out, "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=header)
        wr.writeheader()
        wr.writerows(out_rows)


def novelty(pred, unseen):
    by = {}
    for r in csv.DictReader(open(pred)):
        by.setdefault(r["label"] == unseen, []).append(float(r["novelty"]))
    for k, name in ((False, "known classes"), (True, unseen)):
        v = by.get(k, [])
        if v:
            share = sum(x > 95 for x in v) / len(v)
            print(f"  novelty percentile > 95: {name:14s} {share:6.3f} of {len(v)} images")


def score(manifest, folder, tag, unseen):
    labels = [r["label"] for r in csv.DictReader(open(manifest))]
    res = {}
    for r in csv.DictReader(open(f"{folder}/windows.csv")):
        first = int(r["first_row"])
        sel = {int(x) for x in r["selected"].split()}
        n = first + 50
        target = {i for i in range(first, min(n, len(labels))) if labels[i] == unseen}
        a = res.setdefault(r["method"], [0, 0, 0, 0, 0.0, 0])
        if target:
            a[0] += bool(sel & target)
            a[1] += 1
        a[2] += len(sel & target)
        a[3] += len(target)
        a[4] += float(r["realised_residual_entropy_bits"])
        a[5] += 1
    for m, a in res.items():
        print(f"  {tag:14s} {m:10s} windows with it returned {a[0]:3d}/{a[1]:3d}  "
              f"images returned {a[2]:3d}/{a[3]:3d} = {a[2] / max(a[3], 1):.3f}  "
              f"realised entropy {a[4] / a[5]:.3f} bits over {a[5]} windows")


def alarms(manifest, folder, unseen):
    """Model-fit alarm rates (summary.json's model_fit) on windows with and without UNSEEN."""
    import json
    labels = [r["label"] for r in csv.DictReader(open(manifest))]
    fit = json.load(open(f"{folder}/summary.json"))["model_fit"]
    firsts = sorted({int(r["first_row"]) for r in csv.DictReader(open(f"{folder}/windows.csv"))})
    outside = set(fit["outside"])
    tally = {True: [0, 0], False: [0, 0]}
    for k, first in enumerate(firsts):
        has = unseen in labels[first:first + 50]
        tally[has][0] += k in outside
        tally[has][1] += 1
    for has, name in ((True, "with"), (False, "without")):
        a, n = tally[has]
        rate = f"{a / n:.3f}" if n else "-"
        print(f"  model-fit alarms ({fit['method']}, alpha {fit['alpha']}) on windows {name} "
              f"{unseen}: {a}/{n} = {rate}")


if __name__ == "__main__":
    commands = {"insert": insert, "novelty": novelty, "score": score, "alarms": alarms}
    commands[sys.argv[1]](*sys.argv[2:])
