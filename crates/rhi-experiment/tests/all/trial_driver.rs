//! The one trial loop against the protocol's ground truth: the settle phase ends where
//! `trial.settle_s` says (the row's settle error is the belief's there), and a closed-loop
//! trial ticks its live world and acts on it.

use rhi_experiment::{ActionTrialConfig, Condition, ExperimentConfig, Lab, TrialOptions};
use rhi_sim::experimenter::Synchrony;

fn condition(seed: u64) -> Condition {
    Condition::medial_both(20.0, Synchrony::Synchronous, seed)
}

fn lab(settle_s: f64, duration_s: f64) -> Lab {
    let mut config = ExperimentConfig::default();
    config.trial.settle_s = settle_s;
    config.trial.duration_s = duration_s;
    Lab::new(config).unwrap()
}

/// SPEC.md §4: the belief settles for `settle_s` with proprioception only; the row's
/// `settle_error_rad` is max_j |x̂_j − x_j| when that phase ends, i.e. after the
/// estimator step whose time is `settle_s` (read from the record's trace by its time).
#[test]
fn the_settle_error_is_the_beliefs_when_the_settle_phase_ends() {
    for (settle_s, seed) in [(1.5, 3), (2.25, 8)] {
        let lab = lab(settle_s, settle_s + 3.0);
        let options = TrialOptions {
            record: true,
            ..TrialOptions::default()
        };
        let outcome = lab.run_trial(&condition(seed), &options).unwrap();
        let record = outcome.record.unwrap();
        let trace = record.trace();
        let k = (0..record.len())
            .find(|&k| (trace.time_s(k) - settle_s).abs() < 1e-9)
            .expect("a step at the end of the settle phase");
        let belief = trace.belief().row(k).unwrap();
        let truth = &record.world()[k].x_true_rad;
        let error = belief
            .iter()
            .zip(truth)
            .map(|(b, x)| (b - x).abs())
            .fold(0.0, f64::max);
        assert_eq!(outcome.row.settle_error_rad, error, "settle {settle_s} s");
        // The relative drift is the drift over the distance (SPEC.md §4).
        let row = &outcome.row;
        assert_eq!(row.relative_drift, row.drift_cm / row.distance_cm);
        assert!(row.drift_cm != 0.0);
        // The illusion index (SPEC.md §4): the mean of g_t/(a1·a2) over the stimulation's
        // steps with a felt touch, from the record (the stimulation starts when the
        // settle phase ends).
        let estimator = &lab.config().estimator;
        let touched: Vec<f64> = (k + 1..record.len())
            .filter(|&j| record.world()[j].touch > 0.0)
            .map(|j| trace.g_t()[j])
            .collect();
        assert!(touched.len() > 3, "{} touched steps", touched.len());
        let index =
            touched.iter().sum::<f64>() / touched.len() as f64 / (estimator.a1 * estimator.a2);
        assert!(
            (row.illusion_index - index).abs() <= 1e-12 * index.abs(),
            "{} against {index}",
            row.illusion_index
        );
        // The belief started 0.2 rad off and has settled by then.
        assert!(error < 0.1, "settle {settle_s} s: {error}");
    }
}

/// A closed-loop trial runs on a live world: with the action off it is the replayed
/// trial, row for row; with it on the arm moves (the world took the commands).
#[test]
fn a_closed_loop_ticks_its_live_world_and_acts_on_it() {
    let lab = lab(1.0, 3.0);
    let c = condition(5);
    let replayed = lab.run_trial(&c, &TrialOptions::default()).unwrap().row;
    let off = lab
        .run_closed_loop(&c, &ActionTrialConfig::default(), &TrialOptions::default())
        .unwrap()
        .row;
    assert_eq!(format!("{replayed:?}"), format!("{:?}", off.row));
    assert_eq!(off.true_displacement_cm, 0.0);
    let on = ActionTrialConfig {
        enabled: true,
        ..ActionTrialConfig::default()
    };
    let acted = lab
        .run_closed_loop(&c, &on, &TrialOptions::default())
        .unwrap()
        .row;
    assert!(acted.max_command_rad_s > 0.0, "{acted:?}");
    assert!(acted.peak_true_displacement_cm > 0.0, "{acted:?}");
}

/// SPEC.md §4's phases against the trace: with own-arm vision on, the visual error unit
/// e_v is 0 while the protocol allows proprioception only (the settle phase; under
/// `localisation` also the pre-stimulation localisations and everything after the
/// stroking stops) and moves as soon as the stimulation starts. The phase times come from
/// the trial's configuration, rounded to steps of Δt.
#[test]
fn vision_is_on_exactly_during_the_stimulation() {
    for readout in [
        rhi_experiment::Readout::End,
        rhi_experiment::Readout::Localisation,
    ] {
        let mut config = ExperimentConfig::default();
        config.trial.readout = readout;
        config.trial.settle_s = 1.5;
        config.trial.duration_s = 4.0;
        config.trial.localisation = rhi_experiment::LocalisationConfig {
            count: 2,
            spacing_s: 1.0,
            delay_s: 1.0,
        };
        config.estimator.own_arm_vision = true;
        let lab = Lab::new(config).unwrap();
        let trial = &lab.config().trial;
        let dt = lab.config().estimator.dt_s;
        let start = (trial.stimulation_start_s() / dt).round() as usize;
        let stop = trial
            .stimulation_stop_s()
            .map_or(usize::MAX, |s| (s / dt).round() as usize);
        let options = TrialOptions {
            record: true,
            ..TrialOptions::default()
        };
        let record = lab
            .run_trial(&condition(2), &options)
            .unwrap()
            .record
            .unwrap();
        let e_v = record.trace().e_v();
        let mut seen_on = 0;
        for k in 0..record.len() {
            let on = e_v.row(k).unwrap().iter().any(|v| *v != 0.0);
            let allowed = k >= start && k < stop;
            assert!(
                on == allowed,
                "{readout:?}, step {k}: e_v on {on}, vision allowed {allowed}"
            );
            seen_on += usize::from(on);
        }
        assert!(seen_on > 10, "{readout:?}: vision on for {seen_on} steps");
    }
}
