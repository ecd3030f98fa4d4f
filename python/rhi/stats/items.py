"""Non-parametric tests of questionnaire items (ordinal scores, e.g. a Likert scale).

A questionnaire statement is answered on an ordinal scale; its scores are not interval
data and are often tied. ``item_tests`` therefore tests every statement with rank
tests, each computed by pingouin (on scipy):

- against the scale's midpoint (neither agree nor disagree), in each cell of the design:
  the Wilcoxon signed-rank test of score − midpoint (``pingouin.wilcoxon``), with the
  matched-pairs rank-biserial correlation (Kerby 2014) as effect size;
- between the two levels of a within-participant factor (e.g. synchronous vs
  asynchronous), in each cell of the other factors: the paired Wilcoxon signed-rank
  test;
- across the three or more levels of a within-participant factor (e.g. the distances):
  the Friedman test (``pingouin.friedman``), with Kendall's W (tie-corrected);
- between the groups of a between-participant factor: the Mann–Whitney U test (two
  groups, ``pingouin.mwu``, rank-biserial r) or the Kruskal–Wallis H test (three or more,
  ``pingouin.kruskal``).

Zero differences are dropped (Wilcoxon's method). The signed-rank p-value is exact for
up to 50 differences without ties or zeros, else the normal approximation with tie and
continuity correction (as SPSS and R's ``wilcox.test`` do; scipy's default would run a
permutation test there, minutes for a questionnaire). The correction for multiple
comparisons runs over all statements and cells of one kind of test.
"""

from __future__ import annotations

import warnings
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
import pandas as pd

from .factors import check_factors
from .hypothesis import (
    IncompleteDataWarning,
    _cells,
    _correction_label,
    _pingouin,
    _quiet_library,
    correct_pvalues,
    design,
)

__all__ = ["ITEM_TEST_COLUMNS", "item_tests"]

#: The columns of ``item_tests``, the design's factors inserted after ``statement``.
ITEM_TEST_COLUMNS: Tuple[str, ...] = (
    "statement",
    "test",
    "factor",
    "levels",
    "n",
    "median",
    "median_a",
    "median_b",
    "statistic",
    "statistic_name",
    "df",
    "p",
    "p_corrected",
    "correction",
    "effect_size",
    "effect_size_kind",
    "method",
)


def _midpoint(score_range: Optional[Tuple[float, float]], midpoint: Optional[float]) -> float:
    if midpoint is not None:
        return float(midpoint)
    if score_range is None:
        raise ValueError(
            "item_tests needs the scale's midpoint: give score_range=(low, high) (e.g. (1, 7)) "
            "or midpoint="
        )
    return (float(score_range[0]) + float(score_range[1])) / 2.0


@_quiet_library()
def item_tests(
    questionnaire: pd.DataFrame,
    *,
    factors: Optional[Sequence[str]] = None,
    statements: Optional[Sequence[str]] = None,
    score_range: Optional[Tuple[float, float]] = None,
    midpoint: Optional[float] = None,
    correction: str = "holm",
    subject: str = "participant",
) -> pd.DataFrame:
    """Rank tests of every questionnaire statement (see the module documentation).

    Parameters
    ----------
    questionnaire : pandas.DataFrame
        The long questionnaire (``participant``, the factors, ``statement``,
        ``score``), e.g. ``rhi.stats.HumanExperiment.questionnaire``.
    factors : sequence of str, optional
        The design (default ``distance_cm`` and, if present, ``synchrony``); each
        factor's role (within or between participants) is found from the data.
    statements : sequence of str, optional
        The statements to test (default all, in natural order: S2 before S10).
    score_range : (float, float), optional
        The scale; its midpoint is the value of "neither agree nor disagree".
    midpoint : float, optional
        The neutral value, if not the scale's midpoint.
    correction : {"holm", "bonferroni", "fdr_bh", "none"}
        Over all statements and cells of one kind of test.
    subject : str
        The participant column.

    Returns
    -------
    pandas.DataFrame
        One row per test: ``statement``, the factors (the cell; NaN for the factor
        tested), ``test`` (``signed-rank vs midpoint``, ``signed-rank paired``,
        ``Friedman``, ``Mann-Whitney``, ``Kruskal-Wallis``), ``factor`` and ``levels``
        (what was compared), ``n`` (participants), ``median`` (of the cell, or of the
        differences for a paired test), ``median_a``/``median_b`` (the two levels),
        ``statistic`` and ``statistic_name`` (W, Q, U, H), ``df``, ``p`` (two-sided),
        ``p_corrected``, ``correction``, ``effect_size`` and ``effect_size_kind``
        (rank-biserial r, Kendall's W), ``method``.
    """
    pg = _pingouin()
    factors = list(check_factors(factors, questionnaire.columns))
    mid = _midpoint(score_range, midpoint)
    q = questionnaire
    for c in (subject, "statement", "score", *factors):
        if c not in q.columns:
            raise KeyError(f"the questionnaire has no column {c!r}; it has {list(q.columns)}")
    present = list(pd.unique(q["statement"].astype(str)))
    if statements is None:
        from .illusion import _natural

        statements = sorted(present, key=_natural)
    absent = [s for s in statements if s not in present]
    if absent:
        raise KeyError(f"no statement(s) {', '.join(absent)}; the questionnaire has {', '.join(present)}")
    roles = design(q.drop_duplicates([subject, *factors]), factors, subject) if factors else {}
    rows: List[Dict[str, object]] = []
    nan = float("nan")
    for st in statements:
        data = q[q["statement"].astype(str) == st]
        # Against the midpoint, per cell.
        for key, cell in _cells(data, factors):
            v = cell["score"].to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            row = _row(st, key, "signed-rank vs midpoint", None, f"midpoint {mid:g}", len(v))
            row["median"] = float(np.median(v)) if len(v) else nan
            if len(v) >= 2 and np.any(v != mid):
                r = pg.wilcoxon(v - mid, method=_signed_rank_method(v - mid))
                row.update(statistic=float(r["W_val"].iloc[0]), statistic_name="W",
                           p=float(r["p_val"].iloc[0]), effect_size=float(r["RBC"].iloc[0]),
                           effect_size_kind="rank-biserial r (matched pairs)")
            row["method"] = f"Wilcoxon signed-rank test of score − {mid:g} (pingouin.wilcoxon)"
            rows.append(row)
        for f in factors:
            levels = list(pd.unique(data[f]))
            if f == "synchrony":
                levels.sort(key=lambda v: (v != "synchronous", str(v)))
            if len(levels) < 2:
                continue
            others = [g for g in factors if g != f]
            for key, cell in _cells(data, others):
                if roles.get(f) == "within":
                    wide = cell.pivot_table(index=subject, columns=f, values="score", aggfunc="mean")
                    wide = wide.reindex(columns=levels)
                    gone = wide.index[wide.isna().any(axis=1)].tolist()
                    if gone:
                        where = ", ".join(f"{k}={v}" for k, v in key.items()) or "all cells"
                        warnings.warn(
                            f"item_tests: {st} ({where}) across {f} leaves out participant(s) "
                            f"{', '.join(map(str, gone))} (an answer missing)",
                            IncompleteDataWarning,
                            stacklevel=3,
                        )
                    wide = wide.dropna()
                    rows.append(_within(pg, st, key, f, levels, wide))
                else:
                    groups = [cell.loc[cell[f] == lv, "score"].dropna().to_numpy(float) for lv in levels]
                    rows.append(_between(pg, st, key, f, levels, groups, cell, subject))
    out = pd.DataFrame(rows)
    out["p_corrected"] = np.nan
    out["correction"] = ""
    for test, idx in out.groupby("test", sort=False).groups.items():
        p = out.loc[idx, "p"].to_numpy(dtype=float)
        out.loc[idx, "p_corrected"] = correct_pvalues(p, correction)
        out.loc[idx, "correction"] = _correction_label(
            correction, int(np.isfinite(p).sum()), f"{test} tests (statements × cells)"
        )
    cols = list(ITEM_TEST_COLUMNS)
    cols[1:1] = factors
    for c in cols:
        if c not in out.columns:
            out[c] = nan
    return out[cols]


def _signed_rank_method(d: np.ndarray) -> str:
    """``exact`` for up to 50 differences without zeros or ties, else ``approx``."""
    nonzero = np.abs(d[d != 0])
    exact = nonzero.size == d.size and d.size <= 50 and np.unique(nonzero).size == nonzero.size
    return "exact" if exact else "approx"


def _row(statement: str, key: Dict[str, object], test: str, factor: Optional[str], levels: str,
         n: int) -> Dict[str, object]:
    nan = float("nan")
    return {"statement": statement, **key, "test": test, "factor": factor, "levels": levels,
            "n": n, "median": nan, "median_a": nan, "median_b": nan, "statistic": nan,
            "statistic_name": "", "df": nan, "p": nan, "effect_size": nan,
            "effect_size_kind": "", "method": ""}


def _within(pg, st: str, key: Dict[str, object], f: str, levels: list, wide: pd.DataFrame) -> Dict[str, object]:
    n = len(wide)
    if len(levels) == 2:
        a, b = wide[levels[0]].to_numpy(float), wide[levels[1]].to_numpy(float)
        row = _row(st, key, "signed-rank paired", f, f"{levels[0]} − {levels[1]}", n)
        row.update(median=float(np.median(a - b)) if n else float("nan"),
                   median_a=float(np.median(a)) if n else float("nan"),
                   median_b=float(np.median(b)) if n else float("nan"))
        if n >= 2 and np.any(a != b):
            r = pg.wilcoxon(a, b, method=_signed_rank_method(a - b))
            row.update(statistic=float(r["W_val"].iloc[0]), statistic_name="W",
                       p=float(r["p_val"].iloc[0]), effect_size=float(r["RBC"].iloc[0]),
                       effect_size_kind="rank-biserial r (matched pairs)")
        row["method"] = f"Wilcoxon signed-rank test, paired over {f} (pingouin.wilcoxon)"
        return row
    row = _row(st, key, "Friedman", f, ", ".join(map(str, levels)), n)
    if n >= 2 and np.ptp(wide.to_numpy(float)) > 0:
        long = wide.reset_index().melt(id_vars=wide.index.name, var_name=f, value_name="score")
        r = pg.friedman(long, dv="score", within=f, subject=wide.index.name)
        row.update(statistic=float(r["Q"].iloc[0]), statistic_name="Q (chi-square)",
                   df=float(r["ddof1"].iloc[0]), p=float(r["p_unc"].iloc[0]),
                   effect_size=float(r["W"].iloc[0]), effect_size_kind="Kendall's W (tie-corrected)")
    row["method"] = f"Friedman test across {f} (pingouin.friedman, chi-square)"
    return row


def _between(pg, st: str, key: Dict[str, object], f: str, levels: list, groups: list,
             cell: pd.DataFrame, subject: str) -> Dict[str, object]:
    n = int(cell.dropna(subset=["score"])[subject].nunique())
    if len(levels) == 2:
        a, b = groups
        row = _row(st, key, "Mann-Whitney", f, f"{levels[0]} vs {levels[1]}", n)
        row.update(median_a=float(np.median(a)) if len(a) else float("nan"),
                   median_b=float(np.median(b)) if len(b) else float("nan"))
        if len(a) >= 2 and len(b) >= 2:
            r = pg.mwu(a, b)
            row.update(statistic=float(r["U_val"].iloc[0]), statistic_name="U",
                       p=float(r["p_val"].iloc[0]), effect_size=float(r["RBC"].iloc[0]),
                       effect_size_kind="rank-biserial r")
        row["method"] = f"Mann-Whitney U test between the {f} groups (pingouin.mwu)"
        return row
    row = _row(st, key, "Kruskal-Wallis", f, ", ".join(map(str, levels)), n)
    if all(len(g) >= 2 for g in groups):
        long = cell.dropna(subset=["score"])
        r = pg.kruskal(long, dv="score", between=f)
        row.update(statistic=float(r["H"].iloc[0]), statistic_name="H", df=float(r["ddof1"].iloc[0]),
                   p=float(r["p_unc"].iloc[0]))
    row["method"] = f"Kruskal-Wallis H test between the {f} groups (pingouin.kruskal)"
    return row
