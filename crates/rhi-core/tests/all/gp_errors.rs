//! Every bad-input path of the GP returns its typed error, never a NaN or a panic.

use faer::Mat;
use rhi_core::gp::{FitOptions, GaussianProcess, Hyper, Hyperparameters, Mean};
use rhi_core::{CoreError, ForwardModel};

fn data(n: usize, d: usize, o: usize) -> (Mat<f64>, Mat<f64>) {
    let x = Mat::from_fn(n, d, |i, k| (i as f64 * 0.37 + k as f64 * 0.11).sin());
    let y = Mat::from_fn(n, o, |i, j| (i as f64 * 0.5 + j as f64).cos());
    (x, y)
}

fn hyper(d: usize) -> Hyperparameters {
    Hyperparameters {
        length_scales: vec![1.0; d],
        signal_variance: 1.0,
        noise_variance: 0.01,
    }
}

fn trained() -> GaussianProcess {
    let (x, y) = data(10, 3, 2);
    GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper(3), Mean::Data).unwrap()
}

#[test]
fn empty_or_degenerate_training_data() {
    let (x, y) = data(0, 3, 2);
    let e = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper(3), Mean::Data).unwrap_err();
    assert!(
        matches!(
            e,
            CoreError::InsufficientData {
                what: "training inputs x",
                ..
            }
        ),
        "{e}"
    );
    let (x, y) = data(4, 0, 2);
    let e = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper(0), Mean::Data).unwrap_err();
    assert!(
        matches!(
            e,
            CoreError::InsufficientData {
                what: "training inputs x",
                ..
            }
        ),
        "{e}"
    );
    let (x, y) = data(4, 2, 0);
    let e = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper(2), Mean::Data).unwrap_err();
    assert!(
        matches!(
            e,
            CoreError::InsufficientData {
                what: "training targets y",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn shape_mismatches_name_expected_and_got() {
    let (x, _) = data(5, 2, 1);
    let (_, y) = data(6, 2, 1);
    let e = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper(2), Mean::Data).unwrap_err();
    match e {
        CoreError::ShapeMismatch {
            what,
            expected,
            got,
        } => {
            assert_eq!(what, "training targets y");
            assert!(expected.contains('5'), "{expected}");
            assert_eq!(got, "(6, 1)");
        }
        other => panic!("{other}"),
    }
    let (x, y) = data(5, 2, 1);
    let e = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper(3), Mean::Data).unwrap_err();
    assert!(
        matches!(&e, CoreError::ShapeMismatch { what: "length_scales", expected, got } if expected == "2" && got == "3"),
        "{e}"
    );
    let e = Hyperparameters::from_log_vector(&[0.0, 1.0]).unwrap_err();
    assert!(matches!(e, CoreError::ShapeMismatch { .. }), "{e}");
}

#[test]
fn non_finite_training_data() {
    let (mut x, y) = data(5, 2, 2);
    x[(3, 1)] = f64::NAN;
    let e = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper(2), Mean::Data).unwrap_err();
    // Row-major flat index 3·2 + 1.
    assert!(
        matches!(
            e,
            CoreError::NonFinite {
                what: "training inputs x",
                index: 7,
                ..
            }
        ),
        "{e}"
    );
    let (x, mut y) = data(5, 2, 2);
    y[(2, 0)] = f64::INFINITY;
    let e = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper(2), Mean::Data).unwrap_err();
    assert!(
        matches!(e, CoreError::NonFinite { what: "training targets y", index: 4, value } if value == f64::INFINITY),
        "{e}"
    );
}

#[test]
fn non_positive_or_non_finite_hyperparameters() {
    let (x, y) = data(5, 2, 1);
    let bad = [
        (
            Hyperparameters {
                length_scales: vec![1.0, 0.0],
                ..hyper(2)
            },
            "length_scales",
        ),
        (
            Hyperparameters {
                length_scales: vec![-1.0, 1.0],
                ..hyper(2)
            },
            "length_scales",
        ),
        (
            Hyperparameters {
                length_scales: vec![f64::NAN, 1.0],
                ..hyper(2)
            },
            "length_scales",
        ),
        (
            Hyperparameters {
                signal_variance: 0.0,
                ..hyper(2)
            },
            "signal_variance",
        ),
        (
            Hyperparameters {
                signal_variance: f64::INFINITY,
                ..hyper(2)
            },
            "signal_variance",
        ),
        (
            Hyperparameters {
                noise_variance: 0.0,
                ..hyper(2)
            },
            "noise_variance",
        ),
        (
            Hyperparameters {
                noise_variance: -1e-3,
                ..hyper(2)
            },
            "noise_variance",
        ),
    ];
    for (h, name) in bad {
        let e = GaussianProcess::fit(x.as_ref(), y.as_ref(), h.clone(), Mean::Data).unwrap_err();
        assert!(
            matches!(e, CoreError::InvalidParameter { name: n, .. } if n == name),
            "{h:?}: {e}"
        );
        let e = GaussianProcess::fit_hyperparameters(
            x.as_ref(),
            y.as_ref(),
            h.clone(),
            &[],
            Mean::Data,
        )
        .unwrap_err();
        assert!(
            matches!(e, CoreError::InvalidParameter { name: n, .. } if n == name),
            "{h:?}: {e}"
        );
    }
}

#[test]
fn invalid_options_and_fixed_indices() {
    let (x, y) = data(5, 2, 1);
    for (options, name) in [
        (
            FitOptions {
                jitter_growth: 1.0,
                ..Default::default()
            },
            "jitter_growth",
        ),
        (
            FitOptions {
                jitter_initial: 0.0,
                ..Default::default()
            },
            "jitter_initial",
        ),
        (
            FitOptions {
                starts: 0,
                ..Default::default()
            },
            "starts",
        ),
        (
            FitOptions {
                gradient_tolerance: -1.0,
                ..Default::default()
            },
            "gradient_tolerance",
        ),
    ] {
        let e = GaussianProcess::fit_hyperparameters_with_options(
            x.as_ref(),
            y.as_ref(),
            hyper(2),
            &[],
            Mean::Data,
            &options,
        )
        .unwrap_err();
        assert!(
            matches!(e, CoreError::InvalidParameter { name: n, .. } if n == name),
            "{e}"
        );
    }
    let e = GaussianProcess::fit_hyperparameters(
        x.as_ref(),
        y.as_ref(),
        hyper(2),
        &[Hyper::LengthScale(2)],
        Mean::Data,
    )
    .unwrap_err();
    assert!(
        matches!(e, CoreError::InvalidParameter { name: "fixed length-scale index", value, .. } if value == 2.0),
        "{e}"
    );
}

#[test]
fn indefinite_covariance_names_the_jitter_tried() {
    // Exact duplicates with σ_n² = 1e-300 make K exactly σ_f²·(all ones): singular. Jitters
    // below half an ulp of the diagonal vanish in the addition, so a schedule capped at 1e-17
    // cannot help, and the error must say so.
    let x = Mat::from_fn(4, 1, |_, _| 0.5);
    let y = Mat::from_fn(4, 1, |i, _| i as f64);
    let h = Hyperparameters {
        length_scales: vec![1.0],
        signal_variance: 1.0,
        noise_variance: 1e-300,
    };
    let options = FitOptions {
        jitter_initial: 1e-20,
        jitter_max: 1e-17,
        ..Default::default()
    };
    let e = GaussianProcess::fit_with_options(x.as_ref(), y.as_ref(), h, Mean::Zero, &options)
        .unwrap_err();
    match e {
        CoreError::NotPositiveDefinite {
            pivot,
            max_jitter_tried,
            attempts,
        } => {
            assert_eq!(attempts, 4, "1e-20, 1e-19, 1e-18, 1e-17");
            assert!(
                (max_jitter_tried - 1e-17).abs() < 1e-30,
                "{max_jitter_tried:e}"
            );
            assert_eq!(pivot, 1, "the second pivot is 1 − 1 = 0");
        }
        other => panic!("{other}"),
    }
}

#[test]
fn bad_queries() {
    let gp = trained();
    let mut m = [0.0; 2];
    let mut jac = [0.0; 6];
    let mut g = [0.0; 3];
    let short = [0.1, 0.2];
    let nan = [0.1, f64::NAN, 0.3];
    let ok = [0.1, 0.2, 0.3];

    let e = gp.predict(&short, &mut m).unwrap_err();
    assert!(
        matches!(&e, CoreError::ShapeMismatch { what: "query point x", expected, got } if expected == "3" && got == "2"),
        "{e}"
    );
    let e = gp.predict(&nan, &mut m).unwrap_err();
    assert!(
        matches!(
            e,
            CoreError::NonFinite {
                what: "query point x",
                index: 1,
                ..
            }
        ),
        "{e}"
    );
    let e = gp.predict(&ok, &mut [0.0; 3]).unwrap_err();
    assert!(
        matches!(
            e,
            CoreError::ShapeMismatch {
                what: "mean_out",
                ..
            }
        ),
        "{e}"
    );

    let e = gp.predict_jacobian(&ok, &mut m, &mut [0.0; 5]).unwrap_err();
    assert!(
        matches!(
            e,
            CoreError::ShapeMismatch {
                what: "jac_out (O·D)",
                ..
            }
        ),
        "{e}"
    );
    let e = gp.predict_jacobian(&nan, &mut m, &mut jac).unwrap_err();
    assert!(matches!(e, CoreError::NonFinite { .. }), "{e}");
    let e = gp.predict_jacobian(&short, &mut m, &mut jac).unwrap_err();
    assert!(matches!(e, CoreError::ShapeMismatch { .. }), "{e}");

    let e = gp.predict_var(&short).unwrap_err();
    assert!(matches!(e, CoreError::ShapeMismatch { .. }), "{e}");
    let e = gp.predict_var(&[f64::NEG_INFINITY, 0.0, 0.0]).unwrap_err();
    assert!(matches!(e, CoreError::NonFinite { index: 0, .. }), "{e}");
    let e = gp.predict_var_gradient(&ok, &mut [0.0; 2]).unwrap_err();
    assert!(
        matches!(
            e,
            CoreError::ShapeMismatch {
                what: "grad_out",
                ..
            }
        ),
        "{e}"
    );
    let e = gp.predict_var_gradient(&nan, &mut g).unwrap_err();
    assert!(matches!(e, CoreError::NonFinite { .. }), "{e}");

    let q = Mat::from_fn(4, 2, |_, _| 0.0);
    let e = gp.predict_batch(q.as_ref()).unwrap_err();
    assert!(
        matches!(&e, CoreError::ShapeMismatch { what: "query points x", got, .. } if got == "(4, 2)"),
        "{e}"
    );
    let e = gp.predict_var_batch(q.as_ref()).unwrap_err();
    assert!(matches!(e, CoreError::ShapeMismatch { .. }), "{e}");
    let mut q = Mat::from_fn(4, 3, |_, _| 0.0);
    q[(2, 1)] = f64::NAN;
    let e = gp.predict_batch(q.as_ref()).unwrap_err();
    assert!(
        matches!(
            e,
            CoreError::NonFinite {
                what: "query points x",
                index: 7,
                ..
            }
        ),
        "{e}"
    );
    let e = gp.predict_var_batch(q.as_ref()).unwrap_err();
    assert!(matches!(e, CoreError::NonFinite { index: 7, .. }), "{e}");

    // Through the trait the estimator uses.
    let model: &dyn ForwardModel = &gp;
    let e = model
        .value_and_jacobian(&nan, &mut m, &mut jac)
        .unwrap_err();
    assert!(matches!(e, CoreError::NonFinite { .. }), "{e}");
    let e = model.value(&short, &mut m).unwrap_err();
    assert!(matches!(e, CoreError::ShapeMismatch { .. }), "{e}");
}
