//! Study files that asked for more than memory can hold, and bad `world.*` values, are
//! refused by the loader with the file, the key, the size and the limit.
//! Before: `[grid] seeds = 1000000000000` and `learn.samples = 100000` were
//! accepted and then aborted the process ("memory allocation failed") when the conditions
//! were listed or g_v was fitted; a bad `world.*` value was reported by `Lab::new` without
//! the file or the `world.` prefix, and a negative `world.physics.dt_s` was blamed on
//! `sensor_rate_hz`.

use rhi_core::limits::{MAX_GP_TRAINING_POINTS, MAX_TRIALS};
use rhi_experiment::ExperimentConfig;
use rhi_experiment::ExperimentError;
use rhi_sim::world::{World, WorldConfig};

/// The key, value and reason of a configuration error of `text` read as `study.toml`.
fn rejected(text: &str) -> (String, String, String) {
    match ExperimentConfig::from_toml_str(text, "calibrated", "study.toml") {
        Err(ExperimentError::Config { key, value, reason }) => (key, value, reason),
        other => panic!("{text:?}: expected a configuration error, got {other:?}"),
    }
}

#[test]
fn a_trillion_seeds_are_refused_stating_the_trials_and_the_limit() {
    let (key, value, reason) = rejected("[grid]\nseeds = 1000000000000\n");
    assert_eq!(key, "study.toml: grid.seeds");
    assert_eq!(value, "1000000000000");
    // 7 distances × 3 modalities × 2 synchronies × 10¹² seeds.
    assert!(reason.contains("42000000000000 trials"), "{reason}");
    assert!(reason.contains(&MAX_TRIALS.to_string()), "{reason}");
    // The product counts every list: 10 distances × 10⁵ seeds × the parameter values.
    let (key, _, reason) = rejected(
        "[grid]\nseeds = 100000\ndistances_cm = [10, 15]\nmodalities = [\"both\"]\n\
         synchrony = [\"sync\"]\n[grid.params]\nb1 = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]\n",
    );
    assert_eq!(key, "study.toml: grid.seeds");
    assert!(reason.contains("1200000 trials"), "{reason}");
    // At the limit it is accepted (nothing is built by the loader).
    ExperimentConfig::from_toml_str(
        "[grid]\nseeds = 1000000\ndistances_cm = [10]\nmodalities = [\"both\"]\n\
         synchrony = [\"sync\"]\n",
        "calibrated",
        "study.toml",
    )
    .unwrap();
}

#[test]
fn the_comparison_grid_is_bounded_too() {
    let (key, _, reason) = rejected("[compare]\nseeds = 1000000000000\n");
    assert_eq!(key, "study.toml: compare.seeds");
    assert!(reason.contains(&MAX_TRIALS.to_string()), "{reason}");
}

#[test]
fn a_g_v_training_set_too_large_for_memory_is_refused() {
    let (key, value, reason) = rejected("[learn]\nsamples = 100000\n");
    assert_eq!(key, "study.toml: learn.samples");
    assert_eq!(value, "100000");
    assert!(reason.contains("100000 points"), "{reason}");
    assert!(
        reason.contains(&MAX_GP_TRAINING_POINTS.to_string()),
        "{reason}"
    );
    assert!(reason.contains("GiB"), "{reason}");
}

#[test]
fn a_trial_with_too_many_ticks_is_refused() {
    // 3600 s at 20 kHz (dt 50 µs) is 72 million ticks.
    let (key, _, reason) = rejected(
        "[trial]\nduration_s = 3600.0\n[world]\nsensor_rate_hz = 20000.0\n\
         [world.physics]\ndt_s = 0.00005\n[estimator]\ndt_s = 0.00005\n",
    );
    assert_eq!(key, "study.toml: trial.duration_s");
    assert!(reason.contains("72000000 ticks"), "{reason}");
}

#[test]
fn a_bad_world_value_names_the_file_and_the_world_key() {
    for (text, key) in [
        ("[world.physics]\ndt_s = -0.005\n", "world.physics.dt_s"),
        (
            "[world.physics]\nmotor_damping = -1.0\n",
            "world.physics.motor_damping",
        ),
        ("[world]\nsensor_rate_hz = 0.0\n", "world.sensor_rate_hz"),
        (
            "[world.noise]\njoint_sd_rad = -1.0\n",
            "world.noise.joint_sd_rad",
        ),
        ("[world.camera]\nwidth_px = 0\n", "world.camera.width_px"),
        ("[world.camera]\nfx_px = -500.0\n", "world.camera.fx_px"),
        ("[world.skin]\nrings = 1\n", "world.skin.rings"),
        ("[world.skin]\nthreshold = 1.5\n", "world.skin.threshold"),
        (
            "[world]\nskin_facing = [0.0, 0.0, 0.0]\n",
            "world.skin_facing",
        ),
        (
            "[world.experimenter.stroke]\nperiod_s = -2.0\n",
            "world.experimenter.stroke.period_s",
        ),
        (
            "[world.fake_arm]\nmedial_direction = [0.0, 0.0, 1.0]\n",
            "world.fake_arm.medial_direction",
        ),
    ] {
        let (k, _, reason) = rejected(text);
        assert_eq!(k, format!("study.toml: {key}"), "{text:?}: {reason}");
    }
    // A sensor rate that needs a million physics steps per tick.
    let (k, _, reason) = rejected("[world]\nsensor_rate_hz = 1e-6\n[estimator]\ndt_s = 1e6\n");
    assert_eq!(k, "study.toml: world.sensor_rate_hz");
    assert!(reason.contains("MAX_PHYSICS_STEPS_PER_TICK"), "{reason}");
}

#[test]
fn a_negative_physics_step_is_blamed_on_dt_s_by_the_world_too() {
    let mut config = WorldConfig::default();
    config.physics.dt_s = -0.005;
    match World::new(config) {
        Err(rhi_sim::SimError::Config { key, .. }) => assert_eq!(key, "physics.dt_s"),
        other => panic!("expected a configuration error, got {other:?}"),
    }
    // A world run whose ticks would not fit in memory is refused before it starts.
    let mut world = World::new(WorldConfig::default()).unwrap();
    match world.run(usize::MAX / 2) {
        Err(rhi_sim::SimError::Core(rhi_core::CoreError::TooLarge { what, .. })) => {
            assert!(what.contains("World.run"), "{what}");
        }
        other => panic!("expected TooLarge, got {:?}", other.map(|t| t.len())),
    }
}

/// A lab with a short trial (g_v learned once per test that needs one).
fn short_lab() -> rhi_experiment::Lab {
    let mut config = ExperimentConfig::default();
    config.trial.duration_s = 1.0;
    config.trial.settle_s = 0.5;
    rhi_experiment::Lab::new(config).unwrap()
}

#[test]
fn counts_and_durations_of_a_call_are_refused_before_anything_runs() {
    let lab = short_lab();
    // `rhi calibrate --seeds 1e12` (and --evaluate, --profile, --bootstrap): before, memory
    // grew by 20 MB/s simulating a world per seed. Refused before the first world.
    let start = std::time::Instant::now();
    match rhi_experiment::calibrate::CalibrationWorlds::new(&lab, 1_000_000_000_000, 1) {
        Err(ExperimentError::Config { key, value, reason }) => {
            assert_eq!((key.as_str(), value.as_str()), ("seeds", "1000000000000"));
            assert!(
                reason.contains("1000000") && reason.contains("MAX_TRIALS"),
                "{reason}"
            );
        }
        other => panic!("expected a seeds error, got {other:?}"),
    }
    // Below the trial limit, the worlds held for the whole fit are bounded by memory:
    // every stream is at least its 240 ticks of sensations.
    match rhi_experiment::calibrate::CalibrationWorlds::new(&lab, 900_000, 1) {
        Err(ExperimentError::Config { key, reason, .. }) => {
            assert_eq!(key, "seeds");
            assert!(reason.contains("MAX_RESULT_BYTES"), "{reason}");
        }
        other => panic!("expected a seeds error, got {other:?}"),
    }
    assert!(start.elapsed() < std::time::Duration::from_secs(10));
    // A reaching trial of 10⁹ s (a 3 TB record): refused, naming the duration and the
    // ticks against MAX_TRIAL_TICKS.
    let options = rhi_experiment::protocol::ReachOptions {
        duration_s: 1e9,
        record: true,
        ..Default::default()
    };
    let action = lab.config().action.clone();
    match lab.run_reaching(&options, &action, &rhi_experiment::Cancel::never()) {
        Err(ExperimentError::Config { key, reason, .. }) => {
            assert_eq!(key, "reach.duration_s");
            assert!(
                reason.contains("20000000000 ticks") && reason.contains("1000000"),
                "{reason}"
            );
        }
        other => panic!("expected a duration error, got {other:?}"),
    }
}
