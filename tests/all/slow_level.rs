//! On the full simulated world: the slow level (SPEC.md §1, "The slow
//! level"; preset `slow`), an extension of the paper, against the bullets set
//! for it. Each threshold is the issue's, never an earlier output of this code. The two
//! bullets the variant does not meet are tests of what was measured instead, each against
//! the same estimator without the slow level (an independent baseline run in the same
//! test): the slow level keeps more than the baseline but less than the bullet asks
//! (README, "The slow level"). A change that makes a bullet hold fails its test, which
//! says so: then the README and SPEC.md §1 ("Limits") are updated and the test becomes
//! the bullet's.
//!
//! Drift is that of preset `slow` at 15 cm, synchronous unless said, modality both,
//! averaged over seeds 1–3; "T s" is the length of the stimulation.

use rhi::core::fe::{Modality, SlowLevel, VisuoTactile};
use rhi::experiment::calibrate::{CalibrationWorlds, chi2, evaluate};
use rhi::experiment::{Condition, ExperimentConfig, Lab, Readout, sweep, table1};
use rhi::sim::experimenter::Synchrony;
use rhi::sim::fake_arm::Side;
use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

const SEEDS: u64 = 3;

/// The lab of preset `slow` (its g_v is the default lab's: same world, same `learn.seed`).
fn lab() -> &'static Lab {
    static LAB: OnceLock<Lab> = OnceLock::new();
    LAB.get_or_init(|| Lab::new(ExperimentConfig::with_preset("slow").unwrap()).unwrap())
}

/// The lab with `stimulation_s` of stroking after the 5 s settle phase, read by `readout`;
/// with `slow` false, preset `slow`'s estimator without its slow level (same b1, a1).
fn lab_for(stimulation_s: f64, readout: Readout, slow: bool) -> Lab {
    let mut config = lab().config().clone();
    config.trial.duration_s = config.trial.settle_s + stimulation_s;
    config.trial.readout = readout;
    if !slow {
        config.estimator.slow = None;
    }
    lab().with_config(config).unwrap()
}

fn condition(synchrony: Synchrony, variant: VisuoTactile, seed: u64) -> Condition {
    Condition {
        distance_cm: 15.0,
        side: Side::Medial,
        modality: Modality::Both,
        synchrony,
        variant,
        seed,
        params: Default::default(),
    }
}

/// Mean drift over seeds 1..=SEEDS at 15 cm (likelihood reading), computed once per
/// (stimulation, read-out, synchrony) for every test of this file.
fn drift(stimulation_s: u32, readout: Readout, synchrony: Synchrony) -> f64 {
    drift_of(stimulation_s, readout, synchrony, true)
}

/// [`drift`] of preset `slow` (`slow` true) or of its estimator without the slow level.
fn drift_of(stimulation_s: u32, readout: Readout, synchrony: Synchrony, slow: bool) -> f64 {
    type Key = (u32, Readout, Synchrony, bool);
    static MEMO: OnceLock<Mutex<HashMap<Key, f64>>> = OnceLock::new();
    let key = (stimulation_s, readout, synchrony, slow);
    if let Some(&d) = MEMO.get_or_init(Default::default).lock().unwrap().get(&key) {
        return d;
    }
    let lab = lab_for(f64::from(stimulation_s), readout, slow);
    let conditions: Vec<Condition> = (1..=SEEDS)
        .map(|seed| condition(synchrony, VisuoTactile::Likelihood, seed))
        .collect();
    let rows = sweep(&lab, &conditions, &|| {}).unwrap();
    let d = rows.iter().map(|r| r.drift_cm).sum::<f64>() / rows.len() as f64;
    MEMO.get().unwrap().lock().unwrap().insert(key, d);
    d
}

fn localisation(stimulation_s: u32) -> f64 {
    drift(stimulation_s, Readout::Localisation, Synchrony::Synchronous)
}

/// Bullet 1: the wrong initial belief of today's trials (0.2 rad on every joint) is within
/// 0.01 rad of the truth after the 5 s settle phase, for both readings and five seeds.
#[test]
fn the_wrong_initial_belief_settles_within_5_s() {
    for variant in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        let conditions: Vec<Condition> = (1..=5)
            .map(|seed| condition(Synchrony::Synchronous, variant, seed))
            .collect();
        for row in sweep(lab(), &conditions, &|| {}).unwrap() {
            assert!(
                row.settle_error_rad <= 0.01,
                "{variant:?} seed {}: {} rad after 5 s",
                row.seed,
                row.settle_error_rad
            );
        }
    }
}

/// Bullet 2: under synchronous stroking the localisation drift after 60 s is at least 1.3
/// times that after 10 s, and after 300 s it is larger than after 60 s (measured: 0.29,
/// 1.33, 5.05 cm over seeds 1–5).
#[test]
fn the_drift_builds_up_over_minutes_of_stroking() {
    let (d10, d60, d300) = (localisation(10), localisation(60), localisation(300));
    assert!(d10 > 0.0, "10 s: {d10} cm");
    assert!(d60 >= 1.3 * d10, "60 s: {d60} cm vs 10 s: {d10} cm");
    assert!(d300 > d60, "300 s: {d300} cm vs 60 s: {d60} cm");
}

/// Bullet 3 after 300 s: the localisation read-out (ten localisations from 2 s to 20 s
/// after the last stroke) keeps at least half of the cycle-mean drift at the end of the
/// stimulation (measured: 5.05 of 6.46 cm, 78 %).
#[test]
fn the_drift_survives_the_end_of_300_s_of_stroking() {
    let kept = localisation(300);
    let cycle = drift(300, Readout::CycleMean, Synchrony::Synchronous);
    assert!(cycle > 0.0, "{cycle}");
    assert!(
        kept >= 0.5 * cycle,
        "localisation {kept} cm vs cycle mean {cycle} cm"
    );
}

/// Bullet 3 after 60 s: NOT met (README, "The slow level"). Measured over seeds 1–5:
/// localisation 1.33 cm, cycle mean 2.83 cm, 47 % kept (after 10 s: 0.29 of 1.84 cm,
/// 16 %). The offset b is then still smaller than the fast part of the drift (σ_p·e_p),
/// which is forgotten within ~2 s as in the paper's model (SPEC.md §1, "The slow level").
/// What holds instead: the slow level keeps a larger share than the same estimator
/// without it, and less than half.
#[test]
fn after_60_s_the_slow_level_keeps_more_than_without_it_but_less_than_half() {
    let share = |slow| {
        let kept = drift_of(60, Readout::Localisation, Synchrony::Synchronous, slow);
        let cycle = drift_of(60, Readout::CycleMean, Synchrony::Synchronous, slow);
        assert!(cycle > 0.0, "slow {slow}: cycle mean {cycle} cm");
        kept / cycle
    };
    let (with, without) = (share(true), share(false));
    assert!(
        with > without + 0.1,
        "kept {with:.3} with the slow level, {without:.3} without"
    );
    assert!(
        with < 0.5,
        "bullet 3 now holds after 60 s ({with:.3} kept): update the README's slow level \
         section and SPEC.md §1 \"Limits\", and assert the bullet here"
    );
}

/// Bullet 4 after 60 s and 300 s: asynchronous |drift| below 10 % of the synchronous
/// drift (measured: 0.052 vs 1.33 cm, 3.9 %; 0.067 vs 5.05 cm, 1.3 %).
#[test]
fn asynchronous_stroking_gives_under_10_percent_of_the_drift_after_60_and_300_s() {
    for t in [60, 300] {
        let sync = localisation(t);
        let asynchronous = drift(t, Readout::Localisation, Synchrony::Asynchronous);
        assert!(
            asynchronous.abs() < 0.1 * sync,
            "{t} s: asynchronous {asynchronous} cm vs synchronous {sync} cm"
        );
    }
}

/// Bullet 4 after 10 s: NOT met (README, "The slow level"). Measured over seeds 1–5:
/// asynchronous 0.064 cm against synchronous 0.295 cm (22 %). The asynchronous value is
/// the localisation read-out's floor, not the slow level: the belief still moves during
/// the pre-stimulation localisations, which start right after the 5 s settle phase. What
/// holds instead: the asynchronous drift with the slow level is that of the same
/// estimator without it (within 0.03 cm), and above 10 % of the synchronous drift.
#[test]
fn after_10_s_the_asynchronous_drift_is_the_read_outs_floor() {
    let sync = localisation(10);
    let with = drift(10, Readout::Localisation, Synchrony::Asynchronous);
    let without = drift_of(10, Readout::Localisation, Synchrony::Asynchronous, false);
    assert!(
        (with - without).abs() < 0.03,
        "asynchronous {with} cm with the slow level, {without} cm without"
    );
    assert!(
        with.abs() >= 0.1 * sync,
        "bullet 4 now holds after 10 s ({with} vs {sync} cm): update the README's slow \
         level section and SPEC.md §1 \"Limits\", and assert the bullet here"
    );
}

/// Bullet 5: preset `slow` (b1, a1 fitted by `rhi calibrate` under the localisation
/// read-out after 60 s of stimulation) is within χ² ≤ 6 of Table I with the calibration's
/// seeds (four from seed 1), for both readings.
#[test]
fn preset_slow_is_within_chi2_6_of_table_1_under_the_localisation_read_out() {
    let lab = lab_for(60.0, Readout::Localisation, true);
    let worlds = CalibrationWorlds::new(&lab, 4, 1).unwrap();
    for reading in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        let estimator = rhi::experiment::presets::estimator("slow", reading).unwrap();
        let points = evaluate(&lab, &worlds, &estimator, &table1()).unwrap();
        assert_eq!(points.len(), 6);
        let c2 = chi2(&points);
        assert!(c2 <= 6.0, "{reading:?}: χ² = {c2}, {points:?}");
    }
}

/// The paper's model stays the default (of `rhi replicate` and every command); the slow
/// level is reachable from TOML, with typed errors naming the key.
#[test]
fn the_slow_level_is_an_option_of_the_estimator_table() {
    assert_eq!(ExperimentConfig::default().estimator.slow, None);
    let on = ExperimentConfig::from_toml_str("[estimator.slow]\n", "calibrated", "t").unwrap();
    assert_eq!(on.estimator.slow, Some(SlowLevel::default()));
    let set =
        ExperimentConfig::from_toml_str("[estimator.slow]\nkappa = 0.01\n", "paper", "t").unwrap();
    assert_eq!(
        set.estimator.slow,
        Some(SlowLevel {
            kappa: 0.01,
            ..SlowLevel::default()
        })
    );
    let preset = ExperimentConfig::from_toml_str("preset = \"slow\"\n", "calibrated", "t").unwrap();
    assert_eq!(
        preset.estimator,
        rhi::experiment::presets::estimator("slow", VisuoTactile::Likelihood).unwrap()
    );
    assert_eq!(preset.estimator.slow, Some(SlowLevel::default()));
    for (text, key) in [
        ("[estimator.slow]\ntau_s = 1.0\n", "tau_s"),
        ("[estimator.slow]\nkappa = -1.0\n", "slow.kappa"),
        ("[estimator.slow]\nsigma_b = 0.0\n", "slow.sigma_b"),
    ] {
        let err = ExperimentConfig::from_toml_str(text, "calibrated", "t")
            .unwrap_err()
            .to_string();
        assert!(err.contains(key), "{text}: {err}");
    }
}
