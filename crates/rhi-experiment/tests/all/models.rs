//! The model comparison against independent truths: the null curves' closed-form
//! least-squares fits, AIC/BIC by hand, a known population recovered from its own
//! simulated cohort, a bounded recovery study whose generating models are known, the
//! robot's surface at its grid nodes against the trials themselves, and typed errors.
//! The synthetic cases use distances (12 … 42 cm) and seeds no other test uses.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rhi_core::bci::{BciConfig, TouchTimes};
use rhi_core::fe::VisuoTactile;
use rhi_core::stats::curves::Curve;
use rhi_core::stats::{Hyper, Population, ProductRule};
use rhi_experiment::models::{
    BciTrials, CheckOptions, DriftSurface, FitOptions, ModelOptions, ModelSet, Observations,
    ParticipantRow, RecoveryDesign, RecoveryOptions, Rival, RivalModel, SurfaceOptions,
    compare_models, fit, fit_until, parse_participants, predictive_checks, recovery,
};
use rhi_experiment::{ExperimentError, table1};
use rhi_sim::cancel::Cancel;
use rhi_sim::experimenter::Synchrony;

const DISTANCES: [f64; 6] = [12.0, 18.0, 24.0, 30.0, 36.0, 42.0];

/// A known drift over (ln b1, ln a1): a window closing with b1, a pull growing with a1.
fn known_drift(d: f64, lb: f64, la: f64) -> f64 {
    2.0 * la.exp() * d * (-lb.exp() * d * d * 1e-5).exp()
}

fn synthetic_set(distances: &[f64]) -> ModelSet {
    let options = SurfaceOptions {
        points: 25,
        b1_span: 30.0,
        a1_span: 30.0,
        ..SurfaceOptions::default()
    };
    let surface = DriftSurface::from_fn(
        VisuoTactile::Likelihood,
        distances,
        (40.0, 0.03),
        &options,
        |k, lb, la| (known_drift(distances[k], lb, la), 0.0),
    )
    .unwrap();
    let strokes: Vec<Vec<TouchTimes>> = (0..3)
        .map(|s| {
            (0..4)
                .map(|j| TouchTimes {
                    seen_s: 0.01 * f64::from(j + s),
                    felt_s: 0.05 + 0.01 * f64::from(j),
                })
                .collect()
        })
        .collect();
    ModelSet {
        distances_cm: distances.to_vec(),
        surfaces: vec![surface],
        bci: BciTrials::simulate(BciConfig::default(), &strokes, 100, 7).unwrap(),
        rule: ProductRule::new(7, 2).unwrap(),
        repeats: 10,
    }
}

fn rows_of(people: &[Vec<f64>], distances: &[f64]) -> Vec<ParticipantRow> {
    people
        .iter()
        .enumerate()
        .flat_map(|(i, p)| {
            p.iter().zip(distances).map(move |(y, d)| ParticipantRow {
                participant: format!("s{i}"),
                distance_cm: *d,
                synchrony: Synchrony::Synchronous,
                drift_cm: *y,
            })
        })
        .collect()
}

#[test]
fn fitted_nulls_equal_their_closed_form_least_squares_fits() {
    let obs = Observations::from_table(&table1()).unwrap();
    let set = synthetic_set(&obs.distances_cm);
    let all = vec![true; 6];
    let d = &obs.distances_cm;
    let m: Vec<f64> = obs.summaries.iter().map(|s| s.mean).collect();
    let s: Vec<f64> = obs.summaries.iter().map(|s| s.sd).collect();
    let n: Vec<f64> = obs.summaries.iter().map(|s| f64::from(s.n)).collect();
    let total: f64 = n.iter().sum();
    // σ̂² = Σ [nⱼ(Mⱼ − m(dⱼ))² + (nⱼ − 1)Sⱼ²] / Σ nⱼ for the curve's fitted means.
    let sigma = |fitted: &dyn Fn(f64) -> f64| -> f64 {
        let ss: f64 = (0..6)
            .map(|j| n[j] * (m[j] - fitted(d[j])).powi(2) + (n[j] - 1.0) * s[j] * s[j])
            .sum();
        (ss / total).sqrt()
    };
    // Constant: the n-weighted mean.
    let c: f64 = (0..6).map(|j| n[j] * m[j]).sum::<f64>() / total;
    let model = RivalModel::new(Rival::Null(Curve::Constant), &set).unwrap();
    let f = fit(&model, &obs, &all, None, &FitOptions::default()).unwrap();
    assert!(
        (f.params[0].1 - c).abs() < 1e-4,
        "{:?} vs c = {c}",
        f.params
    );
    assert!(
        (f.params[1].1 - sigma(&|_| c)).abs() < 1e-4,
        "{:?}",
        f.params
    );
    // Linear: the n-weighted least-squares line, by its normal equations.
    let dm: f64 = (0..6).map(|j| n[j] * d[j]).sum::<f64>() / total;
    let sxy: f64 = (0..6).map(|j| n[j] * (d[j] - dm) * (m[j] - c)).sum();
    let sxx: f64 = (0..6).map(|j| n[j] * (d[j] - dm).powi(2)).sum();
    let b = sxy / sxx;
    let a = c - b * dm;
    let model = RivalModel::new(Rival::Null(Curve::Linear), &set).unwrap();
    let f = fit(&model, &obs, &all, None, &FitOptions::default()).unwrap();
    assert!(
        (f.params[0].1 - a).abs() < 1e-3,
        "{:?} vs a = {a}",
        f.params
    );
    assert!(
        (f.params[1].1 - b).abs() < 1e-4,
        "{:?} vs b = {b}",
        f.params
    );
    assert!((f.params[2].1 - sigma(&|x| a + b * x)).abs() < 1e-4);
}

#[test]
fn aic_and_bic_by_hand_and_a_null_fit_to_participants() {
    // Per-participant data: the constant's MLE is the grand mean and the RMS deviation.
    let mut rng = ChaCha8Rng::seed_from_u64(913);
    let noise = Normal::new(0.7, 1.3).unwrap();
    let people: Vec<Vec<f64>> = (0..25)
        .map(|_| DISTANCES.iter().map(|_| noise.sample(&mut rng)).collect())
        .collect();
    let obs = Observations::from_participants(&rows_of(&people, &DISTANCES)).unwrap();
    let set = synthetic_set(&DISTANCES);
    let options = ModelOptions {
        rivals: vec![
            "null_constant".into(),
            "null_linear".into(),
            "fe_likelihood".into(),
        ],
        cross_validate: true,
        ..ModelOptions::default()
    };
    let cmp = compare_models(&set, &obs, &options, &|| {}, &Cancel::never()).unwrap();
    let all: Vec<f64> = people.iter().flatten().copied().collect();
    let mean = all.iter().sum::<f64>() / all.len() as f64;
    let rms = (all.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / all.len() as f64).sqrt();
    let constant = &cmp.rows[0];
    assert_eq!(constant.model, "null_constant");
    assert!(
        constant.params.contains(&format!("c_cm={mean:.4}")),
        "{}",
        constant.params
    );
    assert!(
        constant.params.contains(&format!("sd_cm={rms:.4}")),
        "{}",
        constant.params
    );
    // ln L of the constant by hand: Σ ln N(y; mean, rms²) = −N/2 (ln 2π rms² + 1).
    let n = all.len() as f64;
    let hand = -n / 2.0 * ((2.0 * std::f64::consts::PI * rms * rms).ln() + 1.0);
    assert!(
        (constant.log_lik - hand).abs() < 1e-6,
        "{} vs {hand}",
        constant.log_lik
    );
    for r in &cmp.rows {
        assert_eq!(r.n, 150);
        assert!((r.aic - (2.0 * r.k as f64 - 2.0 * r.log_lik)).abs() < 1e-9);
        assert!((r.bic - (r.k as f64 * 150f64.ln() - 2.0 * r.log_lik)).abs() < 1e-9);
        assert!(r.cv_log_lik.is_finite() && r.cv_log_lik < r.log_lik);
    }
    let k: Vec<usize> = cmp.rows.iter().map(|r| r.k).collect();
    assert_eq!(k, vec![2, 3, 5]);
    assert_eq!(cmp.cv.len(), 3 * 6);
}

#[test]
fn a_known_population_is_recovered_from_its_own_simulated_cohort() {
    let set = synthetic_set(&DISTANCES);
    let surface = &set.surfaces[0];
    let truth = Hyper {
        mean: vec![80f64.ln(), 0.06f64.ln()],
        sd: vec![0.5, 0.3],
        noise_sd: 0.4,
    };
    let population = Population::new(surface, &set.rule);
    let mut rng = ChaCha8Rng::seed_from_u64(20_26);
    let people: Vec<Vec<f64>> = (0..400)
        .map(|_| population.simulate(&truth, &mut rng))
        .collect();
    let obs = Observations::from_participants(&rows_of(&people, &DISTANCES)).unwrap();
    let model = RivalModel::new(Rival::FreeEnergy(VisuoTactile::Likelihood), &set).unwrap();
    let f = fit(&model, &obs, &[true; 6], None, &FitOptions::default()).unwrap();
    let p = |name: &str| f.params.iter().find(|(n, _)| n == name).unwrap().1;
    assert!(
        (p("b1_median").ln() - truth.mean[0]).abs() < 0.1,
        "{:?}",
        f.params
    );
    assert!(
        (p("a1_median").ln() - truth.mean[1]).abs() < 0.1,
        "{:?}",
        f.params
    );
    assert!((p("tau_ln_b1") - 0.5).abs() < 0.1, "{:?}", f.params);
    assert!((p("tau_ln_a1") - 0.3).abs() < 0.08, "{:?}", f.params);
    assert!(
        (p("sigma_drift_cm") / 0.4 - 1.0).abs() < 0.1,
        "{:?}",
        f.params
    );
    // σ_loc = σ_ε / √(2/R), R = 10.
    assert!((p("sigma_loc_cm") - p("sigma_drift_cm") / 0.2f64.sqrt()).abs() < 1e-12);
    assert!(!f.leaves_grid);
}

#[test]
fn a_bounded_recovery_study_tells_a_constant_from_a_line() {
    // The "real" data: a strong linear trend in 200 participants.
    let mut rng = ChaCha8Rng::seed_from_u64(4711);
    let noise = Normal::new(0.0, 1.0).unwrap();
    let people: Vec<Vec<f64>> = (0..200)
        .map(|_| {
            DISTANCES
                .iter()
                .map(|d| 2.5 - 0.05 * d + noise.sample(&mut rng))
                .collect()
        })
        .collect();
    let obs = Observations::from_participants(&rows_of(&people, &DISTANCES)).unwrap();
    let set = synthetic_set(&DISTANCES);
    let options = ModelOptions {
        rivals: vec!["null_constant".into(), "null_linear".into()],
        cross_validate: false,
        ..ModelOptions::default()
    };
    let cmp = compare_models(&set, &obs, &options, &|| {}, &Cancel::never()).unwrap();
    let study = recovery(
        &set,
        &cmp,
        &obs,
        &RecoveryOptions {
            datasets: 20,
            seed: 3,
            design: RecoveryDesign::Participants { n: 200 },
            ..RecoveryOptions::default()
        },
        &|| {},
        &Cancel::never(),
    )
    .unwrap();
    // BIC's penalty ln(1200) = 7.1: a constant wins against the line unless χ²₁ > 7.1
    // (p = 0.008); the line's slope is 15 SE from 0, so the line always wins on its data.
    for (model, criterion, share) in &study.correct {
        if criterion == "bic" {
            assert!(*share >= 0.8, "{model}: {share}");
        }
    }
    assert_eq!(study.confusion.len(), 2 * 2 * 2);
    assert!(
        study.family_rate.is_nan(),
        "no fusion or selection rival compared"
    );
    // Reproducible.
    let again = recovery(
        &set,
        &cmp,
        &obs,
        &RecoveryOptions {
            datasets: 20,
            seed: 3,
            design: RecoveryDesign::Participants { n: 200 },
            ..RecoveryOptions::default()
        },
        &|| {},
        &Cancel::never(),
    )
    .unwrap();
    assert_eq!(study.confusion, again.confusion);
}

#[test]
fn the_robot_surface_passes_through_its_trials() {
    use rhi_core::fe::{Modality, Param};
    use rhi_core::stats::LatentDrift;
    use rhi_experiment::{Condition, EstimatorParams, Lab, TrialOptions};
    let lab = Lab::new(rhi_experiment::ExperimentConfig::default()).unwrap();
    let options = SurfaceOptions {
        seeds: 1,
        first_seed: 77,
        points: 4,
        b1_span: 2.0,
        a1_span: 2.0,
    };
    let distances = [17.0];
    let s = DriftSurface::build(
        &lab,
        VisuoTactile::Likelihood,
        &distances,
        &options,
        &|| {},
        &Cancel::never(),
    )
    .unwrap();
    assert_eq!(s.trials, 16);
    // A grid node: ln b1 = ln(b1₀/2) + 1·(2 ln 2)/3, ln a1 = ln(a1₀·2).
    let (b0, a0) = s.centre;
    let lb = (b0 / 2.0).ln() + 2.0 * 2f64.ln() / 3.0;
    let la = (a0 * 2.0).ln();
    let (mean, var) = s.moments(0, &[lb, la]);
    assert_eq!(var, 0.0, "one seed: no spread");
    let stream = lab.stream(77, Synchrony::Synchronous).unwrap();
    let mut params = EstimatorParams::default();
    params.insert(Param::B1, lb.exp());
    params.insert(Param::A1, la.exp());
    let c = Condition {
        distance_cm: 17.0,
        side: Default::default(),
        modality: Modality::Both,
        synchrony: Synchrony::Synchronous,
        variant: VisuoTactile::Likelihood,
        seed: 77,
        params,
    };
    let direct = lab
        .run_on(&stream, &c, &TrialOptions::default())
        .unwrap()
        .row
        .drift_cm;
    assert!((mean - direct).abs() < 1e-9, "{mean} vs {direct}");
}

#[test]
fn bad_input_is_a_typed_error_naming_the_key() {
    let bad = ModelOptions {
        rivals: vec!["fe_magic".into()],
        ..ModelOptions::default()
    };
    match bad.validate() {
        Err(ExperimentError::Config { key, value, .. }) => {
            assert_eq!(key, "models.rivals");
            assert_eq!(value, "fe_magic");
        }
        other => panic!("{other:?}"),
    }
    let bad = ModelOptions {
        quadrature_nodes: 0,
        ..ModelOptions::default()
    };
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("models.quadrature_nodes")
    );
    let e = parse_participants(
        "participant,distance_cm,synchrony,drift_cm\np1,15,sometimes,1.0\n",
        "p.csv",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("p.csv: row 2"), "{e}");
    let e = parse_participants(
        "participant,distance_cm,synchrony,drift_cm\np1,15,sync,NaN\n",
        "p.csv",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("drift_cm"), "{e}");
    let rows = parse_participants(
        "participant,distance_cm,synchrony,drift_cm\np1,15,sync,1\np1,15,sync,2\np2,15,sync,0\n",
        "p.csv",
    )
    .unwrap();
    let e = Observations::from_participants(&rows)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("participants") && e.contains("p1 at 15 cm"),
        "{e}"
    );
    let r = RecoveryOptions {
        design: RecoveryDesign::Participants { n: 1 },
        ..RecoveryOptions::default()
    };
    assert!(
        r.validate()
            .unwrap_err()
            .to_string()
            .contains("models.recovery.participants")
    );
}

#[test]
fn a_cancelled_fit_stops_and_says_so() {
    let obs = Observations::from_table(&table1()).unwrap();
    let set = synthetic_set(&obs.distances_cm);
    let model = RivalModel::new(Rival::FreeEnergy(VisuoTactile::Likelihood), &set).unwrap();
    let cancel = Cancel::new();
    cancel.cancel();
    let r = fit_until(
        &model,
        &obs,
        &[true; 6],
        None,
        &FitOptions::default(),
        &cancel,
    );
    assert!(matches!(r, Err(ExperimentError::Cancelled)), "{r:?}");
    let options = ModelOptions {
        rivals: vec!["null_constant".into(), "fe_likelihood".into()],
        ..ModelOptions::default()
    };
    let r = compare_models(&set, &obs, &options, &|| {}, &cancel);
    assert!(
        matches!(r, Err(ExperimentError::Cancelled)),
        "{:?}",
        r.err()
    );
    // The predictive checks of a finished comparison stop too (they simulate cohorts).
    let cmp = compare_models(&set, &obs, &options, &|| {}, &Cancel::never()).unwrap();
    let checks = CheckOptions::default();
    let r = predictive_checks(&set, &cmp, &obs, &checks, &cancel);
    assert!(matches!(r, Err(ExperimentError::Cancelled)), "{r:?}");
    let rows = predictive_checks(&set, &cmp, &obs, &checks, &Cancel::never()).unwrap();
    assert!(!rows.is_empty());
}
