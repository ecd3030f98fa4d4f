//! Hyperparameter fitting by maximum marginal likelihood: it raises the likelihood, reaches
//! at least the likelihood of the true hyperparameters, recovers a known length scale from
//! data drawn from a GP, and holds fixed what it is told to.

use crate::gp_support;

use gp_support::{rng, sample_gp, smooth_targets, uniform};
use rhi_core::gp::{GaussianProcess, Hyper, Hyperparameters, Mean};

#[test]
fn recovers_a_known_length_scale_from_gp_samples() {
    for seed in 0..3u64 {
        let mut rng = rng(1000 + seed);
        let truth = Hyperparameters {
            length_scales: vec![0.8],
            signal_variance: 1.0,
            noise_variance: 0.01,
        };
        let x = uniform(&mut rng, 200, 1, 0.0, 10.0);
        let y = sample_gp(&mut rng, x.as_ref(), &truth, 2);
        let initial = Hyperparameters {
            length_scales: vec![2.5],
            signal_variance: 0.3,
            noise_variance: 0.1,
        };
        let (gp, report) =
            GaussianProcess::fit_hyperparameters(x.as_ref(), y.as_ref(), initial, &[], Mean::Zero)
                .unwrap();
        let l = gp.hyperparameters().length_scales[0];
        assert!(
            (l - 0.8).abs() <= 0.2 * 0.8,
            "seed {seed}: l = {l}, truth 0.8"
        );
        assert!(report.lml_final > report.lml_initial + 1.0, "{report:?}");
        assert_eq!(report.lml_final, gp.log_marginal_likelihood());
        // A maximum is at least as likely as any other point, the truth included.
        let at_truth = GaussianProcess::fit(x.as_ref(), y.as_ref(), truth, Mean::Zero).unwrap();
        assert!(
            report.lml_final >= at_truth.log_marginal_likelihood() - 1e-6,
            "{report:?}"
        );
        // And it is stationary.
        let g = gp.log_marginal_likelihood_gradient();
        assert!(
            g.iter().all(|v| v.abs() < 1e-3),
            "gradient at the optimum {g:?}"
        );
    }
}

#[test]
fn recovers_two_length_scales_with_ard() {
    let mut rng = rng(2024);
    let truth = Hyperparameters {
        length_scales: vec![0.5, 2.0],
        signal_variance: 1.5,
        noise_variance: 0.005,
    };
    let x = uniform(&mut rng, 250, 2, 0.0, 8.0);
    let y = sample_gp(&mut rng, x.as_ref(), &truth, 1);
    let initial = Hyperparameters {
        length_scales: vec![1.0, 1.0],
        signal_variance: 1.0,
        noise_variance: 0.05,
    };
    let (gp, report) =
        GaussianProcess::fit_hyperparameters(x.as_ref(), y.as_ref(), initial, &[], Mean::Data)
            .unwrap();
    let l = &gp.hyperparameters().length_scales;
    assert!((l[0] - 0.5).abs() <= 0.2 * 0.5, "l = {l:?}");
    assert!((l[1] - 2.0).abs() <= 0.2 * 2.0, "l = {l:?}");
    assert!(report.lml_final > report.lml_initial);
}

#[test]
fn fixed_hyperparameters_stay_fixed() {
    let mut rng = rng(5);
    let x = uniform(&mut rng, 40, 2, -1.0, 1.0);
    let y = smooth_targets(x.as_ref(), 2);
    let initial = Hyperparameters {
        length_scales: vec![0.9, 0.4],
        signal_variance: 0.5,
        noise_variance: 1e-3,
    };
    let fixed = [Hyper::LengthScale(1), Hyper::NoiseVariance];
    let (gp, report) = GaussianProcess::fit_hyperparameters(
        x.as_ref(),
        y.as_ref(),
        initial.clone(),
        &fixed,
        Mean::Data,
    )
    .unwrap();
    let h = gp.hyperparameters();
    assert_eq!(h.length_scales[1], initial.length_scales[1]);
    assert_eq!(h.noise_variance, initial.noise_variance);
    assert_ne!(h.length_scales[0], initial.length_scales[0]);
    assert_ne!(h.signal_variance, initial.signal_variance);
    assert!(report.lml_final > report.lml_initial);
    // Stationary in the free coordinates only.
    let g = gp.log_marginal_likelihood_gradient();
    assert!(g[0].abs() < 1e-3 && g[2].abs() < 1e-3, "{g:?}");

    // Everything fixed: nothing to do, the initial fit is returned.
    let all = [
        Hyper::LengthScale(0),
        Hyper::LengthScale(1),
        Hyper::SignalVariance,
        Hyper::NoiseVariance,
    ];
    let (gp, report) = GaussianProcess::fit_hyperparameters(
        x.as_ref(),
        y.as_ref(),
        initial.clone(),
        &all,
        Mean::Data,
    )
    .unwrap();
    assert_eq!(gp.hyperparameters(), &initial);
    assert_eq!((report.iterations, report.starts), (0, 0));
    assert_eq!(report.lml_final, report.lml_initial);
}
