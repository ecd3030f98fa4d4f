"""Designs as labs run them: real-hand-only, rubber-hand-only, questionnaire-only, a lab's
own column names, DataFrames, wide files without a hand, no trial column, mixed designs;
each analysis runs what the data allow and names what it skipped. Expectations are
scipy's tests on values computed by hand from the raw rows."""

import warnings

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import rhi
import rhi.stats as rs

LIKERT = (1, 7)


def _lab_study(seed=0, n=12, distances=(15, 30), trials=3):
    """A lab's own files: 'subject', 'dist', 'stroking' (sync/async), 'when' (pre/post),
    'x_mm', real hand only, no hand column; a 1–7 questionnaire S1–S10."""
    rng = np.random.default_rng(seed)
    loc, q = [], []
    for p in range(n):
        bias = rng.normal(0, 10)
        for d in distances:
            for s in ("sync", "async"):
                drift = rng.normal(12.0 if s == "sync" else 0.0, 8.0)
                for when in ("pre", "post"):
                    for t in range(trials):
                        loc.append({"subject": f"S{p:02d}", "dist": d, "stroking": s, "when": when,
                                    "x_mm": bias + (drift if when == "post" else 0.0) + rng.normal(0, 5)})
                for i in range(1, 11):
                    base = 5 if (i <= 3 and s == "sync") else 3
                    q.append({"subject": f"S{p:02d}", "dist": d, "stroking": s, "statement": f"S{i}",
                              "score": int(np.clip(round(base + rng.normal(0, 1)), 1, 7))})
    return pd.DataFrame(loc), pd.DataFrame(q)


COLUMNS = {"subject": "participant", "dist": "distance_cm", "stroking": "synchrony", "when": "phase",
           "x_mm": "position_mm"}


def test_real_hand_only_lab_columns_and_dataframes(tmp_path):
    loc, q = _lab_study()
    exp = rs.load_experiment(loc, q, columns=COLUMNS, score_range=LIKERT)
    assert exp.factors == ("distance_cm", "synchrony")
    assert set(exp.localisations["hand"]) == {"real"}  # no hand column: the real hand
    assert any("no hand column" in n for n in exp.notes) and any("no trial column" in n for n in exp.notes)
    assert sorted(set(exp.localisations["trial"])) == [1, 2, 3]
    # The same from CSV files.
    loc.to_csv(tmp_path / "loc.csv", index=False)
    q.to_csv(tmp_path / "q.csv", index=False)
    again = rs.load_experiment(tmp_path / "loc.csv", tmp_path / "q.csv", columns=COLUMNS, score_range=LIKERT)
    pd.testing.assert_frame_equal(again.localisations, exp.localisations)
    a = rs.analyse_experiment(exp)
    # Visual drift is skipped, named, with the reason; the rest runs.
    skipped = a.skipped.set_index(["analysis", "measure"])
    assert "rubber hand" in skipped.loc[("all", "visual_drift_mm"), "reason"]
    assert a.anova is not None and set(a.anova["measure"]) == {"proprioceptive_drift_mm", "illusion_index"}
    assert a.contrasts is not None and a.item_tests is not None
    # One cell against scipy, from the raw rows.
    raw = loc[(loc.dist == 30) & (loc.stroking == "sync")]
    per = raw.groupby(["subject", "when"])["x_mm"].mean().unstack()
    drift = (per["post"] - per["pre"]).to_numpy()
    row = a.tests[(a.tests.measure == "proprioceptive_drift_mm") & (a.tests.distance_cm == 30)
                  & (a.tests.synchrony == "synchronous")].iloc[0]
    ref = stats.ttest_1samp(drift, 0.0)
    assert row.t == pytest.approx(ref.statistic, rel=1e-10) and row.p == pytest.approx(ref.pvalue, rel=1e-10)
    assert "skipped all of visual_drift_mm: no localisations of the rubber hand" in a.summary()


def test_rubber_hand_only_and_questionnaire_only():
    exp = rs.synthetic_experiment(3, n_participants=8, distances_cm=(15, 30))
    rubber = exp.localisations[exp.localisations.hand == "rubber"]
    only = rs.load_experiment(rubber, exp.questionnaire, score_range=exp.score_range)
    a = rs.analyse_experiment(only)
    assert list(a.skipped.query("analysis == 'all'")["measure"]) == ["proprioceptive_drift_mm"]
    assert set(a.tests["measure"]) == {"visual_drift_mm", "illusion_index"}
    q_only = rs.load_experiment(questionnaire=exp.questionnaire, score_range=exp.score_range)
    assert q_only.formats == {"localisations": "absent", "questionnaire": "long"}
    a = rs.analyse_experiment(q_only)
    assert set(a.tests["measure"]) == {"illusion_index"}
    assert set(a.skipped["analysis"]) >= {"all", "partial_correlations", "contrasts"}
    assert a.partial_correlations is None
    with pytest.raises(TypeError, match="localisations, the questionnaire or both"):
        rs.load_experiment()


def test_a_typo_in_the_column_map_names_it():
    loc, q = _lab_study(n=3)
    with pytest.raises(rs.HumanDataError, match="'subjct'") as info:
        rs.load_experiment(loc, q, columns={"subjct": "participant"}, score_range=LIKERT)
    assert info.value.column == "subjct"


def test_wide_file_without_hand_equals_long():
    loc, _ = _lab_study(n=4, trials=2)
    long = loc.rename(columns=COLUMNS)
    long["trial"] = long.groupby(["participant", "distance_cm", "synchrony", "phase"]).cumcount() + 1
    wide = long.assign(key=long["phase"] + "_" + long["trial"].astype(str)).pivot_table(
        index=["participant", "distance_cm", "synchrony"], columns="key", values="position_mm").reset_index()
    assert {"pre_1", "post_2"} <= set(wide.columns)
    a = rs.proprioceptive_drift(rs.validate_localisations(wide))
    b = rs.proprioceptive_drift(rs.validate_localisations(long))
    pd.testing.assert_frame_equal(a, b)


def _measures_mixed(n=12, seed=4):
    """Distance within, a group between, synchrony within: 2 within + 1 between."""
    rng = np.random.default_rng(seed)
    rows = []
    for p in range(n):
        group = "young" if p < n // 2 else "old"
        for d in (15, 30):
            for s in ("synchronous", "asynchronous"):
                rows.append({"participant": f"P{p}", "group": group, "distance_cm": d, "synchrony": s,
                             "proprioceptive_drift_mm": rng.normal(10 if s == "synchronous" else 0, 5)})
    return pd.DataFrame(rows)


def test_a_design_pingouin_cannot_analyse_is_skipped_with_the_reason():
    m = _measures_mixed()
    loc = []
    for r in m.itertuples():
        for phase, pos in (("pre", 0.0), ("post", r.proprioceptive_drift_mm)):
            loc.append({"participant": r.participant, "group": r.group, "distance_cm": r.distance_cm,
                        "synchrony": r.synchrony, "phase": phase, "hand": "real", "trial": 1, "position_mm": pos})
    exp = rs.load_experiment(pd.DataFrame(loc), factors=["distance_cm", "synchrony", "group"])
    a = rs.analyse_experiment(exp)
    assert a.roles == {"distance_cm": "within", "synchrony": "within", "group": "between"}
    assert a.anova is None
    reason = a.skipped.query("analysis == 'anova'")["reason"].item()
    assert "2 within and 1 between" in reason
    # The sub-design it can run, by hand: distance within × group between.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sub = rs.rm_anova(m[m.synchrony == "synchronous"], ["proprioceptive_drift_mm"],
                          within=["distance_cm"], between=["group"])
    assert set(sub["source"]) == {"group", "distance_cm", "distance_cm * group"}
    # The contrasts still run, paired per distance and group.
    assert a.contrasts is not None and len(a.contrasts) == 4


def test_sweep_carries_an_id_column():
    lab = rhi.Lab({"trial": {"duration_s": 6.0}})
    rows = pd.DataFrame({"participant": ["A", "A", "B"], "distance_cm": [15.0, 30.0, 15.0],
                         "b1": [30.0, 30.0, 90.0], "seed": [1, 1, 1]})
    with pytest.raises(rhi.ConfigError, match="participant"):
        rhi.sweep(rows, lab=lab)
    out = rhi.sweep(rows, lab=lab, id_columns=["participant"])
    ref = rhi.sweep(rows.drop(columns="participant"), lab=lab)
    assert list(out["participant"]) == ["A", "A", "B"]
    pd.testing.assert_frame_equal(out.drop(columns="participant"), ref)


def test_one_table1_layout_rusts():
    from rhi import _rhi

    header = _rhi.table1_csv().splitlines()[0].split(",")
    assert list(rs.TABLE1_LAYOUT) == header
    paper = rs.table1_layout(rs.table1())
    assert list(paper.columns[: len(header)]) == header
    rust = pd.read_csv(__import__("io").StringIO(_rhi.table1_csv()))
    pd.testing.assert_frame_equal(paper[header], rust, check_dtype=False)
    # A lab's own synchronous drift in the same layout, every number scipy's.
    loc, q = _lab_study(n=8)
    a = rs.analyse_experiment(rs.load_experiment(loc, q, columns=COLUMNS, score_range=LIKERT))
    own = rs.table1_layout(a.tests)
    assert list(own.columns[: len(header)]) == header and list(own["distance_cm"]) == [15.0, 30.0]
    data = a.exclusion.data
    for row in own.itertuples():
        v = data[(data.distance_cm == row.distance_cm) & (data.synchrony == "synchronous")]["proprioceptive_drift_mm"].dropna()
        ref = stats.ttest_1samp(v, 0.0)
        assert (row.mean_mm, row.std_mm, row.df) == (pytest.approx(v.mean()), pytest.approx(v.std(ddof=1)), len(v) - 1)
        assert row.t == pytest.approx(ref.statistic, rel=1e-12) and row.p == pytest.approx(ref.pvalue, rel=1e-12)
    with pytest.raises(ValueError, match="one row per distance"):
        rs.table1_layout(a.tests, synchrony=None)


def test_the_report_of_a_real_hand_only_study_fails_before_the_robot_or_not_at_all(tmp_path):
    from rhi import report

    loc, q = _lab_study(n=6, distances=(15, 25))
    loc = loc.rename(columns=COLUMNS)
    q = q.rename(columns=COLUMNS)
    loc.to_csv(tmp_path / "loc.csv", index=False)
    q.to_csv(tmp_path / "q.csv", index=False)
    out = report.run_report(tmp_path / "out", seeds=1, verbose=False, localisations=tmp_path / "loc.csv",
                            questionnaire=tmp_path / "q.csv", score_range=LIKERT,
                            config={"trial": {"duration_s": 6.0}, "grid": {"distances_cm": [15.0, 25.0]}})
    skipped = pd.read_csv(out.out / "human_skipped.csv")
    assert "visual_drift_mm" in set(skipped["measure"].dropna())
    table1 = pd.read_csv(out.out / "table1.csv")
    assert list(table1.columns[:6]) == list(rs.TABLE1_LAYOUT)
    own = pd.read_csv(out.out / "human_table1.csv")
    assert list(own["distance_cm"]) == [15.0, 25.0]
    # A blank in the data fails at once, naming it, before any robot trial is run.
    loc.loc[3, "position_mm"] = np.nan
    loc.to_csv(tmp_path / "bad.csv", index=False)
    with pytest.raises(rs.HumanDataError, match="row 4"):
        report.run_report(tmp_path / "out2", seeds=1, verbose=False, localisations=tmp_path / "bad.csv",
                          questionnaire=tmp_path / "q.csv", score_range=LIKERT)
    assert not (tmp_path / "out2" / "trials.csv").exists()


def test_rust_reads_a_labs_table1_layout(tmp_path):
    """`rhi calibrate --human` parses the lab's own table (its extra columns too): with one
    SD set to 0 it stops at Rust's row check of that value, past the parsing."""
    import subprocess

    from conftest import rhi_binary

    loc, q = _lab_study(n=8)
    a = rs.analyse_experiment(rs.load_experiment(loc, q, columns=COLUMNS, score_range=LIKERT))
    own = rs.table1_layout(a.tests)
    own.loc[1, "std_mm"] = 0.0
    path = tmp_path / "human_table1.csv"
    own.to_csv(path, index=False)
    done = subprocess.run([str(rhi_binary()), "calibrate", "--human", str(path)], capture_output=True,
                          text=True, timeout=600, check=False)
    assert "row 3, column std_mm` = 0: must be finite and > 0" in done.stderr, done.stderr
