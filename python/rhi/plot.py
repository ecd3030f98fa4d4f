"""Figures of the replication (matplotlib): drift against distance, human and robot, and
the time course of one trial. Plotting only: every number comes from Rust (the robot),
:mod:`rhi.stats` or :func:`rhi.report.comparison_table` (the humans).

Each function draws a new figure and returns it; the caller saves it. Use a
non-interactive backend (``matplotlib.use("Agg")``) on machines without a display;
:func:`rhi.report.run_report` does. What a reviewer checks is built in: short titles,
error bars that say what they are (a caption below the axes), legends outside the data,
distinct colours, and the sign convention of every drift on its axis.
"""

from __future__ import annotations

from typing import List, Optional, Sequence, Tuple

import numpy as np
import pandas as pd

__all__ = ["DRIFT_AXIS_LABEL", "SERIES", "drift_vs_distance", "time_course"]

#: The y label of a proprioceptive drift axis: its unit and sign convention.
DRIFT_AXIS_LABEL = "proprioceptive drift (cm)\n+ = toward the rubber hand"

#: Series of the comparison table drawn by :func:`drift_vs_distance`: (column prefix,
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
    title: Optional[str] = "Proprioceptive drift: humans and robot",
    data_label: str = "data set",
    robot_seeds: Optional[int] = None,
):
    """Two panels: drift (cm) and relative drift (drift / distance) against distance,
    one series per prefix of :data:`SERIES` present in the comparison table (see
    :func:`rhi.report.comparison_table`). Humans carry the 95 % CI of their mean; the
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
        what = "mean ± 95 % CI" if kind == "ci" else "mean ± SD over seeds"
        text = f"{label.format(data=data_label)}: {what}"
        style = dict(marker=marker, capsize=3, color=colour, mfc=colour if filled else "white",
                     ls="-" if filled else "--", label=text)
        for ax, scale in ((ax_abs, 1.0), (ax_rel, d)):
            yerr = None if bars is None else (bars / scale)[:, ok]
            h = ax.errorbar(d[ok] + shift, (mean / scale)[ok], yerr=yerr, **style)
        handles.append(h)
    for ax, ylabel in (
        (ax_abs, DRIFT_AXIS_LABEL),
        (ax_rel, "relative drift (drift / distance)\n+ = toward the rubber hand"),
    ):
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("distance between real and rubber hand (cm)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    seeds = f"{robot_seeds} seeds" if robot_seeds else "its seeds"
    caption = (
        "Error bars: humans, 95 % CI of the mean (Table I: from its mean, SD and n = df + 1); "
        f"robot, ±1 SD over {seeds} (simulated noise, not people)."
    )
    # The caption is the legend's title: below the axes, inside the saved figure.
    fig.legend(handles=handles, loc="outside lower center", ncol=2, fontsize=8,
               frameon=False, title=caption, title_fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


def time_course(
    trace: pd.DataFrame,
    *,
    settle_s: Optional[float] = None,
    joints: Sequence[int] = (0, 1, 2),
    title: Optional[str] = None,
    figsize: Tuple[float, float] = (10, 10),
):
    """The time course of one trial (the steps of :func:`rhi.run_trial`), five panels
    sharing the time axis: belief x̂ and true angle of each joint (each series its own
    colour), the drift toward the fake arm (its axis scaled to the stimulation phase;
    the settling phase shaded), the felt touch s_t, the visuo-tactile likelihood g_t on
    its own axis, and the free energy. ``settle_s`` marks and labels the stimulation
    onset. Legends stand right of the axes."""
    import matplotlib.pyplot as plt

    t = trace["time_s"].to_numpy()
    fig, axes = plt.subplots(5, 1, figsize=figsize, sharex=True, constrained_layout=True)
    ax_j, ax_d, ax_s, ax_g, ax_f = axes
    colours = plt.get_cmap("tab10").colors
    k = 0
    for j in joints:
        if f"belief_rad_{j}" not in trace.columns:
            continue
        ax_j.plot(t, trace[f"belief_rad_{j}"], color=colours[k % 10], label=f"belief x̂_{j}")
        ax_j.plot(t, trace[f"x_true_rad_{j}"], ls="--", lw=0.9, color=colours[(k + 1) % 10],
                  label=f"true x_{j}")
        k += 2
    ax_j.set_ylabel("joint angle (rad)")
    drift = trace["drift_cm"].to_numpy(dtype=float)
    ax_d.plot(t, drift, color="C3", label="drift")
    ax_d.axhline(0.0, color="0.6", lw=0.8)
    ax_d.set_ylabel("drift (cm)\n+ = toward the fake arm")
    if settle_s is not None:
        after = drift[(t >= settle_s) & np.isfinite(drift)]
        if after.size:
            lo, hi = float(min(after.min(), 0.0)), float(max(after.max(), 0.0))
            pad = 0.08 * (hi - lo) if hi > lo else 0.1
            ax_d.set_ylim(lo - pad, hi + pad)
    ax_s.step(t, trace["touch"], where="post", color="0.3", label="s_t (felt touch)")
    ax_s.set_ylabel("felt touch s_t")
    ax_s.set_ylim(-0.1, 1.1)
    g = trace["g_t"].to_numpy(dtype=float)
    ax_g.plot(t, g, color="C2", label="g_t (visuo-tactile likelihood)")
    top = float(np.nanmax(g)) if np.isfinite(g).any() else 1.0
    ax_g.set_ylim(0.0, top * 1.15 if top > 0 else 1.0)
    ax_g.set_ylabel("g_t")
    ax_f.plot(t, trace["free_energy"], color="C4", label="free energy")
    ax_f.set_ylabel("free energy")
    ax_f.set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
        if settle_s is not None:
            ax.axvspan(float(t[0]), settle_s, color="0.9", zorder=0,
                       label="settling (proprioception only)" if ax is ax_d else None)
            ax.axvline(settle_s, color="k", lw=0.8, ls=":",
                       label="stimulation onset" if ax is ax_d else None)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    if settle_s is not None:
        ax_j.annotate("stimulation onset", xy=(settle_s, 1.0), xycoords=("data", "axes fraction"),
                      xytext=(3, -3), textcoords="offset points", va="top", fontsize=8)
    if title:
        fig.suptitle(title)
    return fig
