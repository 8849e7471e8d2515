#!/usr/bin/env python3
"""Check the LBP and GLCM texture descriptors of ``downlink-texture`` against scikit-image.

What is compared, on the very same ``float64`` grey levels (the bottom half of each image, as
the classifier sees it, written by the Rust example ``descriptor_dump``):

* LBP codes: ``lbp::codes`` against ``skimage.feature.local_binary_pattern(g, P, R,
  method="uniform")`` at (P, R) = (8, 1), (16, 2), (24, 3), (4, 1), (12, 1.5); exact equality
  of every pixel at every scale.
* Quantisation: ``glcm::quantise`` against ``np.minimum(np.floor(g * L), L - 1)`` (32 levels);
  exact.
* GLCM counts: ``glcm::cooccurrence`` against ``skimage.feature.graycomatrix(q, [1, 3, 5],
  [0, pi/4, pi/2, 3 pi/4], levels=32, symmetric=True, normed=False)``, with ``q`` quantised
  here; exact equality of every cell.
* GLCM properties: ``glcm::properties`` against ``skimage.feature.graycoprops`` of the same
  matrices (contrast, dissimilarity, homogeneity, energy, correlation), each averaged over the
  four angles; within 1e-12 relative (``|a - b| <= 1e-12 max(|a|, |b|)``).

The images: the first ``--count`` (40) files, in sorted order of their names, of
``$DOWNLINK_DATA/ai4mars/images`` (``--data`` or ``$DOWNLINK_DATA``, default ``../shared/data``
beside the checkout), and ``--synthetic`` (20) random images from the example's
``--synthetic`` mode (seeded; noise, few grey levels so that ties are common, 8-bit-like
levels, flat images, blocks with exact 0 and 1, sizes down to one pixel). When the data folder
is absent the real images are skipped, which is said plainly, and the synthetic images are
still checked.

Run from anywhere in the checkout (it builds the example with cargo, honouring
``$CARGO_TARGET_DIR``), with NumPy and scikit-image installed::

    python3 bench/descriptors_skimage.py [--data DIR] [--count 40] [--synthetic 20]

The reference is scikit-image, whose version is printed at run time. One summary line is
printed per check (images, values compared, mismatches); the exit status is 1 on any mismatch,
0 otherwise.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np
import skimage
from skimage.feature import graycomatrix, graycoprops, local_binary_pattern

ROOT = Path(__file__).resolve().parents[1]
ANGLES = [0, np.pi / 4, np.pi / 2, 3 * np.pi / 4]
PROPS = ["contrast", "dissimilarity", "homogeneity", "energy", "correlation"]
RTOL = 1e-12


def run_dump(out, args):
    cmd = ["cargo", "run", "--release", "-q", "-p", "downlink-texture", "--example",
           "descriptor_dump", "--", "--out", str(out)] + args
    subprocess.run(cmd, cwd=ROOT, check=True)


def load(out, name):
    meta = json.loads((out / f"{name}.json").read_text())
    w, h = meta["width"], meta["height"]
    raw = lambda suffix, dtype: np.fromfile(out / f"{name}.{suffix}", dtype=dtype)
    grey = raw("grey.f64le", "<f8").reshape(h, w)
    return meta, grey, raw


class Check:
    def __init__(self, name, unit):
        self.name, self.unit = name, unit
        self.images, self.compared, self.mismatches, self.first = 0, 0, 0, None
        self.worst = 0.0

    def add(self, image, compared, mismatches, where=""):
        self.images += 1
        self.compared += compared
        self.mismatches += mismatches
        if mismatches and self.first is None:
            self.first = f"{image}{where}"

    def line(self):
        s = (f"{self.name}: {self.images} images, {self.compared} {self.unit} compared, "
             f"{self.mismatches} mismatches")
        if self.name.startswith("glcm props"):
            s += f" (largest relative difference {self.worst:.2e})"
        if self.first:
            s += f"; first in {self.first}"
        return s


def check_image(out, name, checks):
    meta, g, raw = load(out, name)
    lbp, quant, counts, props = checks
    compared, bad, where = 0, 0, ""
    for scale in meta["lbp"]:
        p, r = scale["points"], scale["radius"]
        mine = np.fromfile(out / scale["file"], dtype=np.uint8).reshape(g.shape)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the advice against float input
            ref = local_binary_pattern(g, p, r, method="uniform")
        wrong = int(np.count_nonzero(ref != mine.astype(np.float64)))
        if wrong and not bad:
            where = f" (P={p}, R={r})"
        compared, bad = compared + g.size, bad + wrong
    lbp.add(name, compared, bad, where)

    levels, distances = meta["glcm"]["levels"], meta["glcm"]["distances"]
    q = np.minimum(np.floor(np.clip(g, 0.0, 1.0) * levels), levels - 1).astype(np.uint8)
    mine_q = raw("quant.u8", np.uint8).reshape(g.shape)
    quant.add(name, g.size, int(np.count_nonzero(q != mine_q)))

    P = graycomatrix(q, distances, ANGLES, levels=levels, symmetric=True, normed=False)
    # Rust: distance by distance, then angle by angle, each levels x levels row-major.
    ref_counts = np.transpose(P, (2, 3, 0, 1))
    mine_c = raw("glcm.u32le", "<u4").reshape(ref_counts.shape)
    counts.add(name, mine_c.size, int(np.count_nonzero(ref_counts != mine_c)))

    ref_p = np.stack([graycoprops(P, prop).mean(axis=1) for prop in PROPS], axis=1).ravel()
    mine_p = raw("props.f64le", "<f8")
    scale_p = np.maximum(np.abs(ref_p), np.abs(mine_p))
    diff = np.abs(ref_p - mine_p)
    rel = np.divide(diff, scale_p, out=np.zeros_like(diff), where=scale_p > 0)
    finite = np.isfinite(mine_p).all() and mine_p.shape == ref_p.shape
    props.worst = max(props.worst, float(rel.max(initial=0.0)))
    props.add(name, ref_p.size, int(np.count_nonzero(rel > RTOL)) + (0 if finite else 1))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default=os.environ.get("DOWNLINK_DATA",
                                                     str(ROOT.parent / "shared" / "data")))
    ap.add_argument("--count", type=int, default=40)
    ap.add_argument("--synthetic", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--keep", help="write the dumps here instead of a temporary folder")
    a = ap.parse_args()

    print(f"reference: scikit-image {skimage.__version__}, numpy {np.__version__}")
    images_dir = Path(a.data) / "ai4mars" / "images"
    paths = []
    if images_dir.is_dir():
        paths = sorted(p for p in images_dir.iterdir() if p.is_file())[: a.count]
    else:
        print(f"skipped: real images: no folder {images_dir} (set --data or $DOWNLINK_DATA)")

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(a.keep) if a.keep else Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        names = []
        if a.synthetic > 0:
            run_dump(out, ["--synthetic", str(a.synthetic), "--seed", str(a.seed)])
            names += [f"synthetic_{k:03d}" for k in range(a.synthetic)]
        if paths:
            run_dump(out, [str(p) for p in paths])
            names += [p.stem for p in paths]
        checks = (Check("lbp codes", "pixels x scales"), Check("quantise", "pixels"),
                  Check("glcm counts", "matrix cells"), Check("glcm props", "values"))
        for name in names:
            check_image(out, name, checks)

    print(f"images: {len(paths)} real ({images_dir}), {a.synthetic} synthetic (seed {a.seed})")
    for c in checks:
        print(c.line())
    bad = sum(c.mismatches for c in checks)
    print("FAIL" if bad else "OK")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
