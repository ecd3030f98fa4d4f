//! The verdict over a region (`rhi compare --region`): the classes follow their
//! definition, the region keeps only points within Δχ² of the best (recomputed
//! independently), and with the paper's own values the free-energy drift is all-or-none
//! near 20 cm (the band `rhi compare --preset paper` shows).

use rhi_experiment::calibrate::{CalibrationOptions, CalibrationWorlds, chi2, evaluate};
use rhi_experiment::region::{RegionOptions, Shape, fe_shapes, region};
use rhi_experiment::{Account, Cancel, ExperimentConfig, Lab, table1};

#[test]
fn shapes_follow_their_definition() {
    assert_eq!(Shape::of(0.3, 0.5), Shape::Graded);
    assert_eq!(Shape::of(0.3, 0.3), Shape::Graded);
    assert_eq!(Shape::of(5.0 / 9.0, 0.5), Shape::Neither);
    assert_eq!(Shape::of(0.9, 0.0), Shape::AllOrNone);
    assert_eq!(Shape::of(5.0 / 9.0, 0.29), Shape::AllOrNone);
    assert_eq!(Shape::of(0.3, 0.1), Shape::Neither);
    assert_eq!(Shape::of(f64::NAN, 0.5), Shape::NoSpread);
    assert_eq!(Shape::of(0.3, f64::NAN), Shape::NoSpread);
}

#[test]
fn the_paper_preset_is_all_or_none_near_20_cm() {
    let lab = Lab::new(ExperimentConfig::with_preset("paper").unwrap()).unwrap();
    let options = RegionOptions {
        distances_cm: vec![15.0, 20.0, 21.0, 30.0],
        seeds: 30,
        ..RegionOptions::default()
    };
    let estimator = lab.config().estimator.clone();
    let points = fe_shapes(&lab, &estimator, &options, &Cancel::never()).unwrap();
    let at = |d: f64| points.iter().find(|p| p.distance_cm == d).unwrap();
    for p in &points {
        eprintln!(
            "{} cm: {:.3} ± {:.3} cm, BC {:.3}, intermediate {:.3}, {:?}",
            p.distance_cm,
            p.drift_mean_cm,
            p.drift_sd_cm,
            p.bimodality,
            p.intermediate_fraction,
            p.shape
        );
    }
    assert!(
        [20.0, 21.0]
            .iter()
            .any(|&d| at(d).shape == Shape::AllOrNone),
        "no all-or-none band at 20–21 cm with the paper's values"
    );
}

#[test]
fn a_region_keeps_only_points_within_delta_chi2_of_the_best() {
    let lab = Lab::new(ExperimentConfig::with_preset("calibrated").unwrap()).unwrap();
    let calibration = CalibrationOptions {
        seeds: 2,
        ..CalibrationOptions::default()
    };
    let options = RegionOptions {
        samples: 4,
        seeds: 6,
        blocks: 2,
        distances_cm: vec![15.0, 30.0],
        bci_samples: 2,
        calibration: calibration.clone(),
        ..RegionOptions::default()
    };
    let human = table1();
    let result = region(&lab, &human, &options, &|| {}, &Cancel::never()).unwrap();
    assert_eq!(result.kept, 4);
    let fe: Vec<_> = result
        .points
        .iter()
        .filter(|p| matches!(p.account, Account::FreeEnergy(_)))
        .collect();
    // Every kept point at both distances in both blocks of seeds.
    assert_eq!(fe.len(), 4 * 2 * 2);
    let worlds = CalibrationWorlds::new(&lab, calibration.seeds, calibration.first_seed).unwrap();
    for p in &fe {
        assert!(p.chi2 <= result.chi2_min + 4.0 + 1e-12, "{p:?}");
        // The χ² of the point, recomputed from its printed parameters.
        let mut c = lab.config().estimator.clone();
        for kv in p.params.split("; ") {
            let (name, value) = kv.split_once('=').unwrap();
            rhi_core::fe::Param::from_name(name)
                .unwrap()
                .set(&mut c, value.parse().unwrap());
        }
        let x = chi2(&evaluate(&lab, &worlds, &c, &human).unwrap());
        assert!(
            (x - p.chi2).abs() < 1e-3 * (1.0 + p.chi2),
            "χ² {x} vs {}",
            p.chi2
        );
        assert_eq!(p.n, 6);
    }
    assert!(
        fe.iter()
            .filter(|p| p.sample == 0)
            .all(|p| p.chi2 == result.fit.chi2)
    );
    // Causal inference: each read-out at each sampled point and distance.
    let bci = result.points.len() - fe.len();
    assert_eq!(bci, 2 * 3 * 2 * 2);
    for s in &result.summary {
        let total = s.graded + s.all_or_none + s.neither + s.no_spread;
        assert!((total - 1.0).abs() < 1e-12, "{s:?}");
        assert_eq!(s.blocks, 2);
        // The share's SE over two blocks is |share₁ − share₂| / 2, by hand.
        let per_block = |b: usize| {
            let g: Vec<_> = result
                .points
                .iter()
                .filter(|p| {
                    p.account == s.account && p.distance_cm == s.distance_cm && p.block == b
                })
                .collect();
            g.iter().filter(|p| p.shape == Shape::Graded).count() as f64 / g.len() as f64
        };
        let (g0, g1) = (per_block(0), per_block(1));
        assert!((s.graded - (g0 + g1) / 2.0).abs() < 1e-12);
        assert!((s.graded_se - (g0 - g1).abs() / 2.0).abs() < 1e-12, "{s:?}");
    }
}

#[test]
fn a_bad_number_of_blocks_names_its_key() {
    for blocks in [0, 101] {
        let err = RegionOptions {
            blocks,
            ..RegionOptions::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(err.contains("region.blocks"), "{err}");
    }
}
