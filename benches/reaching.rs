//! The cost of a trial with the action on, side by side in one run (SPEC.md "Reaching",
//! "The second-order belief"): a 5 s reaching trial with the second-order belief (a joint
//! goal 10 cm away, from the encoders), the same with the first-order belief, and a 5 s
//! first-order closed-loop rubber-hand trial (15 cm, synchronous, the arm free). Each is a
//! whole trial: world built, every tick, estimator, action; the lab (its learned g_v) is
//! built once, outside.
//!
//! `cargo bench --bench reaching`; results in benches/README.md ("Reaching").

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rhi::core::fe::SecondOrderConfig;
use rhi::experiment::{
    ActionTrialConfig, Cancel, Condition, ExperimentConfig, Lab, ReachGoal, ReachOptions,
    TrialOptions,
};
use rhi::sim::experimenter::Synchrony;

fn bench_reaching(c: &mut Criterion) {
    let mut config = ExperimentConfig::default();
    // The closed-loop trial as long as the reaching one: 5 s, the first 1 s settling.
    config.trial.duration_s = 5.0;
    config.trial.settle_s = 1.0;
    let lab = Lab::new(config).unwrap();
    let home = lab
        .world(lab.stream_config(0, Synchrony::Synchronous))
        .unwrap()
        .home_x();
    let goal: Vec<f64> = home
        .iter()
        .zip([0.1, -0.1, 0.1])
        .map(|(h, d)| h + d)
        .collect();
    let options = ReachOptions {
        goal: Some(ReachGoal::Joints(goal)),
        duration_s: 5.0,
        belief_from_encoders: true,
        ..ReachOptions::default()
    };
    let second = ActionTrialConfig {
        sigma_p: Some(vec![0.1; 3]),
        second_order: Some(SecondOrderConfig::default()),
        ..ActionTrialConfig::default()
    };
    let first = ActionTrialConfig::default();
    let condition = Condition::medial_both(15.0, Synchrony::Synchronous, 1);
    let mut group = c.benchmark_group("trial with the action, 5 s");
    group.sample_size(10);
    group.bench_function("reaching, second-order belief", |b| {
        b.iter(|| {
            black_box(
                lab.run_reaching(&options, &second, &Cancel::never())
                    .unwrap(),
            )
        })
    });
    group.bench_function("reaching, first-order belief", |b| {
        b.iter(|| {
            black_box(
                lab.run_reaching(&options, &first, &Cancel::never())
                    .unwrap(),
            )
        })
    });
    let closed = ActionTrialConfig::on(false);
    group.bench_function("rubber-hand closed loop, first-order belief", |b| {
        b.iter(|| {
            black_box(
                lab.run_closed_loop(&condition, &closed, &TrialOptions::default())
                    .unwrap(),
            )
        })
    });
    group.finish();
}

criterion_group! {
    name = benches;
    // No plots: criterion's plotters backend needs system fonts the CI machine lacks.
    config = Criterion::default().without_plots();
    targets = bench_reaching
}
criterion_main!(benches);
