//! Analytic derivatives of the GP against finite differences: the Jacobian of the mean, the
//! gradient of the latent variance (one shared checker over seeds, sizes, dimensions and
//! length scales) and the gradient of the log marginal likelihood.

use crate::gp_support;

use faer::MatRef;
use gp_support::{rng, row, smooth_targets, uniform};
use rhi_core::ForwardModel;
use rhi_core::gp::{GaussianProcess, Hyperparameters, Mean};

const RTOL: f64 = 1e-6;

/// Fourth-order central difference of a scalar function of one step h:
/// [8(f(h) − f(−h)) − (f(2h) − f(−2h))] / 12h; truncation O(h⁴).
fn central_difference(f: impl Fn(f64) -> f64, h: f64) -> f64 {
    (8.0 * (f(h) - f(-h)) - (f(2.0 * h) - f(-2.0 * h))) / (12.0 * h)
}

/// |analytic − numeric| ≤ RTOL·max(|numeric|, floor), where the floor (a thousandth of the
/// largest entry of the same derivative, or `abs_floor`) keeps entries that are nearly zero
/// from demanding more than rounding allows.
fn assert_close(analytic: &[f64], numeric: &[f64], abs_floor: f64, what: &str) {
    let largest = numeric.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let floor = (1e-3 * largest).max(abs_floor);
    for (k, (a, n)) in analytic.iter().zip(numeric).enumerate() {
        let tol = RTOL * n.abs().max(floor);
        assert!(
            (a - n).abs() <= tol,
            "{what}[{k}]: analytic {a:e} vs finite difference {n:e} (|diff| {:e} > tol {tol:e})",
            (a - n).abs()
        );
    }
}

/// The one checker: at every row of `queries`, the Jacobian of the mean (through the
/// `ForwardModel` trait, as the estimator sees it) and the gradient of the latent variance
/// against finite differences, the step scaled by each dimension's length scale.
fn check_derivatives(gp: &GaussianProcess, queries: MatRef<'_, f64>, label: &str) {
    let (d, o) = (gp.input_dim(), gp.output_dim());
    let model: &dyn ForwardModel = gp;
    let ls = gp.hyperparameters().length_scales.clone();
    let sf2 = gp.hyperparameters().signal_variance;
    for r in 0..queries.nrows() {
        let x = row(queries, r);
        let mut mean = vec![0.0; o];
        let mut jac = vec![0.0; o * d];
        model.value_and_jacobian(&x, &mut mean, &mut jac).unwrap();
        let mut plain = vec![0.0; o];
        model.value(&x, &mut plain).unwrap();
        for (a, b) in mean.iter().zip(&plain) {
            assert!(
                (a - b).abs() <= 1e-14 * (1.0 + b.abs()),
                "{label}: value vs value_and_jacobian"
            );
        }
        let mut grad = vec![0.0; d];
        let var = gp.predict_var_gradient(&x, &mut grad).unwrap();
        assert!((var - gp.predict_var(&x).unwrap()).abs() <= 1e-14 * sf2);

        let mut jac_fd = vec![0.0; o * d];
        let mut grad_fd = vec![0.0; d];
        for k in 0..d {
            let h = 1e-3 * ls[k];
            let shifted = |t: f64| {
                let mut xs = x.clone();
                xs[k] += t;
                xs
            };
            for oo in 0..o {
                jac_fd[oo * d + k] = central_difference(
                    |t| {
                        let mut m = vec![0.0; o];
                        model.value(&shifted(t), &mut m).unwrap();
                        m[oo]
                    },
                    h,
                );
            }
            grad_fd[k] = central_difference(|t| gp.predict_var(&shifted(t)).unwrap(), h);
        }
        // The same rounding argument as for σ² below: g carries a rounding error of a few
        // ε·(1 + |g|), so finite differences resolve ∂g/∂x to RTOL only above ~1e-5(1 + |g|)/l.
        let l_min = ls.iter().fold(f64::INFINITY, |m, &l| m.min(l));
        for oo in 0..o {
            assert_close(
                &jac[oo * d..(oo + 1) * d],
                &jac_fd[oo * d..(oo + 1) * d],
                1e-5 * (1.0 + mean[oo].abs()) / l_min,
                &format!("{label}, query {r}: ∂g_{oo}/∂x"),
            );
        }
        // σ² = σ_f² − ‖L⁻¹k‖² carries a rounding error of a few ε·σ_f², which the difference
        // quotient divides by h = 1e-3·l: below ~1e-5·σ_f²/l the finite difference itself
        // is no longer accurate to RTOL, so that is the absolute floor.
        assert_close(
            &grad,
            &grad_fd,
            1e-5 * sf2 / l_min,
            &format!("{label}, query {r}: ∂σ²/∂x"),
        );
    }
}

struct Case {
    n: usize,
    o: usize,
    length_scales: Vec<f64>,
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            n: 1,
            o: 1,
            length_scales: vec![0.7],
        },
        Case {
            n: 5,
            o: 2,
            length_scales: vec![0.3, 2.0],
        },
        // The paper's shape: 46 samples, three joints, two image coordinates.
        Case {
            n: 46,
            o: 2,
            length_scales: vec![1.105, 0.5, 2.0],
        },
        Case {
            n: 46,
            o: 2,
            length_scales: vec![0.2, 0.2, 0.2],
        },
        Case {
            n: 30,
            o: 3,
            length_scales: vec![1.0, 0.5, 3.0, 0.8],
        },
        // Large enough for the multi-threaded triangular solves.
        Case {
            n: 300,
            o: 1,
            length_scales: vec![0.5, 1.5],
        },
    ]
}

#[test]
fn jacobian_and_variance_gradient_match_finite_differences() {
    for seed in 0..3 {
        for (c, case) in cases().iter().enumerate() {
            let d = case.length_scales.len();
            let mut rng = rng(100 * seed + c as u64);
            let x = uniform(&mut rng, case.n, d, -2.0, 2.0);
            let y = smooth_targets(x.as_ref(), case.o);
            let hyper = Hyperparameters {
                length_scales: case.length_scales.clone(),
                signal_variance: 1.7,
                noise_variance: 1e-3,
            };
            let gp = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper, Mean::Data).unwrap();
            let queries = uniform(&mut rng, 8, d, -2.5, 2.5);
            check_derivatives(&gp, queries.as_ref(), &format!("seed {seed}, case {c}"));
        }
    }
}

#[test]
fn log_marginal_likelihood_gradient_matches_finite_differences() {
    for seed in 0..3u64 {
        for (n, d, o) in [(1, 1, 1), (20, 2, 2), (46, 3, 2), (60, 3, 1)] {
            let mut rng = rng(7 + seed);
            let x = uniform(&mut rng, n, d, -2.0, 2.0);
            let y = smooth_targets(x.as_ref(), o);
            let hyper = Hyperparameters {
                length_scales: (0..d)
                    .map(|k| 0.6 + 0.4 * k as f64 + 0.1 * seed as f64)
                    .collect(),
                signal_variance: 0.8,
                noise_variance: 0.05,
            };
            let theta = hyper.to_log_vector();
            let lml_at = |phi: &[f64]| {
                let h = Hyperparameters::from_log_vector(phi).unwrap();
                GaussianProcess::fit(x.as_ref(), y.as_ref(), h, Mean::Data)
                    .unwrap()
                    .log_marginal_likelihood()
            };
            let gp = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper, Mean::Data).unwrap();
            assert_eq!(gp.jitter(), 0.0);
            let analytic = gp.log_marginal_likelihood_gradient();
            assert_eq!(analytic.len(), d + 2);
            let numeric: Vec<f64> = (0..d + 2)
                .map(|j| {
                    central_difference(
                        |t| {
                            let mut phi = theta.clone();
                            phi[j] += t;
                            lml_at(&phi)
                        },
                        1e-3,
                    )
                })
                .collect();
            assert_close(
                &analytic,
                &numeric,
                1e-6,
                &format!("seed {seed}, n {n}, d {d}: ∂LML/∂log θ"),
            );
        }
    }
}
