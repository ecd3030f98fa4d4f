//! In a sweep, the trials of one world stream that differ only in their fake arm (distance,
//! side) run their first steps once for all of them (the settle phase, in proprioception
//! only, where the fake arm reaches no term). Each row must be the row of its trial run
//! alone, bit for bit, whatever the read-out, the estimator's levels and the rubber hand's
//! latent (whose settle phase does see the fake arm, so it shares nothing).

use rhi_core::fe::{Modality, RubberHandConfig, SlowLevel, VisuoTactile};
use rhi_experiment::{Condition, ExperimentConfig, Grid, Lab, Readout, TrialOptions, sweep};
use rhi_sim::experimenter::Synchrony;
use rhi_sim::fake_arm::Side;

/// Conditions of two streams (seed 41, synchronous and asynchronous), each with several
/// fake arms (distances × both sides) per modality, reading and value of b1.
fn study(distances: &[f64], modalities: &[Modality]) -> Vec<Condition> {
    Grid {
        distances_cm: distances.to_vec(),
        sides: vec![Side::Medial, Side::Lateral],
        modalities: modalities.to_vec(),
        synchrony: vec![Synchrony::Synchronous, Synchrony::Asynchronous],
        variants: vec![VisuoTactile::Likelihood, VisuoTactile::GatedFusion],
        seeds: 1,
        first_seed: 41,
        params: [("b1".to_owned(), vec![20.0, 90.0])].into(),
    }
    .conditions()
}

fn assert_rows_are_the_trials_alone(config: ExperimentConfig, study: &[Condition], what: &str) {
    let lab = Lab::new(config).unwrap();
    let swept = sweep(&lab, study, &|| {}).unwrap();
    assert_eq!(swept.len(), study.len());
    for (c, row) in study.iter().zip(&swept) {
        let alone = lab.run_trial(c, &TrialOptions::default()).unwrap().row;
        assert_eq!(&alone, row, "{what}: {c:?}");
    }
}

fn short(readout: Readout) -> ExperimentConfig {
    let mut config = ExperimentConfig::default();
    config.trial.duration_s = 3.0;
    config.trial.settle_s = 1.0;
    config.trial.readout = readout;
    config
}

#[test]
fn the_cycle_mean_and_end_read_outs_with_the_slow_level_and_own_arm_vision() {
    let both = [Modality::Both, Modality::VisuoTactile];
    assert_rows_are_the_trials_alone(
        short(Readout::CycleMean),
        &study(&[10.0, 25.0, 40.0], &both),
        "cycle mean",
    );
    let mut slow = short(Readout::End);
    slow.estimator.slow = Some(SlowLevel::default());
    slow.estimator.own_arm_vision = true;
    assert_rows_are_the_trials_alone(slow, &study(&[15.0, 35.0], &both), "slow level");
}

#[test]
fn the_localisation_read_out_reads_before_the_stimulation() {
    // Its localisations before the stimulation read the drift toward each fake arm: the
    // shared steps end before the first of them.
    let mut config = short(Readout::Localisation);
    config.trial.duration_s = 2.0;
    assert_rows_are_the_trials_alone(
        config,
        &study(&[15.0, 30.0], &[Modality::Both]),
        "localisation",
    );
}

#[test]
fn the_rubber_hands_latent_sees_the_fake_arm_while_settling() {
    let mut config = short(Readout::CycleMean);
    config.estimator.rubber_hand = Some(RubberHandConfig {
        sigma_r: 1.0,
        ..RubberHandConfig::default()
    });
    assert_rows_are_the_trials_alone(
        config,
        &study(&[10.0, 30.0], &[Modality::Both]),
        "rubber hand",
    );
}

#[test]
fn a_later_sweep_starts_from_the_kept_settle_phases_only_where_they_read_nothing_that_differs() {
    // The lab keeps each family's settle phase. The second study's families differ from the
    // first's in vision's parameters (a1, b1, b2, σ_vt: a fit's next points), which the
    // settle phase never reads, and some also in λ or σ_p, which it does: each row must be
    // its trial run alone from t = 0, on both readings.
    let lab = Lab::new(short(Readout::CycleMean)).unwrap();
    let grid = |params: Vec<(&str, Vec<f64>)>| Grid {
        distances_cm: vec![15.0, 35.0],
        sides: vec![Side::Medial],
        modalities: vec![Modality::Both],
        synchrony: vec![Synchrony::Synchronous],
        variants: vec![VisuoTactile::Likelihood, VisuoTactile::GatedFusion],
        seeds: 1,
        first_seed: 43,
        params: params.into_iter().map(|(k, v)| (k.to_owned(), v)).collect(),
    };
    let first = grid(vec![("b1", vec![20.0])]).conditions();
    sweep(&lab, &first, &|| {}).unwrap();
    let second = grid(vec![
        ("b1", vec![60.0]),
        ("a1", vec![0.5, 2.0]),
        ("b2", vec![10.0]),
        ("sigma_vt", vec![1.0]),
        ("lambda", vec![1.0, 0.5]),
        ("sigma_p", vec![1.0, 2.0]),
    ])
    .conditions();
    let swept = sweep(&lab, &second, &|| {}).unwrap();
    assert_eq!(swept.len(), second.len());
    for (c, row) in second.iter().zip(&swept) {
        let alone = lab.run_trial(c, &TrialOptions::default()).unwrap().row;
        assert_eq!(&alone, row, "{c:?}");
    }
}
