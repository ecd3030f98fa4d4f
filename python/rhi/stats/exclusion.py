"""Exclusion of outliers beyond k standard deviations of the condition mean.

The paper: "Data exceeding a range of two standard deviations around the mean was
excluded from further analysis". Read here as: per cell of the design (one
combination of the factors, e.g. 25 cm × synchronous) and per measure, a value x is excluded when |x − mean| > k · SD, mean and SD (ddof = 1) taken
over that condition's values of that measure, in one pass (the mean and SD are not
recomputed after excluding). A participant excluded from one measure keeps the others,
which is why Table I's df differ between conditions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence, Union

import numpy as np
import pandas as pd

from .factors import check_factors

__all__ = ["MEASURES", "Exclusion", "exclude_outliers"]

#: The per-participant measures of the paper's analysis, as produced by
#: ``rhi.stats.participant_measures``.
MEASURES = ("proprioceptive_drift_mm", "visual_drift_mm", "illusion_index")

_REPORT_COLUMNS = ["measure", "value", "condition_mean", "condition_std", "lower", "upper"]


@dataclass(frozen=True, eq=False)
class Exclusion:
    """Result of ``exclude_outliers``.

    ``data`` is the input with every excluded value set to NaN (rows are kept, so other
    measures of the same participant stay in). ``excluded`` lists what was excluded: the
    input's identifying columns (those not examined, e.g. ``participant`` and
    ``distance_cm``), then ``measure``, ``value``, ``condition_mean``,
    ``condition_std`` and the kept range [``lower``, ``upper``].
    """

    data: pd.DataFrame
    excluded: pd.DataFrame
    #: The k of the criterion |x − mean| > k · SD.
    k: float
    #: The factors whose cells were examined one by one.
    factors: tuple = ("distance_cm",)


def exclude_outliers(
    measures: pd.DataFrame,
    columns: Optional[Sequence[str]] = None,
    *,
    factors: Optional[Sequence[str]] = None,
    condition: Union[str, Sequence[str], None] = None,
    k: float = 2.0,
) -> Exclusion:
    """Exclude values beyond ``k`` (default 2) SD of their cell's mean.

    Parameters
    ----------
    measures : pandas.DataFrame
        One row per participant and cell.
    columns : sequence of str, optional
        The measures examined (default those of ``MEASURES`` present).
    factors : sequence of str, optional
        The columns whose combinations are the cells (default ``distance_cm`` and, if
        present, ``synchrony``; ``condition`` is the old name).
    condition : str or sequence of str, optional
        The old name of ``factors``.
    k : float
        The criterion, in SD of the cell (ddof = 1).

    Returns
    -------
    Exclusion
        ``.data`` with the excluded values set to NaN, ``.excluded`` listing them.

    Notes
    -----
    Values exactly k SD from the mean are kept ("exceeding" the range excludes).
    Missing values are ignored. Cells with fewer than two values of a measure exclude
    nothing.
    """
    if not (np.isfinite(k) and k > 0):
        raise ValueError(f"k must be a positive number of standard deviations; got {k!r}")
    if condition is not None:
        if factors is not None:
            raise TypeError("give factors= or its old name condition=, not both")
        factors = [condition] if isinstance(condition, str) else list(condition)
    factors = list(check_factors(factors, measures.columns))
    absent_f = [f for f in factors if f not in measures.columns]
    if absent_f:
        raise KeyError(f"no factor column(s) {', '.join(map(repr, absent_f))}")
    if columns is None:
        columns = [c for c in MEASURES if c in measures.columns]
    columns = list(columns)
    if not columns:
        raise ValueError("no measure columns to examine")
    absent = [c for c in columns if c not in measures.columns]
    if absent:
        raise KeyError(f"no column(s) {', '.join(absent)}")
    ids = [c for c in measures.columns if c not in columns]
    data = measures.copy()
    reports = []
    for col in columns:
        values = data[col].astype(float)
        grouped = values.groupby([data[f] for f in factors], sort=False)
        mean = grouped.transform("mean")
        std = grouped.transform(lambda v: v.std(ddof=1))
        lower, upper = mean - k * std, mean + k * std
        out = ((values - mean).abs() > k * std) & values.notna() & std.notna()
        if out.any():
            rep = data.loc[out, ids].copy()
            rep["measure"] = col
            rep["value"] = values[out]
            rep["condition_mean"] = mean[out]
            rep["condition_std"] = std[out]
            rep["lower"] = lower[out]
            rep["upper"] = upper[out]
            reports.append(rep)
        data[col] = values.where(~out)
    if reports:
        excluded = pd.concat(reports, ignore_index=True)
    else:
        excluded = pd.DataFrame(columns=ids + _REPORT_COLUMNS)
    return Exclusion(data=data, excluded=excluded, k=float(k), factors=tuple(factors))
