//! The onset detectors beside the sensors (`rhi_sim::perception`) against what their
//! documentation says, on brush paths whose velocities are exact in binary floating point:
//! the seen brush's velocity is the finite difference of its positions along the stroke
//! direction, an onset is the velocity rising *above* the threshold, an offset its falling
//! back; the skin's onsets and offsets are its activation's edges; each touch is numbered.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use rhi_sim::perception::{Edge, Sense, TactileEventDetector, TouchEvent, VisualEventDetector};

/// Threshold 0.5 m/s, samples 0.25 s apart: a step of 0.125 m is exactly the threshold.
const THRESHOLD: f64 = 0.5;
const DT: f64 = 0.25;

fn feed(
    detector: &mut VisualEventDetector,
    steps_m: &[f64],
    direction: [f64; 3],
) -> Vec<Option<TouchEvent>> {
    // Start at rest at the origin; each step moves the brush along x by the given amount
    // (the direction weighs it).
    let mut x = 0.0;
    let mut events = vec![detector.update(0.0, [0.0, 0.3, -0.2], direction)];
    for (k, step) in steps_m.iter().enumerate() {
        x += step;
        events.push(detector.update((k + 1) as f64 * DT, [x, 0.3, -0.2], direction));
    }
    events
}

/// The velocity is (Δp·direction)/Δt: 0.375 m in 0.25 s along x is 1.5 m/s; with a
/// direction of (0.6, 0.8, 0) the component is 0.6 of it; moving back it is negative.
#[test]
fn the_velocity_is_the_finite_difference_along_the_direction() {
    let mut detector = VisualEventDetector::new(THRESHOLD);
    assert_eq!(detector.velocity_m_s(), 0.0);
    feed(&mut detector, &[0.375], [1.0, 0.0, 0.0]);
    assert_eq!(detector.velocity_m_s(), 1.5);
    let mut detector = VisualEventDetector::new(THRESHOLD);
    feed(&mut detector, &[0.375, -0.25], [0.6, 0.8, 0.0]);
    assert!((detector.velocity_m_s() + 0.6).abs() < 1e-15);
    // A repeated time (Δt = 0) changes nothing.
    let before = detector.velocity_m_s();
    assert_eq!(detector.update(0.5, [9.0, 9.0, 9.0], [1.0, 0.0, 0.0]), None);
    assert_eq!(detector.velocity_m_s(), before);
}

/// "An onset when the velocity component rises above the threshold": exactly at the
/// threshold is not above it; just over it is. The offset comes when it falls back to or
/// below it, and the touch between them is stroke 0, the next one stroke 1.
#[test]
fn an_onset_is_the_velocity_rising_above_the_threshold() {
    let x = [1.0, 0.0, 0.0];
    let mut at = VisualEventDetector::new(THRESHOLD);
    let events = feed(&mut at, &[0.125, 0.125, 0.125], x);
    assert!(events.iter().all(Option::is_none), "{events:?}");
    assert!(!at.is_stroking());

    let mut over = VisualEventDetector::new(THRESHOLD);
    // 0.5 m/s, 1.0, 1.0, 0.5 (= threshold: stops), 0, 2.0 (the second stroke), 0.
    let events = feed(&mut over, &[0.125, 0.25, 0.25, 0.125, 0.0, 0.5, 0.0], x);
    let event = |edge, k: usize, stroke| {
        Some(TouchEvent {
            sense: Sense::Visual,
            edge,
            time_s: k as f64 * DT,
            stroke,
        })
    };
    assert_eq!(
        events,
        [
            None,
            None,
            event(Edge::Onset, 2, 0),
            None,
            event(Edge::Offset, 4, 0),
            None,
            event(Edge::Onset, 6, 1),
            event(Edge::Offset, 7, 1),
        ]
    );
    // Between an onset and its offset the detector is stroking, before and after not.
    let mut mid = VisualEventDetector::new(THRESHOLD);
    feed(&mut mid, &[0.25], x);
    assert!(mid.is_stroking());
    assert_eq!(
        mid.update(0.5, [0.25, 0.3, -0.2], x).map(|e| e.edge),
        Some(Edge::Offset)
    );
    assert!(!mid.is_stroking());
    // A brush going back (negative velocity along the stroke) is not a stroke.
    let mut back = VisualEventDetector::new(THRESHOLD);
    assert!(
        feed(&mut back, &[-0.5, -0.5], x)
            .iter()
            .all(Option::is_none)
    );
}

/// The skin's edges: an onset when the activation switches on, an offset when it switches
/// off, nothing while it stays; touches numbered from 0.
#[test]
fn tactile_events_are_the_activations_edges() {
    let mut skin = TactileEventDetector::default();
    let activation = [false, true, true, false, false, true, false];
    let events: Vec<_> = activation
        .iter()
        .enumerate()
        .map(|(k, on)| skin.update(k as f64 * DT, *on))
        .collect();
    let event = |edge, k: usize, stroke| {
        Some(TouchEvent {
            sense: Sense::Tactile,
            edge,
            time_s: k as f64 * DT,
            stroke,
        })
    };
    assert_eq!(
        events,
        [
            None,
            event(Edge::Onset, 1, 0),
            None,
            event(Edge::Offset, 3, 0),
            None,
            event(Edge::Onset, 5, 1),
            event(Edge::Offset, 6, 1),
        ]
    );
}
