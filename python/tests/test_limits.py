"""Unbounded requests are refused before anything is allocated, and errors say
where.

Before: ``rhi.sweep({"seeds": 10**12})``, ``learn.samples = 100000`` and
``GaussianProcess().fit`` on 100 000 points ended the interpreter with SIGABRT
("memory allocation of 80000000000 bytes failed"); a negative seed raised a bare
``OverflowError``; a length scale of 1e-155 gave a NaN Jacobian and a negative noise
variance was accepted until ``fit``; a bad ``world.*`` value was reported without the
``world.`` prefix and a negative ``dt_s`` was blamed on ``sensor_rate_hz``.

The memory reproductions run in a child interpreter whose address space is capped at
6 GiB, so that a regression fails the test (the child aborts, or raises MemoryError)
instead of taking this process, or the machine's memory, with it.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import rhi

SHORT = {"trial": {"duration_s": 1.0, "settle_s": 0.5}}


def _in_capped_child(body: str) -> str:
    """Runs ``body`` in a child Python with RLIMIT_AS = 6 GiB; returns its stdout, and
    fails with its output if it did not exit 0."""
    code = textwrap.dedent(
        """
        import resource
        resource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))
        import numpy as np
        import rhi
        """
    ) + textwrap.dedent(body)
    run = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, (
        f"child exited {run.returncode}\nstdout:\n{run.stdout}\nstderr:\n{run.stderr[-3000:]}"
    )
    return run.stdout


def test_a_sweep_of_a_trillion_seeds_is_a_config_error_stating_trials_and_limit() -> None:
    out = _in_capped_child(
        """
        try:
            rhi.sweep({"seeds": 10**12}, config={"trial": {"duration_s": 1.0, "settle_s": 0.5}})
        except rhi.ConfigError as e:
            print(e)
        """
    )
    assert "grid.seeds" in out
    assert "42000000000000 trials" in out  # 7 distances x 3 modalities x 2 synchronies
    assert "1000000" in out and "MAX_TRIALS" in out


def test_a_gp_on_100_000_points_is_a_resource_error_a_memory_error() -> None:
    out = _in_capped_child(
        """
        gp = rhi.GaussianProcess(length_scales=1.0, signal_variance=1.0, noise_variance=0.01)
        X = np.zeros((100_000, 3)); Y = np.zeros((100_000, 2))
        for fit in (lambda: gp.fit(X, Y), lambda: gp.fit_hyperparameters(X, Y)):
            try:
                fit()
            except rhi.ResourceError as e:
                assert isinstance(e, MemoryError) and isinstance(e, rhi.RhiError)
                print(e)
        print("fitted:", gp.is_fitted)
        """
    )
    lines = out.splitlines()
    assert len(lines) == 3, out
    for line in lines[:2]:
        assert "100000 points" in line and "74.5 GiB" in line, line
        assert "23170" in line and "MAX_GP_MATRIX_BYTES" in line, line
    assert lines[2] == "fitted: False"


def test_learning_g_v_on_100_000_samples_is_a_config_error() -> None:
    out = _in_capped_child(
        """
        try:
            rhi.Lab({"learn": {"samples": 100000}})
        except rhi.ConfigError as e:
            print(e)
        """
    )
    assert "learn.samples" in out and "100000" in out and "23170" in out, out


def test_a_world_run_too_long_for_memory_is_a_resource_error() -> None:
    out = _in_capped_child(
        """
        world = rhi.World()
        try:
            world.run(10**15)
        except rhi.ResourceError as e:
            print(e)
        print("time", world.time_s)
        """
    )
    assert "World.run" in out and "MAX_RESULT_BYTES" in out, out
    assert "time 0.0" in out  # refused before any tick ran


def test_a_negative_or_too_large_seed_is_a_config_error_naming_the_seed() -> None:
    lab = rhi.Lab(SHORT)
    calls = {
        "run_trial": lambda s: lab.run_trial(15.0, seed=s),
        "rhi.run_trial": lambda s: rhi.run_trial(15.0, seed=s, lab=lab),
        "run_conditions": lambda s: lab.run_conditions({"distance_cm": [15.0, 15.0], "seed": [1, s]}),
        "World": lambda s: rhi.World(seed=s),
        "simulate_trial": lambda s: rhi.bci.CausalInference().simulate_trial(
            "selection", 0.0, 15.0, 3, seed=s
        ),
    }
    for name, call in calls.items():
        for seed in (-1, 2**64):
            with pytest.raises(rhi.ConfigError) as info:
                call(seed)
            assert isinstance(info.value, ValueError)
            message = str(info.value)
            assert "`seed`" in message and str(seed) in message, (name, message)
    with pytest.raises(rhi.ConfigError, match=r"`seeds` = -1"):
        lab.replicate(seeds=-1)
    # Not an integer at all: still a TypeError.
    with pytest.raises(TypeError):
        lab.run_trial(15.0, seed="one")


def test_gp_hyperparameters_are_checked_at_construction() -> None:
    with pytest.raises(rhi.ConfigError, match="noise_variance"):
        rhi.GaussianProcess(length_scales=1.0, signal_variance=1.0, noise_variance=-1e-3)
    with pytest.raises(rhi.ConfigError, match="signal_variance"):
        rhi.GaussianProcess(length_scales=1.0, signal_variance=0.0, noise_variance=1e-3)
    # 1/l² overflows below ~1.5e-154: the Jacobian was 0·∞ = NaN.
    for scale in (1e-155, [1.0, 1e-200], 1e155):
        with pytest.raises(rhi.ConfigError, match="length_scales"):
            rhi.GaussianProcess(length_scales=scale, signal_variance=1.0, noise_variance=1e-3)
    # At the smallest accepted length scale the Jacobian at a training input is finite.
    X = np.random.default_rng(0).normal(size=(10, 2))
    gp = rhi.GaussianProcess(length_scales=1e-150, signal_variance=1.0, noise_variance=1e-2)
    gp.fit(X, X[:, :1] ** 2)
    assert np.all(np.isfinite(gp.jacobian(X[3])))


def test_a_bad_world_value_in_a_study_file_names_the_file_and_the_world_key(
    tmp_path: Path,
) -> None:
    study = tmp_path / "study.toml"
    for text, key in [
        ("[world.physics]\ndt_s = -0.005\n", "world.physics.dt_s"),
        ("[world.camera]\nwidth_px = 0\n", "world.camera.width_px"),
        ("[world.noise]\npixel_sd_px = -1.0\n", "world.noise.pixel_sd_px"),
    ]:
        study.write_text(text)
        with pytest.raises(rhi.ConfigError) as info:
            rhi.load_study(study)
        message = str(info.value)
        assert str(study) in message and key in message, message
        assert "sensor_rate_hz" not in message, message
    # Without a file, the key still has its `world.` prefix.
    with pytest.raises(rhi.ConfigError, match=r"world\.physics\.dt_s"):
        rhi.Lab({"world": {"physics": {"dt_s": -0.005}}})


def test_a_recursive_or_too_deep_configuration_is_a_config_error_naming_the_path() -> None:
    # Before: SIGSEGV (the conversion recursed until the stack overflowed).
    out = _in_capped_child(
        """
        d = {}; d["grid"] = d
        deep = node = {}
        for _ in range(100_000):
            node["trial"] = {}; node = node["trial"]
        calls = (rhi.Lab, rhi.experiment_config, rhi.sweep, lambda c: rhi.sweep({}, config=c))
        for call in calls:
            for config in (d, deep):
                try:
                    call(config)
                    print("accepted")
                except rhi.ConfigError as e:
                    # The path of a 64-deep key is long: its start and the reason.
                    print(str(e)[:20], "...", str(e)[-90:])
        """
    )
    lines = out.splitlines()
    assert len(lines) == 8, out
    assert sum("contains itself" in line for line in lines) == 4, out
    assert sum("nested more than 64 levels" in line for line in lines) == 4, out
    # The path names where: `grid` (the dict under its own key), `trial.trial…`.
    assert all(line.startswith(("`grid", "`trial.trial")) for line in lines), out


def test_huge_arguments_are_refused_before_any_copy_naming_the_argument_and_the_limit() -> None:
    # Before: SIGABRT on the 24 GB copy of a broadcast view (the GP's point check came
    # after it), on a 10⁸-row estimator run and on 10¹⁰ values; a 10⁹ s reaching trial
    # asked for 3 TB; time_run(repeats=10**12), 1 000 001 conditions ran unbounded; a
    # negative port was a bare OverflowError.
    out = _in_capped_child(
        """
        lab = rhi.Lab({"trial": {"duration_s": 1.0, "settle_s": 0.5}})
        gp = rhi.GaussianProcess(length_scales=1.0, signal_variance=1.0, noise_variance=0.01)
        est = rhi.BodyEstimator("calibrated", model=lab.gp)
        rows = np.broadcast_to(0.0, (10**9, 3))
        cases = {
            "fit": lambda: gp.fit(rows, np.broadcast_to(0.0, (10**9, 2))),
            "predict": lambda: lab.gp.predict(rows),
            "bimodality": lambda: rhi.bimodality_coefficient(np.broadcast_to(0.0, (10**10,))),
            "intermediate": lambda: rhi.intermediate_fraction(np.broadcast_to(0.0, (10**10,))),
            "run": lambda: est.run({"joints": np.broadcast_to(0.0, (10**8, 3))}),
            "time_run": lambda: est.time_run({"joints": np.zeros((2, 3))}, np.zeros(3), repeats=10**12),
            "time_trial": lambda: lab.time_trial(repeats=10**12),
            "reaching": lambda: rhi.run_reaching(lab, duration_s=1e9, record=True),
            "conditions": lambda: lab.run_conditions({"distance_cm": np.full(1_000_001, 15.0)}),
            "port": lambda: lab.run_trial(port=-1),
        }
        for name, call in cases.items():
            try:
                call()
                print(name, "accepted")
            except (rhi.ResourceError, rhi.ConfigError) as e:
                print(name, type(e).__name__, e)
        """
    )
    said = dict(line.split(" ", 1) for line in out.splitlines())
    expected = {
        "fit": ("ResourceError", "1000000000 points", "23170"),
        "predict": ("ResourceError", "`X`", "(1000000000, 3)", "MAX_ARGUMENT_BYTES"),
        "bimodality": ("ResourceError", "`values`", "MAX_ARGUMENT_BYTES"),
        "intermediate": ("ResourceError", "`values`", "MAX_ARGUMENT_BYTES"),
        "run": ("ResourceError", "`sensations['joints']`", "100000000 rows", "MAX_RESULT_BYTES"),
        "time_run": ("ConfigError", "`repeats` = 1000000000000", "1000000"),
        "time_trial": ("ConfigError", "`repeats` = 1000000000000", "1000000"),
        "reaching": ("ConfigError", "reach.duration_s", "MAX_TRIAL_TICKS"),
        "conditions": ("ConfigError", "`conditions` = 1000001", "MAX_TRIALS"),
        "port": ("ConfigError", "`port` = -1", "65535"),
    }
    assert set(said) == set(expected), out
    for name, words in expected.items():
        assert all(w in said[name] for w in words), (name, said[name])
