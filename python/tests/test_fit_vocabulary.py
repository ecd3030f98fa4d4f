"""One vocabulary from the statistics to the fit: rhi.stats' per-participant measures
(proprioceptive_drift_mm, NaN where excluded, a synchrony factor) go into
fit_participants as they are, and give the fit of the same data in cm with the excluded
cells and the asynchronous rows removed by hand."""

import numpy as np
import pandas as pd
import pytest

import rhi
import rhi.stats as rs

SHORT = {"trial": {"duration_s": 6.0}}
FIT = dict(params=("b1",), seeds=1, scan_points=4, xatol=1e-2, config=SHORT)


def test_measures_in_mm_with_exclusions_fit_like_clean_cm():
    rows = []
    drift_mm = {("P01", 15): 9.0, ("P01", 25): np.nan, ("P01", 35): 3.0,
                ("P02", 15): 12.0, ("P02", 25): 8.0, ("P02", 35): 4.0}
    for (p, d), v in drift_mm.items():
        rows.append({"participant": p, "distance_cm": d, "synchrony": "synchronous", "proprioceptive_drift_mm": v})
        # The asynchronous control must not enter the fit: an absurd value shows it if it does.
        rows.append({"participant": p, "distance_cm": d, "synchrony": "async", "proprioceptive_drift_mm": 900.0})
    measures = pd.DataFrame(rows)
    with pytest.warns(rs.IncompleteDataWarning) as caught:
        fits = rhi.fit_participants(measures, **FIT)
    message = " ".join(str(w.message) for w in caught)
    assert "P01 at 25 cm" in message and "'P01' is fitted on 2 of 3 distances" in message
    residuals = [c for c in fits.columns if c.startswith("residual_cm_")]
    assert residuals == ["residual_cm_15", "residual_cm_25", "residual_cm_35"]  # distance order
    p01 = fits[fits.participant == "P01"].iloc[0]
    assert np.isnan(p01["residual_cm_25"]) and np.isfinite(p01["residual_cm_35"])

    clean = pd.DataFrame(
        [{"participant": p, "distance_cm": d, "drift_cm": v / 10.0}
         for (p, d), v in drift_mm.items() if np.isfinite(v)]
    )
    ref = rhi.fit_participants(clean, **FIT)
    assert fits["participant"].tolist() == ref["participant"].tolist() == ["P01", "P02"]
    np.testing.assert_allclose(fits["b1"], ref["b1"], rtol=1e-12)
    np.testing.assert_allclose(fits[residuals].to_numpy(dtype=float), ref[residuals].to_numpy(dtype=float),
                               rtol=1e-12, equal_nan=True)


def test_a_missing_drift_column_says_which_are_read():
    with pytest.raises(KeyError, match="proprioceptive_drift_mm"):
        rhi.fit_participants(pd.DataFrame({"participant": ["A"], "distance_cm": [15], "drift": [1.0]}), **FIT)
