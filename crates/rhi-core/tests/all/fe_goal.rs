//! Reaching's goal (SPEC.md "Reaching") against independent truths: the pseudo-inverse's
//! defining properties (g_v'·f = ρ·(o* − g_v), f in the row space of g_v'), the belief
//! reaching the image goal under the real estimator, `step_driven` with no drive being
//! `step`, and typed errors naming the field.

#![allow(clippy::needless_range_loop)]

use crate::fe_support;

use fe_support::{PlanarArmCamera, Q_TRUE};
use rhi_core::CoreError;
use rhi_core::fe::{Estimator, EstimatorConfig, Goal, GoalTarget, Modality, Sensations};

fn sensations() -> Sensations {
    Sensations {
        joints_rad: Q_TRUE.to_vec(),
        own_hand: None,
        touch: 0.0,
        seen_touch: None,
        synchrony_s: None,
    }
}

#[test]
fn the_image_drive_is_the_minimum_norm_solution_of_the_image_error() {
    let config = EstimatorConfig::default();
    let model = PlanarArmCamera::default();
    let estimator = Estimator::new(config.clone(), model.clone(), &[0.4, 0.8, 0.45]).unwrap();
    let state = estimator.state();
    let g = state.g_v();
    let target = [g[0] + 0.03, g[1] - 0.02];
    let rho = 1.5;
    let goal = Goal::new(GoalTarget::Image(target), rho, &config).unwrap();
    let mut f = [0.0; 3];
    goal.drive(state, &mut f).unwrap();
    // The Jacobian from the model itself (not from the estimator's state).
    let (_, jac) = model.project(state.belief());
    for o in 0..2 {
        let jf: f64 = (0..3).map(|d| jac[o * 3 + d] * f[d]).sum();
        let want = rho * (target[o] - g[o]);
        assert!(
            (jf - want).abs() < 1e-10 * want.abs().max(1e-3),
            "row {o}: {jf} vs {want}"
        );
    }
    // Minimum norm: f has no component along the null space of g_v' (for 3 joints, the
    // cross product of its two rows).
    let (r0, r1) = (&jac[0..3], &jac[3..6]);
    let null = [
        r0[1] * r1[2] - r0[2] * r1[1],
        r0[2] * r1[0] - r0[0] * r1[2],
        r0[0] * r1[1] - r0[1] * r1[0],
    ];
    let dot: f64 = (0..3).map(|d| null[d] * f[d]).sum();
    let scale = f.iter().map(|v| v * v).sum::<f64>().sqrt()
        * null.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(dot.abs() < 1e-10 * scale, "f·n = {dot}");
}

#[test]
fn the_joint_drive_is_proportional_to_the_joint_error() {
    let config = EstimatorConfig::default();
    let estimator = Estimator::new(
        config.clone(),
        PlanarArmCamera::default(),
        &[0.4, 0.8, 0.45],
    )
    .unwrap();
    let goal = Goal::new(GoalTarget::Joints(vec![0.5, 0.6, 0.7]), 2.0, &config).unwrap();
    let mut f = [0.0; 3];
    goal.drive(estimator.state(), &mut f).unwrap();
    for (d, want) in [2.0 * 0.1, 2.0 * -0.2, 2.0 * 0.25].iter().enumerate() {
        assert!((f[d] - want).abs() < 1e-12, "{f:?}");
    }
    // The goal keeps what it was built with, and refuses a drive of the wrong length.
    assert_eq!(goal.gain(), 2.0);
    assert_eq!(goal.target(), &GoalTarget::Joints(vec![0.5, 0.6, 0.7]));
    for len in [2, 4] {
        let mut out = vec![0.0; len];
        match goal.drive(estimator.state(), &mut out) {
            Err(CoreError::ShapeMismatch { what, .. }) => assert_eq!(what, "goal drive"),
            other => panic!("length {len}: {other:?}"),
        }
    }
}

/// Without proprioception or touch (only the prior and the goal), the estimator's belief
/// settles where its predicted hand is at the image goal: g_v(x̂) → o*.
#[test]
fn the_driven_belief_reaches_the_image_goal() {
    let config = EstimatorConfig::default();
    let model = PlanarArmCamera::default();
    let mut estimator = Estimator::new(config.clone(), model.clone(), &Q_TRUE).unwrap();
    estimator.set_modality(Modality::VisuoTactile);
    let g0 = model.g_v(&Q_TRUE);
    let target = [g0[0] + 0.02, g0[1] + 0.015];
    let goal = Goal::new(GoalTarget::Image(target), 1.0, &config).unwrap();
    let s = sensations();
    let mut f = [0.0; 3];
    for _ in 0..2000 {
        goal.drive(estimator.state(), &mut f).unwrap();
        estimator.step_driven(&s, &f).unwrap();
    }
    let g = model.g_v(estimator.state().belief());
    let error = (g[0] - target[0]).hypot(g[1] - target[1]);
    assert!(
        error < 1e-4,
        "image error {error} after 100 s (start 0.025)"
    );
}

#[test]
fn a_zero_drive_is_the_undriven_step() {
    let config = EstimatorConfig::default();
    let start = [0.5, 0.9, 0.3];
    let mut plain = Estimator::new(config.clone(), PlanarArmCamera::default(), &start).unwrap();
    let mut driven = Estimator::new(config, PlanarArmCamera::default(), &start).unwrap();
    let s = sensations();
    for _ in 0..100 {
        plain.step(&s).unwrap();
        driven.step_driven(&s, &[0.0; 3]).unwrap();
    }
    assert_eq!(plain.state(), driven.state());
}

#[test]
fn bad_goals_and_drives_are_typed_errors_naming_the_field() {
    let config = EstimatorConfig::default();
    let image = || GoalTarget::Image([0.5, 0.4]);
    for gain in [-1.0, f64::NAN, f64::INFINITY, 1.0 / config.dt_s] {
        match Goal::new(image(), gain, &config) {
            Err(CoreError::InvalidParameter { name, .. }) => assert_eq!(name, "goal.gain"),
            other => panic!("gain {gain}: {other:?}"),
        }
    }
    match Goal::new(GoalTarget::Joints(vec![0.1, 0.2]), 1.0, &config) {
        Err(CoreError::ShapeMismatch { what, .. }) => assert_eq!(what, "goal.joints"),
        other => panic!("{other:?}"),
    }
    match Goal::new(GoalTarget::Image([0.5, f64::NAN]), 1.0, &config) {
        Err(CoreError::NonFinite { what, index, .. }) => {
            assert_eq!((what, index), ("goal.image", 1));
        }
        other => panic!("{other:?}"),
    }
    let mut estimator =
        Estimator::new(config, PlanarArmCamera::default(), &[0.5, 0.9, 0.3]).unwrap();
    let before = estimator.state().clone();
    match estimator.step_driven(&sensations(), &[0.0; 2]) {
        Err(CoreError::ShapeMismatch { what, .. }) => assert_eq!(what, "drive"),
        other => panic!("{other:?}"),
    }
    match estimator.step_driven(&sensations(), &[0.0, f64::NAN, 0.0]) {
        Err(CoreError::NonFinite { what, index, .. }) => assert_eq!((what, index), ("drive", 1)),
        other => panic!("{other:?}"),
    }
    assert_eq!(&before, estimator.state());
}
