//! Model-parameter sweeps (`[grid.params]`): the study file's keys are checked and named in
//! errors, an override gives the same trial as a lab configured with that value, and the
//! sweep's world replay still equals lone trials.

use rhi_core::fe::Param;
use rhi_experiment::ExperimentError;
use rhi_experiment::{
    Condition, EstimatorParams, ExperimentConfig, Lab, TrialOptions, summarise, sweep, write_csv,
};
use std::sync::OnceLock;

/// Short trials: 1 s settling, 2 s of stroking.
const SHORT: &str = "[trial]\nduration_s = 3.0\nsettle_s = 1.0\n";

fn config(extra: &str) -> Result<ExperimentConfig, ExperimentError> {
    ExperimentConfig::from_toml_str(&format!("{SHORT}{extra}"), "calibrated", "study.toml")
}

fn lab() -> &'static Lab {
    static LAB: OnceLock<Lab> = OnceLock::new();
    LAB.get_or_init(|| Lab::new(config("").unwrap()).unwrap())
}

fn config_error(extra: &str) -> (String, String, String) {
    match config(extra) {
        Err(ExperimentError::Config { key, value, reason }) => (key, value, reason),
        other => panic!("expected a configuration error, got {other:?}"),
    }
}

#[test]
fn a_study_file_expands_every_parameter_combination() {
    let c = config(
        "[grid]\ndistances_cm = [15.0]\nmodalities = [\"both\"]\nsynchrony = [\"synchronous\"]\n\
         seeds = 2\n[grid.params]\nb1 = [30.0, 90.0]\n\"estimator.a2\" = [0.5, 1.0, 2.0]\n",
    )
    .unwrap();
    let conditions = c.grid.conditions();
    // 2 b1 × 3 a2 × 2 seeds, written out by hand in the documented order (keys sorted:
    // "b1" < "estimator.a2", the first varying slowest; the seed fastest).
    let mut expected = Vec::new();
    for b1 in [30.0, 90.0] {
        for a2 in [0.5, 1.0, 2.0] {
            for seed in [1, 2] {
                expected.push((b1, a2, seed));
            }
        }
    }
    let got: Vec<(f64, f64, u64)> = conditions
        .iter()
        .map(|c| {
            (
                c.params.get(Param::B1).unwrap(),
                c.params.get(Param::A2).unwrap(),
                c.seed,
            )
        })
        .collect();
    assert_eq!(got, expected);
    assert!(conditions.iter().all(|c| c.params.get(Param::A1).is_none()));
}

#[test]
fn unknown_world_and_out_of_range_parameters_are_named_with_the_file() {
    let (key, _, reason) = config_error("[grid.params]\nb3 = [1.0]\n");
    assert_eq!(key, "study.toml: grid.params.b3");
    assert!(
        reason.contains("b1") && reason.contains("lambda"),
        "{reason}"
    );

    let (key, _, reason) = config_error("[grid.params]\n\"world.seed\" = [1.0, 2.0]\n");
    assert_eq!(key, "study.toml: grid.params.world.seed");
    assert!(reason.contains("simulated world"), "{reason}");

    let (key, _, reason) = config_error("[grid.params]\n\"learn.samples\" = [20.0]\n");
    assert_eq!(key, "study.toml: grid.params.learn.samples");
    assert!(reason.contains("g_v"), "{reason}");

    let (key, value, _) = config_error("[grid.params]\nb1 = [30.0, -1.0]\n");
    assert_eq!(
        (key.as_str(), value.as_str()),
        ("study.toml: grid.params.b1", "-1")
    );

    let (key, value, _) = config_error("[grid.params]\nb1 = []\n");
    assert_eq!(
        (key.as_str(), value.as_str()),
        ("study.toml: grid.params.b1", "[]")
    );

    let (key, _, reason) = config_error("[grid.params]\nb1 = [30.0]\n\"estimator.b1\" = [40.0]\n");
    assert!(key.ends_with("grid.params.estimator.b1"), "{key}");
    assert!(reason.contains("twice"), "{reason}");

    // A wrong type is reported by the schema check with its line.
    let (key, _, _) = config_error("[grid.params]\nb1 = \"thirty\"\n");
    assert!(key.starts_with("study.toml: line"), "{key}");
}

#[test]
fn an_override_equals_a_lab_configured_with_that_value() {
    let base = lab();
    let mut changed = base.config().clone();
    changed.estimator.b1 = 30.0;
    changed.estimator.lambda = 0.5;
    let reference = Lab::with_gv(changed, base.gv().clone()).unwrap();
    let condition = Condition {
        distance_cm: 15.0,
        side: Default::default(),
        modality: rhi_core::fe::Modality::Both,
        synchrony: rhi_sim::experimenter::Synchrony::Synchronous,
        variant: rhi_core::fe::VisuoTactile::Likelihood,
        seed: 3,
        params: EstimatorParams::default(),
    };
    let overridden = Condition {
        params: {
            let mut p = EstimatorParams::default();
            p.insert(Param::B1, 30.0);
            p.insert(Param::Lambda, 0.5);
            p
        },
        ..condition
    };
    let options = TrialOptions::default();
    let a = base.run_trial(&overridden, &options).unwrap();
    let b = reference.run_trial(&condition, &options).unwrap();
    assert_eq!(a.belief_rad, b.belief_rad);
    assert_eq!(a.row.drift_cm.to_bits(), b.row.drift_cm.to_bits());
    // The override took effect: the lab's own b1 gives another drift.
    let own = base.run_trial(&condition, &options).unwrap();
    assert_ne!(own.row.drift_cm, a.row.drift_cm);
    assert_eq!(a.row.params.get(Param::B1), Some(30.0));
}

#[test]
fn a_parameter_sweep_replays_the_world_and_equals_lone_trials() {
    let lab = lab();
    let mut grid = lab.config().grid.clone();
    grid.distances_cm = vec![15.0, 30.0];
    grid.modalities = vec![rhi_core::fe::Modality::Both];
    grid.seeds = 2;
    grid.params.insert("b1".to_owned(), vec![20.0, 64.5, 120.0]);
    grid.validate().unwrap();
    let conditions = grid.conditions();
    assert_eq!(conditions.len(), 2 * 2 * 3 * 2);
    let rows = sweep(lab, &conditions, &|| {}).unwrap();
    for (c, row) in conditions.iter().zip(&rows) {
        let alone = lab.run_trial(c, &TrialOptions::default()).unwrap().row;
        assert_eq!(&alone, row, "{c:?}");
    }
    // Synchronous drift rises with the gain of the visuo-tactile term (SPEC.md §5).
    let summaries = summarise(&rows);
    let sync_15: Vec<f64> = summaries
        .iter()
        .filter(|s| {
            s.distance_cm == 15.0 && s.synchrony == rhi_sim::experimenter::Synchrony::Synchronous
        })
        .map(|s| s.drift_mean_cm)
        .collect();
    assert_eq!(sync_15.len(), 3);
    assert!(
        sync_15[0] < sync_15[1] && sync_15[1] < sync_15[2],
        "{sync_15:?}"
    );

    // The table carries the parameter as a column right after the seed.
    let path = std::env::temp_dir().join(format!("rhi_grid_params_{}.csv", std::process::id()));
    write_csv(&rows, &path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    assert_eq!(&header[5..8], &["seed", "b1", "drift_cm"]);
    let first: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(first[6].parse::<f64>().unwrap(), 20.0);
}

#[test]
fn rows_without_parameters_keep_the_old_columns() {
    let mut grid = lab().config().grid.clone();
    grid.distances_cm = vec![20.0];
    grid.modalities = vec![rhi_core::fe::Modality::Proprioception];
    grid.synchrony = vec![rhi_sim::experimenter::Synchrony::Asynchronous];
    grid.seeds = 1;
    let rows = sweep(lab(), &grid.conditions(), &|| {}).unwrap();
    let json = serde_json::to_value(&rows[0]).unwrap();
    let keys: Vec<&String> = json.as_object().unwrap().keys().collect();
    // The twelve columns of before, then the read-out, the illusion index, the visual
    // drift and the estimator's b1 and a1 last.
    assert_eq!(keys.len(), 17);
    assert_eq!(keys[12].as_str(), "readout");
    assert_eq!(keys[13].as_str(), "illusion_index");
    assert_eq!(keys[14].as_str(), "visual_drift_cm");
    assert_eq!(keys[15].as_str(), "estimator_b1");
    assert_eq!(keys.last().map(|k| k.as_str()), Some("estimator_a1"));
    assert!(json.get("b1").is_none());
}

#[test]
fn toml_errors_point_at_the_line_of_the_key() {
    // SHORT holds lines 1-3; the table header is line 4, the misspelt key line 5.
    let (key, _, reason) = config_error("[compare]\nseedz = 3\n");
    assert!(key.contains("study.toml: line 5"), "{key}: {reason}");
    assert!(reason.contains("seedz"), "{reason}");
    // A wrong type on the first line of the file.
    match ExperimentConfig::from_toml_str("preset = 3\n", "calibrated", "study.toml") {
        Err(ExperimentError::Config { key, .. }) => assert!(key.contains("line 1"), "{key}"),
        other => panic!("expected a configuration error, got {other:?}"),
    }
}
