"""Fit and predict: predictions are runs of the Rust model (checked against a sweep built
by hand through rhi.sweep's grid), the read-out is the user's and named, the fit's
goodness, convergence and bounds are reported per participant with warnings."""

import warnings

import numpy as np
import pandas as pd
import pytest

import rhi
from rhi.fit import FitWarning, at_bound

# Short trials read out at their last step (`end`; the default preset reads the cycle mean).
SHORT = {"trial": {"duration_s": 8.0, "readout": "end"}}


@pytest.fixture(scope="module")
def lab():
    return rhi.Lab(SHORT)


@pytest.fixture(scope="module")
def human(lab):
    """Two participants made by the model itself (b1 = 30 and 90, seeds 101–102)."""
    rows = []
    for participant, b1 in {"A": 30.0, "B": 90.0}.items():
        trials = rhi.sweep({"distances_cm": [10.0, 15.0, 25.0], "modalities": ["both"], "synchrony": ["synchronous"],
                            "seeds": 2, "first_seed": 101, "b1": [b1]}, lab=lab)
        for t in trials.itertuples():
            rows.append({"participant": participant, "distance_cm": t.distance_cm, "drift_cm": t.drift_cm})
    return pd.DataFrame(rows)


def _fit(human, lab, **kw):
    opts = dict(lab=lab, seeds=2, scan_points=6, xatol=1e-2)
    opts.update(kw)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fits = rhi.fit_participants(human, **opts)
    return fits, [w for w in caught if issubclass(w.category, FitWarning)]


def test_at_bound_is_relative_to_the_search_tolerance():
    bounds = [(1.0, 1000.0)] * 4
    assert at_bound([1.0005, 999.6, 500.0, 1.002], bounds, 1e-3) == ["low", "high", "", ""]


def test_predict_is_the_model_run_with_each_participants_parameters(human, lab):
    fits, caught = _fit(human, lab)
    assert isinstance(fits, rhi.fit.ParticipantFits) and not caught
    assert list(fits["participant"]) == ["A", "B"] and (fits["readout"] == "end").all()
    assert fits["converged"].all() and not fits["at_bound"].any() and not fits["poor_fit"].any()
    assert (fits["fraction_explained"] > 0.95).all()
    # Goodness of fit from the residual columns (model − human) and the data.
    res = fits.filter(like="residual_cm_").to_numpy()
    means = human.groupby(["participant", "distance_cm"])["drift_cm"].mean().unstack().to_numpy()
    np.testing.assert_allclose(fits["fraction_explained"], 1 - (res**2).mean(1) / (means**2).mean(1), rtol=1e-12)
    pred = fits.predict({"distance_cm": [10, 30], "synchrony": ["sync", "async"]})
    assert len(pred) == 2 * 2 * 2
    for row in fits.itertuples():
        ref = rhi.sweep({"distances_cm": [10.0, 30.0], "modalities": ["both"],
                         "synchrony": ["synchronous", "asynchronous"], "seeds": 2, "first_seed": 1,
                         "b1": [row.b1]}, lab=lab)
        expect = ref.groupby(["distance_cm", "synchrony"])["drift_cm"].agg(["mean", "std"])
        got = pred[pred.participant == row.participant].set_index(["distance_cm", "synchrony"])
        for key, e in expect.iterrows():
            assert got.loc[key, "predicted_drift_cm"] == pytest.approx(e["mean"], rel=1e-12)
            assert got.loc[key, "predicted_sd_cm"] == pytest.approx(e["std"], rel=1e-12)
    # Asynchronous stroking: no illusion, far below the synchronous drift at 10 cm.
    at10 = pred[pred.distance_cm == 10].set_index(["participant", "synchrony"])["predicted_drift_cm"]
    for p in ("A", "B"):
        assert abs(at10[(p, "asynchronous")]) < 0.15 < at10[(p, "synchronous")]
    # Where the data have the condition, the observed mean sits beside the prediction.
    obs = pred[(pred.distance_cm == 10) & (pred.synchrony == "synchronous")].set_index("participant")["observed_drift_cm"]
    ref_obs = human[human.distance_cm == 10].groupby("participant")["drift_cm"].mean()
    np.testing.assert_allclose(obs.loc[["A", "B"]], ref_obs.loc[["A", "B"]], rtol=1e-12)
    assert pred[pred.distance_cm == 30]["observed_drift_cm"].isna().all()
    with pytest.raises(ValueError, match="'b1'"):
        fits.predict(pd.DataFrame({"distance_cm": [15.0], "b1": [3.0]}))


def test_a_fit_on_the_bound_is_reported(human, lab):
    fits, caught = _fit(human[human.participant == "B"], lab, bounds={"b1": (1.0, 20.0)})
    row = fits.iloc[0]
    assert row.at_bound and row.bound == "b1 at high bound 20"
    assert row.b1 == pytest.approx(20.0, rel=1e-2)
    assert caught and "ended on a search bound" in str(caught[0].message)


def test_the_read_out_is_chosen_named_and_a_poor_fit_warned(human):
    # Under the human protocol (localisation) the model keeps almost no drift: it cannot
    # reproduce a participant's 1 cm, and says so.
    fits, caught = _fit(human[human.participant == "B"], None, config=SHORT, readout="localisation",
                        seeds=1, scan_points=4)
    assert fits["readout"].item() == "localisation"
    assert fits["poor_fit"].item() and fits["fraction_explained"].item() < 0.5
    assert caught and "'localisation' read-out" in str(caught[0].message)
    with pytest.raises(ValueError, match="readout='cycle-mean' but the lab given reads 'end'"):
        rhi.fit_participants(human, lab=rhi.Lab(SHORT), readout="cycle-mean")


def test_convergence_is_reported_per_participant(human, lab):
    fits, caught = _fit(human[human.participant == "A"], lab, params=("b1", "a1"), max_evaluations=6)
    row = fits.iloc[0]
    assert not row.converged and "evaluations" in row.optimizer_message.lower()
    assert any("did not converge" in str(w.message) and "A" in str(w.message) for w in caught)


def test_both_synchrony_levels_can_be_fitted(human, lab):
    both = pd.concat([human.assign(synchrony="sync"),
                      human.assign(synchrony="async", drift_cm=0.0)], ignore_index=True)
    fits, _ = _fit(both, lab, synchrony="all")
    cols = [c for c in fits.columns if c.startswith("residual_cm_")]
    assert cols == ["residual_cm_10_synchronous", "residual_cm_15_synchronous", "residual_cm_25_synchronous",
                    "residual_cm_10_asynchronous", "residual_cm_15_asynchronous", "residual_cm_25_asynchronous"]
    assert (fits["n_conditions"] == 6).all()
