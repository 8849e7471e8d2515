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
Times are medians over ``--repeats`` runs, on one thread (the BLAS/FFT thread pools are
limited to 1 through the environment before NumPy is imported).
"""
import argparse
import math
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


def median_time(fn, repeats):
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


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
        t = median_time(fn, args.repeats)
        print(f"{name:24s} {size}: {t * 1e3:8.2f} ms/image  {1 / t:8.1f} images/s "
              f"(median of {args.repeats}, 1 thread)")


if __name__ == "__main__":
    main()
