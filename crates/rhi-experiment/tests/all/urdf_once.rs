//! A study reads its URDF once: a lab built from a URDF file keeps
//! running sweeps over new seeds after the file is deleted. Before, every world of a sweep
//! read the file again, so deleting it mid-sweep aborted the sweep.

use rhi_experiment::{ExperimentConfig, Lab, sweep};
use std::path::PathBuf;

#[test]
fn a_lab_runs_new_worlds_after_its_urdf_file_is_gone() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("urdf_once");
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("ur5.urdf");
    std::fs::write(&urdf, rhi_sim::robot::UR5_URDF).unwrap();

    let mut config = ExperimentConfig::with_preset("calibrated").unwrap();
    config.world.urdf = Some(urdf.clone());
    config.grid.distances_cm = vec![15.0];
    config.grid.seeds = 1;
    let lab = Lab::new(config.clone()).unwrap();
    let before = sweep(&lab, &lab.config().grid.conditions(), &|| {}).unwrap();

    std::fs::remove_file(&urdf).unwrap();
    // New seeds: new worlds, none of them cached.
    let mut later = lab.config().grid.clone();
    later.first_seed = 50;
    let after = sweep(&lab, &later.conditions(), &|| {}).unwrap();
    assert_eq!(after.len(), before.len());
    assert!(after.iter().all(|r| r.drift_cm.is_finite()));

    // The same numbers as a lab of the project's own (identical) UR5 text.
    let mut own = config;
    own.world.urdf = None;
    let own = Lab::new(own).unwrap();
    assert_eq!(sweep(&own, &later.conditions(), &|| {}).unwrap(), after);
}
