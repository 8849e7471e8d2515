"""Shared helpers of the downlink Python tests: random models and a brute-force oracle."""

import itertools
import os
import pathlib
import shutil
import struct
import zlib

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def data_folder():
    """$DOWNLINK_DATA/ai4mars, or a skip saying what is missing."""
    root = os.environ.get("DOWNLINK_DATA")
    if not root:
        pytest.skip("needs DOWNLINK_DATA (the shared data folder holding ai4mars/): not set")
    folder = pathlib.Path(root) / "ai4mars"
    if not (folder / "manifest.csv").is_file():
        pytest.skip(f"needs {folder}/manifest.csv (DOWNLINK_DATA is not the shared data folder)")
    return folder


def random_stochastic(rng, rows, cols, floor=0.05):
    """A random row-stochastic matrix with every entry at least `floor / cols`-ish."""
    m = rng.random((rows, cols)) + floor
    return m / m.sum(axis=1, keepdims=True)


def random_model(rng, d, m=None):
    """(initial, transition, emission) of a random model with d states and m symbols."""
    m = d if m is None else m
    pi = rng.random(d) + 0.05
    return pi / pi.sum(), random_stochastic(rng, d, d), random_stochastic(rng, d, m)


def likelihoods(pi, a, lik, known=None):
    """P(x, evidence) for every label sequence x (enumerated), as (sequences, probabilities)."""
    t_len, d = lik.shape
    lik = lik.copy()
    if known is not None:
        for t, k in enumerate(known):
            if k >= 0:
                mask = np.zeros(d)
                mask[k] = 1.0
                lik[t] *= mask
    xs = np.array(list(itertools.product(range(d), repeat=t_len)), dtype=np.int64)
    p = pi[xs[:, 0]] * lik[0, xs[:, 0]]
    for t in range(1, t_len):
        p = p * a[xs[:, t - 1], xs[:, t]] * lik[t, xs[:, t]]
    return xs, p


def brute_er(xs, p, subset, d):
    """ER(subset) in bits by enumeration: sum over x_S of P(x_S) sum_{t not in S} H(X_t | x_S)."""
    p = p / p.sum()
    t_len = xs.shape[1]
    subset = sorted(subset)
    if subset:
        key = np.zeros(len(xs), dtype=np.int64)
        for s in subset:
            key = key * d + xs[:, s]
    else:
        key = np.zeros(len(xs), dtype=np.int64)
    n_keys = int(key.max()) + 1
    pk = np.zeros(n_keys)
    np.add.at(pk, key, p)
    total = 0.0
    for t in range(t_len):
        if t in subset:
            continue
        joint = np.zeros((n_keys, d))
        np.add.at(joint, (key, xs[:, t]), p)
        cond = np.divide(joint, pk[:, None], out=np.zeros_like(joint), where=pk[:, None] > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            terms = np.where(joint > 0, joint * np.log2(cond), 0.0)
        total -= terms.sum()
    return total


def brute_optimum(xs, p, d, t_len, k=None, costs=None, cost_budget=None, must=(), must_not=(),
                  known=None):
    """The smallest ER over every feasible subset (count budget k, or costs within budget)."""
    known = [-1] * t_len if known is None else list(known)
    cands = [t for t in range(t_len) if known[t] < 0 and t not in must_not]
    best = np.inf
    sizes = [k] if k is not None else range(len(cands) + 1)
    for size in sizes:
        for sub in itertools.combinations(cands, size):
            if not set(must) <= set(sub):
                continue
            if costs is not None and sum(costs[t] for t in sub) > cost_budget:
                continue
            best = min(best, brute_er(xs, p, sub, d))
    return best


@pytest.fixture
def rng():
    """A seeded generator (the same numbers on every run)."""
    return np.random.default_rng(20081)


def cli_path():
    """The `downlink` binary: $DOWNLINK_BIN, target/release/downlink of the checkout, or PATH."""
    env = os.environ.get("DOWNLINK_BIN")
    if env:
        return env
    local = ROOT / "target" / "release" / "downlink"
    if local.is_file():
        return str(local)
    return shutil.which("downlink")


@pytest.fixture
def cli():
    """Path of the CLI binary; the test is skipped when it is absent."""
    path = cli_path()
    if path is None:
        pytest.skip("the downlink binary is absent (build it with cargo build --release, or set "
                    "DOWNLINK_BIN)")
    return path


def png(path, pixels):
    """Writes an 8-bit PNG: grey for an (h, w) array, RGB for (h, w, 3) (no dependency beyond
    zlib)."""
    h, w = pixels.shape[:2]
    colour = 2 if pixels.ndim == 3 else 0
    raw = b"".join(b"\x00" + pixels[r].astype(np.uint8).tobytes() for r in range(h))

    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    ihdr = struct.pack(">IIBBBBB", w, h, 8, colour, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw))
                     + chunk(b"IEND", b""))
