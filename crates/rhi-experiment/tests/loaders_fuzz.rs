//! The study-file (TOML) loader and the human-data (Table I) CSV loader on arbitrary and
//! mutated input: they never panic or abort, every rejection is a
//! `ExperimentError::Config` whose key starts with the name of the input, and whatever they
//! accept is valid and within rhi's limits.
//!
//! - proptest: arbitrary text; tables of known and unknown keys with values of every
//!   type (huge, negative, non-finite); the printed default configuration with random
//!   edits; CSV rows of random fields;
//! - bolero: the fuzz target `fuzz_study_loader`, a bounded random run under `cargo test`
//!   (about one second) and coverage-guided under `cargo bolero test` (see the README).

#[path = "../../rhi-sim/tests/fuzz_support/mod.rs"]
mod fuzz_support;

use proptest::prelude::*;
use rhi_core::limits::{MAX_GP_TRAINING_POINTS, MAX_TRIALS};
use rhi_experiment::ExperimentConfig;
use rhi_experiment::ExperimentError;
use rhi_experiment::human::{TABLE1_CSV, parse_table};

const ORIGIN: &str = "study.toml";

/// Loads `text` as a study file and checks the contract; returns whether it was accepted.
fn check_study(text: &str) -> bool {
    match ExperimentConfig::from_toml_str(text, "calibrated", ORIGIN) {
        Ok(config) => {
            config.validate().unwrap();
            assert!(config.grid.trial_count() <= u128::from(MAX_TRIALS));
            assert!(config.learn.samples <= MAX_GP_TRAINING_POINTS);
            true
        }
        Err(ExperimentError::Config { key, .. }) => {
            let Some(rest) = key.strip_prefix(&format!("{ORIGIN}: ")) else {
                panic!("the key names the file: {key:?}");
            };
            // `line N: grid.seeds` for what the schema or the parser refuses, `grid.seeds`
            // for a value out of range: a key either way, never only the place.
            let named = match rest.strip_prefix("line ") {
                Some(after) => after
                    .split_once(": ")
                    .filter(|(n, _)| n.parse::<usize>().is_ok())
                    .map(|(_, k)| k),
                None => Some(rest),
            };
            assert!(
                named.is_some_and(|k| !k.trim().is_empty()),
                "the refusal names no key: {key:?}\n{text}"
            );
            false
        }
        Err(other) => panic!("expected ExperimentError::Config, got {other:?}"),
    }
}

/// Refusals of a study file name the file, the line, the dotted key and the value: a
/// table of mistakes and the key each must name (the old messages read
/// `` config `study.toml: line 2` = : unknown field `seedz` `` for most of them).
#[test]
fn a_refused_study_file_names_its_line_key_and_value() {
    for (text, key, value) in [
        (
            "[grid]\nseedz = 3\n",
            "study.toml: line 2: grid.seedz",
            "seedz",
        ),
        (
            "[grid]\nseeds = \"x\"\n",
            "study.toml: line 2: grid.seeds",
            "\"x\"",
        ),
        (
            "[grid]\ndistances_cm = [15.0, \"a\"]\n",
            "study.toml: line 2: grid.distances_cm[1]",
            "\"a\"",
        ),
        ("preset = 3\n", "study.toml: line 1: preset", "3"),
        (
            "[estimator.rubber_hand]\nsigma_r = \"one\"\n",
            "study.toml: line 2: estimator.rubber_hand.sigma_r",
            "\"one\"",
        ),
        (
            "[grid]\nseeds = 1\nseeds = 2\n",
            "study.toml: line 3: grid.seeds",
            "seeds",
        ),
        ("x = = 3\n", "study.toml: line 1: x", "="),
        ("[grid\nseeds = 1\n", "study.toml: line 1: grid", ""),
    ] {
        match ExperimentConfig::from_toml_str(text, "calibrated", ORIGIN) {
            Err(ExperimentError::Config {
                key: k, value: v, ..
            }) => {
                assert_eq!((k.as_str(), v.as_str()), (key, value), "{text:?}");
            }
            other => panic!("{text:?}: expected a configuration error, got {other:?}"),
        }
    }
}

/// Parses `text` as a Table-I CSV and checks the contract.
fn check_table(text: &str) -> bool {
    match parse_table(text, "human.csv") {
        Ok(rows) => {
            assert!(!rows.is_empty());
            for r in rows {
                assert!(r.mean_mm.is_finite() && r.std_mm.is_finite() && r.std_mm > 0.0);
                assert!((0.1..=500.0).contains(&r.distance_cm) && r.df >= 1, "{r:?}");
            }
            true
        }
        Err(ExperimentError::Config { key, .. }) => {
            assert!(
                key.starts_with("human.csv"),
                "the key names the file: {key:?}"
            );
            false
        }
        Err(other) => panic!("expected ExperimentError::Config, got {other:?}"),
    }
}

fn printed_default() -> String {
    toml::to_string(&ExperimentConfig::default()).unwrap()
}

/// A TOML value of any type, with the numbers that break things.
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<i64>().prop_map(|v| v.to_string()),
        (0u64..=u64::MAX).prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| {
            if v.is_nan() {
                "nan".to_owned()
            } else if v.is_infinite() {
                if v > 0.0 {
                    "inf".to_owned()
                } else {
                    "-inf".to_owned()
                }
            } else {
                format!("{v:e}")
            }
        }),
        prop::sample::select(vec![
            "0",
            "-1",
            "1",
            "2",
            "0.0",
            "-0.005",
            "1e-300",
            "1e300",
            "nan",
            "-inf",
            "true",
            "\"sync\"",
            "\"both\"",
            "\"lateral\"",
            "\"bogus\"",
            "[]",
            "[1.0, 2.0]",
            "[\"both\"]",
            "[0.0, 0.0, 0.0]",
            "1000000000000",
            "100000",
            "{}",
        ])
        .prop_map(str::to_owned),
    ]
}

/// A key of some table of the study file (or a misspelt one).
fn section_and_key() -> impl Strategy<Value = (String, String)> {
    let sections = vec![
        "",
        "grid",
        "grid.params",
        "world",
        "world.physics",
        "world.camera",
        "world.skin",
        "world.noise",
        "world.experimenter",
        "world.experimenter.stroke",
        "world.fake_arm",
        "world.arm",
        "learn",
        "learn.trajectory",
        "trial",
        "estimator",
        "compare",
        "compare.bci",
        "bogus",
    ];
    let keys = vec![
        "preset",
        "seeds",
        "first_seed",
        "distances_cm",
        "sides",
        "modalities",
        "synchrony",
        "variants",
        "b1",
        "a1",
        "sigma_v",
        "dt_s",
        "sensor_rate_hz",
        "width_px",
        "fx_px",
        "rings",
        "threshold",
        "joint_sd_rad",
        "period_s",
        "distance_cm",
        "medial_direction",
        "fixed_pose_rad",
        "samples",
        "components",
        "frequency_hz",
        "duration_s",
        "settle_s",
        "initial_error_rad",
        "stimulation_s",
        "fe_window_s",
        "p_common",
        "seed",
        "urdf",
        "skin_facing",
        "motor_damping",
        "nonsense",
    ];
    (prop::sample::select(sections), prop::sample::select(keys))
        .prop_map(|(s, k)| (s.to_owned(), k.to_owned()))
}

fn study_file() -> impl Strategy<Value = String> {
    prop::collection::vec((section_and_key(), value()), 0..8).prop_map(|entries| {
        let mut text = String::new();
        for ((section, key), value) in entries {
            if !section.is_empty() {
                text.push_str(&format!("[{section}]\n"));
            }
            text.push_str(&format!("{key} = {value}\n"));
        }
        text
    })
}

#[test]
fn the_seed_documents_load() {
    assert!(check_study(&printed_default()));
    assert!(check_table(TABLE1_CSV));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_is_rejected_naming_the_file(text in "\\PC{0,200}") {
        check_study(&text);
        check_table(&text);
    }

    #[test]
    fn random_keys_and_values_are_accepted_only_when_valid(text in study_file()) {
        check_study(&text);
    }

    #[test]
    fn the_printed_configuration_with_random_edits(
        edits in prop::collection::vec((any::<u8>(), any::<u16>(), any::<u8>()), 1..10)
    ) {
        let mut doc = printed_default().into_bytes();
        for (op, pos, arg) in edits {
            fuzz_support::apply(&mut doc, op, pos, arg);
        }
        check_study(&String::from_utf8_lossy(&doc));
    }

    #[test]
    fn human_tables_of_random_fields(
        rows in prop::collection::vec(
            prop::collection::vec(
                prop_oneof![
                    any::<f64>().prop_map(|v| v.to_string()),
                    any::<i64>().prop_map(|v| v.to_string()),
                    prop::sample::select(vec!["", "NaN", "inf", "-0", "15", "0.024", "x", "\"", "1e999"])
                        .prop_map(str::to_owned),
                ],
                0..8,
            ),
            0..6,
        ),
        header in prop::sample::select(vec![
            "distance_cm,mean_mm,std_mm,df,t,p",
            "distance_cm,mean_mm,std_mm,df",
            "mean_mm,distance_cm,std_mm,df,t,p",
            "",
        ]),
    ) {
        let mut text = format!("{header}\n");
        for row in rows {
            text.push_str(&row.join(","));
            text.push('\n');
        }
        check_table(&text);
    }

    #[test]
    fn table_one_with_random_edits(
        edits in prop::collection::vec((any::<u8>(), any::<u16>(), any::<u8>()), 1..8)
    ) {
        let mut doc = TABLE1_CSV.as_bytes().to_vec();
        for (op, pos, arg) in edits {
            fuzz_support::apply(&mut doc, op, pos, arg);
        }
        check_table(&String::from_utf8_lossy(&doc));
    }
}

/// The fuzz target: see `fuzz_support`. Bounded under `cargo test` (bolero's default of
/// one second of random inputs, or `BOLERO_RANDOM_ITERATIONS`).
#[test]
fn fuzz_study_loader() {
    let seed = printed_default();
    bolero::check!().for_each(|input: &[u8]| {
        check_study(&fuzz_support::document(&seed, input));
    });
}

/// The Table I loader's fuzz target.
#[test]
fn fuzz_human_table_loader() {
    bolero::check!().for_each(|input: &[u8]| {
        check_table(&fuzz_support::document(TABLE1_CSV, input));
    });
}
