//! One validation for every entry point: values that today ran
//! with exit 0 and printed nonsense, or keys that were accepted and then ignored, are
//! rejected with the key and the value.

use rhi_core::fe::{Modality, VisuoTactile};
use rhi_experiment::ExperimentError;
use rhi_experiment::human::parse_table;
use rhi_experiment::{Condition, ExperimentConfig, Lab, TrialOptions};
use rhi_sim::experimenter::Synchrony;
use rhi_sim::fake_arm::Side;

fn condition(distance_cm: f64) -> Condition {
    Condition {
        distance_cm,
        side: Side::Medial,
        modality: Modality::Both,
        synchrony: Synchrony::Synchronous,
        variant: VisuoTactile::Likelihood,
        seed: 1,
        params: Default::default(),
    }
}

#[test]
fn a_trial_outside_the_distance_range_is_rejected_naming_distance_cm() {
    let mut config = ExperimentConfig::default();
    config.trial.duration_s = 1.0;
    config.trial.settle_s = 0.5;
    let lab = Lab::new(config).unwrap();
    // In range: runs.
    assert!(
        lab.run_trial(&condition(20.0), &TrialOptions::default())
            .is_ok()
    );
    for d in [1e6, 1e-300, 0.0, -5.0, f64::NAN, f64::INFINITY] {
        match lab.run_trial(&condition(d), &TrialOptions::default()) {
            Err(ExperimentError::Config { key, reason, .. }) => {
                assert_eq!(key, "distance_cm", "{d}");
                assert!(reason.contains("[0.1, 500]"), "{reason}");
            }
            other => panic!("distance {d}: expected a configuration error, got {other:?}"),
        }
    }
}

#[test]
fn world_keys_that_every_trial_sets_are_rejected_with_the_key_to_use() {
    for (text, key, instead) in [
        ("[world]\nseed = 3\n", "world.seed", "grid.first_seed"),
        (
            "[world.fake_arm]\ndistance_cm = 30.0\n",
            "world.fake_arm.distance_cm",
            "grid.distances_cm",
        ),
        (
            "[world.fake_arm]\nside = \"lateral\"\n",
            "world.fake_arm.side",
            "grid.sides",
        ),
        (
            "[world.experimenter]\nsynchrony = \"async\"\n",
            "world.experimenter.synchrony",
            "grid.synchrony",
        ),
        (
            "[world.experimenter]\nstart_s = 2.0\n",
            "world.experimenter.start_s",
            "trial.settle_s",
        ),
    ] {
        match ExperimentConfig::from_toml_str(text, "calibrated", "study.toml") {
            Err(ExperimentError::Config { key: k, reason, .. }) => {
                assert_eq!(k, format!("study.toml: {key}"));
                assert!(reason.contains(instead), "{key}: {reason}");
            }
            other => panic!("{key}: expected a configuration error, got {other:?}"),
        }
    }
    // The defaults (e.g. a file copied from `--print-config`) are accepted.
    let printed = toml::to_string(&ExperimentConfig::default()).unwrap();
    ExperimentConfig::from_toml_str(&printed, "calibrated", "printed.toml").unwrap();
}

#[test]
fn a_human_table_with_a_nan_mean_or_no_spread_is_rejected_naming_row_and_column() {
    let header = "distance_cm,mean_mm,std_mm,df,t,p\n";
    for (row, column) in [
        ("15,NaN,27.08,19,2.46,0.024", "mean_mm"),
        ("15,14.89,0,19,2.46,0.024", "std_mm"),
        ("15,14.89,-3,19,2.46,0.024", "std_mm"),
        ("15,14.89,27.08,0,2.46,0.024", "df"),
        ("0,14.89,27.08,19,2.46,0.024", "distance_cm"),
    ] {
        let text = format!("{header}20,12.79,18.99,17,2.86,0.011\n{row}\n");
        match parse_table(&text, "human.csv") {
            Err(ExperimentError::Config { key, .. }) => {
                assert_eq!(key, format!("human.csv: row 3, column {column}"), "{row}");
            }
            other => panic!("{row}: expected a configuration error, got {other:?}"),
        }
    }
    assert_eq!(
        parse_table(&format!("{header}20,12.79,18.99,17,2.86,0.011\n"), "h")
            .unwrap()
            .len(),
        1
    );
}
