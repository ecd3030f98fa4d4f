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
        "human_partial_correlations.csv",
        "human_comparison.csv",
        "time_course.csv",
        "config.json",
        "drift_vs_distance.png",
        "time_course.png",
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
    # The robot's mean is the mean over seeds of the synchronous, both-modalities trials.
    trials = tiny.trials
    ref = trials[(trials.modality == "both") & (trials.synchrony == "synchronous")]
    for d in (15.0, 25.0, 40.0):
        row = c[c.distance_cm == d].iloc[0]
        drifts = ref[ref.distance_cm == d]["drift_cm"]
        assert row["robot_n"] == 2
        assert row["robot_mean_cm"] == pytest.approx(drifts.mean(), rel=1e-12)
        assert row["robot_sd_cm"] == pytest.approx(drifts.std(ddof=1), rel=1e-9)
        assert row["robot_relative"] == pytest.approx(drifts.mean() / d, rel=1e-12)
    assert c[c.distance_cm == 20.0]["robot_mean_cm"].isna().all()
    # The data set's t-tests are rhi.stats' on the same synthetic experiment.
    expected = rhi.stats.analyse_experiment(rhi.stats.synthetic_experiment(0)).ttests["proprioceptive_drift_mm"]
    np.testing.assert_allclose(c["human_data_mean_cm"], expected["mean"].to_numpy() / 10.0)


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


def test_command_line(tmp_path):
    # The entry point itself: python -m rhi report.
    done = subprocess.run(
        [sys.executable, "-m", "rhi", "report", "--out", str(tmp_path / "cli"), "--seeds", "1",
         "--duration-s", "6", "--distances", "15", "30", "--synthetic"],
        capture_output=True, text=True, timeout=300, check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "robot" in done.stdout and "wrote" in done.stdout
    assert (tmp_path / "cli" / "comparison.csv").is_file()
    assert (tmp_path / "cli" / "human_comparison.csv").is_file()


def test_command_line_errors(tmp_path, capsys):
    # Reported on stderr with exit status 2 (in-process, to save an interpreter start-up).
    assert report.main(["report", "--out", str(tmp_path / "bad"), "--duration-s", "-1", "--quiet"]) == 2
    assert "trial.duration_s" in capsys.readouterr().err


def test_report_writes_the_files_of_rhi_replicate_byte_for_byte(tiny, tmp_path):
    # The same configuration through the command line: Rust writes both, so the tables
    # must be the same bytes (SPEC: Rust owns every table).
    study = tmp_path / "tiny.toml"
    study.write_text(
        "[trial]\nduration_s = 6.0\n[grid]\ndistances_cm = [15.0, 25.0, 40.0]\nseeds = 2\n",
        encoding="utf-8",
    )
    out = tmp_path / "cli"
    done = subprocess.run(
        [str(rhi_binary()), "replicate", "--config", str(study), "--out", str(out), "--no-figures"],
        capture_output=True, text=True, timeout=600, check=False,
    )
    assert done.returncode == 0, done.stderr
    for name in ("trials.csv", "trials.json", "summary.csv", "summary.json", "comparison.csv", "comparison.json"):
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
