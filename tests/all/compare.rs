//! `rhi compare` on a small grid: the free-energy estimator and the causal-inference
//! observer on the same simulated trials.
//!
//! The expectations are the two accounts' qualitative predictions: hypothesis
//! selection gives an all-or-none drift per trial where the observer is undecided
//! (posterior of a common cause near 0.5 on average), so the per-trial drifts there are
//! bimodal; prediction-error fusion gives a graded drift whose per-trial distribution
//! stays unimodal. Bimodality is judged by the usual criterion BC > 5/9 (the value of a
//! uniform distribution; Pfister et al. 2013), not by numbers of an earlier run, and with a
//! margin for the sampling noise of a few dozen trials: the one-sided 95 % percentile
//! bootstrap interval of the BC must lie wholly on its side of 5/9. A change that leaves
//! the shape of the distributions alone (another skin threshold, another seed range) then
//! cannot flip the judgement by moving a point estimate across 5/9.

use rhi::core::bci::DecisionRule;
use rhi::core::fe::{Modality, VisuoTactile};
use rhi::experiment::bimodality_coefficient;
use rhi::experiment::{
    Account, CompareConfig, CompareRow, Condition, ExperimentConfig, Lab, TrialOptions, compare,
    summarise_compare,
};
use rhi::sim::experimenter::Synchrony;
use std::sync::OnceLock;

const BIMODAL: f64 = 5.0 / 9.0;
/// Bootstrap resamples per judgement.
const RESAMPLES: usize = 2000;

/// SplitMix64 (Steele, Lea & Flood 2014): a small seeded generator for the bootstrap's
/// resampling indices, so the judgement is the same on every run.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        // Multiply-shift: uniform enough for n ≪ 2^32.
        (((self.next() >> 32) * n as u64) >> 32) as usize
    }
}

/// The 5th and 95th percentiles of the bimodality coefficient over bootstrap resamples (with
/// replacement, the sample's size) of `values`: a one-sided 95 % interval either way.
/// Resamples without spread (BC undefined) are left out.
fn bc_interval(values: &[f64]) -> (f64, f64) {
    let mut rng = SplitMix64(0x5EED);
    let mut resample = vec![0.0; values.len()];
    let mut bcs: Vec<f64> = (0..RESAMPLES)
        .map(|_| {
            for v in resample.iter_mut() {
                *v = values[rng.below(values.len())];
            }
            bimodality_coefficient(&resample)
        })
        .filter(|bc| bc.is_finite())
        .collect();
    assert!(bcs.len() > RESAMPLES / 2, "too few resamples with spread");
    bcs.sort_by(f64::total_cmp);
    let at = |q: f64| bcs[((bcs.len() - 1) as f64 * q).round() as usize];
    (at(0.05), at(0.95))
}

/// The trial drifts of one account in one condition.
fn drifts(
    account: Account,
    distance_cm: f64,
    synchrony: Synchrony,
    stimulation_s: f64,
) -> Vec<f64> {
    rows()
        .iter()
        .filter(|r| {
            r.account == account
                && r.distance_cm == distance_cm
                && r.synchrony == synchrony
                && r.stimulation_s == stimulation_s
        })
        .map(|r| r.drift_cm)
        .collect()
}

fn lab() -> &'static Lab {
    static LAB: OnceLock<Lab> = OnceLock::new();
    // Preset `calibrated` (the `end` fit): the comparison's guide states its tables and
    // claims for `--preset calibrated`.
    LAB.get_or_init(|| {
        Lab::new(ExperimentConfig::with_preset("calibrated").expect("preset")).expect("lab")
    })
}

fn small() -> CompareConfig {
    CompareConfig {
        distances_cm: vec![15.0, 25.0, 30.0],
        synchrony: vec![Synchrony::Synchronous, Synchrony::Asynchronous],
        seeds: 24,
        stimulation_s: vec![7.0, 20.0],
        ..CompareConfig::default()
    }
}

fn rows() -> &'static [CompareRow] {
    static ROWS: OnceLock<Vec<CompareRow>> = OnceLock::new();
    ROWS.get_or_init(|| compare(lab(), &small(), &|| {}).expect("compare"))
}

#[test]
fn selection_is_bimodal_where_undecided_and_fusion_stays_unimodal() {
    let summaries = summarise_compare(rows());
    for s in &summaries {
        let (low, high) = bc_interval(&drifts(
            s.account,
            s.distance_cm,
            s.synchrony,
            s.stimulation_s,
        ));
        eprintln!(
            "{:?} {} cm {:?} {} s: P {:.2}, BC {:.3} [{low:.3}, {high:.3}], intermediate {:.2}",
            s.account,
            s.distance_cm,
            s.synchrony,
            s.stimulation_s,
            s.posterior_mean,
            s.bimodality,
            s.intermediate_fraction
        );
    }
    let selection = Account::CausalInference(DecisionRule::Selection);
    let undecided: Vec<_> = summaries
        .iter()
        .filter(|s| s.account == selection && (0.25..=0.75).contains(&s.posterior_mean))
        .collect();
    assert!(
        !undecided.is_empty(),
        "the small grid must contain a condition where the observer is undecided: {:?}",
        summaries
            .iter()
            .filter(|s| s.account == selection)
            .map(|s| (s.distance_cm, s.stimulation_s, s.posterior_mean))
            .collect::<Vec<_>>()
    );
    for u in &undecided {
        let (low, _) = bc_interval(&drifts(
            u.account,
            u.distance_cm,
            u.synchrony,
            u.stimulation_s,
        ));
        assert!(
            low > BIMODAL,
            "selection at {} cm, {} s (P = {:.2}): BC {:.3}, its bootstrap 5th percentile \
             {low:.3} should exceed 5/9",
            u.distance_cm,
            u.stimulation_s,
            u.posterior_mean,
            u.bimodality
        );
        assert!(
            u.intermediate_fraction < 0.2,
            "selection at {} cm: {:.2} of trials intermediate",
            u.distance_cm,
            u.intermediate_fraction
        );
        for variant in [VisuoTactile::Likelihood, VisuoTactile::GatedFusion] {
            let fe = summaries
                .iter()
                .find(|s| {
                    s.account == Account::FreeEnergy(variant)
                        && s.distance_cm == u.distance_cm
                        && s.synchrony == u.synchrony
                        && s.stimulation_s == u.stimulation_s
                })
                .expect("the same condition for the free-energy estimator");
            let (_, high) = bc_interval(&drifts(
                fe.account,
                fe.distance_cm,
                fe.synchrony,
                fe.stimulation_s,
            ));
            assert!(
                high < BIMODAL,
                "{variant:?} at {} cm: BC {:.3}, its bootstrap 95th percentile {high:.3} \
                 should stay below 5/9",
                fe.distance_cm,
                fe.bimodality
            );
            assert!(
                fe.intermediate_fraction > 0.3,
                "{variant:?} at {} cm: only {:.2} of trials intermediate",
                fe.distance_cm,
                fe.intermediate_fraction
            );
        }
    }
    // Everywhere, not only where the observer is undecided, the fusion drift is unimodal
    // and graded: synchronous drift positive and below the capture of the rubber hand.
    // Here the point estimate is judged: with 24 trials per condition a near-normal sample's
    // bootstrap 95th percentile of BC lies around 0.50–0.56 (measured: 0.562 for gated fusion
    // at 15 cm, 7 s; up to 0.68 for the asynchronous conditions, whose drift is ≈ 0), so
    // the interval judgement is kept for the undecided conditions above, where the two
    // accounts' predictions part.
    for s in summaries
        .iter()
        .filter(|s| matches!(s.account, Account::FreeEnergy(_)))
    {
        assert!(s.bimodality < BIMODAL, "{s:?}");
        if s.synchrony == Synchrony::Synchronous {
            assert!(
                s.drift_mean_cm > 0.0 && s.drift_mean_cm < 0.5 * s.distance_cm,
                "{s:?}"
            );
        }
    }
}

#[test]
fn asynchronous_stroking_rejects_a_common_cause() {
    // Onsets 0.5–1 s apart (SPEC.md §3) against timing noise of 0.1 s: each stroke's
    // temporal evidence favours separate causes, so after several strokes the posterior
    // is near 0 and no read-out drifts toward the rubber hand on average.
    let summaries = summarise_compare(rows());
    for s in summaries.iter().filter(|s| {
        matches!(s.account, Account::CausalInference(_))
            && s.synchrony == Synchrony::Asynchronous
            && s.stimulation_s == 20.0
    }) {
        assert!(s.posterior_mean < 0.01, "{s:?}");
        assert!(s.drift_mean_cm.abs() < 0.2 * s.distance_cm, "{s:?}");
    }
}

#[test]
fn both_accounts_see_the_same_trials() {
    // The instant free-energy read-out after 7 s of stimulation is the end-of-trial
    // drift of a lone trial of the same condition lasting settle + 7 s, and the observer's strokes are the
    // experimenter's strokes detected by both senses.
    let config = CompareConfig {
        distances_cm: vec![20.0],
        synchrony: vec![Synchrony::Synchronous],
        seeds: 1,
        first_seed: 7,
        stimulation_s: vec![7.0],
        fe_window_s: 0.0,
        variants: vec![VisuoTactile::Likelihood],
        readouts: vec![DecisionRule::Selection],
        ..CompareConfig::default()
    };
    let rows = compare(lab(), &config, &|| {}).unwrap();
    let fe = rows
        .iter()
        .find(|r| r.account == Account::FreeEnergy(VisuoTactile::Likelihood))
        .unwrap();
    let bci = rows
        .iter()
        .find(|r| r.account == Account::CausalInference(DecisionRule::Selection))
        .unwrap();
    let mut long = lab().config().clone();
    long.trial.duration_s = long.trial.settle_s + 7.0;
    let lone = Lab::with_gv(long, lab().gv().clone()).unwrap();
    let condition = Condition {
        distance_cm: 20.0,
        side: config.side,
        modality: Modality::Both,
        synchrony: Synchrony::Synchronous,
        variant: VisuoTactile::Likelihood,
        seed: 7,
        params: Default::default(),
    };
    let outcome = lone
        .run_trial(&condition, &TrialOptions::default())
        .unwrap();
    assert_eq!(fe.drift_cm, outcome.row.drift_cm);
    // One stroke every 2 s from the start of the stimulation (SPEC.md §3): 7 s hold 3 or
    // 4 detected stroke onsets per sense; every observer stroke is one of them.
    assert!(bci.strokes >= 3, "{bci:?}");
    assert!(bci.strokes <= outcome.row.tactile_onsets.min(outcome.row.visual_onsets));
    assert_eq!(fe.strokes, bci.strokes);
}

/// `rhi compare --json` prints one object: the summary (the rows of compare_summary.json)
/// and the verdict (null under `--no-verdict`).
#[test]
fn compare_json_prints_the_summary_and_the_verdict() {
    let dir = crate::common::folder("compare-json");
    let out = crate::common::rhi(&[
        "compare",
        "--seeds",
        "2",
        "--stimulation-s",
        "7",
        "--no-verdict",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let printed: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("compare_summary.json")).unwrap())
            .unwrap();
    assert_eq!(printed["summary"], written);
    assert!(printed["verdict"].is_null(), "{}", printed["verdict"]);
    assert_eq!(printed.as_object().unwrap().len(), 2);
}
