//! The calibration's search, as `calibrate`'s documentation and the guide define it: a scan
//! of b1 (when b1 is fitted) picks the start, then Nelder–Mead in log space from a simplex
//! of ±0.5 per parameter; a parameter that is not fitted keeps the lab's value; every loss
//! evaluated is counted. Short trials, one seed and two of Table I's distances keep it quick.

use rhi_core::fe::Param;
use rhi_experiment::calibrate::{CalibrationOptions, CalibrationWorlds, calibrate, chi2, evaluate};
use rhi_experiment::{ExperimentConfig, HumanDrift, Lab, table1};
use std::sync::OnceLock;

fn lab() -> &'static Lab {
    static LAB: OnceLock<Lab> = OnceLock::new();
    LAB.get_or_init(|| {
        let mut config = ExperimentConfig::default();
        config.trial.duration_s = config.trial.settle_s + 3.0;
        Lab::new(config).unwrap()
    })
}

fn human() -> Vec<HumanDrift> {
    table1().into_iter().take(2).collect()
}

fn options(params: Vec<Param>, b1_scan: Vec<f64>, max_iterations: u64) -> CalibrationOptions {
    CalibrationOptions {
        params,
        seeds: 1,
        b1_scan,
        max_iterations,
        ..CalibrationOptions::default()
    }
}

/// With no Nelder–Mead iteration the search evaluates the scan, the initial simplex (its
/// two vertices for one parameter) and the fit once more: 3 + 2 + 1. Its best vertex is the
/// scan's best b1 or that b1 × e^0.5; the scan here has one point, far from the lab's b1.
#[test]
fn the_scan_picks_the_start_and_every_loss_is_counted() {
    let scan = 5.0;
    let c = calibrate(lab(), &human(), &options(vec![Param::B1], vec![scan], 0)).unwrap();
    let b1 = c.params[0].1;
    let vertices = [scan, scan * 0.5f64.exp()];
    assert!(
        vertices.iter().any(|v| (b1 - v).abs() < 1e-9 * v),
        "b1 = {b1}, expected a vertex of the simplex around the scan's {scan}: {vertices:?}"
    );
    assert_eq!(c.evaluations, 1 + 2 + 1, "{c:?}");
    // Three points: the start is the one of least χ², evaluated here on the same worlds.
    let points = [2.0, 5.0, 400.0];
    let three = calibrate(
        lab(),
        &human(),
        &options(vec![Param::B1], points.to_vec(), 0),
    )
    .unwrap();
    assert_eq!(three.evaluations, 3 + 2 + 1, "{three:?}");
    let worlds = CalibrationWorlds::new(lab(), 1, 1).unwrap();
    let chi2_at = |b1: f64| {
        let mut e = lab().config().estimator.clone();
        e.b1 = b1;
        chi2(&evaluate(lab(), &worlds, &e, &human()).unwrap())
    };
    let best = points
        .into_iter()
        .min_by(|a, b| chi2_at(*a).total_cmp(&chi2_at(*b)))
        .unwrap();
    let b1 = three.params[0].1;
    assert!(
        [best, best * 0.5f64.exp()]
            .iter()
            .any(|v| (b1 - v).abs() < 1e-9 * v),
        "b1 = {b1}, expected a vertex around the scan's best {best}"
    );
}

/// Fitting a1 alone scans nothing and keeps the lab's b1: the fit's points are the
/// evaluation of the lab's estimator with only a1 changed.
#[test]
fn a_parameter_not_fitted_keeps_the_lab_s_value() {
    let o = options(vec![Param::A1], vec![1.0, 400.0], 2);
    let c = calibrate(lab(), &human(), &o).unwrap();
    assert_eq!(c.params.len(), 1);
    let mut estimator = lab().config().estimator.clone();
    estimator.a1 = c.params[0].1;
    let worlds = CalibrationWorlds::new(lab(), o.seeds, o.first_seed).unwrap();
    let points = evaluate(lab(), &worlds, &estimator, &human()).unwrap();
    assert_eq!(c.points, points);
}
