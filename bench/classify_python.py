#!/usr/bin/env python3
"""Images per second of `downlink texture classify` against a Python pipeline of the same
computation, side by side in one run (see bench/README.md).

The Python pipeline does for each image what the built-in classifier does (textons + LBP +
co-occurrence, classifier.json): decode (Pillow), the bottom half of the rows, MR8 with
``scipy.signal.fftconvolve`` per filter of the reference bank (``bench/mr8_scipy.py``), the
nearest of the classifier's 64 textons by NumPy (``|x|^2 - 2 x.c + |c|^2``), the Hellinger
texton histogram, rotation-invariant uniform LBP at (8, 1), (16, 2), (24, 3)
(``skimage.feature.local_binary_pattern``), the co-occurrence properties at distances 1, 3, 5
(``graycomatrix``/``graycoprops``, 32 levels), the classifier's standardiser, then
``sklearn.svm.SVC.predict_proba``. The SVC has the classifier's kernel, C and gamma and is
fitted on its support vectors (labelled by the sign of their coefficients), so its prediction
costs what the classifier's does; its labels are reported beside downlink's, not required to
be equal.

Both sides classify the same ``--images`` files (the first N of the AI4Mars manifest) on 1 and 2
threads (downlink: ``RAYON_NUM_THREADS``) or worker processes (Python: ``multiprocessing``),
alternating, ``--rounds`` times; the medians are reported. A profile of one Python image's
stages is printed too.

Usage: python3 bench/classify_python.py --downlink target/release/downlink [--data DIR]
       [--images 200] [--rounds 3]
"""
import argparse
import csv
import json
import multiprocessing
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402
from skimage.feature import graycomatrix, graycoprops, local_binary_pattern  # noqa: E402
from sklearn.svm import SVC  # noqa: E402

# The advice against float input: the reference check (bench/descriptors_skimage.py) runs
# local_binary_pattern on the same float images.
warnings.filterwarnings("ignore", message="Applying `local_binary_pattern`")
# SVC(probability=True) is the pipeline's classifier; its deprecation notice is not a result.
warnings.filterwarnings("ignore", category=FutureWarning, module="sklearn")

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from mr8_scipy import load_bank, mr8_scipy  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLASSIFIER = os.path.join(ROOT, "crates/downlink-texture/models/ai4mars-navcam/classifier.json")
ANGLES = [0, np.pi / 4, np.pi / 2, 3 * np.pi / 4]
PROPS = ["contrast", "dissimilarity", "homogeneity", "energy", "correlation"]


class Pipeline:
    """The classifier's computation in NumPy, SciPy, scikit-image and scikit-learn."""

    def __init__(self, clf, bank):
        self.bank = bank
        self.centres = np.array(clf["textons"]["centres"], dtype=float).reshape(-1, 8)
        self.c2 = (self.centres ** 2).sum(axis=1)
        d = clf["descriptors"]
        self.scales = [(s["points"], s["radius"]) for s in d["params"]["lbp_scales"]]
        self.levels = d["params"]["glcm"]["levels"]
        self.distances = d["params"]["glcm"]["distances"]
        st = d["standardiser"]
        self.mean, self.sd = np.array(st["mean"]), np.array(st["sd"])
        self.block = np.concatenate([np.full(b, np.sqrt(b)) for b in st["blocks"]])
        svm = clf["svm"]
        sv = np.array(svm["support_vectors"])
        label = np.zeros(len(sv), dtype=int)
        for p in svm["pairs"]:
            for i, c in zip(p["support"], p["coef"]):
                label[i] = p["positive"] if c > 0 else p["negative"]
        prm = svm["params"]
        self.svc = SVC(C=prm["c"], kernel="rbf", gamma=prm["gamma"], probability=True,
                       random_state=0).fit(sv, label)
        self.classes = svm["classes"]

    def stages(self, path):
        """Each stage's output of one image, with its time."""
        t = [time.perf_counter()]
        g = np.asarray(Image.open(path).convert("L"), dtype=np.float64) / 255.0
        h = g.shape[0]
        fg = np.ascontiguousarray(g[h - max(1, round(0.5 * h)):])
        t.append(time.perf_counter())
        r = mr8_scipy(fg, self.bank).reshape(-1, 8)
        t.append(time.perf_counter())
        k = np.argmin(self.c2[None, :] - 2.0 * r @ self.centres.T, axis=1)
        hist = np.sqrt(np.bincount(k, minlength=len(self.centres)) / len(k))
        t.append(time.perf_counter())
        lbp = []
        for p, rad in self.scales:
            codes = local_binary_pattern(fg, p, rad, method="uniform")
            lbp.append(np.bincount(codes.astype(int).ravel(), minlength=p + 2) / codes.size)
        t.append(time.perf_counter())
        q = np.minimum(np.floor(np.clip(fg, 0, 1) * self.levels), self.levels - 1).astype(np.uint8)
        P = graycomatrix(q, self.distances, ANGLES, levels=self.levels, symmetric=True)
        glcm = np.stack([graycoprops(P, prop).mean(axis=1) for prop in PROPS], axis=1).ravel()
        t.append(time.perf_counter())
        x = np.concatenate([hist, *lbp, glcm])
        z = (x - self.mean) / (self.sd * self.block)
        proba = self.svc.predict_proba(z[None, :])[0]
        t.append(time.perf_counter())
        return self.classes[int(np.argmax(proba))], np.diff(t)

    def classify(self, path):
        return self.stages(path)[0]


_PIPE = None


def _init(clf, bank):
    global _PIPE
    _PIPE = Pipeline(clf, bank)


def _one(path):
    return _PIPE.classify(path)


def python_run(clf, bank, paths, processes):
    t0 = time.perf_counter()
    with multiprocessing.Pool(processes, initializer=_init, initargs=(clf, bank)) as pool:
        t1 = time.perf_counter()
        labels = pool.map(_one, paths, chunksize=8)
    return time.perf_counter() - t1, t1 - t0, labels


def downlink_run(binary, images, manifest, threads, out):
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    t0 = time.perf_counter()
    subprocess.run([binary, "texture", "classify", "--images", images, "--manifest", manifest,
                    "--label-column", "none", "--out", out], check=True, env=env,
                   stdout=subprocess.DEVNULL)
    dt = time.perf_counter() - t0
    with open(out) as fh:
        return dt, [r["predicted"] for r in csv.DictReader(fh)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--downlink", required=True)
    ap.add_argument("--data", default=os.environ.get("DOWNLINK_DATA",
                                                     os.path.join(ROOT, "..", "shared", "data")))
    ap.add_argument("--images", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    folder = os.path.join(a.data, "ai4mars")
    with open(os.path.join(folder, "manifest.csv")) as fh:
        rows = list(csv.DictReader(fh))[: a.images]
    paths = [os.path.join(folder, "images", r["file"]) for r in rows]
    work = tempfile.mkdtemp()
    manifest = os.path.join(work, "manifest.csv")
    with open(manifest, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["file"])
        w.writerows([r["file"]] for r in rows)
    clf = json.load(open(CLASSIFIER))
    bank = load_bank(a.data)
    pipe = Pipeline(clf, bank)
    times = [pipe.stages(paths[i % len(paths)])[1] for i in range(20)]
    med = np.median(np.array(times), axis=0) * 1e3
    names = ["decode+crop", "MR8 (fftconvolve x38)", "textons+histogram", "LBP x3", "GLCM", "SVC"]
    print("Python, one image, one process, median of 20 (ms): "
          + ", ".join(f"{n} {v:.2f}" for n, v in zip(names, med)) + f"; total {med.sum():.1f}")
    res = {}
    for _ in range(a.rounds):
        for n in (1, 2):
            dt, dl = downlink_run(a.downlink, os.path.join(folder, "images"), manifest, n,
                                  os.path.join(work, "pred.csv"))
            res.setdefault(("downlink", n), []).append(dt)
            pt, start, py = python_run(clf, bank, paths, n)
            res.setdefault(("python", n), []).append(pt)
    agree = sum(x == y for x, y in zip(dl, py)) / len(dl)
    print(f"{len(paths)} images, median of {a.rounds} alternating rounds "
          f"(Python: workers started before the clock, {start:.2f} s)")
    for n in (1, 2):
        d = statistics.median(res[("downlink", n)])
        p = statistics.median(res[("python", n)])
        print(f"  {n} thread(s)/process(es): downlink {len(paths) / d:.1f} images/s "
              f"({d:.2f} s, whole command), Python {len(paths) / p:.1f} images/s ({p:.2f} s): "
              f"{p / d:.1f}x")
    print(f"  labels equal on {agree:.1%} of the images (the SVC is refitted, see the docs)")


if __name__ == "__main__":
    main()
