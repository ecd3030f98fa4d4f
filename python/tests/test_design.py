"""rhi.design against independent truths: the participant-hours by hand, the ranking by
power per participant-hour, power and wrong picks as shares of the studies (in steps of
1/(2·studies)), the same table for the same seed, typed errors naming the key."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import rhi

SMALL = {
    "distance_sets_cm": [[15.0, 40.0]],
    "stimulation_s": [7.0],
    "delays_s": [[0.0], [0.0, 0.4]],
    "synchrony": ["sync_only", "between"],
    "participants": [4, 12],
    "studies": 8,
    "check_studies": 0,
    "bootstrap": 2,
    "rivals": ["fe_likelihood", "bci_matching"],
    "bci_trials": 20,
    "surface": {"points": 4, "seeds": 1},
    "human_surface": {"points": 6, "seeds": 1},
    "human_fit": {"max_iterations": 150, "restarts": 0, "screen_iterations": 30},
    "fit": {"max_iterations": 30, "restarts": 0, "screen_iterations": 0},
}


@pytest.fixture(scope="module")
def table() -> pd.DataFrame:
    return rhi.design(options=SMALL)


def test_every_candidate_is_ranked_by_power_per_participant_hour(table: pd.DataFrame) -> None:
    assert len(table) == 1 * 1 * 2 * 2 * 2
    assert sorted(table["design"]) == list(range(8))
    assert list(table["rank"]) == list(range(1, 9))
    pph = table["power_per_hour"].to_numpy()
    assert np.all(np.diff(pph) <= 0)
    np.testing.assert_allclose(pph, table["power"] / table["participant_hours"], rtol=1e-12)


def test_the_participant_hours_are_the_hand_computation(table: pd.DataFrame) -> None:
    # A condition: 7 s of stimulation + 2 × 10 localisations × 5 s + 60 s = 167 s; 15 min
    # of set-up per participant.
    condition_s, setup_s = 7 + 2 * 10 * 5 + 60, 900
    for _, r in table.iterrows():
        distances, delays = 2, len(str(r["delays_s"]).split(";"))
        n = int(r["participants"])
        if r["synchrony"] == "sync_only":
            conditions = n * distances * delays
        else:  # between: ⌈N/2⌉ synchronous at every delay, ⌊N/2⌋ asynchronous
            conditions = (n - n // 2) * distances * delays + (n // 2) * distances
        assert r["participant_conditions"] == conditions
        assert r["participant_hours"] == pytest.approx((conditions * condition_s + n * setup_s) / 3600)


def test_power_and_wrong_picks_are_shares_of_the_studies(table: pd.DataFrame) -> None:
    studies = 2 * SMALL["studies"]
    for col in ("power", "wrong", "aic_recovery"):
        k = table[col].to_numpy() * studies
        np.testing.assert_allclose(k, np.round(k), atol=1e-9)
        assert ((table[col] >= 0) & (table[col] <= 1)).all()
    assert (table["power"] + table["wrong"] <= 1 + 1e-12).all()
    p = table["power"].to_numpy()
    np.testing.assert_allclose(table["power_se"], np.sqrt(p * (1 - p) / studies), rtol=1e-12)
    np.testing.assert_allclose(table["power"], (table["power_fusion"] + table["power_selection"]) / 2)


def test_the_predictions_cover_the_chosen_design(table: pd.DataFrame) -> None:
    pred = table.attrs["predictions"]
    chosen = table.attrs["chosen"]
    assert chosen is not None
    row = table[table["design"] == chosen].iloc[0]
    strokings = len(str(row["delays_s"]).split(";")) + (row["synchrony"] != "sync_only")
    assert len(pred) == 2 * strokings * 2  # two rivals × strokings × two distances
    assert set(pred["model"]) == {"fe_likelihood", "bci_matching"}
    assert (pred["mean_lo_cm"] <= pred["mean_hi_cm"]).all()


def test_the_same_seed_gives_the_same_table(table: pd.DataFrame) -> None:
    again = rhi.design(options=SMALL)
    pd.testing.assert_frame_equal(table, again)


@pytest.mark.parametrize(
    "change, key",
    [
        ({"participants": [1]}, "design.participants"),
        ({"participants": []}, "design.participants"),
        ({"delays_s": [[0.0, 2.5]]}, "design.delays_s"),
        ({"delays_s": [[]]}, "design.delays_s"),
        ({"distance_sets_cm": []}, "design.distance_sets_cm"),
        ({"stimulation_s": []}, "design.stimulation_s"),
        ({"studies": 1}, "design.studies"),
    ],
)
def test_bad_input_is_a_config_error_naming_the_key(change, key) -> None:
    with pytest.raises(rhi.ConfigError, match=key.replace(".", r"\.")):
        rhi.design(options={**SMALL, **change})
