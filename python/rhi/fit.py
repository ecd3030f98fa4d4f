"""Per-participant fits of the model's estimator parameters to human drift, and their
predictions.

``fit_participants`` fits, for each participant of a human data set, the named
estimator parameters (default b1) so that the robot's drift across the participant's
conditions matches that participant's. It returns a ``ParticipantFits`` (a
DataFrame, one row per participant) whose ``ParticipantFits.predict`` runs the
model with each participant's parameters in any condition: other distances,
asynchronous stroking, another modality. The model runs in Rust
(``rhi.Lab.run_conditions``, the engine of ``rhi.sweep``); this module only
sets up the loss, calls scipy's optimisers (one participant per Dask task when a client
is given) and tabulates.

The loss of a parameter vector θ for participant p (cm²)::

    L_p(θ) = (1/C) Σ_c ( m(c; θ) − h_p(c) )²

over the participant's C conditions c (distances, and synchrony levels when
``synchrony=`` names several), where h_p(c) is the participant's mean drift in that
condition (cm) and m(c; θ) the robot's mean drift over ``seeds`` trials (seeds
``first_seed``, …) of modality ``both`` in that condition, read with the chosen
read-out, with θ overriding the lab's estimator. The seeds are fixed, so L_p is a
deterministic function of θ and the fit is reproducible. θ is searched in log space
within ``bounds``: one parameter by a scan of ``scan_points`` values (one Rust sweep)
followed by Brent's bounded method (``scipy.optimize.minimize_scalar``) between the
scan's neighbours of the best value; several parameters by Nelder–Mead with bounds,
started from the scan of the first parameter with the others at the lab's values.

Identifiability: drift rises with b1 at 10–20 cm and has a distance profile that
changes with b1, so b1 alone is recoverable from a participant's drift across distances
(tested). a1 and b1 trade off against each other (the pull is ≈ a1 · exp(−b1 r²)): a
fit of both from one drift curve per participant often stops on that ridge without
converging, which the result reports per participant.
"""

from __future__ import annotations

import itertools
import warnings
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import pandas as pd

from . import _rhi
from ._checks import check_client
from ._rhi import DEFAULT_PRESET, Lab, RhiError
from .experiment import Config, lab_for
from .stats.factors import normalise_synchrony
from .stats.hypothesis import IncompleteDataWarning

__all__ = [
    "DEFAULT_BOUNDS",
    "DRIFT_COLUMNS",
    "FitWarning",
    "ParticipantFits",
    "at_bound",
    "fit_participants",
    "participant_loss",
]

#: The drift columns ``fit_participants`` reads, first present wins (the unit in the
#: name; mm is converted to cm).
DRIFT_COLUMNS: Tuple[str, ...] = ("drift_cm", "proprioceptive_drift_cm", "proprioceptive_drift_mm")

#: Default search bounds of each fittable estimator parameter, in the parameter's own
#: unit: Rust's parameter registry, the same the CLI and the sweeps use.
DEFAULT_BOUNDS: Dict[str, Tuple[float, float]] = {
    p["name"]: (float(p["low"]), float(p["high"])) for p in _rhi.parameters()
}


class FitWarning(UserWarning):
    """Some participants' fits are poor, did not converge or ended on a bound; the
    message names them."""


def _model_drift(
    lab: Lab,
    conditions: Sequence[Tuple[float, str]],
    thetas: Sequence[Mapping[str, float]],
    seeds: Sequence[int],
    variant: Optional[str],
) -> np.ndarray:
    """Robot mean drift (cm) over ``seeds`` in every (distance, synchrony) condition for
    every θ: (len(thetas), C). One Rust run: the world of each seed is simulated once
    for all of them."""
    c, k = len(conditions), len(seeds)
    n = len(thetas) * c * k
    distance = [d for d, _ in conditions]
    synchrony = [s for _, s in conditions]
    columns: Dict[str, list] = {
        "distance_cm": np.tile(np.repeat(distance, k), len(thetas)).tolist(),
        "modality": ["both"] * n,
        "synchrony": np.tile(np.repeat(synchrony, k), len(thetas)).tolist(),
        "seed": np.tile(np.asarray(seeds, dtype=np.uint64), len(thetas) * c).tolist(),
    }
    if variant is not None:
        columns["variant"] = [variant] * n
    for name in thetas[0]:
        columns[name] = np.repeat([float(t[name]) for t in thetas], c * k).tolist()
    drift = np.asarray(lab.run_conditions(columns)["drift_cm"], dtype=float)
    return drift.reshape(len(thetas), c, k).mean(axis=2)


def _scalar(value: Any) -> float:
    """A parameter's value in the configuration: a variance vector is one value for all
    its components (Rust's parameter registry), read from the first."""
    return float(value[0]) if isinstance(value, (list, tuple)) else float(value)


def participant_loss(model_cm: np.ndarray, human_cm: np.ndarray) -> float:
    """The loss of the module's docstring: mean squared difference, cm²."""
    return float(np.mean((np.asarray(model_cm) - np.asarray(human_cm)) ** 2))


def at_bound(
    values: Sequence[float], bounds: Sequence[Tuple[float, float]], xatol: float
) -> List[str]:
    """Which fitted values ended on a bound of their search.

    Parameters
    ----------
    values : sequence of float
        The fitted values, one per parameter.
    bounds : sequence of (float, float)
        Each parameter's search interval.
    xatol : float
        The search's tolerance in log space, i.e. a relative tolerance: a value within
        a factor exp(xatol) of a bound is on it (the optimiser cannot tell it apart).

    Returns
    -------
    list of str
        ``"low"`` or ``"high"`` per parameter on a bound, ``""`` for the others.
    """
    out = []
    for v, (lo, hi) in zip(values, bounds):
        lv = np.log(float(v))
        if abs(lv - np.log(lo)) <= xatol:
            out.append("low")
        elif abs(lv - np.log(hi)) <= xatol:
            out.append("high")
        else:
            out.append("")
    return out


def _fit_one(lab: Lab, task: Mapping[str, Any]) -> Dict[str, Any]:
    """One participant (a Dask task: module-level so that it pickles by reference)."""
    from scipy import optimize

    names: List[str] = list(task["params"])
    bounds = np.log(np.asarray([task["bounds"][p] for p in names], dtype=float))
    conditions = [(float(d), str(s)) for d, s in task["conditions"]]
    human = np.asarray(task["drift_cm"], dtype=float)
    seeds = list(task["seeds"])
    variant = task["variant"]
    evaluations = 0

    def drift_at(log_thetas: np.ndarray) -> np.ndarray:
        nonlocal evaluations
        evaluations += len(log_thetas)
        thetas = [dict(zip(names, np.exp(t).tolist())) for t in log_thetas]
        return _model_drift(lab, conditions, thetas, seeds, variant)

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
    else:
        result = optimize.minimize(
            loss,
            grid[best],
            method="Nelder-Mead",
            bounds=list(map(tuple, bounds)),
            options={"xatol": float(task["xatol"]), "fatol": 1e-10, "maxfev": int(task["max_evaluations"])},
        )
        log_theta = np.clip(np.asarray(result.x), bounds[:, 0], bounds[:, 1])
    model = drift_at(log_theta[None, :])[0]
    theta = np.exp(log_theta)
    out: Dict[str, Any] = {"participant": task["participant"]}
    out.update(dict(zip(names, theta.tolist())))
    loss_cm2 = participant_loss(model, human)
    out["loss_cm2"] = loss_cm2
    out["rmse_cm"] = float(np.sqrt(loss_cm2))
    # Goodness of fit: against predicting no drift at all, and against the
    # participant's own mean (R²; needs two conditions that differ).
    mean_square = float(np.mean(human**2))
    out["rms_drift_cm"] = float(np.sqrt(mean_square))
    out["fraction_explained"] = 1.0 - loss_cm2 / mean_square if mean_square > 0 else float("nan")
    ss_tot = float(np.sum((human - human.mean()) ** 2))
    out["r2"] = 1.0 - float(np.sum((model - human) ** 2)) / ss_tot if len(human) > 1 and ss_tot > 0 else float("nan")
    out["n_conditions"] = len(conditions)
    out["converged"] = bool(result.success)
    out["optimizer_message"] = str(getattr(result, "message", ""))
    out["iterations"] = int(getattr(result, "nit", 0) or 0)
    out["evaluations"] = evaluations
    which = at_bound(theta, [task["bounds"][p] for p in names], float(task["xatol"]))
    out["at_bound"] = any(which)
    out["bound"] = ", ".join(f"{p} at {w} bound {task['bounds'][p][0 if w == 'low' else 1]:g}"
                             for p, w in zip(names, which) if w)
    for (d, s), r in zip(conditions, model - human):
        out[_residual_name(d, s, task["by_synchrony"])] = float(r)
    return out


def _residual_name(distance_cm: float, synchrony: str, by_synchrony: bool) -> str:
    base = f"residual_cm_{distance_cm:g}"
    return f"{base}_{synchrony}" if by_synchrony else base


def _readout(name: Optional[str]) -> Optional[str]:
    if name is None:
        return None
    value = str(name).strip().lower().replace("-", "_")
    known = ("end", "cycle_mean", "localisation")
    if value not in known:
        raise ValueError(f"readout={name!r} is not a read-out; one of end, cycle-mean, localisation")
    return value


class ParticipantFits(pd.DataFrame):
    """The result of ``fit_participants``: a DataFrame, one row per participant, that
    also predicts.

    Columns: ``participant``, the fitted parameters, ``readout`` (how the model's drift
    was read), ``loss_cm2``, ``rmse_cm``, ``rms_drift_cm`` (the participant's RMS drift:
    the RMSE of predicting no drift), ``fraction_explained`` (1 − loss / mean square
    drift: the share of the drift the model reproduces), ``r2`` (against the
    participant's mean over conditions), ``poor_fit``, ``n_conditions``, ``converged``
    (the optimiser's success), ``optimizer_message``, ``iterations``, ``evaluations``
    (model evaluations), ``at_bound`` and ``bound`` (which parameter ended on which
    bound, within the search's relative tolerance), and ``residual_cm_<d>`` (model −
    human mean drift at each distance d, in distance order; with several synchrony
    levels ``residual_cm_<d>_<synchrony>``; NaN where the participant has no value).
    """

    _metadata = ["fit_info"]

    @property
    def _constructor(self):
        return ParticipantFits

    def predict(
        self,
        conditions: Union[pd.DataFrame, Mapping[str, Any], None] = None,
        *,
        seeds: Optional[int] = None,
        first_seed: Optional[int] = None,
    ) -> pd.DataFrame:
        """The model's drift with each participant's fitted parameters, in any condition.

        Parameters
        ----------
        conditions : pandas.DataFrame or mapping, optional
            The conditions: a DataFrame with one row per condition, or a mapping of
            lists whose every combination is run (``{"distance_cm": [10, 15, 30],
            "synchrony": ["synchronous", "asynchronous"]}``). Columns: ``distance_cm``
            (required) and any of ``synchrony`` (default synchronous; sync/async
            accepted), ``modality`` (default both), ``side``, ``variant`` (default the
            fit's). Default: the conditions the participants were fitted on.
        seeds : int, optional
            Model trials per condition (default the fit's, on the fit's seeds).
        first_seed : int, optional
            The first seed (default the fit's).

        Returns
        -------
        pandas.DataFrame
            One row per participant and condition: ``participant``, the condition
            columns, the participant's parameters, ``readout``,
            ``predicted_drift_cm`` (mean over the seeds), ``predicted_sd_cm`` (SD over
            them: the model's noise, not people), ``n_seeds``, and
            ``observed_drift_cm`` (the participant's mean drift where the data have
            that condition, else NaN).

        Notes
        -----
        Every prediction is a run of the Rust model (``rhi.sweep`` with the
        participant's parameters as columns), never a formula in Python.
        """
        from .experiment import sweep

        info = getattr(self, "fit_info", None)
        if not info:
            raise TypeError("predict needs the ParticipantFits that fit_participants returned")
        lab: Lab = info["lab"]
        names: List[str] = list(info["params"])
        n_seeds = int(info["seeds"] if seeds is None else seeds)
        first = int(info["first_seed"] if first_seed is None else first_seed)
        if n_seeds < 1:
            raise ValueError(f"seeds must be at least 1, got {n_seeds}")
        cond = _conditions(conditions, info)
        missing_params = [p for p in names if p not in self.columns]
        if missing_params or "participant" not in self.columns:
            raise KeyError(f"predict needs the participant and parameter columns ({', '.join(names)})")
        people = pd.DataFrame(self[["participant", *names]]).reset_index(drop=True)
        rows = people.merge(cond, how="cross").merge(
            pd.DataFrame({"seed": np.arange(first, first + n_seeds, dtype=np.uint64)}), how="cross"
        )
        if info["variant"] is not None and "variant" not in rows.columns:
            rows["variant"] = info["variant"]
        trials = sweep(rows, lab=lab, id_columns=["participant"])
        keys = ["participant", *cond.columns]
        trials = trials.assign(**{p: rows[p].to_numpy() for p in names})
        trials["_d"] = trials["drift_cm"]
        for c in cond.columns:
            trials[c] = rows[c].to_numpy()
        grouped = trials.groupby(keys, sort=False)
        out = grouped[names].first().reset_index()
        out["readout"] = info["readout"]
        out["predicted_drift_cm"] = grouped["_d"].mean().to_numpy()
        out["predicted_sd_cm"] = grouped["_d"].std(ddof=1).to_numpy() if n_seeds > 1 else np.nan
        out["n_seeds"] = n_seeds
        observed = info["observed"]
        obs_key = ["participant", "distance_cm", "synchrony"]
        if "synchrony" in out.columns and (
            "modality" not in out.columns or (out["modality"] == "both").all()
        ):
            probe = out[obs_key].assign(distance_cm=out["distance_cm"].astype(float))
            merged = probe.merge(observed, on=obs_key, how="left")
            out["observed_drift_cm"] = merged["observed_drift_cm"].to_numpy()
        else:
            out["observed_drift_cm"] = np.nan
        return out


def _conditions(conditions: Union[pd.DataFrame, Mapping[str, Any], None], info: Mapping[str, Any]) -> pd.DataFrame:
    """The conditions of ``ParticipantFits.predict`` as a DataFrame with
    ``distance_cm`` and ``synchrony`` (normalised) and any other condition columns."""
    if conditions is None:
        cond = info["observed"][["distance_cm", "synchrony"]].drop_duplicates()
    elif isinstance(conditions, pd.DataFrame):
        cond = conditions.copy()
    elif isinstance(conditions, Mapping):
        keys = list(conditions)
        values = [list(np.atleast_1d(conditions[k])) for k in keys]
        cond = pd.DataFrame(list(itertools.product(*values)), columns=keys)
    else:
        raise TypeError("conditions must be a DataFrame or a mapping of lists")
    allowed = {"distance_cm", "synchrony", "modality", "side", "variant"}
    unknown = [c for c in cond.columns if c not in allowed]
    if unknown:
        raise ValueError(
            f"conditions has column(s) {', '.join(map(repr, unknown))}; a condition is "
            f"{', '.join(sorted(allowed))} (the parameters are the participants')"
        )
    if "distance_cm" not in cond.columns:
        raise ValueError("conditions need a distance_cm column")
    cond["distance_cm"] = cond["distance_cm"].astype(float)
    if "synchrony" not in cond.columns:
        cond["synchrony"] = "synchronous"
    levels = cond["synchrony"].map(normalise_synchrony)
    if levels.isna().any():
        bad = cond["synchrony"][levels.isna()].iloc[0]
        raise ValueError(f"synchrony {bad!r} is not synchronous/asynchronous (or sync/async)")
    cond["synchrony"] = levels
    return cond.reset_index(drop=True)


def fit_participants(
    human_df: pd.DataFrame,
    *,
    params: Sequence[str] = ("b1",),
    bounds: Optional[Mapping[str, Tuple[float, float]]] = None,
    seeds: int = 4,
    first_seed: int = 1,
    variant: Optional[str] = None,
    readout: Optional[str] = None,
    synchrony: Union[str, Sequence[str]] = ("synchronous",),
    config: Config = None,
    preset: str = DEFAULT_PRESET,
    lab: Optional[Lab] = None,
    client: Any = None,
    scan_points: int = 16,
    xatol: float = 1e-3,
    max_evaluations: int = 400,
    min_explained: float = 0.5,
    retries: int = 1,
) -> ParticipantFits:
    """Fit estimator parameters per participant to that participant's drift.

    Parameters
    ----------
    human_df : pandas.DataFrame
        Long format, one row per trial or per participant × condition, with columns
        ``participant``, ``distance_cm``, the drift and optionally ``synchrony``. The
        drift is the first of ``drift_cm``, ``proprioceptive_drift_cm`` or
        ``proprioceptive_drift_mm`` (converted to cm) present, so the per-participant
        measures of ``rhi.stats`` go in as they are, e.g.
        ``fit_participants(rhi.stats.analyse_experiment(exp).exclusion.data)``.
    params : sequence of str
        The estimator parameters to fit (of ``DEFAULT_BOUNDS``: a1, b1, a2, b2,
        lambda, sigma_x, sigma_p, sigma_v, sigma_vt).
    bounds : mapping, optional
        Search interval per parameter (default ``DEFAULT_BOUNDS``), positive.
    seeds : int
        Model trials per condition (seeds ``first_seed`` …), fixed, so the fit is
        reproducible.
    first_seed : int
        The first seed.
    variant : str, optional
        The visuo-tactile reading (``likelihood``, ``gated_fusion``; default the lab's).
    readout : {"end", "cycle-mean", "localisation"}, optional
        How the model's drift is read (default the lab's configuration: the preset's
        read-out, ``cycle_mean`` under the default preset): ``localisation`` is the human protocol (pointing before and after
        the stroking); ``end`` the belief at the trial's last step. Named in the
        result's ``readout`` column.
    synchrony : str or sequence of str
        The synchrony levels fitted (default synchronous only; ``"all"``: every level
        of the data, the model run at the same level). Without a ``synchrony`` column
        every row counts as synchronous.
    config, preset, lab :
        The model (trial length, the parameters not fitted).
    client : dask.distributed.Client, optional
        One participant per task (retried up to ``retries`` times); locally the
        participants run one after another, each loss evaluation in parallel in Rust.
    scan_points, xatol, max_evaluations :
        The optimiser: scan size, tolerance in log space (relative), and the
        Nelder–Mead budget of several parameters.
    min_explained : float
        A fit whose ``fraction_explained`` is below it is marked ``poor_fit`` and
        named in a ``FitWarning``.
    retries : int
        Dask retries per participant.

    Returns
    -------
    ParticipantFits
        One row per participant (in order of first appearance; see
        ``ParticipantFits`` for the columns), with
        ``ParticipantFits.predict``.

    Warns
    -----
    IncompleteDataWarning
        Missing values (outliers excluded by ``rhi.stats.exclude_outliers``) are
        dropped, naming the participant and condition; a participant fitted on fewer
        conditions than the data set has is named too (one with none is left out).
    FitWarning
        Participants whose fit is poor, did not converge, or ended on a bound.
    """
    check_client(client)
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
    data = human_df.copy()
    if "synchrony" in data.columns:
        levels = data["synchrony"].map(normalise_synchrony)
        if levels.isna().any():
            bad = data["synchrony"][levels.isna()].iloc[0]
            raise ValueError(f"human_df synchrony {bad!r} is not synchronous/asynchronous (or sync/async)")
        data["synchrony"] = levels
    else:
        data["synchrony"] = "synchronous"
    if isinstance(synchrony, str) and synchrony == "all":
        wanted = sorted(set(data["synchrony"]), key=lambda v: v != "synchronous")
    else:
        wanted = [normalise_synchrony(s) for s in ([synchrony] if isinstance(synchrony, str) else synchrony)]
        if not wanted or any(w is None for w in wanted):
            raise ValueError(f"synchrony={synchrony!r}: name levels among synchronous, asynchronous, or 'all'")
    data = data[data["synchrony"].isin(wanted)]
    by_synchrony = len(wanted) > 1
    drift = pd.to_numeric(data[drift_col], errors="coerce").astype(float)
    if drift_col.endswith("_mm"):
        drift = drift / 10.0
    if np.isinf(drift.to_numpy()).any():
        i = int(np.flatnonzero(np.isinf(drift.to_numpy()))[0])
        raise ValueError(f"human_df row {i + 1}: {drift_col} is not finite ({drift.iloc[i]})")
    data = data.assign(_drift_cm=drift, distance_cm=data["distance_cm"].astype(float))
    missing = data[data["_drift_cm"].isna()]
    all_conditions = sorted(set(zip(data["distance_cm"], data["synchrony"])),
                            key=lambda c: (c[1] != "synchronous", c[0]))
    if lab is None:
        cfg = dict(config or {})
        chosen = _readout(readout)
        if chosen is not None:
            cfg["trial"] = {**dict(cfg.get("trial", {})), "readout": chosen}
        lab = lab_for(cfg, preset=preset)
    elif readout is not None and _readout(readout) != lab.config["trial"]["readout"]:
        raise ValueError(
            f"readout={readout!r} but the lab given reads {lab.config['trial']['readout']!r}; "
            "build the lab with config={'trial': {'readout': ...}} or leave out lab="
        )
    readout_used = str(lab.config["trial"]["readout"])
    tasks = []
    notes = []
    if len(missing):
        cells = ", ".join(
            f"{p} at {float(d):g} cm" + (f" ({s})" if by_synchrony else "")
            for p, d, s in zip(missing["participant"], missing["distance_cm"], missing["synchrony"])
        )
        notes.append(f"{drift_col} missing (e.g. excluded) for {cells}: those cells are dropped")
    observed = []
    for participant, rows in data.groupby("participant", sort=False):
        means = rows.groupby(["distance_cm", "synchrony"], sort=False)["_drift_cm"].mean().dropna()
        order = sorted(means.index, key=lambda c: (c[1] != "synchronous", c[0]))
        means = means.reindex(order)
        if len(means) == 0:
            notes.append(f"participant {participant!r} has no drift left and is not fitted")
            continue
        if len(means) < len(all_conditions):
            label = "distances" if not by_synchrony else "conditions"
            where = ", ".join(f"{d:g}" + (f" {s}" if by_synchrony else "") for d, s in means.index)
            notes.append(
                f"participant {participant!r} is fitted on {len(means)} of {len(all_conditions)} "
                f"{label} ({where} cm)"
            )
        for (d, s), v in means.items():
            observed.append({"participant": participant, "distance_cm": d, "synchrony": s,
                             "observed_drift_cm": v})
        tasks.append(
            {
                "participant": participant,
                "params": names,
                "bounds": {p: limits[p] for p in names},
                "conditions": list(means.index),
                "by_synchrony": by_synchrony,
                "drift_cm": means.to_numpy(dtype=float),
                "seeds": list(range(first_seed, first_seed + seeds)),
                "variant": variant,
                "start": {p: _scalar(lab.config["estimator"][p]) for p in names},
                "scan_points": max(int(scan_points), 3),
                "xatol": xatol,
                "max_evaluations": int(max_evaluations),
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
    if len(out):
        out.insert(1 + len(names), "readout", readout_used)
        out.insert(out.columns.get_loc("r2") + 1, "poor_fit",
                   ~(out["fraction_explained"] >= min_explained))
    # Residual columns in condition order, whichever participant came first.
    residuals = sorted(
        (c for c in out.columns if c.startswith("residual_cm_")),
        key=lambda c: _residual_order(c[len("residual_cm_"):]),
    )
    out = out[[c for c in out.columns if not c.startswith("residual_cm_")] + residuals]
    fits = ParticipantFits(out)
    fits.fit_info = {
        "lab": lab,
        "params": names,
        "seeds": seeds,
        "first_seed": first_seed,
        "variant": variant,
        "readout": readout_used,
        "observed": pd.DataFrame(observed, columns=["participant", "distance_cm", "synchrony", "observed_drift_cm"]),
        "bounds": {p: limits[p] for p in names},
        "xatol": xatol,
    }
    _warn_fits(fits, readout_used, min_explained)
    return fits


def _residual_order(tail: str) -> Tuple[int, float]:
    distance, _, sync = tail.partition("_")
    return (0 if sync in ("", "synchronous") else 1, float(distance))


def _warn_fits(fits: pd.DataFrame, readout: str, min_explained: float) -> None:
    if not len(fits):
        return
    parts = []
    poor = fits[fits["poor_fit"]]
    if len(poor):
        worst = ", ".join(f"{p} ({f:.0%})" if np.isfinite(f) else f"{p} (no drift to explain)"
                          for p, f in zip(poor["participant"], poor["fraction_explained"]))
        parts.append(
            f"{len(poor)} of {len(fits)} fit(s) reproduce less than {min_explained:.0%} of the "
            f"participant's drift under the {readout!r} read-out (fraction_explained): {worst}"
        )
    stuck = fits[~fits["converged"]]
    if len(stuck):
        parts.append(
            f"{len(stuck)} fit(s) did not converge (converged=False, see optimizer_message): "
            + ", ".join(map(str, stuck["participant"]))
        )
    edge = fits[fits["at_bound"]]
    if len(edge):
        parts.append(
            f"{len(edge)} fit(s) ended on a search bound (widen bounds=): "
            + "; ".join(f"{p}: {b}" for p, b in zip(edge["participant"], edge["bound"]))
        )
    if parts:
        warnings.warn("fit_participants: " + "; ".join(parts), FitWarning, stacklevel=3)
