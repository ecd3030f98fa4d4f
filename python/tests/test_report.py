"""``python -m rhi report`` on a tiny run: 2 seeds, 6 s trials, three distances."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import rhi
from rhi import report

from conftest import rhi_binary

TINY = {"trial": {"duration_s": 6.0}, "grid": {"distances_cm": [15.0, 25.0, 40.0]}}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    return report.run_report(out, seeds=2, config=TINY, verbose=False)


def test_report_writes_tables_and_figures(tiny):
    names = {p.name for p in tiny.files}
    for name in (
        "trials.csv",
        "trials.json",
        "summary.csv",
        "summary.json",
        "comparison.csv",
        "comparison.json",
        "table1.csv",
        "human_ttests.csv",
        "human_tests.csv",
        "human_anova.csv",
        "human_contrasts.csv",
        "human_excluded.csv",
        "human_partial_correlations.csv",
        "human_rm_correlations.csv",
        "human_comparison.csv",
        "time_course.csv",
        "config.json",
        "drift_vs_distance.png",
        "drift.png",
        "drift.svg",
        "time_course.png",
        "time_course.svg",
        "camera_view.png",
    ):
        assert name in names, name
        path = tiny.out / name
        assert path.stat().st_size > 0, name
    assert (tiny.out / "drift_vs_distance.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The trials: 3 distances × 3 modalities × sync/async × 2 seeds.
    trials = rhi.io.read_trial_table(tiny.out / "trials.csv")
    assert len(trials) == 3 * 3 * 2 * 2
    assert tiny.human_synthetic


def test_comparison_puts_table1_the_data_set_and_the_robot_side_by_side(tiny):
    c = pd.read_csv(tiny.out / "human_comparison.csv")
    # The union of Table I's distances (15..40 by 5) and the robot's.
    assert c["distance_cm"].tolist() == [15.0, 20.0, 25.0, 30.0, 35.0, 40.0]
    t1 = rhi.stats.table1()
    np.testing.assert_allclose(c["human_table1_mean_cm"], t1["mean"] / 10.0)
    np.testing.assert_allclose(c["human_table1_p"], t1["p_recomputed"])
    # Table I's p beside its Bonferroni p (the paper's correction over its six distances).
    np.testing.assert_allclose(c["human_table1_p_bonferroni"], np.minimum(t1["p_recomputed"] * 6, 1))
    # The robot's mean is the mean over seeds of the synchronous, both-modalities trials.
    trials = tiny.trials
    ref = trials[(trials.modality == "both") & (trials.synchrony == "synchronous")]
    asy = trials[(trials.modality == "both") & (trials.synchrony == "asynchronous")]
    for d in (15.0, 25.0, 40.0):
        row = c[c.distance_cm == d].iloc[0]
        drifts = ref[ref.distance_cm == d]["drift_cm"]
        assert row["robot_n"] == 2
        assert row["robot_mean_cm"] == pytest.approx(drifts.mean(), rel=1e-12)
        assert row["robot_sd_cm"] == pytest.approx(drifts.std(ddof=1), rel=1e-9)
        assert row["robot_relative"] == pytest.approx(drifts.mean() / d, rel=1e-12)
        assert row["robot_ci95_cm"] == pytest.approx(12.7062047 * drifts.std(ddof=1) / np.sqrt(2), rel=1e-6)
        a = asy[asy.distance_cm == d]["drift_cm"]
        assert row["robot_async_mean_cm"] == pytest.approx(a.mean(), rel=1e-12)
        assert row["robot_async_n"] == 2
    assert c[c.distance_cm == 20.0]["robot_mean_cm"].isna().all()
    # The data set's tests are rhi.stats' on the same synthetic experiment, both levels.
    exp = rhi.stats.synthetic_experiment(0, synchrony=("synchronous", "asynchronous"))
    tests = rhi.stats.analyse_experiment(exp).tests
    drift = tests[tests.measure == "proprioceptive_drift_mm"]
    for prefix, level in (("human_data", "synchronous"), ("human_data_async", "asynchronous")):
        rows = drift[drift.synchrony == level]
        np.testing.assert_allclose(c[f"{prefix}_mean_cm"], rows["mean"].to_numpy() / 10.0)
        np.testing.assert_allclose(c[f"{prefix}_p_corrected"], rows["p_corrected"].to_numpy())
        np.testing.assert_allclose(c[f"{prefix}_ci95_low_cm"], rows["ci95_low"].to_numpy() / 10.0)


def test_report_carries_both_synchrony_levels_and_who_was_excluded(tiny):
    tests = pd.read_csv(tiny.out / "human_tests.csv")
    assert set(tests["synchrony"]) == {"synchronous", "asynchronous"}
    assert len(tests) == 3 * 6 * 2  # measures × distances × synchrony
    contrasts = pd.read_csv(tiny.out / "human_contrasts.csv")
    assert set(contrasts["level_a"]) == {"synchronous"} and len(contrasts) == 3 * 6
    anova = pd.read_csv(tiny.out / "human_anova.csv")
    assert set(anova["source"]) == {"distance_cm", "synchrony", "distance_cm * synchrony"}
    excluded = pd.read_csv(tiny.out / "human_excluded.csv")
    assert list(excluded.columns[:3]) == ["participant", "distance_cm", "synchrony"]
    # Exactly the values beyond 2 SD of their cell, recomputed here.
    m = rhi.stats.participant_measures(rhi.stats.synthetic_experiment(0, synchrony=("sync", "async")))
    expected = 0
    for _, cell in m.groupby(["distance_cm", "synchrony"]):
        for col in rhi.stats.MEASURES:
            v = cell[col]
            expected += int(((v - v.mean()).abs() > 2 * v.std(ddof=1)).sum())
    assert len(excluded) == expected > 0
    rmc = pd.read_csv(tiny.out / "human_rm_correlations.csv")
    assert len(rmc) == 3 and rmc["method"].str.contains("rm_corr").all()


def test_time_course_is_one_recorded_trial(tiny):
    tc = pd.read_csv(tiny.out / "time_course.csv")
    assert len(tc) == 120 and {"belief_rad_0", "drift_cm", "g_t", "touch"} <= set(tc.columns)


def test_human_csvs_of_a_user_are_read(tmp_path):
    human = rhi.stats.synthetic_experiment(5, n_participants=8)
    human.to_csv(tmp_path / "human")
    r = report.run_report(
        tmp_path / "out",
        seeds=1,
        config={"trial": {"duration_s": 6.0}, "grid": {"distances_cm": [15.0], "modalities": ["both"]}},
        human_dir=tmp_path / "human",
        verbose=False,
    )
    assert r.human_ttests["n"].max() <= 8
    assert r.human_factors == ("distance_cm",)


def test_command_line_reads_a_wide_questionnaire_with_its_own_statements(tmp_path, capsys):
    # A user's study: Q1..Q10, one row per questionnaire, a synchrony factor spelled sync/async.
    human = rhi.stats.synthetic_experiment(6, n_participants=8, distances_cm=(15, 30), synchrony=("sync", "async"))
    loc = human.localisations.copy()
    loc["synchrony"] = loc["synchrony"].map({"synchronous": "sync", "asynchronous": "async"})
    loc.to_csv(tmp_path / "loc.csv", index=False)
    q = human.questionnaire.copy()
    q["statement"] = q["statement"].str.replace("S", "Q")
    wide = q.pivot_table(index=["participant", "distance_cm", "synchrony"], columns="statement", values="score").reset_index()
    wide.to_csv(tmp_path / "q.csv", index=False)
    args = ["report", "--out", str(tmp_path / "out"), "--seeds", "1", "--duration-s", "6", "--distances", "15",
            "--localisations", str(tmp_path / "loc.csv"), "--questionnaire", str(tmp_path / "q.csv")]
    # Without the statement names the error says how to give them.
    assert report.main(args + ["--quiet"]) == 2
    assert "--illusion/--control" in capsys.readouterr().err
    assert report.main(args + ["--illusion", "Q1,Q2,Q3", "--control", *[f"Q{i}" for i in range(4, 11)],
                               "--correction", "holm"]) == 0
    out = capsys.readouterr().out
    assert "wide" in out and "holm" in out
    tests = pd.read_csv(tmp_path / "out" / "human_tests.csv")
    assert set(tests["synchrony"]) == {"synchronous", "asynchronous"}
    assert tests["correction"].str.startswith("holm over 4 cells").all()
    # The same numbers as the long files with the paper's names.
    ref = rhi.stats.analyse_experiment(human, correction="holm").tests
    np.testing.assert_allclose(tests["mean"], ref["mean"], rtol=1e-12)


def test_command_line(tmp_path):
    # The entry point itself: python -m rhi report.
    done = subprocess.run(
        [sys.executable, "-m", "rhi", "report", "--out", str(tmp_path / "cli"), "--seeds", "1",
         "--duration-s", "6", "--distances", "15", "30", "--synthetic", "--readout", "cycle-mean"],
        capture_output=True, text=True, timeout=300, check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "robot" in done.stdout and "wrote" in done.stdout
    # The read-out given on the command line is the one the tables say.
    assert "robot read-out: cycle_mean" in done.stdout
    assert set(pd.read_csv(tmp_path / "cli" / "trials.csv")["readout"]) == {"cycle_mean"}
    assert set(pd.read_csv(tmp_path / "cli" / "human_comparison.csv")["robot_readout"]) == {"cycle_mean"}
    assert (tmp_path / "cli" / "comparison.csv").is_file()
    assert (tmp_path / "cli" / "human_comparison.csv").is_file()


def test_command_line_errors(tmp_path, capsys):
    # Reported on stderr with exit status 2 (in-process, to save an interpreter start-up).
    assert report.main(["report", "--out", str(tmp_path / "bad"), "--duration-s", "-1", "--quiet"]) == 2
    assert "trial.duration_s" in capsys.readouterr().err


def test_report_writes_the_files_of_rhi_replicate_byte_for_byte(tiny, tmp_path):
    # The same configuration through the command line: Rust writes both, so the tables
    # and the robot's figures must be the same bytes (SPEC: Rust owns every table, and
    # each figure has one implementation).
    study = tmp_path / "tiny.toml"
    study.write_text(
        "[trial]\nduration_s = 6.0\n[grid]\ndistances_cm = [15.0, 25.0, 40.0]\nseeds = 2\n",
        encoding="utf-8",
    )
    out = tmp_path / "cli"
    done = subprocess.run(
        [str(rhi_binary()), "replicate", "--config", str(study), "--out", str(out)],
        capture_output=True, text=True, timeout=600, check=False,
    )
    assert done.returncode == 0, done.stderr
    for name in ("trials.csv", "trials.json", "summary.csv", "summary.json", "comparison.csv", "comparison.json",
                 "drift.svg", "drift.png", "time_course.svg", "time_course.png",
                 "camera_view.svg", "camera_view.png"):
        assert (out / name).read_bytes() == (tiny.out / name).read_bytes(), name


def test_summary_of_a_b1_sweep_keeps_the_b1_values_apart():
    # One row per b1 value and condition, as pandas groups the same trials (the old
    # Python summary grouped without the swept columns and merged the b1 values).
    trials = rhi.sweep(
        {"distances_cm": [15.0, 30.0], "modalities": ["both"], "synchrony": ["synchronous"],
         "b1": [30.0, 90.0], "seeds": 2},
        config={"trial": {"duration_s": 6.0}},
    )
    summary = report.robot_summary(trials)
    assert len(summary) == 2 * 2
    assert sorted(summary["b1"].tolist()) == [30.0, 30.0, 90.0, 90.0]
    expected = trials.groupby(["distance_cm", "b1"], sort=False)["drift_cm"].agg(["count", "mean", "std"])
    for _, row in summary.iterrows():
        e = expected.loc[(row["distance_cm"], row["b1"])]
        assert row["n"] == e["count"] == 2
        assert row["drift_mean_cm"] == pytest.approx(e["mean"], rel=1e-12)
        assert row["drift_sd_cm"] == pytest.approx(e["std"], rel=1e-9)
