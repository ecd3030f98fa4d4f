"""Sweeps and per-participant fits on a Dask LocalCluster of 2 worker processes: the
distributed table equals the local one bit for bit, a chunk that fails once is retried,
one that always fails names its conditions, the lab pickles, and fit_participants
recovers the b1 of synthetic participants made by the model itself."""

from __future__ import annotations

import os
import pickle

import numpy as np
import pandas as pd
import pytest

import rhi
from rhi import distributed as rd

distributed = pytest.importorskip("distributed")

# Short trials, the belief starting at the truth (so 0.5 s of settling suffices): 80 steps.
SHORT = {"trial": {"duration_s": 4.0, "settle_s": 0.5, "initial_error_rad": 0.0}}
GRID = {
    "distances_cm": [10.0, 20.0, 30.0],
    "modalities": ["both", "proprioception"],
    "synchrony": ["synchronous", "asynchronous"],
    "seeds": 10,
    "estimator.b1": [20.0, 64.5, 150.0],
}  # 3 × 2 × 2 × 3 × 10 = 360 trials


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def lab():
    return rhi.Lab(SHORT)


def bits(df: pd.DataFrame, column: str) -> np.ndarray:
    return df[column].to_numpy(dtype=np.float64).view(np.uint64)


def test_cluster_sweep_equals_the_local_sweep_bit_for_bit(client, lab):
    local = rhi.sweep(GRID, lab=lab)
    assert len(local) == 360
    remote = rhi.sweep(GRID, lab=lab, client=client, chunk_trials=40, progress=False)
    assert remote.attrs["trials_requested"] == remote.attrs["trials_returned"] == 360
    assert remote.attrs["chunks"] == 10  # 20 groups (seed × synchrony) of 18, two per chunk
    # Run by worker processes, not threads of this one: the lab was pickled across.
    pids = remote.attrs["worker_pids"]
    assert pids and os.getpid() not in pids
    pd.testing.assert_frame_equal(local, remote, check_exact=True)
    for column in ("drift_cm", "settle_error_rad", "b1"):
        assert np.array_equal(bits(local, column), bits(remote, column))
    # The parameter is a column, and it matters: the synchronous drift at 10 cm rises with b1.
    sync = local[(local.synchrony == "synchronous") & (local.modality == "both")]
    at_10 = sync[sync.distance_cm == 10.0].groupby("b1").drift_cm.mean()
    assert list(at_10.index) == [20.0, 64.5, 150.0]
    assert at_10.is_monotonic_increasing and at_10.iloc[-1] > 2 * at_10.iloc[0]


def test_the_default_chunk_is_four_per_thread_within_its_bounds():
    # ceil(n / (4 threads)), then clamped to [128, 1024].
    assert rd.auto_chunk_trials(360, 2) == 128
    assert rd.auto_chunk_trials(4001, 2) == 501
    assert rd.auto_chunk_trials(9996, 2) == 1024
    assert rd.auto_chunk_trials(10, 0) == 128  # no threads reported: as one


def test_the_default_chunks_follow_the_clients_threads(client, lab):
    # 2 worker threads, 360 trials: chunks of up to 128 trials, i.e. 7 of the grid's
    # 20 groups (seed × synchrony) of 18 trials each: 7 + 7 + 6 groups, 3 chunks.
    remote = rhi.sweep(GRID, lab=lab, client=client, progress=False)
    assert remote.attrs["chunks"] == 3
    assert remote.attrs["trials_returned"] == 360


def test_a_dataframe_of_rows_runs_in_its_order(client, lab):
    rows = pd.DataFrame(
        {
            "distance_cm": [30.0, 10.0, 10.0, 20.0],
            "seed": [2, 1, 2, 1],
            "synchrony": ["synchronous", "asynchronous", "synchronous", "synchronous"],
            "b1": [np.nan, 30.0, 30.0, 90.0],
        }
    )
    remote = rhi.sweep(rows, lab=lab, client=client, chunk_trials=1, progress=False)
    assert remote.attrs["chunks"] == 4
    for i, row in rows.iterrows():
        # Each row is the lone trial of a lab configured with the row's b1 (or the lab's).
        own = lab if np.isnan(row.b1) else rhi.Lab({**SHORT, "estimator": {"b1": row.b1}})
        alone, _ = own.run_trial(
            row.distance_cm, synchrony=row.synchrony, seed=int(row.seed), record=False
        )
        assert remote.drift_cm[i] == alone["drift_cm"]
        assert remote.distance_cm[i] == row.distance_cm and remote.seed[i] == row.seed
    local = rhi.sweep(rows, lab=lab)
    pd.testing.assert_frame_equal(local, remote, check_exact=True)
    assert np.isnan(remote.b1[0]) and remote.b1[3] == 90.0


def test_a_chunk_that_fails_once_is_retried_and_the_result_is_complete(
    client, lab, tmp_path, monkeypatch
):
    marker = tmp_path / "failed_once"
    monkeypatch.setenv("RHI_TEST_CHUNK_FAULTS", f"1:once:{marker}")
    grid = {**GRID, "estimator.b1": [64.5], "modalities": ["both"], "seeds": 4}  # 24 trials
    remote = rhi.sweep(grid, lab=lab, client=client, chunk_trials=6, retries=2, progress=False)
    assert marker.exists(), "the injected failure did not run"
    assert remote.attrs["trials_returned"] == 24 and remote.attrs["chunks"] == 4
    pd.testing.assert_frame_equal(rhi.sweep(grid, lab=lab), remote, check_exact=True)


def test_a_chunk_that_always_fails_raises_naming_its_conditions(client, lab, monkeypatch):
    monkeypatch.setenv("RHI_TEST_CHUNK_FAULTS", "0:always")
    grid = {"distances_cm": [15.0], "modalities": ["both"], "synchrony": ["asynchronous"],
            "seeds": 2, "first_seed": 7, "b1": [42.0]}
    with pytest.raises(rd.ChunkError) as info:
        rhi.sweep(grid, lab=lab, client=client, retries=1, progress=False)
    error = info.value
    assert isinstance(error, rhi.RhiError)
    message = str(error)
    assert "failed 2 times" in message and "injected failure" in message
    for part in ("distance_cm 15.0", "asynchronous", "seed 7", "seed 8", "b1 42.0"):
        assert part in message, (part, message)
    assert list(error.conditions.seed) == [7, 8]


def test_the_lab_pickles_to_the_same_g_v_and_trials(lab):
    copy = pickle.loads(pickle.dumps(lab))
    x = np.array([[0.1, -1.2, 1.4], [0.0, -1.0, 1.2]])
    assert np.array_equal(copy.gp.predict(x), lab.gp.predict(x))
    assert copy.config == lab.config
    grid = {"distances_cm": [15.0], "modalities": ["both"], "seeds": 2}
    a, b = lab.sweep(grid), copy.sweep(grid)
    assert np.array_equal(a["drift_cm"], b["drift_cm"])


def test_a_study_file_gives_the_same_table_locally_and_on_the_cluster(client, tmp_path):
    study = tmp_path / "study.toml"
    study.write_text(
        "[trial]\nduration_s = 4.0\nsettle_s = 0.5\ninitial_error_rad = 0.0\n"
        "[grid]\ndistances_cm = [15.0, 25.0]\nmodalities = [\"both\"]\nseeds = 2\n"
        "[grid.params]\nb1 = [30.0, 90.0]\n\"estimator.lambda\" = [0.5, 1.0]\n"
    )
    local = rhi.sweep(study)
    remote = rhi.sweep(study, client=client, chunk_trials=5, progress=False)
    assert len(local) == 2 * 2 * 2 * 2 * 2
    assert {"b1", "lambda"} <= set(local.columns)
    pd.testing.assert_frame_equal(local, remote, check_exact=True)
    with pytest.raises(rhi.ConfigError, match=r"study\.toml: grid\.params\.world\.seed"):
        study.write_text('[grid.params]\n"world.seed" = [1.0]\n')
        rhi.sweep(study)


def test_fit_participants_recovers_b1_of_synthetic_participants(client, lab):
    """Participants made by the model itself on other seeds (101–103) than the fit's
    (1–3): recovery within 10 % of the true b1 (the seeds' noise is the only error)."""
    distances = [10.0, 15.0, 20.0, 30.0]
    truth = {"p_low": 25.0, "p_mid": 60.0, "p_high": 150.0}
    rows = []
    for participant, b1 in truth.items():
        trials = rhi.sweep(
            {"distances_cm": distances, "modalities": ["both"], "synchrony": ["synchronous"],
             "seeds": 3, "first_seed": 101, "b1": [b1]},
            lab=lab,
        )
        for t in trials.itertuples():
            rows.append({"participant": participant, "distance_cm": t.distance_cm,
                         "drift_cm": t.drift_cm, "synchrony": "synchronous"})
        # Asynchronous rows are ignored by the fit: make them absurd.
        rows.append({"participant": participant, "distance_cm": 10.0, "drift_cm": 99.0,
                     "synchrony": "asynchronous"})
    human = pd.DataFrame(rows)
    fit = rhi.fit_participants(human, lab=lab, client=client, seeds=3, scan_points=10)
    assert list(fit.participant) == list(truth)
    for row in fit.itertuples():
        b1 = truth[row.participant]
        assert abs(row.b1 / b1 - 1) < 0.10, (row.participant, row.b1, b1)
        assert row.converged and not row.at_bound
        assert row.rmse_cm < 0.05
    assert [c for c in fit.columns if c.startswith("residual_cm_")] == [
        "residual_cm_10", "residual_cm_15", "residual_cm_20", "residual_cm_30"
    ]
    # The loss is the documented one: recompute it from the residuals.
    residuals = fit.filter(like="residual_cm_").to_numpy()
    assert np.allclose(fit.loss_cm2, (residuals**2).mean(axis=1), rtol=1e-12)


def test_sweep_argument_errors(lab, tmp_path):
    with pytest.raises(ValueError, match="chunk_trials"):
        rd.plan_chunks({"seed": [1], "synchrony": ["synchronous"]}, 0)
    with pytest.raises(rhi.ConfigError, match="not a sweepable"):
        lab.run_conditions({"distance_cm": [15.0], "drift_cm": [1.0]})
    with pytest.raises(KeyError, match="participant"):
        rhi.fit_participants(pd.DataFrame({"distance_cm": [15.0], "drift_cm": [1.0]}), lab=lab)


def test_chunks_keep_a_seed_and_synchrony_together():
    seeds = [1, 2, 1, 2, 3, 3, 1]
    sync = ["s", "s", "s", "s", "s", "a", "s"]
    chunks = rd.plan_chunks({"seed": seeds, "synchrony": sync}, 3)
    # Groups (1,s): 0,2,6; (2,s): 1,3; (3,s): 4; (3,a): 5 → packed into ≤ 3 trials.
    assert [c.tolist() for c in chunks] == [[0, 2, 6], [1, 3, 4], [5]]
    assert sorted(np.concatenate(chunks).tolist()) == list(range(7))


def test_rhi_imports_and_sweeps_without_dask():
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['dask'] = None; sys.modules['distributed'] = None\n"
        "import rhi\n"
        "df = rhi.sweep({'distances_cm': [15.0], 'modalities': ['both'], 'seeds': 1}, "
        "config={'trial': {'duration_s': 1.0, 'settle_s': 0.5}})\n"
        "assert df.attrs['trials_returned'] == len(df) == 2\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
