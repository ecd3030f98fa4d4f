//! `rhi timecourse`: each row is the drift of the trial it names, run
//! independently through `Lab::run_trial` with that read-out and stimulation length (bit
//! for bit, also for the rows the time course reads from the record of a longer trial:
//! `end` and `cycle_mean`, a stimulation shorter than one stroke period among them), and
//! the summary is the mean and SD of its rows.

use rhi_core::fe::Modality;
use rhi_experiment::config::{Condition, Readout};
use rhi_experiment::timecourse::{TimecourseOptions, timecourse};
use rhi_experiment::{Cancel, ExperimentConfig, Lab, TrialOptions};
use rhi_sim::experimenter::Synchrony;

#[test]
fn rows_are_their_trials_and_the_summary_their_mean() {
    let lab = Lab::new(ExperimentConfig::with_preset("calibrated").unwrap()).unwrap();
    let options = TimecourseOptions {
        stimulation_s: vec![6.0, 1.5, 3.0],
        readouts: vec![Readout::End, Readout::CycleMean, Readout::Localisation],
        synchrony: vec![Synchrony::Synchronous, Synchrony::Asynchronous],
        seeds: 2,
        first_seed: 4,
        distance_cm: 20.0,
    };
    let (rows, points) = timecourse(&lab, &options, &|| {}, &Cancel::never()).unwrap();
    assert_eq!(rows.len(), 3 * 3 * 2 * 2);
    for r in &rows {
        let mut config = lab.config().clone();
        config.trial.readout = r.readout;
        config.trial.duration_s = config.trial.settle_s + r.stimulation_s;
        let trial_lab = Lab::new(config).unwrap();
        let c = Condition {
            distance_cm: 20.0,
            side: Default::default(),
            modality: Modality::Both,
            synchrony: r.synchrony,
            variant: trial_lab.config().estimator.visuo_tactile,
            seed: r.seed,
            params: Default::default(),
        };
        let row = trial_lab
            .run_trial(&c, &TrialOptions::default())
            .unwrap()
            .row;
        assert_eq!(row.drift_cm, r.drift_cm, "{r:?}");
        assert_eq!(row.readout, r.readout);
    }
    assert_eq!(points.len(), 3 * 3 * 2);
    for p in &points {
        let v: Vec<f64> = rows
            .iter()
            .filter(|r| {
                r.readout == p.readout
                    && r.synchrony == p.synchrony
                    && r.stimulation_s == p.stimulation_s
            })
            .map(|r| r.drift_cm)
            .collect();
        assert_eq!(p.n, 2);
        let mean = (v[0] + v[1]) / 2.0;
        let sd = (v[0] - v[1]).abs() / 2f64.sqrt();
        assert!((p.drift_mean_cm - mean).abs() < 1e-12);
        assert!((p.drift_sd_cm - sd).abs() < 1e-12);
    }
}

#[test]
fn bad_grids_are_named() {
    let lab = Lab::new(ExperimentConfig::with_preset("calibrated").unwrap()).unwrap();
    for (options, key) in [
        (
            TimecourseOptions {
                stimulation_s: vec![0.0],
                ..TimecourseOptions::default()
            },
            "timecourse.stimulation_s",
        ),
        (
            TimecourseOptions {
                readouts: vec![],
                ..TimecourseOptions::default()
            },
            "timecourse.readouts",
        ),
        (
            TimecourseOptions {
                seeds: 0,
                ..TimecourseOptions::default()
            },
            "timecourse.seeds",
        ),
        (
            TimecourseOptions {
                distance_cm: -1.0,
                ..TimecourseOptions::default()
            },
            "timecourse.distance_cm",
        ),
    ] {
        let e = timecourse(&lab, &options, &|| {}, &Cancel::never())
            .unwrap_err()
            .to_string();
        assert!(e.contains(key), "{e}");
    }
}
