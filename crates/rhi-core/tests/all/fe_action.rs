//! The action of active inference (SPEC.md "Action (active inference)") against
//! independent truths: the chain rule by central differences of F written out in the test,
//! the unchanged estimator bit for bit, the URDF limit, and the stability bound checked by
//! simulating the closed loop with the real estimator.

#![allow(clippy::needless_range_loop)]

use crate::fe_support;

use fe_support::{PlanarArmCamera, Q_TRUE, central_gradient, negative_free_energy};
use rhi_core::CoreError;
use rhi_core::fe::{
    Action, ActionConfig, ActionSenses, Estimator, EstimatorConfig, Modality, SecondOrderConfig,
    Sensations, VelocityBelief, VelocityTerm, loop_spectral_radius,
    loop_spectral_radius_own_precision,
};

/// A varied series: proprioception wandering around Q_TRUE, strokes on and off, a seen
/// touch, synchrony that changes.
fn series(steps: usize) -> Vec<Sensations> {
    (0..steps)
        .map(|k| {
            let t = k as f64 * 0.05;
            let touching = (k / 20) % 2 == 1;
            Sensations {
                joints_rad: (0..3)
                    .map(|d| Q_TRUE[d] + 0.01 * (t * (1.0 + d as f64)).sin())
                    .collect(),
                own_hand: None,
                touch: if touching { 1.0 } else { 0.0 },
                seen_touch: (k > 30).then_some([0.52, 0.41]),
                synchrony_s: (k > 30).then_some(0.05 * ((k / 40) as f64)),
            }
        })
        .collect()
}

#[test]
fn an_action_observing_the_estimator_changes_no_bit_of_it() {
    let config = EstimatorConfig::default();
    let start = [0.5, 0.9, 0.3];
    let mut alone = Estimator::new(config.clone(), PlanarArmCamera::default(), &start).unwrap();
    let mut observed = Estimator::new(config.clone(), PlanarArmCamera::default(), &start).unwrap();
    let mut action = Action::new(ActionConfig::default(), &config).unwrap();
    let steps = series(400);
    let trace_alone = alone.run(&steps).unwrap();
    let mut trace_observed = observed.empty_trace(steps.len());
    let mut moved = 0.0_f64;
    for s in &steps {
        let state = observed.step(s).unwrap();
        let command = action.step(state).unwrap();
        moved = moved.max(command.iter().fold(0.0, |m, v| m.max(v.abs())));
        trace_observed.push(state);
    }
    // The action did act (it is not trivially zero) ...
    assert!(moved > 1e-4, "largest command {moved}");
    // ... and every field of every step is the same, bit for bit (Debug prints f64 exactly,
    // −0 included).
    assert_eq!(alone.state(), observed.state());
    assert_eq!(format!("{trace_alone:?}"), format!("{trace_observed:?}"));
    assert_eq!(
        format!("{:?}", alone.state()),
        format!("{:?}", observed.state())
    );
}

/// ȧ = κ_a·(∂s/∂a)ᵀ ∂F/∂s, with F written out by the test (fe_support) and the sensations'
/// dependence on a under velocity control written out here: s_p(a) = s_p + Δt·a,
/// s_v(a) = s_v + Δt·J(x̂)·a (J the arm's analytic image Jacobian at the belief). The
/// gradient of F(s(a)) at a = 0 by central differences must equal ȧ/κ_a, with the error
/// units at their equilibria (where they equal −∂F/∂s).
#[test]
fn the_action_rate_is_the_chain_rule_of_the_free_energy() {
    let arm = PlanarArmCamera::default();
    for (modality, own_vision) in [
        (Modality::Both, true),
        (Modality::Both, false),
        (Modality::Proprioception, false),
        (Modality::VisuoTactile, true),
    ] {
        let config = EstimatorConfig {
            own_arm_vision: own_vision,
            modality,
            sigma_p: vec![0.7, 1.0, 1.3],
            sigma_v: [0.8, 1.4],
            ..EstimatorConfig::paper()
        };
        let belief = [0.42, 0.61, 0.58];
        let mut est = Estimator::new(config.clone(), arm.clone(), &belief).unwrap();
        let (s_v, _) = arm.project(&[0.33, 0.72, 0.47]);
        let s = Sensations {
            joints_rad: vec![0.31, 0.74, 0.49],
            own_hand: Some(s_v),
            touch: 1.0,
            seen_touch: Some([0.5, 0.4]),
            synchrony_s: Some(0.05),
        };
        let state = est.equilibrate_error_units(&s).unwrap().clone();
        let action = Action::new(ActionConfig::default(), &config).unwrap();
        let mut rate = vec![0.0; 3];
        action.rate_at(&state, &mut rate).unwrap();

        let dt = config.dt_s;
        let (_, jac) = arm.project(state.belief());
        let prior = state.prior().to_vec();
        let f_of_a = |a: &[f64]| {
            let mut s_a = s.clone();
            if modality.uses_proprioception() {
                for d in 0..3 {
                    s_a.joints_rad[d] += dt * a[d];
                }
            } else {
                // Proprioception off: its term is not in F.
                s_a.joints_rad = state.belief().to_vec();
            }
            s_a.own_hand = if own_vision && modality.uses_vision() {
                Some(std::array::from_fn(|o| {
                    s_v[o] + dt * (0..3).map(|d| jac[o * 3 + d] * a[d]).sum::<f64>()
                }))
            } else {
                None
            };
            negative_free_energy(&config, &arm, state.belief(), &prior, &s_a, None)
        };
        let fd = central_gradient(f_of_a, &[0.0; 3], 1e-4);
        let gain = action.config().gain;
        for d in 0..3 {
            let want = gain * fd[d];
            assert!(
                (rate[d] - want).abs() <= 1e-9 * want.abs().max(1e-6),
                "{modality:?} own vision {own_vision}, joint {d}: rate {} vs κ·∂F/∂a {want}",
                rate[d]
            );
        }
        assert!(rate.iter().any(|r| r.abs() > 1e-4), "{rate:?}");
    }
}

#[test]
fn the_command_is_an_euler_step_clamped_to_the_limits() {
    let config = EstimatorConfig::default();
    let mut est = Estimator::new(config.clone(), PlanarArmCamera::default(), &Q_TRUE).unwrap();
    // A large proprioceptive error: 2 rad on every joint.
    let s = Sensations::proprioceptive(&[Q_TRUE[0] + 2.0, Q_TRUE[1] - 2.0, Q_TRUE[2] + 2.0]);
    let limits = vec![0.3, 0.5, 3.0];
    let mut action = Action::new(
        ActionConfig {
            max_velocity_rad_s: limits.clone(),
            ..ActionConfig::default()
        },
        &config,
    )
    .unwrap();
    let state = est.equilibrate_error_units(&s).unwrap().clone();
    // First step from rest: a = Δt·ȧ exactly (below every limit).
    let a1 = action.step(&state).unwrap().to_vec();
    for d in 0..3 {
        let want = config.dt_s * (-2.0 * config.dt_s * state.e_p()[d]);
        assert_eq!(a1[d], want, "joint {d}");
    }
    // Held at the same state the command grows until the limit, never beyond it.
    let mut reached = [false; 3];
    for _ in 0..10_000 {
        let a = action.step(&state).unwrap();
        for d in 0..3 {
            assert!(a[d].abs() <= limits[d], "joint {d}: {}", a[d]);
            reached[d] |= a[d].abs() == limits[d];
        }
    }
    assert_eq!(reached, [true; 3]);
    action.reset();
    assert_eq!(action.command(), &[0.0; 3]);
}

#[test]
fn bad_configurations_are_typed_errors_naming_the_field() {
    let est = EstimatorConfig::default();
    let name = |c: ActionConfig| match Action::new(c, &est) {
        Err(CoreError::InvalidParameter { name, .. }) => name,
        Err(CoreError::ShapeMismatch { what, .. }) => what,
        other => panic!("{other:?}"),
    };
    for gain in [-1.0, f64::NAN, f64::INFINITY, 50.0] {
        assert_eq!(
            name(ActionConfig {
                gain,
                ..ActionConfig::default()
            }),
            "action.gain"
        );
    }
    for limits in [vec![1.0, 0.0, 1.0], vec![1.0, f64::NAN, 1.0], vec![-1.0; 3]] {
        assert_eq!(
            name(ActionConfig {
                max_velocity_rad_s: limits,
                ..ActionConfig::default()
            }),
            "action.max_velocity_rad_s"
        );
    }
    assert_eq!(
        name(ActionConfig {
            max_velocity_rad_s: vec![1.0; 2],
            ..ActionConfig::default()
        }),
        "action.max_velocity_rad_s"
    );
}

/// The estimator at Q_TRUE and an action of `gain` whose limits never clamp.
fn unclamped_loop(gain: f64, config: &EstimatorConfig) -> (Estimator<PlanarArmCamera>, Action) {
    unclamped_loop_with(gain, None, config)
}

fn unclamped_loop_with(
    gain: f64,
    sigma_p: Option<Vec<f64>>,
    config: &EstimatorConfig,
) -> (Estimator<PlanarArmCamera>, Action) {
    let est = Estimator::new(config.clone(), PlanarArmCamera::default(), &Q_TRUE).unwrap();
    let action = Action::new(
        ActionConfig {
            gain,
            max_velocity_rad_s: vec![1e6; 3],
            sigma_p,
            ..ActionConfig::default()
        },
        config,
    )
    .unwrap();
    (est, action)
}

/// The closed loop of the real estimator, the action and an ideal velocity-controlled
/// joint (q ← q + Δt·a), from q 0.1 rad away from the belief; returns |q − x̂| + |a| at
/// the end, relative to its start.
fn closed_loop_growth(gain: f64, config: &EstimatorConfig, steps: usize) -> f64 {
    let start = Q_TRUE;
    let (mut est, mut action) = unclamped_loop(gain, config);
    let mut q: Vec<f64> = start.iter().map(|v| v + 0.1).collect();
    let size = |q: &[f64], x: &[f64], a: &[f64]| {
        (0..3)
            .map(|d| (q[d] - x[d]).abs() + a[d].abs())
            .sum::<f64>()
    };
    let first = size(&q, &start, &[0.0; 3]);
    for _ in 0..steps {
        let state = est.step(&Sensations::proprioceptive(&q)).unwrap();
        let a = action.step(state).unwrap();
        for d in 0..3 {
            q[d] += config.dt_s * a[d];
        }
    }
    size(&q, est.state().belief(), action.command()) / first
}

#[test]
fn the_stability_bound_is_where_the_simulated_closed_loop_turns_unstable() {
    let config = EstimatorConfig::paper();
    // The bound as validation computes it: the largest accepted gain, by bisection.
    let (mut lo, mut hi) = (1.0, 40.0);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        let ok = (0..3).all(|d| loop_spectral_radius(mid, &config, d).unwrap() < 1.0);
        if ok {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    eprintln!("largest stable gain at the paper's values: {lo:.4}");
    assert!(
        Action::new(
            ActionConfig {
                gain: 0.98 * lo,
                ..ActionConfig::default()
            },
            &config
        )
        .is_ok()
    );
    assert!(
        Action::new(
            ActionConfig {
                gain: 1.02 * lo,
                ..ActionConfig::default()
            },
            &config
        )
        .is_err()
    );
    // Independent of the matrix: simulate the real estimator with an ideal joint
    // (q ← q + Δt·a). Below the bound, with the real action, the loop decays; above it
    // (the validation refuses to build that action) the action's Euler step written out
    // by hand grows.
    let below = closed_loop_growth(0.9 * lo, &config, 30_000);
    assert!(below < 1e-2, "below the bound: growth {below}");
    let above = closed_loop_growth_by_hand(1.2 * lo, &config, 30_000);
    assert!(above > 1e2, "above the bound: growth {above}");
    // Default gain is well inside.
    assert!(ActionConfig::default().gain < 0.5 * lo);
}

/// As [`closed_loop_growth`], the action's Euler step written out by hand (the validation
/// refuses to build an `Action` with this gain).
fn closed_loop_growth_by_hand(gain: f64, config: &EstimatorConfig, steps: usize) -> f64 {
    let start = Q_TRUE;
    let dt = config.dt_s;
    let mut est = Estimator::new(config.clone(), PlanarArmCamera::default(), &start).unwrap();
    let mut q: Vec<f64> = start.iter().map(|v| v + 0.1).collect();
    let mut a = [0.0; 3];
    let size = |q: &[f64], x: &[f64], a: &[f64]| {
        (0..3)
            .map(|d| (q[d] - x[d]).abs() + a[d].abs())
            .sum::<f64>()
    };
    let first = size(&q, &start, &a);
    for _ in 0..steps {
        let state = est.step(&Sensations::proprioceptive(&q)).unwrap();
        for d in 0..3 {
            a[d] -= dt * gain * dt * state.e_p()[d];
            q[d] += dt * a[d];
        }
    }
    size(&q, est.state().belief(), &a) / first
}

/// κ_a = 0 is documented as valid ("0 leaves the command at 0"): accepted (the gain must be
/// ≥ 0, not > 0), and inert, ȧ = κ_a·(…) = 0 however large the errors: the command stays 0
/// while the estimator's error units are far from 0 (2 rad of proprioceptive error and a
/// seen own hand 0.05 image units off).
#[test]
fn a_zero_gain_is_accepted_and_inert() {
    for estimator in [EstimatorConfig::paper(), EstimatorConfig::default()] {
        let estimator = EstimatorConfig {
            own_arm_vision: true,
            ..estimator
        };
        let config = ActionConfig {
            gain: 0.0,
            ..ActionConfig::default()
        };
        config.validate(&estimator).unwrap();
        let mut action = Action::new(config, &estimator).unwrap();
        let arm = PlanarArmCamera::default();
        let hand = arm.g_v(&Q_TRUE);
        let mut est = Estimator::new(estimator, arm, &Q_TRUE).unwrap();
        let s = Sensations {
            own_hand: Some([hand[0] + 0.05, hand[1]]),
            ..Sensations::proprioceptive(&[Q_TRUE[0] + 2.0, Q_TRUE[1] - 2.0, Q_TRUE[2] + 2.0])
        };
        let state = est.equilibrate_error_units(&s).unwrap().clone();
        assert!(state.e_p().iter().all(|e| e.abs() > 1.0));
        assert!(state.e_v().iter().any(|e| e.abs() > 0.01));
        for _ in 0..100 {
            let state = est.step(&s).unwrap();
            assert_eq!(action.step(state).unwrap(), &[0.0; 3]);
            assert_eq!(action.rate(), &[0.0; 3]);
        }
    }
}

/// The decay rate per tick of the simulated loop of joint `d` (the real estimator, the real
/// action, an ideal joint q ← q + Δt·a; q 10⁻³ rad off on joint `d` only): the size of the
/// state (q − μ_x, a, x̂ − μ_x, e_x, e_p, b) of that joint over the second half of its decay
/// from 10⁻³ to 10⁻¹³, as a geometric rate. The loop is linear (proprioception only, no
/// clamp), so the rate is the spectral radius of its one-tick map whatever the matrix
/// written in the code.
fn decay_rate(gain: f64, config: &EstimatorConfig, d: usize) -> f64 {
    decay_rate_with(gain, None, config, d)
}

/// The decay rate of the simulated loop whose action reads its own raw proprioceptive
/// error with variances `sigma_p` (`None`: e_p), through `step_observed`.
fn decay_rate_with(
    gain: f64,
    sigma_p: Option<Vec<f64>>,
    config: &EstimatorConfig,
    d: usize,
) -> f64 {
    let (mut est, mut action) = unclamped_loop_with(gain, sigma_p, config);
    let mut q: Vec<f64> = Q_TRUE.to_vec();
    q[d] += 1e-3;
    let mut log_sizes = Vec::new();
    for _ in 0..40_000 {
        let state = est.step(&Sensations::proprioceptive(&q)).unwrap();
        let (mu, x) = (state.prior()[d], state.belief()[d]);
        let b = state.proprioceptive_offset().get(d).copied().unwrap_or(0.0);
        let size = [
            q[d] - mu,
            action.command()[d],
            x - mu,
            state.e_x()[d],
            state.e_p()[d],
            b,
        ]
        .iter()
        .map(|v| v * v)
        .sum::<f64>()
        .sqrt();
        let s = Sensations::proprioceptive(&q);
        let senses = ActionSenses {
            sensations: &s,
            proprioception: true,
            own_vision: false,
            velocity: None,
        };
        let a = action.step_observed(est.state(), Some(&senses)).unwrap();
        q[d] += config.dt_s * a[d];
        // Ten decades down from the start the state nears the rounding of q, x̂ and μ_x
        // (≈ 1e-16 rad): the rate is read before that.
        if size < 1e-13 {
            break;
        }
        log_sizes.push(size.ln());
    }
    let n = log_sizes.len();
    let (k1, k2) = (n / 2, n - 1);
    ((log_sizes[k2] - log_sizes[k1]) / (k2 - k1) as f64).exp()
}

/// `loop_spectral_radius` against the simulated loop's decay rate, joint by joint, for
/// configurations the stability bound's test does not use: precisions that differ per
/// joint, the default λ, and the slow level (whose coupling the matrix writes out).
#[test]
fn the_loop_spectral_radius_is_the_decay_rate_of_the_simulated_loop() {
    let varied = EstimatorConfig {
        sigma_x: vec![0.5, 1.0, 2.0],
        sigma_p: vec![2.0, 0.7, 1.3],
        lambda: 0.6,
        ..EstimatorConfig::paper()
    };
    let slow = EstimatorConfig {
        slow: Some(rhi_core::fe::SlowLevel {
            kappa: 0.8,
            sigma_b: 0.5,
        }),
        ..varied.clone()
    };
    for (name, config) in [
        ("paper", EstimatorConfig::paper()),
        ("default", EstimatorConfig::default()),
        ("varied", varied),
        ("slow level", slow),
    ] {
        for gain in [0.5, 3.0] {
            for d in 0..3 {
                let rho = loop_spectral_radius(gain, &config, d).unwrap();
                assert!(rho < 1.0, "{name}, gain {gain}, joint {d}: ρ = {rho}");
                let rate = decay_rate(gain, &config, d);
                assert!(
                    (rate - rho).abs() < 1e-3,
                    "{name}, gain {gain}, joint {d}: ρ = {rho}, simulated rate {rate}"
                );
            }
        }
    }
}

/// A joint the configuration does not have is a typed error, whichever of the joint count
/// and the precisions' lengths is short.
#[test]
fn the_loop_of_a_joint_the_configuration_lacks_is_refused() {
    let long_precisions = EstimatorConfig {
        sigma_x: vec![1.0; 4],
        sigma_p: vec![1.0; 4],
        ..EstimatorConfig::paper()
    };
    let short_sigma_x = EstimatorConfig {
        n_joints: 4,
        sigma_x: vec![1.0; 3],
        sigma_p: vec![1.0; 4],
        ..EstimatorConfig::paper()
    };
    let short_sigma_p = EstimatorConfig {
        n_joints: 4,
        sigma_x: vec![1.0; 4],
        sigma_p: vec![1.0; 3],
        ..EstimatorConfig::paper()
    };
    for config in [long_precisions, short_sigma_x, short_sigma_p] {
        let err = loop_spectral_radius(1.0, &config, 3).unwrap_err();
        assert!(matches!(err, CoreError::ShapeMismatch { .. }), "{err}");
    }
    assert!(loop_spectral_radius(1.0, &EstimatorConfig::paper(), 2).is_ok());
}

/// The action keeps the configuration it was built with (its gain and limits drive it).
#[test]
fn an_action_reports_the_configuration_it_was_built_with() {
    let config = ActionConfig {
        gain: 1.25,
        max_velocity_rad_s: vec![0.1, 0.2, 0.3],
        sigma_p: Some(vec![0.1, 0.2, 0.4]),
        sigma_v: Some([0.5, 0.25]),
        sigma_velocity: 0.3,
    };
    let action = Action::new(config.clone(), &EstimatorConfig::paper()).unwrap();
    assert_eq!(action.config(), &config);
}

/// The loop whose action reads its own raw error (s_p − x̂ − b)/σ_a: its spectral radius
/// against the simulated loop's decay rate (the real estimator, `step_observed`, an ideal
/// joint), with per-joint action variances, with and without the slow level.
#[test]
fn the_loop_with_the_actions_own_precision_decays_at_its_spectral_radius() {
    let slow = EstimatorConfig {
        slow: Some(rhi_core::fe::SlowLevel {
            kappa: 0.8,
            sigma_b: 0.5,
        }),
        ..EstimatorConfig::paper()
    };
    let sigma = vec![0.1, 0.4, 2.0];
    for (name, config) in [("paper", EstimatorConfig::paper()), ("slow level", slow)] {
        for gain in [0.5, 2.0] {
            for d in 0..3 {
                let rho = loop_spectral_radius_own_precision(gain, sigma[d], &config, d).unwrap();
                assert!(rho < 1.0, "{name}, gain {gain}, joint {d}: ρ = {rho}");
                let rate = decay_rate_with(gain, Some(sigma.clone()), &config, d);
                assert!(
                    (rate - rho).abs() < 1e-3,
                    "{name}, gain {gain}, joint {d}: ρ = {rho}, simulated rate {rate}"
                );
            }
        }
    }
    // The own precision changes the loop: e_p's radius differs.
    let e_p = loop_spectral_radius(2.0, &EstimatorConfig::paper(), 0).unwrap();
    let own = loop_spectral_radius_own_precision(2.0, 0.1, &EstimatorConfig::paper(), 0).unwrap();
    assert!((e_p - own).abs() > 1e-3, "{e_p} {own}");
}

/// ȧ with the action's own variances and a velocity term, against the formula written
/// out here: −κ·Δt·((s_p − x̂ − b)/σ_a,p + g_v'ᵀ(s_v − g_v)/σ_a,v) − κ·(ṡ − x̂′)/σ_a,ṡ; each
/// term 0 while its sense is off; refused without the sensations.
#[test]
fn the_action_with_its_own_precisions_reads_the_raw_errors() {
    let estimator = EstimatorConfig {
        own_arm_vision: true,
        ..EstimatorConfig::default()
    };
    let arm = PlanarArmCamera::default();
    let mut est = Estimator::new(estimator.clone(), arm.clone(), &[0.55, 0.85, 0.35]).unwrap();
    let s = Sensations {
        joints_rad: Q_TRUE.to_vec(),
        own_hand: Some(arm.g_v(&Q_TRUE)),
        ..Sensations::default()
    };
    for _ in 0..3 {
        est.step(&s).unwrap();
    }
    let state = est.state();
    let config = ActionConfig {
        gain: 1.5,
        sigma_p: Some(vec![0.1, 0.3, 0.7]),
        sigma_v: Some([0.2, 0.4]),
        sigma_velocity: 0.25,
        ..ActionConfig::default()
    };
    let action = Action::new(config, &estimator).unwrap();
    let (sensed, belief_rate) = ([0.02, -0.01, 0.005], [0.03, 0.01, -0.02]);
    let dt = estimator.dt_s;
    let g = state.g_v();
    let jac = state.g_v_jacobian();
    let s_v = s.own_hand.unwrap();
    for (proprio, vision, velocity) in [
        (true, true, true),
        (false, true, false),
        (true, false, true),
    ] {
        let senses = ActionSenses {
            sensations: &s,
            proprioception: proprio,
            own_vision: vision,
            velocity: velocity.then_some(VelocityTerm {
                sensed_rad_s: &sensed,
                belief_rad_s: &belief_rate,
            }),
        };
        let mut got = [0.0; 3];
        action
            .rate_observed(state, Some(&senses), &mut got)
            .unwrap();
        let sigma_p = [0.1, 0.3, 0.7];
        let sigma_v = [0.2, 0.4];
        for d in 0..3 {
            let p = if proprio {
                (s.joints_rad[d] - state.belief()[d] - state.proprioceptive_offset()[d])
                    / sigma_p[d]
            } else {
                0.0
            };
            let v: f64 = if vision {
                (0..2)
                    .map(|o| jac[o * 3 + d] * (s_v[o] - g[o]) / sigma_v[o])
                    .sum()
            } else {
                0.0
            };
            let w = if velocity {
                -1.5 * (sensed[d] - belief_rate[d]) / 0.25
            } else {
                0.0
            };
            let want = -1.5 * dt * (p + v) + w;
            assert!(
                (got[d] - want).abs() <= 1e-12 * want.abs().max(1e-3),
                "{proprio} {vision} {velocity}, joint {d}: {} vs {want}",
                got[d]
            );
        }
    }
    let mut out = [0.0; 3];
    assert!(matches!(
        action.rate_at(state, &mut out),
        Err(CoreError::ShapeMismatch {
            what: "action senses",
            ..
        })
    ));
    // Without its own variances the observed rate is the error units' one, bit for bit.
    let plain = Action::new(ActionConfig::default(), &estimator).unwrap();
    let senses = ActionSenses {
        sensations: &s,
        proprioception: true,
        own_vision: true,
        velocity: None,
    };
    let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
    plain.rate_at(state, &mut a).unwrap();
    plain.rate_observed(state, Some(&senses), &mut b).unwrap();
    assert_eq!(a, b);
}

/// The belief's velocity: one step is the Euler step of (f − x̂′)/σ_f + (ṡ − x̂′)/σ_ṡ
/// written out here, clamped at its limit; its drive is x̂′ plus e_x (the static prior
/// cancelled) or x̂′ alone with the static prior; bad values are typed errors.
#[test]
fn the_belief_velocity_steps_as_its_equation() {
    let estimator = EstimatorConfig::default();
    let config = SecondOrderConfig {
        sigma_dynamics: 0.2,
        sigma_velocity: 0.5,
        max_rate_rad_s: 0.05,
        static_prior: false,
    };
    let mut v = VelocityBelief::new(config.clone(), &estimator).unwrap();
    let f = [0.3, -0.01, 0.02];
    let sensed = [0.0, 0.01, -0.03];
    v.update(&f, &sensed).unwrap();
    let dt = estimator.dt_s;
    for d in 0..3 {
        let want = (dt * (f[d] / 0.2 + sensed[d] / 0.5)).clamp(-0.05, 0.05);
        assert!(
            (v.rate()[d] - want).abs() < 1e-15,
            "joint {d}: {} {want}",
            v.rate()[d]
        );
    }
    assert_eq!(v.rate()[0], 0.05, "clamped at the limit");
    let mut est = Estimator::new(estimator.clone(), PlanarArmCamera::default(), &Q_TRUE).unwrap();
    for _ in 0..5 {
        est.step(&Sensations::proprioceptive(&[0.6, 0.8, 0.3]))
            .unwrap();
    }
    let state = est.state();
    assert!(state.e_x().iter().any(|e| *e != 0.0));
    let rate = v.rate().to_vec();
    let drive = v.drive(state).unwrap().to_vec();
    for d in 0..3 {
        assert_eq!(drive[d], rate[d] + state.e_x()[d]);
    }
    let mut with_prior = VelocityBelief::new(
        SecondOrderConfig {
            static_prior: true,
            ..config.clone()
        },
        &estimator,
    )
    .unwrap();
    with_prior.update(&f, &sensed).unwrap();
    let rate = with_prior.rate().to_vec();
    assert_eq!(with_prior.drive(state).unwrap(), rate.as_slice());
    // Errors: lengths, non-finite values, bad variances, an overshooting step.
    assert!(matches!(
        v.update(&f[..2], &sensed),
        Err(CoreError::ShapeMismatch {
            what: "attractor",
            ..
        })
    ));
    assert!(matches!(
        v.update(&f, &[0.0, f64::NAN, 0.0]),
        Err(CoreError::NonFinite {
            what: "sensed velocity",
            index: 1,
            ..
        })
    ));
    assert_eq!(v.rate()[0], 0.05, "unchanged on error");
    for (bad, name) in [
        (
            SecondOrderConfig {
                sigma_dynamics: 0.0,
                ..config.clone()
            },
            "second_order.sigma_dynamics",
        ),
        (
            SecondOrderConfig {
                max_rate_rad_s: f64::INFINITY,
                ..config.clone()
            },
            "second_order.max_rate_rad_s",
        ),
        // Δt·(1/0.06 + 1/0.5) = 0.93 passes; 1/0.04 + 1/0.5 gives 1.35: refused.
        (
            SecondOrderConfig {
                sigma_dynamics: 0.04,
                ..config.clone()
            },
            "second_order.sigma_dynamics",
        ),
    ] {
        match VelocityBelief::new(bad, &estimator) {
            Err(CoreError::InvalidParameter { name: got, .. }) => assert_eq!(got, name),
            other => panic!("{name}: {other:?}"),
        }
    }
    assert!(
        VelocityBelief::new(
            SecondOrderConfig {
                sigma_dynamics: 0.06,
                ..config
            },
            &estimator
        )
        .is_ok()
    );
    // The action's velocity term: Δt·κ/σ_a,ṡ ≤ 1.
    let fast = ActionConfig {
        gain: 5.0,
        ..ActionConfig::default()
    };
    assert!(fast.validate(&estimator).is_ok());
    match fast.validate_velocity_term(&estimator) {
        Err(CoreError::InvalidParameter { name, .. }) => assert_eq!(name, "action.sigma_velocity"),
        other => panic!("{other:?}"),
    }
}

/// The action's own variances must be finite and positive (zero, a negative value, an
/// infinity and NaN refused, each naming its key), and the velocity term's bound
/// Δt·κ_a/σ_a,ṡ ≤ 1 is inclusive: at Δt = 0.05, σ_a,ṡ = 0.2 the gain 4 (exactly 1) and the
/// default 2 pass, 4.01 does not.
#[test]
fn the_actions_own_variances_and_the_velocity_bound_are_checked() {
    let estimator = EstimatorConfig::default();
    for (config, key) in [
        (
            ActionConfig {
                sigma_p: Some(vec![0.1, 0.0, 0.1]),
                ..ActionConfig::default()
            },
            "action.sigma_p",
        ),
        (
            ActionConfig {
                sigma_p: Some(vec![0.1, -0.5, 0.1]),
                ..ActionConfig::default()
            },
            "action.sigma_p",
        ),
        (
            ActionConfig {
                sigma_v: Some([f64::INFINITY, 1.0]),
                ..ActionConfig::default()
            },
            "action.sigma_v",
        ),
        (
            ActionConfig {
                sigma_velocity: f64::NAN,
                ..ActionConfig::default()
            },
            "action.sigma_velocity",
        ),
    ] {
        match config.validate(&estimator) {
            Err(CoreError::InvalidParameter { name, .. }) => assert_eq!(name, key),
            other => panic!("{key}: {other:?}"),
        }
    }
    assert!(matches!(
        ActionConfig {
            sigma_p: Some(vec![0.1; 2]),
            ..ActionConfig::default()
        }
        .validate(&estimator),
        Err(CoreError::ShapeMismatch {
            what: "action.sigma_p",
            ..
        })
    ));
    assert_eq!(estimator.dt_s, 0.05);
    let with_gain = |gain: f64| ActionConfig {
        gain,
        ..ActionConfig::default()
    };
    assert!(with_gain(2.0).validate_velocity_term(&estimator).is_ok());
    assert!(with_gain(4.0).validate_velocity_term(&estimator).is_ok());
    assert!(with_gain(4.01).validate_velocity_term(&estimator).is_err());
    // Either own variance alone needs the sensations.
    let est = Estimator::new(estimator.clone(), PlanarArmCamera::default(), &Q_TRUE).unwrap();
    for config in [
        ActionConfig {
            sigma_p: Some(vec![0.1; 3]),
            ..ActionConfig::default()
        },
        ActionConfig {
            sigma_v: Some([0.1; 2]),
            ..ActionConfig::default()
        },
    ] {
        let action = Action::new(config, &estimator).unwrap();
        let mut out = [0.0; 3];
        assert!(matches!(
            action.rate_at(est.state(), &mut out),
            Err(CoreError::ShapeMismatch {
                what: "action senses",
                ..
            })
        ));
    }
}

/// The second-order belief's checks at their edges: a zero σ_ṡ or limit refused naming its
/// own key; the overshoot bound Δt·(1/σ_f + 1/σ_ṡ) ≤ 1 inclusive (σ_f = σ_ṡ = 0.1 at
/// Δt = 0.05 is exactly 1 and passes, σ_ṡ = 0.09 makes 1.056 and is refused); two steps
/// from a non-zero x̂′ follow the equation; the configuration is kept; the ±5 °/s limit
/// is 5° in radians.
#[test]
fn the_second_order_checks_hold_at_their_edges() {
    let estimator = EstimatorConfig::default();
    let base = SecondOrderConfig {
        sigma_dynamics: 0.1,
        sigma_velocity: 0.1,
        max_rate_rad_s: 1.0,
        static_prior: false,
    };
    for (bad, key) in [
        (
            SecondOrderConfig {
                sigma_velocity: 0.0,
                ..base.clone()
            },
            "second_order.sigma_velocity",
        ),
        (
            SecondOrderConfig {
                max_rate_rad_s: 0.0,
                ..base.clone()
            },
            "second_order.max_rate_rad_s",
        ),
        (
            SecondOrderConfig {
                sigma_velocity: 0.09,
                ..base.clone()
            },
            "second_order.sigma_dynamics",
        ),
    ] {
        match VelocityBelief::new(bad, &estimator) {
            Err(CoreError::InvalidParameter { name, .. }) => assert_eq!(name, key),
            other => panic!("{key}: {other:?}"),
        }
    }
    let mut v = VelocityBelief::new(base.clone(), &estimator).unwrap();
    assert_eq!(v.config(), &base);
    let (f, sensed) = ([0.2, -0.1, 0.05], [0.01, 0.03, -0.02]);
    let mut want = [0.0_f64; 3];
    for _ in 0..2 {
        v.update(&f, &sensed).unwrap();
        for d in 0..3 {
            let w = want[d];
            want[d] = (w + 0.05 * ((f[d] - w) / 0.1 + (sensed[d] - w) / 0.1)).clamp(-1.0, 1.0);
            assert!(
                (v.rate()[d] - want[d]).abs() < 1e-15,
                "{d}: {} {}",
                v.rate()[d],
                want[d]
            );
        }
    }
    v.reset();
    assert_eq!(v.rate(), &[0.0; 3]);
    assert_eq!(rhi_core::fe::ICUB_CONFIG_LIMIT_RAD_S, 5.0_f64.to_radians());
}
