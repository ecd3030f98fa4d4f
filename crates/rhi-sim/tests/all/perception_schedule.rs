//! The touch log's stroke pairs and the synchrony tracker's onsets against the
//! experimenter's ground-truth schedule (`rhi_sim::experimenter`): which visual start each
//! stroke had and when its real brush started. First on events placed from the schedule
//! with known detection lags (so every field has an exact expected value, and a stroke can
//! be seen and not felt), then on the events the world's own detectors report.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rhi_sim::experimenter::{Experimenter, ExperimenterConfig, Synchrony};
use rhi_sim::perception::{Edge, Sense, StrokePair, SynchronyTracker, TouchEvent, TouchLog};
use rhi_sim::skin::CylinderPatch;
use rhi_sim::stream::WorldStream;
use rhi_sim::world::WorldConfig;

/// Detection lags of the placed events after their brush's stroke start, s (distinct, so
/// that a swapped field shows).
const VISUAL_LAG_S: f64 = 0.13;
const TACTILE_LAG_S: f64 = 0.11;
const STROKES: usize = 6;

fn patch() -> CylinderPatch {
    CylinderPatch {
        origin_m: [0.0, 0.0, 0.0165],
        axis: [-1.0, 0.0, 0.0],
        facing: [0.0, 1.0, 0.0],
        radius_m: 0.06,
        length_m: 0.39225,
    }
}

/// The experimenter's schedule: the first `STROKES` visual starts and real starts, and the
/// stroke period.
fn schedule(synchrony: Synchrony, seed: u64) -> (Vec<f64>, Vec<f64>, f64) {
    let config = ExperimenterConfig {
        synchrony,
        ..ExperimenterConfig::default()
    };
    let period = config.stroke.period_s;
    let end = config.start_s + STROKES as f64 * period;
    let mut ex = Experimenter::new(config, patch(), ChaCha8Rng::seed_from_u64(seed)).unwrap();
    // The schedule is drawn as the brushes move; asking where a brush is draws it.
    ex.visual_point(end);
    let visual = ex.schedule().visual_starts_s()[..STROKES].to_vec();
    let real = ex.schedule().real_starts_s()[..STROKES].to_vec();
    (visual, real, period)
}

/// An onset and its offset, with the ordinal the detectors give it (touches of that sense
/// so far).
fn touch(sense: Sense, onset_s: f64, stroke: u32) -> [TouchEvent; 2] {
    let event = |edge, time_s| TouchEvent {
        sense,
        edge,
        time_s,
        stroke,
    };
    [
        event(Edge::Onset, onset_s),
        event(Edge::Offset, onset_s + 0.6),
    ]
}

/// The events of the schedule's strokes, seen and felt with the lags above, except the
/// strokes in `not_felt` (seen, never felt), plus felt touches at `extra_felt_s` that no
/// stroke of the experimenter made; in time order.
fn events(
    visual: &[f64],
    real: &[f64],
    not_felt: &[usize],
    extra_felt_s: &[f64],
) -> Vec<TouchEvent> {
    let mut out = Vec::new();
    for (k, v) in visual.iter().enumerate() {
        out.extend(touch(Sense::Visual, v + VISUAL_LAG_S, k as u32));
    }
    let mut felt: Vec<f64> = real
        .iter()
        .enumerate()
        .filter(|(k, _)| !not_felt.contains(k))
        .map(|(_, r)| r + TACTILE_LAG_S)
        .chain(extra_felt_s.iter().copied())
        .collect();
    felt.sort_by(f64::total_cmp);
    for (ordinal, t) in felt.iter().enumerate() {
        out.extend(touch(Sense::Tactile, *t, ordinal as u32));
    }
    out.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    out
}

/// The pairs the schedule makes: stroke k seen at v_k + lag, felt at r_k + lag.
fn expected_pairs(
    visual: &[f64],
    real: &[f64],
    strokes: impl Iterator<Item = usize>,
) -> Vec<StrokePair> {
    strokes
        .map(|k| StrokePair {
            stroke: k as u32,
            start_s: visual[k],
            seen_s: visual[k] + VISUAL_LAG_S,
            felt_s: real[k] + TACTILE_LAG_S,
        })
        .collect()
}

/// Every stroke seen and felt: one pair per stroke, each field the schedule's.
#[test]
fn every_pair_is_its_strokes_schedule() {
    for synchrony in [Synchrony::Synchronous, Synchrony::Asynchronous] {
        for seed in 0..4 {
            let (visual, real, period) = schedule(synchrony, seed);
            let all = events(&visual, &real, &[], &[]);
            let log = TouchLog::new(all.clone(), &visual, period);
            assert_eq!(log.events(), all.as_slice());
            assert_eq!(
                log.pairs(),
                expected_pairs(&visual, &real, 0..STROKES).as_slice(),
                "{synchrony:?}, seed {seed}"
            );
            assert_eq!(log.onsets(Sense::Visual), STROKES as u32);
            assert_eq!(log.onsets(Sense::Tactile), STROKES as u32);
            // A pair counts once both onsets were detected: the later of the two.
            for k in 0..STROKES {
                let both = (visual[k] + VISUAL_LAG_S).max(real[k] + TACTILE_LAG_S);
                assert_eq!(log.pairs_by(both - 1e-9), k, "{synchrony:?}, stroke {k}");
                assert_eq!(log.pairs_by(both), k + 1, "{synchrony:?}, stroke {k}");
            }
        }
    }
}

/// A stream that ends during the last stroke (as a 12 s trial does, 1 s after its start):
/// its onsets are counted, seen and felt, although their offsets never came.
#[test]
fn onsets_are_counted_when_the_stream_ends_mid_touch() {
    let (visual, real, period) = schedule(Synchrony::Synchronous, 1);
    let end = visual[STROKES - 1] + 0.5;
    let cut: Vec<TouchEvent> = events(&visual, &real, &[], &[])
        .into_iter()
        .filter(|e| e.time_s <= end)
        .collect();
    let offsets = |sense| {
        cut.iter()
            .filter(|e| e.sense == sense && e.edge == Edge::Offset)
            .count()
    };
    assert_eq!(
        (offsets(Sense::Visual), offsets(Sense::Tactile)),
        (STROKES - 1, STROKES - 1)
    );
    let log = TouchLog::new(cut, &visual, period);
    assert_eq!(log.onsets(Sense::Visual), STROKES as u32);
    assert_eq!(log.onsets(Sense::Tactile), STROKES as u32);
    assert_eq!(log.pairs().len(), STROKES);
}

/// A stroke seen and not felt makes no pair, and the touch of the next stroke is not taken
/// for it: stroke 2 is not felt (the next felt touch, stroke 3's, lies in stroke 3's
/// period), nor is the last drawn stroke, after which a touch is felt 1.5 periods later
/// (outside the last stroke's period, which ends one period after its start).
#[test]
fn a_stroke_seen_but_not_felt_makes_no_pair() {
    for synchrony in [Synchrony::Synchronous, Synchrony::Asynchronous] {
        for seed in 0..4 {
            let (visual, real, period) = schedule(synchrony, seed);
            let last = STROKES - 1;
            let stray = visual[last] + 1.5 * period;
            let log = TouchLog::new(
                events(&visual, &real, &[2, last], &[stray]),
                &visual,
                period,
            );
            let paired = (0..STROKES).filter(|k| *k != 2 && *k != last);
            assert_eq!(
                log.pairs(),
                expected_pairs(&visual, &real, paired).as_slice(),
                "{synchrony:?}, seed {seed}"
            );
            assert_eq!(log.onsets(Sense::Visual), STROKES as u32);
            assert_eq!(log.onsets(Sense::Tactile), STROKES as u32 - 1);
        }
    }
}

/// The window of stroke k is [v_k, v_{k+1}) as documented: a touch felt exactly at v_k is
/// stroke k's; one felt exactly at v_{k+1} is stroke k+1's, not k's.
#[test]
fn the_pairing_window_is_half_open() {
    let (visual, _, period) = schedule(Synchrony::Synchronous, 0);
    let seen = |k: usize| touch(Sense::Visual, visual[k] + VISUAL_LAG_S, k as u32);
    // Stroke 0 felt at its own start; stroke 1 felt exactly at stroke 2's start, and stroke
    // 2 not at all.
    let mut list: Vec<TouchEvent> = [seen(0), seen(1), seen(2)].concat();
    list.extend(touch(Sense::Tactile, visual[0], 0));
    list.extend(touch(Sense::Tactile, visual[2], 1));
    list.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    let log = TouchLog::new(list, &visual[..3], period);
    let pair = |k: usize, felt_s: f64| StrokePair {
        stroke: k as u32,
        start_s: visual[k],
        seen_s: visual[k] + VISUAL_LAG_S,
        felt_s,
    };
    assert_eq!(log.pairs(), &[pair(0, visual[0]), pair(2, visual[2])]);
}

/// The tracker holds the latest onset of each sense, each in its own field, whatever the
/// order; offsets change nothing; δ is their distance. Asynchronous strokes (the real brush
/// 0.5–1 s late) keep the two apart by more than the lags.
#[test]
fn the_tracker_holds_the_latest_onset_of_each_sense() {
    for seed in 0..4 {
        let (visual, real, _) = schedule(Synchrony::Asynchronous, seed);
        let mut tracker = SynchronyTracker::default();
        assert_eq!(
            (
                tracker.visual_onset_s(),
                tracker.tactile_onset_s(),
                tracker.synchrony_s()
            ),
            (None, None, None)
        );
        for event in events(&visual, &real, &[], &[]) {
            tracker.record(&event);
            let t = event.time_s;
            // The ground truth at t: the latest stroke whose (lagged) onset of each sense
            // has happened.
            let latest = |starts: &[f64], lag: f64| {
                starts.iter().map(|s| s + lag).rfind(|onset| *onset <= t)
            };
            let seen = latest(&visual, VISUAL_LAG_S);
            let felt = latest(&real, TACTILE_LAG_S);
            assert_eq!(tracker.visual_onset_s(), seen, "seed {seed}, t {t}");
            assert_eq!(tracker.tactile_onset_s(), felt, "seed {seed}, t {t}");
            let delta = seen.zip(felt).map(|(v, f)| (f - v).abs());
            assert_eq!(tracker.synchrony_s(), delta, "seed {seed}, t {t}");
        }
    }
}

/// The world's own detectors (the skin, the seen brush's velocity): every stroke of the
/// schedule is paired, its visual onset within 0.05–0.3 s of its scheduled visual start,
/// its tactile onset within 0.05–0.3 s of its real brush's start; and at every tick the
/// tracker's two onsets are those of the latest such stroke. Asynchronous (real brush
/// 0.5–1 s late) the windows cannot be confused.
#[test]
fn the_worlds_detectors_follow_the_schedule() {
    let lag = 0.05..0.3;
    for synchrony in [Synchrony::Synchronous, Synchrony::Asynchronous] {
        let mut config = WorldConfig {
            seed: 3,
            ..WorldConfig::default()
        };
        config.experimenter.start_s = 0.5;
        config.experimenter.synchrony = synchrony;
        // 8 s at 20 Hz: strokes at 0.5, 2.5, 4.5, 6.5 s.
        let stream = WorldStream::simulate(config, 160).unwrap();
        let schedule = stream.world().experimenter().schedule();
        let (visual, real): (Vec<f64>, Vec<f64>) = schedule
            .visual_starts_s()
            .iter()
            .zip(schedule.real_starts_s())
            .filter(|(v, _)| **v < 7.0)
            .map(|(v, r)| (*v, *r))
            .unzip();
        assert_eq!(visual.len(), 4);
        let pairs = stream.touch_log().pairs();
        assert_eq!(pairs.len(), 4, "{synchrony:?}: {pairs:?}");
        for (k, p) in pairs.iter().enumerate() {
            assert_eq!(
                (p.stroke, p.start_s),
                (k as u32, visual[k]),
                "{synchrony:?}"
            );
            assert!(
                lag.contains(&(p.seen_s - visual[k])),
                "{synchrony:?}: {p:?}"
            );
            assert!(
                lag.contains(&(p.felt_s - real[k])),
                "{synchrony:?}: {p:?}, real {}",
                real[k]
            );
        }
        for tick in stream.ticks() {
            let t = tick.time_s;
            let latest =
                |onset: fn(&StrokePair) -> f64| pairs.iter().map(onset).rfind(|o| *o <= t + 1e-9);
            let truth = &tick.truth;
            assert_eq!(
                truth.visual_onset_s,
                latest(|p| p.seen_s),
                "{synchrony:?}, t {t}"
            );
            assert_eq!(
                truth.tactile_onset_s,
                latest(|p| p.felt_s),
                "{synchrony:?}, t {t}"
            );
        }
    }
}
