//! The sensation stream of the world: determinism, independent noise streams, what each
//! sensation holds against the ground truth, the fake arm's geometry, and touch.

use rhi_sim::experimenter::{ExperimenterConfig, Synchrony};
use rhi_sim::fake_arm::{FakeArmConfig, Side};
use rhi_sim::perception::{Edge, Sense};
use rhi_sim::stream::LiveWorld;
use rhi_sim::world::{Tick, World, WorldConfig};

/// A short trial: stroking from 0.5 s.
fn config(seed: u64) -> WorldConfig {
    WorldConfig {
        seed,
        experimenter: ExperimenterConfig {
            start_s: 0.5,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// The world of `config` seen through its own fake arm, run for `ticks` ticks.
fn run(config: WorldConfig, ticks: usize) -> (LiveWorld, Vec<Tick>) {
    let mut world = LiveWorld::new(config).unwrap();
    let stream = world.run(ticks).unwrap();
    (world, stream)
}

#[test]
fn same_seed_same_stream_bit_for_bit() {
    let (_, a) = run(config(11), 60);
    let (_, b) = run(config(11), 60);
    assert_eq!(a, b);
    let (_, c) = run(config(12), 60);
    assert_ne!(a[0].sensations.joints_rad, c[0].sensations.joints_rad);
}

#[test]
fn noise_streams_are_independent_of_the_experimenter() {
    let (_, a) = run(config(5), 40);
    let mut other = config(5);
    other.experimenter.synchrony = Synchrony::Asynchronous;
    other.experimenter.start_s = 0.1;
    other.fake_arm.distance_cm = 30.0;
    let (_, b) = run(other, 40);
    for (ta, tb) in a.iter().zip(&b) {
        // The brush never pushes the arm: the same true joints, bit for bit ...
        assert_eq!(ta.truth.joints_rad, tb.truth.joints_rad);
        // ... and the same joint and own-hand noise draws.
        assert_eq!(ta.sensations.joints_rad, tb.sensations.joints_rad);
        assert_eq!(ta.sensations.own_hand, tb.sensations.own_hand);
        // The fake hand moved, its noise draws did not.
        let noise = |t: &Tick| {
            let o = t.truth.fake_hand_observed_px.unwrap();
            let p = t.truth.fake_end_effector_px.unwrap();
            [o[0] - p[0], o[1] - p[1]]
        };
        let (na, nb) = (noise(ta), noise(tb));
        assert!((na[0] - nb[0]).abs() < 1e-9 && (na[1] - nb[1]).abs() < 1e-9);
    }
}

#[test]
fn sensations_match_ground_truth_and_the_arm_holds_its_pose() {
    let (world, stream) = run(config(3), 80);
    let world = world.world();
    assert_eq!(world.sensor_period_s(), 0.05);
    let home = world.home_x();
    let n = stream.len() as f64;
    let mut joint_sq = 0.0;
    let mut pixel_sq = 0.0;
    for (k, t) in stream.iter().enumerate() {
        assert!((t.time_s - 0.05 * (k + 1) as f64).abs() < 1e-12);
        let x = &t.truth.estimated_joints_rad;
        assert_eq!(t.sensations.joints_rad.len(), 3);
        // Holds the default pose against gravity (sag of the motors: a few mrad).
        for (xi, hi) in x.iter().zip(&home) {
            assert!((xi - hi).abs() < 0.02, "joint {xi} vs home {hi}");
        }
        for (s, xi) in t.sensations.joints_rad.iter().zip(x) {
            joint_sq += (s - xi).powi(2) / (3.0 * n);
        }
        // s_v and o_v are the observed pixels / 640 of the true hand projections.
        let own = t.sensations.own_hand.unwrap();
        let own_px = t.truth.own_hand_observed_px.unwrap();
        assert_eq!(own, [own_px[0] / 640.0, own_px[1] / 640.0]);
        let truth_px = t.truth.end_effector_px.unwrap();
        pixel_sq +=
            ((own_px[0] - truth_px[0]).powi(2) + (own_px[1] - truth_px[1]).powi(2)) / (2.0 * n);
        let seen = t.sensations.seen_touch.unwrap();
        let fake_px = t.truth.fake_end_effector_px.unwrap();
        assert!(
            (seen[0] * 640.0 - fake_px[0]).abs() < 5.0
                && (seen[1] * 640.0 - fake_px[1]).abs() < 5.0
        );
        // The hand is the forward kinematics of the simulated joints.
        let fk = world.arm().end_effector(&t.truth.joints_rad).unwrap();
        assert_eq!(t.truth.end_effector_m, [fk.x, fk.y, fk.z]);
        assert_eq!(t.truth.proximity.len(), 117);
        assert!(t.truth.proximity.iter().all(|&p| (0.0..=1.0).contains(&p)));
        assert!(t.sensations.touch == 0.0 || t.sensations.touch == 1.0);
    }
    // Noise SDs as configured (0.005 rad, 1 px), within sampling error (n = 240 and 160).
    assert!(
        (joint_sq.sqrt() - 0.005).abs() < 0.0015,
        "joint sd {}",
        joint_sq.sqrt()
    );
    assert!(
        (pixel_sq.sqrt() - 1.0).abs() < 0.25,
        "pixel sd {}",
        pixel_sq.sqrt()
    );
}

#[test]
fn fake_arm_is_the_same_pose_translated_by_the_distance() {
    for (side, sign) in [(Side::Medial, 1.0), (Side::Lateral, -1.0)] {
        let mut c = config(0);
        c.fake_arm = FakeArmConfig {
            distance_cm: 25.0,
            side,
            ..Default::default()
        };
        let live = LiveWorld::new(c).unwrap();
        let world = live.world();
        let real = world.arm().end_effector(world.home_q()).unwrap();
        let fake = live.view().arm().end_effector_m();
        let d = [fake[0] - real.x, fake[1] - real.y, fake[2] - real.z];
        assert!(
            d[0].abs() < 1e-12 && (d[1] - sign * 0.25).abs() < 1e-12 && d[2].abs() < 1e-12,
            "{d:?}"
        );
        assert_eq!(live.view().arm().direction(), [0.0, sign, 0.0]);
        // Drift along the direction towards the fake arm: moving the pan joint towards +y
        // (positive pan at the default pose) is positive drift for the medial side.
        let x = world.home_x();
        let mut x_hat = x.clone();
        x_hat[0] += 0.01;
        let drift = live.drift_cm(&x_hat, &x).unwrap();
        let reach = real.x.hypot(real.y - 0.0);
        assert!(
            sign * drift > 0.0 && (drift.abs() - 0.01 * reach * 100.0).abs() < 0.2,
            "drift {drift}"
        );
    }
}

#[test]
fn stroking_is_felt_and_seen_in_synchrony() {
    let lag_bound = 0.1 + 0.05; // configured U[0, 0.1] + at most 50 ms of detection lag
    for seed in 0..3 {
        let (_, stream) = run(config(seed), 150); // 7.5 s: strokes at 0.5, 2.5, 4.5, 6.5 s
        let events: Vec<_> = stream
            .iter()
            .flat_map(|t| t.truth.touch_events.clone())
            .collect();
        let count = |s: Sense, e: Edge| {
            events
                .iter()
                .filter(|v| v.sense == s && v.edge == e)
                .count()
        };
        assert_eq!(count(Sense::Visual, Edge::Onset), 4, "{events:?}");
        assert_eq!(count(Sense::Tactile, Edge::Onset), 4, "{events:?}");
        // No touch before the first stroke, touch during most of each slide.
        assert!(stream.iter().take(10).all(|t| t.sensations.touch == 0.0));
        let touched = stream.iter().filter(|t| t.sensations.touch == 1.0).count();
        assert!(
            touched > 4 * 12 && touched < 4 * 18,
            "touched {touched} ticks"
        );
        for t in &stream {
            if t.sensations.touch == 1.0 {
                let d = t.sensations.synchrony_s.unwrap();
                assert!((0.0..lag_bound).contains(&d), "δ = {d} at {}", t.time_s);
            }
        }
    }
}

#[test]
fn asynchronous_touch_comes_late() {
    let mut c = config(1);
    c.experimenter.synchrony = Synchrony::Asynchronous;
    let (_, stream) = run(c, 150);
    for t in &stream {
        if t.sensations.touch == 1.0 {
            let d = t.sensations.synchrony_s.unwrap();
            assert!((0.45..1.05).contains(&d), "δ = {d} at {}", t.time_s);
        }
    }
}

#[test]
fn no_stroking_and_no_fake_arm() {
    let mut c = config(2);
    c.experimenter.stroking = false;
    let (_, stream) = run(c, 60);
    assert!(
        stream
            .iter()
            .all(|t| t.sensations.touch == 0.0 && t.truth.touch_events.is_empty())
    );
    assert!(
        stream
            .iter()
            .all(|t| t.sensations.synchrony_s.is_none() && t.sensations.seen_touch.is_some())
    );
    let mut c = config(2);
    c.fake_arm.present = false;
    let (_, stream) = run(c, 60);
    assert!(
        stream
            .iter()
            .all(|t| t.sensations.seen_touch.is_none() && t.sensations.synchrony_s.is_none())
    );
    assert!(stream.iter().any(|t| t.sensations.touch == 1.0));
}

#[test]
fn rejects_bad_config() {
    let c = WorldConfig {
        sensor_rate_hz: 30.0, // 33.3 ms is not a whole number of 5 ms steps
        ..Default::default()
    };
    match World::new(c) {
        Err(rhi_sim::SimError::Config { key, .. }) => assert_eq!(key, "sensor_rate_hz"),
        other => panic!("{other:?}"),
    }
    let mut c = WorldConfig::default();
    c.fake_arm.distance_cm = -1.0;
    assert!(World::new(c).is_err());
}

/// `physics.holding` on or off.
fn holding(mut config: WorldConfig, on: bool) -> WorldConfig {
    config.physics.holding = on;
    config
}

/// Physics substeps of `ticks` sensor ticks.
fn substeps(world: &World, ticks: usize) -> u64 {
    let per_tick = (1.0 / world.config().sensor_rate_hz / world.config().physics.dt_s).round();
    ticks as u64 * per_tick as u64
}

#[test]
fn holding_changes_no_number_and_skips_the_held_steps() {
    // 20 s: ten strokes, felt and seen, synchronous and asynchronous.
    for (seed, synchrony) in [(3, Synchrony::Synchronous), (4, Synchrony::Asynchronous)] {
        let mut c = config(seed);
        c.experimenter.synchrony = synchrony;
        let (held, a) = run(holding(c.clone(), true), 400);
        let (stepped, b) = run(holding(c, false), 400);
        assert_eq!(a, b, "seed {seed}: holding changed the stream");
        assert!(
            a.iter().any(|t| t.sensations.touch > 0.0),
            "the brush was never felt"
        );
        assert_eq!(stepped.world().physics().held_steps(), 0);
        // The arm starts at rest on its targets: after HOLD_AFTER_STEPS steps it is held.
        let n = substeps(held.world(), 400);
        let skipped = held.world().physics().held_steps();
        assert!(
            skipped + 10 >= n,
            "only {skipped} of {n} steps held while the arm stood still"
        );
    }
}

#[test]
fn holding_lets_go_when_the_arm_is_moved_and_resumes_when_it_stands() {
    let run_moving = |on: bool| {
        let mut world = World::new(holding(config(7), on)).unwrap();
        let mut ticks = world.run(20).unwrap();
        let held_before = world.physics().held_steps();
        let mut q = world.home_q().to_vec();
        q[0] += 0.1;
        world.physics_mut().set_targets(&q).unwrap();
        ticks.extend(world.run(100).unwrap());
        (world, ticks, held_before)
    };
    let (held, a, before) = run_moving(true);
    let (_, b, _) = run_moving(false);
    assert_eq!(a, b, "holding changed the stream of a moving arm");
    let moved = a[119].truth.joints_rad[0] - a[19].truth.joints_rad[0];
    assert!(
        (moved - 0.1).abs() < 1e-3,
        "the arm moved {moved} rad, not 0.1"
    );
    // The move takes about 0.6 s at the UR speed and acceleration limits; after it the
    // arm stands again and is held.
    assert!(before > 0 && held.physics().held_steps() > before);
    assert!(held.physics().held_steps() < substeps(&held, 120) - 100);
}

#[test]
fn a_body_added_to_the_physics_stops_holding() {
    use rapier3d::prelude::{ColliderBuilder, RigidBodyBuilder};
    let run_with_ball = |on: bool| {
        let mut world = World::new(holding(config(9), on)).unwrap();
        let mut ticks = world.run(10).unwrap();
        let forearm = world
            .physics()
            .link_pose("forearm_link")
            .unwrap()
            .translation
            .vector;
        let above = [forearm.x as f32, forearm.y as f32, forearm.z as f32 + 0.3];
        world.physics_mut().world_mut().insert(
            RigidBodyBuilder::dynamic().translation(above.into()),
            ColliderBuilder::ball(0.05).density(2000.0),
        );
        let held = world.physics().held_steps();
        ticks.extend(world.run(40).unwrap());
        (world, ticks, held)
    };
    let (world, a, held) = run_with_ball(true);
    let (_, b, _) = run_with_ball(false);
    assert_eq!(a, b, "holding changed the stream with a falling ball");
    assert_eq!(
        world.physics().held_steps(),
        held,
        "a step was held with a ball in the world"
    );
}

#[test]
fn the_seen_touch_is_the_fake_hand_through_the_camera_with_the_fake_hands_noise() {
    // o_v from the view (its projection kept, the fake arm never moves) against the
    // camera's own noisy observation of the fake end-effector, drawn from the world's
    // fake-hand stream: the same values, bit for bit, tick after tick.
    for (seed, side, distance_cm) in [(3, Side::Medial, 15.0), (11, Side::Lateral, 40.0)] {
        let mut c = config(seed);
        c.fake_arm = FakeArmConfig {
            side,
            distance_cm,
            ..c.fake_arm.clone()
        };
        let world = World::new(c.clone()).unwrap();
        let mut view = rhi_sim::stream::FakeArmView::new(&world, &c.fake_arm).unwrap();
        let fake = view.arm().end_effector().to_owned();
        let mut rng = rhi_sim::world::random_stream(seed, rhi_sim::world::STREAM_FAKE_HAND);
        let camera = world.camera();
        for k in 0..50 {
            let expected = camera
                .observe(&fake, c.noise.pixel_sd_px, &mut rng)
                .map(|px| camera.pixel_to_normalised(px));
            let seen = view.observe();
            assert!(seen.is_some(), "seed {seed}: the fake hand is in the image");
            let bits = |o: Option<[f64; 2]>| o.map(|v| v.map(f64::to_bits));
            assert_eq!(bits(seen), bits(expected), "seed {seed}, tick {k}");
        }
    }
}
