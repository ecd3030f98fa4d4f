//! A grid's conditions computed from their index (`GridConditions`), a sweep over them
//! (`sweep_set`) and the summary of rows that are not held (`Summariser`): the same
//! conditions as the grid's listing, the same rows as each trial run alone, the same
//! means and SDs as `mean_sd` of each group's values.

use rhi_core::fe::{Modality, VisuoTactile};
use rhi_experiment::{
    Conditions, ExperimentConfig, Grid, GridConditions, Lab, StreamKey, Subset, Summariser,
    TrialOptions, TrialRow, mean_sd, stream_groups, sweep_set,
};
use rhi_sim::experimenter::Synchrony;
use rhi_sim::fake_arm::Side;
use std::collections::BTreeMap;

/// A grid with every axis longer than one, a repeated synchrony level and side (two
/// entries of the list, one world stream), and two swept parameters.
fn grid() -> Grid {
    Grid {
        distances_cm: vec![12.0, 27.5],
        sides: vec![Side::Medial, Side::Lateral, Side::Medial],
        modalities: vec![Modality::Both, Modality::Proprioception],
        synchrony: vec![
            Synchrony::Asynchronous,
            Synchrony::Synchronous,
            Synchrony::Asynchronous,
        ],
        variants: vec![VisuoTactile::Likelihood, VisuoTactile::GatedFusion],
        seeds: 3,
        first_seed: u64::MAX - 1,
        params: BTreeMap::from([
            ("b1".to_owned(), vec![30.0, 90.0]),
            ("estimator.a1".to_owned(), vec![0.5, 2.0, 3.0]),
        ]),
    }
}

#[test]
fn each_index_is_the_condition_the_grid_lists_there_and_the_groups_are_its_streams() {
    let grid = grid();
    let listed = grid.conditions();
    let by_index = GridConditions::new(&grid).unwrap();
    assert_eq!(by_index.len(), listed.len());
    assert_eq!(listed.len(), 2 * 3 * 2 * 3 * 2 * 6 * 3);
    for (i, c) in listed.iter().enumerate() {
        assert_eq!(by_index.condition(i), *c, "condition {i}");
    }
    // The groups are the listing's stream groups: same members, same order.
    let keys: Vec<StreamKey> = listed.iter().map(StreamKey::of).collect();
    let expected = stream_groups(&keys);
    assert_eq!(by_index.group_count(), expected.len());
    for (g, members) in expected.iter().enumerate() {
        assert_eq!(by_index.group(g).as_ref(), members.as_slice(), "group {g}");
    }
    // Two synchrony levels (the repeated one a single stream) × 3 seeds, the seeds
    // wrapping past u64::MAX.
    assert_eq!(expected.len(), 6);
    assert_eq!(by_index.condition(2).seed, 0);
    // A subset keeps the indices of the whole and groups them by stream.
    let picked = [5, 1, 400, 2, 7];
    let subset = Subset::new(&by_index, &picked);
    let mut seen: Vec<usize> = (0..subset.group_count())
        .flat_map(|g| subset.group(g).into_owned())
        .collect();
    seen.sort_unstable();
    assert_eq!(seen, [1, 2, 5, 7, 400]);
    for g in 0..subset.group_count() {
        let group = subset.group(g);
        let key = StreamKey::of(&listed[group[0]]);
        assert!(group.iter().all(|&i| StreamKey::of(&listed[i]) == key));
    }
    // An empty list is refused before anything is computed.
    let mut empty = grid.clone();
    empty.sides.clear();
    assert!(GridConditions::new(&empty).is_err());
}

#[test]
fn a_sweep_of_the_grid_by_index_gives_each_condition_its_own_trial() {
    let mut config = ExperimentConfig::default();
    config.trial.duration_s = 2.5;
    config.trial.settle_s = 1.0;
    let lab = Lab::new(config).unwrap();
    let grid = Grid {
        distances_cm: vec![10.0, 35.0],
        sides: vec![Side::Lateral],
        modalities: vec![Modality::Both, Modality::VisuoTactile],
        synchrony: vec![Synchrony::Synchronous, Synchrony::Synchronous],
        variants: vec![VisuoTactile::Likelihood],
        seeds: 2,
        first_seed: 41,
        params: BTreeMap::new(),
    };
    let by_index = GridConditions::new(&grid).unwrap();
    let rows = std::sync::Mutex::new(vec![None; by_index.len()]);
    sweep_set(
        &lab,
        &by_index,
        &|i, row| {
            let mut rows = rows.lock().unwrap();
            assert!(rows[i].is_none(), "row {i} twice");
            rows[i] = Some(row);
        },
        &rhi_experiment::Cancel::never(),
    )
    .unwrap();
    for (i, (c, row)) in grid
        .conditions()
        .iter()
        .zip(rows.into_inner().unwrap())
        .enumerate()
    {
        let alone = lab.run_trial(c, &TrialOptions::default()).unwrap().row;
        assert_eq!(row, Some(alone), "condition {i}");
    }
}

/// A row with only what the summary reads set.
fn row(distance_cm: f64, seed: u64, drift_cm: f64, visual_drift_cm: f64) -> TrialRow {
    TrialRow {
        distance_cm,
        side: Side::Medial,
        modality: Modality::Both,
        synchrony: Synchrony::Synchronous,
        variant: VisuoTactile::Likelihood,
        seed,
        params: Default::default(),
        drift_cm,
        relative_drift: drift_cm / distance_cm,
        settle_error_rad: 0.0,
        tactile_onsets: 0,
        visual_onsets: 0,
        duration_s: 12.0,
        readout: rhi_experiment::Readout::End,
        illusion_index: f64::NAN,
        visual_drift_cm,
        estimator_b1: f64::NAN,
        estimator_a1: f64::NAN,
    }
}

#[test]
fn the_summary_of_rows_given_twice_is_mean_sd_of_each_groups_values() {
    // Three groups interleaved (not consecutive), one of a single row, values of very
    // different sizes so that the order of the sums matters.
    let mut rows = Vec::new();
    let values = [1.0e16, 1.0, -1.0e16, 0.1, 0.2, 0.3, 7.0, 1.0 / 3.0];
    for (k, v) in values.iter().enumerate() {
        rows.push(row(15.0, k as u64, *v, f64::NAN));
        rows.push(row(20.0, k as u64, v * 0.5 + 0.01, v - 0.7));
    }
    rows.insert(5, row(40.0, 99, 2.5, 0.5));
    let mut summary = Summariser::default();
    rows.iter().for_each(|r| summary.add(r));
    rows.iter().for_each(|r| summary.deviation(r));
    let summaries = summary.finish();
    assert_eq!(
        summaries.iter().map(|s| s.distance_cm).collect::<Vec<_>>(),
        [15.0, 20.0, 40.0]
    );
    for s in &summaries {
        let group: Vec<&TrialRow> = rows
            .iter()
            .filter(|r| r.distance_cm == s.distance_cm)
            .collect();
        let (mean, sd) = mean_sd(&group.iter().map(|r| r.drift_cm).collect::<Vec<_>>());
        let (vmean, vsd) = mean_sd(&group.iter().map(|r| r.visual_drift_cm).collect::<Vec<_>>());
        assert_eq!(s.n, group.len());
        assert_eq!(
            s.drift_mean_cm.to_bits(),
            mean.to_bits(),
            "{}",
            s.distance_cm
        );
        assert_eq!(s.drift_sd_cm.to_bits(), sd.to_bits(), "{}", s.distance_cm);
        assert_eq!(s.relative_mean.to_bits(), (mean / s.distance_cm).to_bits());
        assert_eq!(s.relative_sd.to_bits(), (sd / s.distance_cm).to_bits());
        assert_eq!(s.visual_drift_mean_cm.is_nan(), vmean.is_nan());
        if !vmean.is_nan() {
            assert_eq!(s.visual_drift_mean_cm.to_bits(), vmean.to_bits());
            assert_eq!(s.visual_drift_sd_cm.to_bits(), vsd.to_bits());
        }
    }
    // The single row's SD is 0, as mean_sd's.
    assert_eq!(summaries[2].drift_sd_cm, 0.0);
}

#[test]
fn the_summary_groups_by_equality_of_its_columns() {
    // Equal columns group together (a zero of either sign is one value, as `==` says);
    // a NaN equals nothing, so each row with one is a group of its own.
    let with_b1 = |distance_cm: f64, b1: f64, drift_cm: f64| {
        let mut r = row(distance_cm, 1, drift_cm, f64::NAN);
        r.params.set("b1", b1).unwrap();
        r
    };
    let rows = [
        with_b1(15.0, 0.0, 1.0),
        with_b1(15.0, -0.0, 2.0),
        with_b1(f64::NAN, 3.0, 3.0),
        with_b1(f64::NAN, 3.0, 4.0),
        with_b1(15.0, 3.0, 5.0),
        with_b1(15.0, 0.0, 6.0),
    ];
    let mut summary = Summariser::default();
    rows.iter().for_each(|r| summary.add(r));
    rows.iter().for_each(|r| summary.deviation(r));
    let summaries = summary.finish();
    let n: Vec<usize> = summaries.iter().map(|s| s.n).collect();
    assert_eq!(n, [3, 1, 1, 1]);
    let (mean, sd) = mean_sd(&[1.0, 2.0, 6.0]);
    assert_eq!(summaries[0].drift_mean_cm.to_bits(), mean.to_bits());
    assert_eq!(summaries[0].drift_sd_cm.to_bits(), sd.to_bits());
    assert_eq!(
        [
            summaries[1].drift_mean_cm,
            summaries[2].drift_mean_cm,
            summaries[3].drift_mean_cm
        ],
        [3.0, 4.0, 5.0]
    );
}
