//! Reaching (SPEC.md "Reaching"), measured: the true end-effector's distance to a goal
//! 10 cm away (image goal, and a joint goal), with a wrong (0.2 rad) and a right initial
//! belief, over 60 s. Prints; asserts nothing (the invariant is in
//! tests/active_inference.rs). `cargo run --example reaching`.

#![allow(clippy::print_stdout)]

use rhi::experiment::{ActionStep, ActionTrialConfig, ReachOptions};
use rhi::experiment::{Cancel, ExperimentConfig, Lab};
use rhi::sim::experimenter::Synchrony;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let lab = Lab::new(ExperimentConfig::default())?;
    let home = lab
        .world(lab.stream_config(0, Synchrony::Synchronous))?
        .home_x();
    for (gain, err) in [(2.0, 0.2), (2.0, 0.0), (8.0, 0.2), (8.0, 0.0)] {
        for joint in [false, true] {
            let goal_joint_rad = joint.then(|| {
                home.iter()
                    .zip([0.1, -0.1, 0.1])
                    .map(|(h, d)| h + d)
                    .collect()
            });
            let action = ActionTrialConfig {
                gain,
                goal_joint_rad,
                ..ActionTrialConfig::default()
            };
            let options = ReachOptions {
                duration_s: 60.0,
                initial_error_rad: Some(err),
                record: true,
                ..ReachOptions::default()
            };
            let o = lab.run_reaching(&options, &action, &Cancel::never())?;
            let record = o.record.as_deref().unwrap_or_default();
            let cm = |p: [f64; 3]| {
                100.0
                    * (0..3)
                        .map(|i| (p[i] - o.goal_m[i]).powi(2))
                        .sum::<f64>()
                        .sqrt()
            };
            let goal = if joint { "joint goal" } else { "image goal" };
            print!(
                "{goal}, action gain {gain}, initial error {err} rad: start {:.2} cm, reached \
                 {:?}, min {:.2} cm |",
                o.start_distance_cm, o.reached_at_s, o.min_distance_cm
            );
            for t in [1.0, 2.5, 5.0, 10.0, 20.0, 40.0, 60.0] {
                if let Some(s) = record.iter().find(|s: &&ActionStep| s.time_s >= t - 1e-9) {
                    print!(
                        " {t} s: true {:.2}, belief {:.2};",
                        cm(s.end_effector_m),
                        cm(s.believed_end_effector_m)
                    );
                }
            }
            println!();
        }
    }
    Ok(())
}
