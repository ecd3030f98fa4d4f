//! The calibration of SPEC.md §1 (`rhi calibrate`), for both visuo-tactile readings and
//! the three read-outs: one run per reading and read-out, shared by two
//! kinds of test.
//!
//! - **Evidence** (`*_fit_matches_table_1`): the fitted model reproduces every human mean
//!   drift of Table I within two of its standard errors. The expectation is the paper's
//!   human data, independent of this code. It holds for the `end` and `cycle_mean`
//!   read-outs; under `localisation` no fit does (χ² 16.4 and 11.6, README "Calibration
//!   per read-out"), which `localisation_fits_table_1_worse_than_the_other_read_outs`
//!   records against the χ² distribution.
//! - **Regression checks** (`regression_*`): re-running the calibration lands on the
//!   numbers presets `calibrated`, `calibrated-cycle-mean` and `calibrated-localisation`
//!   hold (their b1, a1 and χ² per reading in `crates/rhi-experiment/data/presets.toml`,
//!   copied from an earlier run of the same command, as SPEC.md §1 asks). These are change detectors, not evidence: they
//!   fail when anything upstream of the fit changes (the skin, the world, the estimator),
//!   whether or not the change is a bug, and then say that the preset must be refitted.

use rhi::core::fe::VisuoTactile;
use rhi::experiment::calibrate::{Calibration, CalibrationOptions, calibrate};
use rhi::experiment::{ExperimentConfig, Lab, Readout, table1};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// `rhi calibrate --readout R` with the reading's `estimator.visuo_tactile`, once per
/// (reading, read-out) for every test of this file.
fn calibration(reading: VisuoTactile, readout: Readout) -> Arc<Calibration> {
    type Runs = HashMap<(VisuoTactile, Readout), Arc<Calibration>>;
    static RUNS: OnceLock<Mutex<Runs>> = OnceLock::new();
    let runs = RUNS.get_or_init(Default::default);
    if let Some(c) = runs.lock().unwrap().get(&(reading, readout)) {
        return Arc::clone(c);
    }
    let mut config = ExperimentConfig::with_preset("paper").unwrap();
    config.estimator.visuo_tactile = reading;
    config.trial.readout = readout;
    let lab = Lab::new(config).unwrap();
    let c = Arc::new(calibrate(&lab, &table1(), &CalibrationOptions::default()).unwrap());
    runs.lock()
        .unwrap()
        .insert((reading, readout), Arc::clone(&c));
    c
}

/// Every human mean is matched within two of its standard errors.
fn check_against_table_1(reading: VisuoTactile, readout: Readout) {
    let result = calibration(reading, readout);
    assert_eq!(result.points.len(), table1().len());
    for p in &result.points {
        assert!(
            p.z.abs() < 2.0,
            "{reading:?} {readout:?} {} cm: robot {} cm vs human {} ± {} cm (z = {})",
            p.distance_cm,
            p.robot_mean_cm,
            p.human_mean_cm,
            p.human_sem_cm,
            p.z
        );
    }
}

/// The fitted (b1, a1) equal the preset's within 0.1 % and its χ² the preset's to the
/// printed digits, the preset's estimator for the reading holds them, and the preset reads
/// out with `readout` by default.
fn check_against_preset(preset: &str, reading: VisuoTactile, readout: Readout) {
    let fit = *rhi::experiment::presets::get(preset)
        .unwrap()
        .fit(reading)
        .unwrap();
    let (b1, a1) = (fit.b1, fit.a1);
    let held = rhi::experiment::presets::estimator(preset, reading).unwrap();
    assert_eq!((held.b1, held.a1), (b1, a1), "{preset} {reading:?}");
    let config = ExperimentConfig::with_preset(preset).unwrap();
    assert_eq!(config.trial.readout, readout, "{preset}'s read-out");
    let result = calibration(reading, readout);
    let got: Vec<(&str, f64)> = result
        .params
        .iter()
        .map(|(n, v)| (n.as_str(), *v))
        .collect();
    assert_eq!(got.len(), 2);
    assert!(
        (result.chi2 - fit.chi2).abs() < 1e-4,
        "{preset} {reading:?}: χ² {} vs the preset's {}",
        result.chi2,
        fit.chi2
    );
    for ((name, value), expected) in got.iter().zip([b1, a1]) {
        assert!(
            (value / expected - 1.0).abs() < 1e-3,
            "{preset} {reading:?}: {name} = {value}, preset holds {expected}: if the change \
             upstream is intended, rerun `rhi calibrate --readout {readout:?}` and update \
             the preset (SPEC.md §1)"
        );
    }
}

#[test]
fn likelihood_fit_matches_table_1() {
    check_against_table_1(VisuoTactile::Likelihood, Readout::End);
}

#[test]
fn gated_fusion_fit_matches_table_1() {
    check_against_table_1(VisuoTactile::GatedFusion, Readout::End);
}

#[test]
fn cycle_mean_fits_match_table_1() {
    check_against_table_1(VisuoTactile::Likelihood, Readout::CycleMean);
    check_against_table_1(VisuoTactile::GatedFusion, Readout::CycleMean);
}

/// Under the human protocol the paper's model keeps almost no drift after the stroking
/// (tests/readouts.rs), so no (b1, a1) fits: χ² above the 95 % point of χ²(4) (six
/// distances, two fitted parameters: 9.49), while the other read-outs fit (χ² below it).
#[test]
fn localisation_fits_table_1_worse_than_the_other_read_outs() {
    const CHI2_4_95: f64 = 9.487_729;
    for reading in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
        let poor = calibration(reading, Readout::Localisation).chi2;
        assert!(poor > CHI2_4_95, "{reading:?} localisation χ² = {poor}");
        for readout in [Readout::End, Readout::CycleMean] {
            let good = calibration(reading, readout).chi2;
            assert!(good < CHI2_4_95, "{reading:?} {readout:?} χ² = {good}");
        }
    }
}

#[test]
fn regression_likelihood_calibration_reproduces_the_preset() {
    check_against_preset("calibrated", VisuoTactile::Likelihood, Readout::End);
}

#[test]
fn regression_gated_fusion_calibration_reproduces_the_preset() {
    check_against_preset("calibrated", VisuoTactile::GatedFusion, Readout::End);
}

#[test]
fn regression_cycle_mean_calibrations_reproduce_the_preset() {
    let preset = "calibrated-cycle-mean";
    let (l, g) = (VisuoTactile::Likelihood, VisuoTactile::GatedFusion);
    check_against_preset(preset, l, Readout::CycleMean);
    check_against_preset(preset, g, Readout::CycleMean);
}

#[test]
fn regression_localisation_calibrations_reproduce_the_preset() {
    let preset = "calibrated-localisation";
    let (l, g) = (VisuoTactile::Likelihood, VisuoTactile::GatedFusion);
    check_against_preset(preset, l, Readout::Localisation);
    check_against_preset(preset, g, Readout::Localisation);
}

/// `rhi calibrate --evaluate` fits nothing: its χ² is Σ z² of the points it prints, each z
/// is (robot − human)/SEM against Table I's own numbers (mean mm / 10, SD/√n), the
/// estimator is the preset's for `--reading`, and preset `calibrated-cycle-mean` brings
/// its read-out. Evaluated at a preset, it gives the residual of that preset's fit.
#[test]
fn calibrate_evaluate_prints_the_chi2_of_the_configured_estimator() {
    let out = crate::common::rhi(&[
        "calibrate",
        "--evaluate",
        "--preset",
        "calibrated-cycle-mean",
        "--reading",
        "gated-fusion",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["readout"], "cycle_mean");
    let result = &v;
    let fit = *rhi::experiment::presets::get("calibrated-cycle-mean")
        .unwrap()
        .fit(VisuoTactile::GatedFusion)
        .unwrap();
    assert_eq!(result["b1"], fit.b1);
    assert_eq!(result["a1"], fit.a1);
    assert_eq!(result["visuo_tactile"], "gated_fusion");
    let points = result["points"].as_array().unwrap();
    let table = table1();
    assert_eq!(points.len(), table.len());
    let mut sum = 0.0;
    for (p, h) in points.iter().zip(&table) {
        let f = |k: &str| p[k].as_f64().unwrap();
        assert_eq!(f("distance_cm"), h.distance_cm);
        let sem = h.std_mm / (f64::from(h.df) + 1.0).sqrt() / 10.0;
        assert!((f("human_mean_cm") - h.mean_mm / 10.0).abs() < 1e-12);
        assert!((f("human_sem_cm") - sem).abs() < 1e-12);
        let z = (f("robot_mean_cm") - h.mean_mm / 10.0) / sem;
        assert!((f("z") - z).abs() < 1e-9, "{p}");
        sum += z * z;
    }
    let c2 = result["chi2"].as_f64().unwrap();
    assert!((c2 - sum).abs() < 1e-9, "{c2} vs Σz² {sum}");
    let fit = calibration(VisuoTactile::GatedFusion, Readout::CycleMean).chi2;
    assert!((c2 / fit - 1.0).abs() < 1e-3, "{c2} vs the fit's {fit}");
}
