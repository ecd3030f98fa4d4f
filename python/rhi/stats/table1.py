"""The paper's Table I: proprioceptive drift per distance, with t and p recomputed.

Table I ("Descriptive and inference statistics from proprioceptive drift data in each
condition") prints, per distance, the mean and SD of the proprioceptive drift in mm, the
degrees of freedom and the one-sample t-test against zero. The table ships once, with
the Rust crate that reads it (``crates/rhi-experiment/data/table1_proprioceptive_drift.csv``,
SPEC.md §6); Python reads that same text through the bindings and recomputes t and p
from the printed summary figures with n = df + 1.
"""

from __future__ import annotations

import io

import numpy as np
import pandas as pd

from .._rhi import table1_csv
from .inference import bonferroni, ttest_from_summary

__all__ = ["read_table1_csv", "table1"]


def read_table1_csv() -> pd.DataFrame:
    """Table I as stored (the Rust crate's copy): columns ``distance_cm``, ``mean_mm``,
    ``std_mm``, ``df``, ``t``, ``p`` (the printed values)."""
    return pd.read_csv(io.StringIO(table1_csv()))


def table1() -> pd.DataFrame:
    """The paper's Table I with t and p recomputed from its summary figures.

    Columns: ``Condition`` (distance, cm), ``mean`` and ``std`` (proprioceptive drift, mm,
    as printed), ``df`` (as printed), ``t-value`` and ``p-value`` (as printed), ``n``
    (= df + 1), ``t_recomputed`` and ``p_recomputed`` (two-sided, from mean, std and n via
    :func:`rhi.stats.ttest_from_summary`) and ``p_bonferroni`` (the recomputed p times
    the six conditions, at most 1). The recomputation starts from the printed, rounded
    mean and SD, so it can differ from the printed t and p in their last digit.
    """
    raw = read_table1_csv()
    out = pd.DataFrame(
        {
            "Condition": raw["distance_cm"].astype(np.int64),
            "mean": raw["mean_mm"].astype(float),
            "std": raw["std_mm"].astype(float),
            "df": raw["df"].astype(np.int64),
            "t-value": raw["t"].astype(float),
            "p-value": raw["p"].astype(float),
        }
    )
    out["n"] = out["df"] + 1
    tp = [ttest_from_summary(m, s, int(n)) for m, s, n in zip(out["mean"], out["std"], out["n"])]
    out["t_recomputed"] = [t for t, _ in tp]
    out["p_recomputed"] = [p for _, p in tp]
    out["p_bonferroni"] = bonferroni(out["p_recomputed"].to_numpy())
    return out
