"""rhi.model_comparison and the summary likelihood against independent truths: scipy's
normal and χ² distributions, the closed-form fit of a constant, AIC/BIC by hand, typed
errors."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats as st

import rhi
from rhi.models import summary_log_likelihood


def _fitted(table: pd.DataFrame, model: str) -> dict[str, float]:
    """A rival's fitted parameters, in full precision (the table's params are rounded)."""
    (i,) = np.flatnonzero(table["model"] == model)  # the fits are in the table's order
    return {name: float(value) for name, value in table.attrs["fits"][i]["params"]}


@pytest.mark.parametrize(
    "m, s, mean, sd, n",
    [(1.0, 2.0, 1.49, 2.71, 20), (0.0, 1.5, 0.44, 1.55, 17), (-0.3, 0.4, 0.2, 0.9, 2), (5.0, 3.0, 4.1, 2.2, 150)],
)
def test_summary_likelihood_is_scipys_normal_and_chi2(m, s, mean, sd, n) -> None:
    q = (n - 1) * sd**2 / s**2
    want = (
        st.norm.logpdf(mean, loc=m, scale=s / math.sqrt(n))
        + st.chi2.logpdf(q, df=n - 1)
        + math.log(2 * (n - 1) * sd / s**2)
    )
    assert summary_log_likelihood(m, s, mean, sd, n) == pytest.approx(want, rel=1e-10, abs=1e-10)


def test_one_value_carries_only_the_means_term() -> None:
    assert summary_log_likelihood(0.5, 2.0, 1.0, float("nan"), 1) == pytest.approx(
        st.norm.logpdf(1.0, loc=0.5, scale=2.0), rel=1e-12
    )


def test_model_table_of_table_one_by_hand() -> None:
    table = rhi.model_comparison(
        rivals=["null_constant", "null_linear", "bci_averaging"],
        options={"bci_trials": 60},
    )
    assert list(table["model"]) == ["null_constant", "null_linear", "bci_averaging"]
    t1 = rhi.stats.table1()
    n = t1["n"].to_numpy(dtype=float)
    means_cm = t1["mean"].to_numpy(dtype=float) / 10.0
    assert (table["n"] == int(n.sum())).all()
    np.testing.assert_allclose(table["aic"], 2 * table["k"] - 2 * table["log_lik"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        table["bic"], table["k"] * np.log(n.sum()) - 2 * table["log_lik"], rtol=0, atol=1e-9
    )
    # The constant's fit: the n-weighted mean of Table I's means, within the optimiser's
    # tolerance (1e-3 cm, under 1 % of the mean's standard error).
    c = float(np.sum(n * means_cm) / n.sum())
    assert _fitted(table, "null_constant")["c_cm"] == pytest.approx(c, abs=1e-3)
    assert table.attrs["verdict"] is None  # no fusion rival compared
    cv = table.attrs["cv"]
    assert isinstance(cv, pd.DataFrame) and len(cv) == 3 * 6
    for model, group in cv.groupby("model"):
        row = table[table["model"] == model].iloc[0]
        assert row["cv_log_lik"] == pytest.approx(group["held_out_log_lik"].sum(), rel=1e-12)


def test_per_participant_data_are_fitted_by_participant(tmp_path) -> None:
    rng = np.random.default_rng(8128)
    rows = []
    for p in range(12):
        for d in (16.0, 26.0, 36.0):
            rows.append({"participant": f"P{p}", "distance_cm": d, "synchrony": "sync", "drift_cm": rng.normal(0.8, 1.5)})
            rows.append({"participant": f"P{p}", "distance_cm": d, "synchrony": "async", "drift_cm": 99.0})
    path = tmp_path / "participants.csv"
    pd.DataFrame(rows).to_csv(path, index=False)
    table = rhi.model_comparison(rivals=["null_constant"], participants=path, cross_validate=False)
    sync = np.array([r["drift_cm"] for r in rows if r["synchrony"] == "sync"])
    rms = float(np.sqrt(np.mean((sync - sync.mean()) ** 2)))
    fitted = _fitted(table, "null_constant")
    assert fitted["c_cm"] == pytest.approx(sync.mean(), abs=1e-3)
    assert fitted["sd_cm"] == pytest.approx(rms, abs=1e-3)
    assert table.loc[0, "log_lik"] == pytest.approx(st.norm.logpdf(sync, sync.mean(), rms).sum(), rel=1e-9)


def test_bad_rivals_and_recovery_designs_name_their_key() -> None:
    with pytest.raises(rhi.ConfigError, match="models.rivals"):
        rhi.model_comparison(rivals=["fe_magic"])
    with pytest.raises(rhi.ConfigError, match="models.recovery.participants"):
        rhi.model_comparison(rivals=["null_constant"], recovery=2, recovery_participants=1)


@pytest.mark.parametrize(
    "kwargs, error, key",
    [
        ({"checks": -1}, rhi.ConfigError, "checks"),
        ({"recovery": 2, "recovery_participants": -3}, rhi.ConfigError, "recovery_participants"),
        ({"recovery": -1}, rhi.ConfigError, "datasets"),
        ({"lab": "calibrated"}, TypeError, "lab"),
    ],
)
def test_bad_counts_and_kinds_are_typed_errors_naming_the_argument(kwargs, error, key) -> None:
    with pytest.raises(error, match=key):
        rhi.model_comparison(rivals=["null_constant"], cross_validate=False, **kwargs)
