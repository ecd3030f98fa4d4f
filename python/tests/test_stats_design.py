"""Design factors through loading, validation, measures and exclusion; wide and long
files; the errors a user meets (each names what to do), checked against hand-made data."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import rhi.stats as rs


def _long_localisations(with_synchrony=True, sync_words=("sync", "async")):
    """Two participants × 2 distances × 2 synchrony levels × 2 hands × 2 phases × 2
    trials; the real-hand post responses are shifted by a known drift per cell."""
    rows = []
    drift = {}
    for p_i, p in enumerate(("P1", "P2")):
        for d in (15, 30):
            for s_i, s in enumerate(sync_words if with_synchrony else ("x",)):
                true = 10.0 * (p_i + 1) + d - 20.0 * s_i  # mm, the cell's drift
                drift[(p, d, s)] = true
                for hand in ("real", "rubber"):
                    for phase in ("pre", "post"):
                        for t in (1, 2):
                            base = (0.0 if hand == "real" else 10.0 * d) + 3.0 * t
                            shift = true if (hand == "real" and phase == "post") else 0.0
                            row = {"participant": p, "distance_cm": d, "phase": phase, "hand": hand,
                                   "trial": t, "position_mm": base + shift}
                            if with_synchrony:
                                row["synchrony"] = s
                            rows.append(row)
    return pd.DataFrame(rows), drift


def _questionnaire(factor_rows, statements, score=lambda i, s: 10.0 * i):
    rows = []
    for i, key in enumerate(factor_rows):
        for s in statements:
            rows.append({**key, "statement": s, "score": score(i, s)})
    return pd.DataFrame(rows)


def test_synchrony_is_a_factor_with_rhis_aliases(tmp_path):
    loc, drift = _long_localisations()
    cells = loc[["participant", "distance_cm", "synchrony"]].drop_duplicates().to_dict("records")
    q = _questionnaire(cells, [f"S{i}" for i in range(1, 11)])
    loc.to_csv(tmp_path / "loc.csv", index=False)
    q.to_csv(tmp_path / "q.csv", index=False)
    exp = rs.load_experiment(tmp_path / "loc.csv", tmp_path / "q.csv")
    assert exp.factors == ("distance_cm", "synchrony")
    assert set(exp.localisations["synchrony"]) == {"synchronous", "asynchronous"}
    assert exp.formats == {"localisations": "long", "questionnaire": "long"}
    m = rs.participant_measures(exp)
    assert list(m.columns[:3]) == ["participant", "distance_cm", "synchrony"]
    assert len(m) == 8
    words = {"sync": "synchronous", "async": "asynchronous"}
    for (p, d, s), true in drift.items():
        got = m[(m.participant == p) & (m.distance_cm == d) & (m.synchrony == words[s])]
        assert got["proprioceptive_drift_mm"].item() == pytest.approx(true, abs=1e-12)
        assert got["visual_drift_mm"].item() == pytest.approx(0.0, abs=1e-12)


def test_a_bad_synchrony_value_is_named(tmp_path):
    loc, _ = _long_localisations()
    loc.loc[5, "synchrony"] = "sometimes"
    with pytest.raises(rs.HumanDataError) as info:
        rs.validate_localisations(loc)
    assert info.value.column == "synchrony" and info.value.row == 6
    assert "sync, async" in str(info.value)


def test_a_duplicate_names_the_factor_that_tells_rows_apart(tmp_path):
    loc, _ = _long_localisations(sync_words=("synchronous", "asynchronous"))
    loc = loc.rename(columns={"synchrony": "stroking"})
    path = tmp_path / "loc.csv"
    loc.to_csv(path, index=False)
    with pytest.raises(rs.HumanDataError) as info:
        rs.read_localisations(path)
    msg = str(info.value)
    assert "'stroking'" in msg and "factors=['distance_cm', 'stroking']" in msg
    assert "rename it 'synchrony'" in msg
    # Named, the column is a factor (any name; its values are kept as text).
    back = rs.read_localisations(path, factors=["distance_cm", "stroking"])
    assert set(back["stroking"]) == {"synchronous", "asynchronous"}
    d = rs.proprioceptive_drift(back, factors=["distance_cm", "stroking"])
    assert len(d) == 8


def test_exclusion_is_per_cell_of_the_design():
    # Two synchrony levels with very different means: pooled by distance only, the async
    # values would all be 'outliers' of nothing; per cell, one planted outlier is found.
    # Evenly spread values (at most 1.6 SD from their mean), one planted outlier.
    spread = np.linspace(-1.0, 1.0, 12)
    rows = []
    for p in range(12):
        for s, centre in (("synchronous", 100.0), ("asynchronous", 0.0)):
            rows.append({"participant": f"P{p}", "distance_cm": 20, "synchrony": s,
                         "proprioceptive_drift_mm": centre + spread[p]})
    m = pd.DataFrame(rows)
    m.loc[(m.participant == "P3") & (m.synchrony == "asynchronous"), "proprioceptive_drift_mm"] = 30.0
    ex = rs.exclude_outliers(m, ["proprioceptive_drift_mm"], factors=["distance_cm", "synchrony"])
    assert ex.excluded[["participant", "synchrony"]].values.tolist() == [["P3", "asynchronous"]]
    v = m[m.synchrony == "asynchronous"]["proprioceptive_drift_mm"]
    assert ex.excluded["condition_mean"].item() == pytest.approx(v.mean())
    assert ex.excluded["condition_std"].item() == pytest.approx(v.std(ddof=1))
    # Distance alone as the cell: the bimodal pooled SD hides the outlier.
    assert rs.exclude_outliers(m, ["proprioceptive_drift_mm"], factors=["distance_cm"]).excluded.empty


def test_wide_localisations_equal_long(tmp_path):
    loc, _ = _long_localisations()
    loc["key"] = loc["phase"] + "_" + loc["hand"] + "_" + loc["trial"].astype(str)
    wide = loc.pivot_table(index=["participant", "distance_cm", "synchrony"], columns="key",
                           values="position_mm").reset_index()
    wide.to_csv(tmp_path / "wide.csv", index=False)
    got = rs.read_localisations(tmp_path / "wide.csv")
    assert got.attrs["format"] == "wide"
    long = rs.validate_localisations(loc.drop(columns="key"))
    assert long.attrs["format"] == "long"
    a = rs.proprioceptive_drift(got).sort_values(["participant", "distance_cm", "synchrony"]).reset_index(drop=True)
    b = rs.proprioceptive_drift(long).sort_values(["participant", "distance_cm", "synchrony"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(a, b)
    # A bad cell of the wide file is named by its own column and row.
    wide = wide.astype({"post_real_2": object})
    wide.loc[2, "post_real_2"] = "n/a"
    wide.to_csv(tmp_path / "bad.csv", index=False)
    with pytest.raises(rs.HumanDataError) as info:
        rs.read_localisations(tmp_path / "bad.csv")
    assert (info.value.column, info.value.row) == ("post_real_2", 3)


def test_wide_questionnaire_with_named_statements(tmp_path):
    cells = [{"participant": p, "distance_cm": d} for p in ("A", "B") for d in (15, 30)]
    statements = [f"Q{i}" for i in range(1, 11)]
    long = _questionnaire(cells, statements, score=lambda i, s: (10.0 if s in ("Q1", "Q2", "Q3") else -5.0) + i)
    wide = long.pivot_table(index=["participant", "distance_cm"], columns="statement", values="score").reset_index()
    wide["age"] = 30  # an extra column that is not a statement
    wide.to_csv(tmp_path / "q.csv", index=False)
    ill, ctl = ["Q1", "Q2", "Q3"], [f"Q{i}" for i in range(4, 11)]
    q = rs.read_questionnaire(tmp_path / "q.csv", illusion=ill, control=ctl)
    assert q.attrs["format"] == "wide"
    assert len(q) == 4 * 10 and set(q["statement"]) == set(statements)
    ii = rs.illusion_index(q, illusion=ill, control=ctl)
    assert np.allclose(ii["illusion_index"], 15.0)
    # Without names, columns named like statements are found (not 'age').
    q2 = rs.read_questionnaire(tmp_path / "q.csv")
    assert set(q2["statement"]) == set(statements)
    # The paper's default names on Q-statements: the error says how to name them.
    with pytest.raises(rs.HumanDataError, match=r"illusion=\[\.\.\.\] and control=\[\.\.\.\]") as info:
        rs.illusion_index(q)
    assert "Q1, Q2, Q3, Q4" in str(info.value)  # in natural order
    # A score outside the scale in a wide file names the statement column and the row.
    wide.loc[1, "Q7"] = 500
    wide.to_csv(tmp_path / "bad.csv", index=False)
    with pytest.raises(rs.HumanDataError) as info:
        rs.read_questionnaire(tmp_path / "bad.csv")
    assert (info.value.column, info.value.row) == ("Q7", 2)


def test_a_file_in_neither_format_explains_both(tmp_path):
    path = tmp_path / "q.csv"
    path.write_text("participant,distance_cm,answer\nP1,15,3\n")
    with pytest.raises(rs.HumanDataError) as info:
        rs.read_questionnaire(path)
    assert "long format" in str(info.value) and "wide format" in str(info.value)


def test_binary_file_is_a_typed_error_naming_it(tmp_path):
    path = tmp_path / "loc.csv"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe binary")
    for reader in (rs.read_localisations, rs.read_questionnaire, rs.read_motyka2019_questionnaire):
        with pytest.raises(rs.HumanDataError) as info:
            reader(path)
        assert info.value.path == str(path) and "UTF-8" in str(info.value)
    with pytest.raises(rs.HumanDataError, match="cannot read"):
        rs.read_localisations(tmp_path / "absent.csv")


def test_analysis_corrects_over_all_cells_and_says_so():
    exp = rs.synthetic_experiment(2, n_participants=10, distances_cm=(15, 25, 35), synchrony=("synchronous", "asynchronous"))
    a = rs.analyse_experiment(exp)
    t = a.ttests["proprioceptive_drift_mm"]
    assert list(t.columns[:2]) == ["distance_cm", "synchrony"] and len(t) == 6
    np.testing.assert_allclose(t["p_bonferroni"], np.minimum(t["p-value"] * 6, 1))
    tests = a.tests[a.tests.measure == "proprioceptive_drift_mm"]
    np.testing.assert_allclose(tests["p"].to_numpy(), t["p-value"].to_numpy(), rtol=1e-12)
    assert set(tests["correction"]) == {"bonferroni over 6 cells of proprioceptive_drift_mm"}
    # A family larger than the file: n_comparisons.
    t12 = rs.one_sample_tests(a.exclusion.data, n_comparisons=12)
    np.testing.assert_allclose(t12["p_corrected"], np.minimum(t12["p"] * 12, 1))
    assert set(t12["correction"].str[:18]) == {"bonferroni over 12"}
    # The paper's design keeps its one factor.
    one = rs.analyse_experiment(rs.synthetic_experiment(2, n_participants=10))
    assert one.factors == ("distance_cm",) and one.contrasts is None
    assert list(one.ttests["proprioceptive_drift_mm"].columns) == list(rs.TTEST_COLUMNS)
