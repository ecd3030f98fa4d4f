"""The statistics reviewers ask for, from the field's libraries, as tidy tables.

Every function returns a DataFrame with one row per test and a ``method`` column naming
the test and the library that computed it:

- ``one_sample_tests``: each measure against 0 in each cell of the design, with the
  95 % confidence interval of the mean (Student's t, full precision), Cohen's d (signed:
  mean / SD) with its exact CI, the JZS Bayes factor BF10 (Cauchy prior, r = 0.707),
  the achieved power and the N for 80 % power, and p corrected over the cells
  (``scipy.stats.ttest_1samp``, ``pingouin.bayesfactor_ttest``,
  ``statsmodels.stats.power``).
- ``contrast_tests``: two levels of a factor (e.g. synchronous vs asynchronous) in
  each cell of the other factors: paired t-test where the factor varies within
  participants (d_z and d_av, both named), Welch's t-test where it varies between
  them (d_s) (``scipy.stats``).
- ``rm_anova``: repeated-measures ANOVA over the within-participant factors (one or
  two), or the mixed ANOVA with one within and one between factor, with the
  Greenhouse–Geisser sphericity correction, Mauchly's test, partial and generalised η²
  (``pingouin.rm_anova``, ``pingouin.mixed_anova``).
- ``rm_correlation``: the repeated-measures correlation of two measures
  (``pingouin.rm_corr``, Bakdash & Marusich 2017): the common within-participant
  association, which treats the participant's cells as repeated measures rather than as
  independent observations (what a pooled correlation does).
- ``correct_pvalues``: Bonferroni, Holm, or Benjamini–Hochberg FDR
  (``statsmodels.stats.multitest.multipletests``).

For questionnaire items (ordinal scores) see ``rhi.stats.items``.

All p-values are two-sided. Only what no library does is written here: which rows form
a test, the listwise removal of incomplete participants (with a warning naming them)
and the table's layout.
"""

from __future__ import annotations

import contextlib
import itertools
import warnings
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from scipy import stats as sps

from .effects import d_confidence_interval, n_for_power, t_power
from .factors import check_factors
from .load import HumanDataError

__all__ = [
    "CORRECTIONS",
    "IncompleteDataWarning",
    "contrast_tests",
    "correct_pvalues",
    "design",
    "one_sample_tests",
    "rm_anova",
    "rm_correlation",
    "rm_correlations",
]

#: Multiple-comparison corrections: name → statsmodels' method (None: no correction).
CORRECTIONS: Dict[str, Optional[str]] = {
    "bonferroni": "bonferroni",
    "holm": "holm",
    "fdr_bh": "fdr_bh",
    "fdr": "fdr_bh",
    "none": None,
}


class IncompleteDataWarning(UserWarning):
    """Rows or participants were left out of a test because values were missing (e.g.
    excluded as outliers); the message names them."""


def _pingouin():
    import pingouin

    return pingouin


@contextlib.contextmanager
def _quiet_library():
    """pingouin's own deprecation warnings (pandas' changing API) are not the user's."""
    with warnings.catch_warnings():
        for module in ("pingouin", "statsmodels"):
            warnings.filterwarnings("ignore", category=DeprecationWarning, module=module)
            warnings.filterwarnings("ignore", category=FutureWarning, module=module)
        yield


@_quiet_library()
def correct_pvalues(
    pvalues: ArrayLike, method: str = "bonferroni", n_comparisons: Optional[int] = None
) -> np.ndarray:
    """p-values corrected for multiple comparisons; NaN stays NaN (and is not counted).

    Parameters
    ----------
    pvalues : array_like
        The uncorrected p-values.
    method : {"bonferroni", "holm", "fdr_bh", "fdr", "none"}
        Bonferroni (min(p · m, 1)), Holm (step-down), Benjamini–Hochberg false
        discovery rate, or none; computed by
        ``statsmodels.stats.multitest.multipletests``.
    n_comparisons : int, optional
        The family's size m, which may exceed the number of p-values given (a family
        tested in parts): the tests not given count as p = 1, for Holm and FDR the most
        conservative assumption about them.

    Returns
    -------
    numpy.ndarray
        The corrected p-values, in the order given.
    """
    if method not in CORRECTIONS:
        raise ValueError(f"unknown correction {method!r}; one of {', '.join(CORRECTIONS)}")
    p = np.asarray(pvalues, dtype=float)
    finite = ~np.isnan(p)
    if ((p[finite] < 0) | (p[finite] > 1)).any():
        raise ValueError("p-values must lie in [0, 1]")
    k = int(finite.sum())
    m = k if n_comparisons is None else int(n_comparisons)
    if n_comparisons is not None and (m < k or m < 1):
        raise ValueError(f"n_comparisons={n_comparisons} is smaller than the {k} p-values given")
    out = p.copy()
    sm_method = CORRECTIONS[method]
    if sm_method is None or k == 0:
        return out
    from statsmodels.stats.multitest import multipletests

    padded = np.concatenate([p[finite], np.ones(m - k)])
    out[finite] = multipletests(padded, method=sm_method)[1][:k]
    return out


def _correction_label(method: str, m: int, family: str) -> str:
    if CORRECTIONS[method] is None:
        return "none"
    return f"{CORRECTIONS[method]} over {m} {family}"


def design(measures: pd.DataFrame, factors: Sequence[str], subject: str = "participant") -> Dict[str, str]:
    """Each factor's role: ``within`` when some participant has more than one of its
    levels, else ``between``."""
    out = {}
    for f in factors:
        levels = measures.groupby(subject, sort=False)[f].nunique()
        out[f] = "within" if (levels > 1).any() else "between"
    return out


def _bf10(t: float, n: int, ny: Optional[int] = None, paired: bool = False) -> float:
    if not np.isfinite(t):
        return float("nan")
    pg = _pingouin()
    if ny is None or paired:
        return float(pg.bayesfactor_ttest(t, n, paired=paired))
    return float(pg.bayesfactor_ttest(t, n, ny))


def _cells(data: pd.DataFrame, factors: Sequence[str]):
    if not factors:
        yield {}, data
        return
    for key, rows in data.groupby(list(factors), sort=True):
        key = key if isinstance(key, tuple) else (key,)
        yield dict(zip(factors, key)), rows


def _measure_columns(measures: pd.DataFrame, columns: Optional[Sequence[str]]) -> List[str]:
    from .exclusion import MEASURES

    if columns is None:
        columns = [c for c in MEASURES if c in measures.columns]
    if isinstance(columns, str):
        columns = [columns]
    absent = [c for c in columns if c not in measures.columns]
    if absent:
        raise KeyError(
            f"no column(s) {', '.join(map(repr, absent))}; columns are "
            f"{', '.join(map(str, measures.columns))}"
        )
    return list(columns)


def check_finite(measures: pd.DataFrame, columns: Sequence[str]) -> None:
    """A ``HumanDataError`` naming the column and row (from 1) of the first infinite
    value: NaN means missing (e.g. excluded), ±inf is a mistake."""
    for column in columns:
        v = pd.to_numeric(measures[column], errors="coerce").to_numpy(dtype=float)
        bad = np.isinf(v)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise HumanDataError(
                f"{v[i]!r} is not a finite value (NaN marks a missing one)",
                path="<DataFrame>",
                column=str(column),
                row=i + 1,
            )


def _values(values: pd.Series) -> np.ndarray:
    v = values.to_numpy(dtype=float)
    return v[~np.isnan(v)]


@_quiet_library()
def one_sample_tests(
    measures: pd.DataFrame,
    columns: Optional[Sequence[str]] = None,
    *,
    factors: Optional[Sequence[str]] = None,
    popmean: float = 0.0,
    correction: str = "bonferroni",
    n_comparisons: Optional[int] = None,
    alpha: float = 0.05,
) -> pd.DataFrame:
    """One-sample t-test of each measure against ``popmean`` in each cell of the design.

    Parameters
    ----------
    measures : pandas.DataFrame
        One row per participant and cell (see ``rhi.stats.participant_measures``).
    columns : sequence of str, optional
        The measures (default those of ``rhi.stats.MEASURES`` present).
    factors : sequence of str, optional
        The cells (default ``distance_cm`` and, if present, ``synchrony``).
    popmean : float
        The value tested against (0: no drift).
    correction : {"bonferroni", "holm", "fdr_bh", "none"}
        Over all cells of one measure (the paper: Bonferroni over its six distances),
        or over ``n_comparisons`` tests; the ``correction`` column says which.
    n_comparisons : int, optional
        The size of the family, if larger than the cells given.
    alpha : float
        The level of the power columns (uncorrected).

    Returns
    -------
    pandas.DataFrame
        One row per measure and cell: ``measure``, the factors, ``n``, ``mean``,
        ``sd``, ``sem``, ``ci95_low``, ``ci95_high`` (the 95 % CI of the mean, Student's
        t, full precision), ``t``, ``df``, ``p`` (two-sided; ``scipy.stats.ttest_1samp``),
        ``p_corrected``, ``correction``, ``cohen_d`` ((mean − popmean) / SD, signed),
        ``d_ci95_low``, ``d_ci95_high`` (its exact CI, noncentral t), ``bf10`` (JZS,
        r = 0.707; ``pingouin.bayesfactor_ttest``), ``achieved_power`` (of an effect as
        large as observed, at ``alpha``), ``n_for_80_power`` (participants for 80 %
        power at the observed d), ``method``. Missing values (excluded outliers) are
        left out of their cell; a cell with fewer than two values gets NaN statistics.
    """
    factors = list(check_factors(factors, measures.columns))
    columns = _measure_columns(measures, columns)
    check_finite(measures, columns)
    nan = float("nan")
    tables = []
    for col in columns:
        rows = []
        for key, cell in _cells(measures, factors):
            v = _values(cell[col])
            n = v.size
            row: Dict[str, object] = {"measure": col, **key, "n": n}
            row["mean"] = float(v.mean()) if n else nan
            sd = float(v.std(ddof=1)) if n >= 2 else nan
            if n >= 2 and sd > 0:
                r = sps.ttest_1samp(v, float(popmean))
                ci = r.confidence_interval(0.95)
                t = float(r.statistic)
                d = (float(v.mean()) - popmean) / sd
                d_lo, d_hi = d_confidence_interval(t, n - 1, 1.0 / np.sqrt(n))
                row.update(
                    sd=sd,
                    sem=sd / np.sqrt(n),
                    ci95_low=float(ci.low),
                    ci95_high=float(ci.high),
                    t=t,
                    df=float(n - 1),
                    p=float(r.pvalue),
                    cohen_d=d,
                    d_ci95_low=d_lo,
                    d_ci95_high=d_hi,
                    bf10=_bf10(t, n),
                    achieved_power=t_power(d, n, alpha=alpha),
                    n_for_80_power=n_for_power(d, alpha=alpha),
                )
            else:
                row.update(sd=sd, sem=sd / np.sqrt(n) if n >= 2 else nan, ci95_low=nan,
                           ci95_high=nan, t=nan, df=nan, p=nan, cohen_d=nan, d_ci95_low=nan,
                           d_ci95_high=nan, bf10=nan, achieved_power=nan, n_for_80_power=nan)
            rows.append(row)
        table = pd.DataFrame(rows)
        m = int(table["p"].notna().sum()) if n_comparisons is None else int(n_comparisons)
        table["p_corrected"] = correct_pvalues(table["p"].to_numpy(), correction, n_comparisons)
        table["correction"] = _correction_label(correction, m, f"cells of {col}")
        table["method"] = (
            f"one-sample t-test against {popmean:g} (scipy.stats.ttest_1samp; CI Student t; "
            f"d CI noncentral t; BF10 pingouin JZS r=0.707; power statsmodels at alpha={alpha:g})"
        )
        tables.append(table)
    out = pd.concat(tables, ignore_index=True)
    order = ["measure", *factors, "n", "mean", "sd", "sem", "ci95_low", "ci95_high", "t",
             "df", "p", "p_corrected", "correction", "cohen_d", "d_ci95_low", "d_ci95_high",
             "bf10", "achieved_power", "n_for_80_power", "method"]
    return out[order]


def _col(result: pd.DataFrame, name: str) -> float:
    """A column of a pingouin result whatever its version's spelling (p-val, p_val)."""
    for c in result.columns:
        if str(c).lower().replace("-", "_") == name.lower():
            return result[c].iloc[0]
    raise KeyError(name)


@_quiet_library()
def contrast_tests(
    measures: pd.DataFrame,
    columns: Optional[Sequence[str]] = None,
    *,
    factor: str = "synchrony",
    levels: Optional[Tuple[object, object]] = None,
    factors: Optional[Sequence[str]] = None,
    correction: str = "bonferroni",
    n_comparisons: Optional[int] = None,
    subject: str = "participant",
    alpha: float = 0.05,
) -> pd.DataFrame:
    """Level a − level b of ``factor`` in each cell of the other factors.

    Parameters
    ----------
    measures : pandas.DataFrame
        One row per participant and cell.
    columns : sequence of str, optional
        The measures (default those of ``rhi.stats.MEASURES`` present).
    factor : str
        The factor whose two levels are compared.
    levels : (a, b), optional
        The two levels (default the factor's two, synchronous before asynchronous
        for ``synchrony``; a factor with more levels needs them named).
    factors : sequence of str, optional
        The design (default ``distance_cm`` and, if present, ``synchrony``).
    correction : {"bonferroni", "holm", "fdr_bh", "none"}
        Over the cells of one measure.
    n_comparisons : int, optional
        The size of the family.
    subject : str
        The participant column.
    alpha : float
        The level of the power columns.

    Returns
    -------
    pandas.DataFrame
        One row per measure and cell of the other factors: ``measure``, the other
        factors, ``factor``, ``level_a``, ``level_b``, ``n_a``, ``n_b``, ``mean_a``,
        ``mean_b``, ``difference`` (mean a − mean b), ``ci95_low``, ``ci95_high`` (95 %
        CI of the difference, full precision), ``t``, ``df``, ``p``, ``p_corrected``,
        ``correction``, ``cohen_d`` and ``cohen_d_kind`` (``d_z`` paired, ``d_s``
        between), ``d_z``, ``d_av`` (paired; NaN between), ``d_s`` (between; NaN
        paired), ``d_ci95_low``/``d_ci95_high`` (exact CI of ``cohen_d``), ``bf10``,
        ``achieved_power``, ``n_for_80_power`` (pairs; per group between), ``method``.

    Notes
    -----
    Where the factor varies within participants: a paired t-test
    (``scipy.stats.ttest_rel``) over the participants with both values in that cell
    (the others are left out, with an ``IncompleteDataWarning``); where it varies
    between participants: Welch's t-test (``scipy.stats.ttest_ind(equal_var=False)``).
    d_z = mean difference / SD of the differences; d_av = mean difference /
    √((SD_a² + SD_b²)/2) (Cumming 2012, pingouin's paired d); d_s = difference / pooled
    SD.
    """
    factors = list(check_factors(factors, measures.columns))
    if factor not in factors:
        factors.append(factor)
    if factor not in measures.columns:
        raise KeyError(f"no factor column {factor!r}")
    columns = _measure_columns(measures, columns)
    check_finite(measures, columns)
    present = list(pd.unique(measures[factor]))
    if levels is None:
        if factor == "synchrony":
            present.sort(key=lambda v: (v != "synchronous", str(v)))
        if len(present) != 2:
            raise ValueError(
                f"factor {factor!r} has {len(present)} levels ({', '.join(map(str, present))}); "
                "name the two to compare with levels=(a, b)"
            )
        levels = (present[0], present[1])
    a_level, b_level = levels
    for lv in levels:
        if lv not in present:
            raise ValueError(f"factor {factor!r} has no level {lv!r}; levels: {present}")
    within = design(measures, [factor], subject)[factor] == "within"
    others = [f for f in factors if f != factor]
    nan = float("nan")
    tables = []
    for col in columns:
        rows = []
        for key, cell in _cells(measures, others):
            a = cell[cell[factor] == a_level]
            b = cell[cell[factor] == b_level]
            row: Dict[str, object] = {"measure": col, **key, "factor": factor,
                                      "level_a": a_level, "level_b": b_level}
            if within:
                pairs = a.set_index(subject)[col].to_frame("a").join(
                    b.set_index(subject)[col].to_frame("b"), how="outer"
                )
                gone = pairs[pairs.isna().any(axis=1)].index.tolist()
                if gone:
                    where = ", ".join(f"{k}={v}" for k, v in key.items()) or "all cells"
                    warnings.warn(
                        f"{col} ({where}): {a_level} vs {b_level} leaves out participant(s) "
                        f"{', '.join(map(str, gone))} (a value missing, e.g. excluded)",
                        IncompleteDataWarning,
                        stacklevel=2,
                    )
                pairs = pairs.dropna()
                x, y = pairs["a"].to_numpy(float), pairs["b"].to_numpy(float)
                ok = len(x) >= 2 and np.std(x - y) > 0
                method = ("paired t-test (scipy.stats.ttest_rel; d_z CI noncentral t; BF10 "
                          f"pingouin JZS r=0.707; power statsmodels at alpha={alpha:g})")
            else:
                x = a[col].dropna().to_numpy(float)
                y = b[col].dropna().to_numpy(float)
                ok = len(x) >= 2 and len(y) >= 2 and (np.var(x) + np.var(y)) > 0
                method = ("Welch t-test (scipy.stats.ttest_ind, equal_var=False; d_s CI "
                          f"noncentral t; BF10 pingouin JZS r=0.707; power statsmodels at alpha={alpha:g})")
            row.update(n_a=len(x), n_b=len(y))
            row.update(mean_a=float(np.mean(x)) if len(x) else nan,
                       mean_b=float(np.mean(y)) if len(y) else nan)
            row["difference"] = row["mean_a"] - row["mean_b"]  # type: ignore[operator]
            stats_row: Dict[str, object] = dict(
                ci95_low=nan, ci95_high=nan, t=nan, df=nan, p=nan, cohen_d=nan,
                cohen_d_kind="d_z" if within else "d_s", d_z=nan, d_av=nan, d_s=nan,
                d_ci95_low=nan, d_ci95_high=nan, bf10=nan, achieved_power=nan,
                n_for_80_power=nan,
            )
            if ok and within:
                r = sps.ttest_rel(x, y)
                ci = r.confidence_interval(0.95)
                t, n = float(r.statistic), len(x)
                diff = x - y
                d_z = float(diff.mean() / diff.std(ddof=1))
                d_av = float(diff.mean() / np.sqrt((x.var(ddof=1) + y.var(ddof=1)) / 2.0))
                lo, hi = d_confidence_interval(t, n - 1, 1.0 / np.sqrt(n))
                stats_row.update(
                    ci95_low=float(ci.low), ci95_high=float(ci.high), t=t, df=float(n - 1),
                    p=float(r.pvalue), cohen_d=d_z, d_z=d_z, d_av=d_av, d_ci95_low=lo,
                    d_ci95_high=hi, bf10=_bf10(t, n, paired=True),
                    achieved_power=t_power(d_z, n, alpha=alpha, kind="paired"),
                    n_for_80_power=n_for_power(d_z, alpha=alpha, kind="paired"),
                )
            elif ok:
                r = sps.ttest_ind(x, y, equal_var=False)
                ci = r.confidence_interval(0.95)
                t, n1, n2 = float(r.statistic), len(x), len(y)
                pooled = np.sqrt(((n1 - 1) * x.var(ddof=1) + (n2 - 1) * y.var(ddof=1)) / (n1 + n2 - 2))
                d_s = float((x.mean() - y.mean()) / pooled)
                # The exact CI of d_s is that of Student's t on n1 + n2 − 2 df.
                t_student = d_s / np.sqrt(1.0 / n1 + 1.0 / n2)
                lo, hi = d_confidence_interval(t_student, n1 + n2 - 2, np.sqrt(1.0 / n1 + 1.0 / n2))
                stats_row.update(
                    ci95_low=float(ci.low), ci95_high=float(ci.high), t=t, df=float(r.df),
                    p=float(r.pvalue), cohen_d=d_s, d_s=d_s, d_ci95_low=lo, d_ci95_high=hi,
                    bf10=_bf10(t, n1, n2),
                    achieved_power=t_power(d_s, n1, alpha=alpha, kind="two-sample", n2=n2),
                    n_for_80_power=n_for_power(d_s, alpha=alpha, kind="two-sample", ratio=n2 / n1),
                )
            row.update(stats_row)
            row["method"] = method
            rows.append(row)
        table = pd.DataFrame(rows)
        m = int(table["p"].notna().sum()) if n_comparisons is None else int(n_comparisons)
        table["p_corrected"] = correct_pvalues(table["p"].to_numpy(), correction, n_comparisons)
        table["correction"] = _correction_label(correction, m, f"cells of {col}")
        tables.append(table)
    out = pd.concat(tables, ignore_index=True)
    order = ["measure", *others, "factor", "level_a", "level_b", "n_a", "n_b", "mean_a",
             "mean_b", "difference", "ci95_low", "ci95_high", "t", "df", "p", "p_corrected",
             "correction", "cohen_d", "cohen_d_kind", "d_z", "d_av", "d_s", "d_ci95_low",
             "d_ci95_high", "bf10", "achieved_power", "n_for_80_power", "method"]
    return out[order]


def _complete(
    measures: pd.DataFrame, column: str, within: Sequence[str], subject: str
) -> pd.DataFrame:
    """Participants with a value in every within cell (listwise); the others are named in
    a warning."""
    data = measures[[subject, *within, column]].copy()
    check_finite(data, [column])
    cells = data[list(within)].drop_duplicates()
    n_cells = len(cells)
    have = data.dropna(subset=[column]).groupby(subject, sort=False).size()
    complete = have[have == n_cells].index
    gone = sorted(set(data[subject]) - set(complete), key=str)
    if gone:
        warnings.warn(
            f"{column}: rm-ANOVA leaves out participant(s) {', '.join(map(str, gone))} "
            f"(not every cell of {' × '.join(within)} has a value, e.g. after exclusion)",
            IncompleteDataWarning,
            stacklevel=3,
        )
    return measures[measures[subject].isin(complete)].dropna(subset=[column])


@_quiet_library()
def rm_anova(
    measures: pd.DataFrame,
    columns: Optional[Sequence[str]] = None,
    *,
    within: Optional[Sequence[str]] = None,
    between: Optional[Sequence[str]] = None,
    factors: Optional[Sequence[str]] = None,
    subject: str = "participant",
) -> pd.DataFrame:
    """Repeated-measures (or mixed) ANOVA of each measure over the design's factors.

    Parameters
    ----------
    measures : pandas.DataFrame
        One row per participant and cell.
    columns : sequence of str, optional
        The measures (default those of ``rhi.stats.MEASURES`` present).
    within, between : sequence of str, optional
        The factors by role. By default each of ``factors`` is ``within`` when it varies
        within participants (see ``design``).
    factors : sequence of str, optional
        The design when the roles are not given (default ``distance_cm`` and, if
        present, ``synchrony``).
    subject : str
        The participant column.

    Returns
    -------
    pandas.DataFrame
        One row per measure and effect: ``measure``, ``source`` (a factor, or
        ``a * b`` for the interaction), ``df1``, ``df2``, ``F``, ``p`` (uncorrected),
        ``eps`` (Greenhouse–Geisser ε), ``p_gg`` (the sphericity-corrected p: F on
        ε·df1, ε·df2; equal to p for one degree of freedom), ``sphericity_W``,
        ``sphericity_p`` (Mauchly's test), ``eta2_partial`` (partial η² =
        SS_effect / (SS_effect + SS_error of that effect)), ``eta2_generalised``
        (generalised η², Olejnik & Algina 2003, Bakeman 2005: comparable across within
        and between designs; in a between-only design of manipulated factors equal to
        the partial), ``effect_size`` and ``effect_size_kind`` (pingouin's default of
        the design: ``ng2`` within, ``np2`` mixed and between), ``n_participants``,
        ``method``.

    Raises
    ------
    ValueError
        A design pingouin does not analyse (more than two within factors, or more than
        one between factor beside a within one).

    Notes
    -----
    Supported, as pingouin computes them: one or two within factors
    (``pingouin.rm_anova``), one within and one between factor
    (``pingouin.mixed_anova``), between factors only (``pingouin.anova``).
    Participants without a value in every within cell (e.g. after exclusion) are left
    out, with an ``IncompleteDataWarning`` naming them.
    """
    pg = _pingouin()
    columns = _measure_columns(measures, columns)
    if within is None and between is None:
        f = list(check_factors(factors, measures.columns))
        roles = design(measures, f, subject)
        within = [x for x in f if roles[x] == "within"]
        between = [x for x in f if roles[x] == "between"]
    within = list(within or [])
    between = list(between or [])
    tables = []
    for col in columns:
        if len(within) in (1, 2) and not between:
            data = _complete(measures, col, within, subject)
            w = within if len(within) > 1 else within[0]
            r = pg.rm_anova(data, dv=col, within=w, subject=subject, correction=True, effsize="ng2")
            r["np2"] = _column(pg.rm_anova(data, dv=col, within=w, subject=subject, correction=True,
                                           effsize="np2"), "np2", len(r))
            method = f"repeated-measures ANOVA over {' × '.join(within)} (pingouin.rm_anova, Greenhouse–Geisser)"
            kind = "ng2"
        elif len(within) == 1 and len(between) == 1:
            data = _complete(measures, col, within, subject)
            r = pg.mixed_anova(data, dv=col, within=within[0], between=between[0],
                               subject=subject, correction=True, effsize="np2")
            r["ng2"] = _column(pg.mixed_anova(data, dv=col, within=within[0], between=between[0],
                                              subject=subject, correction=True, effsize="ng2"), "ng2", len(r))
            method = (f"mixed ANOVA, {within[0]} within × {between[0]} between "
                      "(pingouin.mixed_anova, Greenhouse–Geisser)")
            kind = "np2"
        elif not within and between:
            data = measures.dropna(subset=[col])
            r = pg.anova(data, dv=col, between=between if len(between) > 1 else between[0])
            # All factors between (and manipulated): generalised η² is the partial one.
            r["ng2"] = _column(r, "np2", len(r))
            method = f"ANOVA over {' × '.join(between)} (pingouin.anova)"
            kind = "np2"
        else:
            raise ValueError(
                f"rm_anova supports one or two within factors, or one within and one between "
                f"factor (pingouin); got within={within}, between={between}"
            )
        tables.append(_anova_rows(r, col, kind, method, data[subject].nunique(), within, between))
    return pd.concat(tables, ignore_index=True)


def _column(result: pd.DataFrame, name: str, n: int) -> np.ndarray:
    """A column of a pingouin table, NaN where pingouin left it out (degenerate data)."""
    if name in result.columns and len(result) == n:
        return result[name].to_numpy(dtype=float)
    return np.full(n, np.nan)


def _anova_rows(r: pd.DataFrame, col: str, kind: str, method: str, n: int,
                within: Sequence[str], between: Sequence[str]) -> pd.DataFrame:
    norm = {str(c).lower().replace("-", "_"): c for c in r.columns}

    def get(*names: str) -> pd.Series:
        for name in names:
            if name in norm:
                return r[norm[name]].astype(float)
        return pd.Series(np.nan, index=r.index)

    source = r[norm["source"]].astype(str)
    if "interaction" in set(source.str.lower()):
        source = source.where(source.str.lower() != "interaction", " * ".join([*within, *between]))
    out = pd.DataFrame(
        {
            "measure": col,
            "source": source.to_numpy(),
            "df1": get("ddof1", "df1", "df").to_numpy(),
            "df2": get("ddof2", "df2").to_numpy(),
            "F": get("f").to_numpy(),
            "p": get("p_unc").to_numpy(),
            "eps": get("eps").to_numpy(),
            "p_gg": get("p_gg_corr").to_numpy(),
            "sphericity_W": get("w_spher").to_numpy(),
            "sphericity_p": get("p_spher").to_numpy(),
            "eta2_partial": get("np2").to_numpy(),
            "eta2_generalised": get("ng2").to_numpy(),
            "effect_size": get(kind).to_numpy(),
            "effect_size_kind": kind,
            "n_participants": n,
            "method": method,
        }
    )
    # A one-df effect is spherical: its corrected p is its p (pingouin leaves some NaN).
    one = (out["df1"] == 1) & out["p_gg"].isna() & out["source"].isin(within)
    out.loc[one, "p_gg"] = out.loc[one, "p"]
    out.loc[one, "eps"] = 1.0
    if "df2" in out and out["df2"].isna().all() and "residual" in set(source.str.lower()):
        resid = out["source"].str.lower() == "residual"
        out["df2"] = float(out.loc[resid, "df1"].iloc[0])
        out = out[~resid]
    return out.reset_index(drop=True)


@_quiet_library()
def rm_correlation(
    measures: pd.DataFrame, x: str, y: str, *, subject: str = "participant"
) -> pd.DataFrame:
    """Repeated-measures correlation of ``x`` and ``y`` (``pingouin.rm_corr``): one row
    with ``x``, ``y``, ``n`` (observations), ``n_participants``, ``r``, ``df``
    (N − participants − 1), ``p``, ``ci95_low``, ``ci95_high``, ``method``. Rows with
    either value missing are left out."""
    pg = _pingouin()
    for c in (x, y):
        if c not in measures.columns:
            raise KeyError(f"no column {c!r}")
    check_finite(measures, [x, y])
    data = measures[[subject, x, y]].dropna()
    # rm_corr needs at least two observations per participant to use them.
    counts = data.groupby(subject)[x].transform("size")
    data = data[counts >= 2]
    r = pg.rm_corr(data=data, x=x, y=y, subject=subject)
    ci = np.asarray(r["CI95"].iloc[0], dtype=float)
    return pd.DataFrame(
        [
            {
                "x": x,
                "y": y,
                "n": len(data),
                "n_participants": data[subject].nunique(),
                "r": float(r["r"].iloc[0]),
                "df": float(r["dof"].iloc[0]),
                "p": float(_col(r, "pval")),
                "ci95_low": float(ci[0]),
                "ci95_high": float(ci[1]),
                "method": "repeated-measures correlation (pingouin.rm_corr)",
            }
        ]
    )


def rm_correlations(
    measures: pd.DataFrame,
    columns: Sequence[str] = ("illusion_index", "proprioceptive_drift_mm", "visual_drift_mm"),
    *,
    subject: str = "participant",
) -> pd.DataFrame:
    """``rm_correlation`` of each pair of ``columns``, one row per pair."""
    rows = [rm_correlation(measures, a, b, subject=subject) for a, b in itertools.combinations(columns, 2)]
    return pd.concat(rows, ignore_index=True)
