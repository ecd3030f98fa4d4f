//! The rubber hand's latent r̂ (SPEC.md §1, "The rubber hand's estimate"), an extension of
//! the paper: every update against finite differences of the free energy it descends,
//! written here from SPEC.md (the paper's F with r̂ in place of o_v in the visuo-tactile
//! term, plus −(r̂ − μ_r)²/2σ_r − (o_v − r̂)²/2σ_o); off is the paper's model; the coupling
//! moves both estimates toward each other only under a synchronous touch; validation.

// Index loops over joints read like the equations they check.
#![allow(clippy::needless_range_loop)]

use crate::fe_support;

use fe_support::{
    PlanarArmCamera, Q_TRUE, assert_close_rel, central_gradient, g_t, negative_free_energy,
};
use rhi_core::CoreError;
use rhi_core::fe::{
    Estimator, EstimatorConfig, Modality, RubberHandConfig, Sensations, SlowLevel, VisuoTactile,
};

fn offset(q: &[f64], by: f64) -> Vec<f64> {
    q.iter().map(|v| v + by).collect()
}

/// A synchronous touch seen at `o_v`, with proprioception at the truth.
fn touch_at(o_v: [f64; 2], synchrony_s: f64) -> Sensations {
    Sensations {
        touch: 1.0,
        seen_touch: Some(o_v),
        synchrony_s: Some(synchrony_s),
        ..Sensations::proprioceptive(&Q_TRUE)
    }
}

/// Values away from the defaults and from 1, so that a wrong factor shows.
fn rubber_config(visuo_tactile: VisuoTactile) -> EstimatorConfig {
    EstimatorConfig {
        visuo_tactile,
        sigma_x: vec![0.8, 1.0, 1.2],
        sigma_p: vec![1.0, 1.3, 0.9],
        sigma_vt: [1.5, 2.5],
        // A wider window than the paper's, so that the coupling is strong.
        b1: 100.0,
        rubber_hand: Some(RubberHandConfig {
            sigma_r: 0.7,
            sigma_o: 1.6,
        }),
        ..EstimatorConfig::paper()
    }
}

/// F of SPEC.md §1 with the rubber hand's latent: the paper's F (fe_support) with r̂ as the
/// seen location of the visuo-tactile term, minus r̂'s prior and o_v terms; `rubber` is
/// (r̂, μ_r). For gated fusion the gate is held at `gate`.
fn rubber_free_energy(
    config: &EstimatorConfig,
    arm: &PlanarArmCamera,
    belief: &[f64],
    prior: &[f64],
    rubber: (&[f64], [f64; 2]),
    s: &Sensations,
    gate: Option<f64>,
) -> f64 {
    let (r, mu_r) = rubber;
    let rc = config.rubber_hand.unwrap();
    let o_v = s.seen_touch.unwrap();
    let coupled = Sensations {
        seen_touch: Some([r[0], r[1]]),
        ..s.clone()
    };
    let mut f = negative_free_energy(config, arm, belief, prior, &coupled, gate);
    for o in 0..2 {
        f -= (r[o] - mu_r[o]).powi(2) / (2.0 * rc.sigma_r);
        f -= (o_v[o] - r[o]).powi(2) / (2.0 * rc.sigma_o);
    }
    f
}

/// At the error units' equilibrium every update is the gradient of F: x̂̇ = ∂F/∂x̂,
/// μ̇_x = λ ∂F/∂μ_x and r̂̇ = ∂F/∂r̂; the reported −F is SPEC.md's; ė_r = ė_o = 0 there.
/// At Δt = 2 ms, where one explicit Euler step resolves this coupling (Δt·ρ ≈ 0.1, ρ the
/// bound on its Jacobian's spectral radius), so the step is the explicit one; at the
/// paper's Δt it is stiff and stepped semi-implicitly (`fe_rubber_hand_stiff.rs`).
#[test]
fn rubber_hand_updates_are_the_free_energy_gradient_at_equilibrium() {
    let arm = PlanarArmCamera::default();
    let hand = arm.g_v(&Q_TRUE);
    for visuo_tactile in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        let config = EstimatorConfig {
            dt_s: 0.002,
            ..rubber_config(visuo_tactile)
        };
        let rc = config.rubber_hand.unwrap();
        let belief = [Q_TRUE[0] + 0.01, Q_TRUE[1] - 0.015, Q_TRUE[2] + 0.02];
        let mut est = Estimator::new(config.clone(), arm.clone(), &belief).unwrap();
        // The prior μ_r is the first o_v; the touch then pulls r̂ away from it (1 s).
        let first = [hand[0] + 0.03, hand[1] + 0.01];
        est.run(&vec![touch_at(first, 0.05); 500]).unwrap();
        let r = *est.state().rubber_hand().unwrap();
        assert_eq!(r.prior, first, "μ_r is the first o_v");
        let moved =
            ((r.estimate[0] - first[0]).powi(2) + (r.estimate[1] - first[1]).powi(2)).sqrt();
        assert!(moved > 1e-4, "{visuo_tactile:?}: r̂ moved {moved}");
        // Now o_v elsewhere again, so that prior, o_v and r̂ all differ.
        let s = touch_at([hand[0] + 0.025, hand[1] + 0.018], 0.04);
        let o_v = s.seen_touch.unwrap();
        let x0 = est.state().belief().to_vec();
        let mu0 = est.state().prior().to_vec();
        let fe0 = est.equilibrate_error_units(&s).unwrap().free_energy();
        let r0 = *est.state().rubber_hand().unwrap();
        let rv0 = r0.estimate.to_vec();
        for o in 0..2 {
            let e_r = (r0.estimate[o] - r0.prior[o]) / rc.sigma_r;
            let e_o = (o_v[o] - r0.estimate[o]) / rc.sigma_o;
            assert!((r0.e_r[o] - e_r).abs() < 1e-15, "e_r {o}");
            assert!((r0.e_o[o] - e_o).abs() < 1e-15, "e_o {o}");
        }
        let gate = g_t(
            &config,
            arm.g_v(&x0),
            &Sensations {
                seen_touch: Some(r0.estimate),
                ..s.clone()
            },
        );
        assert!(gate > 0.1, "g_t = {gate}");
        let gate = (visuo_tactile == VisuoTactile::GatedFusion).then_some(gate);
        let f = |x: &[f64], mu: &[f64], rv: &[f64]| {
            rubber_free_energy(&config, &arm, x, mu, (rv, r0.prior), &s, gate)
        };
        let expected = -f(&x0, &mu0, &rv0);
        assert!(
            (fe0 - expected).abs() <= 1e-12 * expected,
            "{visuo_tactile:?}: −F {fe0} vs {expected}"
        );
        let state = est.step(&s).unwrap();
        let dt = config.dt_s;
        let rate = |after: &[f64], before: &[f64]| -> Vec<f64> {
            after
                .iter()
                .zip(before)
                .map(|(a, b)| (a - b) / dt)
                .collect()
        };
        let gx = central_gradient(|x| f(x, &mu0, &rv0), &x0, 1e-6);
        let gmu: Vec<f64> = central_gradient(|mu| f(&x0, mu, &rv0), &mu0, 1e-6)
            .iter()
            .map(|g| config.lambda * g)
            .collect();
        let gr = central_gradient(|rv| f(&x0, &mu0, rv), &rv0, 1e-7);
        let r1 = *state.rubber_hand().unwrap();
        let what = format!("{visuo_tactile:?}");
        assert_close_rel(&rate(state.belief(), &x0), &gx, 1e-6, &format!("{what} x̂"));
        assert_close_rel(&rate(state.prior(), &mu0), &gmu, 1e-6, &format!("{what} μ"));
        assert_close_rel(&rate(&r1.estimate, &rv0), &gr, 1e-6, &format!("{what} r̂"));
        assert_eq!(r1.prior, r0.prior, "μ_r is fixed");
        for o in 0..2 {
            assert!(
                (r1.e_r[o] - r0.e_r[o]).abs() < 1e-12,
                "{what}: e_r {o} moved"
            );
            assert!(
                (r1.e_o[o] - r0.e_o[o]).abs() < 1e-12,
                "{what}: e_o {o} moved"
            );
        }
    }
}

/// Without vision (proprioception only: no o_v term, no visuo-tactile term) r̂'s only force
/// is its prior, r̂̇ = −e_r, and e_o is 0: r̂ relaxes to μ_r, from wherever the touch left it.
#[test]
fn without_vision_the_rubber_hand_relaxes_to_its_prior() {
    let arm = PlanarArmCamera::default();
    let hand = arm.g_v(&Q_TRUE);
    let config = rubber_config(VisuoTactile::Likelihood);
    let rc = config.rubber_hand.unwrap();
    let mut est = Estimator::new(config.clone(), arm.clone(), &Q_TRUE).unwrap();
    let o_v = [hand[0] + 0.03, hand[1]];
    est.run(&vec![touch_at(o_v, 0.02); 40]).unwrap();
    let r0 = *est.state().rubber_hand().unwrap();
    assert!((r0.estimate[0] - o_v[0]).abs() > 1e-4, "the touch moved r̂");
    est.set_modality(Modality::Proprioception);
    let s = touch_at(o_v, 0.02);
    let state = est.step(&s).unwrap();
    let r1 = *state.rubber_hand().unwrap();
    let dt = config.dt_s;
    for o in 0..2 {
        assert_eq!(r1.e_o[o], 0.0, "e_o without vision");
        let expected_rate = -r0.e_r[o];
        assert!(((r1.estimate[o] - r0.estimate[o]) / dt - expected_rate).abs() < 1e-12);
        let expected_e_r = r0.e_r[o] + dt * (r0.estimate[o] - r0.prior[o] - rc.sigma_r * r0.e_r[o]);
        assert!((r1.e_r[o] - expected_e_r).abs() < 1e-15);
    }
    // 30 s later r̂ is back at μ_r.
    let trace = est.run(&vec![s; 600]).unwrap();
    let last = trace.rubber_hand().last().unwrap();
    for o in 0..2 {
        assert!(
            (last[o] - r0.prior[o]).abs() < 1e-6,
            "r̂ {o}: {last:?} vs {:?}",
            r0.prior
        );
    }
}

/// Synchronous touch: r̂ moves toward the predicted own hand g_v(x̂) and g_v(x̂) toward r̂,
/// so the two estimates end closer than o_v and the true hand are. Asynchronous (δ = 0.8 s,
/// h_t = e^−16): neither moves beyond 1e-6 (image units; about 0.001 px).
#[test]
fn synchronous_touch_draws_both_estimates_together_and_asynchronous_does_not() {
    let arm = PlanarArmCamera::default();
    let hand = arm.g_v(&Q_TRUE);
    let o_v = [hand[0] + 0.04, hand[1] + 0.01];
    let gap0 = ((o_v[0] - hand[0]).powi(2) + (o_v[1] - hand[1]).powi(2)).sqrt();
    for visuo_tactile in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        let config = EstimatorConfig {
            visuo_tactile,
            a1: if visuo_tactile == VisuoTactile::GatedFusion {
                20.0
            } else {
                1.0
            },
            b1: 200.0,
            rubber_hand: Some(RubberHandConfig::default()),
            ..EstimatorConfig::paper()
        };
        for (delta, synchronous) in [(0.02, true), (0.8, false)] {
            let mut est = Estimator::new(config.clone(), arm.clone(), &Q_TRUE).unwrap();
            let trace = est.run(&vec![touch_at(o_v, delta); 100]).unwrap();
            let r = trace.rubber_hand().last().unwrap();
            let gv = trace.g_v().last().unwrap();
            let gap = ((r[0] - gv[0]).powi(2) + (r[1] - gv[1]).powi(2)).sqrt();
            let rubber_moved = ((r[0] - o_v[0]).powi(2) + (r[1] - o_v[1]).powi(2)).sqrt();
            let own_moved = ((gv[0] - hand[0]).powi(2) + (gv[1] - hand[1]).powi(2)).sqrt();
            // Toward each other: r̂ − o_v along g_v − o_v, g_v − hand along o_v − hand.
            let toward_own =
                (r[0] - o_v[0]) * (hand[0] - o_v[0]) + (r[1] - o_v[1]) * (hand[1] - o_v[1]);
            let toward_rubber =
                (gv[0] - hand[0]) * (o_v[0] - hand[0]) + (gv[1] - hand[1]) * (o_v[1] - hand[1]);
            let what = format!("{visuo_tactile:?} δ = {delta}");
            if synchronous {
                assert!(gap < 0.95 * gap0, "{what}: gap {gap} vs {gap0}");
                assert!(rubber_moved > 1e-3 && toward_own > 0.0, "{what}: r̂ {r:?}");
                assert!(
                    own_moved > 1e-3 && toward_rubber > 0.0,
                    "{what}: g_v {gv:?}"
                );
            } else {
                assert!(rubber_moved < 1e-6, "{what}: r̂ moved {rubber_moved}");
                assert!(own_moved < 1e-6, "{what}: g_v moved {own_moved}");
            }
        }
    }
}

/// Off (`None`, the default of every preset) the trace records no r̂ and the state has
/// none; on, but without any o_v, the latent never starts and every recorded quantity is
/// bit for bit that of the estimator without it.
#[test]
fn off_or_never_seen_is_the_paper_model() {
    for config in [EstimatorConfig::paper(), EstimatorConfig::default()] {
        assert!(config.rubber_hand.is_none());
    }
    let arm = PlanarArmCamera::default();
    let blind_touch = Sensations {
        touch: 1.0,
        synchrony_s: Some(0.02),
        ..Sensations::proprioceptive(&Q_TRUE)
    };
    let mut series = vec![Sensations::proprioceptive(&Q_TRUE); 60];
    series.extend(vec![blind_touch; 60]);
    for visuo_tactile in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        for slow in [None, Some(SlowLevel::default())] {
            let off = EstimatorConfig {
                visuo_tactile,
                slow: slow.clone(),
                ..EstimatorConfig::paper()
            };
            let on = EstimatorConfig {
                rubber_hand: Some(RubberHandConfig::default()),
                ..off.clone()
            };
            let start = offset(&Q_TRUE, 0.2);
            let mut a = Estimator::new(off, arm.clone(), &start).unwrap();
            let mut b = Estimator::new(on, arm.clone(), &start).unwrap();
            a.equilibrate_error_units(&series[0]).unwrap();
            b.equilibrate_error_units(&series[0]).unwrap();
            let ta = a.run(&series).unwrap();
            let tb = b.run(&series).unwrap();
            assert!(ta.rubber_hand().is_empty());
            assert!(a.state().rubber_hand().is_none());
            assert!(
                b.state().rubber_hand().is_none(),
                "never seen: never started"
            );
            assert_eq!(tb.rubber_hand().len(), series.len());
            assert!(tb.rubber_hand().as_slice().iter().all(|v| v.is_nan()));
            for (x, y) in [
                (ta.belief(), tb.belief()),
                (ta.prior(), tb.prior()),
                (ta.e_x(), tb.e_x()),
                (ta.e_p(), tb.e_p()),
                (ta.e_vt(), tb.e_vt()),
                (ta.proprioceptive_offset(), tb.proprioceptive_offset()),
                (ta.g_v(), tb.g_v()),
            ] {
                assert_eq!(x.as_slice(), y.as_slice(), "{visuo_tactile:?}");
            }
            assert_eq!(ta.g_t(), tb.g_t());
            assert_eq!(ta.free_energy(), tb.free_energy());
        }
    }
}

/// A failing step leaves the state unchanged, the latent's start included.
#[test]
fn a_failing_step_does_not_start_the_latent() {
    let arm = PlanarArmCamera::default();
    let config = rubber_config(VisuoTactile::Likelihood);
    let mut est = Estimator::new(config, arm.clone(), &Q_TRUE).unwrap();
    let bad = Sensations {
        joints_rad: vec![0.0; 2],
        seen_touch: Some(arm.g_v(&Q_TRUE)),
        ..Sensations::proprioceptive(&Q_TRUE)
    };
    assert!(est.step(&bad).is_err());
    assert!(est.state().rubber_hand().is_none());
}

#[test]
fn bad_variances_are_typed_errors_naming_the_key() {
    let with = |sigma_r: f64, sigma_o: f64| EstimatorConfig {
        rubber_hand: Some(RubberHandConfig { sigma_r, sigma_o }),
        ..EstimatorConfig::paper()
    };
    for (config, key) in [
        (with(0.0, 1.0), "rubber_hand.sigma_r"),
        (with(-1.0, 1.0), "rubber_hand.sigma_r"),
        (with(f64::NAN, 1.0), "rubber_hand.sigma_r"),
        (with(1.0, 0.0), "rubber_hand.sigma_o"),
        (with(1.0, f64::INFINITY), "rubber_hand.sigma_o"),
    ] {
        match config.validate() {
            Err(CoreError::InvalidParameter { name, .. }) => assert_eq!(name, key),
            other => panic!("{key}: {other:?}"),
        }
    }
    // Δt = 0.05 s: σ ≥ 40 makes the error unit's Euler step unstable.
    for (config, key) in [
        (with(40.0, 1.0), "rubber_hand.sigma_r"),
        (with(1.0, 45.0), "rubber_hand.sigma_o"),
    ] {
        match config.validate() {
            Err(CoreError::UnstableStep { name, .. }) => assert_eq!(name, key),
            other => panic!("{key}: {other:?}"),
        }
    }
    assert!(with(39.9, 39.9).validate().is_ok());
}
