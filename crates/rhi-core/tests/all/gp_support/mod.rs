//! Shared helpers of the GP tests: seeded data, a hand-written SE kernel and a reference
//! GP computed densely with faer's high-level solver (independent of rhi_core::gp's code).
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef, Side};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rhi_core::gp::Hyperparameters;

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// An n×d matrix with entries uniform in [lo, hi).
pub fn uniform(rng: &mut ChaCha8Rng, n: usize, d: usize, lo: f64, hi: f64) -> Mat<f64> {
    Mat::from_fn(n, d, |_, _| lo + (hi - lo) * rng.random::<f64>())
}

/// An n×o matrix of standard normal entries.
pub fn normal(rng: &mut ChaCha8Rng, n: usize, o: usize) -> Mat<f64> {
    Mat::from_fn(n, o, |_, _| rng.sample::<f64, _>(StandardNormal))
}

/// k(a, b) = σ_f² exp(−½ Σ (a_d − b_d)²/l_d²), written out from SPEC.md §2.
pub fn se(a: &[f64], b: &[f64], h: &Hyperparameters) -> f64 {
    let s: f64 = a
        .iter()
        .zip(b)
        .zip(&h.length_scales)
        .map(|((a, b), l)| ((a - b) / l).powi(2))
        .sum();
    h.signal_variance * (-0.5 * s).exp()
}

pub fn row(m: MatRef<'_, f64>, i: usize) -> Vec<f64> {
    (0..m.ncols()).map(|k| m[(i, k)]).collect()
}

/// The full training covariance k(X, X) + σ_n² I.
pub fn covariance(x: MatRef<'_, f64>, h: &Hyperparameters) -> Mat<f64> {
    let n = x.nrows();
    let rows: Vec<Vec<f64>> = (0..n).map(|i| row(x, i)).collect();
    Mat::from_fn(n, n, |i, j| {
        se(&rows[i], &rows[j], h) + if i == j { h.noise_variance } else { 0.0 }
    })
}

/// Smooth test targets: y_o = sin(x·w_o) + 0.3 o, n×o.
pub fn smooth_targets(x: MatRef<'_, f64>, o: usize) -> Mat<f64> {
    Mat::from_fn(x.nrows(), o, |i, k| {
        let s: f64 = (0..x.ncols())
            .map(|d| x[(i, d)] * (1.0 + 0.37 * d as f64 + 0.21 * k as f64))
            .sum();
        s.sin() + 0.3 * k as f64
    })
}

/// Targets drawn from a zero-mean GP with hyperparameters `h` (noise included), n×o.
pub fn sample_gp(
    rng: &mut ChaCha8Rng,
    x: MatRef<'_, f64>,
    h: &Hyperparameters,
    o: usize,
) -> Mat<f64> {
    let k = covariance(x, h);
    let llt = k.llt(Side::Lower).unwrap();
    let z = normal(rng, x.nrows(), o);
    llt.L() * z
}

/// Reference predictive means (M×O) and latent variances with a dense solve.
pub fn reference_prediction(
    x: MatRef<'_, f64>,
    y: MatRef<'_, f64>,
    mean: &[f64],
    h: &Hyperparameters,
    q: MatRef<'_, f64>,
) -> (Mat<f64>, Vec<f64>) {
    let (n, m, o) = (x.nrows(), q.nrows(), y.ncols());
    let k = covariance(x, h);
    let llt = k.llt(Side::Lower).unwrap();
    let yc = Mat::from_fn(n, o, |i, j| y[(i, j)] - mean[j]);
    let alpha = llt.solve(&yc);
    let ks = Mat::from_fn(m, n, |r, i| se(&row(q, r), &row(x, i), h));
    let mu = &ks * &alpha;
    let mu = Mat::from_fn(m, o, |r, j| mu[(r, j)] + mean[j]);
    let v = llt.solve(ks.transpose());
    let var = (0..m)
        .map(|r| h.signal_variance - (0..n).map(|i| ks[(r, i)] * v[(i, r)]).sum::<f64>())
        .collect();
    (mu, var)
}
