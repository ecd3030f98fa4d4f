//! The estimator's own stability test (SPEC.md §1, "Stability of the Euler step"), against
//! independent truths: faer's eigenvalues of the Euler maps written out here from SPEC.md's
//! equations, closed forms of the simplest loops, and the Euler recursion itself just
//! inside and just outside the bound.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
// Index loops over the state read like the equations they check.
#![allow(clippy::needless_range_loop)]

use crate::fe_support;

use fe_support::{PlanarArmCamera, Q_TRUE};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rhi_core::CoreError;
use rhi_core::faer::Mat;
use rhi_core::fe::{
    Action, ActionConfig, Estimator, EstimatorConfig, LinearLoop, Modality, RubberHandConfig,
    Sensations, SlowLevel, euler_map_spectral_radius,
};

/// The continuous dynamics A of a loop, written from SPEC.md §1 (ż = A·z + inputs).
fn dynamics(config: &EstimatorConfig, lp: LinearLoop) -> Vec<Vec<f64>> {
    match lp {
        LinearLoop::WithProprioception { joint } => {
            // (x̂, e_x, e_p, [b], [μ_x]): x̂̇ = −e_x + e_p, ė_x = x̂ − μ_x − σ_x e_x,
            // ė_p = s_p − x̂ − b − σ_p e_p, ḃ = κ(e_p − b/σ_b), μ̇_x = λ e_x. With λ = 0, μ_x
            // is a constant input, and with κ = 0, b.
            let (sx, sp, lambda) = (config.sigma_x[joint], config.sigma_p[joint], config.lambda);
            let slow = config.slow.clone().filter(|slow| slow.kappa != 0.0);
            let dim = 3 + usize::from(slow.is_some()) + usize::from(lambda != 0.0);
            let mut a = vec![vec![0.0; dim]; dim];
            let (x, ex, ep) = (0, 1, 2);
            a[x][ex] = -1.0;
            a[x][ep] = 1.0;
            a[ex][x] = 1.0;
            a[ex][ex] = -sx;
            a[ep][x] = -1.0;
            a[ep][ep] = -sp;
            let mut next = 3;
            if let Some(slow) = slow {
                let b = next;
                next += 1;
                a[ep][b] = -1.0;
                a[b][ep] = slow.kappa;
                a[b][b] = -slow.kappa / slow.sigma_b;
            }
            if lambda != 0.0 {
                let mu = next;
                a[ex][mu] = -1.0;
                a[mu][ex] = lambda;
            }
            a
        }
        LinearLoop::WithoutProprioception { joint } => {
            // w = x̂ − μ_x: ẇ = −e_x − λ e_x, ė_x = w − σ_x e_x.
            vec![
                vec![0.0, -(1.0 + config.lambda)],
                vec![1.0, -config.sigma_x[joint]],
            ]
        }
        LinearLoop::RubberHandSeen => {
            // (r̂, e_r, e_o): r̂̇ = −e_r + e_o, ė_r = r̂ − μ_r − σ_r e_r, ė_o = o_v − r̂ − σ_o e_o.
            let rc = config.rubber_hand.unwrap();
            vec![
                vec![0.0, -1.0, 1.0],
                vec![1.0, -rc.sigma_r, 0.0],
                vec![-1.0, 0.0, -rc.sigma_o],
            ]
        }
        LinearLoop::RubberHandUnseen => {
            let rc = config.rubber_hand.unwrap();
            vec![vec![0.0, -1.0], vec![1.0, -rc.sigma_r]]
        }
    }
}

/// ρ(I + Δt·A) = max |1 + Δt·s| over faer's eigenvalues s of A (computed on A rather than
/// on I + Δt·A, whose eigenvalues crowd at 1 for a small Δt and lose digits there).
fn faer_radius(config: &EstimatorConfig, lp: LinearLoop) -> f64 {
    let a = dynamics(config, lp);
    let n = a.len();
    let m = Mat::<f64>::from_fn(n, n, |i, j| a[i][j]);
    m.eigenvalues()
        .unwrap()
        .iter()
        .map(|s| (1.0 + config.dt_s * s.re).hypot(config.dt_s * s.im))
        .fold(0.0, f64::max)
}

fn loops(config: &EstimatorConfig) -> Vec<LinearLoop> {
    let mut all: Vec<LinearLoop> = (0..config.n_joints)
        .flat_map(|joint| {
            [
                LinearLoop::WithProprioception { joint },
                LinearLoop::WithoutProprioception { joint },
            ]
        })
        .collect();
    if config.rubber_hand.is_some() {
        all.extend([LinearLoop::RubberHandSeen, LinearLoop::RubberHandUnseen]);
    }
    all
}

fn log_uniform(rng: &mut ChaCha8Rng, low: f64, high: f64) -> f64 {
    (rng.random_range(low.ln()..high.ln())).exp()
}

/// Random configurations around every stability boundary: Δt from 5 ms to 0.3 s, variances
/// from 0.02 to 1.9/Δt, λ from 0 to 40, the slow level and the rubber hand's latent on or off.
fn random_config(rng: &mut ChaCha8Rng) -> EstimatorConfig {
    let dt_s = log_uniform(rng, 0.005, 0.3);
    let sigma = |rng: &mut ChaCha8Rng| log_uniform(rng, 0.02, 1.9 / dt_s);
    let sigma_x = (0..3).map(|_| sigma(rng)).collect();
    let sigma_p = (0..3).map(|_| sigma(rng)).collect();
    let lambda = if rng.random_bool(0.2) {
        0.0
    } else {
        log_uniform(rng, 0.01, 40.0)
    };
    let slow = rng.random_bool(0.5).then(|| {
        let sigma_b = log_uniform(rng, 0.5, 1000.0);
        SlowLevel {
            sigma_b,
            kappa: log_uniform(rng, 1e-3, 1.9 * sigma_b / dt_s),
        }
    });
    let rubber_hand = rng.random_bool(0.5).then(|| RubberHandConfig {
        sigma_r: sigma(rng),
        sigma_o: sigma(rng),
    });
    EstimatorConfig {
        dt_s,
        sigma_x,
        sigma_p,
        // Off every loop; kept within their own Euler bound.
        sigma_v: [1.0; 2],
        sigma_vt: [1.0; 2],
        lambda,
        slow,
        rubber_hand,
        ..EstimatorConfig::paper()
    }
}

/// The spectral radius the estimator computes from its own matrices is that of the maps
/// written out here, to 1e-9 relative, on 400 random configurations; and the configuration
/// is accepted exactly when every loop's radius is below 1 (cases within 1e-7 of 1 left
/// out).
#[test]
fn spectral_radius_is_faers_and_validation_follows_it() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut accepted, mut refused) = (0, 0);
    for _ in 0..400 {
        let config = random_config(&mut rng);
        let mut worst: f64 = 0.0;
        for lp in loops(&config) {
            let truth = faer_radius(&config, lp);
            let got = euler_map_spectral_radius(&config, lp).unwrap();
            assert!(
                (got - truth).abs() <= 1e-9 * truth,
                "{lp:?}: {got} vs faer {truth} for {config:?}"
            );
            worst = worst.max(truth);
        }
        if (worst - 1.0).abs() < 1e-7 {
            continue;
        }
        match config.validate() {
            Ok(()) => {
                assert!(worst < 1.0, "accepted with ρ = {worst}: {config:?}");
                accepted += 1;
            }
            Err(CoreError::UnstableDynamics { .. }) => {
                assert!(worst > 1.0, "refused with ρ = {worst}: {config:?}");
                refused += 1;
            }
            Err(other) => panic!("{other:?} for {config:?}"),
        }
    }
    assert!(
        accepted > 50 && refused > 50,
        "{accepted} accepted, {refused} refused"
    );
}

/// Without proprioception the loop is d/dt (x̂ − μ_x, e_x) = [[0, −(1+λ)], [1, −σ_x]]; its
/// Euler map has det = 1 − Δt·σ_x + Δt²·(1 + λ) and trace 2 − Δt·σ_x, so (Jury, with
/// Δt·σ_x < 2) it is stable iff λ < σ_x/Δt − 1.
#[test]
fn without_proprioception_the_bound_is_the_closed_form() {
    for (dt_s, sigma_x) in [(0.05, 1.0), (0.05, 2.5), (0.01, 0.3), (0.2, 1.5)] {
        let bound = sigma_x / dt_s - 1.0;
        for (factor, stable) in [(1.0 - 1e-6, true), (1.0 + 1e-6, false)] {
            let config = EstimatorConfig {
                dt_s,
                sigma_x: vec![sigma_x; 3],
                lambda: bound * factor,
                ..EstimatorConfig::paper()
            };
            let lp = LinearLoop::WithoutProprioception { joint: 1 };
            let rho = euler_map_spectral_radius(&config, lp).unwrap();
            assert_eq!(
                rho < 1.0,
                stable,
                "Δt {dt_s}, σ_x {sigma_x}, λ {}: ρ {rho}",
                config.lambda
            );
        }
    }
}

/// The unseen rubber hand: d/dt (r̂, e_r) = [[0, −1], [1, −σ_r]], det of the Euler map
/// 1 − Δt·σ_r + Δt²: stable iff σ_r > Δt. Refused below, naming `rubber_hand.sigma_r` and
/// that bound.
#[test]
fn the_unseen_rubber_hand_needs_sigma_r_above_dt() {
    let config = EstimatorConfig {
        rubber_hand: Some(RubberHandConfig {
            sigma_r: 0.03,
            sigma_o: 2.0,
        }),
        ..EstimatorConfig::paper()
    };
    match config.validate() {
        Err(CoreError::UnstableDynamics {
            name,
            value,
            bound,
            relation,
            ..
        }) => {
            assert_eq!((name, value, relation), ("rubber_hand.sigma_r", 0.03, ">"));
            assert!((bound - 0.05).abs() < 1e-6 * 0.05, "bound {bound}");
        }
        other => panic!("{other:?}"),
    }
}

fn with_lambda(lambda: f64) -> EstimatorConfig {
    EstimatorConfig {
        lambda,
        ..EstimatorConfig::paper()
    }
}

/// The case: λ = 25 at the paper's Δt and σ. The estimator refuses it itself,
/// naming `lambda`, its value and its bound, and the action (which checks the estimator
/// first) says the same instead of blaming its gain. faer's eigenvalues of the map put the
/// boundary where the bound says.
#[test]
fn an_unstable_lambda_is_refused_naming_the_estimators_key() {
    let config = with_lambda(25.0);
    let error = config.validate().unwrap_err();
    let CoreError::UnstableDynamics {
        name,
        value,
        bound,
        relation,
        spectral_radius,
        dt_s,
        ..
    } = error.clone()
    else {
        panic!("{error:?}");
    };
    assert_eq!((name, value, relation, dt_s), ("lambda", 25.0, "<", 0.05));
    let lp = LinearLoop::WithProprioception { joint: 0 };
    assert!((spectral_radius - faer_radius(&config, lp)).abs() < 1e-9);
    assert!(
        faer_radius(&with_lambda(bound * (1.0 - 1e-6)), lp) < 1.0,
        "bound {bound}"
    );
    assert!(
        faer_radius(&with_lambda(bound * (1.0 + 1e-6)), lp) > 1.0,
        "bound {bound}"
    );
    // With proprioception the loop is the binding one: below the 19 of the loop without.
    assert!(bound > 18.0 && bound < 19.0, "bound {bound}");
    let message = error.to_string();
    assert!(
        message.contains("`estimator.lambda` = 25") && message.contains(&format!("{bound:.6}")),
        "{message}"
    );
    // The message says which dynamics the step destabilises (the loop with proprioception)
    // and every key that loop depends on, the slow level's only when it is on.
    assert!(message.contains("Euler step of the belief"), "{message}");
    assert!(message.contains("with proprioception"), "{message}");
    let CoreError::UnstableDynamics { keys, .. } = &error else {
        unreachable!()
    };
    for key in ["dt_s", "lambda", "sigma_x", "sigma_p"] {
        assert!(keys.contains(key), "{keys}");
    }
    assert!(!keys.contains("slow"), "{keys}");
    let slow = EstimatorConfig {
        slow: Some(rhi_core::fe::SlowLevel {
            kappa: 0.5,
            sigma_b: 1.0,
        }),
        ..with_lambda(25.0)
    };
    match slow.validate() {
        Err(CoreError::UnstableDynamics { keys, .. }) => {
            for key in ["lambda", "sigma_p", "slow.kappa", "slow.sigma_b"] {
                assert!(keys.contains(key), "{keys}");
            }
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(
        Estimator::new(config.clone(), PlanarArmCamera::default(), &Q_TRUE).unwrap_err(),
        error
    );
    assert_eq!(
        ActionConfig::default().validate(&config).unwrap_err(),
        error
    );
    assert_eq!(
        Action::new(ActionConfig::default(), &config).unwrap_err(),
        error
    );
}

/// The other keys: a σ_x too small names `sigma_x` (without proprioception σ_x > Δt·(1+λ),
/// 0.1 at the paper's values); an offset learning rate κ that makes the e_p–b loop ring
/// names `slow.kappa`; a Δt too large for any single key names `dt_s`. Each bound is where
/// faer's eigenvalues cross 1.
#[test]
fn other_keys_are_named_with_their_bound() {
    let small_sigma_x = EstimatorConfig {
        sigma_x: vec![0.05; 3],
        ..EstimatorConfig::paper()
    };
    match small_sigma_x.validate() {
        Err(CoreError::UnstableDynamics {
            name,
            bound,
            relation,
            ..
        }) => {
            assert_eq!((name, relation), ("sigma_x", ">"));
            assert!((bound - 0.1).abs() < 1e-6, "bound {bound}");
        }
        other => panic!("{other:?}"),
    }

    let ringing = |kappa: f64| EstimatorConfig {
        slow: Some(SlowLevel {
            kappa,
            sigma_b: 1000.0,
        }),
        ..EstimatorConfig::paper()
    };
    let lp = LinearLoop::WithProprioception { joint: 0 };
    assert!(faer_radius(&ringing(5000.0), lp) > 1.0);
    match ringing(5000.0).validate() {
        Err(CoreError::UnstableDynamics {
            name,
            bound,
            relation,
            ..
        }) => {
            assert_eq!((name, relation), ("slow.kappa", "<"));
            assert!(faer_radius(&ringing(bound * (1.0 - 1e-6)), lp) < 1.0);
            assert!(faer_radius(&ringing(bound * (1.0 + 1e-6)), lp) > 1.0);
        }
        other => panic!("{other:?}"),
    }

    // λ = 0 (nothing to lower) and σ_x at 1 (raising it to 1/Δt does not help): only Δt.
    let coarse = |dt_s: f64| EstimatorConfig {
        dt_s,
        lambda: 0.0,
        sigma_vt: [1.0; 2],
        ..EstimatorConfig::paper()
    };
    match coarse(1.2).validate() {
        Err(CoreError::UnstableDynamics {
            name,
            value,
            bound,
            relation,
            ..
        }) => {
            assert_eq!((name, value, relation), ("dt_s", 1.2, "<"));
            let worst = |dt_s: f64| {
                let c = coarse(dt_s);
                loops(&c)
                    .into_iter()
                    .map(|lp| faer_radius(&c, lp))
                    .fold(0.0, f64::max)
            };
            assert!(worst(bound * (1.0 - 1e-6)) < 1.0, "bound {bound}");
            assert!(worst(bound * (1.0 + 1e-6)) > 1.0, "bound {bound}");
        }
        other => panic!("{other:?}"),
    }
}

/// One joint's Euler recursion of SPEC.md §1 with proprioception only (s_p held), written
/// here: the largest distance from the fixed point (x̂ = μ_x = s_p, e = 0) after `steps`
/// steps from x̂ = s_p + 0.2, relative to the start, and x̂ after each step.
fn recursion(config: &EstimatorConfig, s_p: f64, steps: usize) -> (f64, Vec<f64>) {
    let (dt, sx, sp, lambda) = (
        config.dt_s,
        config.sigma_x[0],
        config.sigma_p[0],
        config.lambda,
    );
    let (mut x, mut mu, mut ex, mut ep) = (s_p + 0.2, s_p + 0.2, 0.0, 0.0);
    let mut beliefs = Vec::with_capacity(steps);
    for _ in 0..steps {
        let x_next = x + dt * (-ex + ep);
        let mu_next = mu + dt * lambda * ex;
        let ex_next = ex + dt * (x - mu - sx * ex);
        let ep_next = ep + dt * (s_p - x - sp * ep);
        (x, mu, ex, ep) = (x_next, mu_next, ex_next, ep_next);
        beliefs.push(x);
    }
    let distance = [x - s_p, mu - s_p, ex, ep]
        .iter()
        .fold(0.0_f64, |m, v| m.max(v.abs()));
    (distance / 0.2, beliefs)
}

/// Just inside the bound (0.98·λ_max) the recursion converges, just outside (1.02·λ_max)
/// it diverges; the estimator, which accepts only the first, computes that same
/// recursion.
#[test]
fn just_inside_converges_just_outside_diverges() {
    let Err(CoreError::UnstableDynamics { bound, .. }) = with_lambda(25.0).validate() else {
        panic!("λ = 25 accepted");
    };
    let steps = 20_000;
    let (inside, beliefs) = recursion(&with_lambda(0.98 * bound), Q_TRUE[0], steps);
    let (outside, _) = recursion(&with_lambda(1.02 * bound), Q_TRUE[0], steps);
    assert!(inside < 0.1, "inside: {inside}");
    assert!(outside > 10.0, "outside: {outside}");

    let config = EstimatorConfig {
        modality: Modality::Proprioception,
        ..with_lambda(0.98 * bound)
    };
    let start: Vec<f64> = Q_TRUE.iter().map(|q| q + 0.2).collect();
    let mut est = Estimator::new(config, PlanarArmCamera::default(), &start).unwrap();
    let s = Sensations::proprioceptive(&Q_TRUE);
    for (k, expected) in beliefs.iter().enumerate() {
        let belief = est.step(&s).unwrap().belief()[0];
        assert!(
            (belief - expected).abs() < 1e-9,
            "step {k}: {belief} vs {expected}"
        );
    }
    assert!(
        Estimator::new(
            with_lambda(1.02 * bound),
            PlanarArmCamera::default(),
            &start
        )
        .is_err()
    );
}

/// A loop unstable on one joint only is reported with that joint's value and bound: σ_x
/// too small on joint 2 alone (the others as the paper's) names `sigma_x` with joint 2's
/// value, and the bound is where joint 2's loop turns stable (just above it validates,
/// just below it does not).
#[test]
fn the_unstable_joint_is_the_one_reported() {
    let mut sigma_x = EstimatorConfig::paper().sigma_x.clone();
    sigma_x[2] = 0.04;
    let config = EstimatorConfig {
        sigma_x,
        ..EstimatorConfig::paper()
    };
    match config.validate() {
        Err(CoreError::UnstableDynamics {
            name,
            value,
            bound,
            relation,
            ..
        }) => {
            assert_eq!((name, relation), ("sigma_x", ">"));
            assert_eq!(value, 0.04);
            for (scale, ok) in [(1.0 + 1e-6, true), (1.0 - 1e-6, false)] {
                let mut moved = config.clone();
                moved.sigma_x[2] = bound * scale;
                assert_eq!(moved.validate().is_ok(), ok, "σ_x[2] = {}", bound * scale);
            }
        }
        other => panic!("{other:?}"),
    }
}

/// The seen rubber hand's loop unstable by a too small σ_o (σ_r = 30, σ_o = 0.001 at the
/// paper's Δt) names `rubber_hand.sigma_o` with the bound where the loop turns stable: just
/// above it validates, just below it does not.
#[test]
fn a_too_small_sigma_o_is_named_with_its_bound() {
    let with = |sigma_o: f64| EstimatorConfig {
        rubber_hand: Some(RubberHandConfig {
            sigma_r: 30.0,
            sigma_o,
        }),
        ..EstimatorConfig::paper()
    };
    match with(0.001).validate() {
        Err(CoreError::UnstableDynamics {
            name,
            bound,
            relation,
            ..
        }) => {
            assert_eq!((name, relation), ("rubber_hand.sigma_o", ">"));
            assert!(with(bound * (1.0 + 1e-6)).validate().is_ok(), "{bound}");
            assert!(with(bound * (1.0 - 1e-6)).validate().is_err(), "{bound}");
        }
        other => panic!("{other:?}"),
    }
}
