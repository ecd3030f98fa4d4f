//! The drift invariants of SPEC.md §5 on the full simulated world (UR5 in rapier, camera,
//! skin, brushes, learned g_v), for both visuo-tactile readings of preset `calibrated`,
//! over several seeds; plus the human pattern of Table I.
//!
//! Each expectation comes from SPEC.md §5 or from the paper's human data, never from an
//! earlier run of this code.

#![allow(clippy::needless_range_loop)]

#[path = "../../crates/rhi-core/tests/all/fe_support/root.rs"]
mod root;

use rhi::core::fe::{Estimator, EstimatorConfig, Modality, Sensations, VisuoTactile};
use rhi::core::gp::GaussianProcess;
use rhi::experiment::{Condition, Lab, TrialOptions, TrialRow, sweep};
use rhi::sim::experimenter::Synchrony;
use rhi::sim::fake_arm::Side;

const SEEDS: u64 = 5;
const VARIANTS: [VisuoTactile; 2] = [VisuoTactile::Likelihood, VisuoTactile::GatedFusion];

// One lab (one learned g_v, read out at the last step) shared with the other subjects;
// each test below sets the read-out it reads.
use crate::common::{end_lab as lab, end_lab_with as lab_with};

fn condition(
    distance_cm: f64,
    modality: Modality,
    synchrony: Synchrony,
    variant: VisuoTactile,
    seed: u64,
) -> Condition {
    Condition {
        distance_cm,
        side: Side::Medial,
        modality,
        synchrony,
        variant,
        seed,
        params: Default::default(),
    }
}

/// One row per seed.
fn rows(lab: &Lab, distance_cm: f64, m: Modality, s: Synchrony, v: VisuoTactile) -> Vec<TrialRow> {
    let conditions: Vec<Condition> = (1..=SEEDS)
        .map(|seed| condition(distance_cm, m, s, v, seed))
        .collect();
    sweep(lab, &conditions, &|| {}).expect("sweep")
}

fn mean(rows: &[TrialRow]) -> f64 {
    rows.iter().map(|r| r.drift_cm).sum::<f64>() / rows.len() as f64
}

/// Mean drift over the seeds of one condition, on the shared lab.
fn mean_drift(distance_cm: f64, m: Modality, s: Synchrony, v: VisuoTactile) -> f64 {
    mean(&rows(lab(), distance_cm, m, s, v))
}

/// o_v of the fake arm of a condition, without pixel noise: its end-effector projected by
/// the world's camera, normalised image units.
fn seen_touch(c: &Condition) -> [f64; 2] {
    let world = lab().live_world(c).unwrap();
    let p = world
        .world()
        .camera()
        .project(world.view().arm().end_effector());
    assert!(p.visible.is_visible(), "{c:?}: the fake hand is not seen");
    p.normalised
}

/// g_v(x̂) and the paper's likelihood g_t = a1·exp(−b1·‖g_v(x̂) − o_v‖²)·a2·exp(−b2·δ²) of a
/// felt touch (s_t = 1), from SPEC.md §1.
fn touch_likelihood(
    config: &EstimatorConfig,
    gv: &GaussianProcess,
    x: &[f64],
    o_v: [f64; 2],
    delta_s: f64,
) -> ([f64; 2], f64) {
    let mut g = [0.0; 2];
    gv.predict(x, &mut g).unwrap();
    let d2 = (g[0] - o_v[0]).powi(2) + (g[1] - o_v[1]).powi(2);
    let g_t =
        config.a1 * (-config.b1 * d2).exp() * config.a2 * (-config.b2 * delta_s * delta_s).exp();
    (g, g_t)
}

/// F of SPEC.md §1 (the negative free energy, without its constant) of a constant
/// stimulation (proprioception s_p, a touch felt and seen at o_v, synchrony δ) for belief
/// x̂ and prior μ_x, written here from SPEC.md; for gated fusion the gate w is held at
/// `gate` (the dynamics do not differentiate it; SPEC.md note 3).
#[allow(clippy::too_many_arguments)]
fn negative_free_energy(
    config: &EstimatorConfig,
    gv: &GaussianProcess,
    x: &[f64],
    prior: &[f64],
    s_p: &[f64],
    o_v: [f64; 2],
    delta_s: f64,
    gate: Option<f64>,
) -> f64 {
    let (g, g_t) = touch_likelihood(config, gv, x, o_v, delta_s);
    let mut f = 0.0;
    for d in 0..x.len() {
        f -= (x[d] - prior[d]).powi(2) / (2.0 * config.sigma_x[d]);
        f -= (s_p[d] - x[d]).powi(2) / (2.0 * config.sigma_p[d]);
    }
    match config.visuo_tactile {
        VisuoTactile::Likelihood => f -= (1.0 - g_t).powi(2) / (2.0 * config.sigma_vt[0]),
        VisuoTactile::GatedFusion => {
            let w = gate.unwrap_or(g_t);
            for o in 0..2 {
                f -= w * (o_v[o] - g[o]).powi(2) / (2.0 * config.sigma_vt[o]);
            }
        }
    }
    f
}

/// Where a constant stimulation comes to rest by SPEC.md §1: μ_x = x̂ and ∂F/∂x̂ = 0 (for
/// gated fusion with the gate at its value there), by Newton's method on central
/// differences of [`negative_free_energy`], from s_p.
fn rest_point(config: &EstimatorConfig, s_p: &[f64], o_v: [f64; 2], delta_s: f64) -> Vec<f64> {
    let gv = lab().gp();
    let gradient = |x: &[f64]| -> Vec<f64> {
        let w = touch_likelihood(config, gv, x, o_v, delta_s).1;
        let h = 1e-6;
        (0..x.len())
            .map(|d| {
                let (mut plus, mut minus) = (x.to_vec(), x.to_vec());
                plus[d] += h;
                minus[d] -= h;
                let f =
                    |y: &[f64]| negative_free_energy(config, gv, y, x, s_p, o_v, delta_s, Some(w));
                (f(&plus) - f(&minus)) / (2.0 * h)
            })
            .collect()
    };
    // The GP's finite differences are good to about 1e-9: a residual of 1e-8 places the root
    // within 1e-8 rad (the Hessian is of order 1/σ_p).
    root::newton_root(gradient, s_p, 1e-8)
}

/// The estimator's end state after `seconds` of a constant stimulation, from rest at s_p.
fn constant_stimulation_end(
    config: &EstimatorConfig,
    s_p: &[f64],
    o_v: [f64; 2],
    delta_s: f64,
    seconds: f64,
) -> Vec<f64> {
    let s = Sensations {
        joints_rad: s_p.to_vec(),
        own_hand: None,
        touch: 1.0,
        seen_touch: Some(o_v),
        synchrony_s: Some(delta_s),
    };
    let mut est = Estimator::new(config.clone(), lab().gp().clone(), s_p).unwrap();
    est.equilibrate_error_units(&s).unwrap();
    for _ in 0..(seconds / config.dt_s).round() as usize {
        est.step(&s).unwrap();
    }
    est.state().belief().to_vec()
}

/// The drift at the rest point of a constant synchronous stimulation at distance `d`
/// (δ = `delta_s`), cm: by the independent root of ∂F/∂x̂, checked against the estimator.
fn rest_drift(v: VisuoTactile, distance_cm: f64, delta_s: f64) -> f64 {
    let c = condition(distance_cm, Modality::Both, Synchrony::Synchronous, v, 1);
    let mut config = lab().config().estimator_with(v, &c.params).unwrap();
    config.modality = Modality::Both;
    let world = lab().live_world(&c).unwrap();
    let s_p = world.world().home_x();
    let o_v = seen_touch(&c);
    let want = rest_point(&config, &s_p, o_v, delta_s);
    let got = constant_stimulation_end(&config, &s_p, o_v, delta_s, 200.0);
    let (want_cm, got_cm) = (
        world.drift_cm(&want, &s_p).unwrap(),
        world.drift_cm(&got, &s_p).unwrap(),
    );
    assert!(
        (got_cm - want_cm).abs() < 1e-4 + 1e-3 * want_cm.abs(),
        "{v:?} {distance_cm} cm δ {delta_s} s: the estimator rests at {got_cm} cm of drift, \
         ∂F/∂x̂ = 0 at {want_cm} cm ({got:?} vs {want:?})"
    );
    want_cm
}

/// SPEC.md §1 with the world's g_v and fake arm: a constant synchronous stimulation (fixed
/// s_p, o_v, touch and δ) brings the estimator to rest where ∂F/∂x̂ = 0, found by a root
/// finder on the free energy, not by the Euler loop; and that rest point drifts toward the
/// fake arm, less than the distance.
#[test]
fn constant_stimulation_rests_at_the_root_of_the_free_energy_gradient() {
    for v in VARIANTS {
        for d in [10.0, 15.0, 20.0] {
            let drift = rest_drift(v, d, 0.05);
            eprintln!(
                "{v:?} {d} cm: rest drift {drift} cm (δ = 0.05 s), {} (δ = 0)",
                rest_drift(v, d, 0.0)
            );
            assert!(
                drift > 0.0 && drift < d,
                "{v:?} {d} cm: rest drift {drift} cm"
            );
        }
    }
}

#[test]
fn invariant_1_convergence_without_touch() {
    for v in VARIANTS {
        for r in rows(lab(), 15.0, Modality::Both, Synchrony::Synchronous, v) {
            assert!(
                r.settle_error_rad < 0.01,
                "{v:?} seed {}: |x̂ − x| = {} rad after the 5 s settle phase",
                r.seed,
                r.settle_error_rad
            );
        }
    }
}

/// SPEC.md §5.2, with the bound the free energy implies: a trial's touches are brief and
/// their synchrony δ ≥ 0, so its drift stays below the rest drift of a touch held for good
/// at δ = 0 (the strongest constant pull, [`rest_drift`]), which is below the distance.
#[test]
fn invariant_2_direction_toward_the_fake_arm() {
    for v in VARIANTS {
        for d in [10.0, 15.0, 20.0] {
            let strongest = rest_drift(v, d, 0.0);
            assert!(strongest < d, "{v:?} {d} cm: rest drift {strongest} cm");
            for r in rows(lab(), d, Modality::Both, Synchrony::Synchronous, v) {
                assert!(
                    r.drift_cm > 0.0 && r.drift_cm < strongest,
                    "{v:?} {d} cm seed {}: drift {} cm (rest drift of a constant touch at \
                     δ = 0: {strongest} cm)",
                    r.seed,
                    r.drift_cm
                );
            }
        }
    }
}

#[test]
fn invariant_3_asynchrony_removes_the_drift() {
    for v in VARIANTS {
        let sync = mean_drift(15.0, Modality::Both, Synchrony::Synchronous, v);
        let asynchronous = mean_drift(15.0, Modality::Both, Synchrony::Asynchronous, v);
        assert!(
            asynchronous.abs() < 0.2 * sync,
            "{v:?}: asynchronous {asynchronous} cm vs synchronous {sync} cm"
        );
    }
}

#[test]
fn invariant_4_distance() {
    for v in VARIANTS {
        let near = mean_drift(15.0, Modality::Both, Synchrony::Synchronous, v);
        let far = mean_drift(40.0, Modality::Both, Synchrony::Synchronous, v);
        assert!(far < near, "{v:?}: 40 cm {far} cm vs 15 cm {near} cm");
        for r in rows(lab(), 100.0, Modality::Both, Synchrony::Synchronous, v) {
            assert!(
                r.drift_cm.abs() < 0.1,
                "{v:?} 100 cm seed {}: drift {} cm (must be below 1 mm)",
                r.seed,
                r.drift_cm
            );
        }
    }
}

#[test]
fn invariant_5_modality() {
    for v in VARIANTS {
        for r in rows(
            lab(),
            15.0,
            Modality::Proprioception,
            Synchrony::Synchronous,
            v,
        ) {
            assert!(
                r.drift_cm.abs() < 0.1,
                "{v:?} proprioception only, seed {}: drift {} cm (must be below 1 mm)",
                r.seed,
                r.drift_cm
            );
        }
        let vt = mean_drift(15.0, Modality::VisuoTactile, Synchrony::Synchronous, v);
        let both = mean_drift(15.0, Modality::Both, Synchrony::Synchronous, v);
        assert!(
            vt > both,
            "{v:?}: visuo-tactile only {vt} cm must exceed proprioception + visuo-tactile {both} cm"
        );
    }
}

#[test]
fn invariant_6_symmetry() {
    for v in VARIANTS {
        let medial = mean_drift(15.0, Modality::Both, Synchrony::Synchronous, v);
        let lateral_conditions: Vec<Condition> = (1..=SEEDS)
            .map(|seed| Condition {
                side: Side::Lateral,
                ..condition(15.0, Modality::Both, Synchrony::Synchronous, v, seed)
            })
            .collect();
        let lateral = mean(&sweep(lab(), &lateral_conditions, &|| {}).unwrap());
        // Drift is measured toward the fake arm, so a mirrored drift is positive on both
        // sides: along the world's medial axis, medial = +drift and lateral = −drift.
        let (medial_y, lateral_y) = (medial, -lateral);
        assert!(
            medial_y > 0.0 && lateral_y < 0.0,
            "{v:?}: medial {medial_y} cm, lateral {lateral_y} cm along the medial axis"
        );
        let ratio = medial.abs().max(lateral.abs()) / medial.abs().min(lateral.abs());
        assert!(ratio < 1.5, "{v:?}: sizes differ by a factor {ratio}");
    }
}

#[test]
fn invariant_7_less_trusted_proprioception_drifts_more() {
    let loose = lab_with(|c| c.estimator.sigma_p = vec![2.0; 3]);
    for v in VARIANTS {
        let trusted = mean_drift(15.0, Modality::Both, Synchrony::Synchronous, v);
        let less = mean(&rows(
            &loose,
            15.0,
            Modality::Both,
            Synchrony::Synchronous,
            v,
        ));
        assert!(
            less > trusted,
            "{v:?}: σ_p = 2 gives {less} cm, σ_p = 1 gives {trusted} cm"
        );
    }
}

#[test]
fn invariant_8_no_touch_no_drift() {
    let still = lab_with(|c| c.world.experimenter.stroking = false);
    for v in VARIANTS {
        for r in rows(&still, 15.0, Modality::Both, Synchrony::Synchronous, v) {
            assert_eq!(
                r.tactile_onsets, 0,
                "no stroking, yet the skin felt a touch"
            );
            assert!(
                r.drift_cm.abs() < 0.1,
                "{v:?} seed {}: a visible fake arm without stroking moved the estimate by {} cm",
                r.seed,
                r.drift_cm
            );
        }
    }
}

#[test]
fn invariant_9_determinism_and_replay() {
    for v in VARIANTS {
        let a = rows(lab(), 20.0, Modality::Both, Synchrony::Synchronous, v);
        let b = rows(lab(), 20.0, Modality::Both, Synchrony::Synchronous, v);
        assert_eq!(a, b, "{v:?}: the same seeds gave different rows");
        // A single trial (its own world) equals the sweep (a world replayed per distance).
        let single = lab()
            .run_trial(
                &condition(20.0, Modality::Both, Synchrony::Synchronous, v, 1),
                &TrialOptions::default(),
            )
            .unwrap();
        assert_eq!(single.row, a[0]);
    }
}

/// SPEC.md §4's drift of a trial is the world's drift of the trial's final belief from its
/// final truth, and that is the horizontal displacement of the forward kinematics along the
/// line from the real to the fake end-effector: computed here from the two end-effectors,
/// without [`rhi::sim::fake_arm::FakeArm::drift_cm`] or its direction.
#[test]
fn trial_drift_is_the_displacement_of_the_hand_toward_the_fake_arm() {
    for v in VARIANTS {
        for side in [Side::Medial, Side::Lateral] {
            let c = Condition {
                side,
                ..condition(15.0, Modality::Both, Synchrony::Synchronous, v, 1)
            };
            let outcome = lab().run_trial(&c, &TrialOptions::default()).unwrap();
            let (belief, truth) = (&outcome.belief_rad, &outcome.x_true_rad);
            let world = lab().live_world(&c).unwrap();
            assert_eq!(
                outcome.row.drift_cm,
                world.drift_cm(belief, truth).unwrap(),
                "{v:?} {side:?}: the trial's drift is the world's"
            );
            let arm = world.world().arm();
            let real = arm.end_effector_x(&world.world().home_x()).unwrap();
            let fake = world.view().arm().end_effector_m();
            let toward = [fake[0] - real.x, fake[1] - real.y];
            let apart_cm = 100.0 * toward[0].hypot(toward[1]);
            assert!(
                (apart_cm - 15.0).abs() < 1e-9,
                "{side:?}: {apart_cm} cm apart"
            );
            let moved = arm.end_effector_x(belief).unwrap() - arm.end_effector_x(truth).unwrap();
            let want =
                (moved.x * toward[0] + moved.y * toward[1]) / toward[0].hypot(toward[1]) * 100.0;
            assert!(
                want > 0.05,
                "{v:?} {side:?}: the hand moved {want} cm toward the fake arm"
            );
            assert!(
                (outcome.row.drift_cm - want).abs() < 1e-9,
                "{v:?} {side:?}: drift {} cm, kinematics {want} cm",
                outcome.row.drift_cm
            );
        }
    }
}

#[test]
fn human_pattern_near_distances_drift_more() {
    // Table I: mean drift at 15–25 cm (13.6 mm) exceeds that at 30–40 cm (5.9 mm).
    let band = |distances: [f64; 3]| {
        distances
            .iter()
            .map(|&d| {
                mean_drift(
                    d,
                    Modality::Both,
                    Synchrony::Synchronous,
                    VisuoTactile::Likelihood,
                )
            })
            .sum::<f64>()
            / 3.0
    };
    let (near, far) = (band([15.0, 20.0, 25.0]), band([30.0, 35.0, 40.0]));
    assert!(near > far, "robot: 15–25 cm {near} cm, 30–40 cm {far} cm");
}
