"""rhi.profile: the tables agree with their own definitions (Δχ² from the χ² column,
intervals bracketing the minimum, the grid log-spaced around the fit), and bad options
are typed errors. The recovery of a known parameter is tested in Rust
(crates/rhi-experiment/tests/profile.rs)."""

from __future__ import annotations

import numpy as np
import pytest

import rhi


@pytest.fixture(scope="module")
def small_profile():
    return rhi.profile(
        params=["b1"],
        points=5,
        span=4.0,
        max_iterations=5,
        calibration={"params": ["b1"], "seeds": 1, "b1_scan": [20.0, 60.0, 200.0], "max_iterations": 8},
    )


def test_profile_tables_follow_their_definitions(small_profile) -> None:
    points, intervals = small_profile
    assert list(points["parameter"]) == ["b1"] * 5
    fit = intervals.attrs["fit"]
    fitted = dict(fit["params"])["b1"]
    # Log-spaced over ÷4 … ×4 around the fit.
    np.testing.assert_allclose(points["value"], fitted * 4.0 ** np.linspace(-1, 1, 5), rtol=1e-12)
    chi2_min = min(points["chi2"].min(), fit["chi2"])
    np.testing.assert_allclose(points["delta_chi2"], points["chi2"] - chi2_min, atol=1e-12)
    row = intervals.iloc[0]
    assert row["parameter"] == "b1"
    assert row["best"] == points["value"][points["delta_chi2"].idxmin()]
    for lo, hi in (("lo_1", "hi_1"), ("lo_4", "hi_4")):
        if np.isfinite(row[lo]):
            assert row[lo] <= row["best"]
        if np.isfinite(row[hi]):
            assert row[hi] >= row["best"]
    inside = points[points["delta_chi2"] <= 4.0]
    assert row["drift_10cm_lo_4"] == inside["drift_10cm"].min()
    assert row["drift_10cm_hi_4"] == inside["drift_10cm"].max()


@pytest.mark.parametrize(
    "options, key",
    [({"points": 1}, "profile.points"), ({"span": 0.5}, "profile.span"), ({"params": []}, "profile.params")],
)
def test_bad_profile_options_are_config_errors(options, key) -> None:
    with pytest.raises(rhi.ConfigError, match=key):
        rhi.profile(**options)
