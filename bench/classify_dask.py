#!/usr/bin/env python3
"""Images per second of `downlink.dask.classify_archive` on a LocalCluster of 1 and 2 worker
processes, beside `downlink texture classify` on 1 and 2 threads, in one run (see
bench/README.md).

Both classify the same ``--images`` files (the first N of the AI4Mars manifest) with the built-in
classifier. Each worker is one process with one thread, and the library inside it one thread
(``RAYON_NUM_THREADS=1``), so 2 workers use the 2 cores as the command's 2 threads do. The
cluster is started and warmed up (the classifier scattered, a first block classified) before the
clock: what is timed is ``classify_archive(paths, blocksize=B).compute()`` (``B`` = N / (4 x
workers), so every worker has several tasks). The command is timed whole (start-up included).
Rounds alternate between the sides; the medians are reported, with the peak resident memory of
the worker processes, and the frame's labels are checked against the command's.

Usage: python3 bench/classify_dask.py --downlink target/release/downlink [--data DIR]
       [--images 200] [--rounds 3]
"""
import argparse
import csv
import logging
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

os.environ["RAYON_NUM_THREADS"] = "1"  # inherited by the worker processes

import downlink  # noqa: E402
import downlink.dask as ddl  # noqa: E402
from distributed import Client, LocalCluster  # noqa: E402


def cli_seconds(binary, images, manifest, out, threads):
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    start = time.perf_counter()
    subprocess.run([binary, "texture", "classify", "--images", images, "--manifest", manifest,
                    "--out", out], check=True, env=env, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def dask_seconds(client, paths, workers):
    blocksize = max(1, len(paths) // (4 * workers))
    start = time.perf_counter()
    frame = ddl.classify_archive(paths, blocksize=blocksize).compute()
    return time.perf_counter() - start, frame


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--downlink", default="target/release/downlink")
    ap.add_argument("--data", default=os.environ.get("DOWNLINK_DATA", "../shared/data"))
    ap.add_argument("--images", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    folder = os.path.join(args.data, "ai4mars")
    with open(os.path.join(folder, "manifest.csv"), newline="") as f:
        files = [r["file"] for r in csv.DictReader(f)][: args.images]
    images = os.path.join(folder, "images")
    paths = [os.path.join(images, f) for f in files]
    print(f"downlink {downlink.__version__}; {len(paths)} images of DATA/ai4mars/images")
    with tempfile.TemporaryDirectory() as tmp:
        manifest = os.path.join(tmp, "manifest.csv")
        with open(manifest, "w") as f:
            f.write("file\n" + "".join(p + "\n" for p in files))
        out = os.path.join(tmp, "pred.csv")
        results = {}
        for workers in (1, 2):
            with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                              dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
                    Client(cluster) as client:
                ddl.classify_archive(paths[:4], blocksize=2).compute()  # warm up
                cli, dsk = [], []
                for _ in range(args.rounds):
                    cli.append(cli_seconds(args.downlink, images, manifest, out, workers))
                    seconds, frame = dask_seconds(client, paths, workers)
                    dsk.append(seconds)
                with open(out, newline="") as f:
                    theirs = [r["predicted"] for r in csv.DictReader(f)]
                same = list(frame["predicted"]) == theirs
                # Peak resident memory of each worker process (Linux: kB).
                usage = client.run(resource.getrusage, resource.RUSAGE_SELF)
                peak = max(u.ru_maxrss for u in usage.values()) / 1024
                results[workers] = (statistics.median(dsk), statistics.median(cli), same, peak)
        print(f"median of {args.rounds} alternating rounds (the cluster started and warmed up "
              "before the clock)")
        for workers, (d, c, same, peak) in results.items():
            n = len(paths)
            print(f"  {workers} worker(s) / thread(s): downlink.dask {n / d:.1f} images/s "
                  f"({d:.2f} s), texture classify {n / c:.1f} images/s ({c:.2f} s, whole "
                  f"command); labels {'equal' if same else 'DIFFERENT'}; peak resident memory "
                  f"per worker {peak:.0f} MB")
        if not all(r[2] for r in results.values()):
            sys.exit(1)


if __name__ == "__main__":
    main()
