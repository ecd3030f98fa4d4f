"""The robot's trials in the shape of the human measures, so that the analyses written for
participants (``rhi.stats.partial_correlations``, ``rhi.stats.rm_correlations``)
run on the robot unchanged.

The robot's illusion index is the trial row's ``illusion_index`` (computed in Rust): the
mean, over the stimulation's steps with a felt touch, of the visuo-tactile
likelihood g_t / (a1·a2) — how plausible the model finds it that the touch it feels is the
one it sees. It is on [0, 1], not the questionnaire's −100…100; correlations do not mind.
The visual drift is the trial's ``visual_drift_cm`` when the model estimates the rubber
hand's position (an extension of the model, off by default: the paper's model has
none); without it the column is NaN and only the illusion index × proprioceptive
drift correlation can be computed. The robot's ``visual_drift_cm`` is positive toward the
real hand; ``rhi.stats.load`` orients the humans' line from the real toward the
rubber hand (a visual drift toward the real hand is negative), so ``visual_drift_mm`` is
−10 × ``visual_drift_cm``.
"""

from __future__ import annotations

from typing import Optional

import numpy as np
import pandas as pd

from .inference import partial_correlations

__all__ = ["robot_measures", "robot_partial_correlations"]


def robot_measures(trials: pd.DataFrame, *, modality: Optional[str] = "both") -> pd.DataFrame:
    """One row per robot trial with the human measures' columns: ``participant`` (the
    trial's seed), ``distance_cm``, ``synchrony``, ``illusion_index``,
    ``proprioceptive_drift_mm`` (10 × ``drift_cm``) and ``visual_drift_mm`` (−10 ×
    ``visual_drift_cm``: the humans' orientation, positive toward the rubber hand; NaN
    without that column or without the rubber hand's latent). ``modality`` keeps the trials of one
    modality (default ``"both"``, the human condition; ``None`` keeps all)."""
    needed = ["seed", "distance_cm", "drift_cm", "illusion_index"]
    missing = [c for c in needed if c not in trials.columns]
    if missing:
        raise KeyError(f"the robot trial table has no column(s) {', '.join(missing)}")
    t = trials if modality is None else trials[trials["modality"] == modality]
    visual = (
        t["visual_drift_cm"].to_numpy(dtype=float) * -10.0
        if "visual_drift_cm" in t.columns
        else np.full(len(t), np.nan)
    )
    return pd.DataFrame(
        {
            "participant": t["seed"].to_numpy(),
            "distance_cm": t["distance_cm"].to_numpy(),
            "synchrony": t["synchrony"].to_numpy() if "synchrony" in t.columns else "synchronous",
            "illusion_index": t["illusion_index"].to_numpy(dtype=float),
            "proprioceptive_drift_mm": t["drift_cm"].to_numpy(dtype=float) * 10.0,
            "visual_drift_mm": visual,
        }
    )


def robot_partial_correlations(trials: pd.DataFrame, *, by: Optional[str] = None) -> pd.DataFrame:
    """The paper's correlation analysis on the robot's trials (pooled by default, as the
    paper's): partial Pearson correlations of illusion index, proprioceptive and visual
    drift, each pair controlling for the third — by ``rhi.stats.partial_correlations``,
    the function the human analysis uses. Without a visual drift (all NaN or constant,
    as in the paper's model, which has no estimate of the rubber hand) the visual column
    is left out and the one pair left is a plain Pearson correlation."""
    m = robot_measures(trials)
    m = m[np.isfinite(m["illusion_index"])]
    columns = ["illusion_index", "proprioceptive_drift_mm", "visual_drift_mm"]
    v = m["visual_drift_mm"]
    if not np.isfinite(v).any() or float(np.nanstd(v)) == 0.0:
        columns = columns[:2]
    return partial_correlations(m, columns, by=by)
