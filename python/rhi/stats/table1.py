"""The paper's Table I: proprioceptive drift per distance, with t and p recomputed.

Table I ("Descriptive and inference statistics from proprioceptive drift data in each
condition") prints, per distance, the mean and SD of the proprioceptive drift in mm, the
degrees of freedom and the one-sample t-test against zero. The table ships once, inside
the compiled model (Rust, which calibrates against it); Python reads that same text
through the bindings and recomputes t and p from the printed summary figures with
n = df + 1.

One CSV layout serves Table I and a lab's own summary: Rust's, ``distance_cm, mean_mm,
std_mm, df, t, p`` (``TABLE1_LAYOUT``), which ``rhi calibrate --human FILE`` and
``rhi.profile(human=FILE)`` read (extra columns after these are ignored there).
``table1_layout`` writes either table in it.
"""

from __future__ import annotations

import io
from typing import Optional

import numpy as np
import pandas as pd

from .._rhi import table1_csv
from .inference import bonferroni, ttest_from_summary

__all__ = ["TABLE1_LAYOUT", "read_table1_csv", "table1", "table1_layout"]


def read_table1_csv() -> pd.DataFrame:
    """Table I as stored (the Rust crate's copy): columns ``distance_cm``, ``mean_mm``,
    ``std_mm``, ``df``, ``t``, ``p`` (the printed values)."""
    return pd.read_csv(io.StringIO(table1_csv()))


#: The columns of a Table-I-shaped CSV, as Rust's own copy spells them.
TABLE1_LAYOUT = tuple(read_table1_csv().columns)


def table1_layout(
    table: pd.DataFrame,
    *,
    measure: str = "proprioceptive_drift_mm",
    synchrony: Optional[str] = "synchronous",
) -> pd.DataFrame:
    """A drift summary per distance in Table I's CSV layout (``TABLE1_LAYOUT``).

    Parameters
    ----------
    table : pandas.DataFrame
        Either ``table1`` (the paper's) or ``rhi.stats.one_sample_tests`` of a
        lab's data (one row per measure and cell).
    measure : str
        The measure of a ``one_sample_tests`` table to keep (mm).
    synchrony : str or None
        With a ``synchrony`` factor: the level kept (one row per distance).

    Returns
    -------
    pandas.DataFrame
        ``distance_cm``, ``mean_mm``, ``std_mm``, ``df``, ``t``, ``p``, then ``n`` and
        what the source adds (``t_recomputed``, ``p_recomputed``, ``p_bonferroni`` for
        Table I; ``p_corrected``, ``correction``, ``ci95_low_mm``, ``ci95_high_mm`` for
        a lab's tests). Save it with ``to_csv(path, index=False)``; cells with fewer
        than two values (no t) are left out, as Rust needs an SD and a df.

    Raises
    ------
    ValueError
        A lab's table with other factors than distance (and synchrony): no single row
        per distance.
    """
    if "Condition" in table.columns:
        out = pd.DataFrame(
            {
                "distance_cm": table["Condition"].astype(float),
                "mean_mm": table["mean"].astype(float),
                "std_mm": table["std"].astype(float),
                "df": table["df"].astype(np.int64),
                "t": table["t-value"].astype(float),
                "p": table["p-value"].astype(float),
            }
        )
        for c in ("n", "t_recomputed", "p_recomputed", "p_bonferroni"):
            if c in table.columns:
                out[c] = table[c].to_numpy()
        return out
    for c in ("measure", "distance_cm", "mean", "sd", "df", "t", "p"):
        if c not in table.columns:
            raise KeyError(f"table1_layout needs Table I or a one_sample_tests table; no column {c!r}")
    rows = table[table["measure"] == measure]
    if "synchrony" in rows.columns and synchrony is not None:
        rows = rows[rows["synchrony"] == synchrony]
    start = list(rows.columns).index("n")
    factors = [c for c in rows.columns[:start] if c not in ("measure", "distance_cm")]
    if (factors and not (factors == ["synchrony"] and synchrony is not None)) or rows["distance_cm"].duplicated().any():
        raise ValueError(
            f"one row per distance is needed; the table has other factors ({', '.join(factors)}): "
            "filter it first"
        )
    rows = rows[rows["t"].notna()]
    out = pd.DataFrame(
        {
            "distance_cm": rows["distance_cm"].astype(float).to_numpy(),
            "mean_mm": rows["mean"].astype(float).to_numpy(),
            "std_mm": rows["sd"].astype(float).to_numpy(),
            "df": rows["df"].astype(np.int64).to_numpy(),
            "t": rows["t"].astype(float).to_numpy(),
            "p": rows["p"].astype(float).to_numpy(),
            "n": rows["n"].astype(np.int64).to_numpy(),
            "p_corrected": rows["p_corrected"].to_numpy(),
            "correction": rows["correction"].to_numpy(),
            "ci95_low_mm": rows["ci95_low"].to_numpy(),
            "ci95_high_mm": rows["ci95_high"].to_numpy(),
        }
    )
    assert tuple(out.columns[: len(TABLE1_LAYOUT)]) == TABLE1_LAYOUT
    return out


def table1() -> pd.DataFrame:
    """The paper's Table I with t and p recomputed from its summary figures.

    Columns: ``Condition`` (distance, cm), ``mean`` and ``std`` (proprioceptive drift, mm,
    as printed), ``df`` (as printed), ``t-value`` and ``p-value`` (as printed), ``n``
    (= df + 1), ``t_recomputed`` and ``p_recomputed`` (two-sided, from mean, std and n via
    ``rhi.stats.ttest_from_summary``) and ``p_bonferroni`` (the recomputed p times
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
