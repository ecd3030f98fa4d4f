"""One object used from two Python threads.

A call that releases the GIL (``GaussianProcess.predict``, ``BodyEstimator.run``,
``World.run``) keeps running in its thread while another thread calls a method of the same
object. Before the fix, a method changing the object then failed with pyo3's
``PanicException: Already borrowed`` (a ``BaseException`` that ``except Exception``
misses). Now it either waits for the running call (GaussianProcess.fit and
fit_hyperparameters, the readers of every class) or raises ``rhi.BusyError``, an
``rhi.RhiError`` (BodyEstimator.step/run/reset, World.tick/run).

Every expected value is an independent serial call on a fresh object with the same data,
never what the concurrent call itself returned.

The running call is known to be inside the binding when its argument's ``__array__`` is
called (numpy's conversion, done by the binding before it releases the GIL); a short
sleep then lets it reach the released section, and ``is_alive()`` checks that it is still
running when the other thread's call is made.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import rhi

N_JOINTS = 3
#: Seconds the running call must last at least (the other call lands inside it).
MIN_RUN_S = 0.5
#: Sleep after the running call signalled that it is inside the binding.
SETTLE_S = 0.1


class Signalling:
    """An array-like that sets `entered` when the binding converts it (inside the call)."""

    def __init__(self, array):
        self.array = array
        self.entered = threading.Event()

    def __array__(self, dtype=None, copy=None):
        self.entered.set()
        return self.array if dtype is None else self.array.astype(dtype)


class Running:
    """`call()` in a thread; `value` or `error` when it has returned."""

    def __init__(self, call, entered: threading.Event):
        self.value = None
        self.error: BaseException | None = None
        self.entered = entered
        self.thread = threading.Thread(target=self._run, args=(call,), daemon=True)

    def _run(self, call):
        try:
            self.value = call()
        except BaseException as e:  # noqa: BLE001 - a PanicException must reach the test
            self.error = e

    def __enter__(self):
        self.thread.start()
        assert self.entered.wait(30.0), "the running call never converted its argument"
        time.sleep(SETTLE_S)
        assert self.thread.is_alive(), "the running call ended before the other call"
        return self

    def __exit__(self, *exc):
        self.thread.join(120.0)
        assert not self.thread.is_alive()

    def result(self):
        self.thread.join(120.0)
        if self.error is not None:
            raise self.error
        return self.value


def gp_data(seed, n, d=N_JOINTS, o=2):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1.0, 1.0, (n, d))
    Y = np.c_[np.sin(X[:, 0] + 0.5 * X[:, 1]), np.cos(X[:, 1] - X[:, 2])][:, :o]
    return X, Y + 0.01 * rng.normal(size=Y.shape)


def new_gp():
    return rhi.GaussianProcess(length_scales=0.7, signal_variance=1.0, noise_variance=1e-3)


@pytest.fixture(scope="module")
def big():
    """A GP on 2000 points and a query long enough that `predict` lasts ≥ MIN_RUN_S."""
    X, Y = gp_data(0, 2000)
    gp = new_gp().fit(X, Y)
    rng = np.random.default_rng(1)
    m = 50_000
    while True:
        Xs = rng.uniform(-1.0, 1.0, (m, N_JOINTS))
        start = time.perf_counter()
        gp.predict(Xs)
        if time.perf_counter() - start >= MIN_RUN_S or m >= 4_000_000:
            break
        m *= 2
    return X, Y, Xs


def check_busy(call, method):
    """`call()` raises rhi.BusyError, an RhiError and an Exception, naming `method`."""
    try:
        call()
    except Exception as e:  # what user code writes; a PanicException would escape it
        assert isinstance(e, rhi.BusyError), repr(e)
        assert isinstance(e, rhi.RhiError) and isinstance(e, RuntimeError)
        assert method in str(e), str(e)
        return
    pytest.fail(f"{method} did not raise while the object was in use")


def test_fit_while_predict_runs_waits(big):
    X, Y, Xs = big
    gp = new_gp().fit(X, Y)
    X2, Y2 = gp_data(2, 300)
    query = Signalling(Xs)
    with Running(lambda: gp.predict(query), query.entered) as running:
        assert gp.fit(X2, Y2) is gp
    probe = gp_data(3, 50)[0]
    # The running predict used the old model, fit installed the new one.
    np.testing.assert_allclose(running.result()[:1000], new_gp().fit(X, Y).predict(Xs[:1000]), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(gp.predict(probe), new_gp().fit(X2, Y2).predict(probe), rtol=1e-12, atol=1e-12)
    assert gp.n_train == 300


def test_fit_hyperparameters_while_predict_runs_waits(big):
    X, Y, Xs = big
    gp = new_gp().fit(X, Y)
    X2, Y2 = gp_data(4, 60)
    query = Signalling(Xs)
    with Running(lambda: gp.predict(query), query.entered) as running:
        assert gp.fit_hyperparameters(X2, Y2, fixed=("noise_variance",)) is gp
    serial = new_gp().fit_hyperparameters(X2, Y2, fixed=("noise_variance",))
    np.testing.assert_allclose(gp.length_scales, serial.length_scales, rtol=1e-12)
    assert gp.signal_variance == pytest.approx(serial.signal_variance, rel=1e-12)
    assert gp.fit_report == serial.fit_report
    np.testing.assert_allclose(running.result()[-1000:], new_gp().fit(X, Y).predict(Xs[-1000:]), rtol=1e-12, atol=1e-12)


def test_concurrent_predicts_agree_with_a_serial_one(big):
    X, Y, Xs = big
    gp = new_gp().fit(X, Y)
    serial = new_gp().fit(X, Y).predict(Xs)
    query = Signalling(Xs)
    with Running(lambda: gp.predict(query), query.entered) as first:
        second = gp.predict(Xs)
    np.testing.assert_array_equal(first.result(), serial)
    np.testing.assert_array_equal(second, serial)


def stimulation(t, seed=5):
    rng = np.random.default_rng(seed)
    joints = np.array([0.0, 0.785, -0.785]) + 0.05 * rng.normal(size=(t, N_JOINTS))
    touch = (np.arange(t) % 50 < 10).astype(float)
    seen = np.where(touch[:, None] > 0, [0.45, 0.40], np.nan)
    return {"joints": joints, "touch": touch, "seen_touch": seen, "synchrony_s": np.zeros(t)}


@pytest.fixture(scope="module")
def estimator_case():
    """A g_v on 2000 points and T rows of sensations that `run` takes ≥ MIN_RUN_S on."""
    X, Y = gp_data(6, 2000)
    X = X * 0.6 + np.array([0.0, 0.785, -0.785])
    model = new_gp().fit(X, Y)
    t = 2_000
    while True:
        sens = stimulation(t)
        start = time.perf_counter()
        rhi.BodyEstimator(model=model).run(sens)
        if time.perf_counter() - start >= MIN_RUN_S or t >= 2_000_000:
            return model, sens
        t *= 2


def run_estimator_with(model, sens, during):
    """`during(estimator)` while `estimator.run(sens)` runs in a thread; the run's trace."""
    est = rhi.BodyEstimator(model=model)
    joints = Signalling(sens["joints"])
    with Running(lambda: est.run({**sens, "joints": joints}), joints.entered) as running:
        during(est)
    return est, running.result()


@pytest.mark.parametrize(
    "method,call",
    [
        ("BodyEstimator.step", lambda est, sens: est.step(sens["joints"][0])),
        ("BodyEstimator.run", lambda est, sens: est.run(sens)),
        ("BodyEstimator.reset", lambda est, sens: est.reset(np.zeros(N_JOINTS))),
        ("BodyEstimator.time_run", lambda est, sens: est.time_run(sens, np.zeros(N_JOINTS), repeats=1)),
        ("BodyEstimator.modality", lambda est, sens: setattr(est, "modality", "both")),
    ],
)
def test_estimator_change_while_run_runs_raises_busy(estimator_case, method, call):
    model, sens = estimator_case
    est, trace = run_estimator_with(model, sens, lambda est: check_busy(lambda: call(est, sens), method))
    # The refused call changed nothing: the run equals a serial one on a fresh estimator.
    serial = rhi.BodyEstimator(model=model).run(sens)
    t = len(sens["joints"])
    np.testing.assert_array_equal(trace["belief"], serial["belief"])
    assert est.steps == t
    np.testing.assert_array_equal(est.state["belief"], serial["belief"][-1])


def test_estimator_readers_wait_for_the_run(estimator_case):
    model, sens = estimator_case
    t = len(sens["joints"])
    seen = {}

    def read(est):
        seen["steps"] = est.steps
        seen["belief"] = est.state["belief"]

    _, trace = run_estimator_with(model, sens, read)
    assert seen["steps"] == t
    np.testing.assert_array_equal(seen["belief"], rhi.BodyEstimator(model=model).run(sens)["belief"][-1])


@pytest.fixture(scope="module")
def world_ticks():
    """A number of ticks that `World.run` takes ≥ MIN_RUN_S on."""
    n = 100
    while True:
        start = time.perf_counter()
        rhi.World(seed=7).run(n)
        if time.perf_counter() - start >= MIN_RUN_S or n >= 1_000_000:
            return n
        n *= 2


@pytest.mark.parametrize(
    "method,call",
    [("World.tick", lambda w: w.tick()), ("World.run", lambda w: w.run(3))],
)
def test_world_change_while_run_runs_raises_busy(world_ticks, method, call):
    # `n` is an int, converted by pyo3 without Python code: the thread signals just before
    # the call, and Running's settle sleep lets it reach the part without the GIL.
    entered = threading.Event()
    world = rhi.World(seed=7)

    def run():
        entered.set()
        return world.run(world_ticks)

    with Running(run, entered) as running:
        check_busy(lambda: call(world), method)
        # A reader waits for the run instead.
        assert world.time_s == pytest.approx(world_ticks * world.sensor_period_s, rel=1e-9)
    serial = rhi.World(seed=7).run(world_ticks)
    np.testing.assert_array_equal(running.result()["estimated_joints_rad"], serial["estimated_joints_rad"])
    np.testing.assert_array_equal(running.result()["time_s"], serial["time_s"])
