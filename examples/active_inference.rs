//! The measurements behind tests/active_inference.rs and the README's "Active inference"
//! section, printed: the wall time of a live 12 s trial with the action off (the arm held:
//! rapier's integration skipped) and on (integrated every step), side by side, and per
//! seed the drift, the true end-effector displacement and the clamped force.
//!
//! `cargo run --release --example active_inference`

use rhi::core::fe::{Modality, VisuoTactile};
use rhi::experiment::{
    ActionRow, ActionTrialConfig, Condition, ExperimentConfig, Lab, TrialOptions,
};
use rhi::sim::experimenter::Synchrony;
use rhi::sim::fake_arm::Side;

fn condition(distance_cm: f64, synchrony: Synchrony, modality: Modality, seed: u64) -> Condition {
    Condition {
        distance_cm,
        side: Side::Medial,
        modality,
        synchrony,
        variant: VisuoTactile::Likelihood,
        seed,
        params: Default::default(),
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let lab = Lab::new(ExperimentConfig::default())?;
    let closed = |c: &Condition,
                  action: &ActionTrialConfig|
     -> Result<ActionRow, Box<dyn std::error::Error>> {
        Ok(lab
            .run_closed_loop(c, action, &TrialOptions::default())?
            .row)
    };
    let timed = |action: &ActionTrialConfig| -> Result<f64, Box<dyn std::error::Error>> {
        let start = std::time::Instant::now();
        for seed in 0..5 {
            closed(
                &condition(15.0, Synchrony::Synchronous, Modality::Both, seed),
                action,
            )?;
        }
        Ok(start.elapsed().as_secs_f64() / 5.0)
    };
    let (off, on) = (
        timed(&ActionTrialConfig::default())?,
        timed(&ActionTrialConfig::on(false))?,
    );
    println!(
        "live trial: action off {:.1} ms, on {:.1} ms (ratio {:.2})",
        1e3 * off,
        1e3 * on,
        on / off
    );
    let free = ActionTrialConfig::on(false);
    let clamped = ActionTrialConfig::on(true);
    for (label, distance, synchrony, modality) in [
        ("sync 15", 15.0, Synchrony::Synchronous, Modality::Both),
        ("async 15", 15.0, Synchrony::Asynchronous, Modality::Both),
        ("sync 40", 40.0, Synchrony::Synchronous, Modality::Both),
        (
            "proprio 15",
            15.0,
            Synchrony::Synchronous,
            Modality::Proprioception,
        ),
    ] {
        for seed in 0..3 {
            let c = condition(distance, synchrony, modality, seed);
            let a = closed(&c, &free)?;
            let f = closed(&c, &clamped)?;
            println!(
                "{label} seed {seed}: drift {:.4} cm, true displacement {:.4} cm (peak {:.4}), \
                 max |a| {:.5} rad/s; clamped: force {:.5} N, drift {:.4} cm",
                a.row.drift_cm,
                a.true_displacement_cm,
                a.peak_true_displacement_cm,
                a.max_command_rad_s,
                f.force_toward_fake_n,
                f.row.drift_cm
            );
        }
    }
    Ok(())
}
