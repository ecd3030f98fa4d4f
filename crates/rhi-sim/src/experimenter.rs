//! The experimenter: two brushes, one stroking the real forearm, one the fake arm
//! (SPEC.md §3; the paper's "Extracting visuo-tactile data").
//!
//! Stroke `k` of the visual (fake-arm) brush starts at `start_s + k·period_s`; the real
//! brush's stroke `k` starts `d_k` later, with `d_k ~ U[sync_delay_s]` (synchronous, default
//! U[0, 0.1] s) or `U[async_delay_s]` (asynchronous, default U[0.5, 1.0] s), drawn in order
//! from the experimenter's own seeded random stream. Both brushes follow the same path in
//! their arm's forearm frame ([`StrokePath`]): a stroke leaves a hover point above the elbow
//! end, lands on the skin while moving towards the wrist, slides along the top of the
//! forearm, lifts off near the wrist, and then returns through the air to the hover point
//! in time for the next stroke.
//!
//! What the estimator gets from this is only what a robot could measure; the detectors
//! that turn the brushes into touch events live beside the sensors, in
//! [`crate::perception`].

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Vector};
use rapier3d::prelude::{
    ColliderBuilder, Group, InteractionGroups, InteractionTestMode, RigidBodyBuilder,
};

use crate::SimError;
use crate::skin::{ARM_COLLISION_GROUP, BRUSH_COLLISION_GROUP, CylinderPatch};

/// Whether the real brush follows the seen one closely or late.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Synchrony {
    /// Tactile onset = visual onset + U[sync_delay_s] (default U[0, 0.1] s). Serde name
    /// `synchronous`; `sync` is accepted too.
    #[default]
    #[serde(alias = "sync")]
    Synchronous,
    /// Tactile onset = visual onset + U[async_delay_s] (default U[0.5, 1.0] s). Serde name
    /// `asynchronous`; `async` is accepted too.
    #[serde(alias = "async")]
    Asynchronous,
}

/// The shape and timing of one stroke. Lengths in the forearm link frame; the path runs
/// along the middle line of the skin patch (the side facing the brush).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StrokeConfig {
    /// Time between the starts of two strokes, s. Default 2.0 (the paper: "one brush stroke
    /// each about two seconds").
    pub period_s: f64,
    /// Duration of one stroke, from leaving the hover point to being back at hover height
    /// near the wrist, s. Default 1.0.
    pub duration_s: f64,
    /// Fraction of the stroke spent landing (and the same fraction lifting off). Default 0.15.
    pub touchdown_fraction: f64,
    /// Where the stroke starts along the forearm, as a fraction of its length from the
    /// elbow. Default 0.15.
    pub start_fraction: f64,
    /// Where the stroke ends, as a fraction of the forearm length from the elbow. Default 0.85.
    pub end_fraction: f64,
    /// Height of the brush above the skin when it hovers (before landing, after lifting off,
    /// on the way back), m. Default 0.05 (raw proximity exp(−5) ≈ 0.007: no touch).
    pub hover_height_m: f64,
    /// Gap between the brush and the skin while it slides, m. Default 0.0005 (a light touch:
    /// raw proximity exp(−0.05) ≈ 0.95).
    pub contact_gap_m: f64,
    /// Radius of the brush capsule, m. Default 0.01.
    pub brush_radius_m: f64,
    /// Half length of the brush capsule's segment, which lies along the forearm (the splayed
    /// bristles), m. Default 0.025: its flat underside (5 cm) is longer than the spacing of
    /// the skin's rings (≈ 3.9 cm), so some cell stays active for the whole slide.
    pub brush_half_length_m: f64,
}

impl Default for StrokeConfig {
    fn default() -> Self {
        Self {
            period_s: 2.0,
            duration_s: 1.0,
            touchdown_fraction: 0.15,
            start_fraction: 0.15,
            end_fraction: 0.85,
            hover_height_m: 0.05,
            contact_gap_m: 0.0005,
            brush_radius_m: 0.01,
            brush_half_length_m: 0.025,
        }
    }
}

/// Options of the experimenter. Every field says its default.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExperimenterConfig {
    /// Whether the experimenter strokes at all. `false`: both brushes hover at the start
    /// point for the whole trial (SPEC.md §5 invariant 8). Default true.
    pub stroking: bool,
    /// Start of the first visual stroke, s of world time. Default 5.0 (SPEC.md §4: 5 s of
    /// settling without touch).
    pub start_s: f64,
    /// No stroke starts at or after this time, s of world time; the last one ends and its
    /// brush returns to rest above the arm as usual. `None`: stroking goes on for ever.
    /// Default `None` (the localisation read-out stops the stroking, SPEC.md §4).
    pub stop_s: Option<f64>,
    /// Synchronous or asynchronous stimulation. Default synchronous.
    pub synchrony: Synchrony,
    /// Range `[min, max]` of the real brush's delay after the seen one, synchronous, s.
    /// Default [0, 0.1].
    pub sync_delay_s: [f64; 2],
    /// Range `[min, max]` of the delay, asynchronous, s. Default [0.5, 1.0].
    pub async_delay_s: [f64; 2],
    /// Velocity threshold of the visual event detector, along the fake forearm, m/s.
    /// Default 0.1 (crossed about when the brush lands: the axial speed there is ≈ 0.11 m/s
    /// for the default stroke).
    pub visual_speed_threshold_m_s: f64,
    /// The stroke.
    pub stroke: StrokeConfig,
}

impl Default for ExperimenterConfig {
    fn default() -> Self {
        Self {
            stroking: true,
            start_s: 5.0,
            stop_s: None,
            synchrony: Synchrony::Synchronous,
            sync_delay_s: [0.0, 0.1],
            async_delay_s: [0.5, 1.0],
            visual_speed_threshold_m_s: 0.1,
            stroke: StrokeConfig::default(),
        }
    }
}

fn config_error(key: &str, value: impl std::fmt::Debug, reason: impl Into<String>) -> SimError {
    SimError::Config {
        key: key.to_owned(),
        value: format!("{value:?}"),
        reason: reason.into(),
    }
}

impl ExperimenterConfig {
    /// The delay range of the configured synchrony, s.
    pub fn delay_range_s(&self) -> [f64; 2] {
        match self.synchrony {
            Synchrony::Synchronous => self.sync_delay_s,
            Synchrony::Asynchronous => self.async_delay_s,
        }
    }

    /// Checks ranges and that the real brush's strokes can never overlap: the shortest
    /// return `period − duration − (max delay − min delay)` must be positive.
    pub fn validate(&self) -> Result<(), SimError> {
        let s = &self.stroke;
        for (key, v) in [
            ("experimenter.stroke.period_s", s.period_s),
            ("experimenter.stroke.duration_s", s.duration_s),
            ("experimenter.stroke.hover_height_m", s.hover_height_m),
            ("experimenter.stroke.brush_radius_m", s.brush_radius_m),
            (
                "experimenter.visual_speed_threshold_m_s",
                self.visual_speed_threshold_m_s,
            ),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(config_error(key, v, "must be finite and > 0"));
            }
        }
        for (key, v) in [
            ("experimenter.stroke.contact_gap_m", s.contact_gap_m),
            (
                "experimenter.stroke.brush_half_length_m",
                s.brush_half_length_m,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(config_error(key, v, "must be finite and ≥ 0"));
            }
        }
        if !(s.touchdown_fraction > 0.0 && s.touchdown_fraction < 0.5) {
            return Err(config_error(
                "experimenter.stroke.touchdown_fraction",
                s.touchdown_fraction,
                "must be in (0, 0.5)",
            ));
        }
        if !(0.0 <= s.start_fraction && s.start_fraction < s.end_fraction && s.end_fraction <= 1.0)
        {
            return Err(config_error(
                "experimenter.stroke.start_fraction",
                [s.start_fraction, s.end_fraction],
                "need 0 ≤ start_fraction < end_fraction ≤ 1",
            ));
        }
        if !self.start_s.is_finite() {
            return Err(config_error(
                "experimenter.start_s",
                self.start_s,
                "must be finite",
            ));
        }
        if let Some(stop) = self.stop_s
            && !(stop.is_finite() && stop >= self.start_s)
        {
            return Err(config_error(
                "experimenter.stop_s",
                stop,
                "must be finite and at least start_s",
            ));
        }
        for (key, [lo, hi]) in [
            ("experimenter.sync_delay_s", self.sync_delay_s),
            ("experimenter.async_delay_s", self.async_delay_s),
        ] {
            if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi) {
                return Err(config_error(key, [lo, hi], "need 0 ≤ min ≤ max, finite"));
            }
        }
        let [lo, hi] = self.delay_range_s();
        if s.period_s - s.duration_s - (hi - lo) <= 0.0 {
            return Err(config_error(
                "experimenter.stroke.period_s",
                s.period_s,
                format!(
                    "must exceed duration_s ({}) + the delay spread ({}) so that the real brush's strokes cannot overlap",
                    s.duration_s,
                    hi - lo
                ),
            ));
        }
        Ok(())
    }
}

/// Where a brush is, in its arm's forearm frame: axial coordinate from the patch origin and
/// height of its underside above the skin (without the contact gap).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    /// Axial coordinate along the forearm from the elbow end, m.
    pub u_m: f64,
    /// Height of the brush's underside above the skin, m (0 while sliding).
    pub height_m: f64,
}

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// The geometry of a stroke on one forearm patch.
#[derive(Debug, Clone, PartialEq)]
pub struct StrokePath {
    stroke: StrokeConfig,
    patch: CylinderPatch,
    u0: f64,
    u1: f64,
}

impl StrokePath {
    /// The path of `stroke` on `patch` (the skin's patch of the real forearm; the fake arm
    /// uses the same patch in its own, translated, frame).
    pub fn new(stroke: StrokeConfig, patch: CylinderPatch) -> Self {
        let u0 = stroke.start_fraction * patch.length_m;
        let u1 = stroke.end_fraction * patch.length_m;
        Self {
            stroke,
            patch,
            u0,
            u1,
        }
    }

    /// The stroke options.
    pub fn stroke(&self) -> &StrokeConfig {
        &self.stroke
    }

    /// The hover point the brush waits at before a stroke.
    pub fn rest(&self) -> PathPoint {
        PathPoint {
            u_m: self.u0,
            height_m: self.stroke.hover_height_m,
        }
    }

    /// The point at stroke phase `tau` ∈ [0, 1]: axial progress `τ − sin(2πτ)/2π` (zero
    /// speed at both ends, 2× the mean speed in the middle), landing over the first
    /// `touchdown_fraction` and lifting over the last (smoothstep in height).
    pub fn stroke_point(&self, tau: f64) -> PathPoint {
        let tau = tau.clamp(0.0, 1.0);
        let progress = tau - (std::f64::consts::TAU * tau).sin() / std::f64::consts::TAU;
        let f = self.stroke.touchdown_fraction;
        let h = self.stroke.hover_height_m;
        let height_m = if tau < f {
            h * (1.0 - smoothstep(tau / f))
        } else if tau > 1.0 - f {
            h * smoothstep((tau - (1.0 - f)) / f)
        } else {
            0.0
        };
        PathPoint {
            u_m: self.u0 + (self.u1 - self.u0) * progress,
            height_m,
        }
    }

    /// The point at fraction `rho` ∈ [0, 1] of the return through the air, from the end of a
    /// stroke back to the hover point (smoothstep in the axial coordinate, at hover height).
    pub fn return_point(&self, rho: f64) -> PathPoint {
        PathPoint {
            u_m: self.u1 + (self.u0 - self.u1) * smoothstep(rho),
            height_m: self.stroke.hover_height_m,
        }
    }

    /// The brush's centre in the forearm link frame at a path point.
    pub fn centre_in_link(&self, p: PathPoint) -> [f64; 3] {
        self.patch.point_above(
            p.u_m,
            p.height_m + self.stroke.contact_gap_m + self.stroke.brush_radius_m,
        )
    }

    /// The point of a brush whose strokes start at `starts` (sorted; must contain the start
    /// after the one in progress) at time `t_s`.
    fn point_at(&self, t_s: f64, starts: &[f64]) -> PathPoint {
        let k = starts.partition_point(|&s| s <= t_s);
        if k == 0 {
            return self.rest();
        }
        let s = starts[k - 1];
        let tau = (t_s - s) / self.stroke.duration_s;
        if tau < 1.0 {
            return self.stroke_point(tau);
        }
        match starts.get(k) {
            Some(&next) => {
                let end = s + self.stroke.duration_s;
                self.return_point((t_s - end) / (next - end))
            }
            // The last stroke (stroking stopped): the brush returns over one usual
            // return interval, then rests.
            None => {
                let end = s + self.stroke.duration_s;
                let back = (s + self.stroke.period_s - end).max(f64::MIN_POSITIVE);
                self.return_point(((t_s - end) / back).min(1.0))
            }
        }
    }
}

/// The rapier collider of a brush: a capsule of [`StrokeConfig::brush_radius_m`] whose
/// segment lies along the forearm axis (`axis_in_body`, the body being oriented like the
/// forearm link), in [`BRUSH_COLLISION_GROUP`], colliding with nothing of the arm.
pub fn brush_collider(stroke: &StrokeConfig, axis_in_body: [f64; 3]) -> ColliderBuilder {
    let h = stroke.brush_half_length_m as f32;
    let a = Vector::new(
        axis_in_body[0] as f32,
        axis_in_body[1] as f32,
        axis_in_body[2] as f32,
    );
    ColliderBuilder::capsule_from_endpoints(-a * h, a * h, stroke.brush_radius_m as f32)
        .collision_groups(InteractionGroups::new(
            BRUSH_COLLISION_GROUP,
            Group::ALL.difference(ARM_COLLISION_GROUP),
            InteractionTestMode::And,
        ))
}

/// A kinematic (position-based) rapier body for a brush.
pub fn brush_body() -> RigidBodyBuilder {
    RigidBodyBuilder::kinematic_position_based()
}

/// The world pose of a brush body whose centre is `centre_in_link` on a forearm at
/// `world_from_link` (oriented like the forearm).
pub fn brush_pose(world_from_link: &Pose, centre_in_link: [f64; 3]) -> Pose {
    let c = Vector::new(
        centre_in_link[0] as f32,
        centre_in_link[1] as f32,
        centre_in_link[2] as f32,
    );
    Pose::from_parts(world_from_link.transform_point(c), world_from_link.rotation)
}

/// The stroke times: visual starts on the period, real starts delayed by seeded draws.
#[derive(Debug, Clone)]
pub struct StrokeSchedule {
    start_s: f64,
    stop_s: Option<f64>,
    period_s: f64,
    delay_range_s: [f64; 2],
    rng: ChaCha8Rng,
    delays_s: Vec<f64>,
    visual_starts_s: Vec<f64>,
    real_starts_s: Vec<f64>,
}

impl StrokeSchedule {
    fn new(config: &ExperimenterConfig, rng: ChaCha8Rng) -> Self {
        Self {
            start_s: config.start_s,
            stop_s: config.stop_s,
            period_s: config.stroke.period_s,
            delay_range_s: config.delay_range_s(),
            rng,
            delays_s: Vec::new(),
            visual_starts_s: Vec::new(),
            real_starts_s: Vec::new(),
        }
    }

    /// Draws delays until the schedule covers `t_s` plus two periods.
    fn extend_to(&mut self, t_s: f64) {
        let [lo, hi] = self.delay_range_s;
        while self
            .visual_starts_s
            .last()
            .is_none_or(|&v| v <= t_s + 2.0 * self.period_s)
        {
            let k = self.visual_starts_s.len();
            let visual = self.start_s + k as f64 * self.period_s;
            if self.stop_s.is_some_and(|stop| visual >= stop) {
                break;
            }
            let delay = if hi > lo {
                self.rng.random_range(lo..hi)
            } else {
                lo
            };
            self.delays_s.push(delay);
            self.visual_starts_s.push(visual);
            self.real_starts_s.push(visual + delay);
        }
    }

    /// Stops the schedule at `stop_s`: the strokes drawn that start at or after it are
    /// dropped and none is drawn after it, as in a schedule built with that stop (the
    /// strokes before it are the same draws; the generator is never drawn from again).
    fn stop_at(&mut self, stop_s: f64) {
        self.stop_s = Some(stop_s);
        let keep = self.visual_starts_s.partition_point(|&v| v < stop_s);
        self.visual_starts_s.truncate(keep);
        self.real_starts_s.truncate(keep);
        self.delays_s.truncate(keep);
    }

    /// Starts of the visual strokes drawn so far, s.
    pub fn visual_starts_s(&self) -> &[f64] {
        &self.visual_starts_s
    }

    /// Starts of the real strokes drawn so far, s (visual start + delay).
    pub fn real_starts_s(&self) -> &[f64] {
        &self.real_starts_s
    }

    /// The delays drawn so far, s.
    pub fn delays_s(&self) -> &[f64] {
        &self.delays_s
    }
}

/// The experimenter: the stroke schedule and the two brushes' paths.
#[derive(Debug, Clone)]
pub struct Experimenter {
    config: ExperimenterConfig,
    path: StrokePath,
    schedule: StrokeSchedule,
}

impl Experimenter {
    /// An experimenter stroking along `patch` (the forearm skin's patch, link frame), with
    /// its delays drawn from `rng`.
    pub fn new(
        config: ExperimenterConfig,
        patch: CylinderPatch,
        rng: ChaCha8Rng,
    ) -> Result<Self, SimError> {
        config.validate()?;
        let path = StrokePath::new(config.stroke.clone(), patch);
        let schedule = StrokeSchedule::new(&config, rng);
        Ok(Self {
            config,
            path,
            schedule,
        })
    }

    /// The options.
    pub fn config(&self) -> &ExperimenterConfig {
        &self.config
    }

    /// The stroke path on the forearm patch.
    pub fn path(&self) -> &StrokePath {
        &self.path
    }

    /// The schedule drawn so far.
    pub fn schedule(&self) -> &StrokeSchedule {
        &self.schedule
    }

    /// The earliest time at which a brush of this experimenter and of the same one stopped
    /// at `stop_s` ([`ExperimenterConfig::stop_s`]) can be in different places: the end
    /// of the last stroke that starts before the stop (whose return looks at the next
    /// start), or the start of the first that does not, whichever brush comes first.
    /// Infinite when nothing changes (no stroking, or the same stop).
    pub(crate) fn paths_part_at(&mut self, stop_s: f64) -> f64 {
        if !self.config.stroking || self.config.stop_s == Some(stop_s) {
            return f64::INFINITY;
        }
        self.schedule.extend_to(stop_s);
        let s = &self.schedule;
        let keep = s.visual_starts_s.partition_point(|&v| v < stop_s);
        let mut part = f64::INFINITY;
        for starts in [&s.visual_starts_s, &s.real_starts_s] {
            if keep > 0 {
                part = part.min(starts[keep - 1] + self.config.stroke.duration_s);
            }
            if let Some(&first_dropped) = starts.get(keep) {
                part = part.min(first_dropped);
            }
        }
        part
    }

    /// Stops the stroking at `stop_s` ([`ExperimenterConfig::stop_s`]): the same
    /// experimenter, from here on, as one built with that stop, if no brush has yet
    /// been placed at or after [`Experimenter::paths_part_at`] of it.
    pub(crate) fn stop_at(&mut self, stop_s: f64) {
        self.config.stop_s = Some(stop_s);
        self.schedule.stop_at(stop_s);
    }

    /// Where the real brush is at `t_s` (forearm frame path point).
    pub fn real_point(&mut self, t_s: f64) -> PathPoint {
        if !self.config.stroking {
            return self.path.rest();
        }
        self.schedule.extend_to(t_s);
        self.path.point_at(t_s, &self.schedule.real_starts_s)
    }

    /// Where the seen brush is at `t_s` (fake forearm frame path point).
    pub fn visual_point(&mut self, t_s: f64) -> PathPoint {
        if !self.config.stroking {
            return self.path.rest();
        }
        self.schedule.extend_to(t_s);
        self.path.point_at(t_s, &self.schedule.visual_starts_s)
    }

    /// The real brush's centre at `t_s`, in the real forearm's link frame, m.
    pub fn real_centre_in_link(&mut self, t_s: f64) -> [f64; 3] {
        let p = self.real_point(t_s);
        self.path.centre_in_link(p)
    }

    /// The seen brush's centre at `t_s`, in the fake forearm's link frame, m.
    pub fn visual_centre_in_link(&mut self, t_s: f64) -> [f64; 3] {
        let p = self.visual_point(t_s);
        self.path.centre_in_link(p)
    }
}
