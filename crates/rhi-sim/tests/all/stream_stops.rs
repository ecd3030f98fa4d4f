//! Streams that differ only in when the stroking stops, simulated together
//! (`WorldStream::simulate_stops`), against each world simulated on its own from t = 0.

use rhi_sim::SimError;
use rhi_sim::cancel::Cancel;
use rhi_sim::experimenter::{ExperimenterConfig, Synchrony};
use rhi_sim::stream::WorldStream;
use rhi_sim::world::{World, WorldConfig};

/// Stroking from 1 s, the world stopping at `stop_s`.
fn config(seed: u64, synchrony: Synchrony, stop_s: Option<f64>) -> WorldConfig {
    WorldConfig {
        seed,
        experimenter: ExperimenterConfig {
            start_s: 1.0,
            stop_s,
            synchrony,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// Ticks of `s` seconds at the default sensor rate.
fn ticks(world: &World, s: f64) -> usize {
    (s / world.sensor_period_s()).round() as usize
}

/// Each stream of `stops` against the world built with its stop and simulated alone.
fn check(seed: u64, synchrony: Synchrony, own_stop: Option<f64>, stops: &[(f64, f64)]) {
    let world = World::new(config(seed, synchrony, own_stop)).unwrap();
    let stops: Vec<(f64, usize)> = stops
        .iter()
        .map(|&(s, len)| (s, ticks(&world, len)))
        .collect();
    let mut seen = Vec::new();
    WorldStream::simulate_stops(world, &stops, &Cancel::never(), |i, branch| {
        let (stop_s, n) = stops[i];
        let alone = WorldStream::simulate(config(seed, synchrony, Some(stop_s)), n)?;
        assert_eq!(branch.ticks().len(), n, "stop {stop_s}");
        for (k, (a, b)) in branch.ticks().iter().zip(alone.ticks()).enumerate() {
            assert_eq!(a, b, "stop {stop_s} s, {synchrony:?}, tick {k}");
        }
        assert_eq!(branch.touch_log(), alone.touch_log(), "stop {stop_s}");
        assert_eq!(
            branch.world().config(),
            alone.world().config(),
            "stop {stop_s}"
        );
        assert_eq!(
            branch.world().experimenter().schedule().visual_starts_s(),
            alone.world().experimenter().schedule().visual_starts_s()
        );
        seen.push(i);
        Ok::<(), SimError>(())
    })
    .unwrap();
    // Every branch, in the order of its stop.
    let mut order: Vec<usize> = (0..stops.len()).collect();
    order.sort_by(|&a, &b| stops[a].0.total_cmp(&stops[b].0));
    assert_eq!(seen, order);
}

#[test]
fn each_stopped_stream_is_the_world_with_that_stop_bit_for_bit() {
    // Stops on and off the stroke period (2 s), mid-stroke and mid-return, each stream
    // running 6 s past its stop (the brush's return, then rest); the world's own stop.
    let stops = [(9.0, 15.0), (3.3, 9.3), (5.9, 11.9), (12.0, 18.0)];
    for synchrony in [Synchrony::Synchronous, Synchrony::Asynchronous] {
        check(7, synchrony, Some(12.0), &stops);
        check(8, synchrony, None, &stops);
    }
}

#[test]
fn a_stream_shorter_than_the_shared_ticks_starts_again_and_is_still_exact() {
    // The second stop's stream ends before the first stop's shared prefix does.
    check(
        3,
        Synchrony::Asynchronous,
        None,
        &[(10.0, 14.0), (11.0, 4.0), (1.0, 3.0)],
    );
}

#[test]
fn a_stop_the_world_does_not_reach_is_refused_naming_the_key() {
    for (own, stop) in [(Some(6.0), 8.0), (None, 0.5)] {
        let world = World::new(config(1, Synchrony::Synchronous, own)).unwrap();
        let n = ticks(&world, 1.0);
        let err = WorldStream::simulate_stops(world, &[(stop, n)], &Cancel::never(), |_, _| {
            Ok::<(), SimError>(())
        })
        .unwrap_err();
        assert!(err.to_string().contains("experimenter.stop_s"), "{err}");
    }
}

#[test]
fn a_cancelled_run_stops_before_its_first_tick() {
    let world = World::new(config(1, Synchrony::Synchronous, None)).unwrap();
    let n = ticks(&world, 2.0);
    let cancel = Cancel::new();
    cancel.cancel();
    let err = WorldStream::simulate_stops(world, &[(1.5, n)], &cancel, |_, _| {
        panic!("no stream is handed on after a cancel")
    })
    .unwrap_err();
    assert!(matches!(err, SimError::Cancelled), "{err}");
}
