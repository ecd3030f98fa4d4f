//! The drift invariants of SPEC.md §5 on the full simulated world (UR5 in rapier, camera,
//! skin, brushes, learned g_v), for both visuo-tactile readings of preset `calibrated`,
//! over several seeds; plus the human pattern of Table I.
//!
//! Each expectation comes from SPEC.md §5 or from the paper's human data, never from an
//! earlier run of this code.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use rhi::core::fe::{Modality, VisuoTactile};
use rhi::experiment::{Condition, ExperimentConfig, Lab, TrialOptions, TrialRow, sweep};
use rhi::sim::experimenter::Synchrony;
use rhi::sim::fake_arm::Side;
use std::sync::OnceLock;

const SEEDS: u64 = 5;
const VARIANTS: [VisuoTactile; 2] = [VisuoTactile::Likelihood, VisuoTactile::GatedFusion];

/// One lab (one learned g_v) for every test of this file.
fn lab() -> &'static Lab {
    static LAB: OnceLock<Lab> = OnceLock::new();
    LAB.get_or_init(|| Lab::new(ExperimentConfig::default()).expect("default lab"))
}

fn lab_with(edit: impl FnOnce(&mut ExperimentConfig)) -> Lab {
    let mut config = ExperimentConfig::default();
    edit(&mut config);
    Lab::with_gv(config, lab().gv().clone()).expect("lab")
}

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

#[test]
fn invariant_2_direction_toward_the_fake_arm() {
    for v in VARIANTS {
        for d in [10.0, 15.0, 20.0] {
            for r in rows(lab(), d, Modality::Both, Synchrony::Synchronous, v) {
                assert!(
                    r.drift_cm > 0.0 && r.drift_cm < d,
                    "{v:?} {d} cm seed {}: drift {} cm",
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

#[test]
fn human_pattern_near_distances_drift_more() {
    // Table I: mean drift at 15–25 cm (13.6 mm) exceeds that at 30–40 cm (5.9 mm).
    let near: f64 = [15.0, 20.0, 25.0]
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
        / 3.0;
    let far: f64 = [30.0, 35.0, 40.0]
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
        / 3.0;
    assert!(near > far, "robot: 15–25 cm {near} cm, 30–40 cm {far} cm");
}
