"""Missing values, one policy: long and wide files give the same tables under each of
missing='error' | 'drop-response' | 'drop-participant', with the count and the
participants reported. Expectations computed by hand from the rows that remain."""

import numpy as np
import pandas as pd
import pytest

import rhi.stats as rs


def _long(n=4):
    rows = []
    for p in range(n):
        for d in (15, 30):
            for hand in ("real", "rubber"):
                for phase in ("pre", "post"):
                    for t in (1, 2, 3):
                        pos = (0.0 if hand == "real" else 10.0 * d) + t + (5.0 * (p + 1) if phase == "post" else 0.0)
                        rows.append({"participant": f"P{p}", "distance_cm": d, "phase": phase, "hand": hand,
                                     "trial": t, "position_mm": pos})
    return pd.DataFrame(rows)


def _wide(long):
    key = long["phase"] + "_" + long["hand"] + "_" + long["trial"].astype(str)
    return long.assign(key=key).pivot_table(index=["participant", "distance_cm"], columns="key",
                                            values="position_mm", dropna=False).reset_index()


def _questionnaire(n=4):
    rows = []
    for p in range(n):
        for d in (15, 30):
            for i in range(1, 11):
                rows.append({"participant": f"P{p}", "distance_cm": d, "statement": f"S{i}",
                             "score": float(4 + (i <= 3) + (p % 2))})
    return pd.DataFrame(rows)


def test_a_blank_response_long_and_wide_under_each_policy(tmp_path):
    long = _long()
    long["position_mm"] = long["position_mm"].astype(object)
    blank = (long.participant == "P2") & (long.distance_cm == 30) & (long.phase == "post") & (long.hand == "real") & (long.trial == 2)
    long.loc[blank, "position_mm"] = ""
    long.to_csv(tmp_path / "long.csv", index=False)
    wide = _wide(_long())
    wide = wide.astype({"post_real_2": object})
    wide.loc[(wide.participant == "P2") & (wide.distance_cm == 30), "post_real_2"] = ""
    wide.to_csv(tmp_path / "wide.csv", index=False)
    for name in ("long.csv", "wide.csv"):
        path = tmp_path / name
        with pytest.raises(rs.HumanDataError) as info:
            rs.read_localisations(path)
        err = info.value
        assert err.path == str(path)
        assert err.column == ("post_real_2" if name == "wide.csv" else "position_mm")
        assert "1 missing" in str(err) and "P2" in str(err) and "drop-response" in str(err)
    # drop-response: the cell's drift is the mean of the two responses left.
    got = {}
    for name in ("long.csv", "wide.csv"):
        with pytest.warns(rs.MissingDataWarning, match=r"1 missing value.*P2"):
            loc = rs.read_localisations(tmp_path / name, missing="drop-response")
        assert len(loc) == len(_long()) - 1
        got[name] = rs.proprioceptive_drift(loc).set_index(["participant", "distance_cm"])["proprioceptive_drift_mm"]
    pd.testing.assert_series_equal(got["long.csv"], got["wide.csv"])
    pre = np.mean([1, 2, 3])
    post = np.mean([1 + 15.0, 3 + 15.0])  # P2: +15 mm after; trial 2 missing
    assert got["long.csv"][("P2", 30)] == pytest.approx(post - pre, rel=1e-12)
    assert got["long.csv"][("P2", 15)] == pytest.approx(15.0, rel=1e-12)
    # drop-participant: P2 gone from the whole experiment, both tables.
    with pytest.warns(rs.MissingDataWarning, match="left out of both tables"):
        exp = rs.load_experiment(tmp_path / "wide.csv", _questionnaire(), missing="drop-participant",
                                 score_range=(1, 7))
    assert "P2" not in set(exp.localisations.participant) and "P2" not in set(exp.questionnaire.participant)
    assert exp.missing[["participant", "item", "row"]].values.tolist() == [["P2", "post_real_2", 6]]  # data row 6: P0, P1 and P2 at 15 cm before it
    assert exp.missing_policy == "drop-participant"


def test_a_blank_answer_and_a_lacking_statement():
    q = _questionnaire()
    q.loc[(q.participant == "P1") & (q.distance_cm == 15) & (q.statement == "S5"), "score"] = np.nan
    with pytest.raises(rs.HumanDataError, match="answer not given"):
        rs.validate_questionnaire(q, score_range=(1, 7))
    exp = rs.load_experiment(_long(), q, missing="drop-response", score_range=(1, 7))
    assert len(exp.missing) == 1
    a = rs.analyse_experiment(exp)
    # P1 at 15 cm: the control mean of the nine control answers left (eight) — all equal here.
    ii = a.measures.set_index(["participant", "distance_cm"])["illusion_index"]
    assert ii[("P1", 15)] == pytest.approx((5 + 1) - (4 + 1), rel=1e-12)
    # A statement absent (not blank) is the same missing answer to the analysis.
    q2 = _questionnaire()
    q2 = q2[~((q2.participant == "P3") & (q2.distance_cm == 30) & (q2.statement == "S2"))]
    exp = rs.load_experiment(_long(), q2, score_range=(1, 7))
    with pytest.raises(rs.HumanDataError, match="lacks statement"):
        rs.analyse_experiment(exp)
    with pytest.warns(rs.MissingDataWarning, match="P3"):
        a = rs.analyse_experiment(exp, missing="drop-participant")
    assert "P3" not in set(a.measures.participant)
    assert list(a.missing["participant"]) == ["P3"]


def test_a_cell_not_localised_is_missing_for_the_design():
    long = _long()
    long = long[~((long.participant == "P0") & (long.distance_cm == 30))]
    exp = rs.load_experiment(long)
    with pytest.raises(rs.HumanDataError, match="'P0' has no proprioceptive_drift_mm at distance_cm=30"):
        rs.analyse_experiment(exp)
    with pytest.warns(rs.MissingDataWarning):
        a = rs.analyse_experiment(exp, missing="drop-response")
    row = a.tests[(a.tests.measure == "proprioceptive_drift_mm") & (a.tests.distance_cm == 30)].iloc[0]
    assert row.n == 3
    with pytest.warns(rs.MissingDataWarning):
        a = rs.analyse_experiment(exp, missing="drop-participant")
    assert set(a.measures.participant) == {"P1", "P2", "P3"}


def test_a_bad_policy_is_named():
    with pytest.raises(ValueError, match="'drop-response'"):
        rs.load_experiment(_long(), missing="ignore")
