"""The rubber hand's estimate (docs/SPEC.md §1, "The rubber hand's estimate") through
the bindings: the config key, the state and trace fields against a numpy
integration of SPEC.md's equations for r̂ (nothing of rhi's Rust code is reused), and the
trial row's visual drift."""

from __future__ import annotations

import numpy as np
import pytest

import rhi

N_JOINTS = 3
# Short trials read out at their last step (`end`; the default preset reads the cycle mean).
SHORT = {"trial": {"duration_s": 6.0, "readout": "end"}}


def gp():
    rng = np.random.default_rng(0)
    X = rng.uniform(-0.6, 0.6, (46, N_JOINTS)) + np.array([0.0, 0.785, -0.785])
    Y = np.c_[0.5 + 0.3 * np.sin(X[:, 0] + 0.5 * X[:, 1]), 0.4 + 0.2 * np.cos(X[:, 1] - X[:, 2])]
    return rhi.GaussianProcess(length_scales=[0.8, 1.1, 0.9], signal_variance=0.05, noise_variance=1e-5).fit(X, Y)


def test_the_config_key_is_off_by_default_and_checked():
    for preset in rhi.presets():
        assert rhi.preset_config(preset).get("rubber_hand") is None, preset
    assert rhi.experiment_config()["estimator"]["rubber_hand"] is None
    on = rhi.experiment_config({"estimator": {"rubber_hand": {}}})
    assert on["estimator"]["rubber_hand"] == {"sigma_r": 1.0, "sigma_o": 2.0}
    with pytest.raises(rhi.ConfigError, match="rubber_hand.sigma_r"):
        rhi.experiment_config({"estimator": {"rubber_hand": {"sigma_r": -1.0}}})
    with pytest.raises(rhi.ConfigError, match="rubber_hand.sigma_o"):
        rhi.experiment_config({"estimator": {"rubber_hand": {"sigma_o": 45.0}}})
    with pytest.raises(rhi.ConfigError, match="sigma_x"):
        rhi.experiment_config({"estimator": {"rubber_hand": {"sigma_x": 1.0}}})


def test_rubber_hand_follows_spec_equations():
    sigma_r, sigma_o = 0.7, 1.6
    x0 = np.array([0.05, 0.8, -0.8])
    # A coupling weak enough for the explicit Euler step (SPEC.md §1, "Stability of the
    # Euler step": where it is stiff, e.g. b1 = 100 with a1 = 1, the latent takes
    # semi-implicit sub-steps, checked against RK4 in crates/rhi-core/tests).
    est = rhi.BodyEstimator("paper", model=gp(), initial_belief=x0, b1=30.0, a1=0.05,
                            rubber_hand={"sigma_r": sigma_r, "sigma_o": sigma_o})
    cfg = est.config
    assert est.state["rubber_hand"].shape == (2,) and np.isnan(est.state["rubber_hand"]).all()
    T, quiet = 120, 10
    g0 = est.state["g_v"]
    o_v = np.tile(g0 + np.array([0.04, 0.01]), (T, 1))
    touch = np.r_[np.zeros(quiet), np.ones(T - quiet)]
    trace = est.run({"joints": np.tile(x0, (T, 1)), "touch": touch, "seen_touch": o_v,
                     "synchrony_s": np.full(T, 0.03)})
    # numpy Euler of SPEC.md §1 for r̂ given the trace's g_v, g_t, e_vt (likelihood reading):
    # step k uses the state after step k − 1 (row k − 1); the sensations are constant from
    # the first touch on, and before it e_vt = 0.
    dt, b1 = cfg["dt_s"], cfg["b1"]
    mu = o_v[0]
    r, e_r, e_o = mu.copy(), np.zeros(2), np.zeros(2)
    rs = []
    for k in range(T):
        if k == 0:
            coupling = np.zeros(2)
        else:
            g_t, g_v, e_vt = trace["g_t"][k - 1], trace["g_v"][k - 1], trace["e_vt"][k - 1, 0]
            coupling = 2.0 * b1 * g_t * (g_v - r) * e_vt
        r, e_r, e_o = (
            r + dt * (-e_r + e_o + coupling),
            e_r + dt * (r - mu - sigma_r * e_r),
            e_o + dt * (o_v[k] - r - sigma_o * e_o),
        )
        rs.append(r)
    np.testing.assert_allclose(trace["rubber_hand"], np.array(rs), rtol=0, atol=1e-12)
    state = est.state
    np.testing.assert_allclose(state["rubber_hand"], r, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(state["rubber_hand_prior"], mu)
    np.testing.assert_allclose(state["e_r"], e_r, rtol=0, atol=1e-12)
    np.testing.assert_allclose(state["e_o"], e_o, rtol=0, atol=1e-12)
    # The synchronous touch drew r̂ from o_v toward the own hand's g_v.
    assert np.dot(r - mu, trace["g_v"][-1] - mu) > 0
    # Off: the trace's r̂ is NaN throughout.
    off = rhi.BodyEstimator("paper", model=gp(), initial_belief=x0)
    t_off = off.run({"joints": np.tile(x0, (5, 1)), "seen_touch": o_v[:5]})
    assert t_off["rubber_hand"].shape == (5, 2) and np.isnan(t_off["rubber_hand"]).all()


def test_the_trial_row_carries_the_visual_drift():
    on_cfg = {**SHORT, "estimator": {"rubber_hand": {}}}
    row, trace = rhi.run_trial(15, config=on_cfg, seed=2)
    assert np.isfinite(row["visual_drift_cm"])
    assert row["visual_drift_cm"] == trace["visual_drift_cm"].iloc[-1]
    assert "rubber_hand_0" in trace.columns
    off_row, off_trace = rhi.run_trial(15, config=SHORT, seed=2)
    assert np.isnan(off_row["visual_drift_cm"])
    assert "visual_drift_cm" not in off_trace.columns
    # In the humans' orientation (rhi.stats.load: positive toward the rubber hand) the
    # robot's visual drift toward the real hand is negative.
    import pandas as pd

    m = rhi.stats.robot_measures(pd.DataFrame([row]))
    assert m["visual_drift_mm"].iloc[0] == pytest.approx(-10.0 * row["visual_drift_cm"])
