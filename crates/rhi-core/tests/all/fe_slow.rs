//! The slow level (SPEC.md §1, "The slow level"), an extension of the paper: its updates
//! against finite differences of the free energy it descends, written here from SPEC.md;
//! the paper's model as its κ = 0 limit; the closed-form decay of the offset; validation.

// Index loops over joints read like the equations they check.
#![allow(clippy::needless_range_loop)]

use crate::fe_support;

use fe_support::{
    PlanarArmCamera, Q_TRUE, assert_close_rel, central_gradient, g_t, negative_free_energy,
};
use rhi_core::CoreError;
use rhi_core::fe::{Estimator, EstimatorConfig, Modality, Sensations, SlowLevel, VisuoTactile};

fn offset(q: &[f64], by: f64) -> Vec<f64> {
    q.iter().map(|v| v + by).collect()
}

/// Every term on and in conflict: proprioception, a displaced own hand, a synchronous touch
/// near the hand.
fn conflicting_scene(arm: &PlanarArmCamera) -> Sensations {
    let hand = arm.g_v(&Q_TRUE);
    Sensations {
        joints_rad: Q_TRUE.to_vec(),
        own_hand: Some([hand[0] + 0.02, hand[1] - 0.01]),
        touch: 1.0,
        seen_touch: Some([hand[0] + 0.03, hand[1] + 0.01]),
        synchrony_s: Some(0.05),
    }
}

/// F of SPEC.md §1 with the slow level: proprioception predicted as x̂ + b, so its term is
/// the paper's with s_p − b in place of s_p, and the prior −b²/2σ_b.
fn slow_free_energy(
    config: &EstimatorConfig,
    arm: &PlanarArmCamera,
    belief: &[f64],
    prior: &[f64],
    b: &[f64],
    s: &Sensations,
    gate: Option<f64>,
) -> f64 {
    let slow = config.slow.as_ref().unwrap();
    let mut shifted = s.clone();
    for d in 0..3 {
        shifted.joints_rad[d] -= b[d];
    }
    let prior_b: f64 = b.iter().map(|v| v * v / (2.0 * slow.sigma_b)).sum();
    negative_free_energy(config, arm, belief, prior, &shifted, gate) - prior_b
}

/// At the error units' equilibrium every update is the gradient of F: x̂̇ = ∂F/∂x̂,
/// μ̇_x = λ ∂F/∂μ_x and ḃ = κ ∂F/∂b; and the reported −F is SPEC.md's.
#[test]
fn slow_level_updates_are_the_free_energy_gradient_at_equilibrium() {
    let arm = PlanarArmCamera::default();
    let s = conflicting_scene(&arm);
    for visuo_tactile in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        // Values away from the defaults and from 1, so that a wrong factor shows.
        let config = EstimatorConfig {
            visuo_tactile,
            own_arm_vision: true,
            sigma_x: vec![0.8, 1.0, 1.2],
            sigma_p: vec![1.0, 1.3, 0.9],
            slow: Some(SlowLevel {
                kappa: 0.7,
                sigma_b: 3.0,
            }),
            ..EstimatorConfig::paper()
        };
        let belief = [Q_TRUE[0] + 0.01, Q_TRUE[1] - 0.015, Q_TRUE[2] + 0.02];
        let mut est = Estimator::new(config.clone(), arm.clone(), &belief).unwrap();
        // Proprioception away from the belief: the prior moves and the offset learns.
        est.run(&vec![
            Sensations::proprioceptive(&offset(&Q_TRUE, -0.1));
            20
        ])
        .unwrap();
        let x0 = est.state().belief().to_vec();
        let mu0 = est.state().prior().to_vec();
        let b0 = est.state().proprioceptive_offset().to_vec();
        assert!(
            b0.iter().all(|b| b.abs() > 1e-3),
            "the offset learned: {b0:?}"
        );
        let fe0 = est.equilibrate_error_units(&s).unwrap().free_energy();
        // The proprioceptive error unit's equilibrium is SPEC.md's (s_p − x̂ − b)/σ_p.
        let e_p0 = est.state().e_p().to_vec();
        for d in 0..3 {
            let expected = (s.joints_rad[d] - x0[d] - b0[d]) / config.sigma_p[d];
            assert!((e_p0[d] - expected).abs() < 1e-15, "e_p {d}");
        }
        let gate = g_t(&config, arm.g_v(&x0), &s);
        assert!(gate > 0.1, "g_t = {gate}");
        let gate = (visuo_tactile == VisuoTactile::GatedFusion).then_some(gate);
        let f =
            |x: &[f64], mu: &[f64], b: &[f64]| slow_free_energy(&config, &arm, x, mu, b, &s, gate);
        let expected = -f(&x0, &mu0, &b0);
        assert!(
            (fe0 - expected).abs() <= 1e-12 * expected,
            "{visuo_tactile:?}: −F {fe0} vs {expected}"
        );
        let state = est.step(&s).unwrap();
        let dt = config.dt_s;
        let rate = |after: &[f64], before: &[f64]| -> Vec<f64> {
            (0..3).map(|d| (after[d] - before[d]) / dt).collect()
        };
        let slow = config.slow.as_ref().unwrap();
        let gx = central_gradient(|x| f(x, &mu0, &b0), &x0, 1e-5);
        let gmu: Vec<f64> = central_gradient(|mu| f(&x0, mu, &b0), &mu0, 1e-5)
            .iter()
            .map(|g| config.lambda * g)
            .collect();
        let gb: Vec<f64> = central_gradient(|b| f(&x0, &mu0, b), &b0, 1e-5)
            .iter()
            .map(|g| slow.kappa * g)
            .collect();
        // At that equilibrium ė_p = s_p − x̂ − b − σ_p e_p = 0: one step leaves e_p as it is.
        for d in 0..3 {
            assert!(
                (state.e_p()[d] - e_p0[d]).abs() < 1e-12,
                "{visuo_tactile:?}: e_p {d} moved from its equilibrium: {} -> {}",
                e_p0[d],
                state.e_p()[d]
            );
        }
        let what = format!("{visuo_tactile:?}");
        assert_close_rel(&rate(state.belief(), &x0), &gx, 1e-6, &format!("{what} x̂"));
        assert_close_rel(&rate(state.prior(), &mu0), &gmu, 1e-6, &format!("{what} μ"));
        assert_close_rel(
            &rate(state.proprioceptive_offset(), &b0),
            &gb,
            1e-6,
            &format!("{what} b"),
        );
    }
}

/// κ = 0 holds b at 0, and then every equation is the paper's: the same numbers, bit for
/// bit, as the estimator without a slow level.
#[test]
fn with_kappa_zero_the_slow_level_is_the_paper_model() {
    let arm = PlanarArmCamera::default();
    let hand = arm.g_v(&Q_TRUE);
    let mut series = vec![Sensations::proprioceptive(&Q_TRUE); 60];
    series.extend(vec![conflicting_scene(&arm); 60]);
    let touch = Sensations {
        seen_touch: Some([hand[0] + 0.05, hand[1]]),
        touch: 1.0,
        synchrony_s: Some(0.02),
        ..Sensations::proprioceptive(&Q_TRUE)
    };
    series.extend(vec![touch; 60]);
    for visuo_tactile in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        let paper = EstimatorConfig {
            visuo_tactile,
            ..EstimatorConfig::paper()
        };
        let frozen = EstimatorConfig {
            slow: Some(SlowLevel {
                kappa: 0.0,
                sigma_b: 1.0,
            }),
            ..paper.clone()
        };
        let start = offset(&Q_TRUE, 0.2);
        let mut a = Estimator::new(paper, arm.clone(), &start).unwrap();
        let mut b = Estimator::new(frozen, arm.clone(), &start).unwrap();
        a.equilibrate_error_units(&series[0]).unwrap();
        b.equilibrate_error_units(&series[0]).unwrap();
        let ta = a.run(&series).unwrap();
        let tb = b.run(&series).unwrap();
        assert_eq!(ta, tb, "{visuo_tactile:?}");
        assert!(b.state().proprioceptive_offset().iter().all(|&v| v == 0.0));
    }
}

/// Without proprioception (and without touch) the offset's gradient is its prior's alone,
/// ḃ = −κ b/σ_b: the Euler steps give b_k = b_0 (1 − Δt κ/σ_b)^k, while the belief moves
/// only by the prior.
#[test]
fn without_proprioception_the_offset_decays_geometrically() {
    let arm = PlanarArmCamera::default();
    let slow = SlowLevel {
        kappa: 0.4,
        sigma_b: 2.5,
    };
    let config = EstimatorConfig {
        slow: Some(slow.clone()),
        ..EstimatorConfig::paper()
    };
    let mut est = Estimator::new(config.clone(), arm, &offset(&Q_TRUE, 0.1)).unwrap();
    est.run(&vec![Sensations::proprioceptive(&Q_TRUE); 40])
        .unwrap();
    let b0 = est.state().proprioceptive_offset().to_vec();
    assert!(b0.iter().all(|b| b.abs() > 1e-3), "{b0:?}");
    est.set_modality(Modality::VisuoTactile);
    let factor = 1.0 - config.dt_s * slow.kappa / slow.sigma_b;
    let trace = est
        .run(&vec![Sensations::proprioceptive(&Q_TRUE); 200])
        .unwrap();
    let last = est.state().proprioceptive_offset();
    assert_eq!(trace.proprioceptive_offset().last().unwrap(), last);
    let expected: Vec<f64> = b0
        .iter()
        .map(|b| b * factor.powi(trace.len() as i32))
        .collect();
    assert_close_rel(last, &expected, 1e-12, "b after 200 steps");
}

/// The wrong initial belief of SPEC.md §5.1 still settles within 5 s with the default slow
/// level (the offset starts at 0 and learns only slowly from the transient).
#[test]
fn converges_within_5_s_with_the_slow_level() {
    let start = offset(&Q_TRUE, 0.2);
    let s = Sensations::proprioceptive(&Q_TRUE);
    for visuo_tactile in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        // A fitted width and amplitude of the slow level's order (preset `slow`'s).
        let config = EstimatorConfig {
            slow: Some(SlowLevel::default()),
            visuo_tactile,
            b1: 70.0,
            a1: if visuo_tactile == VisuoTactile::Likelihood {
                0.06
            } else {
                4.0
            },
            ..EstimatorConfig::paper()
        };
        let mut est = Estimator::new(config, PlanarArmCamera::default(), &start).unwrap();
        est.equilibrate_error_units(&s).unwrap();
        let trace = est.run(&vec![s.clone(); 100]).unwrap();
        assert!((trace.time_s(99) - 5.0).abs() < 1e-12);
        let belief = trace.belief().last().unwrap();
        for d in 0..3 {
            assert!(
                (belief[d] - Q_TRUE[d]).abs() < 0.01,
                "{visuo_tactile:?} joint {d}: {belief:?}"
            );
        }
    }
}

#[test]
fn the_paper_s_model_has_no_slow_level() {
    assert_eq!(EstimatorConfig::default().slow, None);
    assert_eq!(EstimatorConfig::paper().slow, None);
}

#[test]
fn invalid_slow_levels_are_rejected_naming_the_key() {
    let with = |kappa: f64, sigma_b: f64| EstimatorConfig {
        slow: Some(SlowLevel { kappa, sigma_b }),
        ..EstimatorConfig::paper()
    };
    let invalid = |c: EstimatorConfig, name: &str, value: f64| match c.validate() {
        Err(CoreError::InvalidParameter {
            name: got,
            value: v,
            ..
        }) => {
            assert_eq!(got, name);
            assert!(
                v == value || (v.is_nan() && value.is_nan()),
                "{v} vs {value}"
            );
        }
        other => panic!("{name}: {other:?}"),
    };
    invalid(with(-0.1, 20.0), "slow.kappa", -0.1);
    invalid(with(f64::NAN, 20.0), "slow.kappa", f64::NAN);
    invalid(with(f64::INFINITY, 20.0), "slow.kappa", f64::INFINITY);
    invalid(with(0.02, 0.0), "slow.sigma_b", 0.0);
    invalid(with(0.02, -1.0), "slow.sigma_b", -1.0);
    invalid(with(0.02, f64::NAN), "slow.sigma_b", f64::NAN);
    // dt·κ/σ_b = 0.05·100/2 = 2.5: the Euler step of ḃ = −κ b/σ_b would grow b.
    invalid(with(100.0, 2.0), "slow.kappa", 100.0);
    with(0.0, 20.0).validate().unwrap();
    with(1.0, 1.0).validate().unwrap();
}
