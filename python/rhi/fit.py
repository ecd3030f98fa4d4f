"""Per-participant fits of the model's estimator parameters to human drift.

:func:`fit_participants` fits, for each participant of a human data set, the named
estimator parameters (default b1) so that the robot's drift across distances matches
that participant's. The model runs in Rust (:meth:`rhi.Lab.run_conditions`); this module
only sets up the loss and calls scipy's optimisers, one participant per Dask task when a
client is given.

The loss of a parameter vector θ for participant p (cm²)::

    L_p(θ) = (1/D) Σ_d ( m(d; θ) − h_p(d) )²

over the participant's D distances d, where h_p(d) is the participant's mean drift at
distance d (cm; only the synchronous rows if the data have a ``synchrony`` column) and
m(d; θ) the robot's mean drift over ``seeds`` trials (seeds ``first_seed``, …) of the
condition modality ``both``, synchronous stroking, at distance d, with θ overriding the
lab's estimator. The seeds are fixed, so L_p is a deterministic function of θ and the fit
is reproducible. θ is searched in log space within ``bounds``: one parameter by a scan of
``scan_points`` values (one Rust sweep, all sharing the world streams) followed by
Brent's bounded method (``scipy.optimize.minimize_scalar``) between the scan's
neighbours of the best value; several parameters by Nelder–Mead with bounds, started
from the scan of the first parameter with the others at the lab's values.

Identifiability: drift rises with b1 at 10–20 cm and has a distance profile that
changes with b1, so b1 alone is recoverable from a participant's drift across distances
(tested). a1 and b1 trade off against each other (the pull is ≈ a1 · exp(−b1 r²)); fitting
both from one drift curve per participant is not claimed to recover both.
"""

from __future__ import annotations

import warnings
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np
import pandas as pd

from . import _rhi
from ._rhi import Lab, RhiError
from .experiment import Config, lab_for
from .stats.factors import normalise_synchrony
from .stats.hypothesis import IncompleteDataWarning

__all__ = ["DEFAULT_BOUNDS", "DRIFT_COLUMNS", "fit_participants", "participant_loss"]

#: The drift columns :func:`fit_participants` reads, first present wins (the unit in the
#: name; mm is converted to cm).
DRIFT_COLUMNS: Tuple[str, ...] = ("drift_cm", "proprioceptive_drift_cm", "proprioceptive_drift_mm")

#: Default search bounds of each fittable estimator parameter (SPEC.md §1 units): Rust's
#: parameter registry (``rhi_core::fe::Param``), the same the CLI and the sweeps use.
DEFAULT_BOUNDS: Dict[str, Tuple[float, float]] = {
    p["name"]: (float(p["low"]), float(p["high"])) for p in _rhi.parameters()
}


def _model_drift(
    lab: Lab,
    distances: np.ndarray,
    thetas: Sequence[Mapping[str, float]],
    seeds: Sequence[int],
    variant: Optional[str],
) -> np.ndarray:
    """Robot mean drift (cm) over ``seeds`` at every distance for every θ: (len(thetas), D).
    One Rust sweep: the world of each seed is simulated once for all of them."""
    d, k = len(distances), len(seeds)
    n = len(thetas) * d * k
    columns: Dict[str, list] = {
        "distance_cm": np.tile(np.repeat(distances, k), len(thetas)).tolist(),
        "modality": ["both"] * n,
        "synchrony": ["synchronous"] * n,
        "seed": np.tile(np.asarray(seeds, dtype=np.uint64), len(thetas) * d).tolist(),
    }
    if variant is not None:
        columns["variant"] = [variant] * n
    for name in thetas[0]:
        columns[name] = np.repeat([float(t[name]) for t in thetas], d * k).tolist()
    drift = np.asarray(lab.run_conditions(columns)["drift_cm"], dtype=float)
    return drift.reshape(len(thetas), d, k).mean(axis=2)


def _scalar(value: Any) -> float:
    """A parameter's value in the configuration: a variance vector is one value for all
    its components (``rhi_core::fe::Param``), read from the first."""
    return float(value[0]) if isinstance(value, (list, tuple)) else float(value)


def participant_loss(model_cm: np.ndarray, human_cm: np.ndarray) -> float:
    """The loss of the module's docstring: mean squared difference, cm²."""
    return float(np.mean((np.asarray(model_cm) - np.asarray(human_cm)) ** 2))


def _fit_one(lab: Lab, task: Mapping[str, Any]) -> Dict[str, Any]:
    """One participant (a Dask task: module-level so that it pickles by reference)."""
    from scipy import optimize

    names: List[str] = list(task["params"])
    bounds = np.log(np.asarray([task["bounds"][p] for p in names], dtype=float))
    distances = np.asarray(task["distances_cm"], dtype=float)
    human = np.asarray(task["drift_cm"], dtype=float)
    seeds = list(task["seeds"])
    variant = task["variant"]
    evaluations = 0

    def drift_at(log_thetas: np.ndarray) -> np.ndarray:
        nonlocal evaluations
        evaluations += len(log_thetas)
        thetas = [dict(zip(names, np.exp(t).tolist())) for t in log_thetas]
        return _model_drift(lab, distances, thetas, seeds, variant)

    def loss(log_theta: np.ndarray) -> float:
        t = np.clip(log_theta, bounds[:, 0], bounds[:, 1])
        return participant_loss(drift_at(t[None, :])[0], human)

    # The scan of the first parameter, the others at the lab's values (within bounds).
    scan = np.linspace(bounds[0, 0], bounds[0, 1], int(task["scan_points"]))
    start = np.log([float(task["start"][p]) for p in names[1:]]) if len(names) > 1 else []
    rest = np.clip(start, bounds[1:, 0], bounds[1:, 1])
    grid = np.column_stack([scan, np.tile(rest, (len(scan), 1))])
    scan_losses = [participant_loss(m, human) for m in drift_at(grid)]
    best = int(np.argmin(scan_losses))
    if len(names) == 1:
        lo = scan[max(best - 1, 0)]
        hi = scan[min(best + 1, len(scan) - 1)]
        result = optimize.minimize_scalar(
            lambda x: loss(np.array([x])),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": float(task["xatol"])},
        )
        log_theta = np.array([result.x])
        converged = bool(result.success)
    else:
        result = optimize.minimize(
            loss,
            grid[best],
            method="Nelder-Mead",
            bounds=list(map(tuple, bounds)),
            options={"xatol": float(task["xatol"]), "fatol": 1e-10, "maxfev": 400},
        )
        log_theta = np.asarray(result.x)
        converged = bool(result.success)
    model = drift_at(log_theta[None, :])[0]
    out: Dict[str, Any] = {"participant": task["participant"]}
    out.update(dict(zip(names, np.exp(log_theta).tolist())))
    out["loss_cm2"] = participant_loss(model, human)
    out["rmse_cm"] = float(np.sqrt(out["loss_cm2"]))
    out["converged"] = converged
    out["evaluations"] = evaluations
    out["at_bound"] = bool(
        np.any(np.isclose(log_theta, bounds[:, 0]) | np.isclose(log_theta, bounds[:, 1]))
    )
    for d, r in zip(distances, model - human):
        out[f"residual_cm_{d:g}"] = float(r)
    return out


def fit_participants(
    human_df: pd.DataFrame,
    *,
    params: Sequence[str] = ("b1",),
    bounds: Optional[Mapping[str, Tuple[float, float]]] = None,
    seeds: int = 4,
    first_seed: int = 1,
    variant: Optional[str] = None,
    config: Config = None,
    preset: str = "calibrated",
    lab: Optional[Lab] = None,
    client: Any = None,
    scan_points: int = 16,
    xatol: float = 1e-3,
    retries: int = 1,
) -> pd.DataFrame:
    """Fits ``params`` (estimator parameters of :data:`DEFAULT_BOUNDS`: a1, b1, a2, b2,
    lambda, sigma_x, sigma_p, sigma_v, sigma_vt) per participant to
    that participant's drift across distances, with the loss of the module's docstring.

    ``human_df``: long format, one row per trial or per participant × distance, with
    columns ``participant``, ``distance_cm``, the drift and optionally ``synchrony`` (then
    only the synchronous rows are used; "sync" and any case accepted, as everywhere in
    rhi). The drift is the first of ``drift_cm``, ``proprioceptive_drift_cm`` or
    ``proprioceptive_drift_mm`` (converted to cm) present, so the per-participant measures
    of :mod:`rhi.stats` go in as they are, e.g.
    ``fit_participants(rhi.stats.analyse_experiment(exp).exclusion.data)``. Missing
    values (outliers excluded by :func:`rhi.stats.exclude_outliers`) are dropped with an
    :class:`rhi.stats.IncompleteDataWarning` that names the participant and distance, and
    a participant left with fewer distances than the data set has is named in that
    warning too (a participant with none is left out). ``bounds``: search
    interval per parameter (default :data:`DEFAULT_BOUNDS`), positive. ``seeds``: model
    trials per distance (seeds ``first_seed`` …), fixed, so the fit is reproducible.
    ``config``/``preset``/``lab``: the model (trial length, the parameters not fitted).
    ``client``: a ``dask.distributed.Client``: one participant per task (retried up to
    ``retries`` times); locally the participants run one after another, each loss
    evaluation in parallel in Rust. ``scan_points``, ``xatol``: the optimiser (log space).

    Returns one row per participant (in order of first appearance): ``participant``, the
    fitted parameters, ``loss_cm2``, ``rmse_cm``, ``converged`` (the optimiser's success),
    ``evaluations`` (model evaluations), ``at_bound`` (a parameter ended on a bound), and
    ``residual_cm_<d>`` = model − human mean drift at each distance d, in distance order
    (NaN where the participant has no value there).
    """
    for column in ("participant", "distance_cm"):
        if column not in human_df.columns:
            raise KeyError(f"human_df needs a `{column}` column; it has {list(human_df.columns)}")
    drift_col = next((c for c in DRIFT_COLUMNS if c in human_df.columns), None)
    if drift_col is None:
        raise KeyError(
            f"human_df needs a drift column, one of {', '.join(DRIFT_COLUMNS)} (the unit in the "
            f"name: rhi.stats gives proprioceptive_drift_mm); it has {list(human_df.columns)}"
        )
    names = list(params)
    if not names:
        raise ValueError("params must name at least one estimator parameter")
    limits = dict(DEFAULT_BOUNDS)
    limits.update(bounds or {})
    for name in names:
        if name not in limits:
            raise ValueError(f"no bounds for parameter `{name}`; known: {sorted(limits)}")
        lo, hi = limits[name]
        if not (0 < lo < hi and np.isfinite(hi)):
            raise ValueError(f"bounds of `{name}` must satisfy 0 < low < high, got {(lo, hi)}")
    if seeds < 1:
        raise ValueError(f"seeds must be at least 1, got {seeds}")
    data = human_df
    if "synchrony" in data.columns:
        data = data[data["synchrony"].map(normalise_synchrony) == "synchronous"]
    drift = pd.to_numeric(data[drift_col], errors="coerce").astype(float)
    if drift_col.endswith("_mm"):
        drift = drift / 10.0
    if np.isinf(drift.to_numpy()).any():
        i = int(np.flatnonzero(np.isinf(drift.to_numpy()))[0])
        raise ValueError(f"human_df row {i + 1}: {drift_col} is not finite ({drift.iloc[i]})")
    data = data.assign(_drift_cm=drift)
    missing = data[data["_drift_cm"].isna()]
    all_distances = sorted(pd.unique(data["distance_cm"].astype(float)))
    lab = lab if lab is not None else lab_for(config, preset=preset)
    tasks = []
    notes = []
    if len(missing):
        cells = ", ".join(
            f"{p} at {float(d):g} cm" for p, d in zip(missing["participant"], missing["distance_cm"])
        )
        notes.append(f"{drift_col} missing (e.g. excluded) for {cells}: those cells are dropped")
    for participant, rows in data.groupby("participant", sort=False):
        means = rows.groupby("distance_cm", sort=True)["_drift_cm"].mean().dropna()
        if len(means) == 0:
            notes.append(f"participant {participant!r} has no drift left and is not fitted")
            continue
        if len(means) < len(all_distances):
            notes.append(
                f"participant {participant!r} is fitted on {len(means)} of {len(all_distances)} "
                f"distances ({', '.join(f'{float(d):g}' for d in means.index)} cm)"
            )
        tasks.append(
            {
                "participant": participant,
                "params": names,
                "bounds": {p: limits[p] for p in names},
                "distances_cm": means.index.to_numpy(dtype=float),
                "drift_cm": means.to_numpy(dtype=float),
                "seeds": list(range(first_seed, first_seed + seeds)),
                "variant": variant,
                "start": {p: _scalar(lab.config["estimator"][p]) for p in names},
                "scan_points": max(int(scan_points), 3),
                "xatol": xatol,
            }
        )
    if notes:
        warnings.warn("fit_participants: " + "; ".join(notes), IncompleteDataWarning, stacklevel=2)
    if client is None:
        results = [_fit_one(lab, t) for t in tasks]
    else:
        lab_future = client.scatter(lab, broadcast=True, hash=False)
        futures = [
            client.submit(_fit_one, lab_future, t, retries=retries, pure=False) for t in tasks
        ]
        results = []
        for task, future in zip(tasks, futures):
            try:
                results.append(future.result())
            except Exception as error:
                client.cancel(futures)
                raise RhiError(
                    f"fitting participant {task['participant']!r} failed {retries + 1} times: "
                    f"{type(error).__name__}: {error}"
                ) from error
    out = pd.DataFrame(results)
    # Residual columns in distance order, whichever participant came first.
    residuals = sorted(
        (c for c in out.columns if c.startswith("residual_cm_")),
        key=lambda c: float(c[len("residual_cm_"):]),
    )
    return out[[c for c in out.columns if not c.startswith("residual_cm_")] + residuals]
