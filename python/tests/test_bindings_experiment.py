"""rhi.World, rhi.Lab, rhi.run_trial, rhi.sweep, rhi.replicate through the bindings.

Short trials (6 s: 5 s settle + 1 s of stimulation) keep this file to a few seconds.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import rhi

# Short trials read out at their last step (`end`; the default preset reads the cycle mean).
SHORT = {"trial": {"duration_s": 6.0, "readout": "end"}}
TRIAL_COLUMNS = [
    "distance_cm",
    "side",
    "modality",
    "synchrony",
    "variant",
    "seed",
    "drift_cm",
    "relative_drift",
    "settle_error_rad",
    "tactile_onsets",
    "visual_onsets",
    "duration_s",
    "readout",
    "illusion_index",
    "visual_drift_cm",
    "estimator_b1",
    "estimator_a1",
]


@pytest.fixture(scope="module")
def lab():
    return rhi.Lab(SHORT)


def test_run_trial_returns_the_row_and_the_trace_of_every_step(lab):
    row, trace = rhi.run_trial(15, config=SHORT, seed=2)
    assert list(row) == TRIAL_COLUMNS
    assert isinstance(row["drift_cm"], float) and isinstance(row["seed"], int)
    assert (row["distance_cm"], row["modality"], row["synchrony"], row["seed"]) == (15.0, "both", "synchronous", 2)
    dt = lab.config["estimator"]["dt_s"]
    assert isinstance(trace, pd.DataFrame) and len(trace) == round(6.0 / dt)
    np.testing.assert_allclose(trace["time_s"], dt * np.arange(1, len(trace) + 1), rtol=1e-9)
    for c in ("belief_rad_0", "x_true_rad_2", "e_vt_0", "g_v_1", "seen_touch_0", "free_energy", "drift_cm"):
        assert c in trace.columns, c
    # The row's drift is the last step's; relative drift is drift / distance (SPEC.md §4).
    assert row["drift_cm"] == trace["drift_cm"].iloc[-1]
    assert row["relative_drift"] == pytest.approx(row["drift_cm"] / 15.0, rel=1e-12)
    # Settled: within 0.01 rad of the truth after 5 s from a 0.2 rad error (SPEC.md §5.1).
    settle = trace[trace["time_s"] <= lab.config["trial"]["settle_s"] + 1e-9].iloc[-1]
    err = max(abs(settle[f"belief_rad_{k}"] - settle[f"x_true_rad_{k}"]) for k in range(3))
    assert err < 0.01
    # Identical seeds give identical results (SPEC.md §5.9), through another Lab.
    row2, trace2 = lab.run_trial(15.0, seed=2)
    # NaN (visual_drift_cm without the rubber hand's latent) equals NaN here.
    assert pd.Series(row2).equals(pd.Series(row))
    assert np.isnan(row["visual_drift_cm"])
    np.testing.assert_array_equal(trace2["belief_rad"][:, 0], trace["belief_rad_0"].to_numpy())


def test_sweep_rows_equal_single_trials_and_keep_the_grid_order(lab):
    grid = {"distances_cm": [15.0, 30.0], "modalities": ["both", "proprioception"], "synchrony": ["synchronous"], "seeds": 2}
    df = rhi.sweep(grid, lab=lab)
    assert list(df.columns) == TRIAL_COLUMNS and len(df) == 2 * 2 * 2
    assert df["distance_cm"].tolist() == [15.0] * 4 + [30.0] * 4
    assert df["seed"].tolist() == [1, 2] * 4
    for _, r in df.iloc[[0, 3, 5]].iterrows():
        single, _ = lab.run_trial(r["distance_cm"], modality=r["modality"], seed=int(r["seed"]))
        assert single["drift_cm"] == r["drift_cm"], dict(r)
    # Proprioception only: the fake arm plays no part, so its distance changes nothing.
    p = df[df["modality"] == "proprioception"]
    np.testing.assert_array_equal(p[p["distance_cm"] == 15.0]["drift_cm"], p[p["distance_cm"] == 30.0]["drift_cm"])
    both = df[df["modality"] == "both"]
    assert not np.array_equal(both[both["distance_cm"] == 15.0]["drift_cm"], both[both["distance_cm"] == 30.0]["drift_cm"])
    conds = lab.conditions(grid)
    assert conds["distance_cm"].tolist() == df["distance_cm"].tolist()


def test_a_localisation_trial_reads_mean_post_minus_mean_pre_from_its_trace():
    # SPEC.md §4 "Read-outs": pre localisations after the settle phase, the stimulation,
    # the stroking stopped and the box covered, post localisations `delay_s` after it.
    loc = {"count": 3, "spacing_s": 0.5, "delay_s": 1.0}
    config = {"trial": {"duration_s": 6.0, "readout": "localisation", "localisation": loc}}
    row, trace = rhi.run_trial(15, config=config, seed=2)
    assert list(row) == TRIAL_COLUMNS and row["readout"] == "localisation"
    settle, stimulation = 5.0, 1.0
    pre = [settle + i * loc["spacing_s"] for i in range(loc["count"])]
    stop = settle + loc["count"] * loc["spacing_s"] + stimulation
    post = [stop + loc["delay_s"] + i * loc["spacing_s"] for i in range(loc["count"])]
    world_s = stop + loc["delay_s"] + loc["count"] * loc["spacing_s"]
    dt = rhi.experiment_config(config)["estimator"]["dt_s"]
    assert len(trace) == round(world_s / dt) and row["duration_s"] == pytest.approx(world_s)

    def at(t):
        hit = trace[np.abs(trace["time_s"] - t) < 0.5 * dt]
        assert len(hit) == 1, t
        return float(hit["drift_cm"].iloc[0])

    want = np.mean([at(t) for t in post]) - np.mean([at(t) for t in pre])
    assert row["drift_cm"] == pytest.approx(want, abs=1e-12)
    # The covered phases use proprioception only: no visuo-tactile error there.
    covered = (trace["time_s"] < stop - stimulation + 0.5 * dt) | (trace["time_s"] > stop + 0.5 * dt)
    assert (trace.loc[covered, "e_vt_0"] == 0.0).all()
    # The read-out is a column of the sweep's DataFrame too.
    df = rhi.sweep({"distances_cm": [15.0], "modalities": ["both"], "synchrony": ["synchronous"], "seeds": 1}, config=config)
    assert df["readout"].tolist() == ["localisation"]
    with pytest.raises(rhi.ConfigError, match=r"trial\.localisation\.count"):
        rhi.Lab({"trial": {"localisation": {"count": 0}}})


def test_replicate_runs_the_configurations_grid_with_the_seeds_asked_for():
    config = dict(SHORT, grid={"distances_cm": [20.0], "modalities": ["both"]})
    df = rhi.replicate(seeds=2, config=config)
    assert len(df) == 1 * 1 * 2 * 2  # distance × modality × sync/async × seeds
    assert set(df["synchrony"]) == {"synchronous", "asynchronous"}
    default_seeds = rhi.experiment_config(config)["grid"]["seeds"]
    assert len(rhi.Lab(config).conditions()["seed"]) == 2 * default_seeds


def test_a_sweep_releases_the_gil(lab):
    # A Python thread keeps counting while Rust runs the sweep.
    counter = {"n": 0}
    stop = threading.Event()

    def count():
        while not stop.is_set():
            counter["n"] += 1

    # Seeds no other test simulates, so the lab's stream cache cannot make the sweep
    # too short to measure.
    grid = {"distances_cm": [10.0, 15.0, 20.0, 25.0], "seeds": 30, "first_seed": 9001}
    thread = threading.Thread(target=count)
    thread.start()
    try:
        time.sleep(0.05)
        before = counter["n"]
        t0 = time.perf_counter()
        lab.sweep(grid)
        elapsed = time.perf_counter() - t0
        during = counter["n"] - before
    finally:
        stop.set()
        thread.join()
    assert elapsed > 0.1, "the sweep was too short to tell"
    # Holding the GIL for the whole sweep would leave the counter still (a C call does not
    # yield at the switch interval); a released GIL lets it count hundreds of thousands.
    assert during > 1000, (during, elapsed)


def test_configuration_errors_name_their_key():
    with pytest.raises(TypeError, match=r"trial\.duraton_s"):
        rhi.Lab({"trial": {"duraton_s": 6.0}})
    with pytest.raises(rhi.ConfigError, match=r"trial\.duration_s"):
        rhi.Lab({"trial": {"duration_s": -1.0}})
    with pytest.raises(rhi.ConfigError, match=r"trial\.duration_s"):
        rhi.Lab({"trial": {"duration_s": "long"}})
    with pytest.raises(rhi.ConfigError, match="unknown preset"):
        rhi.Lab(preset="fast")
    with pytest.raises(rhi.ConfigError, match="sensor"):
        rhi.experiment_config({"estimator": {"dt_s": 0.1}})
    assert rhi.experiment_config({"preset": "paper"})["estimator"] == rhi.preset_config("paper")


def test_condition_and_grid_errors(lab):
    with pytest.raises(rhi.ConfigError, match="modality"):
        lab.run_trial(15.0, modality="vision")
    with pytest.raises(rhi.ConfigError, match="synchrony"):
        lab.run_trial(15.0, synchrony="late")
    with pytest.raises(rhi.ConfigError, match="grid.seeds"):
        lab.sweep({"seeds": 0})
    with pytest.raises(TypeError, match="grid.distances"):
        lab.sweep({"distances": [10.0]})
    with pytest.raises(rhi.NotFiniteError):
        lab.run_trial(float("nan"))


def test_mcap_log_is_written_and_unwritable_paths_raise_log_error(tmp_path, lab):
    path = tmp_path / "trial.mcap"
    row, trace = rhi.run_trial(15, lab=lab, mcap=path)
    assert Path(row["log"]) == path and path.stat().st_size > 0
    topics = rhi.io.read_trial_log(path)
    assert len(topics["/estimator/belief"]) == len(trace)
    np.testing.assert_allclose(
        np.stack(topics["/estimator/belief"]["x_hat_rad"].to_numpy())[:, 0], trace["belief_rad_0"], rtol=1e-12
    )
    meta = rhi.io.read_trial_metadata(path)
    assert meta["distance_cm"] == "15" and meta["modality"] == "both"
    with pytest.raises(rhi.LogError) as info:
        lab.run_trial(15.0, mcap=tmp_path / "no" / "such" / "dir" / "t.mcap")
    assert isinstance(info.value, OSError)


def test_world_ticks_feed_the_estimator_and_its_learned_gv_sees_the_hand():
    world = rhi.World(seed=3)
    home = world.home_x()
    tick = world.tick()
    assert tick["index"] == 1 and tick["time_s"] == pytest.approx(world.sensor_period_s)
    s = tick["sensations"]
    assert s["joints"].shape == home.shape and s["synchrony_s"] is None
    stream = world.run(120)
    assert stream["sensations"]["joints"].shape == (120, len(home))
    gp = world.learn_gv()
    assert gp.fit_report is not None and gp.n_train == 46
    # g_v at the true joints predicts the true image location of the hand within a few
    # pixels (the camera's truth, in normalised units: px / 640).
    truth_px = tick["truth"]["end_effector_px"]
    pred = gp.predict(tick["truth"]["estimated_joints_rad"][None, :])[0]
    assert np.max(np.abs(pred * 640.0 - truth_px)) < 3.0
    est = rhi.BodyEstimator(model=gp, initial_belief=home + 0.2)
    est.modality = "proprioception"
    trace = est.run(stream["sensations"])
    # Converged within 6 s from a 0.2 rad error (SPEC.md §5.1 allows 5 s from equilibrated
    # error units; these start at zero).
    assert np.max(np.abs(trace["belief"][-1] - stream["estimated_joints_rad"][-1])) < 0.02
    assert world.drift_cm(home, home) == 0.0
    with pytest.raises(rhi.ShapeError, match="x_hat"):
        world.drift_cm(home[:2], home)
    with pytest.raises(TypeError, match="skin_colour"):
        rhi.World({"skin_colour": 1})


def test_world_drift_has_the_sign_and_size_of_a_pan_rotation():
    # SPEC.md §4: drift is the horizontal displacement of the estimated end-effector from
    # the true one along the direction toward the fake arm, in cm. Turning the shoulder pan
    # (a vertical axis through the upright base) by φ moves the hand on a circle about that
    # axis: Δ = R_z(φ)(p − b) − (p − b), whatever the other joints do.
    world = rhi.World(seed=3)
    cfg = world.config
    assert cfg["arm"]["base_rpy_rad"] == [0.0, 0.0, 0.0], "the test needs an upright base"
    base = np.array(cfg["arm"]["base_xyz_m"])
    truth = world.tick()["truth"]
    p = truth["end_effector_m"]
    toward = truth["fake_end_effector_m"] - p
    toward[2] = 0.0
    u = toward / np.linalg.norm(toward)
    home = world.home_x()
    for phi in (0.01, -0.02):
        c, s = np.cos(phi), np.sin(phi)
        r = p - base
        moved = np.array([c * r[0] - s * r[1], s * r[0] + c * r[1], r[2]]) - r
        want = 100.0 * moved @ u
        got = world.drift_cm(home + np.array([phi, 0.0, 0.0]), home)
        assert abs(want) > 0.1, want  # a few millimetres: a real displacement
        # The true hand is the simulated one (within a fraction of a millimetre of the
        # kinematics); the rotation turns that difference by φ only.
        assert got == pytest.approx(want, rel=1e-3, abs=1e-4), (phi, got, want)
        assert world.drift_cm(home, home + np.array([phi, 0.0, 0.0])) == pytest.approx(-got, rel=1e-12)
    assert world.drift_cm(home, home) == 0.0


def test_synchrony_short_names_are_serde_aliases_everywhere():
    # "sync"/"async" are accepted by the type itself, so a grid takes them too.
    lab = rhi.Lab({"trial": {"duration_s": 6.0}})
    full = lab.conditions({"distances_cm": [20.0], "modalities": ["both"], "synchrony": ["synchronous", "asynchronous"], "seeds": 1})
    short = lab.conditions({"distances_cm": [20.0], "modalities": ["both"], "synchrony": ["sync", "async"], "seeds": 1})
    assert short["synchrony"] == full["synchrony"] == ["synchronous", "asynchronous"]
