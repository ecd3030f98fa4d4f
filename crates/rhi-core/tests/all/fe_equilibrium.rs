//! The estimator's end state under a constant stimulation against the stationary point of
//! the free energy of SPEC.md §1, found by a root finder that never runs the estimator.
//!
//! With fixed s_p, o_v, touch and δ, the dynamics of SPEC.md §1 come to rest where every
//! rate is zero: μ̇_x = λ e_x = 0 gives μ_x = x̂, and then x̂̇ = 0 is ∂F/∂x̂ = 0 with the prior
//! term gone (for gated fusion with the gate w = g_t(x̂) held, as the dynamics do not
//! differentiate it; SPEC.md note 3). The root is found by Newton's method on a
//! central-difference gradient of F as `fe_support::negative_free_energy` writes it from
//! SPEC.md; the estimator is only asked for its end state. Every σ and λ differs from 1 and
//! from each other, so a term weighted by the wrong variance, or a likelihood gradient off
//! by a factor, moves the estimator's rest point away from the root.

#![allow(clippy::needless_range_loop)]

use crate::fe_support;

use fe_support::root::newton_root;
use fe_support::{PlanarArmCamera, Q_TRUE, central_gradient, g_t, negative_free_energy};
use rhi_core::fe::{Estimator, EstimatorConfig, Modality, Sensations, VisuoTactile};

/// ∂F/∂x̂ at `x` with μ_x = x̂ (the prior term's gradient is then 0) and, for gated fusion,
/// the gate held at g_t(x).
fn gradient_at_rest(
    config: &EstimatorConfig,
    arm: &PlanarArmCamera,
    s: &Sensations,
    x: &[f64],
) -> Vec<f64> {
    let gate = g_t(config, arm.g_v(x), s);
    central_gradient(
        |y| negative_free_energy(config, arm, y, x, s, Some(gate)),
        x,
        1e-6,
    )
}

/// A root of [`gradient_at_rest`], started at the proprioceptive sensation (where the
/// dynamics start as well).
fn root(config: &EstimatorConfig, arm: &PlanarArmCamera, s: &Sensations) -> Vec<f64> {
    newton_root(
        |x| gradient_at_rest(config, arm, s, x),
        &s.joints_rad,
        1e-11,
    )
}

fn config(visuo_tactile: VisuoTactile) -> EstimatorConfig {
    EstimatorConfig {
        visuo_tactile,
        modality: Modality::Both,
        sigma_x: vec![0.8, 1.1, 1.3],
        sigma_p: vec![1.4, 0.7, 1.0],
        sigma_vt: [1.6, 0.9],
        lambda: 0.6,
        // The calibrated preset's scale of the spatial window (SPEC.md note 4): with the
        // paper's b1 = 390.6 and a1 = 1 the touch term is too stiff for Euler steps of
        // 0.05 s at this distance, and the run never comes to rest.
        a1: 0.5,
        b1: 64.0,
        // a2 ≠ 1 too (the presets hold a2 = 1, where a1·a2 and a1/a2 agree: a mutant that
        // cargo-mutants found surviving every other test).
        a2: 0.8,
        ..EstimatorConfig::paper()
    }
}

/// A synchronous stroke seen 0.03 normalised image units (19 px) from the hand, held
/// constant, with proprioception at the true angles.
fn constant_stimulation(arm: &PlanarArmCamera) -> Sensations {
    let hand = arm.g_v(&Q_TRUE);
    Sensations {
        joints_rad: Q_TRUE.to_vec(),
        own_hand: None,
        touch: 1.0,
        seen_touch: Some([hand[0] + 0.03, hand[1] - 0.01]),
        synchrony_s: Some(0.05),
    }
}

#[test]
fn constant_stimulation_comes_to_rest_at_the_root_of_the_free_energy_gradient() {
    let arm = PlanarArmCamera::default();
    let s = constant_stimulation(&arm);
    for visuo_tactile in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        let config = config(visuo_tactile);
        let want = root(&config, &arm, &s);
        // The touch matters: the root is well away from the proprioceptive sensation.
        let moved = (0..3)
            .map(|d| (want[d] - Q_TRUE[d]).abs())
            .fold(0.0, f64::max);
        assert!(moved > 5e-3, "{visuo_tactile:?}: root {want:?} next to s_p");
        // It is a minimum of −F along the rest manifold, not a saddle: −F rises around it.
        let gate = g_t(&config, arm.g_v(&want), &s);
        let f0 = negative_free_energy(&config, &arm, &want, &want, &s, Some(gate));
        for d in 0..3 {
            for h in [-1e-3, 1e-3] {
                let mut y = want.clone();
                y[d] += h;
                assert!(negative_free_energy(&config, &arm, &y, &want, &s, Some(gate)) < f0);
            }
        }

        let mut est = Estimator::new(config.clone(), arm.clone(), &Q_TRUE).unwrap();
        est.equilibrate_error_units(&s).unwrap();
        // 300 s of the same stimulation (6000 Euler steps of 0.05 s).
        let trace = est.run(&vec![s.clone(); 6000]).unwrap();
        let got = est.state().belief();
        let before = trace.belief().row(trace.len() - 2).unwrap();
        assert!(
            (0..3).all(|d| (got[d] - before[d]).abs() < 1e-12),
            "{visuo_tactile:?}: not at rest: {before:?} -> {got:?}"
        );
        for d in 0..3 {
            assert!(
                (got[d] - want[d]).abs() < 1e-7,
                "{visuo_tactile:?} joint {d}: estimator rests at {got:?}, ∂F/∂x̂ = 0 at {want:?}"
            );
            assert!(
                (est.state().prior()[d] - want[d]).abs() < 1e-7,
                "μ_x = x̂ at rest"
            );
        }
    }
}

#[test]
fn without_touch_the_rest_point_is_the_proprioceptive_sensation() {
    // The closed form: with the visuo-tactile term silent, ∂F/∂x̂ = (s_p − x̂)/σ_p = 0.
    let arm = PlanarArmCamera::default();
    let mut s = constant_stimulation(&arm);
    s.touch = 0.0;
    for visuo_tactile in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        let config = config(visuo_tactile);
        let start: Vec<f64> = Q_TRUE.iter().map(|q| q + 0.2).collect();
        let mut est = Estimator::new(config.clone(), arm.clone(), &start).unwrap();
        est.run(&vec![s.clone(); 6000]).unwrap();
        let got = est.state().belief();
        let want = root(&config, &arm, &s);
        for d in 0..3 {
            assert!((want[d] - Q_TRUE[d]).abs() < 1e-9, "root {want:?}");
            assert!(
                (got[d] - Q_TRUE[d]).abs() < 1e-9,
                "{visuo_tactile:?}: {got:?}"
            );
        }
    }
}
