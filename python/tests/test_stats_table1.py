"""Table I of the paper: t and p recomputed from the printed mean, SD and df."""

import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import rhi.stats as rs

REPO = Path(__file__).resolve().parents[2]

# The paper's Table I as printed (distance cm, mean mm, std mm, df, t, p), typed in from
# the LaTeX source independently of the CSV files.
PRINTED = [
    (15, 14.89, 27.08, 19, 2.46, 0.024),
    (20, 12.79, 18.99, 17, 2.86, 0.011),
    (25, 13.22, 23.51, 16, 2.32, 0.034),
    (30, 4.39, 15.52, 16, 1.17, 0.260),
    (35, 7.84, 18.00, 18, 1.90, 0.074),
    (40, 5.45, 31.34, 17, 0.74, 0.471),
]
IDS = [f"{row[0]}cm" for row in PRINTED]


def _shared_dir() -> Path:
    env = os.environ.get("RHI_SHARED_DIR")
    return Path(env) if env else REPO.parent / "shared"


@pytest.mark.parametrize("row", PRINTED, ids=IDS)
def test_t_reproduces_to_two_decimals(row):
    _, mean, sd, df, t_printed, _ = row
    t, _ = rs.ttest_from_summary(mean, sd, df + 1)
    assert f"{t:.2f}" == f"{t_printed:.2f}", t


# 30 cm is the one printed value that does not reproduce: from the printed mean 4.39,
# SD 15.52 and n = 17, t = 1.16627 and p = 0.26060 (df 16), which rounds to .261, not the
# printed .260. It need not be a typo: test_printed_values_within_rounding_of_inputs
# shows that .260 is reachable from unrounded inputs that round to 4.39 and 15.52 (e.g.
# mean 4.3935 gives t = 1.16719, p = 0.26023): consistent with a p computed from the unrounded data.
P_REPRODUCES = [r for r in PRINTED if r[0] != 30]


@pytest.mark.parametrize("row", P_REPRODUCES, ids=[f"{r[0]}cm" for r in P_REPRODUCES])
def test_p_reproduces_to_three_decimals(row):
    _, mean, sd, df, _, p_printed = row
    _, p = rs.ttest_from_summary(mean, sd, df + 1)
    assert f"{p:.3f}" == f"{p_printed:.3f}", p


@pytest.mark.xfail(strict=True, reason="Table I 30 cm: recomputed p = 0.2606 rounds to .261, printed .260")
def test_p_30cm_to_three_decimals():
    _, mean, sd, df, _, p_printed = PRINTED[3]
    _, p = rs.ttest_from_summary(mean, sd, df + 1)
    assert f"{p:.3f}" == f"{p_printed:.3f}", p


def test_p_30cm_is_off_by_one_in_the_last_digit():
    _, p = rs.ttest_from_summary(4.39, 15.52, 17)
    assert p == pytest.approx(0.26060, abs=5e-6)
    assert f"{p:.3f}" == "0.261"


@pytest.mark.parametrize("row", PRINTED, ids=IDS)
def test_printed_values_within_rounding_of_inputs(row):
    # Every printed t and p must be reachable from some mean and SD that round to the
    # printed ones (t is monotone in both, so the extremes are at the interval corners).
    _, mean, sd, df, t_printed, p_printed = row
    n = df + 1
    ts = [(mean + a) / ((sd + b) / np.sqrt(n)) for a in (-0.005, 0.005) for b in (-0.005, 0.005)]
    t_lo, t_hi = min(ts), max(ts)
    assert t_lo <= t_printed + 0.005 and t_printed - 0.005 <= t_hi
    p_lo, p_hi = 2 * stats.t.sf(t_hi, df), 2 * stats.t.sf(t_lo, df)
    assert p_lo <= p_printed + 0.0005 and p_printed - 0.0005 <= p_hi


@pytest.mark.parametrize("n", [2, 5, 17, 20])
def test_ttest_from_summary_equals_scipy_on_data_with_that_summary(n):
    # Data with exactly the given mean and sample SD (ddof 1): scipy must agree, which
    # also pins df = n − 1.
    z = np.random.default_rng(n).standard_normal(n)
    z = (z - z.mean()) / z.std(ddof=1)
    mean, sd = 4.39, 15.52
    ref = stats.ttest_1samp(mean + sd * z, 0.0)
    t, p = rs.ttest_from_summary(mean, sd, n)
    assert t == pytest.approx(ref.statistic, rel=1e-12)
    assert p == pytest.approx(ref.pvalue, rel=1e-12)


def test_ttest_from_summary_rejects_bad_input():
    for args in [(1.0, 1.0, 1), (1.0, -1.0, 5), (np.nan, 1.0, 5), (1.0, 1.0, 4.5)]:
        with pytest.raises(ValueError):
            rs.ttest_from_summary(*args)


def test_table1_columns_and_recomputation():
    t1 = rs.table1()
    assert list(t1.columns[:6]) == ["Condition", "mean", "std", "df", "t-value", "p-value"]
    assert list(t1["Condition"]) == [r[0] for r in PRINTED]
    assert np.array_equal(t1["mean"], [r[1] for r in PRINTED])
    assert np.array_equal(t1["std"], [r[2] for r in PRINTED])
    assert np.array_equal(t1["t-value"], [r[4] for r in PRINTED])
    assert np.array_equal(t1["p-value"], [r[5] for r in PRINTED])
    assert np.array_equal(t1["n"], t1["df"] + 1)
    for r, t, p in zip(PRINTED, t1["t_recomputed"], t1["p_recomputed"]):
        n = r[3] + 1
        assert t == pytest.approx(r[1] / (r[2] / np.sqrt(n)), rel=1e-12)
        assert p == pytest.approx(2 * stats.t.sf(abs(t), n - 1), rel=1e-12)
    assert np.allclose(t1["p_bonferroni"], np.minimum(6 * t1["p_recomputed"], 1.0), rtol=1e-14)


def test_table1_matches_the_papers_text():
    # "In the first three conditions the proprioceptive drift was significantly different
    # from zero, while it was not in the other three conditions. Employing
    # Bonferroni-Correction only leaves a trend towards significance in the 20cm distance
    # condition."
    t1 = rs.table1().set_index("Condition")
    assert (t1.loc[[15, 20, 25], "p_recomputed"] < 0.05).all()
    assert (t1.loc[[30, 35, 40], "p_recomputed"] > 0.05).all()
    assert 0.05 < t1.loc[20, "p_bonferroni"] < 0.10
    assert (t1.drop(index=20)["p_bonferroni"] > 0.10).all()


def test_bound_table_is_the_crates_copy_and_the_printed_table():
    # Python reads Table I through the bindings: the one copy, in the crate that reads it.
    packaged = rs.read_table1_csv()
    crate_copy = REPO / "crates" / "rhi-experiment" / "data" / "table1_proprioceptive_drift.csv"
    pd.testing.assert_frame_equal(packaged, pd.read_csv(crate_copy))
    assert list(packaged.itertuples(index=False, name=None)) == PRINTED


def test_project_copy_equals_shared_copy():
    shared = _shared_dir() / "data" / "table1_proprioceptive_drift.csv"
    if not shared.exists():
        message = f"shared Table I not found at {shared} (set RHI_SHARED_DIR to the shared folder)"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)
    pd.testing.assert_frame_equal(rs.read_table1_csv(), pd.read_csv(shared))


# Summary figures in the paper's text ("Human data analysis"); 20 participants at most.
def test_text_averages_of_conditions():
    # "the average of the first three conditions is still significantly different from
    # zero (M: 13.72, SD: 14.84, p < .001) while the average of the other conditions is
    # not (M 8.24, SD: 19.79, p > .05)": holds with all 20 participants (p = .00056 and
    # p = .078; with 18 the first would be p = .0011).
    _, p_near = rs.ttest_from_summary(13.72, 14.84, 20)
    _, p_far = rs.ttest_from_summary(8.24, 19.79, 20)
    assert p_near < 0.001 and p_far > 0.05


@pytest.mark.xfail(strict=True, reason="visual drift 30 cm: M 14.01, SD 29.72 give p = .049 with n = 20, not < .01")
def test_text_visual_drift_30cm():
    # "The visual drift was only significantly different from zero in the 30cm distance
    # condition (M: 14.01, SD: 29.72, p < .01)." With n ≤ 20, t ≤ 2.108 and p ≥ 0.0485
    # (df 19); p < .01 would need n ≥ 34. So "p < .05" follows from M and SD, "p < .01"
    # does not.
    _, p = rs.ttest_from_summary(14.01, 29.72, 20)
    assert p < 0.01, p


def test_text_visual_drift_30cm_is_significant_at_5_percent():
    t, p = rs.ttest_from_summary(14.01, 29.72, 20)
    assert t == pytest.approx(2.1082, abs=1e-4) and p == pytest.approx(0.0485, abs=1e-4)
