"""rhi.GaussianProcess through the bindings, against scikit-learn and finite differences.

scikit-learn's GaussianProcessRegressor(ConstantKernel(σ_f²) * RBF(l), alpha=σ_n²,
optimizer=None, normalize_y=False) is the same model with a zero mean (SPEC.md §2): its
predictive mean, latent variance and log marginal likelihood must equal rhi's to 1e-9.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel

import rhi


def sklearn_gp(X, Y, length_scales, sf2, sn2):
    kernel = ConstantKernel(sf2, "fixed") * RBF(length_scale=length_scales, length_scale_bounds="fixed")
    return GaussianProcessRegressor(kernel, alpha=sn2, optimizer=None, normalize_y=False).fit(X, Y)


def data(seed, n, d, o, m):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-2.0, 2.0, (n, d))
    W = rng.normal(size=(d, o))
    Y = np.sin(X @ W) + 0.3 * np.cos(2.0 * X[:, :1]) + 0.01 * rng.normal(size=(n, o))
    Xs = rng.uniform(-2.5, 2.5, (m, d))
    ls = rng.uniform(0.5, 2.0, d)
    sf2 = float(rng.uniform(0.5, 2.0))
    sn2 = float(rng.uniform(1e-4, 1e-2))
    return X, Y, Xs, ls, sf2, sn2


SHAPES = [(1, 1, 1, 4), (7, 1, 2, 5), (20, 3, 2, 9), (46, 3, 2, 13), (60, 5, 3, 8), (33, 2, 1, 1)]


@pytest.mark.parametrize("seed,shape", list(enumerate(SHAPES)))
def test_mean_variance_and_lml_equal_sklearn_with_zero_mean(seed, shape):
    n, d, o, m = shape
    X, Y, Xs, ls, sf2, sn2 = data(seed, n, d, o, m)
    gp = rhi.GaussianProcess(length_scales=ls, signal_variance=sf2, noise_variance=sn2, mean="zero")
    assert gp.fit(X, Y) is gp
    sk = sklearn_gp(X, Y, ls, sf2, sn2)
    mean = np.asarray(sk.predict(Xs)).reshape(m, o)
    got = gp.predict(Xs)
    assert got.shape == (m, o) and got.dtype == np.float64
    np.testing.assert_allclose(got, mean, rtol=0, atol=1e-9)
    # The latent variance is the same for every output: scikit-learn's std of one output.
    _, std = sklearn_gp(X, Y[:, 0], ls, sf2, sn2).predict(Xs, return_std=True)
    var = gp.predict_var(Xs)
    assert var.shape == (m,)
    np.testing.assert_allclose(var, std**2, rtol=0, atol=1e-9)
    np.testing.assert_allclose(gp.log_marginal_likelihood(), sk.log_marginal_likelihood_value_, rtol=1e-9)
    assert (gp.input_dim, gp.output_dim, gp.n_train) == (d, o, n)


def test_one_length_scale_for_every_dimension_and_one_dimensional_targets():
    X, Y, Xs, _, sf2, sn2 = data(10, 25, 3, 1, 6)
    gp = rhi.GaussianProcess(length_scales=1.3, signal_variance=sf2, noise_variance=sn2, mean="zero")
    gp.fit(X, Y[:, 0])
    sk = sklearn_gp(X, Y[:, 0], 1.3, sf2, sn2)
    np.testing.assert_allclose(gp.predict(Xs)[:, 0], sk.predict(Xs), rtol=0, atol=1e-9)
    np.testing.assert_array_equal(gp.length_scales, [1.3, 1.3, 1.3])


def test_data_mean_is_the_training_mean_added_to_a_zero_mean_gp_of_the_centred_targets():
    X, Y, Xs, ls, sf2, sn2 = data(11, 30, 3, 2, 7)
    gp = rhi.GaussianProcess(length_scales=ls, signal_variance=sf2, noise_variance=sn2).fit(X, Y)
    assert gp.mean == "data"
    np.testing.assert_allclose(gp.mean_constants, Y.mean(axis=0), rtol=1e-14)
    sk = sklearn_gp(X, Y - Y.mean(axis=0), ls, sf2, sn2)
    np.testing.assert_allclose(gp.predict(Xs), sk.predict(Xs) + Y.mean(axis=0), rtol=0, atol=1e-9)


def central_difference(f, x, h=1e-6):
    cols = []
    for k in range(len(x)):
        e = np.zeros_like(x)
        e[k] = h
        cols.append((f(x + e) - f(x - e)) / (2 * h))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("mean", ["data", "zero"])
def test_jacobian_and_variance_gradient_equal_finite_differences_of_predict(mean):
    X, Y, Xs, ls, sf2, sn2 = data(12, 40, 3, 2, 5)
    gp = rhi.GaussianProcess(length_scales=ls, signal_variance=sf2, noise_variance=sn2, mean=mean).fit(X, Y)
    for x in Xs:
        J = gp.jacobian(x)
        assert J.shape == (2, 3)
        fd = central_difference(lambda z: gp.predict(z[None, :])[0], x)
        np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-8)
        g = gp.predict_var_gradient(x)
        fd_var = central_difference(lambda z: gp.predict_var(z[None, :])[0], x)
        np.testing.assert_allclose(g, fd_var, rtol=1e-6, atol=1e-8)


def test_fit_hyperparameters_reaches_a_stationary_point_of_sklearns_lml():
    X, Y, _, ls, sf2, sn2 = data(13, 35, 2, 2, 1)
    gp = rhi.GaussianProcess(length_scales=ls, signal_variance=sf2, noise_variance=sn2, mean="zero")
    assert gp.fit_hyperparameters(X, Y, fixed=("noise_variance",)) is gp
    report = gp.fit_report
    assert report is not None and report["lml_final"] >= report["lml_initial"]
    assert gp.noise_variance == sn2
    # scikit-learn's log marginal likelihood, as a function of log θ, at rhi's optimum:
    # equal to rhi's, and with a vanishing gradient in the free hyperparameters.
    theta = np.log(np.r_[gp.signal_variance, gp.length_scales])
    sk = sklearn_gp(X, Y, gp.length_scales, gp.signal_variance, sn2)
    np.testing.assert_allclose(sk.log_marginal_likelihood_value_, gp.log_marginal_likelihood(), rtol=1e-9)
    free = GaussianProcessRegressor(ConstantKernel(1.0) * RBF(np.ones(2)), alpha=sn2, optimizer=None).fit(X, Y)
    lml, grad = free.log_marginal_likelihood(theta, eval_gradient=True)
    np.testing.assert_allclose(lml, gp.log_marginal_likelihood(), rtol=1e-9)
    assert np.max(np.abs(grad)) < 1e-4 * max(1.0, abs(lml))


def test_fixed_hyperparameters_stay_and_names_are_checked():
    X, Y, _, ls, sf2, sn2 = data(14, 30, 3, 2, 1)
    gp = rhi.GaussianProcess(length_scales=ls, signal_variance=sf2, noise_variance=sn2)
    gp.fit_hyperparameters(X, Y, fixed=["length_scale", "noise_variance"])
    np.testing.assert_array_equal(gp.length_scales, ls)
    assert gp.noise_variance == sn2 and gp.signal_variance != sf2
    gp2 = rhi.GaussianProcess(length_scales=ls, signal_variance=sf2, noise_variance=sn2)
    gp2.fit_hyperparameters(X, Y, fixed=("length_scale_1",))
    assert gp2.length_scales[1] == ls[1] and gp2.length_scales[0] != ls[0]
    with pytest.raises(rhi.ConfigError, match="length_scal"):
        gp.fit_hyperparameters(X, Y, fixed=("lengthscale",))
    with pytest.raises(TypeError, match="sequence of names"):
        gp.fit_hyperparameters(X, Y, fixed="noise_variance")
    with pytest.raises(rhi.ConfigError):
        gp.fit_hyperparameters(X, Y, fixed=("length_scale_7",))


def test_errors_of_the_gaussian_process():
    X, Y, _, ls, sf2, sn2 = data(15, 10, 3, 2, 1)
    gp = rhi.GaussianProcess(length_scales=ls, signal_variance=sf2, noise_variance=sn2)
    with pytest.raises(rhi.RhiError, match="not fitted"):
        gp.predict(X)
    with pytest.raises(rhi.ConfigError, match="mean"):
        rhi.GaussianProcess(length_scales=ls, signal_variance=1.0, noise_variance=1e-3, mean="constant")
    # A zero noise variance is not a valid hyperparameter: refused at construction
    # (like every resource limit), not at the first fit.
    with pytest.raises(rhi.ConfigError, match="noise_variance"):
        rhi.GaussianProcess(length_scales=ls, signal_variance=1.0, noise_variance=0.0)
    with pytest.raises(rhi.ShapeError, match="length_scales"):
        rhi.GaussianProcess(length_scales=[1.0, 1.0], signal_variance=1.0, noise_variance=1e-3).fit(X, Y)
    # K overflows to infinity: not positive definite at any jitter. A NumericalError (an
    # ArithmeticError), not a Rust panic.
    huge = rhi.GaussianProcess(length_scales=1.0, signal_variance=1.7e308, noise_variance=1.7e308)
    with pytest.raises(rhi.NumericalError, match="not positive definite"):
        huge.fit(np.array([[0.0], [0.0], [1.0]]), np.array([1.0, 2.0, 3.0]))
    with pytest.raises(ArithmeticError):
        huge.fit(np.array([[0.0], [0.0], [1.0]]), np.array([1.0, 2.0, 3.0]))
    assert not huge.is_fitted


def test_fit_releases_the_gil_and_is_reentrant_from_threads():
    import threading

    X, Y, Xs, ls, sf2, sn2 = data(16, 300, 3, 2, 50)
    expected = rhi.GaussianProcess(length_scales=ls, signal_variance=sf2, noise_variance=sn2).fit(X, Y).predict(Xs)
    results = [None] * 4

    def work(i):
        g = rhi.GaussianProcess(length_scales=ls, signal_variance=sf2, noise_variance=sn2).fit(X, Y)
        results[i] = g.predict(Xs)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    for r in results:
        np.testing.assert_array_equal(r, expected)
