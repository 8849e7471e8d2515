#!/usr/bin/env python3
"""Time MR8 responses in NumPy/SciPy on a 256x128 image, for comparison with the Rust
`downlink::texture::Mr8` (see bench/README.md for the commands and the figures).

Two Python versions are timed:

* ``scipy``: what a straightforward port does: ``scipy.signal.fftconvolve(img, f, mode='same')``
  for each of the 38 filters (each call transforms the image and the filter again), then the
  MR8 maxima and the Weber normalisation.
* ``numpy-cached``: a tuned baseline with the same algorithm as the Rust code: the image is
  extended by 24 pixels of symmetric reflection, its ``rfft2`` is computed once, the 38 filter
  spectra are precomputed at the padded size (``scipy.fft.next_fast_len``), and each response
  is one ``irfft2``.

The bank is read from the reference file ``mr8/rfs_49x49x38.f64le`` (``--data`` or
``$DOWNLINK_DATA``, default ``../shared/data`` beside the checkout) when present, else built
here the way ``makeRFSfilters.m`` builds it (the two are compared when both exist).
Single-image times are medians (and minima) over ``--repeats`` runs, on one thread (the
BLAS/FFT thread pools are limited to 1 through the environment before NumPy is imported).
Batch throughput runs ``--batch`` images through a ``multiprocessing`` pool of 1 and 2
worker processes (``--processes``), median of ``--batch-repeats`` runs.

With ``--downlink PATH`` (the ``downlink`` binary) the two sides are also timed side by side in
``--rounds`` alternating rounds (10 by default): each round times ``scipy fftconvolve x38`` 5 times and then runs
``target/release/examples/bench --case mr8 --runs 21 --json`` (one 256x128 image, one thread, plans built
first), so that both see the same load; the ratio of the medians is printed, and the
spread of the ratio measured within each round.
"""
import json
import subprocess
import argparse
import math
import multiprocessing
import os
import statistics
import sys
import time

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import numpy as np  # noqa: E402
import scipy  # noqa: E402
import scipy.fft  # noqa: E402
import scipy.signal  # noqa: E402

SUP = 49
H = 24


def gauss1d(sigma, x, order):
    variance = sigma * sigma
    denom = 2 * variance
    g = np.exp(-x * x / denom) / math.sqrt(math.pi * denom)
    if order == 1:
        return -g * (x / variance)
    if order == 2:
        return g * ((x * x - variance) / (variance * variance))
    return g


def normalise(f):
    f = f - f.mean()
    return f / np.abs(f).sum()


def make_rfs():
    """The RFS bank of makeRFSfilters.m, (38, 49, 49), row 0 = y = +24, column 0 = x = -24."""
    x, y = np.meshgrid(np.arange(-H, H + 1), np.arange(H, -H - 1, -1))
    x, y = x.astype(float), y.astype(float)
    bank = np.zeros((38, SUP, SUP))
    count = 0
    for sy in (1, 2, 4):
        for k in range(6):
            angle = math.pi * k / 6
            c, s = math.cos(angle), math.sin(angle)
            u, v = c * x - s * y, s * x + c * y
            bank[count] = normalise(gauss1d(3 * sy, u, 0) * gauss1d(sy, v, 1))
            bank[count + 18] = normalise(gauss1d(3 * sy, u, 0) * gauss1d(sy, v, 2))
            count += 1
    r2 = x * x + y * y
    std2 = 100.0
    g = np.exp(-r2 / (2 * std2))
    g[g < np.finfo(float).eps * g.max()] = 0
    g /= g.sum()
    h1 = g * (r2 - 2 * std2) / (std2 * std2)
    log = h1 - h1.sum() / h1.size
    bank[36] = normalise(g)
    bank[37] = normalise(log)
    return bank


def load_bank(data):
    built = make_rfs()
    path = os.path.join(data, "mr8", "rfs_49x49x38.f64le") if data else None
    if path and os.path.exists(path):
        ref = np.fromfile(path, dtype="<f8").reshape(38, SUP, SUP)
        print(f"bank: {path} (max |python - file| = {np.abs(ref - built).max():.2e})")
        return ref
    print("bank: built in Python (reference file not found; set --data or DOWNLINK_DATA)")
    return built


def mr8_from(responses):
    """(38, h, w) raw responses -> (h, w, 8) MR8, Weber-normalised."""
    r = np.abs(responses[:36]).reshape(2, 3, 6, *responses.shape[1:]).max(axis=2)
    f = np.concatenate([r.reshape(6, *responses.shape[1:]), responses[36:]], axis=0)
    f = np.moveaxis(f, 0, -1)
    L = np.sqrt((f * f).sum(axis=-1, keepdims=True))
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(L > 0, np.log1p(L / 0.03) / L, 0.0)
    return f * k


def normalised(img):
    return (img - img.mean()) / img.std()


def mr8_scipy(img, bank):
    x = normalised(img)
    resp = np.stack([scipy.signal.fftconvolve(x, f, mode="same") for f in bank])
    return mr8_from(resp)


class CachedNumpy:
    """Symmetric extension, one rfft2 per image, precomputed filter spectra, one irfft2 each."""

    def __init__(self, bank, h, w):
        self.h, self.w = h, w
        self.ph = scipy.fft.next_fast_len(h + 2 * H, real=True)
        self.pw = scipy.fft.next_fast_len(w + 2 * H, real=True)
        self.spectra = scipy.fft.rfft2(bank, s=(self.ph, self.pw))

    def __call__(self, img):
        x = np.pad(normalised(img), H, mode="symmetric")
        X = scipy.fft.rfft2(x, s=(self.ph, self.pw))
        full = scipy.fft.irfft2(X[None] * self.spectra, s=(self.ph, self.pw))
        resp = full[:, 2 * H:2 * H + self.h, 2 * H:2 * H + self.w]
        return mr8_from(resp)


def times_of(fn, repeats):
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times)


_WORKER = {}


def _init_worker(bank, h, w):
    _WORKER["bank"] = bank


def _scipy_one(img):
    return mr8_scipy(img, _WORKER["bank"]).shape


def batch_throughput(bank, imgs, processes, repeats):
    """Images per second of mr8_scipy over imgs on a pool of worker processes."""
    h, w = imgs[0].shape
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(processes, initializer=_init_worker, initargs=(bank, h, w)) as pool:
        pool.map(_scipy_one, imgs[:processes])  # warm-up
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            pool.map(_scipy_one, imgs, chunksize=1)
            times.append(time.perf_counter() - t0)
    return len(imgs) / statistics.median(times), len(imgs) / min(times)


def main():
    default_data = os.environ.get(
        "DOWNLINK_DATA",
        os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data"),
    )
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=default_data, help="shared data folder (holds mr8/)")
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--height", type=int, default=128)
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--processes", default="1,2", help="comma-separated pool sizes")
    ap.add_argument("--batch-repeats", type=int, default=3)
    ap.add_argument("--bench", help="the benchmark harness (target/release/examples/bench, from "
                    "`cargo build --release -p downlink --example bench`): also time its mr8 case, "
                    "alternating")
    ap.add_argument("--rounds", type=int, default=10, help="alternating rounds with --bench")
    args = ap.parse_args()

    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, scipy {scipy.__version__}")
    bank = load_bank(args.data)
    rng = np.random.default_rng(1)
    img = rng.random((args.height, args.width))
    cached = CachedNumpy(bank, args.height, args.width)

    # The two versions differ only at the borders (zero padding in 'same' vs reflection).
    a, b = mr8_scipy(img, bank), cached(img)
    inner = (slice(H, -H), slice(H, -H))
    print(f"agreement away from the borders: max |scipy - cached| = "
          f"{np.abs(a[inner] - b[inner]).max():.2e}")

    size = f"{args.width}x{args.height}"
    for name, fn in [("scipy fftconvolve x38", lambda: mr8_scipy(img, bank)),
                     ("numpy cached spectra", lambda: cached(img))]:
        t, best = times_of(fn, args.repeats)
        print(f"{name:24s} {size}: {t * 1e3:8.2f} ms/image  {1 / t:8.1f} images/s "
              f"(median of {args.repeats}, 1 thread; best {best * 1e3:.2f} ms)")

    if args.bench:
        if (args.width, args.height) != (256, 128):
            sys.exit("--bench compares the 256x128 case of the benchmark harness (`examples/bench.rs`) only")
        scipy_times, rust_medians, round_ratios = [], [], []
        for _ in range(args.rounds):
            mr8_scipy(img, bank)  # warm-up after the other side ran
            this_round = []
            for _ in range(5):
                t0 = time.perf_counter()
                mr8_scipy(img, bank)
                this_round.append(time.perf_counter() - t0)
            scipy_times.extend(this_round)
            out = subprocess.run(
                [args.bench, "--case", "mr8", "--runs", "21", "--json"],
                capture_output=True, text=True, check=True,
            )
            rust_medians.append(json.loads(out.stdout)[0]["median_seconds"])
            round_ratios.append(statistics.median(this_round) / rust_medians[-1])
        ts, tr = statistics.median(scipy_times), statistics.median(rust_medians)
        print(f"side by side, {args.rounds} alternating rounds: scipy fftconvolve x38 median "
              f"{ts * 1e3:.2f} ms ({len(scipy_times)} calls, best {min(scipy_times) * 1e3:.2f}); "
              f"harness mr8 median of round medians {tr * 1e3:.2f} ms "
              f"(best round {min(rust_medians) * 1e3:.2f}); ratio {ts / tr:.1f}x")
        print(f"ratio within each round (scipy median of 5 / downlink median of 21): min "
              f"{min(round_ratios):.1f}x, median {statistics.median(round_ratios):.1f}x, max "
              f"{max(round_ratios):.1f}x")

    imgs = [rng.random((args.height, args.width)) for _ in range(args.batch)]
    for p in [int(p) for p in args.processes.split(",") if p]:
        med, best = batch_throughput(bank, imgs, p, args.batch_repeats)
        print(f"scipy fftconvolve x38    batch of {args.batch}, {p} process(es): {med:8.1f} "
              f"images/s (median of {args.batch_repeats}; best {best:.1f})")


if __name__ == "__main__":
    main()
