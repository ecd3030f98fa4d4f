//! Requests too large for memory are refused before anything is allocated, and
//! hyperparameters that would make the derivatives NaN are refused at validation.
//! Before these checks, a fit on 100 000 points aborted the
//! process ("memory allocation failed": K alone is 74.5 GiB) and a length scale of 1e-155
//! gave a NaN Jacobian without an error.

use faer::Mat;
use rhi_core::gp::{GaussianProcess, Hyper, Hyperparameters, Mean};
use rhi_core::limits::{MAX_GP_TRAINING_POINTS, gp_batch_block};
use rhi_core::{CoreError, ForwardModel};

fn data(n: usize, d: usize, o: usize) -> (Mat<f64>, Mat<f64>) {
    let x = Mat::from_fn(n, d, |i, k| (i as f64 * 0.37 + k as f64 * 0.11).sin());
    let y = Mat::from_fn(n, o, |i, j| (i as f64 * 0.5 + j as f64).cos());
    (x, y)
}

fn hyper(d: usize, length_scale: f64) -> Hyperparameters {
    Hyperparameters {
        length_scales: vec![length_scale; d],
        signal_variance: 1.0,
        noise_variance: 0.01,
    }
}

fn assert_too_large(e: &CoreError, n: usize) {
    match e {
        CoreError::TooLarge { size, limit, .. } => {
            assert!(size.contains(&n.to_string()), "size names N: {size}");
            assert!(size.contains("GiB"), "size states the bytes: {size}");
            assert!(
                limit.contains(&MAX_GP_TRAINING_POINTS.to_string()),
                "limit states the bound: {limit}"
            );
        }
        other => panic!("expected TooLarge, got {other:?}"),
    }
}

#[test]
fn a_fit_on_100_000_points_is_refused_stating_the_size_and_the_limit() {
    let n = 100_000;
    let (x, y) = data(n, 3, 2);
    let e = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper(3, 1.0), Mean::Data).unwrap_err();
    assert_too_large(&e, n);
    let e = GaussianProcess::fit_paper(x.as_ref(), y.as_ref()).unwrap_err();
    assert_too_large(&e, n);
    let e = GaussianProcess::fit_hyperparameters(
        x.as_ref(),
        y.as_ref(),
        hyper(3, 1.0),
        &[Hyper::NoiseVariance],
        Mean::Data,
    )
    .unwrap_err();
    assert_too_large(&e, n);
    // One point past the limit is refused too; the message is the one the user sees.
    let (x, y) = data(MAX_GP_TRAINING_POINTS + 1, 1, 1);
    let e = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper(1, 1.0), Mean::Data).unwrap_err();
    assert_too_large(&e, MAX_GP_TRAINING_POINTS + 1);
    assert!(e.to_string().contains("limit"), "{e}");
}

#[test]
fn a_length_scale_whose_inverse_square_overflows_is_refused() {
    let (x, y) = data(10, 3, 2);
    // 1/l² overflows to ∞ below about 1.5e-154 and l² overflows above about 1.3e154.
    for l in [1e-155, 1e-200, 1e155, 1e300] {
        let e = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper(3, l), Mean::Data).unwrap_err();
        assert!(
            matches!(
                e,
                CoreError::InvalidParameter {
                    name: "length_scales",
                    ..
                }
            ),
            "l = {l}: {e}"
        );
    }
    // At the edges of the accepted range the Jacobian is finite at a training input (where
    // the kernel's derivative is 0·1/l², the case that became 0·∞ = NaN).
    for l in [1e-150, 1e150] {
        let gp = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper(3, l), Mean::Data).unwrap();
        let q: Vec<f64> = (0..3).map(|k| x[(4, k)]).collect();
        let mut value = vec![0.0; 2];
        let mut jac = vec![0.0; 6];
        gp.value_and_jacobian(&q, &mut value, &mut jac).unwrap();
        assert!(
            value.iter().chain(&jac).all(|v| v.is_finite()),
            "l = {l}: {value:?} {jac:?}"
        );
    }
}

#[test]
fn hyperparameter_values_are_checked_without_data() {
    let bad = Hyperparameters {
        noise_variance: -1e-3,
        ..hyper(2, 1.0)
    };
    assert!(matches!(
        bad.validate_values(),
        Err(CoreError::InvalidParameter {
            name: "noise_variance",
            ..
        })
    ));
    assert!(hyper(2, 1.0).validate_values().is_ok());
}

#[test]
fn a_batched_variance_over_several_blocks_equals_the_pointwise_variance() {
    // 50 training points: blocks of gp_batch_block(50) = 167 772 queries; two blocks and a
    // remainder. Without blocks the scratch was N×M (2 000 training points and 2 000 000
    // queries: 32 GB at once).
    let n = 50;
    let (x, y) = data(n, 2, 1);
    let gp = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper(2, 0.5), Mean::Data).unwrap();
    let block = gp_batch_block(n);
    assert_eq!(block, (64 << 20) / (8 * n));
    let m = 2 * block + 7;
    let q = Mat::from_fn(m, 2, |i, k| ((i * 7 + k * 3) as f64 * 0.013).cos() * 1.3);
    let batch = gp.predict_var_batch(q.as_ref()).unwrap();
    assert_eq!(batch.len(), m);
    for i in (0..m).step_by(997).chain([block - 1, block, m - 1]) {
        let point: Vec<f64> = (0..2).map(|k| q[(i, k)]).collect();
        let one = gp.predict_var(&point).unwrap();
        assert!(
            (batch[i] - one).abs() <= 1e-12 + 1e-9 * one.abs(),
            "query {i}: batch {} vs point {one}",
            batch[i]
        );
    }
}
