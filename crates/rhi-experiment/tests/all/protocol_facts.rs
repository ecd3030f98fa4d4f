//! Two protocol facts checked by rhi-experiment's own tests, each against an independent
//! truth: the standard error of Table I's means follows from its degrees of freedom
//! (n = df + 1, checked against the paper's printed t values), and nothing touches the
//! skin during the settle phase while the first stroke is felt within one stroke period of
//! its end (the experimenter's schedule).

use rhi_core::fe::{Modality, VisuoTactile};
use rhi_experiment::{Condition, ExperimentConfig, Lab, TrialOptions, table1};
use rhi_sim::experimenter::Synchrony;
use rhi_sim::fake_arm::Side;

/// t = mean / (SD / √(df + 1)) reproduces every printed t of Table I to its two decimals
/// (within 0.006 for the rounding of the printed mean and SD); with n = df it would miss
/// the 40 cm row by 0.02.
#[test]
fn table_1_s_standard_errors_reproduce_its_t_values() {
    for h in table1() {
        assert_eq!(h.n(), h.df + 1);
        let t = h.mean_mm / h.sem_mm();
        assert!(
            (t - h.t).abs() < 0.006,
            "{} cm: mean/SEM = {t}, the paper prints t = {}",
            h.distance_cm,
            h.t
        );
    }
}

/// The settle phase has no touch; the stimulation starts at its end with a stroke that is
/// felt within one stroke period.
#[test]
fn no_touch_in_the_settle_phase_and_the_first_stroke_right_after() {
    for settle_s in [5.0, 2.5] {
        let mut config = ExperimentConfig::default();
        config.trial.settle_s = settle_s;
        config.trial.duration_s = settle_s + 5.0;
        let period = config.world.experimenter.stroke.period_s;
        let lab = Lab::new(config).unwrap();
        for (synchrony, seed) in [(Synchrony::Synchronous, 17), (Synchrony::Asynchronous, 23)] {
            let c = Condition {
                distance_cm: 20.0,
                side: Side::Lateral,
                modality: Modality::Both,
                synchrony,
                variant: VisuoTactile::Likelihood,
                seed,
                params: Default::default(),
            };
            let options = TrialOptions {
                record: true,
                ..TrialOptions::default()
            };
            let outcome = lab.run_trial(&c, &options).unwrap();
            let steps = outcome.record.unwrap();
            let touched: Vec<f64> = steps
                .world()
                .iter()
                .filter(|w| w.touch > 0.0)
                .map(|w| w.time_s)
                .collect();
            let first = touched.first().copied().unwrap_or(f64::INFINITY);
            assert!(
                first >= settle_s,
                "settle {settle_s} s, {synchrony:?}: touched at {first} s"
            );
            assert!(
                first < settle_s + period,
                "settle {settle_s} s, {synchrony:?}: first touch at {first} s"
            );
        }
    }
}
