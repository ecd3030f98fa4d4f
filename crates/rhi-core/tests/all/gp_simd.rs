//! The runtime-dispatched prediction (pulp: AVX2 where the CPU has it, the Jacobian's sums
//! fused into one pass) against the scalar reference path compiled for the baseline target,
//! which keeps one pass per sum: the same operations in the same order, so the same bits.
//! Sizes cover the tails of the four-wide blocks and of the 64-point chunks, and D above the
//! fused limit (8) takes the per-sum path. The Jacobian is also checked against central
//! finite differences of the dispatched mean, an independent check of both.

use crate::gp_support;

use gp_support::{rng, row, smooth_targets, uniform};
use rhi_core::gp::{GaussianProcess, Hyperparameters, Mean};

fn fitted(n: usize, d: usize, o: usize, seed: u64) -> GaussianProcess {
    let mut r = rng(seed);
    let x = uniform(&mut r, n, d, -1.0, 1.0);
    let y = smooth_targets(x.as_ref(), o);
    let hyper = Hyperparameters {
        length_scales: (0..d).map(|k| 0.6 + 0.1 * k as f64).collect(),
        signal_variance: 0.7,
        noise_variance: 1e-3,
    };
    GaussianProcess::fit(x.as_ref(), y.as_ref(), hyper, Mean::Data).unwrap()
}

#[test]
fn dispatched_prediction_returns_the_bits_of_the_scalar_reference() {
    let (mut checked, mut nonzero) = (0, 0);
    for &n in &[1, 3, 4, 5, 7, 46, 63, 64, 65, 131] {
        for &d in &[1, 2, 3, 8, 9] {
            for &o in &[1, 2, 3] {
                let gp = fitted(n, d, o, (n * 100 + d * 10 + o) as u64);
                let mut r = rng(7 + n as u64);
                let queries = uniform(&mut r, 12, d, -1.3, 1.3);
                for q in 0..queries.nrows() {
                    let x = row(queries.as_ref(), q);
                    let (mut m1, mut j1) = (vec![0.0; o], vec![0.0; o * d]);
                    let (mut m2, mut j2) = (vec![0.0; o], vec![0.0; o * d]);
                    let mut m3 = vec![0.0; o];
                    gp.predict_jacobian(&x, &mut m1, &mut j1).unwrap();
                    gp.predict_jacobian_reference(&x, &mut m2, &mut j2).unwrap();
                    gp.predict(&x, &mut m3).unwrap();
                    let bits = |v: &[f64]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&m1), bits(&m2), "mean, N={n} D={d} O={o} at {x:?}");
                    assert_eq!(bits(&j1), bits(&j2), "Jacobian, N={n} D={d} O={o} at {x:?}");
                    assert_eq!(bits(&m3), bits(&m2), "predict, N={n} D={d} O={o} at {x:?}");
                    nonzero += usize::from(j1.iter().any(|v| *v != 0.0));
                    checked += 1;
                }
            }
        }
    }
    assert_eq!(checked, 10 * 5 * 3 * 12);
    // Only N = 1 (one centred target, α = 0) has a zero Jacobian everywhere.
    assert_eq!(nonzero, 9 * 5 * 3 * 12, "vacuous Jacobians");
}

#[test]
fn dispatched_jacobian_matches_finite_differences_of_the_mean() {
    for &(n, d) in &[(5, 3), (46, 3), (65, 2), (131, 9)] {
        let o = 2;
        let gp = fitted(n, d, o, 99 + n as u64);
        let mut r = rng(5);
        let queries = uniform(&mut r, 6, d, -1.0, 1.0);
        for q in 0..queries.nrows() {
            let x = row(queries.as_ref(), q);
            let (mut m, mut jac) = (vec![0.0; o], vec![0.0; o * d]);
            gp.predict_jacobian(&x, &mut m, &mut jac).unwrap();
            let scale = jac.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            for k in 0..d {
                let h = 1e-3 * gp.hyperparameters().length_scales[k];
                let mean_at = |s: f64| {
                    let mut xs = x.clone();
                    xs[k] += s;
                    let mut out = vec![0.0; o];
                    gp.predict(&xs, &mut out).unwrap();
                    out
                };
                let (p1, m1, p2, m2) =
                    (mean_at(h), mean_at(-h), mean_at(2.0 * h), mean_at(-2.0 * h));
                for out in 0..o {
                    let fd = (8.0 * (p1[out] - m1[out]) - (p2[out] - m2[out])) / (12.0 * h);
                    let a = jac[out * d + k];
                    assert!(
                        (a - fd).abs() <= 1e-6 * fd.abs().max(1e-3 * scale),
                        "N={n} D={d} ∂g_{out}/∂x_{k}: {a:e} vs finite difference {fd:e}"
                    );
                }
            }
        }
    }
}
