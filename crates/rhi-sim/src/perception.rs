//! What the robot perceives of touch (SPEC.md §3; the paper's "Extracting visuo-tactile
//! data"): the onset detectors beside the sensors, the synchrony δ, and the touch log of a
//! whole simulated stream.
//!
//! - visual touch events from the seen brush's velocity ([`VisualEventDetector`]): a stroke
//!   starts when the velocity component along the fake forearm (elbow → wrist) rises above a
//!   threshold and ends when it falls back to or below it (the return through the air moves
//!   the other way and triggers nothing);
//! - tactile events from the skin's activation ([`TactileEventDetector`]);
//! - the synchrony δ from the latest onset of each ([`SynchronyTracker`]);
//! - [`TouchLog`]: every event of a stream, its onset counts and the strokes that were both
//!   seen and felt ([`StrokePair`]), computed once per stream and read by the trial
//!   runner, the comparison and the tables.

/// Which sense an event came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sense {
    /// Seen: the brush on the fake arm.
    Visual,
    /// Felt: the skin.
    Tactile,
}

/// Start or end of a touch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Edge {
    /// The touch starts.
    Onset,
    /// The touch ends.
    Offset,
}

/// A detected touch event.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TouchEvent {
    /// Seen or felt.
    pub sense: Sense,
    /// Onset or offset.
    pub edge: Edge,
    /// World time of the sample that detected it, s.
    pub time_s: f64,
    /// Ordinal of the detected touch of this sense, from 0 (an onset and its offset share
    /// it): for the seen brush, the experimenter's stroke index.
    pub stroke: u32,
}

/// Visual touch events from the seen brush's velocity: the component along the stroke
/// direction, by finite differences of successive positions.
#[derive(Debug, Clone)]
pub struct VisualEventDetector {
    threshold_m_s: f64,
    previous: Option<(f64, [f64; 3])>,
    moving: bool,
    velocity_m_s: f64,
    onsets: u32,
}

impl VisualEventDetector {
    /// A detector with this speed threshold, m/s.
    pub fn new(threshold_m_s: f64) -> Self {
        Self {
            threshold_m_s,
            previous: None,
            moving: false,
            velocity_m_s: 0.0,
            onsets: 0,
        }
    }

    /// Feeds the brush position (world, m) at `t_s` and the unit stroke direction; returns
    /// an onset when the velocity component rises above the threshold, an offset when it
    /// falls back to or below it.
    pub fn update(
        &mut self,
        t_s: f64,
        position_m: [f64; 3],
        direction: [f64; 3],
    ) -> Option<TouchEvent> {
        let previous = self.previous.replace((t_s, position_m));
        let (t0, p0) = previous?;
        let dt = t_s - t0;
        if dt <= 0.0 {
            return None;
        }
        self.velocity_m_s = (0..3)
            .map(|i| (position_m[i] - p0[i]) * direction[i])
            .sum::<f64>()
            / dt;
        let moving = self.velocity_m_s > self.threshold_m_s;
        if moving == self.moving {
            return None;
        }
        self.moving = moving;
        if moving {
            self.onsets += 1;
        }
        Some(TouchEvent {
            sense: Sense::Visual,
            edge: if moving { Edge::Onset } else { Edge::Offset },
            time_s: t_s,
            stroke: self.onsets.saturating_sub(1),
        })
    }

    /// The last velocity component along the stroke direction, m/s.
    pub fn velocity_m_s(&self) -> f64 {
        self.velocity_m_s
    }

    /// Whether the seen brush is stroking (between an onset and its offset).
    pub fn is_stroking(&self) -> bool {
        self.moving
    }
}

/// Tactile touch events: onsets and offsets of the skin's activation.
#[derive(Debug, Clone, Default)]
pub struct TactileEventDetector {
    active: bool,
    onsets: u32,
}

impl TactileEventDetector {
    /// Feeds the skin's activation at `t_s`.
    pub fn update(&mut self, t_s: f64, active: bool) -> Option<TouchEvent> {
        if active == self.active {
            return None;
        }
        self.active = active;
        if active {
            self.onsets += 1;
        }
        Some(TouchEvent {
            sense: Sense::Tactile,
            edge: if active { Edge::Onset } else { Edge::Offset },
            time_s: t_s,
            stroke: self.onsets.saturating_sub(1),
        })
    }
}

/// The synchrony δ of SPEC.md §1: the time between the latest visual touch onset and the
/// latest tactile onset.
#[derive(Debug, Clone, Default)]
pub struct SynchronyTracker {
    visual_onset_s: Option<f64>,
    tactile_onset_s: Option<f64>,
}

impl SynchronyTracker {
    /// Records an event (offsets are ignored).
    pub fn record(&mut self, event: &TouchEvent) {
        if event.edge == Edge::Onset {
            match event.sense {
                Sense::Visual => self.visual_onset_s = Some(event.time_s),
                Sense::Tactile => self.tactile_onset_s = Some(event.time_s),
            }
        }
    }

    /// The latest visual onset, s.
    pub fn visual_onset_s(&self) -> Option<f64> {
        self.visual_onset_s
    }

    /// The latest tactile onset, s.
    pub fn tactile_onset_s(&self) -> Option<f64> {
        self.tactile_onset_s
    }

    /// δ = |latest tactile onset − latest visual onset|, s (a duration, ≥ 0; the estimator
    /// uses δ²). `None` until both senses have had an onset.
    pub fn synchrony_s(&self) -> Option<f64> {
        Some((self.tactile_onset_s? - self.visual_onset_s?).abs())
    }
}

/// One stroke that was both seen and felt: the detected visual onset of the experimenter's
/// stroke `stroke`, paired with the first tactile onset within that stroke's period (from
/// its scheduled visual start to the next one).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StrokePair {
    /// The experimenter's stroke index, from 0.
    pub stroke: u32,
    /// The stroke's scheduled visual start, s of world time.
    pub start_s: f64,
    /// The detected visual onset, s of world time.
    pub seen_s: f64,
    /// The detected tactile onset, s of world time.
    pub felt_s: f64,
}

impl StrokePair {
    /// When both onsets had been detected, s of world time.
    #[must_use]
    pub fn available_s(&self) -> f64 {
        self.seen_s.max(self.felt_s)
    }
}

/// Every touch event of a simulated stream, in time order, and what is read from them:
/// the onset counts and the seen-and-felt stroke pairs. Built once per stream
/// ([`TouchLog::new`]).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct TouchLog {
    events: Vec<TouchEvent>,
    pairs: Vec<StrokePair>,
}

impl TouchLog {
    /// The log of `events` (in time order), pairing each detected visual onset with the
    /// first tactile onset within its stroke's period: from the stroke's scheduled visual
    /// start (`visual_starts_s[stroke]`) to the next start, or `period_s` after it for the
    /// last drawn stroke. A visual onset whose stroke has no scheduled start, or without a
    /// tactile onset in its period, makes no pair.
    #[must_use]
    pub fn new(events: Vec<TouchEvent>, visual_starts_s: &[f64], period_s: f64) -> Self {
        let onsets = |sense: Sense| {
            events
                .iter()
                .filter(move |e| e.edge == Edge::Onset && e.sense == sense)
        };
        let tactile: Vec<f64> = onsets(Sense::Tactile).map(|e| e.time_s).collect();
        let pairs = onsets(Sense::Visual)
            .filter_map(|e| {
                let k = e.stroke as usize;
                let start = *visual_starts_s.get(k)?;
                let end = visual_starts_s
                    .get(k + 1)
                    .copied()
                    .unwrap_or(start + period_s);
                let felt = tactile.iter().copied().find(|&t| t >= start && t < end)?;
                Some(StrokePair {
                    stroke: e.stroke,
                    start_s: start,
                    seen_s: e.time_s,
                    felt_s: felt,
                })
            })
            .collect();
        Self { events, pairs }
    }

    /// Every event, in time order.
    #[must_use]
    pub fn events(&self) -> &[TouchEvent] {
        &self.events
    }

    /// Onsets of `sense` in the whole stream.
    #[must_use]
    pub fn onsets(&self, sense: Sense) -> u32 {
        self.events
            .iter()
            .filter(|e| e.edge == Edge::Onset && e.sense == sense)
            .count() as u32
    }

    /// The strokes both seen and felt, in order.
    #[must_use]
    pub fn pairs(&self) -> &[StrokePair] {
        &self.pairs
    }

    /// How many strokes had been both seen and felt by `t_s` (world time).
    #[must_use]
    pub fn pairs_by(&self, t_s: f64) -> usize {
        self.pairs.iter().filter(|p| p.available_s() <= t_s).count()
    }
}
