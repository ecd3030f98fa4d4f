//! A sweep keeps its worlds' streams in the lab's cache only when they all fit: a study
//! with more streams than the cache holds keeps none (each would evict another before any
//! reuse), so its memory stays flat, and its rows are those of a lab that keeps them all.

use rhi_core::fe::{Modality, VisuoTactile};
use rhi_experiment::{Condition, ExperimentConfig, Lab, sweep};
use rhi_sim::experimenter::Synchrony;
use rhi_sim::fake_arm::Side;

fn conditions(seeds: u64) -> Vec<Condition> {
    (0..seeds)
        .flat_map(|seed| {
            [10.0, 30.0].map(|distance_cm| Condition {
                distance_cm,
                side: Side::Medial,
                modality: Modality::Both,
                synchrony: Synchrony::Synchronous,
                variant: VisuoTactile::Likelihood,
                seed: 500 + seed,
                params: Default::default(),
            })
        })
        .collect()
}

#[test]
fn a_study_larger_than_the_cache_keeps_no_stream_and_the_same_rows() {
    let mut config = ExperimentConfig::default();
    config.trial.duration_s = 3.0;
    config.trial.settle_s = 1.0;
    let big = Lab::new(config).unwrap();
    let one = big
        .stream(1, Synchrony::Synchronous)
        .unwrap()
        .approx_bytes();
    // Room for three streams; the study has six.
    let small = big.clone().with_stream_cache_limit(3 * one);
    let study = conditions(6);
    let kept = sweep(&big, &study, &|| {}).unwrap();
    let flat = sweep(&small, &study, &|| {}).unwrap();
    assert_eq!(kept, flat);
    // The big cache holds every stream of the study (and the one measured above).
    assert_eq!(big.stream_cache().stats().streams, 7);
    // The small one only the first stream of the study, fetched before the rest.
    assert_eq!(small.stream_cache().stats().streams, 1);
    // A study that fits is kept: a later study of the same lab finds its streams.
    let fits = conditions(2);
    let tiny = big.clone().with_stream_cache_limit(3 * one);
    sweep(&tiny, &fits, &|| {}).unwrap();
    assert_eq!(tiny.stream_cache().stats().streams, 2);
    let before = tiny.stream_cache().stats().hits;
    sweep(&tiny, &fits, &|| {}).unwrap();
    assert_eq!(tiny.stream_cache().stats().hits, before + 2);
}

#[test]
fn rows_put_in_their_slots_or_handed_on_are_the_trials_of_their_conditions() {
    let mut config = ExperimentConfig::default();
    config.trial.duration_s = 3.0;
    config.trial.settle_s = 1.0;
    let lab = Lab::new(config).unwrap();
    let study = conditions(3);
    let cancel = rhi_experiment::Cancel::never();
    // Each row against the trial of its condition run alone.
    let alone: Vec<_> = study
        .iter()
        .map(|c| {
            lab.run_trial(c, &rhi_experiment::TrialOptions::default())
                .unwrap()
                .row
        })
        .collect();
    let mut slots = vec![None; study.len()];
    rhi_experiment::sweep_into(&lab, &study, &mut slots, &|_, _| {}, &cancel).unwrap();
    let handed = std::sync::Mutex::new(vec![None; study.len()]);
    rhi_experiment::sweep_each(
        &lab,
        &study,
        &|i, row| handed.lock().unwrap()[i] = Some(row),
        &cancel,
    )
    .unwrap();
    let handed = handed.into_inner().unwrap();
    for (i, row) in alone.iter().enumerate() {
        assert_eq!(slots[i].as_ref(), Some(row), "slot {i}");
        assert_eq!(handed[i].as_ref(), Some(row), "handed {i}");
    }
    // One slot per condition, or a typed error naming them before any trial runs.
    let mut short = vec![None; study.len() - 1];
    let err = rhi_experiment::sweep_into(&lab, &study, &mut short, &|_, _| panic!("ran"), &cancel)
        .unwrap_err();
    assert!(err.to_string().contains("rows"), "{err}");
}
