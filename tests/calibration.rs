//! The calibration of SPEC.md §1: re-running it lands on the numbers preset `calibrated`
//! holds, for both visuo-tactile readings, and the fit matches Table I within the human
//! standard errors.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use rhi::core::fe::{
    CALIBRATED_A1, CALIBRATED_B1, CALIBRATED_GATED_FUSION_A1, CALIBRATED_GATED_FUSION_B1,
    VisuoTactile,
};
use rhi::experiment::calibrate::{CalibrationOptions, calibrate};
use rhi::experiment::{ExperimentConfig, Lab, table1};

fn check(reading: VisuoTactile, b1: f64, a1: f64) {
    let mut config = ExperimentConfig::with_preset("paper").unwrap();
    config.estimator.visuo_tactile = reading;
    let lab = Lab::new(config).unwrap();
    let result = calibrate(&lab, &table1(), &CalibrationOptions::default()).unwrap();
    let got: Vec<(&str, f64)> = result
        .params
        .iter()
        .map(|(n, v)| (n.as_str(), *v))
        .collect();
    assert_eq!(got.len(), 2);
    for ((name, value), expected) in got.iter().zip([b1, a1]) {
        assert!(
            (value / expected - 1.0).abs() < 1e-3,
            "{reading:?}: {name} = {value}, preset holds {expected}"
        );
    }
    // Every human mean is matched within two of its standard errors.
    for p in &result.points {
        assert!(
            p.z.abs() < 2.0,
            "{reading:?} {} cm: z = {}",
            p.distance_cm,
            p.z
        );
    }
}

#[test]
fn likelihood_calibration_reproduces_the_preset() {
    check(VisuoTactile::Likelihood, CALIBRATED_B1, CALIBRATED_A1);
}

#[test]
fn gated_fusion_calibration_reproduces_the_preset() {
    check(
        VisuoTactile::GatedFusion,
        CALIBRATED_GATED_FUSION_B1,
        CALIBRATED_GATED_FUSION_A1,
    );
}
