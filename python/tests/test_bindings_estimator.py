"""rhi.BodyEstimator through the bindings, against a numpy integration of SPEC.md §1.

The reference integrates the dynamics of SPEC.md §1 with explicit Euler, every derivative
at the current state, with g_v and its Jacobian computed in numpy from the GP's closed
form (SPEC.md §2) on the same training data: nothing of rhi's Rust code is reused.
"""

from __future__ import annotations

import numpy as np
import pytest

import rhi

N_JOINTS = 3


def training_set(seed=0, n=46):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-0.6, 0.6, (n, N_JOINTS)) + np.array([0.0, 0.785, -0.785])
    # A smooth map to two image coordinates of order 1 (normalised units).
    Y = np.c_[0.5 + 0.3 * np.sin(X[:, 0] + 0.5 * X[:, 1]), 0.4 + 0.2 * np.cos(X[:, 1] - X[:, 2])]
    return X, Y


class NumpyGP:
    """The GP of SPEC.md §2 in numpy: mean m + k(x, X) α, α = (K + σ_n² I)⁻¹ (Y − m)."""

    def __init__(self, X, Y, ls, sf2, sn2):
        self.X, self.ls, self.sf2 = X, np.asarray(ls, float), sf2
        self.m = Y.mean(axis=0)
        K = self.k(X)
        self.alpha = np.linalg.solve(K + sn2 * np.eye(len(X)), Y - self.m)

    def k(self, A):
        r2 = (((A[:, None, :] - self.X[None, :, :]) / self.ls) ** 2).sum(-1)
        return self.sf2 * np.exp(-0.5 * r2)

    def value_and_jacobian(self, x):
        kx = self.k(x[None, :])[0]  # (N,)
        value = self.m + kx @ self.alpha
        # ∂k_i/∂x_d = −k_i (x_d − X_id) / l_d²
        dk = -kx[:, None] * (x[None, :] - self.X) / self.ls**2  # (N, D)
        return value, self.alpha.T @ dk  # (O,), (O, D)


def reference_run(cfg, model, belief0, sens, variant="likelihood"):
    """Explicit Euler of SPEC.md §1 from x̂ = μ = belief0, error units 0."""
    dt, lam = cfg["dt_s"], cfg["lambda"]
    sx, sp, svt = np.array(cfg["sigma_x"]), np.array(cfg["sigma_p"]), np.array(cfg["sigma_vt"])
    a1, b1, a2, b2 = cfg["a1"], cfg["b1"], cfg["a2"], cfg["b2"]
    x = np.array(belief0, float)
    mu = x.copy()
    e_x, e_p = np.zeros(N_JOINTS), np.zeros(N_JOINTS)
    e_vt = np.zeros(1 if variant == "likelihood" else 2)
    beliefs, g_ts = [], []
    for k in range(len(sens["joints"])):
        s_p, s_t = sens["joints"][k], sens["touch"][k]
        o_v, delta = sens["seen_touch"][k], sens["synchrony_s"][k]
        g, J = model.value_and_jacobian(x)
        if np.isnan(o_v).any() or np.isnan(delta):
            g_t, grad = 0.0, np.zeros(N_JOINTS)
        else:
            g_t = s_t * a1 * np.exp(-b1 * np.sum((g - o_v) ** 2)) * a2 * np.exp(-b2 * delta**2)
            grad = g_t * (-2 * b1) * (g - o_v) @ J
        if variant == "likelihood":
            x_dot = -e_x + e_p + grad * e_vt[0]
            e_vt_dot = np.array([s_t - g_t - svt[0] * e_vt[0]])
        else:
            x_dot = -e_x + e_p + J.T @ e_vt
            drive = np.zeros(2) if np.isnan(o_v).any() else g_t * (o_v - g)
            e_vt_dot = drive - svt * e_vt
        x_new = x + dt * x_dot
        mu_new = mu + dt * lam * e_x
        e_x = e_x + dt * (x - mu - sx * e_x)
        e_p = e_p + dt * (s_p - x - sp * e_p)
        e_vt = e_vt + dt * e_vt_dot
        x, mu = x_new, mu_new
        beliefs.append(x.copy())
        # What the trace records: g_t at the new belief with this step's sensations.
        g_new = model.value_and_jacobian(x)[0]
        if np.isnan(o_v).any() or np.isnan(delta):
            g_ts.append(0.0)
        else:
            g_ts.append(s_t * a1 * np.exp(-b1 * np.sum((g_new - o_v) ** 2)) * a2 * np.exp(-b2 * delta**2))
    return np.array(beliefs), np.array(g_ts)


@pytest.fixture(scope="module")
def models():
    X, Y = training_set()
    ls, sf2, sn2 = [0.8, 1.1, 0.9], 0.05, 1e-5
    gp = rhi.GaussianProcess(length_scales=ls, signal_variance=sf2, noise_variance=sn2).fit(X, Y)
    assert gp.jitter == 0.0
    return gp, NumpyGP(X, Y, ls, sf2, sn2)


def stimulation(T=120, seed=1, model=None):
    rng = np.random.default_rng(seed)
    x_true = np.array([0.05, 0.8, -0.8])
    joints = x_true + 0.005 * rng.normal(size=(T, N_JOINTS))
    touch = (np.arange(T) % 40 < 10).astype(float)
    o_v = model.value_and_jacobian(x_true + np.array([0.1, 0.0, 0.0]))[0]
    seen = np.tile(o_v, (T, 1))
    seen[:5] = np.nan  # not seen at first
    delta = np.full(T, 0.05)
    delta[:20] = np.nan  # no pair of onsets yet
    return {"joints": joints, "touch": touch, "seen_touch": seen, "synchrony_s": delta}


@pytest.mark.parametrize("variant", ["likelihood", "gated_fusion"])
def test_run_equals_a_numpy_euler_integration_of_spec_section_1(models, variant):
    gp, ref = models
    est = rhi.BodyEstimator(model=gp, initial_belief=[0.25, 1.0, -0.6], b1=20.0, visuo_tactile=variant)
    sens = stimulation(model=ref)
    trace = est.run(sens)
    T = len(sens["joints"])
    want, g_t = reference_run(est.config, ref, [0.25, 1.0, -0.6], sens, variant)
    assert trace["belief"].shape == (T, N_JOINTS)
    np.testing.assert_allclose(trace["belief"], want, rtol=0, atol=1e-10)
    np.testing.assert_allclose(trace["g_t"], g_t, rtol=0, atol=1e-10)
    np.testing.assert_allclose(trace["time_s"], 0.05 * np.arange(1, T + 1), rtol=1e-12)
    assert trace["e_vt"].shape == (T, 1 if variant == "likelihood" else 2)
    assert est.steps == T
    assert g_t.max() > 1e-3  # the touch term was really exercised


@pytest.mark.parametrize("variant", ["likelihood", "gated_fusion"])
def test_reference_with_distinct_variances_and_learning_rate(models, variant):
    # The presets hold σ_x = σ_p = 1 and λ = 1, where swapping one variance for another (or
    # dropping λ) changes nothing: here every σ and λ differ, per joint, so each enters the
    # Euler integration where SPEC.md §1 puts it.
    gp, ref = models
    est = rhi.BodyEstimator(
        model=gp,
        initial_belief=[0.25, 1.0, -0.6],
        b1=20.0,
        a1=0.8,
        visuo_tactile=variant,
        sigma_x=[0.7, 1.3, 0.9],
        sigma_p=[1.6, 0.5, 1.2],
        sigma_vt=[1.7, 0.6],
        **{"lambda": 0.4},
    )
    cfg = est.config
    assert cfg["sigma_x"] == [0.7, 1.3, 0.9] and cfg["sigma_p"] == [1.6, 0.5, 1.2]
    assert cfg["lambda"] == 0.4 and cfg["sigma_vt"] == [1.7, 0.6]
    sens = stimulation(model=ref)
    trace = est.run(sens)
    want, g_t = reference_run(cfg, ref, [0.25, 1.0, -0.6], sens, variant)
    np.testing.assert_allclose(trace["belief"], want, rtol=0, atol=1e-10)
    np.testing.assert_allclose(trace["g_t"], g_t, rtol=0, atol=1e-10)
    assert g_t.max() > 1e-3


def test_step_by_step_equals_run(models):
    gp, ref = models
    sens = stimulation(T=40, model=ref)
    a = rhi.BodyEstimator(model=gp, initial_belief=[0.2, 0.9, -0.7], b1=20.0)
    b = rhi.BodyEstimator(model=gp, initial_belief=[0.2, 0.9, -0.7], b1=20.0)
    trace = a.run(sens)
    for k in range(40):
        seen = sens["seen_touch"][k]
        delta = sens["synchrony_s"][k]
        state = b.step(
            sens["joints"][k],
            touch=float(sens["touch"][k]),
            seen_touch=None if np.isnan(seen).all() else seen,
            synchrony_s=None if np.isnan(delta) else float(delta),
        )
        np.testing.assert_array_equal(state["belief"], trace["belief"][k])
        assert state["free_energy"] == trace["free_energy"][k]
    assert state["steps"] == 40 and state["time_s"] == pytest.approx(2.0)
    assert state["g_v_jacobian"].shape == (2, N_JOINTS)
    np.testing.assert_allclose(state["g_v"], ref.value_and_jacobian(state["belief"])[0], atol=1e-12)


def test_overrides_come_through_serde_and_defaults_from_rust(models):
    gp, _ = models
    paper = rhi.preset_config("paper")
    assert set(rhi.presets()) >= {"paper", "calibrated"}
    est = rhi.BodyEstimator("paper", model=gp, b1=20.0, modality="visuotactile", sigma_p=[2, 2, 2])
    cfg = est.config
    assert cfg["b1"] == 20.0 and cfg["modality"] == "visuotactile" and cfg["sigma_p"] == [2.0, 2.0, 2.0]
    for key in set(paper) - {"b1", "modality", "sigma_p"}:
        assert cfg[key] == paper[key], key
    assert est.modality == "visuotactile"
    est.modality = "proprioception"
    assert est.modality == "proprioception"
    with pytest.raises(rhi.ConfigError):
        est.modality = "touch"
    with pytest.raises(TypeError, match="b11"):
        rhi.BodyEstimator(model=gp, b11=3.0)
    with pytest.raises(rhi.ConfigError, match="b1"):
        rhi.BodyEstimator(model=gp, b1="wide")
    with pytest.raises(rhi.ConfigError, match="visuo_tactile"):
        rhi.BodyEstimator(model=gp, visuo_tactile="fusion")
    with pytest.raises(rhi.ConfigError, match="unknown preset"):
        rhi.BodyEstimator("fast", model=gp)
    with pytest.raises(rhi.ConfigError, match="unstable"):
        rhi.BodyEstimator(model=gp, dt_s=5.0)


def test_reset_restarts_the_run(models):
    gp, ref = models
    sens = stimulation(T=30, model=ref)
    est = rhi.BodyEstimator(model=gp, initial_belief=[0.2, 0.9, -0.7])
    first = est.run(sens)
    est.reset([0.2, 0.9, -0.7])
    assert est.steps == 0
    again = est.run(sens)
    np.testing.assert_array_equal(first["belief"], again["belief"])
    assert est.time_run(sens, [0.2, 0.9, -0.7], repeats=3) > 0.0


def test_a_divergent_estimator_raises_numerical_error_and_keeps_its_state(models):
    gp, _ = models
    est = rhi.BodyEstimator(model=gp, initial_belief=[-1e308] * 3)
    with pytest.raises(rhi.NumericalError, match="diverged at step 0"):
        est.step([1e308] * 3)
    assert est.steps == 0
    np.testing.assert_array_equal(est.state["belief"], [-1e308] * 3)


def test_the_model_must_be_fitted_and_map_to_two_image_coordinates(models):
    gp, _ = models
    with pytest.raises(rhi.RhiError, match="not fitted"):
        rhi.BodyEstimator(model=rhi.GaussianProcess(length_scales=1.0, signal_variance=1.0, noise_variance=1e-4))
    X, Y = training_set()
    three = rhi.GaussianProcess(length_scales=1.0, signal_variance=1.0, noise_variance=1e-4).fit(X, np.c_[Y, Y[:, 0]])
    with pytest.raises(rhi.ShapeError, match="output dimension"):
        rhi.BodyEstimator(model=three)
    with pytest.raises(TypeError):
        rhi.BodyEstimator(model=np.zeros(3))


def test_registry_parameters_are_estimator_fields_and_variances_take_one_value():
    # The one parameter registry (rhi_core::fe::Param): every name is a field of the
    # estimator's configuration, and a variance given as one number sets every component.
    config = rhi.preset_config("calibrated")
    names = [p["name"] for p in rhi._rhi.parameters()]
    assert {"a1", "b1", "a2", "b2", "lambda", "sigma_x", "sigma_p", "sigma_v", "sigma_vt"} == set(names)
    assert set(names) <= set(config)
    for p in rhi._rhi.parameters():
        assert 0 < p["low"] < p["high"]
    gp = rhi.GaussianProcess(length_scales=[1.0] * 3, signal_variance=1.0, noise_variance=1e-4)
    gp.fit(np.zeros((1, 3)), np.zeros((1, 2)))
    est = rhi.BodyEstimator("calibrated", model=gp, initial_belief=[0.0, 0.0, 0.0], sigma_p=2.0, b1=30.0)
    assert est.config["sigma_p"] == [2.0, 2.0, 2.0]
    assert est.config["b1"] == 30.0
    # Lists still go through the configuration's own fields.
    est = rhi.BodyEstimator("calibrated", model=gp, initial_belief=[0.0, 0.0, 0.0], sigma_p=[1.0, 2.0, 3.0])
    assert est.config["sigma_p"] == [1.0, 2.0, 3.0]
