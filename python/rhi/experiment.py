"""Trials and sweeps of the robot experiment as pandas tables.

Thin layer over ``rhi.Lab`` (rhi_experiment::Lab): Rust runs the trials (in
parallel, without the GIL) and returns columns; this module only builds DataFrames.

A configuration is a dict nested like the project's TOML file, laid over a preset by
serde, so every default comes from Rust (see ``rhi.experiment_config``)::

    {"preset": "calibrated-cycle-mean",
     "estimator": {"b1": 20.0, ...}, "world": {...}, "learn": {...},
     "trial": {"duration_s": 12.0, "settle_s": 5.0, ...},
     "grid": {"distances_cm": [...], "modalities": [...], "seeds": 10, ...}}

Building a ``rhi.Lab`` learns g_v in the simulated world; the functions here keep
the labs of the last few configurations, or take one as ``lab=``.
"""

from __future__ import annotations

import json
import os
import warnings
from functools import lru_cache
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import pandas as pd

from . import _rhi, distributed
from ._checks import check_client
from ._rhi import DEFAULT_PRESET, Lab, load_study
from ._tables import steps_table, trial_table

__all__ = ["lab_for", "replicate", "run_trial", "steps_table", "sweep", "timecourse", "trial_table"]

Config = Optional[Mapping[str, Any]]
PathLike = Union[str, "os.PathLike[str]"]


@lru_cache(maxsize=4)
def _cached_lab(key: str, preset: str) -> Lab:
    lab = Lab(json.loads(key), preset=preset)
    # What building the world warned about (URDF substitutions), once per lab.
    for message in lab.warnings:
        warnings.warn(message, RuntimeWarning, stacklevel=3)
    return lab


def lab_for(config: Config = None, *, preset: str = DEFAULT_PRESET) -> Lab:
    """The ``rhi.Lab`` of ``config`` over ``preset``, built once per configuration
    (the last four are kept)."""
    try:
        key = json.dumps(dict(config or {}), sort_keys=True, default=_jsonable)
    except (ValueError, RecursionError):
        # A dict that contains itself or is nested too deep: Rust's bounded conversion
        # raises the ConfigError naming the path.
        _rhi.experiment_config(config, preset=preset)
        raise
    return _cached_lab(key, preset)


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    raise TypeError(f"cannot use a value of type {type(value).__name__} in a configuration")


def run_trial(
    distance_cm: float = 15.0,
    *,
    modality: str = "both",
    synchrony: str = "sync",
    variant: Optional[str] = None,
    side: str = "medial",
    seed: int = 1,
    config: Config = None,
    preset: str = DEFAULT_PRESET,
    mcap: Optional[PathLike] = None,
    lab: Optional[Lab] = None,
    live: bool = False,
    port: int = 8765,
    speed: float = 1.0,
    image_rate_hz: Optional[float] = None,
) -> Tuple[Dict[str, Any], pd.DataFrame]:
    """One trial: the belief starts off, settles with proprioception only, then the
    stimulation of the condition runs until the end of the trial.

    ``modality``: "proprioception", "visuotactile" or "both"; ``synchrony``: "sync" or
    "async" (or "synchronous"/"asynchronous"); ``variant``: "likelihood" or
    "gated_fusion" (default: the configuration's); ``side``: "medial" or "lateral".
    ``mcap``: also write the trial's MCAP log to this path (its path is then in the
    row's "log"). ``live``: serve that log live as it is written (the Foxglove WebSocket
    protocol on 127.0.0.1:``port``, paced at ``speed`` trial seconds per wall-clock
    second; needs ``mcap``); Ctrl-C (KeyboardInterrupt) stops it and closes the log.
    ``image_rate_hz``: the rate of the log's rendered head camera and scene, Hz of trial
    time (default 10; 0: none; a negative or non-finite rate is a ``ConfigError``).

    Returns (row, trace): the trial's row of the trial table as a dict, and its steps as
    a DataFrame (see ``steps_table``).
    """
    lab = lab if lab is not None else lab_for(config, preset=preset)
    row, steps = lab.run_trial(
        float(distance_cm),
        side=side,
        modality=modality,
        synchrony=synchrony,
        variant=variant,
        seed=int(seed),
        record=True,
        mcap=None if mcap is None else os.fspath(mcap),
        live=bool(live),
        port=int(port),
        speed=float(speed),
        image_rate_hz=None if image_rate_hz is None else float(image_rate_hz),
    )
    assert steps is not None
    return row, steps_table(steps)


Grid = Union[None, Mapping[str, Any], pd.DataFrame, str, "os.PathLike[str]"]


def sweep(
    grid: Grid = None,
    *,
    config: Config = None,
    preset: str = DEFAULT_PRESET,
    lab: Optional[Lab] = None,
    client: Any = None,
    chunk_trials: Optional[int] = None,
    retries: int = 2,
    progress: bool = True,
    id_columns: Optional[Sequence[str]] = None,
) -> pd.DataFrame:
    """Every condition of ``grid``, run in Rust; locally in parallel (rayon, without the
    GIL), or on a Dask cluster with ``client=``. Returns the trial table
    (``trial_table``), one row per condition in the grid's order.

    ``grid`` is one of:

    - a dict over the configuration's grid: "distances_cm", "sides", "modalities",
      "synchrony", "variants", "seeds", "first_seed", and estimator parameters to sweep,
      each with a list of values (``{"estimator.b1": [30, 64.5, 90], "seeds": 5}``; also
      ``"b1"`` or ``"params": {"b1": [...]}``). Sweepable: a1, b1, a2, b2, lambda; their
      values become columns of the table. Every combination is run;
    - a DataFrame of conditions, one row per trial: "distance_cm" and any of "side",
      "modality", "synchrony", "variant", "seed", and estimator-parameter columns
      (NaN = the configuration's value); columns named in ``id_columns`` (e.g. a
      ``participant``) are not conditions: they are carried through to the result,
      first, row for row;
    - the path of a study file (TOML, as ``rhi sweep --config FILE``), whose
      configuration and grid are used (``config`` must then be None), so the same file
      gives the same table from the command line and from here.

    ``client``: a ``dask.distributed.Client``. The conditions are run in chunks of about
    ``chunk_trials`` trials (default ``rhi.distributed.auto_chunk_trials``: four chunks
    per worker thread, 128 to 1024 trials each), one Dask task each, retried up to
    ``retries`` times; a chunk that keeps failing raises
    ``rhi.distributed.ChunkError`` naming its conditions. The result equals the local
    one row for row and bit for bit. ``progress``: a tqdm bar (if tqdm is installed) on
    a cluster. ``df.attrs`` holds ``trials_requested`` and ``trials_returned``.
    """
    ids = None
    if id_columns is not None:
        if not isinstance(grid, pd.DataFrame):
            raise TypeError("id_columns= goes with a DataFrame of conditions")
        names = [id_columns] if isinstance(id_columns, str) else list(id_columns)
        absent = [c for c in names if c not in grid.columns]
        if absent:
            raise KeyError(f"id_columns {absent} are not columns of the conditions: {list(grid.columns)}")
        ids = grid[names].reset_index(drop=True)
        grid = grid.drop(columns=names)
    table = _sweep(grid, config=config, preset=preset, lab=lab, client=client,
                   chunk_trials=chunk_trials, retries=retries, progress=progress)
    if ids is None:
        return table
    attrs = dict(table.attrs)
    out = pd.concat([ids, table.drop(columns=[c for c in ids.columns if c in table.columns])], axis=1)
    out.attrs.update(attrs)
    return out


def _sweep(
    grid: Grid,
    *,
    config: Config,
    preset: str,
    lab: Optional[Lab],
    client: Any,
    chunk_trials: Optional[int],
    retries: int,
    progress: bool,
) -> pd.DataFrame:
    check_client(client)
    if isinstance(grid, (str, os.PathLike)):
        if config is not None:
            raise TypeError("give either a study file as `grid` or `config`, not both")
        if lab is not None:
            raise TypeError("a study file builds its own lab: do not pass `lab`")
        study = load_study(os.fspath(grid), preset=preset)
        lab = lab_for(study, preset=preset)
        grid = None
    lab = lab if lab is not None else lab_for(config, preset=preset)
    rows = grid if isinstance(grid, pd.DataFrame) else None
    grid_dict = None if grid is None or rows is not None else dict(grid)
    if client is None:
        if rows is not None:
            table = trial_table(lab.run_conditions(_condition_columns(rows)))
        else:
            table = trial_table(lab.sweep(grid_dict))
        table.attrs.update(trials_requested=len(table), trials_returned=len(table))
        return table
    conditions = _condition_columns(rows) if rows is not None else lab.conditions(grid_dict)
    return distributed.sweep_on(
        client,
        lab,
        conditions,
        chunk_trials=chunk_trials,
        retries=retries,
        progress=progress,
    )


def _condition_columns(rows: pd.DataFrame) -> Dict[str, list]:
    return {str(k): rows[k].tolist() for k in rows.columns}


def replicate(
    *,
    seeds: Optional[int] = None,
    config: Config = None,
    preset: str = DEFAULT_PRESET,
    lab: Optional[Lab] = None,
) -> pd.DataFrame:
    """The robot replication (what ``rhi replicate`` runs): the configuration's grid
    (default: 7 distances × 3 modalities × sync/async) with ``seeds`` seeds per
    condition (default: the configuration's ``grid.seeds``). Returns the trial table."""
    grid = None if seeds is None else {"seeds": int(seeds)}
    return sweep(grid, config=config, preset=preset, lab=lab)


def timecourse(
    config: Config = None,
    *,
    preset: str = DEFAULT_PRESET,
    lab: Optional[Lab] = None,
    **options: Any,
) -> pd.DataFrame:
    """Drift against the length of the stimulation (what ``rhi timecourse`` runs;
    ``rhi_experiment::timecourse`` defines it): for every length of ``stimulation_s``
    (default 2 … 300 s), read-out of ``readouts`` (default ``end``, ``cycle_mean``,
    ``localisation``) and ``synchrony`` (default both), ``seeds`` trials (default 4) at
    ``distance_cm`` (default 15), each its own world (computed once where the worlds
    agree: a shorter trial's prefix, and under ``localisation`` the ticks before the
    stroking's stops part; every row is bit for bit its own trial's).

    Returns the per-trial DataFrame (``readout``, ``synchrony``, ``stimulation_s``,
    ``seed``, ``drift_cm``), with the summary (mean and SD per cell) in
    ``.attrs["summary"]``.
    """
    lab = lab if lab is not None else lab_for(config, preset=preset)
    rows, points = _rhi.timecourse(lab, options)
    trials = pd.DataFrame({k: np.asarray(v) for k, v in rows.items()})
    trials.attrs["summary"] = pd.DataFrame({k: np.asarray(v) for k, v in points.items()})
    return trials
