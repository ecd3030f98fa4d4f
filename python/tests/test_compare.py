"""rhi.compare: the shape measures against scipy/numpy, and the comparison's tables
against their own definition (counts, group means, bimodality recomputed with scipy)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

import rhi


def scipy_bc(x: np.ndarray) -> float:
    n = len(x)
    g1 = stats.skew(x, bias=False)
    g2 = stats.kurtosis(x, bias=False)
    return float((g1**2 + 1) / (g2 + 3 * (n - 1) ** 2 / ((n - 2) * (n - 3))))


def numpy_intermediate(x: np.ndarray) -> float:
    p5, p95 = np.percentile(x, [5, 95])
    lo, hi = p5 + (p95 - p5) / 4, p95 - (p95 - p5) / 4
    return float(np.mean((x > lo) & (x < hi)))


@pytest.mark.parametrize(
    "draw",
    [
        lambda r: r.normal(size=40),
        lambda r: r.exponential(size=25),
        lambda r: np.concatenate([r.normal(0, 1, 30), r.normal(12, 1, 20)]),
        lambda r: r.uniform(size=200),
        lambda r: r.integers(0, 3, size=17).astype(float),
    ],
)
def test_shape_measures_equal_scipy_and_numpy(draw):
    x = draw(np.random.default_rng(3))
    assert rhi.bimodality_coefficient(x) == pytest.approx(scipy_bc(x), rel=1e-12)
    assert rhi.intermediate_fraction(x) == numpy_intermediate(x)


def test_shape_measures_undefined_cases():
    assert np.isnan(rhi.bimodality_coefficient([1.0, 2.0, 3.0]))
    assert np.isnan(rhi.bimodality_coefficient(np.full(8, 2.5)))
    assert np.isnan(rhi.intermediate_fraction(np.full(8, 2.5)))
    with pytest.raises(rhi.ShapeError):
        rhi.bimodality_coefficient(np.zeros((3, 3)))


@pytest.fixture(scope="module")
def small():
    return rhi.compare(
        distances_cm=[20.0, 30.0],
        synchrony=["synchronous"],
        seeds=6,
        stimulation_s=[3.0, 7.0],
        readouts=["selection", "averaging"],
    )


def test_compare_table_is_complete(small):
    accounts = ["fe_likelihood", "fe_gated_fusion", "bci_selection", "bci_averaging"]
    assert list(small.columns) == [
        "account",
        "distance_cm",
        "synchrony",
        "seed",
        "stimulation_s",
        "strokes",
        "drift_cm",
        "relative_drift",
        "posterior_common",
    ]
    assert len(small) == len(accounts) * 2 * 6 * 2
    assert sorted(small.account.unique()) == sorted(accounts)
    assert small.seed.dtype.kind == "i" and small.drift_cm.dtype == np.float64
    fe = small[small.account.str.startswith("fe_")]
    assert fe.posterior_common.isna().all()
    bci = small[small.account.str.startswith("bci_")]
    assert bci.posterior_common.between(0, 1).all()
    # Read-outs later in the trial have seen at least as many strokes.
    per_seed = bci.pivot_table(index=["account", "distance_cm", "seed"], columns="stimulation_s", values="strokes")
    assert (per_seed[7.0] >= per_seed[3.0]).all()
    np.testing.assert_allclose(small.relative_drift, small.drift_cm / small.distance_cm, rtol=1e-15)


def test_compare_summary_matches_its_trials(small):
    summary = small.attrs["summary"]
    assert len(summary) == small.groupby(["account", "distance_cm", "synchrony", "stimulation_s"]).ngroups
    for _, s in summary.iterrows():
        group = small[
            (small.account == s.account)
            & (small.distance_cm == s.distance_cm)
            & (small.synchrony == s.synchrony)
            & (small.stimulation_s == s.stimulation_s)
        ]
        x = group.drift_cm.to_numpy()
        assert s.n == len(x)
        assert s.drift_mean_cm == pytest.approx(x.mean(), rel=1e-12, abs=1e-12)
        assert s.drift_sd_cm == pytest.approx(x.std(ddof=1), rel=1e-9, abs=1e-12)
        if np.ptp(x) > 0:
            assert s.bimodality == pytest.approx(scipy_bc(x), rel=1e-9)
            assert s.intermediate_fraction == numpy_intermediate(x)


def test_compare_rejects_bad_options():
    with pytest.raises(rhi.ConfigError, match="compare.stimulation_s"):
        rhi.compare(stimulation_s=[5.0, -2.0])
    with pytest.raises(rhi.ConfigError, match="readouts"):
        rhi.compare(readouts=["voting"])
    with pytest.raises(TypeError, match="colour"):
        rhi.compare(colour="red")
