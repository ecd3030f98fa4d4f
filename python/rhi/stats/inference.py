"""Inference: t-tests, Bonferroni correction and partial Pearson correlations.

The paper's analysis: one-sample t-tests of the proprioceptive drift, the
visual drift and the illusion index against zero in each distance condition, Bonferroni
correction over the conditions, and partial Pearson correlations between the three
measures. The statistics are written out from their textbook formulas; only the
Student-t distribution function comes from SciPy, so the tests can compare every number
with ``scipy.stats.ttest_1samp`` and ``pingouin.partial_corr``.
All p-values are two-sided.
"""

from __future__ import annotations

import itertools
from typing import NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike
from scipy import stats as _sps

__all__ = [
    "TTEST_COLUMNS",
    "PartialCorrelation",
    "TTestResult",
    "bonferroni",
    "paired_ttest",
    "partial_correlation",
    "partial_correlations",
    "ttest_1samp",
    "ttest_by_condition",
    "ttest_from_summary",
    "welch_ttest",
]

#: Columns of ``ttest_by_condition``: the paper's Table I names, then the corrected
#: p-value and the sample size.
TTEST_COLUMNS: Tuple[str, ...] = (
    "Condition",
    "mean",
    "std",
    "df",
    "t-value",
    "p-value",
    "p_bonferroni",
    "n",
)


class TTestResult(NamedTuple):
    """A t-test: statistic ``t``, degrees of freedom ``df``, two-sided ``p``, the tested
    ``mean`` (the sample mean, the mean paired difference, or the difference of the two
    means) and the number of observations ``n`` (both samples together for Welch)."""

    t: float
    df: float
    p: float
    mean: float
    n: int


class PartialCorrelation(NamedTuple):
    """A partial Pearson correlation ``r`` with ``df`` = n − 2 − (number of covariates),
    two-sided ``p`` and the number of complete observations ``n``."""

    r: float
    df: int
    p: float
    n: int


def _two_sided_p(t: float, df: float) -> float:
    if np.isnan(t):
        return float("nan")
    return float(2.0 * _sps.t.sf(abs(t), df))


def _sample(x: ArrayLike, name: str, minimum: int = 2) -> np.ndarray:
    a = np.asarray(x, dtype=float).ravel()
    if a.size < minimum:
        raise ValueError(f"{name} needs at least {minimum} observations; got {a.size}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} contains NaN or infinite values (drop them first)")
    return a


def _ratio(num: float, den: float) -> float:
    with np.errstate(divide="ignore", invalid="ignore"):
        return float(np.float64(num) / np.float64(den))


def ttest_from_summary(
    mean: float, sd: float, n: int, *, popmean: float = 0.0
) -> Tuple[float, float]:
    """One-sample t-test from summary figures: returns (t, p), two-sided.

    t = (mean − popmean) / (sd / √n) with df = n − 1; ``sd`` is the sample standard
    deviation (ddof = 1), as in the paper's Table I (whose df column is n − 1).
    """
    n_int = int(n)
    if n_int != n or n_int < 2:
        raise ValueError(f"n must be an integer ≥ 2; got {n!r}")
    if not (np.isfinite(mean) and np.isfinite(sd) and sd >= 0):
        raise ValueError(
            f"mean must be finite and sd finite and ≥ 0; got mean={mean!r}, sd={sd!r}"
        )
    t = _ratio(float(mean) - float(popmean), float(sd) / np.sqrt(n_int))
    return t, _two_sided_p(t, n_int - 1)


def ttest_1samp(x: ArrayLike, popmean: float = 0.0) -> TTestResult:
    """One-sample t-test of ``x`` against ``popmean`` (default 0), two-sided."""
    a = _sample(x, "x")
    n = a.size
    mean = float(a.mean())
    sd = float(a.std(ddof=1))
    t, p = ttest_from_summary(mean, sd, n, popmean=popmean)
    return TTestResult(t=t, df=float(n - 1), p=p, mean=mean - float(popmean), n=n)


def paired_ttest(a: ArrayLike, b: ArrayLike) -> TTestResult:
    """Paired t-test of ``a`` against ``b`` (one-sample test of a − b against 0)."""
    x = _sample(a, "a")
    y = _sample(b, "b")
    if x.shape != y.shape:
        raise ValueError(f"paired samples must have equal length; got {x.size} and {y.size}")
    return ttest_1samp(x - y)


def welch_ttest(a: ArrayLike, b: ArrayLike) -> TTestResult:
    """Welch's two-sample t-test (unequal variances) of mean(a) − mean(b), two-sided.

    df by the Welch–Satterthwaite equation.
    """
    x = _sample(a, "a")
    y = _sample(b, "b")
    va = x.var(ddof=1) / x.size
    vb = y.var(ddof=1) / y.size
    diff = float(x.mean() - y.mean())
    t = _ratio(diff, float(np.sqrt(va + vb)))
    df = _ratio((va + vb) ** 2, va**2 / (x.size - 1) + vb**2 / (y.size - 1))
    return TTestResult(t=t, df=df, p=_two_sided_p(t, df), mean=diff, n=x.size + y.size)


def bonferroni(pvalues: ArrayLike, n_comparisons: Optional[int] = None) -> np.ndarray:
    """Bonferroni-corrected p-values: min(p · m, 1).

    m is ``n_comparisons`` or, by default, the number of non-NaN p-values given. NaN stays
    NaN.
    """
    p = np.asarray(pvalues, dtype=float)
    finite = ~np.isnan(p)
    if ((p[finite] < 0) | (p[finite] > 1)).any():
        raise ValueError("p-values must lie in [0, 1]")
    m = int(finite.sum()) if n_comparisons is None else int(n_comparisons)
    if n_comparisons is not None and (m < finite.sum() or m < 1):
        raise ValueError(
            f"n_comparisons={n_comparisons} is smaller than the {int(finite.sum())} p-values given"
        )
    return np.minimum(p * m, 1.0)


def ttest_by_condition(
    measures: pd.DataFrame,
    column: str,
    *,
    condition: Union[str, Sequence[str]] = "distance_cm",
    popmean: float = 0.0,
    n_comparisons: Optional[int] = None,
) -> pd.DataFrame:
    """One-sample t-test of ``column`` against ``popmean`` in each ``condition``.

    Missing values (e.g. excluded outliers) are dropped per condition. Returns one row per
    condition, sorted, with the paper's Table I columns (``TTEST_COLUMNS``):
    ``Condition`` (the condition value, e.g. the distance in cm), ``mean``, ``std``
    (sample SD), ``df`` (n − 1), ``t-value``, ``p-value`` (two-sided), ``p_bonferroni``
    (corrected over the conditions tested, or ``n_comparisons``) and ``n``. A condition
    with fewer than two values gets NaN statistics. With several condition columns
    (``condition=["distance_cm", "synchrony"]``) they replace ``Condition``, one row per
    cell, and the correction runs over all cells. For CIs, effect sizes and Bayes factors
    see ``rhi.stats.one_sample_tests``.
    """
    conds = [condition] if isinstance(condition, str) else list(condition)
    for c in (column, *conds):
        if c not in measures.columns:
            raise KeyError(f"no column {c!r}; columns are {', '.join(map(str, measures.columns))}")
    from .hypothesis import check_finite

    check_finite(measures, [column])
    if len(conds) > 1:
        single = ttest_by_condition(
            measures.assign(_cell=list(zip(*(measures[c] for c in conds)))),
            column,
            condition="_cell",
            popmean=popmean,
            n_comparisons=n_comparisons,
        )
        cells = pd.DataFrame(single["Condition"].tolist(), columns=conds)
        return pd.concat([cells, single.drop(columns="Condition")], axis=1)
    rows = []
    for cond, values in measures.groupby(conds[0], sort=True)[column]:
        v = values.dropna().to_numpy(dtype=float)
        n = v.size
        if n >= 2:
            r = ttest_1samp(v, popmean)
            mean, std, df, t, p = float(v.mean()), float(v.std(ddof=1)), n - 1, r.t, r.p
        else:
            mean = float(v.mean()) if n else float("nan")
            std, df, t, p = float("nan"), n - 1, float("nan"), float("nan")
        rows.append((cond, mean, std, df, t, p, n))
    out = pd.DataFrame(rows, columns=["Condition", "mean", "std", "df", "t-value", "p-value", "n"])
    out["p_bonferroni"] = bonferroni(out["p-value"].to_numpy(), n_comparisons)
    out["df"] = out["df"].astype(np.int64)
    out["n"] = out["n"].astype(np.int64)
    return out[list(TTEST_COLUMNS)]


def partial_correlation(
    data: pd.DataFrame, x: str, y: str, covar: Sequence[str]
) -> PartialCorrelation:
    """Partial Pearson correlation of ``x`` and ``y`` controlling for ``covar``.

    Both variables are regressed (least squares, with intercept) on the covariates and r is
    the Pearson correlation of the residuals; t = r √(df / (1 − r²)) with df = n − 2 − k
    (k covariates). Rows with a missing value in any of the columns are dropped.
    """
    covar = [covar] if isinstance(covar, str) else list(covar)
    cols = [x, y, *covar]
    if len(set(cols)) != len(cols):
        raise ValueError(f"x, y and covar must be distinct columns; got {cols}")
    from .hypothesis import check_finite

    check_finite(data, cols)  # ±inf: a HumanDataError naming column and row
    d = data[cols].astype(float).dropna()
    n, k = len(d), len(covar)
    df = n - 2 - k
    if df < 1:
        raise ValueError(f"need more than {k + 2} complete observations; got {n}")
    design = np.column_stack([np.ones(n), d[covar].to_numpy()])
    rx = _residual(design, d[x].to_numpy())
    ry = _residual(design, d[y].to_numpy())
    r = _ratio(float(rx @ ry), float(np.sqrt((rx @ rx) * (ry @ ry))))
    r = float(np.clip(r, -1.0, 1.0))
    if abs(r) == 1.0:
        p = 0.0
    else:
        p = _two_sided_p(r * np.sqrt(df / (1.0 - r * r)), df)
    return PartialCorrelation(r=r, df=df, p=p, n=n)


def _residual(design: np.ndarray, v: np.ndarray) -> np.ndarray:
    coef, *_ = np.linalg.lstsq(design, v, rcond=None)
    return v - design @ coef


def partial_correlations(
    measures: pd.DataFrame,
    columns: Sequence[str] = ("illusion_index", "proprioceptive_drift_mm", "visual_drift_mm"),
    *,
    by: Optional[str] = None,
) -> pd.DataFrame:
    """Partial Pearson correlation of each pair of ``columns``, controlling for the others.

    With the default three measures this is the paper's analysis: illusion index ×
    proprioceptive drift | visual drift, illusion index × visual drift | proprioceptive
    drift, proprioceptive × visual drift | illusion index. Rows with any of the columns
    missing are dropped (listwise). With ``by=None`` all rows are pooled (observations of
    one participant in several conditions are then not independent; pass
    ``by="distance_cm"`` for one set per condition, in a ``Condition`` column).

    Returns columns ``x``, ``y``, ``covar`` (comma-separated), ``n``, ``r``, ``df``,
    ``p-value``, ``method``. Beside it, ``rhi.stats.rm_correlations`` treats the
    cells of one participant as repeated measures.
    """
    columns = list(columns)
    if len(columns) < 2 or len(set(columns)) != len(columns):
        raise ValueError(f"need at least two distinct columns; got {columns}")
    missing = [c for c in columns + ([by] if by else []) if c not in measures.columns]
    if missing:
        raise KeyError(f"no column(s) {', '.join(missing)}")
    groups = [(None, measures)] if by is None else list(measures.groupby(by, sort=True))
    rows = []
    for cond, data in groups:
        for x, y in itertools.combinations(columns, 2):
            covar = [c for c in columns if c not in (x, y)]
            pc = partial_correlation(data, x, y, covar)
            row = {
                "x": x,
                "y": y,
                "covar": ", ".join(covar),
                "n": pc.n,
                "r": pc.r,
                "df": pc.df,
                "p-value": pc.p,
            }
            if by is None:
                row["method"] = (
                    "partial Pearson correlation, rows pooled over cells (the paper's; a "
                    "participant's cells are not independent observations)"
                )
            else:
                row = {"Condition": cond, **row}
                row["method"] = f"partial Pearson correlation within each {by}"
            rows.append(row)
    return pd.DataFrame(rows)
