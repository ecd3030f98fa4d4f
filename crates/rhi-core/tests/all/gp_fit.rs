//! Training and prediction of the GP against independent truths: the Cholesky residual, a
//! dense reference solve, closed forms for one and two training points, the noise bound at
//! the training inputs and the prior far from the data.

use crate::gp_support;

use faer::Mat;
use gp_support::{covariance, reference_prediction, rng, row, smooth_targets, uniform};
use rhi_core::gp::{
    FitOptions, GaussianProcess, Hyper, Hyperparameters, Mean, PAPER_LENGTH_SCALE_RAD,
    PAPER_LOG_LENGTH_SCALE, PAPER_LOG_NOISE_STD_PX, PAPER_NOISE_STD_NORMALISED, PAPER_NOISE_STD_PX,
};

fn frobenius(m: &Mat<f64>) -> f64 {
    m.norm_l2()
}

#[test]
fn cholesky_residual_is_of_order_n_epsilon() {
    for (seed, n, d, o) in [(1, 10, 1, 1), (2, 100, 3, 2), (3, 500, 2, 3)] {
        let mut rng = rng(seed);
        let x = uniform(&mut rng, n, d, -3.0, 3.0);
        let y = smooth_targets(x.as_ref(), o);
        let hyper = Hyperparameters {
            length_scales: vec![0.8; d],
            signal_variance: 2.0,
            noise_variance: 1e-2,
        };
        let gp = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper.clone(), Mean::Data).unwrap();
        assert_eq!(gp.jitter(), 0.0, "no jitter needed with σ_n² = 1e-2");
        let k = covariance(x.as_ref(), &hyper);
        let alpha = gp.alpha().to_owned();
        let m = gp.mean_constants();
        let yc = Mat::from_fn(n, o, |i, j| y[(i, j)] - m[j]);
        let residual = frobenius(&(&k * &alpha - &yc));
        // Backward stability of Cholesky + two triangular solves: (K + ΔK) α̂ = y with
        // ‖ΔK‖ ≤ c·n·ε·‖K‖, so ‖Kα̂ − y‖ ≤ c·n·ε·‖K‖·‖α̂‖; c = 4 is generous.
        let tol = 4.0 * n as f64 * f64::EPSILON * frobenius(&k) * frobenius(&alpha);
        assert!(
            residual <= tol,
            "n = {n}: ‖Kα − Y‖ = {residual:e} > {tol:e}"
        );
        // And the bound is not vacuous: it is small next to ‖Y‖.
        assert!(
            tol < 1e-6 * frobenius(&yc),
            "tolerance {tol:e} too loose to mean anything"
        );
    }
}

#[test]
fn predictions_match_a_dense_reference_solve() {
    for (seed, mean) in [(11, Mean::Data), (12, Mean::Zero)] {
        let mut rng = rng(seed);
        let (n, d, o) = (46, 3, 2);
        let x = uniform(&mut rng, n, d, -1.5, 1.5);
        let y = smooth_targets(x.as_ref(), o);
        let hyper = Hyperparameters {
            length_scales: vec![1.1, 0.6, 1.8],
            signal_variance: 0.9,
            noise_variance: 4e-4,
        };
        let gp = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper.clone(), mean).unwrap();
        let expected_mean: Vec<f64> = match mean {
            Mean::Data => (0..o)
                .map(|j| (0..n).map(|i| y[(i, j)]).sum::<f64>() / n as f64)
                .collect(),
            Mean::Zero => vec![0.0; o],
        };
        for (a, b) in gp.mean_constants().iter().zip(&expected_mean) {
            assert!((a - b).abs() < 1e-14);
        }
        let q = uniform(&mut rng, 20, d, -2.0, 2.0);
        let (mu_ref, var_ref) =
            reference_prediction(x.as_ref(), y.as_ref(), &expected_mean, &hyper, q.as_ref());
        let mu = gp.predict_batch(q.as_ref()).unwrap();
        let var = gp.predict_var_batch(q.as_ref()).unwrap();
        for r in 0..q.nrows() {
            let mut single = vec![0.0; o];
            gp.predict(&row(q.as_ref(), r), &mut single).unwrap();
            for j in 0..o {
                assert!(
                    (mu[(r, j)] - mu_ref[(r, j)]).abs() < 1e-9,
                    "batch mean {r},{j}"
                );
                assert!((single[j] - mu_ref[(r, j)]).abs() < 1e-9, "mean {r},{j}");
            }
            assert!(
                (var[r] - var_ref[r].max(0.0)).abs() < 1e-10,
                "batch variance {r}"
            );
            let v = gp.predict_var(&row(q.as_ref(), r)).unwrap();
            assert!((v - var_ref[r].max(0.0)).abs() < 1e-10, "variance {r}");
        }
    }
}

#[test]
fn two_points_match_the_closed_form() {
    // K = [[a + s, b], [b, a + s]], K⁻¹ = [[a + s, −b], [−b, a + s]] / ((a + s)² − b²).
    let (sf2, sn2, l) = (1.3, 0.2, 0.9);
    let x = Mat::from_fn(2, 1, |i, _| [0.0, 0.5][i]);
    let y = Mat::from_fn(2, 1, |i, _| [1.0, -0.4][i]);
    let hyper = Hyperparameters {
        length_scales: vec![l],
        signal_variance: sf2,
        noise_variance: sn2,
    };
    let gp = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper, Mean::Zero).unwrap();
    let a = sf2 + sn2;
    let b = sf2 * (-0.5 * (0.5_f64 / l).powi(2)).exp();
    let det = a * a - b * b;
    let alpha = [(a * 1.0 - b * -0.4) / det, (-b * 1.0 + a * -0.4) / det];
    let q = 0.3_f64;
    let k = [
        sf2 * (-0.5 * (q / l).powi(2)).exp(),
        sf2 * (-0.5 * ((q - 0.5) / l).powi(2)).exp(),
    ];
    let mean = k[0] * alpha[0] + k[1] * alpha[1];
    let var = sf2 - (a * k[0] * k[0] - 2.0 * b * k[0] * k[1] + a * k[1] * k[1]) / det;
    let mut m = [0.0];
    gp.predict(&[q], &mut m).unwrap();
    assert!((m[0] - mean).abs() < 1e-14, "{} vs {mean}", m[0]);
    assert!((gp.predict_var(&[q]).unwrap() - var).abs() < 1e-14);
    // LML = −½ yᵀK⁻¹y − ½ log det K − log 2π.
    let quad = 1.0 * alpha[0] + -0.4 * alpha[1];
    let lml = -0.5 * quad - 0.5 * det.ln() - (2.0 * std::f64::consts::PI).ln();
    assert!((gp.log_marginal_likelihood() - lml).abs() < 1e-13);
}

#[test]
fn one_point_log_marginal_likelihood_is_a_gaussian_density() {
    let y = Mat::from_fn(1, 3, |_, j| [0.7, -1.2, 2.0][j]);
    let x = Mat::from_fn(1, 2, |_, k| [0.1, 0.2][k]);
    let hyper = Hyperparameters {
        length_scales: vec![1.0, 2.0],
        signal_variance: 0.5,
        noise_variance: 0.1,
    };
    let gp = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper, Mean::Zero).unwrap();
    let v: f64 = 0.5 + 0.1;
    let expected: f64 = (0..3)
        .map(|j| -0.5 * y[(0, j)] * y[(0, j)] / v - 0.5 * (2.0 * std::f64::consts::PI * v).ln())
        .sum();
    assert!((gp.log_marginal_likelihood() - expected).abs() < 1e-13);
}

#[test]
fn training_inputs_are_predicted_within_the_noise() {
    let mut rng = rng(21);
    let (n, d, o) = (80, 2, 2);
    let sn = 0.01;
    let x = uniform(&mut rng, n, d, -1.0, 1.0);
    let clean = smooth_targets(x.as_ref(), o);
    let noise = gp_support::normal(&mut rng, n, o);
    let y = Mat::from_fn(n, o, |i, j| clean[(i, j)] + sn * noise[(i, j)]);
    let hyper = Hyperparameters {
        length_scales: vec![0.7, 0.7],
        signal_variance: 1.0,
        noise_variance: sn * sn,
    };
    let gp = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper, Mean::Data).unwrap();
    let mut m = vec![0.0; o];
    for i in 0..n {
        let xi = row(x.as_ref(), i);
        gp.predict(&xi, &mut m).unwrap();
        for j in 0..o {
            assert!(
                (m[j] - y[(i, j)]).abs() <= 4.0 * sn,
                "point {i}, output {j}: {} vs {}",
                m[j],
                y[(i, j)]
            );
        }
        // Having observed f(x_i) with noise σ_n², the posterior variance there cannot exceed it.
        let v = gp.predict_var(&xi).unwrap();
        assert!(
            v <= sn * sn * (1.0 + 1e-9),
            "variance {v:e} above σ_n² at point {i}"
        );
    }
}

#[test]
fn far_from_the_data_the_prior_returns() {
    let mut rng = rng(31);
    let x = uniform(&mut rng, 46, 3, -1.0, 1.0);
    let y = smooth_targets(x.as_ref(), 2);
    let sf2 = 0.37;
    for mean in [Mean::Data, Mean::Zero] {
        let hyper = Hyperparameters {
            length_scales: vec![0.5, 1.0, 2.0],
            signal_variance: sf2,
            noise_variance: 1e-4,
        };
        let gp = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper, mean).unwrap();
        let far = [60.0, -45.0, 200.0];
        let mut m = [0.0; 2];
        let mut jac = [1.0; 6];
        gp.predict_jacobian(&far, &mut m, &mut jac).unwrap();
        let expected: Vec<f64> = match mean {
            Mean::Data => (0..2)
                .map(|j| (0..46).map(|i| y[(i, j)]).sum::<f64>() / 46.0)
                .collect(),
            Mean::Zero => vec![0.0; 2],
        };
        for j in 0..2 {
            assert!(
                (m[j] - expected[j]).abs() < 1e-12,
                "mean {j}: {} vs {}",
                m[j],
                expected[j]
            );
        }
        assert!(jac.iter().all(|v| v.abs() < 1e-12));
        let mut g = [1.0; 3];
        let v = gp.predict_var_gradient(&far, &mut g).unwrap();
        assert!((v - sf2).abs() < 1e-14, "variance {v} vs σ_f² {sf2}");
        assert!(g.iter().all(|v| v.abs() < 1e-12));
    }
}

#[test]
fn duplicate_inputs_with_tiny_noise_are_rescued_by_jitter() {
    // Five copies of one point and σ_n² = 1e-300 make K exactly the all-ones matrix times σ_f²,
    // whose second Cholesky pivot is exactly 0.
    let x = Mat::from_fn(5, 2, |_, k| [0.3, -0.2][k]);
    let y = Mat::from_fn(5, 1, |i, _| 1.0 + 1e-3 * i as f64);
    let hyper = Hyperparameters {
        length_scales: vec![1.0, 1.0],
        signal_variance: 2.0,
        noise_variance: 1e-300,
    };
    let gp = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper, Mean::Data).unwrap();
    // The first jitter, 1e-10 of the mean diagonal (σ_f² + σ_n² = 2), suffices.
    assert!(
        (gp.jitter() - 2e-10).abs() < 1e-24,
        "jitter {:e}",
        gp.jitter()
    );
    let mut m = [0.0];
    gp.predict(&[0.3, -0.2], &mut m).unwrap();
    // With jitter j the prediction at the repeated input is mean(y)·5σ_f²/(5σ_f² + j) + …:
    // within a jitter's worth of the average of the targets.
    assert!((m[0] - 1.002).abs() < 1e-8, "{}", m[0]);
}

#[test]
fn jitter_schedule_is_configurable() {
    let x = Mat::from_fn(3, 1, |_, _| 0.0);
    let y = Mat::from_fn(3, 1, |i, _| i as f64);
    let hyper = Hyperparameters {
        length_scales: vec![1.0],
        signal_variance: 1.0,
        noise_variance: 1e-300,
    };
    let options = FitOptions {
        jitter_initial: 1e-6,
        ..Default::default()
    };
    let gp = GaussianProcess::fit_with_options(x.as_ref(), y.as_ref(), hyper, Mean::Zero, &options)
        .unwrap();
    assert!((gp.jitter() - 1e-6).abs() < 1e-20);
}

#[test]
fn paper_constants_are_the_printed_log_values() {
    assert_eq!(PAPER_LENGTH_SCALE_RAD, PAPER_LOG_LENGTH_SCALE.exp());
    assert_eq!(PAPER_NOISE_STD_PX, PAPER_LOG_NOISE_STD_PX.exp());
    assert!((PAPER_NOISE_STD_NORMALISED - 0.02_f64.exp() / 640.0).abs() < 1e-18);
    let h = Hyperparameters::paper(3, 0.25);
    assert_eq!(h.length_scales, vec![0.1_f64.exp(); 3]);
    assert!((h.noise_variance.sqrt() - 0.02_f64.exp() / 640.0).abs() < 1e-18);
    assert_eq!(
        Hyper::paper_fixed(3),
        vec![
            Hyper::LengthScale(0),
            Hyper::LengthScale(1),
            Hyper::LengthScale(2),
            Hyper::NoiseVariance
        ]
    );
}

#[test]
fn paper_fit_moves_only_the_signal_variance() {
    let mut rng = rng(41);
    // 46 joint configurations (rad) and image locations in normalised units.
    let x = uniform(&mut rng, 46, 3, -1.0, 1.0);
    let y = Mat::from_fn(46, 2, |i, j| {
        0.5 + 0.2 * (x[(i, 0)] + 0.5 * x[(i, j + 1)]).sin()
    });
    let (gp, report) = GaussianProcess::fit_paper(x.as_ref(), y.as_ref()).unwrap();
    let h = gp.hyperparameters();
    assert_eq!(h.length_scales, vec![PAPER_LENGTH_SCALE_RAD; 3]);
    assert_eq!(
        h.noise_variance,
        PAPER_NOISE_STD_NORMALISED * PAPER_NOISE_STD_NORMALISED
    );
    assert!(report.lml_final >= report.lml_initial);
    // At the optimum of the one free parameter its derivative vanishes.
    let g = gp.log_marginal_likelihood_gradient();
    let scale = g.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(
        g[3].abs() <= 1e-5 * scale.max(1.0),
        "∂LML/∂log σ_f² = {:e} at the optimum",
        g[3]
    );
}

#[test]
fn the_gp_is_a_shareable_forward_model() {
    fn assert_traits<T: rhi_core::ForwardModel + Clone + std::fmt::Debug + Send + Sync>() {}
    assert_traits::<GaussianProcess>();
    let x = Mat::from_fn(3, 2, |i, k| (i + k) as f64);
    let y = Mat::from_fn(3, 2, |i, k| (i * k) as f64);
    let h = Hyperparameters {
        length_scales: vec![1.0, 1.0],
        signal_variance: 1.0,
        noise_variance: 0.1,
    };
    let gp = GaussianProcess::fit(x.as_ref(), y.as_ref(), h, Mean::Data).unwrap();
    let model: &dyn rhi_core::ForwardModel = &gp;
    assert_eq!(
        (model.input_dim(), model.output_dim(), gp.n_train()),
        (2, 2, 3)
    );
    // Debug summarises instead of printing N×N matrices.
    assert!(format!("{gp:?}").contains("n_train: 3"));
}
