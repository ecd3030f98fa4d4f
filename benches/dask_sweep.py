"""Throughput of a sweep on a 2-worker Dask LocalCluster against the local rayon run on the
same grid, side by side, and Dask's overhead per chunk (benches/README.md, "Sweeps on
Dask").

    .venv/bin/python benches/dask_sweep.py [--seeds 8] [--duration-s 12]

Needs the extension built with ``maturin develop --release`` (a debug build measures the
debug build) and ``dask[distributed]`` (``pip install rhi[dask]``).

1. Local: ``rhi.sweep(grid)`` — Rust, rayon over every core, GIL released; and the same
   in a child process with ``RAYON_NUM_THREADS=1`` (in-process, single thread: the
   baseline the cluster's speed-up is stated against).
2. Cluster: ``LocalCluster(n_workers=2, threads_per_worker=1, processes=True)``, each
   worker's rayon pool set to one thread (``RAYON_NUM_THREADS=1``, so 2 cores run 2
   threads, as locally), at several chunk sizes; the workers are warmed up first (rhi
   imported, the lab unpickled) and the cluster's start-up is reported apart.
   Every cluster table is checked equal to the local one, bit for bit.
3. Overhead per chunk: the round trip of a one-trial chunk of a 1-step trial
   (submit → result, sequentially), minus that chunk's compute time measured in Rust.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import pandas as pd


def _nothing(lab, spec) -> int:
    return 0


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--duration-s", type=float, default=12.0)
    parser.add_argument(
        "--chunks", default="auto,21,42,84,168", help="chunk sizes, trials (auto: the default)"
    )
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--single", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()

    import rhi
    from rhi import distributed as rd

    config = {"trial": {"duration_s": args.duration_s}}
    grid = {
        "modalities": ["both"],
        "synchrony": ["synchronous", "asynchronous"],
        "seeds": args.seeds,
        "b1": [30.0, 64.520132, 120.0],
    }  # 7 distances × 2 × 3 × seeds; groups (seed, synchrony) of 21 trials
    lab = rhi.Lab(config)
    n = len(lab.conditions(grid)["seed"])

    def best(f):
        times = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            out = f()
            times.append(time.perf_counter() - t)
        return min(times), out

    local_s, local = best(lambda: rhi.sweep(grid, lab=lab))
    if args.single:  # the child: one rayon thread, the same grid; prints its time
        local.to_pickle(os.environ["RHI_BENCH_TABLE"])
        print(local_s)
        return
    print(f"grid: {n} trials of {args.duration_s} s; load average {os.getloadavg()[0]:.1f}")
    print(f"local rayon ({os.cpu_count()} threads): {local_s:.2f} s, {n / local_s:.0f} trials/s")
    with tempfile.TemporaryDirectory() as folder:
        table = os.path.join(folder, "single.pkl")
        child = subprocess.run(
            [sys.executable, __file__, "--single", *sys.argv[1:]],
            env={**os.environ, "RAYON_NUM_THREADS": "1", "RHI_BENCH_TABLE": table},
            capture_output=True,
            text=True,
            check=True,
        )
        single_s = float(child.stdout.split()[-1])
        pd.testing.assert_frame_equal(local, pd.read_pickle(table), check_exact=True)
    print(
        f"in-process, one thread: {single_s:.2f} s, {n / single_s:.0f} trials/s "
        f"(rayon on {os.cpu_count()} threads: {single_s / local_s:.2f}× it)"
    )

    os.environ["RAYON_NUM_THREADS"] = "1"  # for the worker processes spawned below
    from distributed import Client, LocalCluster

    t = time.perf_counter()
    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    client = Client(cluster)
    startup_s = time.perf_counter() - t
    rhi.sweep({**grid, "seeds": 1}, lab=lab, client=client, progress=False)  # warm up
    print(f"LocalCluster start-up: {startup_s:.2f} s")
    rows = []
    for size in [None if c == "auto" else int(c) for c in args.chunks.split(",")]:
        s, remote = best(
            lambda: rhi.sweep(grid, lab=lab, client=client, chunk_trials=size, progress=False)
        )
        size = size or f"auto={rd.auto_chunk_trials(n, 2)}"
        pd.testing.assert_frame_equal(local, remote, check_exact=True)
        chunks = remote.attrs["chunks"]
        rows.append((size, chunks, s))
        print(
            f"cluster, chunk {size:>4} trials ({chunks:3d} chunks): {s:.2f} s, "
            f"{n / s:.0f} trials/s, {local_s / s:.2f}× local rayon, "
            f"{single_s / s:.2f}× in-process single-thread"
        )

    # Overhead per chunk: sequential round trips of a 1-trial, 1-step chunk.
    tiny = rhi.Lab({"trial": {"duration_s": 0.05, "settle_s": 0.0}})
    spec = {"index": 0, "rows": np.array([0]), "conditions": {"distance_cm": [15.0]}}
    tiny_future = client.scatter(tiny, broadcast=True, hash=False)
    compute = min(tiny.time_trial(15.0, repeats=20) for _ in range(3))
    trips = []
    for _ in range(60):
        t = time.perf_counter()
        client.submit(rd.run_chunk, tiny_future, spec, pure=False).result()
        trips.append(time.perf_counter() - t)
    trip = float(np.median(trips[10:]))
    # Dask's own floor: the round trip of a task that does nothing with the same arguments.
    floor = []
    for _ in range(60):
        t = time.perf_counter()
        client.submit(_nothing, tiny_future, spec, pure=False).result()
        floor.append(time.perf_counter() - t)
    floor_trip = float(np.median(floor[10:]))
    print(
        f"overhead per chunk: {1e3 * (trip - compute):.1f} ms "
        f"(round trip {1e3 * trip:.1f} ms median, chunk compute {1e3 * compute:.2f} ms; "
        f"a task that does nothing: {1e3 * floor_trip:.1f} ms)"
    )
    client.close()
    cluster.close()


if __name__ == "__main__":
    main()
