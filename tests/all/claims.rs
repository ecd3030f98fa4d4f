//! The headline claims of the README and the guide, each re-measured on cases that no
//! other test and none of the documented measurements use: trial seeds from 301 (the
//! documented numbers come from seeds 1–10, the calibration's from 1), the lateral side
//! (they use the medial), 12 and 20 cm where a claim is not about one distance. Each
//! threshold is the claim's own (an acceptable fit is χ² below the 95 % point of χ²(4),
//! 9.49; a direction is stated beyond 2 SE), never an earlier output of this code. A claim
//! that fails here is a claim to correct in the docs, not a threshold to move.

use rhi::core::fe::{Modality, RubberHandConfig, VisuoTactile};
use rhi::experiment::calibrate::{CalibrationWorlds, chi2, evaluate};
use rhi::experiment::replicate::{NearDistance, near_difference};
use rhi::experiment::verdict::Direction;
use rhi::experiment::{Condition, ExperimentConfig, Lab, Readout, TrialOptions, presets, table1};
use rhi::sim::experimenter::Synchrony;
use rhi::sim::fake_arm::Side;

const FIRST_SEED: u64 = 301;
const SEEDS: u64 = 10;

fn lab(preset: &str, edit: impl FnOnce(&mut ExperimentConfig)) -> Lab {
    let mut config = ExperimentConfig::with_preset(preset).unwrap();
    edit(&mut config);
    Lab::new(config).unwrap()
}

fn condition(
    distance_cm: f64,
    side: Side,
    synchrony: Synchrony,
    v: VisuoTactile,
    seed: u64,
) -> Condition {
    Condition {
        distance_cm,
        side,
        modality: Modality::Both,
        synchrony,
        variant: v,
        seed,
        params: Default::default(),
    }
}

fn drifts(
    lab: &Lab,
    distance_cm: f64,
    side: Side,
    synchrony: Synchrony,
    v: VisuoTactile,
) -> Vec<f64> {
    (FIRST_SEED..FIRST_SEED + SEEDS)
        .map(|seed| {
            let c = condition(distance_cm, side, synchrony, v, seed);
            lab.run_trial(&c, &TrialOptions::default())
                .unwrap()
                .row
                .drift_cm
        })
        .collect()
}

fn near(lab: &Lab, distance_cm: f64, side: Side, v: VisuoTactile) -> NearDistance {
    let d = drifts(lab, distance_cm, side, Synchrony::Synchronous, v);
    let (mean, sd) = rhi::experiment::mean_sd(&d);
    NearDistance {
        distance_cm,
        preset: lab.config().preset.clone(),
        readout: lab.config().trial.readout,
        n: d.len(),
        drift_mean_cm: mean,
        drift_sd_cm: sd,
    }
}

/// README: presets `calibrated` (read-out `end`: χ² 1.70 likelihood, 1.69 gated fusion)
/// and `calibrated-cycle-mean` (the default, read-out cycle mean: 1.80, 1.75) fit Table I,
/// on the calibration's seeds, medial. On ten other seeds, on each side, for both readings,
/// each is still an acceptable fit under its own read-out.
#[test]
fn the_calibrated_fits_hold_on_other_seeds_and_the_lateral_side() {
    for preset in ["calibrated", "calibrated-cycle-mean"] {
        for side in [Side::Medial, Side::Lateral] {
            let lab = lab(preset, |c| c.grid.sides = vec![side]);
            let worlds = CalibrationWorlds::new(&lab, SEEDS, FIRST_SEED).unwrap();
            for reading in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
                let estimator = presets::estimator(preset, reading).unwrap();
                let x2 = chi2(&evaluate(&lab, &worlds, &estimator, &table1()).unwrap());
                eprintln!("{preset} {reading:?} {side:?}, seeds {FIRST_SEED}+: χ² = {x2:.3}");
                assert!(
                    x2 < 9.49,
                    "{preset} {reading:?} {side:?}: χ² {x2} is not an acceptable fit"
                );
            }
        }
    }
}

/// README and guide ("A fit that does not hang on an instant"): the default preset's fit
/// is phase-robust, χ² within Δχ² ≤ 2 of its best at every trial length 11 … 13 s (one
/// stroke cycle), for both readings; preset `calibrated` read at the last step is not (its
/// likelihood fit rises by about 15 within the cycle). On ten other seeds, lateral.
#[test]
fn the_default_fit_does_not_hang_on_the_instant_a_trial_ends() {
    use rhi::experiment::calibrate::CalibrationOptions;
    use rhi::experiment::phase::{chi2_by_length, default_lengths_s};
    let options = CalibrationOptions {
        seeds: SEEDS,
        first_seed: FIRST_SEED,
        ..CalibrationOptions::default()
    };
    let readings = [VisuoTactile::Likelihood, VisuoTactile::GatedFusion];
    let largest = |preset: &str, reading: VisuoTactile| {
        let lab = lab(preset, |c| c.grid.sides = vec![Side::Lateral]);
        let rows = chi2_by_length(
            &lab,
            &table1(),
            &default_lengths_s(),
            &[reading],
            &options,
            &|| {},
            &rhi::sim::cancel::Cancel::never(),
        )
        .unwrap();
        assert_eq!(rows.len(), default_lengths_s().len());
        rows.iter().map(|r| r.delta_chi2).fold(0.0, f64::max)
    };
    for reading in readings {
        let d = largest(presets::DEFAULT_PRESET, reading);
        eprintln!("default preset {reading:?}, lateral, seeds {FIRST_SEED}+: largest Δχ² {d:.2}");
        assert!(
            d <= 2.0,
            "{reading:?}: Δχ² rises by {d} within one stroke cycle"
        );
    }
    let d = largest("calibrated", VisuoTactile::Likelihood);
    eprintln!("calibrated (end) likelihood, lateral: largest Δχ² {d:.2}");
    assert!(
        d > 2.0,
        "calibrated's end fit no longer hangs on 12 s (Δχ² {d}): update the guide"
    );
}

/// Guide, "The 10 cm prediction": with preset `calibrated` (read-out `end`) the robot
/// drifts less at 10 cm than at 15 cm; with `paper` under the gated reading, more. On other
/// seeds and the lateral side.
#[test]
fn the_10_cm_claims_hold_on_other_seeds_and_the_lateral_side() {
    let calibrated = lab("calibrated", |_| {});
    let paper = lab("paper", |_| {});
    for (lab, reading, expected) in [
        (&calibrated, VisuoTactile::Likelihood, Direction::Smaller),
        (&paper, VisuoTactile::GatedFusion, Direction::Larger),
    ] {
        let rows = [10.0, 15.0].map(|d| near(lab, d, Side::Lateral, reading));
        let d = near_difference(&rows).unwrap();
        eprintln!(
            "{} {reading:?}, lateral: 10 − 15 cm = {}",
            lab.config().preset,
            d.describe("cm")
        );
        assert_eq!(
            d.direction(),
            expected,
            "{} {reading:?}: {}",
            lab.config().preset,
            d.describe("cm")
        );
    }
}

/// Guide, "The slow level": with asynchronous stroking the slow level (preset `slow`)
/// shows about 0.6 cm of drift under the `end` read-out, which it learns from the settle
/// transient, while under `localisation` (post − pre) the asynchronous drift is below 10 %
/// of the synchronous one after 60 s. At 20 cm, both sides, seeds 301–303. The artefact
/// is a bias of the belief, not a drift toward the fake arm: its sign follows the side.
#[test]
fn the_slow_level_s_asynchronous_artefact_and_clean_read_out() {
    let base = lab("slow", |_| {});
    let run = |readout: Readout, synchrony: Synchrony, side: Side| {
        let mut config = base.config().clone();
        config.trial.readout = readout;
        config.trial.duration_s = config.trial.settle_s + 60.0;
        let lab = base.with_config(config).unwrap();
        let d: Vec<f64> = (FIRST_SEED..FIRST_SEED + 3)
            .map(|seed| {
                let c = condition(20.0, side, synchrony, VisuoTactile::Likelihood, seed);
                lab.run_trial(&c, &TrialOptions::default())
                    .unwrap()
                    .row
                    .drift_cm
            })
            .collect();
        d.iter().sum::<f64>() / d.len() as f64
    };
    let mut signs = Vec::new();
    for side in [Side::Medial, Side::Lateral] {
        let end_async = run(Readout::End, Synchrony::Asynchronous, side);
        let loc_sync = run(Readout::Localisation, Synchrony::Synchronous, side);
        let loc_async = run(Readout::Localisation, Synchrony::Asynchronous, side);
        eprintln!(
            "slow, 20 cm {side:?}, 60 s: end async {end_async:.3}, localisation sync \
             {loc_sync:.3} async {loc_async:.3} cm"
        );
        assert!(
            end_async.abs() > 0.3,
            "{side:?}: the end read-out's asynchronous drift is {end_async} cm: the guide's \
             0.58 cm artefact is gone"
        );
        assert!(
            loc_async.abs() < 0.1 * loc_sync,
            "{side:?}, localisation: asynchronous {loc_async} vs synchronous {loc_sync} cm"
        );
        signs.push(end_async.signum());
    }
    assert_eq!(
        signs,
        [1.0, -1.0],
        "the artefact's sign should follow the side"
    );
}

/// Guide, "The rubber hand's estimate": with the calibrated (weak) coupling there is no
/// common location (the estimates stay centimetres apart: SPEC.md, least gap 11.8 cm at
/// 20 cm), while under preset `paper` they meet during the strokes (SPEC.md: least gap
/// 0.17 cm at 20 cm, medial; on the lateral side they cross by about 0.14 cm). At 20 cm,
/// lateral, seeds 301–303.
#[test]
fn the_rubber_hand_estimates_meet_only_under_the_paper_s_coupling() {
    let least_gap = |preset: &str| {
        let lab = lab(preset, |c| {
            c.estimator.rubber_hand = Some(RubberHandConfig::default())
        });
        let settle = lab.config().trial.settle_s;
        (FIRST_SEED..FIRST_SEED + 3)
            .map(|seed| {
                let c = condition(
                    20.0,
                    Side::Lateral,
                    Synchrony::Synchronous,
                    VisuoTactile::Likelihood,
                    seed,
                );
                let o = lab
                    .run_trial(
                        &c,
                        &TrialOptions {
                            record: true,
                            ..TrialOptions::default()
                        },
                    )
                    .unwrap();
                o.record
                    .unwrap()
                    .world()
                    .iter()
                    .filter(|w| w.time_s >= settle)
                    .map(|w| 20.0 - w.drift_cm - w.visual_drift_cm)
                    .fold(f64::INFINITY, f64::min)
            })
            .collect::<Vec<f64>>()
    };
    let paper = least_gap("paper");
    let calibrated = least_gap("calibrated");
    eprintln!("least gap at 20 cm lateral: paper {paper:?}, calibrated {calibrated:?} cm");
    for g in &paper {
        assert!(*g < 1.0, "paper: the estimates stay {g} cm apart");
    }
    for g in &calibrated {
        assert!(*g > 4.0, "calibrated: the estimates come within {g} cm");
    }
}

/// Guide, "Active inference": under synchronous stroking the real arm follows its belief
/// toward the fake arm and, clamped, pushes toward it; asynchronous stroking moves it no
/// more than no touch does (within the guide's +10 % of the no-touch bound). At 20 cm,
/// lateral, seeds 301–303.
#[test]
fn the_action_follows_the_belief_only_under_synchronous_stroking() {
    use rhi::experiment::ActionTrialConfig;
    let lab = lab("calibrated", |_| {});
    let free = ActionTrialConfig {
        enabled: true,
        ..ActionTrialConfig::default()
    };
    let clamped = ActionTrialConfig {
        clamped: true,
        ..free.clone()
    };
    for seed in FIRST_SEED..FIRST_SEED + 3 {
        let run = |synchrony, modality, action: &ActionTrialConfig| {
            let c = Condition {
                modality,
                ..condition(
                    20.0,
                    Side::Lateral,
                    synchrony,
                    VisuoTactile::Likelihood,
                    seed,
                )
            };
            lab.run_closed_loop(&c, action, &TrialOptions::default())
                .unwrap()
                .row
        };
        let sync = run(Synchrony::Synchronous, Modality::Both, &free);
        let pushed = run(Synchrony::Synchronous, Modality::Both, &clamped);
        let asynchronous = run(Synchrony::Asynchronous, Modality::Both, &free);
        let untouched = run(Synchrony::Synchronous, Modality::Proprioception, &free);
        eprintln!(
            "seed {seed}, 20 cm lateral: displacement sync {:.3}, async {:.3}, no touch {:.3} \
             (peak {:.3}) cm; clamped force {:.3} N",
            sync.true_displacement_cm,
            asynchronous.true_displacement_cm,
            untouched.true_displacement_cm,
            untouched.peak_true_displacement_cm,
            pushed.force_toward_fake_n
        );
        assert!(sync.true_displacement_cm > 0.0, "seed {seed}: {sync:?}");
        assert!(pushed.force_toward_fake_n > 0.0, "seed {seed}: {pushed:?}");
        let bound = 1.1 * untouched.peak_true_displacement_cm.abs();
        assert!(
            asynchronous.true_displacement_cm.abs() <= bound.max(1e-9),
            "seed {seed}: asynchronous {} cm beyond the no-touch bound {bound} cm",
            asynchronous.true_displacement_cm
        );
        assert!(sync.true_displacement_cm > bound, "seed {seed}: {sync:?}");
    }
}
