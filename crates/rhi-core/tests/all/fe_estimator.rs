//! The free-energy estimator (SPEC.md §1) against independent truths: finite differences,
//! the exact solution of the linear recursion, the equilibria and gradients of the free
//! energy as SPEC.md writes it.

// Index loops over joints and image coordinates read like the equations they check.
#![allow(clippy::needless_range_loop)]

use crate::fe_support;

use fe_support::{
    PlanarArmCamera, Q_TRUE, assert_close_rel, central_gradient, g_t, negative_free_energy,
};
use rhi_core::CoreError;
use rhi_core::fe::{Estimator, EstimatorConfig, Modality, Sensations, VisuoTactile};

fn offset(q: &[f64], by: f64) -> Vec<f64> {
    q.iter().map(|v| v + by).collect()
}

/// Sensations of a synchronous stroke of the fake arm at `o_v` (δ in s), proprioception at
/// the true angles.
fn touched(o_v: [f64; 2], delta_s: f64) -> Sensations {
    Sensations {
        joints_rad: Q_TRUE.to_vec(),
        own_hand: None,
        touch: 1.0,
        seen_touch: Some(o_v),
        synchrony_s: Some(delta_s),
    }
}

#[test]
fn arm_jacobian_matches_finite_differences() {
    let arm = PlanarArmCamera::default();
    let (uv, jac) = arm.project(&Q_TRUE);
    // The hand is inside the 640×480 image.
    assert!(
        uv[0] > 0.0 && uv[0] < 1.0 && uv[1] > 0.0 && uv[1] < 480.0 / 640.0,
        "{uv:?}"
    );
    for o in 0..2 {
        let fd = central_gradient(|q| arm.g_v(q)[o], &Q_TRUE, 1e-6);
        assert_close_rel(&jac[o * 3..o * 3 + 3], &fd, 1e-8, "image Jacobian row");
    }
}

/// With proprioception only, each joint is the linear system z' = A z with
/// z = (x̂, μ, e_x, e_p) − (s, s, 0, 0), so Euler gives z_k = (I + Δt A)^k z_0 exactly.
#[test]
fn proprioceptive_trajectory_matches_the_exact_linear_recursion() {
    let config = EstimatorConfig {
        sigma_x: vec![0.5, 1.0, 1.5],
        sigma_p: vec![1.5, 0.8, 1.0],
        lambda: 0.7,
        modality: Modality::Proprioception,
        ..EstimatorConfig::paper()
    };
    let start = [0.5, 0.9, 0.3];
    let mut est = Estimator::new(config.clone(), PlanarArmCamera::default(), &start).unwrap();
    let steps = 80;
    let trace = est
        .run(&vec![Sensations::proprioceptive(&Q_TRUE); steps])
        .unwrap();
    let dt = config.dt_s;
    for d in 0..3 {
        let (sx, sp, lambda) = (config.sigma_x[d], config.sigma_p[d], config.lambda);
        let mut z = [start[d] - Q_TRUE[d], start[d] - Q_TRUE[d], 0.0, 0.0];
        for k in 0..steps {
            let [x, mu, ex, ep] = z;
            z = [
                x + dt * (-ex + ep),
                mu + dt * lambda * ex,
                ex + dt * (x - mu - sx * ex),
                ep + dt * (-x - sp * ep),
            ];
            let got = [
                trace.belief().row(k).unwrap()[d] - Q_TRUE[d],
                trace.prior().row(k).unwrap()[d] - Q_TRUE[d],
                trace.e_x().row(k).unwrap()[d],
                trace.e_p().row(k).unwrap()[d],
            ];
            for i in 0..4 {
                assert!(
                    (got[i] - z[i]).abs() < 1e-13,
                    "joint {d} step {k} var {i}: {got:?} vs {z:?}"
                );
            }
        }
    }
}

/// SPEC.md §5.1 with the paper's values, error units starting at their equilibrium for
/// the first sensations.
#[test]
fn converges_within_5_s_from_equilibrated_error_units() {
    let start = offset(&Q_TRUE, 0.2);
    let s = Sensations::proprioceptive(&Q_TRUE);
    for visuo_tactile in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        let config = EstimatorConfig {
            visuo_tactile,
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
                "joint {d}: {belief:?}"
            );
        }
    }
}

/// One joint of the proprioceptive dynamics with σ_x = σ_p = λ = 1 as the exact linear
/// recursion z_{k+1} = (I + Δt·A) z_k of z = (x̂, μ, e_x, e_p) − (s, s, 0, 0), written
/// here without the estimator: the belief error |x̂ − s| after each of `steps` steps.
fn linear_belief_errors(z0: [f64; 4], dt: f64, steps: usize) -> Vec<f64> {
    let mut z = z0;
    (0..steps)
        .map(|_| {
            let [x, mu, ex, ep] = z;
            z = [
                x + dt * (-ex + ep),
                mu + dt * ex,
                ex + dt * (x - mu - ex),
                ep + dt * (-x - ep),
            ];
            z[0].abs()
        })
        .collect()
}

/// SPEC.md §5.1 literally, with the paper's values and every error unit starting at 0,
/// fails narrowly (SPEC.md note 1): the belief is more than 0.01 rad off at 5 s and below
/// it from 5.2 s on. This is why trials start the error units at their equilibrium
/// (`converges_within_5_s_from_equilibrated_error_units`). The estimator follows the
/// linear recursion, and both show the finding.
#[test]
fn from_zero_error_units_the_paper_values_need_5_2_s() {
    let start = offset(&Q_TRUE, 0.2);
    let mut est =
        Estimator::new(EstimatorConfig::paper(), PlanarArmCamera::default(), &start).unwrap();
    let trace = est
        .run(&vec![Sensations::proprioceptive(&Q_TRUE); 110])
        .unwrap();
    let linear = linear_belief_errors([0.2, 0.2, 0.0, 0.0], 0.05, 110);
    for k in 0..110 {
        let row = trace.belief().row(k).unwrap();
        for d in 0..3 {
            assert!(((row[d] - Q_TRUE[d]).abs() - linear[k]).abs() < 1e-13);
        }
    }
    // Step 99 ends at 5 s, step 103 at 5.2 s.
    assert!(linear[99] > 0.01, "at 5 s: {}", linear[99]);
    assert!(linear[99] < 0.02, "at 5 s: {}", linear[99]);
    assert!(
        linear[103..].iter().all(|&e| e < 0.01),
        "from 5.2 s: {:?}",
        &linear[103..]
    );
}

/// The literal trajectory statement "the free energy decreases" does not hold along a run
/// with fixed sensations (SPEC.md note 2): with the paper's values the proprioceptive
/// dynamics are underdamped (the linear recursion's matrix I + Δt·A has complex
/// eigenvalues), so −F oscillates as it decays. What does hold is tested in
/// `free_energy_decreases_once_error_units_have_settled`.
#[test]
fn free_energy_oscillates_down_along_a_run_with_fixed_sensations() {
    let arm = PlanarArmCamera::default();
    let mut est = Estimator::new(EstimatorConfig::paper(), arm, &offset(&Q_TRUE, 0.2)).unwrap();
    let trace = est
        .run(&vec![Sensations::proprioceptive(&Q_TRUE); 400])
        .unwrap();
    let fe = trace.free_energy();
    // −F of SPEC.md §1 from the state: Σ (x̂ − μ)²/2 + (s − x̂)²/2 (σ = 1).
    for k in 0..fe.len() {
        let (x, mu) = (
            trace.belief().row(k).unwrap(),
            trace.prior().row(k).unwrap(),
        );
        let want: f64 = (0..3)
            .map(|d| 0.5 * (x[d] - mu[d]).powi(2) + 0.5 * (Q_TRUE[d] - x[d]).powi(2))
            .sum();
        assert!((fe[k] - want).abs() <= 1e-12 * want.max(1e-12), "step {k}");
    }
    let rises = (40..fe.len() - 1).filter(|&k| fe[k + 1] > fe[k]).count();
    assert!(
        rises > 0,
        "−F fell monotonically: the dynamics are not underdamped"
    );
    // It decays nonetheless: four orders of magnitude over the 20 s.
    assert!(
        fe[fe.len() - 1] < 1e-4 * fe[0],
        "{} -> {}",
        fe[0],
        fe[fe.len() - 1]
    );
    // Underdamped: the belief overshoots the sensation (its error changes sign) on the way.
    let signed: Vec<f64> = (0..fe.len())
        .map(|k| trace.belief().row(k).unwrap()[0] - Q_TRUE[0])
        .collect();
    assert!(
        signed.windows(2).any(|w| w[0] > 0.0 && w[1] < 0.0),
        "the belief never overshoots"
    );
}

/// A scene with every term on and in conflict: proprioception, a seen own hand that is
/// displaced, and a synchronous touch near the hand.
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

#[test]
fn error_units_at_equilibrium_equal_scaled_prediction_errors() {
    let arm = PlanarArmCamera::default();
    let s = conflicting_scene(&arm);
    for visuo_tactile in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        let config = EstimatorConfig {
            visuo_tactile,
            own_arm_vision: true,
            sigma_x: vec![0.8, 1.0, 1.2],
            sigma_p: vec![1.0, 1.3, 0.9],
            sigma_v: [0.6, 0.9],
            sigma_vt: [2.0, 1.5],
            ..EstimatorConfig::paper()
        };
        let mut est = Estimator::new(config.clone(), arm.clone(), &offset(&Q_TRUE, 0.1)).unwrap();
        let trace = est.run(&vec![s.clone(); 2400]).unwrap();
        let state = est.state();
        let x = state.belief();
        // Stationary: the belief no longer moves.
        let before = trace.belief().row(trace.len() - 2).unwrap();
        assert!(
            x.iter().zip(before).all(|(a, b)| (a - b).abs() < 1e-12),
            "not stationary"
        );
        let gv = arm.g_v(x);
        let sv = s.own_hand.unwrap();
        let o_v = s.seen_touch.unwrap();
        for d in 0..3 {
            let e_x = (x[d] - state.prior()[d]) / config.sigma_x[d];
            let e_p = (s.joints_rad[d] - x[d]) / config.sigma_p[d];
            assert!((state.e_x()[d] - e_x).abs() < 1e-10, "e_x {d}");
            assert!(
                (state.e_p()[d] - e_p).abs() < 1e-10,
                "e_p {d}: {} vs {e_p}",
                state.e_p()[d]
            );
        }
        for o in 0..2 {
            let e_v = (sv[o] - gv[o]) / config.sigma_v[o];
            assert!((state.e_v()[o] - e_v).abs() < 1e-10, "e_v {o}");
        }
        let gt = g_t(&config, gv, &s);
        assert!(gt > 0.1, "the touch must matter here: g_t = {gt}");
        match visuo_tactile {
            VisuoTactile::Likelihood => {
                let e_vt = (s.touch - gt) / config.sigma_vt[0];
                assert!((state.e_vt()[0] - e_vt).abs() < 1e-10, "e_vt");
            }
            VisuoTactile::GatedFusion => {
                for o in 0..2 {
                    let e_vt = gt * (o_v[o] - gv[o]) / config.sigma_vt[o];
                    assert!((state.e_vt()[o] - e_vt).abs() < 1e-10, "e_vt {o}");
                }
            }
        }
        // The error units are not trivially zero: the sensations conflict.
        assert!(
            state.e_p().iter().any(|e| e.abs() > 1e-3),
            "{:?}",
            state.e_p()
        );
    }
}

#[test]
fn equilibrated_error_units_equal_scaled_prediction_errors() {
    let arm = PlanarArmCamera::default();
    let s = conflicting_scene(&arm);
    let config = EstimatorConfig {
        own_arm_vision: true,
        ..EstimatorConfig::paper()
    };
    let belief = offset(&Q_TRUE, 0.02);
    let mut est = Estimator::new(config.clone(), arm.clone(), &belief).unwrap();
    let state = est.equilibrate_error_units(&s).unwrap();
    let gv = arm.g_v(&belief);
    for d in 0..3 {
        assert!((state.e_p()[d] - (Q_TRUE[d] - belief[d]) / config.sigma_p[d]).abs() < 1e-15);
    }
    for o in 0..2 {
        assert!(
            (state.e_v()[o] - (s.own_hand.unwrap()[o] - gv[o]) / config.sigma_v[o]).abs() < 1e-15
        );
    }
    let gt = g_t(&config, gv, &s);
    assert!((state.e_vt()[0] - (1.0 - gt) / config.sigma_vt[0]).abs() < 1e-15);
    assert_eq!(state.steps(), 0);
}

/// Once the error units have settled (at their equilibrium), the belief and the prior
/// follow the gradient of F, so −F falls: d(−F)/dt = −‖∂F/∂x̂‖² − λ‖∂F/∂μ_x‖².
#[test]
fn free_energy_decreases_once_error_units_have_settled() {
    let arm = PlanarArmCamera::default();
    let hand = arm.g_v(&Q_TRUE);
    let scenes = [
        Sensations::proprioceptive(&Q_TRUE),
        touched([hand[0] + 0.03, hand[1]], 0.05),
        conflicting_scene(&arm),
    ];
    let beliefs = [
        offset(&Q_TRUE, 0.2),
        vec![0.32, 0.66, 0.55],
        vec![0.25, 0.75, 0.45],
    ];
    for visuo_tactile in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        for s in &scenes {
            for belief in &beliefs {
                for dt_s in [0.05, 1e-6] {
                    let config = EstimatorConfig {
                        visuo_tactile,
                        own_arm_vision: true,
                        dt_s,
                        ..EstimatorConfig::paper()
                    };
                    let mut est = Estimator::new(config.clone(), arm.clone(), belief).unwrap();
                    // A prior away from the belief.
                    est.run(&vec![Sensations::proprioceptive(&offset(&Q_TRUE, -0.1)); 5])
                        .unwrap();
                    let (x0, mu0) = (est.state().belief().to_vec(), est.state().prior().to_vec());
                    let fe0 = est.equilibrate_error_units(s).unwrap().free_energy();
                    let expected0 = -negative_free_energy(&config, &arm, &x0, &mu0, s, None);
                    assert!(
                        (fe0 - expected0).abs() <= 1e-12 * expected0,
                        "−F as SPEC.md writes it"
                    );
                    let fe1 = est.step(s).unwrap().free_energy();
                    assert!(
                        fe1 < fe0,
                        "{visuo_tactile:?} dt {dt_s}: −F rose {fe0} -> {fe1}"
                    );
                    if visuo_tactile == VisuoTactile::Likelihood && dt_s < 1e-3 {
                        let f = |x: &[f64], mu: &[f64]| {
                            negative_free_energy(&config, &arm, x, mu, s, None)
                        };
                        let gx = central_gradient(|x| f(x, &mu0), &x0, 1e-6);
                        let gmu = central_gradient(|mu| f(&x0, mu), &mu0, 1e-6);
                        let norm2 = |g: &[f64]| g.iter().map(|v| v * v).sum::<f64>();
                        let rate = -(norm2(&gx) + config.lambda * norm2(&gmu));
                        let got = (fe1 - fe0) / dt_s;
                        assert!(
                            (got - rate).abs() < 1e-3 * rate.abs(),
                            "d(−F)/dt {got} vs {rate}"
                        );
                    }
                }
            }
        }
    }
}

/// At the error units' equilibrium x̂̇ = ∂F/∂x̂ (SPEC.md §1, the paper's appendix), with
/// F the negative free energy; for gated fusion, with the gate held at its value.
#[test]
fn belief_update_is_the_free_energy_gradient_at_equilibrium() {
    let arm = PlanarArmCamera::default();
    let s = conflicting_scene(&arm);
    for visuo_tactile in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        let config = EstimatorConfig {
            visuo_tactile,
            own_arm_vision: true,
            sigma_x: vec![0.8, 1.0, 1.2],
            sigma_p: vec![1.0, 1.3, 0.9],
            sigma_v: [0.6, 0.9],
            sigma_vt: [2.0, 1.5],
            ..EstimatorConfig::paper()
        };
        // A belief away from the prior and from every sensation.
        let belief = [Q_TRUE[0] + 0.01, Q_TRUE[1] - 0.015, Q_TRUE[2] + 0.02];
        let mut est = Estimator::new(config.clone(), arm.clone(), &belief).unwrap();
        // Move the prior away from the belief: a few proprioceptive steps.
        est.run(&vec![
            Sensations::proprioceptive(&offset(&Q_TRUE, -0.1));
            10
        ])
        .unwrap();
        let x0 = est.state().belief().to_vec();
        let prior = est.state().prior().to_vec();
        est.equilibrate_error_units(&s).unwrap();
        let gate = g_t(&config, arm.g_v(&x0), &s);
        assert!(gate > 0.1, "g_t = {gate}");
        let x1 = est.step(&s).unwrap().belief().to_vec();
        let rate: Vec<f64> = (0..3).map(|d| (x1[d] - x0[d]) / config.dt_s).collect();
        let gradient = central_gradient(
            |x| negative_free_energy(&config, &arm, x, &prior, &s, Some(gate)),
            &x0,
            1e-5,
        );
        assert_close_rel(&rate, &gradient, 1e-6, &format!("{visuo_tactile:?}"));
        // The visuo-tactile term contributes: without it the rate is different.
        let mut no_touch = s.clone();
        no_touch.touch = 0.0;
        let gradient_no_touch = central_gradient(
            |x| negative_free_energy(&config, &arm, x, &prior, &no_touch, Some(0.0)),
            &x0,
            1e-5,
        );
        let diff = (0..3)
            .map(|d| (gradient[d] - gradient_no_touch[d]).abs())
            .fold(0.0, f64::max);
        assert!(
            diff > 1e-3,
            "{visuo_tactile:?}: touch term negligible ({diff:e})"
        );
    }
}

#[test]
fn touch_likelihood_and_gradient_match_finite_differences() {
    let arm = PlanarArmCamera::default();
    let config = EstimatorConfig::paper();
    let hand = arm.g_v(&Q_TRUE);
    let s = touched([hand[0] + 0.03, hand[1] - 0.02], 0.08);
    for belief in [
        Q_TRUE.to_vec(),
        vec![0.28, 0.72, 0.45],
        vec![0.35, 0.6, 0.55],
    ] {
        let mut est = Estimator::new(config.clone(), arm.clone(), &belief).unwrap();
        let state = est.equilibrate_error_units(&s).unwrap();
        let expected = g_t(&config, arm.g_v(&belief), &s);
        assert!((state.g_t() - expected).abs() <= 1e-14 * expected, "g_t");
        let fd = central_gradient(|x| g_t(&config, arm.g_v(x), &s), &belief, 1e-6);
        assert_close_rel(state.g_t_gradient(), &fd, 1e-6, "g_t'");
        assert!(fd.iter().any(|v| v.abs() > 1e-2), "flat likelihood: {fd:?}");
    }
}

/// Settle 5 s with proprioception (SPEC.md §4), then stroke; the hand estimate g_v(x̂).
fn hand_after_stroking(
    visuo_tactile: VisuoTactile,
    o_v: [f64; 2],
    delta_s: f64,
) -> ([f64; 2], [f64; 2]) {
    let arm = PlanarArmCamera::default();
    let config = EstimatorConfig {
        visuo_tactile,
        ..EstimatorConfig::paper()
    };
    let mut est = Estimator::new(config, arm.clone(), &Q_TRUE).unwrap();
    est.run(&vec![Sensations::proprioceptive(&Q_TRUE); 100])
        .unwrap();
    let before = *est.state().g_v();
    // Strokes: touch for 1 s out of every 2 s, for 7 s.
    let series: Vec<Sensations> = (0..140)
        .map(|k| {
            let mut s = touched(o_v, delta_s);
            s.touch = if (k / 20) % 2 == 0 { 1.0 } else { 0.0 };
            s
        })
        .collect();
    let trace = est.run(&series).unwrap();
    let after = trace.g_v().last().unwrap();
    (before, [after[0], after[1]])
}

#[test]
fn synchronous_touch_moves_the_hand_estimate_toward_the_seen_touch() {
    let hand = PlanarArmCamera::default().g_v(&Q_TRUE);
    let o_v = [hand[0] + 0.04, hand[1]];
    let dist = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    for visuo_tactile in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        let (before, sync) = hand_after_stroking(visuo_tactile, o_v, 0.05);
        let d0 = dist(before, o_v);
        let d_sync = dist(sync, o_v);
        assert!(d_sync < d0 * 0.99, "{visuo_tactile:?}: {d0} -> {d_sync}");
        // Toward o_v: the displacement has a positive component along o_v − hand.
        let along = ((sync[0] - before[0]) * (o_v[0] - before[0])
            + (sync[1] - before[1]) * (o_v[1] - before[1]))
            / d0;
        assert!(along > 0.0);
        let (before_async, asynchronous) = hand_after_stroking(visuo_tactile, o_v, 1.0);
        let moved = dist(asynchronous, before_async);
        assert!(
            moved <= 0.01 * d0,
            "{visuo_tactile:?}: δ = 1 s moved the hand by {moved}"
        );
        assert!(
            moved <= 0.01 * dist(sync, before),
            "{visuo_tactile:?}: δ = 1 s vs sync"
        );
        eprintln!(
            "{visuo_tactile:?}: distance to o_v {d0:.5} -> {d_sync:.5} (sync), hand moved {:.3e} (δ = 1 s)",
            moved
        );
    }
}

#[test]
fn modalities_switch_their_terms() {
    let arm = PlanarArmCamera::default();
    let hand = arm.g_v(&Q_TRUE);
    let s = touched([hand[0] + 0.03, hand[1]], 0.0);
    // Proprioception only: the touch changes nothing; the belief stays at the truth.
    let config = EstimatorConfig {
        modality: Modality::Proprioception,
        ..EstimatorConfig::paper()
    };
    let mut est = Estimator::new(config, arm.clone(), &Q_TRUE).unwrap();
    let trace = est.run(&vec![s.clone(); 100]).unwrap();
    assert!(trace.e_vt().as_slice().iter().all(|&e| e == 0.0));
    assert_eq!(trace.belief().last().unwrap(), Q_TRUE.as_slice());
    // Visuo-tactile only: proprioception is ignored, e_p stays 0; the touch moves the belief.
    let config = EstimatorConfig {
        modality: Modality::VisuoTactile,
        ..EstimatorConfig::paper()
    };
    let mut est = Estimator::new(config, arm.clone(), &Q_TRUE).unwrap();
    let mut wrong = s.clone();
    wrong.joints_rad = offset(&Q_TRUE, 0.3);
    let trace = est.run(&vec![wrong; 20]).unwrap();
    assert!(trace.e_p().as_slice().iter().all(|&e| e == 0.0));
    assert!(trace.e_vt().as_slice().iter().any(|&e| e != 0.0));
    assert_ne!(trace.belief().last().unwrap(), Q_TRUE.as_slice());
    // With no touch at all and proprioception off, nothing moves the belief.
    let mut est = Estimator::new(
        EstimatorConfig {
            modality: Modality::VisuoTactile,
            ..EstimatorConfig::paper()
        },
        arm.clone(),
        &Q_TRUE,
    )
    .unwrap();
    let trace = est
        .run(&vec![Sensations::proprioceptive(&offset(&Q_TRUE, 0.3)); 20])
        .unwrap();
    assert_eq!(trace.belief().last().unwrap(), Q_TRUE.as_slice());
    // Own-arm vision: off by default (e_v = 0), on when enabled and the hand is seen.
    let scene = conflicting_scene(&arm);
    let mut est = Estimator::new(EstimatorConfig::paper(), arm.clone(), &Q_TRUE).unwrap();
    assert!(
        est.run(&vec![scene.clone(); 5])
            .unwrap()
            .e_v()
            .as_slice()
            .iter()
            .all(|&e| e == 0.0)
    );
    let config = EstimatorConfig {
        own_arm_vision: true,
        ..EstimatorConfig::paper()
    };
    let mut est = Estimator::new(config, arm.clone(), &Q_TRUE).unwrap();
    assert!(
        est.run(&vec![scene.clone(); 5])
            .unwrap()
            .e_v()
            .as_slice()
            .iter()
            .all(|&e| e != 0.0)
    );
    // Switching to proprioception mid-run silences the visual terms at once.
    est.set_modality(Modality::Proprioception);
    let state = est.step(&scene).unwrap();
    assert_eq!(state.e_v(), &[0.0, 0.0]);
    assert_eq!(state.e_vt(), &[0.0]);
}

#[test]
fn no_seen_touch_or_no_synchrony_means_no_visuo_tactile_pull() {
    let arm = PlanarArmCamera::default();
    let hand = arm.g_v(&Q_TRUE);
    for visuo_tactile in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        for (seen, delta) in [(None, Some(0.0)), (Some([hand[0] + 0.03, hand[1]]), None)] {
            let s = Sensations {
                touch: 1.0,
                seen_touch: seen,
                synchrony_s: delta,
                ..Sensations::proprioceptive(&Q_TRUE)
            };
            let config = EstimatorConfig {
                visuo_tactile,
                ..EstimatorConfig::paper()
            };
            let mut est = Estimator::new(config, arm.clone(), &Q_TRUE).unwrap();
            let trace = est.run(&vec![s; 40]).unwrap();
            assert!(trace.g_t().iter().all(|&g| g == 0.0));
            assert_eq!(trace.belief().last().unwrap(), Q_TRUE.as_slice());
        }
    }
}

#[test]
fn run_records_the_states_of_successive_steps() {
    let arm = PlanarArmCamera::default();
    let s = conflicting_scene(&arm);
    let config = EstimatorConfig {
        own_arm_vision: true,
        ..EstimatorConfig::paper()
    };
    let mut stepped = Estimator::new(config.clone(), arm.clone(), &offset(&Q_TRUE, 0.1)).unwrap();
    let mut ran = Estimator::new(config, arm, &offset(&Q_TRUE, 0.1)).unwrap();
    let trace = ran.run(&vec![s.clone(); 30]).unwrap();
    assert_eq!(trace.len(), 30);
    for k in 0..30 {
        let state = stepped.step(&s).unwrap();
        assert_eq!(trace.belief().row(k).unwrap(), state.belief());
        assert_eq!(trace.prior().row(k).unwrap(), state.prior());
        assert_eq!(trace.e_x().row(k).unwrap(), state.e_x());
        assert_eq!(trace.e_p().row(k).unwrap(), state.e_p());
        assert_eq!(trace.e_v().row(k).unwrap(), state.e_v());
        assert_eq!(trace.e_vt().row(k).unwrap(), state.e_vt());
        assert_eq!(trace.g_v().row(k).unwrap(), state.g_v());
        assert_eq!(trace.g_t()[k], state.g_t());
        assert_eq!(trace.free_energy()[k], state.free_energy());
        assert_eq!(state.steps(), k + 1);
    }
    assert!(trace.belief().row(30).is_none());
}

#[test]
fn non_finite_or_misshapen_sensations_are_rejected() {
    let arm = PlanarArmCamera::default();
    let good = conflicting_scene(&arm);
    let config = EstimatorConfig {
        own_arm_vision: true,
        ..EstimatorConfig::paper()
    };
    let mut est = Estimator::new(config, arm, &Q_TRUE).unwrap();
    let before = est.state().clone();
    let cases: Vec<(Sensations, &str)> = vec![
        (
            Sensations {
                joints_rad: vec![0.1, f64::NAN, 0.2],
                ..good.clone()
            },
            "joints_rad",
        ),
        (
            Sensations {
                own_hand: Some([0.5, f64::INFINITY]),
                ..good.clone()
            },
            "own_hand",
        ),
        (
            Sensations {
                touch: f64::NAN,
                ..good.clone()
            },
            "touch",
        ),
        (
            Sensations {
                seen_touch: Some([f64::NEG_INFINITY, 0.3]),
                ..good.clone()
            },
            "seen_touch",
        ),
        (
            Sensations {
                synchrony_s: Some(f64::NAN),
                ..good.clone()
            },
            "synchrony_s",
        ),
    ];
    for (s, field) in cases {
        match est.step(&s) {
            Err(CoreError::NonFinite { what, .. }) => assert_eq!(what, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    match est.step(&Sensations {
        joints_rad: vec![0.1, 0.2],
        ..good.clone()
    }) {
        Err(CoreError::ShapeMismatch {
            what,
            expected,
            got,
        }) => {
            assert_eq!(
                (what, expected.as_str(), got.as_str()),
                ("joints_rad", "3", "2")
            );
        }
        other => panic!("{other:?}"),
    }
    assert!(
        est.run(&[good.clone(), Sensations::proprioceptive(&[0.0; 4])])
            .is_err()
    );
    // A rejected step leaves the state as it was (the failing run above took one step).
    let mut fresh = est.clone();
    fresh.reset(&Q_TRUE).unwrap();
    assert_eq!(fresh.state(), &before);
    match Estimator::new(
        EstimatorConfig::paper(),
        PlanarArmCamera::default(),
        &[0.0, 0.1],
    ) {
        Err(CoreError::ShapeMismatch {
            what: "initial_belief",
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    match Estimator::new(
        EstimatorConfig::paper(),
        PlanarArmCamera::default(),
        &[0.0, f64::NAN, 0.1],
    ) {
        Err(CoreError::NonFinite {
            what: "initial_belief",
            index: 1,
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
}

/// A forward model that becomes enormous: the belief update overflows.
#[derive(Debug)]
struct Exploding;

impl rhi_core::ForwardModel for Exploding {
    fn input_dim(&self) -> usize {
        3
    }
    fn output_dim(&self) -> usize {
        2
    }
    fn value(&self, x: &[f64], value: &mut [f64]) -> Result<(), CoreError> {
        value.copy_from_slice(&[1e200 * x[0], 0.0]);
        Ok(())
    }
    fn value_and_jacobian(
        &self,
        x: &[f64],
        value: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), CoreError> {
        self.value(x, value)?;
        jacobian.copy_from_slice(&[1e200, 0.0, 0.0, 0.0, 0.0, 0.0]);
        Ok(())
    }
}

/// A forward model that returns NaN away from the origin.
#[derive(Debug)]
struct NanAway;

impl rhi_core::ForwardModel for NanAway {
    fn input_dim(&self) -> usize {
        3
    }
    fn output_dim(&self) -> usize {
        2
    }
    fn value(&self, x: &[f64], value: &mut [f64]) -> Result<(), CoreError> {
        let v = if x[0].abs() > 0.05 { f64::NAN } else { x[0] };
        value.copy_from_slice(&[v, 0.0]);
        Ok(())
    }
    fn value_and_jacobian(
        &self,
        x: &[f64],
        value: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), CoreError> {
        self.value(x, value)?;
        jacobian.copy_from_slice(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        Ok(())
    }
}

#[test]
fn divergence_is_reported_with_its_step_and_term() {
    let config = EstimatorConfig {
        own_arm_vision: true,
        ..EstimatorConfig::paper()
    };
    let s = Sensations {
        own_hand: Some([0.5, 0.4]),
        ..Sensations::proprioceptive(&[0.0; 3])
    };
    let mut est = Estimator::new(config.clone(), Exploding, &[1e-3, 0.0, 0.0]).unwrap();
    est.step(&Sensations::proprioceptive(&[1e-3, 0.0, 0.0]))
        .unwrap();
    // g_v = 1e200·x̂_0 ≈ 1e197, so (s_v − g_v)²/2σ_v overflows at the first step that
    // sees the own hand.
    match est.run(&vec![s.clone(); 10]) {
        Err(CoreError::Diverged { step, term }) => assert_eq!((step, term), (1, "free_energy")),
        other => panic!("{other:?}"),
    }
    assert_eq!(est.state().steps(), 1);
    // From x̂ = 0 (g_v = 0) with s_v = 1e150: step 0 leaves the belief and sets
    // e_v = Δt·1e150; at step 1 the 1e200 Jacobian times e_v overflows the belief rate.
    let far_hand = Sensations {
        own_hand: Some([1e150, 0.0]),
        ..Sensations::proprioceptive(&[0.0; 3])
    };
    let config = EstimatorConfig {
        modality: Modality::VisuoTactile,
        ..config
    };
    let mut est = Estimator::new(config, Exploding, &[0.0; 3]).unwrap();
    match est.run(&vec![far_hand; 3]) {
        Err(CoreError::Diverged { step, term }) => assert_eq!((step, term), (1, "belief")),
        other => panic!("{other:?}"),
    }
    // g_v itself turns NaN once the belief leaves |x̂_0| ≤ 0.05.
    let mut est = Estimator::new(EstimatorConfig::paper(), NanAway, &[0.0; 3]).unwrap();
    let far = Sensations::proprioceptive(&[1.5, 0.0, 0.0]);
    let err = est.run(&vec![far; 100]).unwrap_err();
    let CoreError::Diverged { step, term } = err else {
        panic!("{err:?}")
    };
    assert_eq!(term, "g_v");
    assert!(est.state().belief()[0].abs() <= 0.05 && step > 0, "{step}");
}

#[test]
fn a_forward_model_of_the_wrong_shape_is_rejected() {
    let config = EstimatorConfig {
        n_joints: 2,
        sigma_x: vec![1.0; 2],
        sigma_p: vec![1.0; 2],
        ..EstimatorConfig::paper()
    };
    match Estimator::new(config, PlanarArmCamera::default(), &[0.0; 2]) {
        Err(CoreError::ShapeMismatch {
            what,
            expected,
            got,
        }) => {
            assert_eq!(what, "forward model input dimension");
            assert_eq!((expected.as_str(), got.as_str()), ("2", "3"));
        }
        other => panic!("{other:?}"),
    }
}

/// The state's g_v and its Jacobian are those of the belief the state holds (a mutation
/// returning an empty Jacobian survived every other test): checked against central
/// differences of the forward model at that belief.
#[test]
fn the_state_reports_g_v_and_its_jacobian_at_its_belief() {
    let arm = PlanarArmCamera::default();
    let mut est = Estimator::new(
        EstimatorConfig::paper(),
        PlanarArmCamera::default(),
        &offset(&Q_TRUE, 0.1),
    )
    .unwrap();
    let (o_v, _) = arm.project(&offset(&Q_TRUE, 0.05));
    let state = est.step(&touched(o_v, 0.05)).unwrap();
    let x = state.belief().to_vec();
    let g = arm.g_v(&x);
    assert_close_rel(state.g_v(), &g, 1e-12, "g_v at the belief");
    let jac = state.g_v_jacobian();
    assert_eq!(jac.len(), 2 * x.len());
    for o in 0..2 {
        let fd = central_gradient(|q| arm.g_v(q)[o], &x, 1e-6);
        assert_close_rel(
            &jac[o * x.len()..(o + 1) * x.len()],
            &fd,
            1e-7,
            "g_v Jacobian row",
        );
    }
}

/// The estimator reports the configuration it was built with and the modality in use:
/// `config.modality` at first, then whatever `set_modality` switched to (the protocol's
/// phases read it).
#[test]
fn the_estimator_reports_its_configuration_and_modality() {
    let config = EstimatorConfig {
        modality: Modality::Proprioception,
        b1: 7.5,
        lambda: 0.4,
        ..EstimatorConfig::paper()
    };
    let mut est = Estimator::new(config.clone(), PlanarArmCamera::default(), &Q_TRUE).unwrap();
    assert_eq!(est.config(), &config);
    assert_eq!(est.modality(), Modality::Proprioception);
    est.set_modality(Modality::VisuoTactile);
    assert_eq!(est.modality(), Modality::VisuoTactile);
    assert_eq!(est.config().modality, Modality::Proprioception);
}

/// The parameter registry against the configuration's own serialisation: each name is
/// its serde name and a key of `EstimatorConfig`'s JSON, `set` writes every component of
/// that key and `get` reads it back from the first; the names round-trip, unknown names
/// are `None`, the list joins them; the units name their dimension; the search bounds
/// are positive intervals holding the presets' values, the variances' below the explicit
/// Euler limit dt·σ < 2 at Δt = 0.05 s (SPEC.md §1).
#[test]
fn the_parameter_registry_matches_the_configurations_fields() {
    use rhi_core::fe::Param;
    let names: Vec<&str> = Param::ALL.iter().map(|p| p.name()).collect();
    assert_eq!(Param::names(), names.join(", "));
    assert_eq!(Param::from_name("no_such_parameter"), None);
    for (k, p) in Param::ALL.into_iter().enumerate() {
        let name = p.name();
        assert_eq!(serde_json::to_value(p).unwrap(), serde_json::json!(name));
        assert_eq!(Param::from_name(name), Some(p));
        assert_eq!(p.to_string(), name);
        let mut config = EstimatorConfig::paper();
        let value = 0.125 + k as f64;
        p.set(&mut config, value);
        let json = serde_json::to_value(&config).unwrap();
        let field = &json[name];
        match field {
            serde_json::Value::Array(values) => {
                assert!(!values.is_empty(), "{name}");
                for v in values {
                    assert_eq!(v.as_f64(), Some(value), "{name}: {field}");
                }
            }
            v => assert_eq!(v.as_f64(), Some(value), "{name}: {field}"),
        }
        assert_eq!(p.get(&config), value, "{name}");
        // Only that field changed.
        let before = serde_json::to_value(EstimatorConfig::paper()).unwrap();
        for (key, v) in before.as_object().unwrap() {
            if key != name {
                assert_eq!(&json[key], v, "{name} changed {key}");
            }
        }
        let (low, high) = p.bounds();
        assert!(low > 0.0 && low < high, "{name}: ({low}, {high})");
        for preset in [EstimatorConfig::paper(), EstimatorConfig::default()] {
            let v = p.get(&preset);
            assert!(
                (low..=high).contains(&v),
                "{name} = {v} outside ({low}, {high})"
            );
        }
        let unit = p.unit();
        let expected = match name {
            "a1" | "a2" => "1",
            "b1" | "sigma_v" => "image unit",
            "b2" => "s²",
            "lambda" => "1/s",
            "sigma_x" | "sigma_p" => "rad²",
            _ => "σ_vt",
        };
        assert!(unit.contains(expected), "{name}: {unit}");
        if name.starts_with("sigma") {
            assert!(0.05 * high < 2.0, "{name}: {high}");
        }
    }
}

/// Sensations of a settle phase: proprioception at the true angles, the fake arm seen at
/// `o_v` but not stroked (s_t = 0).
fn untouched(o_v: [f64; 2]) -> Sensations {
    Sensations {
        touch: 0.0,
        ..touched(o_v, 0.0)
    }
}

#[test]
fn an_estimator_reconfigured_before_vision_continues_as_one_built_with_that_configuration() {
    // Settle steps in proprioception only, without a touch, read none of vision's
    // parameters: carried over to another σ_v, σ_vt, a1, b1, a2, b2 and own-arm vision,
    // the estimator's next steps (with vision and touch) are those of an estimator built
    // with them from the start, bit for bit, on both readings.
    let arm = PlanarArmCamera::default();
    let o_v = arm.g_v(&offset(&Q_TRUE, 0.05));
    let start = offset(&Q_TRUE, 0.1);
    for reading in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        let first = EstimatorConfig {
            visuo_tactile: reading,
            ..EstimatorConfig::paper()
        };
        let later = EstimatorConfig {
            sigma_v: [0.5, 0.7],
            sigma_vt: [1.5, 0.9],
            a1: 0.6,
            b1: 40.0,
            a2: 0.8,
            b2: 9.0,
            own_arm_vision: true,
            ..first.clone()
        };
        let mut settled = Estimator::new(first.clone(), arm.clone(), &start).unwrap();
        let mut fresh = Estimator::new(later.clone(), arm.clone(), &start).unwrap();
        for est in [&mut settled, &mut fresh] {
            est.set_modality(Modality::Proprioception);
            est.equilibrate_error_units(&untouched(o_v)).unwrap();
            for _ in 0..30 {
                est.step(&untouched(o_v)).unwrap();
            }
        }
        let mut resumed = settled.reconfigured(later.clone()).unwrap();
        assert_eq!(resumed.config(), &later);
        assert_eq!(resumed.modality(), Modality::Proprioception);
        assert_eq!(resumed.state().steps(), 30);
        let seen = Sensations {
            own_hand: Some(arm.g_v(&Q_TRUE)),
            ..touched(o_v, 0.02)
        };
        for est in [&mut resumed, &mut fresh] {
            est.set_modality(Modality::Both);
            for _ in 0..40 {
                est.step(&seen).unwrap();
            }
        }
        assert_eq!(resumed.state(), fresh.state(), "{reading:?}");
        // Vision's parameters moved the estimate: the comparison can fail.
        assert_ne!(settled.state().belief(), fresh.state().belief());
    }
}

#[test]
fn an_estimator_that_has_read_vision_or_differs_elsewhere_is_not_reconfigured() {
    let arm = PlanarArmCamera::default();
    let o_v = arm.g_v(&Q_TRUE);
    let config = EstimatorConfig::paper();
    let other_b1 = EstimatorConfig {
        b1: 50.0,
        ..config.clone()
    };
    let inconsistent = |r: Result<Estimator<PlanarArmCamera>, CoreError>| {
        matches!(
            r,
            Err(CoreError::Inconsistent {
                what: "Estimator::reconfigured",
                ..
            })
        )
    };
    let settled = |modality: Modality, s: &Sensations| {
        let mut est = Estimator::new(config.clone(), arm.clone(), &Q_TRUE).unwrap();
        est.set_modality(modality);
        est.step(s).unwrap();
        est
    };
    // A step with vision (even untouched), or a seen, synchronous touch in proprioception.
    assert!(inconsistent(
        settled(Modality::Both, &untouched(o_v)).reconfigured(other_b1.clone())
    ));
    let touch = touched(o_v, 0.0);
    assert!(inconsistent(
        settled(Modality::Proprioception, &touch).reconfigured(other_b1.clone())
    ));
    // A parameter the settle phase reads.
    let proprio = settled(Modality::Proprioception, &untouched(o_v));
    for changed in [
        EstimatorConfig {
            lambda: 0.5,
            ..config.clone()
        },
        EstimatorConfig {
            sigma_p: vec![2.0; 3],
            ..config.clone()
        },
        EstimatorConfig {
            visuo_tactile: VisuoTactile::GatedFusion,
            ..config.clone()
        },
    ] {
        assert!(inconsistent(proprio.reconfigured(changed)));
    }
    // An invalid configuration is the validation's error.
    let invalid = EstimatorConfig {
        b1: -1.0,
        ..config.clone()
    };
    assert!(matches!(
        proprio.reconfigured(invalid),
        Err(CoreError::InvalidParameter { .. })
    ));
    // A reset forgets what was read.
    let mut est = settled(Modality::Both, &untouched(o_v));
    est.reset(&Q_TRUE).unwrap();
    assert!(est.reconfigured(other_b1).is_ok());
}
