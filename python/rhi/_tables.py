"""Rust's tables as pandas DataFrames (the trial table, a trial's steps): the columns come
from the bindings, nothing is recomputed here."""

from __future__ import annotations

from typing import Any, Dict, Mapping

import numpy as np
import pandas as pd

__all__ = ["steps_table", "table", "trial_table"]


def table(columns: Mapping[str, Any]) -> pd.DataFrame:
    """A DataFrame of Rust's columns (a dict of arrays and lists), in their order."""
    return pd.DataFrame({k: np.asarray(v) for k, v in columns.items()})


def trial_table(columns: Mapping[str, Any]) -> pd.DataFrame:
    """The trial table from Rust's columns: one row per trial, the columns of
    ``rhi_experiment::TrialRow`` in order (distance_cm, side, modality, synchrony,
    variant, seed, drift_cm, relative_drift, settle_error_rad, tactile_onsets,
    visual_onsets, duration_s, readout, illusion_index, visual_drift_cm, estimator_b1,
    estimator_a1; ``visual_drift_cm`` NaN without the model's estimate of the rubber hand,
    which is off by default; the last two the b1 and a1 the trial's estimator ran with),
    a column per swept estimator parameter after ``seed``."""
    return pd.DataFrame({k: np.asarray(v) for k, v in columns.items()})


def steps_table(columns: Mapping[str, np.ndarray]) -> pd.DataFrame:
    """The recorded steps of a trial: one row per estimator step; a vector field becomes
    one column per component (``belief_rad_0``, …; ``g_v_0``/``g_v_1`` are the image
    coordinates u, v in normalised units; ``seen_touch_*`` is NaN where no fake arm was
    seen; with the rubber hand's latent also ``rubber_hand_0``/``rubber_hand_1``, its
    estimate r̂, and ``visual_drift_cm``)."""
    out: Dict[str, np.ndarray] = {}
    for name, values in columns.items():
        a = np.asarray(values)
        if a.ndim == 1:
            out[name] = a
        else:
            for k in range(a.shape[1]):
                out[f"{name}_{k}"] = a[:, k]
    return pd.DataFrame(out)
