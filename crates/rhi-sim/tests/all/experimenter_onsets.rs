//! Onset-delay statistics of the experimenter, measured from what the robot detects: the
//! skin's activation onsets (rapier ray casts against the kinematic brush) and the seen
//! brush's velocity onsets, over many seeds, against the configured uniform delay
//! distributions plus the detection lag (measured with a zero delay, not assumed).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;
use rhi_sim::experimenter::{
    Experimenter, ExperimenterConfig, Synchrony, brush_body, brush_collider, brush_pose,
};
use rhi_sim::perception::{
    Edge, Sense, SynchronyTracker, TactileEventDetector, TouchEvent, VisualEventDetector,
};
use rhi_sim::skin::{ARM_COLLISION_GROUP, CylinderPatch, Skin, SkinConfig};

const DT: f64 = 1.0 / 240.0;
const STROKES: usize = 4;

/// Forearm link frame: a cylinder along its local −x (as the UR5 forearm), tilted and
/// placed arbitrarily in the world so that the frame transforms are exercised.
fn patch() -> CylinderPatch {
    CylinderPatch {
        origin_m: [0.0, 0.0, 0.0165],
        axis: [-1.0, 0.0, 0.0],
        facing: [0.0, 1.0, 0.0],
        radius_m: 0.06,
        length_m: 0.39225,
    }
}

fn world_from_forearm() -> Pose {
    Pose::from_parts(
        Vector::new(0.3, -0.4, 0.2),
        Rotation::from_scaled_axis(Vector::new(1.2, 0.3, -0.5)),
    )
}

fn v(p: [f64; 3]) -> Vector {
    Vector::new(p[0] as f32, p[1] as f32, p[2] as f32)
}

struct Run {
    events: Vec<TouchEvent>,
    visual_starts: Vec<f64>,
    real_starts: Vec<f64>,
    delta_at_tactile_onsets: Vec<f64>,
    duration: f64,
}

fn run(config: ExperimenterConfig, seed: u64) -> Run {
    let patch = patch();
    let link = world_from_forearm();
    // The fake forearm: the same frame moved 0.2 m along world x.
    let fake = Pose::from_parts(link.translation + Vector::new(0.2, 0.0, 0.0), link.rotation);
    let duration = config.start_s + STROKES as f64 * config.stroke.period_s;
    let threshold = config.visual_speed_threshold_m_s;
    let mut ex = Experimenter::new(config, patch, ChaCha8Rng::seed_from_u64(seed)).unwrap();
    let mut skin = Skin::new(SkinConfig::default(), patch).unwrap();

    let mut world = PhysicsWorld {
        gravity: Vector::ZERO,
        ..Default::default()
    };
    world.integration_parameters.dt = DT as f32;
    let axis_local = patch.axis;
    let tube = Pose::from_parts(
        link.transform_point(v(patch.point_above(patch.length_m / 2.0, -patch.radius_m))),
        link.rotation * Rotation::from_rotation_arc(Vector::Y, v(axis_local)),
    );
    world.insert(
        RigidBodyBuilder::fixed().pose(tube),
        ColliderBuilder::cylinder((patch.length_m / 2.0) as f32, patch.radius_m as f32)
            .collision_groups(InteractionGroups::new(
                ARM_COLLISION_GROUP,
                Group::ALL,
                InteractionTestMode::And,
            )),
    );
    let start = brush_pose(&link, ex.real_centre_in_link(0.0));
    let (brush, _) = world.insert(
        brush_body().pose(start),
        brush_collider(&ex.config().stroke, axis_local),
    );
    world.step();

    let mut visual = VisualEventDetector::new(threshold);
    let mut tactile = TactileEventDetector::default();
    let mut sync = SynchronyTracker::default();
    let axis_world = fake.transform_vector(v(axis_local));
    let axis_world = [
        axis_world.x as f64,
        axis_world.y as f64,
        axis_world.z as f64,
    ];
    let mut out = Run {
        events: Vec::new(),
        visual_starts: Vec::new(),
        real_starts: Vec::new(),
        delta_at_tactile_onsets: Vec::new(),
        duration,
    };
    let steps = (duration / DT).round() as usize;
    for i in 1..=steps {
        let t = i as f64 * DT;
        let target = brush_pose(&link, ex.real_centre_in_link(t));
        world.bodies[brush].set_next_kinematic_position(target);
        world.step();
        skin.sample(&world.query_pipeline(), &link, DT).unwrap();
        let seen = fake.transform_point(v(ex.visual_centre_in_link(t)));
        let seen = [seen.x as f64, seen.y as f64, seen.z as f64];
        let mut events = Vec::new();
        events.extend(visual.update(t, seen, axis_world));
        events.extend(tactile.update(t, skin.is_active()));
        for e in &events {
            sync.record(e);
            if e.sense == Sense::Tactile && e.edge == Edge::Onset {
                out.delta_at_tactile_onsets
                    .push(sync.synchrony_s().unwrap());
            }
        }
        out.events.extend(events);
    }
    let n = ex
        .schedule()
        .visual_starts_s()
        .iter()
        .filter(|&&s| s < duration)
        .count();
    out.visual_starts = ex.schedule().visual_starts_s()[..n].to_vec();
    out.real_starts = ex.schedule().real_starts_s()[..n].to_vec();
    out
}

fn onsets(events: &[TouchEvent], sense: Sense, edge: Edge) -> Vec<f64> {
    events
        .iter()
        .filter(|e| e.sense == sense && e.edge == edge)
        .map(|e| e.time_s)
        .collect()
}

/// Per stroke: (visual onset, tactile onset), checking one clean onset/offset pair of each
/// sense per stroke (no flicker while the brush slides).
fn paired_onsets(r: &Run) -> Vec<(f64, f64)> {
    // Onsets and offsets carry the ordinal of their touch, per sense.
    for sense in [Sense::Visual, Sense::Tactile] {
        for edge in [Edge::Onset, Edge::Offset] {
            let strokes: Vec<u32> = r
                .events
                .iter()
                .filter(|e| e.sense == sense && e.edge == edge)
                .map(|e| e.stroke)
                .collect();
            assert_eq!(strokes, (0..strokes.len() as u32).collect::<Vec<_>>());
        }
    }
    let vo = onsets(&r.events, Sense::Visual, Edge::Onset);
    let vf = onsets(&r.events, Sense::Visual, Edge::Offset);
    let to = onsets(&r.events, Sense::Tactile, Edge::Onset);
    let tf = onsets(&r.events, Sense::Tactile, Edge::Offset);
    assert_eq!(vo.len(), STROKES, "visual onsets {vo:?}");
    assert_eq!(vf.len(), STROKES, "visual offsets {vf:?}");
    // Every real stroke that lands before the end of the run is felt exactly once.
    let landed = r
        .real_starts
        .iter()
        .filter(|&&s| s + 0.3 < r.duration)
        .count();
    assert_eq!(
        to.len(),
        landed,
        "tactile onsets {to:?} (real starts {:?})",
        r.real_starts
    );
    assert!(
        tf.len() + 1 >= to.len() && tf.len() <= to.len(),
        "tactile offsets {tf:?} onsets {to:?}"
    );
    for (k, &t) in to.iter().enumerate() {
        // Each tactile onset belongs to its real stroke: within the stroke's first half.
        let s = r.real_starts[k];
        assert!(
            t > s && t < s + 0.5,
            "tactile onset {t} for stroke starting {s}"
        );
        // and the tactile touch lasts most of the slide (no flicker).
        if let Some(&off) = tf.get(k) {
            assert!(off - t > 0.5, "tactile touch {t}..{off} too short");
        }
    }
    to.iter().enumerate().map(|(k, &t)| (vo[k], t)).collect()
}

fn config(synchrony: Synchrony, delays: Option<[f64; 2]>) -> ExperimenterConfig {
    let mut c = ExperimenterConfig {
        start_s: 0.5,
        synchrony,
        ..Default::default()
    };
    if let Some(d) = delays {
        c.sync_delay_s = d;
        c.async_delay_s = d;
    }
    c
}

struct Stats {
    mean: f64,
    sd: f64,
    min: f64,
    max: f64,
    n: usize,
}

fn stats(x: &[f64]) -> Stats {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let sd = (x.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    Stats {
        mean,
        sd,
        min: x.iter().cloned().fold(f64::INFINITY, f64::min),
        max: x.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        n: x.len(),
    }
}

/// The detection lag: tactile minus visual detected onset with the real brush exactly in
/// step with the seen one. Real stroke starts then fall on the same sample grid.
fn measured_lag() -> (f64, f64) {
    let r = run(config(Synchrony::Synchronous, Some([0.0, 0.0])), 0);
    let d: Vec<f64> = paired_onsets(&r).iter().map(|(v, t)| t - v).collect();
    let s = stats(&d);
    // Tactile lag and visual lag separately, from the schedule (reported, not asserted).
    let vo = onsets(&r.events, Sense::Visual, Edge::Onset);
    let to = onsets(&r.events, Sense::Tactile, Edge::Onset);
    eprintln!(
        "zero delay: tactile − visual onset = {:.4} s (sd {:.2e}); visual lag {:.4} s, tactile lag {:.4} s after the stroke start",
        s.mean,
        s.sd,
        vo[0] - r.visual_starts[0],
        to[0] - r.real_starts[0]
    );
    (s.mean, s.sd)
}

fn check_distribution(synchrony: Synchrony, range: [f64; 2], seeds: u64) {
    let (lag, lag_sd) = measured_lag();
    assert!(lag_sd < 1e-9, "with zero delay the lag is deterministic");
    let mut d = Vec::new();
    let mut tracked = Vec::new();
    for seed in 1..=seeds {
        let r = run(config(synchrony, None), seed);
        for (v, t) in paired_onsets(&r) {
            d.push(t - v - lag);
        }
        tracked.extend(r.delta_at_tactile_onsets);
    }
    let s = stats(&d);
    let [lo, hi] = range;
    let (mu, sigma) = (0.5 * (lo + hi), (hi - lo) / 12f64.sqrt());
    eprintln!(
        "{synchrony:?}: n = {}, (tactile − visual onset) − lag: mean {:.4} s (U: {mu:.4}), sd {:.4} (U: {sigma:.4}), range [{:.4}, {:.4}] (U: [{lo}, {hi}])",
        s.n, s.mean, s.sd, s.min, s.max
    );
    // One sample period of quantisation: the real start falls anywhere between two samples.
    let q = DT + 1e-9;
    assert!(
        s.min >= lo - q && s.max <= hi + q,
        "range [{}, {}] outside U[{lo}, {hi}] ± {q}",
        s.min,
        s.max
    );
    // The extremes reach the ends of the range (n ≈ 160 draws: gap ~ (hi−lo)/n).
    assert!(s.min < lo + 0.1 * (hi - lo) + q && s.max > hi - 0.1 * (hi - lo) - q);
    // Mean within 4 standard errors (+ half a sample of quantisation bias).
    let se = sigma / (s.n as f64).sqrt();
    assert!(
        (s.mean - mu).abs() < 4.0 * se + 0.5 * DT,
        "mean {} vs {mu} (se {se})",
        s.mean
    );
    assert!(
        (s.sd - sigma).abs() < 0.2 * sigma + DT,
        "sd {} vs {sigma}",
        s.sd
    );
    // δ reported at each tactile onset is the latest-onset difference (≥ 0).
    let dl = stats(&tracked);
    assert!(dl.min >= 0.0);
    assert!(
        (dl.mean - (s.mean + lag)).abs() < 1e-9,
        "δ at tactile onsets {} vs {}",
        dl.mean,
        s.mean + lag
    );
}

#[test]
fn synchronous_delays_follow_u_0_0_1_plus_lag() {
    check_distribution(Synchrony::Synchronous, [0.0, 0.1], 40);
}

#[test]
fn asynchronous_delays_follow_u_0_5_1_0_plus_lag() {
    check_distribution(Synchrony::Asynchronous, [0.5, 1.0], 40);
}

#[test]
fn same_seed_same_schedule_and_config_checks() {
    let a = run(config(Synchrony::Asynchronous, None), 7);
    let b = run(config(Synchrony::Asynchronous, None), 7);
    assert_eq!(a.real_starts, b.real_starts);
    assert_eq!(a.events, b.events);
    let bad = ExperimenterConfig {
        async_delay_s: [0.0, 1.5],
        synchrony: Synchrony::Asynchronous,
        ..Default::default()
    };
    assert!(Experimenter::new(bad, patch(), ChaCha8Rng::seed_from_u64(0)).is_err());
}

#[test]
fn no_stroking_no_touch() {
    let r = run(
        ExperimenterConfig {
            stroking: false,
            ..config(Synchrony::Synchronous, None)
        },
        3,
    );
    assert!(r.events.is_empty(), "{:?}", r.events);
}

/// `stop_s` (the localisation read-out's end of the stimulation): no stroke starts at or
/// after it, the strokes before it are seen and felt as usual, and the brushes glide back
/// to their rest point (no jump) and stay there.
#[test]
fn stop_s_ends_the_stroking_and_the_brushes_come_to_rest() {
    let base = config(Synchrony::Synchronous, None);
    let period = base.stroke.period_s;
    // 2.5 periods: strokes start at 0, 1 and 2 periods after start_s (STROKES = 4 would
    // run without the stop).
    let stop = base.start_s + 2.5 * period;
    let stopped = ExperimenterConfig {
        stop_s: Some(stop),
        ..base.clone()
    };
    for seed in 1..=3 {
        let r = run(stopped.clone(), seed);
        let want: Vec<f64> = (0..3).map(|k| base.start_s + k as f64 * period).collect();
        assert_eq!(r.visual_starts, want, "seed {seed}");
        assert!(r.visual_starts.iter().all(|&s| s < stop));
        assert_eq!(onsets(&r.events, Sense::Visual, Edge::Onset).len(), 3);
        assert_eq!(onsets(&r.events, Sense::Tactile, Edge::Onset).len(), 3);
        assert!(
            r.events.iter().all(|e| e.time_s < stop + period),
            "seed {seed}: an event after the last stroke: {:?}",
            r.events
        );
    }
    let mut ex = Experimenter::new(stopped.clone(), patch(), ChaCha8Rng::seed_from_u64(9)).unwrap();
    let rest = ex.path().rest();
    let (mut last_real, mut last_seen) = (ex.real_point(0.0), ex.visual_point(0.0));
    let steps = ((stop + 6.0 * period) / DT).round() as usize;
    // A brush moving at most a few m/s moves less than 1 cm per sample (a jump back to
    // rest would be the stroke's length, tens of cm).
    for i in 1..=steps {
        let t = i as f64 * DT;
        let (real, seen) = (ex.real_point(t), ex.visual_point(t));
        for (a, b) in [(last_real, real), (last_seen, seen)] {
            let jump = (a.u_m - b.u_m).hypot(a.height_m - b.height_m);
            assert!(jump < 0.01, "t = {t}: the brush jumped {jump} m");
        }
        // One period after the last real start (≤ the last visual start + the largest
        // delay), both brushes are back at rest.
        let [_, max_delay] = stopped.delay_range_s();
        if t >= base.start_s + 3.0 * period + max_delay {
            for p in [real, seen] {
                let off = (p.u_m - rest.u_m).hypot(p.height_m - rest.height_m);
                assert!(off < 1e-12, "t = {t}: {p:?}, rest {rest:?}");
            }
        }
        (last_real, last_seen) = (real, seen);
    }
    assert_eq!(ex.schedule().visual_starts_s().len(), 3);
    // A stop before the start is rejected, naming the key.
    let bad = ExperimenterConfig {
        stop_s: Some(base.start_s - 0.1),
        ..base
    };
    match Experimenter::new(bad, patch(), ChaCha8Rng::seed_from_u64(0)) {
        Err(rhi_sim::SimError::Config { key, .. }) => assert!(key.ends_with("stop_s"), "{key}"),
        other => panic!("expected a configuration error, got {other:?}"),
    }
}
