"""Seconds per participant of `rhi.fit_participants` (b1 and a1, 4 seeds, the 6 human
distances) after one warm-up fit, on one Lab: with the stream cache every loss
evaluation after the first reuses the lab's world streams.

    .venv/bin/python benches/fit_participants.py --participants 4

Run it with two builds side by side (e.g. a venv of the previous commit) to get the ratio.
Instructions of the fits, which a loaded machine does not move: the same under
`PYTHONHASHSEED=0 RAYON_NUM_THREADS=1 valgrind --tool=cachegrind --cache-sim=no`, minus
the same with `--participants 0`.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd

import rhi


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--participants", type=int, default=4)
    p.add_argument("--params", default="b1,a1")
    args = p.parse_args()
    lab = rhi.Lab()
    distances = [15.0, 20.0, 25.0, 30.0, 35.0, 40.0]
    rng = np.random.default_rng(0)
    rows = []
    for k in range(args.participants + 1):
        for d in distances:
            rows.append({"participant": f"p{k}", "distance_cm": d, "drift_cm": float(rng.normal(1.0, 0.3))})
    human = pd.DataFrame(rows)
    params = tuple(args.params.split(","))
    t0 = time.perf_counter()
    rhi.fit_participants(human[human.participant == "p0"], params=params, lab=lab)
    warm = time.perf_counter() - t0
    t0 = time.perf_counter()
    rest = human[human.participant != "p0"]
    fits = rhi.fit_participants(rest, params=params, lab=lab) if len(rest) else None
    total = time.perf_counter() - t0
    if fits is None:
        # --participants 0: the process without the timed fits (what an instruction count
        # of the fits subtracts).
        print(f"warm-up fit: {warm:.2f} s; no participants")
        return
    print(f"warm-up fit: {warm:.2f} s; {args.participants} participants: {total:.2f} s "
          f"({total / args.participants:.2f} s each, {int(fits['evaluations'].sum())} model evaluations)")
    cache = getattr(lab, "stream_cache", None)
    if cache is not None:
        print(f"stream cache: {cache}")


if __name__ == "__main__":
    main()
