//! The robot illusion index (SPEC.md §4): the trial row's value is the
//! mean, over the stimulation's steps with a felt touch in the trial's own record, of
//! g_t / (a1·a2); it lies in [0, 1]; and it follows the factors of the paper's touch
//! likelihood: asynchronous touch (δ ≥ 0.5 s) bounds it by exp(−b2·0.5²), and a fake arm
//! far outside the spatial window gives less than one inside it.

use rhi::experiment::{Condition, ExperimentConfig, Lab, TrialOptions};
use rhi::sim::experimenter::Synchrony;
use std::sync::OnceLock;

fn lab() -> &'static Lab {
    static LAB: OnceLock<Lab> = OnceLock::new();
    LAB.get_or_init(|| Lab::new(ExperimentConfig::default()).expect("default lab"))
}

fn condition(distance_cm: f64, synchrony: Synchrony, seed: u64) -> Condition {
    Condition::medial_both(distance_cm, synchrony, seed)
}

#[test]
fn the_index_is_the_mean_touched_likelihood_of_the_stimulation() {
    let lab = lab();
    let options = TrialOptions {
        record: true,
        ..TrialOptions::default()
    };
    let e = &lab.config().estimator;
    let scale = e.a1 * e.a2;
    let settle = lab.config().trial.settle_s;
    for (d, synchrony, seed) in [
        (15.0, Synchrony::Synchronous, 3),
        (25.0, Synchrony::Synchronous, 4),
        (15.0, Synchrony::Asynchronous, 5),
    ] {
        let out = lab
            .run_trial(&condition(d, synchrony, seed), &options)
            .unwrap();
        let record = out.record.as_ref().unwrap();
        let g_t = record.trace().g_t();
        let (mut sum, mut n) = (0.0, 0usize);
        for (step, g) in record.world().iter().zip(g_t) {
            // The stimulation: after the settle phase (steps are stamped at their end).
            if step.time_s > settle + 1e-9 && step.touch > 0.0 {
                sum += g / scale;
                n += 1;
            }
        }
        assert!(n > 0, "no touched step");
        let want = sum / n as f64;
        let got = out.row.illusion_index;
        assert!(
            (got - want).abs() <= 1e-12 * want.abs().max(1e-300),
            "{d} cm {synchrony:?}: index {got} vs the record's {want}"
        );
        assert!((0.0..=1.0).contains(&got), "{got}");
    }
}

#[test]
fn the_index_follows_the_likelihood_factors() {
    let lab = lab();
    let index = |d: f64, synchrony: Synchrony| {
        (1..=3)
            .map(|seed| {
                lab.run_trial(&condition(d, synchrony, seed), &TrialOptions::default())
                    .unwrap()
                    .row
                    .illusion_index
            })
            .sum::<f64>()
            / 3.0
    };
    let b2 = lab.config().estimator.b2;
    let sync_15 = index(15.0, Synchrony::Synchronous);
    let async_15 = index(15.0, Synchrony::Asynchronous);
    // Asynchronous: every felt touch comes ≥ 0.5 s after the seen one, so the temporal
    // factor is at most exp(−b2·0.25) (the spatial factor is at most 1).
    assert!(
        async_15 <= (-b2 * 0.25).exp() + 1e-12,
        "asynchronous index {async_15} above exp(−b2/4)"
    );
    assert!(
        sync_15 > 10.0 * async_15,
        "sync {sync_15} vs async {async_15}"
    );
    // A fake arm 100 cm away lies far outside the spatial window.
    let far = index(100.0, Synchrony::Synchronous);
    assert!(far < sync_15, "100 cm {far} vs 15 cm {sync_15}");
}
