//! The calibration of SPEC.md §1 (`rhi calibrate`), for both visuo-tactile readings: one
//! run per reading, shared by two kinds of test.
//!
//! - **Evidence** (`*_fit_matches_table_1`): the fitted model reproduces every human mean
//!   drift of Table I within two of its standard errors. The expectation is the paper's
//!   human data, independent of this code.
//! - **Regression checks** (`regression_*`): re-running the calibration lands on the
//!   numbers preset `calibrated` holds (`CALIBRATED_*`, copied from an earlier run of the
//!   same command, as SPEC.md §1 asks). These are change detectors, not evidence: they
//!   fail when anything upstream of the fit changes (the skin, the world, the estimator),
//!   whether or not the change is a bug, and then say that the preset must be refitted.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use rhi::core::fe::{
    CALIBRATED_A1, CALIBRATED_B1, CALIBRATED_GATED_FUSION_A1, CALIBRATED_GATED_FUSION_B1,
    VisuoTactile,
};
use rhi::experiment::calibrate::{Calibration, CalibrationOptions, calibrate};
use rhi::experiment::{ExperimentConfig, Lab, table1};
use std::sync::OnceLock;

fn run(reading: VisuoTactile) -> Calibration {
    let mut config = ExperimentConfig::with_preset("paper").unwrap();
    config.estimator.visuo_tactile = reading;
    let lab = Lab::new(config).unwrap();
    calibrate(&lab, &table1(), &CalibrationOptions::default()).unwrap()
}

fn calibration(reading: VisuoTactile) -> &'static Calibration {
    static LIKELIHOOD: OnceLock<Calibration> = OnceLock::new();
    static GATED: OnceLock<Calibration> = OnceLock::new();
    match reading {
        VisuoTactile::Likelihood => LIKELIHOOD.get_or_init(|| run(reading)),
        VisuoTactile::GatedFusion => GATED.get_or_init(|| run(reading)),
    }
}

/// Every human mean is matched within two of its standard errors.
fn check_against_table_1(reading: VisuoTactile) {
    let result = calibration(reading);
    assert_eq!(result.points.len(), table1().len());
    for p in &result.points {
        assert!(
            p.z.abs() < 2.0,
            "{reading:?} {} cm: robot {} cm vs human {} ± {} cm (z = {})",
            p.distance_cm,
            p.robot_mean_cm,
            p.human_mean_cm,
            p.human_sem_cm,
            p.z
        );
    }
}

/// The fitted (b1, a1) equal the preset's within 0.1 %.
fn check_against_preset(reading: VisuoTactile, b1: f64, a1: f64) {
    let got: Vec<(&str, f64)> = calibration(reading)
        .params
        .iter()
        .map(|(n, v)| (n.as_str(), *v))
        .collect();
    assert_eq!(got.len(), 2);
    for ((name, value), expected) in got.iter().zip([b1, a1]) {
        assert!(
            (value / expected - 1.0).abs() < 1e-3,
            "{reading:?}: {name} = {value}, preset holds {expected}: if the change upstream \
             is intended, rerun `rhi calibrate` and update the preset (SPEC.md §1)"
        );
    }
}

#[test]
fn likelihood_fit_matches_table_1() {
    check_against_table_1(VisuoTactile::Likelihood);
}

#[test]
fn gated_fusion_fit_matches_table_1() {
    check_against_table_1(VisuoTactile::GatedFusion);
}

#[test]
fn regression_likelihood_calibration_reproduces_the_preset() {
    check_against_preset(VisuoTactile::Likelihood, CALIBRATED_B1, CALIBRATED_A1);
}

#[test]
fn regression_gated_fusion_calibration_reproduces_the_preset() {
    check_against_preset(
        VisuoTactile::GatedFusion,
        CALIBRATED_GATED_FUSION_B1,
        CALIBRATED_GATED_FUSION_A1,
    );
}
