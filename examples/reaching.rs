//! Reaching (SPEC.md "Reaching", "The second-order belief"), measured over seeds 0–9 and
//! both sides of the arm's start: the first-order belief (the defaults) beside the
//! second-order belief with the action's own precisions (σ_a,p = 0.1, Oliver et al.'s
//! `var_a_encoders`), from a belief 0.2 rad off and from the encoders, a joint goal and an
//! image goal 10 cm away, then the second-order belief under encoder noise (5°, 20°, 40°)
//! and 10 % missed frames of the own hand; and the rubber-hand closed loop under both
//! beliefs. Prints markdown tables (the README's); asserts nothing (the invariant is in
//! tests/all/active_inference.rs, on seeds 10–19).
//!
//! `cargo run --release --example reaching` (the noise figure: `target/reaching_noise.svg`
//! and `.png`)

#![allow(clippy::print_stdout)]

use rhi::core::fe::SecondOrderConfig;
use rhi::experiment::{
    ActionTrialConfig, Cancel, Condition, ExperimentConfig, Lab, ReachGoal, ReachOptions,
    TrialOptions,
};
use rhi::sim::experimenter::Synchrony;

const SEEDS: std::ops::Range<u64> = 0..10;

/// The second-order belief with the action's own proprioceptive variance.
fn second_order() -> ActionTrialConfig {
    ActionTrialConfig {
        sigma_p: Some(vec![0.1; 3]),
        second_order: Some(SecondOrderConfig::default()),
        ..ActionTrialConfig::default()
    }
}

struct Cell {
    reached: usize,
    stayed: usize,
    n: usize,
    times: Vec<f64>,
    final_cm: Vec<f64>,
    /// Every trial: its final distance and when it first reached (any time).
    trials: Vec<(f64, Option<f64>)>,
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Reaching trials of 10 s over the seeds and both sides: reached within 1 cm before 5 s,
/// and stayed within 1 cm for the 5 s after.
fn measure(
    lab: &Lab,
    action: &ActionTrialConfig,
    joint: bool,
    from_encoders: bool,
) -> Result<Cell, Box<dyn std::error::Error>> {
    let world = lab.world(lab.stream_config(0, Synchrony::Synchronous))?;
    let home = world.home_x();
    let mut cell = Cell {
        reached: 0,
        stayed: 0,
        n: 0,
        times: Vec::new(),
        final_cm: Vec::new(),
        trials: Vec::new(),
    };
    for side in [1.0, -1.0] {
        for seed in SEEDS {
            // The default image goal is 10 cm toward the fake arm's side; the other side
            // is its mirror through the start (the goal's own direction, reversed).
            let goal = if joint {
                ReachGoal::Joints(
                    home.iter()
                        .zip([0.1, -0.1, 0.1])
                        .map(|(h, d)| h + side * d)
                        .collect(),
                )
            } else {
                let probe = ReachOptions {
                    duration_s: 0.05,
                    ..ReachOptions::default()
                };
                let o = lab.run_reaching(&probe, action, &Cancel::never())?;
                let ee = world.arm().end_effector_x(&home)?;
                let start = [ee.x, ee.y, ee.z];
                ReachGoal::WorldOffset(std::array::from_fn(|i| side * (o.goal_m[i] - start[i])))
            };
            let options = ReachOptions {
                seed,
                goal: Some(goal),
                duration_s: 10.0,
                belief_from_encoders: from_encoders,
                record: true,
                ..ReachOptions::default()
            };
            let o = lab.run_reaching(&options, action, &Cancel::never())?;
            let record = o.record.as_deref().unwrap_or_default();
            let cm = |p: [f64; 3]| {
                100.0
                    * (0..3)
                        .map(|i| (p[i] - o.goal_m[i]).powi(2))
                        .sum::<f64>()
                        .sqrt()
            };
            cell.n += 1;
            cell.final_cm.push(o.final_distance_cm);
            cell.trials.push((o.final_distance_cm, o.reached_at_s));
            if let Some(t0) = o.reached_at_s.filter(|&t| t < 5.0) {
                cell.reached += 1;
                cell.times.push(t0);
                let stayed = record
                    .iter()
                    .filter(|s| s.time_s >= t0 && s.time_s <= t0 + 5.0)
                    .all(|s| cm(s.end_effector_m) <= 1.0);
                cell.stayed += usize::from(stayed);
            }
        }
    }
    Ok(cell)
}

fn row(label: &str, c: &mut Cell) {
    println!(
        "| {label} | {}/{} | {}/{} | {:.2} | {:.2} |",
        c.reached,
        c.n,
        c.stayed,
        c.n,
        median(&mut c.times),
        median(&mut c.final_cm)
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let lab = Lab::new(ExperimentConfig::default())?;
    println!(
        "| belief, goal, start | reached < 5 s | stayed 5 s | median time, s | median final, cm |"
    );
    println!("|---|---|---|---|---|");
    for (name, action) in [
        ("first order", ActionTrialConfig::default()),
        ("second order", second_order()),
    ] {
        for joint in [true, false] {
            for enc in [false, true] {
                let goal = if joint { "joint goal" } else { "image goal" };
                let start = if enc {
                    "from the encoders"
                } else {
                    "0.2 rad off"
                };
                let mut c = measure(&lab, &action, joint, enc)?;
                row(&format!("{name}, {goal}, {start}"), &mut c);
            }
        }
    }

    println!();
    println!("Second order, joint goal, from the encoders, under noise:");
    println!();
    println!(
        "| encoder noise, misses | reached < 5 s | stayed 5 s | median time, s | median final, cm |"
    );
    println!("|---|---|---|---|---|");
    let mut points = Vec::new();
    for (deg, miss) in [(0.0, 0.0), (5.0, 0.0), (20.0, 0.0), (40.0, 0.0), (0.0, 0.1)] {
        let mut config = ExperimentConfig::default();
        if deg > 0.0 {
            config.world.noise.joint_sd_rad = f64::to_radians(deg);
        }
        config.world.noise.own_hand_miss_rate = miss;
        let noisy = Lab::new(config)?;
        let mut c = measure(&noisy, &second_order(), true, true)?;
        if miss == 0.0 {
            let noise_deg = if deg > 0.0 {
                deg
            } else {
                f64::to_degrees(0.005)
            };
            points.extend(c.trials.iter().map(|&(final_cm, reached_s)| {
                rhi::report::action::ReachNoisePoint {
                    noise_deg,
                    final_cm,
                    reached_s,
                }
            }));
        }
        let label = if deg > 0.0 {
            format!("σ_q = {deg}°")
        } else if miss > 0.0 {
            format!("{:.0} % of frames miss the hand", 100.0 * miss)
        } else {
            "σ_q = 0.005 rad (the default)".to_owned()
        };
        row(&label, &mut c);
    }

    let stem = std::path::Path::new("target").join("reaching_noise");
    for f in rhi::report::action::reach_noise_figure(&stem, &points, 1.0)? {
        println!();
        println!("figure: {}", f.display());
    }

    println!();
    println!("The rubber-hand closed loop (15 cm, medial, seeds 0–9, mean ± SD):");
    println!();
    println!(
        "| belief | synchrony | free: true displacement, cm | clamped: force toward fake, N |"
    );
    println!("|---|---|---|---|");
    for (name, base) in [
        ("first order", ActionTrialConfig::default()),
        ("second order", second_order()),
    ] {
        for synchrony in [Synchrony::Synchronous, Synchrony::Asynchronous] {
            let mut moved = Vec::new();
            let mut force = Vec::new();
            for seed in SEEDS {
                let c = Condition::medial_both(15.0, synchrony, seed);
                for clamped in [false, true] {
                    let action = ActionTrialConfig {
                        enabled: true,
                        clamped,
                        ..base.clone()
                    };
                    let r = lab
                        .run_closed_loop(&c, &action, &TrialOptions::default())?
                        .row;
                    if clamped {
                        force.push(r.force_toward_fake_n);
                    } else {
                        moved.push(r.true_displacement_cm);
                    }
                }
            }
            let stats = |v: &[f64]| {
                let m = v.iter().sum::<f64>() / v.len() as f64;
                let sd =
                    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt();
                format!("{m:+.3} ± {sd:.3}")
            };
            println!(
                "| {name} | {synchrony:?} | {} | {} |",
                stats(&moved),
                stats(&force)
            );
        }
    }
    Ok(())
}
