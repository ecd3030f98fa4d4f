//! A fixed number of held world ticks, for counting a held tick's instructions
//! (benches/README.md, "The held tick against its skin-only floor"): the stroking world of
//! the `world` bench, 20 ticks to settle, then N held ticks. Prints a sum over the ticks'
//! proximities and brush positions, so that two builds can be seen to tick alike.
//!
//! `valgrind --tool=cachegrind --cache-sim=no target/release/examples/held_ticks 1000`,
//! minus the same with 0.

use rhi::sim::experimenter::ExperimenterConfig;
use rhi::sim::world::{World, WorldConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = match std::env::args().nth(1) {
        Some(n) => n.parse()?,
        None => 0,
    };
    let mut world = World::new(WorldConfig {
        experimenter: ExperimenterConfig {
            start_s: 0.0,
            ..Default::default()
        },
        ..Default::default()
    })?;
    world.run(20)?;
    let mut sum = 0.0;
    for _ in 0..n {
        let tick = world.tick()?;
        sum += tick.truth.proximity.iter().sum::<f64>() + tick.truth.real_brush_m[0];
    }
    println!("{sum:?}");
    Ok(())
}
