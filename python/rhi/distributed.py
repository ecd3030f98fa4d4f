"""Sweeps on a Dask cluster (``dask.distributed``): chunks of conditions, one task each.

:func:`rhi.sweep` with ``client=`` lands here. The grid's conditions are split into
chunks of about ``chunk_trials`` trials, keeping the conditions that share a seed and a
synchrony together (Rust simulates the world once per seed and synchrony and replays it,
``rhi_experiment::sweep``); each chunk is one Dask task that calls the Rust sweep
(:meth:`rhi.Lab.run_conditions`, rayon inside the worker, GIL released). The lab is
shipped to the workers once (``client.scatter``): it pickles as its configuration and
g_v's training set, and a worker refits g_v to the same data, so every worker runs the
same g_v, bit for bit, without sampling the world again. Every trial's row equals what
:meth:`rhi.Lab.run_trial` gives for its condition alone, so the gathered table equals
the local sweep row for row and bit for bit.

A chunk that fails is retried by Dask (``retries=``); one that fails on every attempt
raises :class:`ChunkError` naming its conditions. The table's ``attrs`` say how many
trials were asked for and how many came back (``trials_requested``,
``trials_returned``; also ``chunks`` and the ``worker_pids`` that ran them); a
difference raises :class:`IncompleteSweepError`.

Dask is optional (``pip install 'dask[distributed]'``): this module imports it only when a
client is used.
"""

from __future__ import annotations

import os
import uuid
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np
import pandas as pd

from . import _rhi
from ._rhi import Lab, RhiError
from ._tables import trial_table

__all__ = [
    "ChunkError",
    "IncompleteSweepError",
    "auto_chunk_trials",
    "plan_chunks",
    "run_chunk",
    "sweep_on",
]

#: The fewest trials per chunk :func:`rhi.sweep` plans on a cluster by default (the
#: project's benches of sweeps on Dask: a chunk costs Dask ≈ 10 ms, its round trip's
#: batching; a 12 s trial ≈ 0.5 ms of one core, its share of its world included, so 128
#: trials, ≈ 64 ms, keep Dask's part near 15 %).
DEFAULT_CHUNK_TRIALS = 128

#: The most trials per chunk the default plans (≈ 0.5 s of 12 s trials: a failed chunk's
#: retry and the progress bar's steps stay short).
MAX_AUTO_CHUNK_TRIALS = 1024


def auto_chunk_trials(trials: int, threads: int) -> int:
    """The default chunk size for ``trials`` trials on ``threads`` worker threads: four
    chunks per thread (so the load balances), within [:data:`DEFAULT_CHUNK_TRIALS`,
    :data:`MAX_AUTO_CHUNK_TRIALS`] (so Dask's cost per chunk stays small)."""
    per_thread = -(-int(trials) // (4 * max(int(threads), 1)))
    return min(max(per_thread, DEFAULT_CHUNK_TRIALS), MAX_AUTO_CHUNK_TRIALS)


# For the test suite only: "INDEX:once:MARKER_PATH" or "INDEX:always", comma-separated,
# makes chunk INDEX raise on its first attempt (until MARKER_PATH exists) or on every
# attempt. Read on the client when the chunks are planned; never set it otherwise.
_FAULTS_ENV = "RHI_TEST_CHUNK_FAULTS"

Columns = Dict[str, Any]


class ChunkError(RhiError):
    """A chunk of a distributed sweep failed on every attempt. ``chunk`` is its index,
    ``conditions`` its conditions (a DataFrame), ``attempts`` how often it ran; the
    message names the conditions and the last error (also ``__cause__``)."""

    def __init__(self, message: str, *, chunk: int, conditions: pd.DataFrame, attempts: int):
        super().__init__(message)
        self.chunk = chunk
        self.conditions = conditions
        self.attempts = attempts


class IncompleteSweepError(RhiError):
    """Fewer (or more) trials came back from the cluster than were asked for."""


def plan_chunks(conditions: Mapping[str, Sequence[Any]], chunk_trials: int) -> List[np.ndarray]:
    """Row indices of each chunk (Rust's ``rhi_experiment::plan_chunks``): the conditions
    grouped by (seed, synchrony) in order of first appearance, groups packed into chunks
    of about ``chunk_trials`` trials (a group larger than that is cut into pieces, each of
    which simulates its world once more). ``chunk_trials`` < 1 raises
    :class:`rhi.ConfigError` (a ValueError)."""
    seeds = [int(s) for s in np.asarray(conditions["seed"]).tolist()]
    synchrony = [str(s) for s in np.asarray(conditions["synchrony"]).tolist()]
    return list(_rhi.plan_chunks(seeds, synchrony, int(chunk_trials)))


def _take(columns: Mapping[str, np.ndarray], rows: np.ndarray) -> Columns:
    return {k: v[rows].tolist() for k, v in columns.items()}


def _inject(fault: Optional[Tuple[str, Optional[str]]]) -> None:
    # The test hook of _FAULTS_ENV, run on the worker.
    if fault is None:
        return
    mode, marker = fault
    if mode == "always":
        raise RuntimeError("injected failure (RHI_TEST_CHUNK_FAULTS, always)")
    if marker is not None and not os.path.exists(marker):
        with open(marker, "x", encoding="utf-8") as f:
            f.write(f"failed once in process {os.getpid()}\n")
        raise RuntimeError("injected failure (RHI_TEST_CHUNK_FAULTS, first attempt)")


def run_chunk(lab: Lab, spec: Mapping[str, Any]) -> Dict[str, Any]:
    """One task: runs the chunk's conditions (``spec["conditions"]``, columns) through the
    Rust sweep and returns ``{"index", "rows", "columns", "pid"}``. Module-level so that
    Dask can pickle it by reference."""
    _inject(spec.get("fault"))
    columns = lab.run_conditions(dict(spec["conditions"]))
    return {"index": spec["index"], "rows": spec["rows"], "columns": columns, "pid": os.getpid()}


def _faults() -> Dict[int, Tuple[str, Optional[str]]]:
    out: Dict[int, Tuple[str, Optional[str]]] = {}
    for item in filter(None, os.environ.get(_FAULTS_ENV, "").split(",")):
        parts = item.split(":", 2)
        out[int(parts[0])] = (parts[1], parts[2] if len(parts) > 2 else None)
    return out


def describe_conditions(table: pd.DataFrame, limit: int = 20) -> str:
    """The conditions of a table in words, one per line (at most ``limit``)."""
    lines = [
        ", ".join(f"{k} {v}" for k, v in row.items() if not (isinstance(v, float) and np.isnan(v)))
        for row in table.head(limit).to_dict("records")
    ]
    if len(table) > limit:
        lines.append(f"… and {len(table) - limit} more")
    return "\n  ".join(lines)


def _progress_bar(total: int, enabled: bool) -> Any:
    if not enabled:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # tqdm is optional: no bar without it.
        return None
    return tqdm(total=total, unit="trial", desc="rhi sweep")


def sweep_on(
    client: Any,
    lab: Lab,
    conditions: Mapping[str, Sequence[Any]],
    *,
    chunk_trials: Optional[int] = None,
    retries: int = 2,
    progress: bool = True,
) -> pd.DataFrame:
    """Runs ``conditions`` (columns, as :meth:`rhi.Lab.conditions` returns them) on the
    Dask ``client`` in chunks of about ``chunk_trials`` trials (None:
    :func:`auto_chunk_trials` over the client's worker threads) and gathers the trial
    table in the order of ``conditions`` (see the module's docstring). Raises
    :class:`ChunkError` for a chunk that failed ``retries + 1`` times,
    :class:`IncompleteSweepError` if trials are missing."""
    from distributed import as_completed

    n = len(np.asarray(conditions["distance_cm"]))
    if chunk_trials is None:
        nthreads = getattr(client, "nthreads", None)
        threads = sum(nthreads().values()) if callable(nthreads) else 1
        chunk_trials = auto_chunk_trials(n, threads)
    chunks = plan_chunks(conditions, chunk_trials)
    columns = {k: np.asarray(v) for k, v in conditions.items()}
    faults = _faults()
    token = uuid.uuid4().hex[:12]
    lab_future = client.scatter(lab, broadcast=True, hash=False)
    futures = []
    specs = {}
    for i, rows in enumerate(chunks):
        spec = {
            "index": i,
            "rows": rows,
            "conditions": _take(columns, rows),
            "fault": faults.get(i),
        }
        specs[i] = spec
        futures.append(
            client.submit(
                run_chunk, lab_future, spec, key=f"rhi-chunk-{token}-{i}", retries=retries, pure=False
            )
        )
    bar = _progress_bar(n, progress)
    parts: List[pd.DataFrame] = []
    pids = set()
    try:
        for future in as_completed(futures):
            if future.status == "error":
                index = futures.index(future)
                spec = specs[index]
                table = pd.DataFrame(spec["conditions"])
                error = future.exception()
                client.cancel(futures)
                raise ChunkError(
                    f"chunk {index} of {len(chunks)} ({len(table)} trials) failed "
                    f"{retries + 1} times; last error: {type(error).__name__}: {error}; "
                    f"its conditions:\n  {describe_conditions(table)}",
                    chunk=index,
                    conditions=table,
                    attempts=retries + 1,
                ) from error
            result = future.result()
            pids.add(int(result["pid"]))
            part = trial_table(result["columns"])
            part.index = pd.Index(result["rows"])
            parts.append(part)
            if bar is not None:
                bar.update(len(part))
    finally:
        if bar is not None:
            bar.close()
    if parts:
        table = pd.concat(parts).sort_index()
    else:
        table = trial_table(lab.run_conditions({"distance_cm": []}))
    returned = len(table)
    if returned != n or not np.array_equal(table.index.to_numpy(), np.arange(n)):
        raise IncompleteSweepError(f"asked for {n} trials, {returned} came back from the cluster")
    table = table.reset_index(drop=True)
    table.attrs.update(
        trials_requested=n,
        trials_returned=returned,
        chunks=len(chunks),
        worker_pids=sorted(pids),
    )
    return table
