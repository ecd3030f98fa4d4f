//! The cost of a trial's Foxglove log, side by side in one run (benches/README.md):
//! a 12 s trial without a log, with the log and no images (`--image-rate-hz 0`) and with
//! the log and its rendered head camera at 10 Hz (the default), each on a fresh world
//! stream (a new seed per trial, as `rhi trial` runs it: the world is simulated first),
//! interleaved so that a loaded machine slows all three alike; then the same three on one
//! already simulated stream (as a sweep's later trials run).
//!
//! `cargo run --release --example trial_log_cost [-- REPEATS]`

use std::time::Instant;

use rhi::core::fe::{Modality, VisuoTactile};
use rhi::experiment::{Condition, ExperimentConfig, Lab, TrialOptions};
use rhi::sim::experimenter::Synchrony;
use rhi::sim::fake_arm::Side;

fn condition(seed: u64) -> Condition {
    Condition {
        distance_cm: 15.0,
        side: Side::Medial,
        modality: Modality::Both,
        synchrony: Synchrony::Synchronous,
        variant: VisuoTactile::Likelihood,
        seed,
        params: Default::default(),
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let repeats: u64 = match std::env::args().nth(1) {
        Some(n) => n.parse()?,
        None => 5,
    };
    let lab = Lab::new(ExperimentConfig::default())?;
    let dir = std::env::temp_dir().join(format!("rhi-trial-log-cost-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let options = |kind: usize| TrialOptions {
        mcap: (kind > 0).then(|| dir.join(format!("trial-{kind}.mcap"))),
        image_rate_hz: (kind == 1).then_some(0.0),
        ..TrialOptions::default()
    };
    let names = ["no log", "log, no images", "log + 10 Hz images"];
    let mut fresh = [0.0f64; 3];
    let mut cached = [0.0f64; 3];
    let mut bytes = [0u64; 3];
    // Warm-up: g_v is learned, the code paths run once.
    for kind in 0..3 {
        lab.run_trial(&condition(1), &options(kind))?;
    }
    for r in 0..repeats {
        for (kind, total) in fresh.iter_mut().enumerate() {
            let c = condition(1000 + 10 * r + kind as u64);
            let start = Instant::now();
            lab.run_trial(&c, &options(kind))?;
            *total += start.elapsed().as_secs_f64();
        }
        for (kind, total) in cached.iter_mut().enumerate() {
            let start = Instant::now();
            let outcome = lab.run_trial(&condition(1), &options(kind))?;
            *total += start.elapsed().as_secs_f64();
            if let Some(path) = outcome.log {
                bytes[kind] = std::fs::metadata(path)?.len();
            }
        }
    }
    let n = repeats as f64;
    println!("12 s trial, {repeats} repeats each, mean wall time:");
    for kind in 0..3 {
        println!(
            "  {:<20} fresh stream {:7.1} ms ({:.2}x)   cached stream {:7.1} ms ({:.2}x)   log {:.1} MB",
            names[kind],
            1e3 * fresh[kind] / n,
            fresh[kind] / fresh[0],
            1e3 * cached[kind] / n,
            cached[kind] / cached[0],
            bytes[kind] as f64 / 1e6,
        );
    }
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
