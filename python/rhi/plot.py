"""Figures (matplotlib): a lab's own human data, and the replication beside the robot.

A lab's own data, from the per-participant measures of ``rhi.stats`` (or a
``rhi.stats.HumanAnalysis``); no robot and no Table I unless asked:

- ``drift_by_condition``: drift per condition, the mean with its 95 % CI and every
  participant's value;
- ``relative_drift``: the same, divided by the distance between the hands;
- ``questionnaire_items``: every statement's scores per condition;
- ``drift_vs_illusion``: each participant's drift against their illusion index.

Beside the robot: ``drift_vs_distance`` (a data set's drift beside the robot's, from the
comparison table of ``rhi.report.comparison_table``). The robot's own figures (its drift
beside Table I, a trial's time course, the camera's view) are drawn by Rust, as
``rhi replicate`` draws them: ``rhi.Lab.replicate(out=..., figures=True)``.

Plotting only: every number comes from Rust (the robot, Table I), ``rhi.stats`` or
the comparison table. Each function draws a new figure and returns it; the caller saves
it. Use a non-interactive backend (``matplotlib.use("Agg")``) on machines without a
display. What a reviewer checks is built in: short titles, error bars that say what
they are in the words of the tables (``rhi.stats.vocabulary``: "95 % CI of the mean",
"±1 SD"), legends outside the data, axis labels with units, distinct colours, and the
sign convention of every drift on its axis.
"""

from __future__ import annotations

from typing import List, Optional, Sequence, Tuple

import numpy as np
import pandas as pd

from .stats.vocabulary import CI95, INDIVIDUALS, SD

__all__ = [
    "DISTANCE_AXIS_LABEL",
    "DRIFT_AXIS_LABEL",
    "RELATIVE_AXIS_LABEL",
    "SERIES",
    "drift_by_condition",
    "drift_vs_distance",
    "drift_vs_illusion",
    "questionnaire_items",
    "relative_drift",
]

#: The y label of a proprioceptive drift axis: its unit and sign convention.
DRIFT_AXIS_LABEL = "proprioceptive drift (cm)\n+ = toward the rubber hand"
#: The y label of a relative drift axis.
RELATIVE_AXIS_LABEL = "relative drift (drift / distance, cm/cm)\n+ = toward the rubber hand"
#: The x label of a distance axis.
DISTANCE_AXIS_LABEL = "distance between real and rubber hand (cm)"

#: Series of the comparison table drawn by ``drift_vs_distance``: (column prefix,
#: label, marker, filled, error bar). Error bars: ``ci`` = the 95 % CI of the mean
#: (``<prefix>_ci95_low_cm``/``_high_cm`` or the half-width ``<prefix>_ci95_cm``),
#: ``sd`` = ±1 SD (``<prefix>_sd_cm``; the robot's spread over seeds).
SERIES: Tuple[Tuple[str, str, str, bool, str], ...] = (
    ("human_table1", "humans, paper (Table I)", "o", True, "ci"),
    ("human_data", "humans, {data} (sync)", "s", True, "ci"),
    ("human_data_async", "humans, {data} (async)", "s", False, "ci"),
    ("robot", "robot (sync)", "^", True, "sd"),
    ("robot_async", "robot (async)", "^", False, "sd"),
)


def _bars(comparison: pd.DataFrame, prefix: str, kind: str, mean: np.ndarray) -> Optional[np.ndarray]:
    """(2, n) lower/upper error lengths, or None when the table has no such columns."""
    if kind == "ci":
        lo, hi = f"{prefix}_ci95_low_cm", f"{prefix}_ci95_high_cm"
        if lo in comparison.columns and hi in comparison.columns:
            low = comparison[lo].to_numpy(dtype=float)
            high = comparison[hi].to_numpy(dtype=float)
            return np.vstack([mean - low, high - mean])
        half = f"{prefix}_ci95_cm"
    else:
        half = f"{prefix}_sd_cm"
    if half not in comparison.columns:
        return None
    h = comparison[half].to_numpy(dtype=float)
    return np.vstack([h, h])


def drift_vs_distance(
    comparison: pd.DataFrame,
    *,
    title: Optional[str] = "auto",
    data_label: str = "data set",
    robot_seeds: Optional[int] = None,
):
    """Two panels: drift (cm) and relative drift (drift / distance) against distance,
    one series per prefix of ``SERIES`` present in the comparison table (see
    ``rhi.report.comparison_table``). Humans carry the 95 % CI of their mean; the
    robot ±1 SD over its seeds (the spread of the model's sensor noise and stroke
    timing, not a between-person spread); the legend says which, and a caption below
    the axes repeats it. ``data_label`` names the human data set in the legend."""
    import matplotlib.pyplot as plt

    fig, (ax_abs, ax_rel) = plt.subplots(1, 2, figsize=(11, 4.8), constrained_layout=True)
    d = comparison["distance_cm"].to_numpy(dtype=float)
    drawn = [p for p in SERIES if f"{p[0]}_mean_cm" in comparison.columns
             and not comparison[f"{p[0]}_mean_cm"].isna().all()]
    width = 0.5 * (len(drawn) - 1) / 2 if drawn else 0.0
    handles: List = []
    for k, (prefix, label, marker, filled, kind) in enumerate(drawn):
        mean = comparison[f"{prefix}_mean_cm"].to_numpy(dtype=float)
        bars = _bars(comparison, prefix, kind, mean)
        ok = np.isfinite(mean)
        shift = -width + 0.5 * k  # keep the error bars apart
        colour = f"C{k}"
        what = f"mean, {CI95}" if kind == "ci" else f"mean, {SD} over seeds"
        text = f"{label.format(data=data_label)}: {what}"
        style = dict(marker=marker, capsize=3, color=colour, mfc=colour if filled else "white",
                     ls="-" if filled else "--", label=text)
        for ax, scale in ((ax_abs, 1.0), (ax_rel, d)):
            yerr = None if bars is None else (bars / scale)[:, ok]
            h = ax.errorbar(d[ok] + shift, (mean / scale)[ok], yerr=yerr, **style)
        handles.append(h)
    for ax, ylabel in ((ax_abs, DRIFT_AXIS_LABEL), (ax_rel, RELATIVE_AXIS_LABEL)):
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel(DISTANCE_AXIS_LABEL)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    seeds = f"{robot_seeds} seeds" if robot_seeds else "its seeds"
    # The caption names only what is drawn.
    prefixes = {p[0] for p in drawn}
    humans = []
    if prefixes & {"human_data", "human_data_async"}:
        humans.append(f"humans, {CI95}")
    if "human_table1" in prefixes:
        humans.append(f"Table I, {CI95} from its mean, SD and n = df + 1")
    robot = []
    if prefixes & {"robot", "robot_async"}:
        robot.append(f"robot, {SD} over {seeds} (simulated noise, not people)")
    caption = "Error bars: " + "; ".join(humans + robot) + "."
    # The caption is the legend's title: below the axes, inside the saved figure.
    fig.legend(handles=handles, loc="outside lower center", ncol=2, fontsize=8,
               frameon=False, title=caption, title_fontsize=8)
    if title == "auto":
        title = "Proprioceptive drift: humans and robot" if robot else "Proprioceptive drift"
    if title:
        fig.suptitle(title)
    return fig


# --- A lab's own data ------------------------------------------------------------------

_MEASURE_LABELS = {
    "proprioceptive_drift_mm": ("proprioceptive drift", "+ = toward the rubber hand"),
    "visual_drift_mm": ("visual drift", "− = rubber hand seen toward the real hand"),
}


def _measures_of(data) -> pd.DataFrame:
    """Per-participant measures: a DataFrame as given, or a HumanAnalysis' data after
    exclusion."""
    from .stats.analysis import HumanAnalysis

    if isinstance(data, HumanAnalysis):
        return data.exclusion.data
    if isinstance(data, pd.DataFrame):
        return data
    raise TypeError(
        "give the per-participant measures (a DataFrame such as HumanAnalysis.exclusion.data) "
        f"or a HumanAnalysis; got {type(data).__name__}"
    )


def _outside_legend(ax, handles=None, title: Optional[str] = None):
    """A legend right of the axes, outside the data, kept inside the saved figure by
    constrained layout."""
    kw = dict(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=8,
              frameon=False, title=title, title_fontsize=8, alignment="left")
    return ax.legend(handles=handles, **kw) if handles is not None else ax.legend(**kw)


def _levels(values: pd.Series) -> list:
    levels = list(pd.unique(values.dropna()))
    if values.name == "synchrony":
        levels.sort(key=lambda v: (v != "synchronous", str(v)))
    else:
        try:
            levels.sort(key=float)
        except (TypeError, ValueError):
            levels.sort(key=str)
    return levels


def _positions(levels: list) -> Tuple[np.ndarray, bool]:
    """x positions of a factor's levels: the values where they are numbers (distances),
    else 0, 1, 2, …"""
    try:
        return np.asarray([float(v) for v in levels]), True
    except (TypeError, ValueError):
        return np.arange(len(levels), dtype=float), False


def _mean_ci(values: np.ndarray) -> Tuple[float, float, float]:
    """Mean and its 95 % CI (Student's t), by scipy; NaN CI for fewer than two values."""
    from scipy import stats as sps

    v = values[np.isfinite(values)]
    if v.size == 0:
        return float("nan"), float("nan"), float("nan")
    m = float(v.mean())
    if v.size < 2 or v.std(ddof=1) == 0:
        return m, m, m
    lo, hi = sps.t.interval(0.95, v.size - 1, loc=m, scale=sps.sem(v))
    return m, float(lo), float(hi)


def drift_by_condition(
    measures,
    *,
    measure: str = "proprioceptive_drift_mm",
    x: str = "distance_cm",
    hue: Optional[str] = "auto",
    unit: str = "cm",
    relative: bool = False,
    individuals: bool = True,
    table1: bool = False,
    robot: Optional[pd.DataFrame] = None,
    title: Optional[str] = "auto",
    figsize: Tuple[float, float] = (9.0, 4.6),
):
    """A lab's drift per condition: the mean with its 95 % CI, and every participant.

    Parameters
    ----------
    measures : pandas.DataFrame or rhi.stats.HumanAnalysis
        Per-participant measures (``HumanAnalysis.exclusion.data``: after exclusion),
        or the analysis itself.
    measure : str
        ``proprioceptive_drift_mm`` or ``visual_drift_mm``.
    x : str
        The factor along the x axis (default the distance).
    hue : str or None
        A second factor drawn as separate series (default ``synchrony`` where the data
        have it).
    unit : {"cm", "mm"}
        The drift's unit on the axis.
    relative : bool
        Divide by the distance (``x`` must be ``distance_cm``): the relative drift.
    individuals : bool
        Draw each participant's value (small grey points, joined per participant).
    table1 : bool
        Also draw the paper's Table I (from Rust), with its 95 % CI.
    robot : pandas.DataFrame, optional
        Also draw a robot trial table (``rhi.sweep``; modality ``both``), mean
        ±1 SD over its seeds per distance and synchrony.
    title : str or None
        The figure's title ("auto": from the measure).
    figsize : (float, float)

    Returns
    -------
    matplotlib.figure.Figure
        One axes; the legend, right of the data, names each series' error bar
        (``rhi.stats.vocabulary.CI95``, ``rhi.stats.vocabulary.SD``).
    """
    import matplotlib.pyplot as plt

    data = _measures_of(measures)
    if measure not in data.columns:
        raise KeyError(f"no column {measure!r}; columns are {list(data.columns)}")
    if x not in data.columns:
        raise KeyError(f"no factor column {x!r}")
    if relative and x != "distance_cm":
        raise ValueError("relative drift divides by distance_cm: use x='distance_cm'")
    if unit not in ("cm", "mm"):
        raise ValueError("unit must be 'cm' or 'mm'")
    if hue == "auto":
        hue = "synchrony" if "synchrony" in data.columns and data["synchrony"].nunique() > 1 else None
    scale = 0.1 if unit == "cm" else 1.0  # the measures are in mm
    values = data[measure].astype(float) * scale
    if relative:
        values = values / (data["distance_cm"].astype(float) * (10.0 if unit == "mm" else 1.0))
    frame = data.assign(_y=values)
    x_levels = _levels(frame[x])
    xs, numeric = _positions(x_levels)
    hues = _levels(frame[hue]) if hue else [None]
    step = (np.min(np.diff(np.sort(xs))) if len(xs) > 1 else 1.0)
    width = 0.18 * step
    fig, ax = plt.subplots(figsize=figsize, constrained_layout=True)
    handles: List = []
    extra_ticks: List[float] = []
    for k, level in enumerate(hues):
        rows = frame if level is None else frame[frame[hue] == level]
        shift = (k - (len(hues) - 1) / 2) * width
        colour = f"C{k}"
        means, lo, hi = [], [], []
        for lv in x_levels:
            m, a, b = _mean_ci(rows.loc[rows[x] == lv, "_y"].to_numpy(dtype=float))
            means.append(m)
            lo.append(a)
            hi.append(b)
        means_a = np.asarray(means)
        if individuals:
            wide = rows.pivot_table(index="participant", columns=x, values="_y", aggfunc="mean")
            wide = wide.reindex(columns=x_levels)
            jitter = np.linspace(-0.25, 0.25, max(len(wide), 1)) * width
            for j, (_, person) in enumerate(wide.iterrows()):
                ax.plot(xs + shift + jitter[j], person.to_numpy(dtype=float), color=colour, alpha=0.25,
                        lw=0.6, marker=".", ms=4, zorder=1)
            ind = plt.Line2D([], [], color=colour, alpha=0.35, lw=0.6, marker=".", ms=4,
                             label=f"{INDIVIDUALS}" + (f" ({level})" if level is not None else ""))
        name = "humans" if level is None else f"{level}"
        h = ax.errorbar(xs + shift, means_a, yerr=np.vstack([means_a - np.asarray(lo), np.asarray(hi) - means_a]),
                        color=colour, marker="o", ms=6, capsize=4, lw=1.6, zorder=3,
                        label=f"{name}: mean, {CI95}")
        handles.append(h)
        if individuals:
            handles.append(ind)
    if table1:
        from .stats.table1 import table1 as _table1
        from scipy import stats as sps

        t1 = _table1()
        d = t1["Condition"].to_numpy(dtype=float)
        m = t1["mean"].to_numpy(dtype=float) * scale
        half = sps.t.ppf(0.975, t1["n"] - 1) * t1["std"].to_numpy(dtype=float) * scale / np.sqrt(t1["n"])
        if relative:
            div = d * (10.0 if unit == "mm" else 1.0)
            m, half = m / div, half / div
        extra_ticks += d.tolist()
        h = ax.errorbar(d, m, yerr=half, color="0.35", marker="D", ms=5, capsize=3, ls=":",
                        label=f"paper, Table I: mean, {CI95}", zorder=2)
        handles.append(h)
    if robot is not None:
        r = robot[robot["modality"] == "both"] if "modality" in robot.columns else robot
        for k, (sync, rows) in enumerate(r.groupby("synchrony", sort=False) if "synchrony" in r.columns
                                         else [("", r)]):
            g = rows.groupby("distance_cm")["drift_cm"]
            d = g.mean().index.to_numpy(dtype=float)
            extra_ticks += d.tolist()
            m = g.mean().to_numpy() * (10.0 if unit == "mm" else 1.0)
            sd = g.std(ddof=1).to_numpy() * (10.0 if unit == "mm" else 1.0)
            if relative:
                div = d * (10.0 if unit == "mm" else 1.0)
                m, sd = m / div, sd / div
            h = ax.errorbar(d, m, yerr=sd, color="k", marker="^", ms=5, capsize=3,
                            ls="-" if sync != "asynchronous" else "--", mfc="k" if sync != "asynchronous" else "white",
                            label=f"robot{f' ({sync})' if sync else ''}: mean, {SD} over seeds", zorder=2)
            handles.append(h)
    ax.axhline(0.0, color="0.6", lw=0.8, zorder=0)
    if numeric:
        ticks = sorted(set(xs.tolist()) | set(extra_ticks))
        ax.set_xticks(ticks)
        ax.set_xticklabels([f"{v:g}" for v in ticks])
    else:
        ax.set_xticks(xs)
        ax.set_xticklabels([str(v) for v in x_levels])
    ax.set_xlabel(DISTANCE_AXIS_LABEL if x == "distance_cm" else x)
    what, sign = _MEASURE_LABELS.get(measure, (measure, ""))
    if relative:
        ax.set_ylabel(f"relative {what} (drift / distance, {unit}/{unit})\n{sign}")
    else:
        ax.set_ylabel(f"{what} ({unit})\n{sign}")
    ax.grid(alpha=0.3)
    n = data.dropna(subset=[measure])["participant"].nunique()
    _outside_legend(ax, handles, title=f"{n} participants; error bars: {CI95}"
                    + (f", robot {SD}" if robot is not None else ""))
    if title == "auto":
        title = ("Relative " if relative else "") + (what if not relative else what) + " by condition"
        title = title[0].upper() + title[1:]
    if title:
        ax.set_title(title)
    return fig


def relative_drift(measures, **kwargs):
    """``drift_by_condition`` with ``relative=True``: drift divided by the distance
    between the hands (dimensionless), mean with its 95 % CI and every participant."""
    return drift_by_condition(measures, relative=True, **kwargs)


def questionnaire_items(
    questionnaire: pd.DataFrame,
    *,
    score_range: Optional[Tuple[float, float]] = None,
    statements: Optional[Sequence[str]] = None,
    hue: Optional[str] = "auto",
    illusion: Optional[Sequence[str]] = None,
    individuals: bool = True,
    title: Optional[str] = "Questionnaire statements",
    figsize: Optional[Tuple[float, float]] = None,
):
    """Every questionnaire statement: the participants' mean score with its 95 % CI, and
    every participant's answer.

    Parameters
    ----------
    questionnaire : pandas.DataFrame
        The long questionnaire (``rhi.stats.HumanExperiment.questionnaire``).
        Where the design has more cells than ``hue`` separates, a participant's
        answers are averaged over them first.
    score_range : (float, float), optional
        The scale: the axis spans it and a line marks its midpoint.
    statements : sequence of str, optional
        The statements, in order (default all, S2 before S10).
    hue : str or None
        A factor drawn as separate series (default ``synchrony`` where present).
    illusion : sequence of str, optional
        The illusion statements, marked by a bold tick label.
    individuals : bool
        Draw every participant's answer (small jittered points).
    title : str or None
    figsize : (float, float), optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    from .stats.illusion import _natural

    q = questionnaire
    for c in ("participant", "statement", "score"):
        if c not in q.columns:
            raise KeyError(f"the questionnaire has no column {c!r}")
    if hue == "auto":
        hue = "synchrony" if "synchrony" in q.columns and q["synchrony"].nunique() > 1 else None
    if statements is None:
        statements = sorted(pd.unique(q["statement"].astype(str)), key=_natural)
    statements = list(statements)
    hues = _levels(q[hue]) if hue else [None]
    xs = np.arange(len(statements), dtype=float)
    width = 0.8 / max(len(hues), 1)
    if figsize is None:
        figsize = (max(6.0, 0.6 * len(statements) + 3.5), 4.4)
    fig, ax = plt.subplots(figsize=figsize, constrained_layout=True)
    handles: List = []
    for k, level in enumerate(hues):
        rows = q if level is None else q[q[hue] == level]
        per = rows.groupby(["participant", "statement"])["score"].mean().unstack("statement")
        per = per.reindex(columns=statements)
        shift = (k - (len(hues) - 1) / 2) * width
        colour = f"C{k}"
        stats_ = [_mean_ci(per[s].to_numpy(dtype=float)) for s in statements]
        m = np.array([s[0] for s in stats_])
        lo = np.array([s[1] for s in stats_])
        hi = np.array([s[2] for s in stats_])
        if individuals:
            rng = np.random.default_rng(0)
            for i, s in enumerate(statements):
                v = per[s].dropna().to_numpy(dtype=float)
                ax.plot(xs[i] + shift + rng.uniform(-0.3, 0.3, v.size) * width, v, ls="none",
                        marker=".", ms=4, color=colour, alpha=0.3, zorder=1)
        name = "answers" if level is None else f"{level}"
        h = ax.errorbar(xs + shift, m, yerr=np.vstack([m - lo, hi - m]), ls="none", marker="o", ms=6,
                        capsize=4, color=colour, zorder=3, label=f"{name}: mean, {CI95}")
        handles.append(h)
        if individuals:
            handles.append(plt.Line2D([], [], ls="none", marker=".", ms=5, color=colour, alpha=0.4,
                                      label=INDIVIDUALS + (f" ({level})" if level is not None else "")))
    if score_range is not None:
        lo_s, hi_s = float(score_range[0]), float(score_range[1])
        pad = 0.04 * (hi_s - lo_s)
        ax.set_ylim(lo_s - pad, hi_s + pad)
        mid = (lo_s + hi_s) / 2
        handles.append(ax.axhline(mid, color="0.5", lw=0.9, ls="--", zorder=0,
                                  label=f"scale midpoint ({mid:g})"))
        ax.set_ylabel(f"agreement (score on the {lo_s:g} to {hi_s:g} scale)")
    else:
        ax.set_ylabel("agreement (score, questionnaire units)")
    ax.set_xticks(xs)
    ax.set_xticklabels(statements)
    if illusion:
        for lab in ax.get_xticklabels():
            if lab.get_text() in set(map(str, illusion)):
                lab.set_fontweight("bold")
    ax.set_xlabel("statement" + (" (bold: illusion statements)" if illusion else ""))
    ax.grid(alpha=0.3, axis="y")
    n = q["participant"].nunique()
    _outside_legend(ax, handles, title=f"{n} participants; error bars: {CI95}")
    if title:
        ax.set_title(title)
    return fig


def drift_vs_illusion(
    measures,
    *,
    measure: str = "proprioceptive_drift_mm",
    hue: Optional[str] = "auto",
    unit: str = "cm",
    title: Optional[str] = "Drift and illusion index",
    figsize: Tuple[float, float] = (7.5, 4.6),
):
    """Each participant's drift against their illusion index, one point per participant
    and cell, coloured by condition; the legend's title gives the repeated-measures
    correlation (``pingouin.rm_corr``) where participants have several cells.

    Parameters
    ----------
    measures : pandas.DataFrame or rhi.stats.HumanAnalysis
        Per-participant measures with ``illusion_index`` and the drift.
    measure : str
        The drift on the y axis (``proprioceptive_drift_mm`` or ``visual_drift_mm``).
    hue : str or None
        The factor that colours the points (default ``synchrony`` where present, else
        ``distance_cm``).
    unit : {"cm", "mm"}
    title : str or None
    figsize : (float, float)

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    data = _measures_of(measures)
    for c in (measure, "illusion_index"):
        if c not in data.columns:
            raise KeyError(f"no column {c!r}")
    if hue == "auto":
        hue = ("synchrony" if "synchrony" in data.columns and data["synchrony"].nunique() > 1
               else ("distance_cm" if "distance_cm" in data.columns else None))
    scale = 0.1 if unit == "cm" else 1.0
    both = data.dropna(subset=[measure, "illusion_index"])
    fig, ax = plt.subplots(figsize=figsize, constrained_layout=True)
    handles: List = []
    groups = [(None, both)] if hue is None else [(lv, both[both[hue] == lv]) for lv in _levels(both[hue])]
    for k, (level, rows) in enumerate(groups):
        label = "participant × cell" if level is None else (
            f"{level:g} cm" if hue == "distance_cm" else f"{level}")
        h = ax.scatter(rows["illusion_index"], rows[measure].astype(float) * scale, s=18, color=f"C{k}",
                       alpha=0.8, label=label, zorder=2)
        handles.append(h)
    note = "one point per participant and cell"
    if both["participant"].nunique() >= 3 and (both.groupby("participant").size() >= 2).all() and len(both) > 4:
        from .stats.hypothesis import rm_correlation

        r = rm_correlation(both, "illusion_index", measure).iloc[0]
        note = f"repeated-measures r = {r['r']:.2f} [{r['ci95_low']:.2f}, {r['ci95_high']:.2f}], p = {r['p']:.3g}"
    ax.axhline(0.0, color="0.6", lw=0.8, zorder=0)
    ax.axvline(0.0, color="0.6", lw=0.8, zorder=0)
    what, sign = _MEASURE_LABELS.get(measure, (measure, ""))
    ax.set_ylabel(f"{what} ({unit})\n{sign}")
    ax.set_xlabel("illusion index (score units: mean illusion − mean control statements)")
    ax.grid(alpha=0.3)
    _outside_legend(ax, handles, title=note)
    if title:
        ax.set_title(title)
    return fig
