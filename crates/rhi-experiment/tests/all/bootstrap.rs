//! Bootstrap intervals of the calibration (`rhi calibrate --bootstrap`): the resampling follows the
//! sampling distributions it claims (the normal's mean and variance laws; the empirical
//! bootstrap's variance of the mean), the percentiles are numpy's, bad per-participant
//! files name the row and column, and a b1 known to the simulation lies inside its
//! bootstrap interval.

use rhi_core::fe::Param;
use rhi_experiment::bootstrap::{
    BootstrapOptions, HumanData, ParticipantDrift, bootstrap, parse_participants, quantile,
    resample_tables,
};
use rhi_experiment::calibrate::{CalibrationOptions, CalibrationWorlds, evaluate};
use rhi_experiment::{Cancel, ExperimentConfig, HumanDrift, Lab, table1};

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn var(v: &[f64]) -> f64 {
    let m = mean(v);
    v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)
}

#[test]
fn table_resamples_have_the_normal_sampling_laws() {
    // For n draws of N(μ, σ²): the sample mean has mean μ and variance σ²/n; the sample
    // variance (n − 1) has mean σ². Checked over 4000 replicates per Table I distance.
    let table = table1();
    let reps = 4000;
    let tables = resample_tables(&HumanData::Table(table.clone()), reps, 7).unwrap();
    for (k, h) in table.iter().enumerate() {
        let means: Vec<f64> = tables.iter().map(|t| t[k].mean_mm).collect();
        let vars: Vec<f64> = tables.iter().map(|t| t[k].std_mm.powi(2)).collect();
        let n = f64::from(h.n());
        let se_of_mean = h.std_mm / n.sqrt();
        // The mean of 4000 sample means: its own SE is se_of_mean / √4000.
        assert!(
            (mean(&means) - h.mean_mm).abs() < 4.0 * se_of_mean / (reps as f64).sqrt(),
            "{} cm: mean of resampled means {} vs {}",
            h.distance_cm,
            mean(&means),
            h.mean_mm
        );
        // The SD of the sample means: relative SE 1/√(2·4000) ≈ 1.1 %.
        let sd = var(&means).sqrt();
        assert!(
            (sd / se_of_mean - 1.0).abs() < 0.05,
            "{} cm: SD of resampled means {sd} vs σ/√n {se_of_mean}",
            h.distance_cm
        );
        // Var(s²) = 2σ⁴/(n − 1): relative SE of the mean of 4000 is √(2/(n−1)/4000) < 0.6 %.
        assert!(
            (mean(&vars) / h.std_mm.powi(2) - 1.0).abs() < 0.04,
            "{} cm: mean resampled variance {} vs σ² {}",
            h.distance_cm,
            mean(&vars),
            h.std_mm.powi(2)
        );
        assert!(
            tables
                .iter()
                .all(|t| t[k].df == h.df && t[k].distance_cm == h.distance_cm)
        );
    }
}

#[test]
fn participant_resamples_are_the_empirical_bootstrap() {
    // Resampling n of n with replacement: the resampled mean has mean x̄ and variance
    // σ̂²/n with σ̂² = Σ(x − x̄)²/n (the plug-in variance).
    let values = [3.0, -1.0, 7.5, 2.0, 0.5, 12.0, -4.0, 6.0, 1.0, 9.0];
    let mut rows: Vec<ParticipantDrift> = values
        .iter()
        .map(|&v| ParticipantDrift {
            distance_cm: 20.0,
            drift_mm: v,
        })
        .collect();
    rows.extend(values.iter().map(|&v| ParticipantDrift {
        distance_cm: 15.0,
        drift_mm: 2.0 * v,
    }));
    let data = HumanData::Participants(rows);
    let table = data.table().unwrap();
    assert_eq!(
        table.iter().map(|h| h.distance_cm).collect::<Vec<_>>(),
        [15.0, 20.0]
    );
    let n = values.len() as f64;
    let xbar = mean(&values);
    assert!((table[1].mean_mm - xbar).abs() < 1e-12);
    assert!((table[1].std_mm - var(&values).sqrt()).abs() < 1e-12);
    assert_eq!(table[1].df, 9);
    let plug_in = values.iter().map(|x| (x - xbar).powi(2)).sum::<f64>() / n;
    let reps = 6000;
    let tables = resample_tables(&data, reps, 3).unwrap();
    let means: Vec<f64> = tables.iter().map(|t| t[1].mean_mm).collect();
    assert!((mean(&means) - xbar).abs() < 4.0 * (plug_in / n / reps as f64).sqrt());
    let ratio = var(&means) / (plug_in / n);
    assert!((ratio - 1.0).abs() < 0.06, "variance ratio {ratio}");
    // Every resampled mean is a mean of the participants' values: inside their range.
    assert!(means.iter().all(|&m| (-4.0..=12.0).contains(&m)));
    let doubled: Vec<f64> = tables.iter().map(|t| t[0].mean_mm).collect();
    assert!((mean(&doubled) - 2.0 * xbar).abs() < 8.0 * (plug_in / n / reps as f64).sqrt());
}

#[test]
fn quantiles_are_numpys_linear_interpolation() {
    // numpy.quantile([1, 2, 3, 4], q) for q = 0, 0.025, 0.16, 0.5, 0.84, 0.975, 1:
    // h = 3q, value = x[⌊h⌋] + (h − ⌊h⌋)(x[⌊h⌋+1] − x[⌊h⌋]).
    let x = [1.0, 2.0, 3.0, 4.0];
    for (q, want) in [
        (0.0, 1.0),
        (0.025, 1.075),
        (0.16, 1.48),
        (0.5, 2.5),
        (0.84, 3.52),
        (0.975, 3.925),
        (1.0, 4.0),
    ] {
        assert!(
            (quantile(&x, q) - want).abs() < 1e-12,
            "q {q}: {}",
            quantile(&x, q)
        );
    }
    assert_eq!(quantile(&[5.0], 0.3), 5.0);
    assert!(quantile(&[], 0.5).is_nan());
}

#[test]
fn bad_participant_files_name_the_row_and_the_column() {
    let err = |text: &str| parse_participants(text, "p.csv").unwrap_err().to_string();
    let e = err("participant,distance_cm,drift_mm\na,15,1.0\nb,0,2.0\n");
    assert!(e.contains("row 3") && e.contains("distance_cm"), "{e}");
    let e = err("distance_cm,drift_mm\n15,NaN\n");
    assert!(e.contains("row 2") && e.contains("drift_mm"), "{e}");
    let e = err("distance_cm,mean\n15,1\n");
    assert!(e.contains("row 2") && e.contains("drift_mm"), "{e}");
    let e = err("distance_cm,drift_mm\n");
    assert!(e.contains("no participants"), "{e}");
    // One participant at a distance cannot give an SD to weight the fit.
    let one = HumanData::Participants(
        parse_participants("distance_cm,drift_mm\n15,1\n20,2\n20,3\n", "p.csv").unwrap(),
    );
    let e = one.table().unwrap_err().to_string();
    assert!(e.contains("15 cm") && e.contains("two participants"), "{e}");
}

#[test]
fn bad_options_are_named() {
    let lab = Lab::new(ExperimentConfig::with_preset("calibrated").unwrap()).unwrap();
    let options = BootstrapOptions {
        replicates: 1,
        ..BootstrapOptions::default()
    };
    let e = bootstrap(
        &lab,
        &HumanData::Table(table1()),
        &options,
        &|| {},
        &Cancel::never(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("bootstrap.replicates"), "{e}");
}

#[test]
fn a_known_b1_lies_inside_its_bootstrap_interval() {
    // Synthetic humans made by the robot at a known b1 (its mean drift on the calibration's
    // worlds, Table I's SDs and n): refitting resamples of them must bracket the truth.
    let b1_true = 100.0;
    let config = ExperimentConfig::with_preset("calibrated").unwrap();
    let lab = Lab::new(config).unwrap();
    let calibration = CalibrationOptions {
        params: vec![Param::B1],
        seeds: 2,
        first_seed: 1,
        ..CalibrationOptions::default()
    };
    let mut truth = lab.config().estimator.clone();
    truth.b1 = b1_true;
    let worlds = CalibrationWorlds::new(&lab, calibration.seeds, calibration.first_seed).unwrap();
    let robot = evaluate(&lab, &worlds, &truth, &table1()).unwrap();
    let human: Vec<HumanDrift> = table1()
        .into_iter()
        .zip(&robot)
        .map(|(h, r)| HumanDrift {
            mean_mm: r.robot_mean_cm * 10.0,
            ..h
        })
        .collect();
    let options = BootstrapOptions {
        replicates: 24,
        seed: 5,
        max_iterations: 25,
        calibration,
    };
    let run = || {
        bootstrap(
            &lab,
            &HumanData::Table(human.clone()),
            &options,
            &|| {},
            &Cancel::never(),
        )
        .unwrap()
    };
    let result = run();
    assert_eq!(result.replicates.len(), 24);
    let iv = &result.intervals[0];
    assert_eq!(iv.quantity, "b1");
    assert!(
        iv.lo_95 <= iv.lo_68
            && iv.lo_68 <= iv.median
            && iv.median <= iv.hi_68
            && iv.hi_68 <= iv.hi_95,
        "{iv:?}"
    );
    assert!(
        iv.lo_95 < b1_true && b1_true < iv.hi_95,
        "true b1 {b1_true} outside the bootstrap's 95 % interval [{}, {}]",
        iv.lo_95,
        iv.hi_95
    );
    // The predicted drifts have intervals too, and the same seed gives the same numbers.
    assert_eq!(result.intervals.len(), 3);
    assert_eq!(result.intervals[2].quantity, "drift_10cm");
    assert_eq!(run(), result);
}
