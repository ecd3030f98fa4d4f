"""t-tests, Bonferroni and partial correlations against scipy and pingouin."""

import itertools

import numpy as np
import pandas as pd
import pingouin
import pytest
from scipy import stats

import rhi.stats as rs

RTOL = 1e-12


@pytest.mark.parametrize("n,popmean", [(2, 0.0), (7, 0.0), (20, 3.5), (200, -1.0)])
def test_ttest_1samp_equals_scipy(n, popmean):
    x = np.random.default_rng(n).normal(1.0, 2.0, n)
    ref = stats.ttest_1samp(x, popmean)
    r = rs.ttest_1samp(x, popmean)
    assert r.t == pytest.approx(ref.statistic, rel=RTOL)
    assert r.p == pytest.approx(ref.pvalue, rel=RTOL)
    assert r.df == ref.df == n - 1
    assert r.n == n
    assert r.mean == pytest.approx(x.mean() - popmean, rel=RTOL)


def test_paired_ttest_equals_scipy():
    rng = np.random.default_rng(1)
    a = rng.normal(0.5, 1.0, 30)
    b = a + rng.normal(-0.3, 0.7, 30)
    ref = stats.ttest_rel(a, b)
    r = rs.paired_ttest(a, b)
    assert r.t == pytest.approx(ref.statistic, rel=RTOL)
    assert r.p == pytest.approx(ref.pvalue, rel=RTOL)
    assert r.df == ref.df == 29
    with pytest.raises(ValueError):
        rs.paired_ttest(a, b[:-1])


@pytest.mark.parametrize("na,nb", [(5, 9), (25, 25), (40, 12)])
def test_welch_ttest_equals_scipy(na, nb):
    rng = np.random.default_rng(na * nb)
    a = rng.normal(0.0, 1.0, na)
    b = rng.normal(0.4, 3.0, nb)
    ref = stats.ttest_ind(a, b, equal_var=False)
    r = rs.welch_ttest(a, b)
    assert r.t == pytest.approx(ref.statistic, rel=RTOL)
    assert r.p == pytest.approx(ref.pvalue, rel=RTOL)
    assert r.df == pytest.approx(ref.df, rel=RTOL)


def test_ttests_reject_nan_and_tiny_samples():
    with pytest.raises(ValueError):
        rs.ttest_1samp([1.0, np.nan, 2.0])
    with pytest.raises(ValueError):
        rs.ttest_1samp([1.0])


def test_bonferroni_by_hand_and_pingouin():
    p = np.array([0.01, 0.2, 0.5, 0.0004, np.nan])
    got = rs.bonferroni(p)
    # Four finite p-values: m = 4.
    assert np.allclose(got[:4], [0.04, 0.8, 1.0, 0.0016], rtol=1e-15, atol=0)
    assert np.isnan(got[4])
    _, ref = pingouin.multicomp(p[:4], method="bonf")
    assert np.allclose(got[:4], ref, rtol=1e-15, atol=0)
    assert np.allclose(rs.bonferroni([0.01, 0.02], n_comparisons=6), [0.06, 0.12], rtol=1e-15)
    with pytest.raises(ValueError):
        rs.bonferroni([0.01, 0.02], n_comparisons=1)
    with pytest.raises(ValueError):
        rs.bonferroni([1.5])


MEAN = [5.0, -1.0, 25.0]
COV = [[300, 40, 30], [40, 500, -60], [30, -60, 400]]


def _measures(seed, n=20, distances=(15, 20, 25, 30, 35, 40)):
    rng = np.random.default_rng(seed)
    rows = []
    for d in distances:
        for i in range(n):
            rows.append((f"P{i:02d}", d, *rng.multivariate_normal(MEAN, COV)))
    names = ["proprioceptive_drift_mm", "visual_drift_mm", "illusion_index"]
    return pd.DataFrame(rows, columns=["participant", "distance_cm", *names])


def test_ttest_by_condition_equals_scipy_with_bonferroni():
    m = _measures(3)
    # Knock some values out, as an exclusion would.
    m.loc[[0, 5, 21, 119], "proprioceptive_drift_mm"] = np.nan
    res = rs.ttest_by_condition(m, "proprioceptive_drift_mm")
    assert list(res.columns) == ["Condition", "mean", "std", "df", "t-value", "p-value", "p_bonferroni", "n"]
    assert list(res["Condition"]) == [15, 20, 25, 30, 35, 40]
    ps = []
    for row in res.itertuples(index=False):
        x = m.loc[m["distance_cm"] == row.Condition, "proprioceptive_drift_mm"].dropna().to_numpy()
        ref = stats.ttest_1samp(x, 0.0)
        assert row.n == x.size and row.df == x.size - 1
        assert row.mean == pytest.approx(x.mean(), rel=RTOL)
        assert row.std == pytest.approx(np.std(x, ddof=1), rel=RTOL)
        assert getattr(row, "_4") == pytest.approx(ref.statistic, rel=RTOL)  # t-value
        assert getattr(row, "_5") == pytest.approx(ref.pvalue, rel=RTOL)  # p-value
        ps.append(ref.pvalue)
    assert list(res["n"]) == [18, 19, 20, 20, 20, 19]
    manual = [min(p * 6, 1.0) for p in ps]
    assert np.allclose(res["p_bonferroni"], manual, rtol=RTOL, atol=0)


COLS = ["illusion_index", "proprioceptive_drift_mm", "visual_drift_mm"]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_partial_correlations_equal_pingouin(seed):
    m = _measures(seed)
    m.loc[[3, 50], "visual_drift_mm"] = np.nan  # listwise deletion
    res = rs.partial_correlations(m, COLS)
    assert list(res.columns) == ["x", "y", "covar", "n", "r", "df", "p-value", "method"]
    assert len(res) == 3
    complete = m.dropna()
    for row, (x, y) in zip(res.itertuples(index=False), itertools.combinations(COLS, 2)):
        (z,) = [c for c in COLS if c not in (x, y)]
        assert (row.x, row.y, row.covar) == (x, y, z)
        ref = pingouin.partial_corr(data=complete, x=x, y=y, covar=z, method="pearson")
        assert row.n == ref["n"].iloc[0] == 118
        assert row.df == 118 - 3
        assert row.r == pytest.approx(ref["r"].iloc[0], rel=1e-12, abs=1e-14)
        assert getattr(row, "_6") == pytest.approx(ref["p_val"].iloc[0], rel=1e-12)


def test_partial_correlation_textbook_formula():
    # r_xy·z = (r_xy − r_xz r_yz) / √((1 − r_xz²)(1 − r_yz²)).
    m = _measures(7)
    x, y, z = (m[c].to_numpy() for c in COLS)
    rxy, rxz, ryz = np.corrcoef(x, y)[0, 1], np.corrcoef(x, z)[0, 1], np.corrcoef(y, z)[0, 1]
    expect = (rxy - rxz * ryz) / np.sqrt((1 - rxz**2) * (1 - ryz**2))
    pc = rs.partial_correlation(m, COLS[0], COLS[1], [COLS[2]])
    assert pc.r == pytest.approx(expect, rel=1e-12)
    t = expect * np.sqrt((120 - 3) / (1 - expect**2))
    assert pc.p == pytest.approx(2 * stats.t.sf(abs(t), 117), rel=1e-12)


def test_partial_correlations_by_condition_equal_pingouin():
    m = _measures(11)
    res = rs.partial_correlations(m, COLS, by="distance_cm")
    assert list(res.columns) == ["Condition", "x", "y", "covar", "n", "r", "df", "p-value", "method"]
    assert len(res) == 18
    for row in res.itertuples(index=False):
        sub = m[m["distance_cm"] == row.Condition]
        ref = pingouin.partial_corr(data=sub, x=row.x, y=row.y, covar=row.covar, method="pearson")
        assert row.n == 20 and row.df == 17
        assert row.r == pytest.approx(ref["r"].iloc[0], rel=1e-12, abs=1e-14)


def test_partial_correlation_needs_enough_rows():
    m = _measures(0).head(3)
    with pytest.raises(ValueError):
        rs.partial_correlation(m, COLS[0], COLS[1], [COLS[2]])
