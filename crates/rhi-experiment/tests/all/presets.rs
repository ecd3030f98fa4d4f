//! The presets are data (`data/presets.toml`): each is the paper's estimator with its
//! documented keys changed and nothing else, its fitted values belong to a reading, and
//! every route to a reading gets that reading's fit.

use rhi_core::fe::{EstimatorConfig, VisuoTactile};
use rhi_experiment::{ExperimentConfig, ExperimentError, Readout, presets};

const READINGS: [VisuoTactile; 2] = [VisuoTactile::Likelihood, VisuoTactile::GatedFusion];

#[test]
fn the_shipped_presets_parse_and_make_valid_estimators() {
    let names = presets::names().unwrap();
    for name in [
        "calibrated",
        "calibrated-cycle-mean",
        "calibrated-localisation",
        "paper",
        "slow",
    ] {
        assert!(names.contains(&name), "{name} missing from {names:?}");
    }
    for name in &names {
        for reading in READINGS {
            presets::estimator(name, reading)
                .unwrap()
                .validate()
                .unwrap();
        }
    }
}

/// A preset changes the paper's estimator (SPEC.md §1) only in the reading, the fitted b1
/// and a1, and (preset `slow`) the slow level with its documented defaults: κ = 0.02/s,
/// σ_b = 20 rad².
#[test]
fn a_preset_is_the_paper_s_estimator_with_its_fit() {
    for name in presets::names().unwrap() {
        let preset = presets::get(name).unwrap();
        for reading in READINGS {
            let e = preset.estimator(reading).unwrap();
            let (b1, a1) = match preset.fit(reading) {
                Some(f) => (f.b1, f.a1),
                None => (0.001 / (0.0016 * 0.0016), 1.0),
            };
            let slow = (name == "slow").then_some(rhi_core::fe::SlowLevel {
                kappa: 0.02,
                sigma_b: 20.0,
            });
            let expected = EstimatorConfig {
                b1,
                a1,
                visuo_tactile: reading,
                slow,
                ..EstimatorConfig::paper()
            };
            assert!((e.b1 - expected.b1).abs() < 1e-9, "{name} {reading:?}");
            assert_eq!(
                EstimatorConfig { b1: e.b1, ..e },
                EstimatorConfig {
                    b1: e.b1,
                    ..expected
                },
                "{name} {reading:?}"
            );
        }
    }
}

/// The fitted presets' χ² are those the README and SPEC.md print for them, and a fit
/// that Table I rejects (χ² above 9.49, the 95 % point of χ²(4)) is the localisation one.
#[test]
fn the_fits_carry_their_chi2() {
    for (name, reading, chi2) in [
        ("calibrated", VisuoTactile::Likelihood, 1.70),
        ("calibrated", VisuoTactile::GatedFusion, 1.69),
        ("calibrated-cycle-mean", VisuoTactile::Likelihood, 1.80),
        ("calibrated-localisation", VisuoTactile::Likelihood, 16.4),
        ("calibrated-localisation", VisuoTactile::GatedFusion, 11.6),
    ] {
        let fit = presets::get(name).unwrap().fit(reading).copied().unwrap();
        assert!(
            (fit.chi2 - chi2).abs() < 0.05,
            "{name} {reading:?}: {fit:?}"
        );
    }
    assert!(
        presets::get("paper")
            .unwrap()
            .fit(VisuoTactile::Likelihood)
            .is_none()
    );
}

/// The presets fitted under a read-out make it the trial's default.
#[test]
fn a_preset_fitted_under_a_read_out_sets_it() {
    for (name, readout) in [
        ("paper", Readout::End),
        ("calibrated", Readout::End),
        ("calibrated-cycle-mean", Readout::CycleMean),
        ("calibrated-localisation", Readout::Localisation),
        ("slow", Readout::End),
    ] {
        let config = ExperimentConfig::with_preset(name).unwrap();
        assert_eq!(config.trial.readout, readout, "{name}");
        assert_eq!(config.preset, name);
    }
}

/// The default experiment is preset `calibrated-cycle-mean` (as its documentation says:
/// the fit that does not hang on the instant a trial ends), likelihood reading, read out as
/// the cycle mean it was fitted under.
#[test]
fn the_default_experiment_is_calibrated_cycle_mean() {
    let fit = presets::get("calibrated-cycle-mean")
        .unwrap()
        .fit(VisuoTactile::Likelihood)
        .copied()
        .unwrap();
    let config = ExperimentConfig::default();
    assert_eq!(config.preset, "calibrated-cycle-mean");
    assert_eq!(config.trial.readout, Readout::CycleMean);
    assert_eq!((config.estimator.b1, config.estimator.a1), (fit.b1, fit.a1));
    assert_eq!(
        config,
        ExperimentConfig::with_preset("calibrated-cycle-mean").unwrap()
    );
}

#[test]
fn an_unknown_preset_names_the_known_ones() {
    match presets::get("papr") {
        Err(ExperimentError::Config { key, value, reason }) => {
            assert_eq!((key.as_str(), value.as_str()), ("preset", "papr"));
            for name in presets::names().unwrap() {
                assert!(reason.contains(name), "{reason}");
            }
        }
        other => panic!("{other:?}"),
    }
}

/// A trial of the other reading gets that reading's fit while the configuration holds the
/// preset's own values, and keeps values the user set.
#[test]
fn a_trial_of_the_other_reading_gets_its_fit() {
    let config = ExperimentConfig::default();
    let gated = presets::get("calibrated-cycle-mean")
        .unwrap()
        .fit(VisuoTactile::GatedFusion)
        .copied()
        .unwrap();
    let e = config.estimator_for(VisuoTactile::GatedFusion);
    assert_eq!((e.b1, e.a1), (gated.b1, gated.a1));
    let mut mine = config.clone();
    mine.estimator.b1 = 50.0;
    let e = mine.estimator_for(VisuoTactile::GatedFusion);
    assert_eq!(e.b1, 50.0);
}

/// Choosing the reading by the study file's key gets the same estimator as choosing it for
/// the trial (`--variant`, a condition's variant): the preset's fit for that reading, for
/// every preset; a file's own b1 still wins.
#[test]
fn the_reading_s_key_in_a_file_gets_its_fit() {
    for name in presets::names().unwrap() {
        let base = ExperimentConfig::with_preset(name).unwrap();
        for reading in READINGS {
            let key = rhi_experiment::serde_name(&reading);
            let text = format!("[estimator]\nvisuo_tactile = \"{key}\"\n");
            let file = ExperimentConfig::from_toml_str(&text, name, "study.toml").unwrap();
            assert_eq!(file.estimator.visuo_tactile, reading);
            assert_eq!(
                file.estimator,
                base.estimator_for(reading),
                "{name} {reading:?}"
            );
        }
    }
    let text = "[estimator]\nvisuo_tactile = \"gated_fusion\"\nb1 = 50.0\n";
    let mine = ExperimentConfig::from_toml_str(text, "calibrated", "study.toml").unwrap();
    assert_eq!(mine.estimator.b1, 50.0);
    let gated = presets::get("calibrated")
        .unwrap()
        .fit(VisuoTactile::GatedFusion)
        .copied()
        .unwrap();
    assert_eq!(mine.estimator.a1, gated.a1);
}
