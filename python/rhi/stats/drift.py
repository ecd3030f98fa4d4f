"""Proprioceptive and visual drift: mean(post) − mean(pre) per participant and condition.

The paper: "The proprioceptive drift and visual drift were calculated by subtracting the
average of the first localization phase from the second localization phase for the real
hand and the rubber hand separately". With the localisation line oriented
from the real toward the rubber hand (see ``rhi.stats.load``), a positive
proprioceptive drift is toward the rubber hand, and a visual drift of the rubber hand
toward the real hand is negative.
"""

from __future__ import annotations

from typing import List, Optional, Sequence

import pandas as pd

from .factors import check_factors
from .load import HANDS, _localisations

__all__ = ["drift", "proprioceptive_drift", "visual_drift"]


def drift(
    localisations: pd.DataFrame,
    hand: str,
    *,
    factors: Optional[Sequence[str]] = None,
    missing: str = "error",
) -> pd.DataFrame:
    """Drift of one hand's localisations, in mm, per participant and cell of the design.

    Parameters
    ----------
    localisations : pandas.DataFrame
        Long or wide localisations (validated here, see
        ``rhi.stats.validate_localisations``).
    hand : {"real", "rubber"}
        ``"real"``: the proprioceptive drift; ``"rubber"``: the visual drift.
    factors : sequence of str, optional
        The design's condition columns (default ``distance_cm`` and, if present,
        ``synchrony``).
    missing : {"error", "drop-response", "drop-participant"}
        What to do with blank responses (see ``rhi.stats.missing``).

    Returns
    -------
    pandas.DataFrame
        Columns ``participant``, the factors, ``pre_mm`` (mean of the pre
        localisations), ``post_mm`` (mean of the post ones) and ``drift_mm`` =
        ``post_mm`` − ``pre_mm``; one row per participant and cell, sorted; no rows for
        a hand that was not localised.
    """
    if hand not in HANDS:
        raise ValueError(f"hand must be one of {', '.join(HANDS)}; got {hand!r}")
    factors = check_factors(factors, localisations.columns)
    loc, _, _ = _localisations(localisations, factors=factors, source="<DataFrame>", columns=None, missing=missing)
    one = loc[loc["hand"] == hand]
    key: List[str] = ["participant", *factors]
    if one.empty:
        empty = {c: pd.Series(dtype=loc[c].dtype) for c in key}
        empty.update({c: pd.Series(dtype=float) for c in ("pre_mm", "post_mm", "drift_mm")})
        return pd.DataFrame(empty)
    means = one.groupby([*key, "phase"], sort=True)["position_mm"].mean().unstack("phase")
    out = pd.DataFrame(
        {
            "pre_mm": means["pre"].astype(float),
            "post_mm": means["post"].astype(float),
        }
    )
    out["drift_mm"] = out["post_mm"] - out["pre_mm"]
    return out.reset_index()


def proprioceptive_drift(
    localisations: pd.DataFrame, *, factors: Optional[Sequence[str]] = None, missing: str = "error"
) -> pd.DataFrame:
    """Proprioceptive drift (real hand), mm, + = toward the rubber hand: columns
    ``participant``, the factors, ``proprioceptive_drift_mm`` (see ``drift``)."""
    factors = check_factors(factors, localisations.columns)
    d = drift(localisations, "real", factors=factors, missing=missing)
    return d[["participant", *factors, "drift_mm"]].rename(
        columns={"drift_mm": "proprioceptive_drift_mm"}
    )


def visual_drift(
    localisations: pd.DataFrame, *, factors: Optional[Sequence[str]] = None, missing: str = "error"
) -> pd.DataFrame:
    """Visual drift (rubber hand), mm, + = away from the real hand (the line's
    orientation), so a seen rubber hand drifting toward the real one is negative: columns
    ``participant``, the factors, ``visual_drift_mm`` (see ``drift``)."""
    factors = check_factors(factors, localisations.columns)
    d = drift(localisations, "rubber", factors=factors, missing=missing)
    return d[["participant", *factors, "drift_mm"]].rename(
        columns={"drift_mm": "visual_drift_mm"}
    )
