"""The one exception hierarchy (crates/rhi-py/src/errors.rs), each class raised by a real
bad input, and no Rust panic reaching Python."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import rhi
from rhi import _rhi

HIERARCHY = {
    "ConfigError": (ValueError,),
    "ShapeError": (ValueError,),
    "NotFiniteError": (ValueError,),
    "NumericalError": (ArithmeticError,),
    "SimulationError": (),
    "BusyError": (RuntimeError,),
    "LogError": (OSError,),
}


def test_the_hierarchy():
    assert issubclass(rhi.RhiError, Exception) and not issubclass(rhi.RhiError, ValueError)
    for name, std in HIERARCHY.items():
        cls = getattr(rhi, name)
        assert cls is getattr(_rhi, name)
        assert issubclass(cls, rhi.RhiError), name
        for base in std:
            assert issubclass(cls, base), (name, base)
        others = {ValueError, ArithmeticError, OSError} - set(std)
        assert not any(issubclass(cls, o) for o in others), name
        assert cls.__module__ == "rhi"
        assert cls.__doc__
    assert rhi.RhiError.__module__ == "rhi"


@pytest.fixture(scope="module")
def gp():
    rng = np.random.default_rng(0)
    X = rng.uniform(-1.0, 1.0, (20, 3))
    return rhi.GaussianProcess(length_scales=1.0, signal_variance=1.0, noise_variance=1e-4).fit(X, X[:, :2])


def raised(f):
    with pytest.raises(Exception) as info:
        f()
    return info.value


def test_each_class_is_raised_by_a_real_bad_input(gp, tmp_path):
    cases = {
        "ConfigError": lambda: rhi.BodyEstimator("no_such_preset", model=gp),
        "ShapeError": lambda: gp.predict(np.zeros((2, 4))),
        "NotFiniteError": lambda: gp.predict(np.array([[0.0, np.inf, 0.0]])),
        "NumericalError": lambda: rhi.GaussianProcess(
            length_scales=1.0, signal_variance=1.7e308, noise_variance=1.7e308
        ).fit(np.zeros((2, 1)), np.zeros(2)),
        "LogError": lambda: rhi.Lab({"trial": {"duration_s": 6.0}}).run_trial(
            mcap=tmp_path / "missing" / "folder" / "trial.mcap"
        ),
    }
    for name, f in cases.items():
        e = raised(f)
        assert type(e) is getattr(rhi, name), (name, type(e), e)
        assert str(e)
    # A plain RhiError: using a model before it is trained.
    e = raised(lambda: rhi.GaussianProcess(length_scales=1.0, signal_variance=1.0, noise_variance=1e-4).jacobian([0.0]))
    assert type(e) is rhi.RhiError
    # TypeError (Python's convention) for unknown keywords and keys.
    assert type(raised(lambda: rhi.BodyEstimator(model=gp, beta=1.0))) is TypeError
    assert type(raised(lambda: rhi.World({"camera": {"zoom": 2}}))) is TypeError


def test_a_bad_urdf_is_a_config_error_naming_the_file_and_the_link(tmp_path):
    # The project's own UR5 without the forearm's collision shape (where the skin lives).
    urdf = Path(rhi.__file__).resolve().parents[2] / "crates" / "rhi-sim" / "assets" / "ur5.urdf"
    if not urdf.is_file():
        pytest.skip("the UR5 URDF of the repository is not here")
    text, n = re.subn(
        r'(<link name="forearm_link">.*?)<collision[ >].*?</collision>', r"\1", urdf.read_text(), flags=re.S
    )
    assert n == 1
    bad = tmp_path / "no_forearm_collision.urdf"
    bad.write_text(text)
    with pytest.raises(rhi.ConfigError, match=r"no_forearm_collision\.urdf.*forearm_link"):
        rhi.World({"urdf": bad})
    with pytest.raises(rhi.LogError):
        rhi.World({"urdf": tmp_path / "absent.urdf"})


def test_errors_of_a_sweep_keep_their_class_and_name_the_condition():
    lab = rhi.Lab({"trial": {"duration_s": 6.0}})
    with pytest.raises(rhi.ConfigError, match="grid.distances_cm"):
        lab.sweep({"distances_cm": [1000.0]})


def test_no_panic_exception_type_escapes():
    # pyo3 turns a Rust panic into pyo3_runtime.PanicException, a BaseException that
    # `except Exception` does not catch. The bindings catch panics (errors::guard) and raise
    # SimulationError instead; here every bad input above ends in an Exception subclass,
    # and the panic type is never among them.
    for f in (
        lambda: rhi.GaussianProcess(length_scales=1.0, signal_variance=1.0, noise_variance=1e-4).fit(
            np.zeros((0, 3)), np.zeros((0, 2))
        ),
        lambda: rhi.GaussianProcess(length_scales=[], signal_variance=1.0, noise_variance=1e-4).fit(
            np.zeros((3, 0)), np.zeros((3, 2))
        ),
        lambda: rhi.BodyEstimator(
            model=rhi.GaussianProcess(length_scales=1.0, signal_variance=1.0, noise_variance=1e-4).fit(
                np.zeros((1, 3)), np.zeros((1, 2))
            ),
            n_joints=0,
        ),
        lambda: rhi.bci.CausalInference({"p_common": 2.0}),
        lambda: rhi.World({"sensor_rate_hz": 0.0}),
        lambda: rhi.Lab({"learn": {"samples": 0}}),
    ):
        with pytest.raises(Exception) as info:
            f()
        assert isinstance(info.value, (rhi.RhiError, TypeError)), repr(info.value)
        assert type(info.value).__name__ != "PanicException"


def test_a_trial_distance_out_of_range_is_a_config_error():
    # Shared with the study files and `rhi trial --distance-cm`: a
    # distance of 0 gave relative_drift = -inf with no error.
    lab = rhi.Lab({"trial": {"duration_s": 1.0, "settle_s": 0.5}})
    for d in (0.0, 1e9, 1e-300):
        with pytest.raises(rhi.ConfigError, match="distance_cm"):
            lab.run_trial(d)
    with pytest.raises(rhi.ConfigError, match="distance_cm"):
        lab.run_conditions({"distance_cm": [15.0, 0.0]})


def test_an_invalid_estimator_in_a_condition_column_names_its_first_condition():
    # An estimator the previous condition had is not validated again; the error still
    # names the first condition that has it, whether it follows valid ones or repeats.
    lab = rhi.Lab({"trial": {"duration_s": 1.0, "settle_s": 0.5}})
    cases = (([30.0, 30.0, -1.0, 30.0], 2), ([30.0, -1.0, -1.0], 1), ([-1.0, 30.0], 0))
    for b1, first in cases:
        columns = {"distance_cm": [15.0] * len(b1), "b1": b1}
        with pytest.raises(rhi.ConfigError, match=rf"condition {first} \(.*b1"):
            lab.run_conditions(columns)
