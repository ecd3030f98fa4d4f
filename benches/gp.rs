//! Criterion benches of the Gaussian process (SPEC.md §2): predict mean + Jacobian at one
//! point for the paper's size (N = 46 training points, D = 3 joints, O = 2 image
//! coordinates), and the fit (K, Cholesky, α) for N = 46, 500, 2000, 4000.
//! `benches/gp_reference.py` runs these and the same computations in numpy/scipy and prints
//! the ratios; see benches/README.md.

#![allow(clippy::panic)] // a bench has no caller to hand an error to

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rhi_core::ForwardModel;
use rhi_core::faer::Mat;
use rhi_core::gp::{GaussianProcess, Hyperparameters, Mean};
use std::hint::black_box;
use std::time::Duration;

const D: usize = 3;
const O: usize = 2;

/// Deterministic inputs in [−1, 1)^D from a splitmix64 stream (no RNG crate needed for a
/// bench) and smooth targets, as in benches/gp_reference.py.
fn data(n: usize) -> (Mat<f64>, Mat<f64>) {
    let mut state = 0x9E37_79B9_7F4A_7C15_u64 ^ n as u64;
    let mut next = move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        2.0 * (z >> 11) as f64 / (1u64 << 53) as f64 - 1.0
    };
    let x = Mat::from_fn(n, D, |_, _| next());
    let y = Mat::from_fn(n, O, |i, j| {
        (x[(i, 0)] + 0.5 * x[(i, 1)] - 0.3 * x[(i, 2)] + j as f64).sin()
    });
    (x, y)
}

fn hyper() -> Hyperparameters {
    Hyperparameters {
        length_scales: vec![0.1_f64.exp(); D],
        signal_variance: 0.5,
        noise_variance: 1e-4,
    }
}

fn predict(c: &mut Criterion) {
    let (x, y) = data(46);
    let gp = GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper(), Mean::Data)
        .unwrap_or_else(|e| panic!("fit failed: {e}"));
    let query = [0.12, -0.3, 0.45];
    let mut mean = [0.0; O];
    let mut jac = [0.0; O * D];
    let mut group = c.benchmark_group("gp_predict_jacobian");
    group.bench_function(BenchmarkId::from_parameter(46), |b| {
        b.iter(|| {
            gp.value_and_jacobian(black_box(&query), &mut mean, &mut jac)
                .unwrap_or_else(|e| panic!("{e}"));
            black_box((&mean, &jac));
        })
    });
    // The scalar reference path (baseline x86-64, one pass per sum), side by side.
    group.bench_function(BenchmarkId::new("reference", 46), |b| {
        b.iter(|| {
            gp.predict_jacobian_reference(black_box(&query), &mut mean, &mut jac)
                .unwrap_or_else(|e| panic!("{e}"));
            black_box((&mean, &jac));
        })
    });
    group.finish();
}

fn fit(c: &mut Criterion) {
    let mut group = c.benchmark_group("gp_fit");
    for n in [46, 500, 2000, 4000] {
        let (x, y) = data(n);
        if n >= 2000 {
            group.sample_size(10);
            group.warm_up_time(Duration::from_millis(500));
            group.measurement_time(Duration::from_secs(if n >= 4000 { 8 } else { 4 }));
        } else {
            group.sample_size(30);
            group.warm_up_time(Duration::from_millis(500));
            group.measurement_time(Duration::from_secs(2));
        }
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                let gp =
                    GaussianProcess::fit(black_box(x.as_ref()), y.as_ref(), hyper(), Mean::Data)
                        .unwrap_or_else(|e| panic!("fit failed: {e}"));
                black_box(gp.log_marginal_likelihood())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, predict, fit);
criterion_main!(benches);
