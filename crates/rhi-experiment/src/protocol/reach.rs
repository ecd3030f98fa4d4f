//! Reaching (SPEC.md "Reaching"): what a reaching trial is asked for and what it did.

use serde::{Deserialize, Serialize};

use super::action::ActionStep;
use super::observe::{Observer, Step};
use crate::ExperimentError;

/// The goal of a reaching trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReachGoal {
    /// A point of the camera image, pixels `[u, v]`: the attractor acts in image space.
    Pixel([f64; 2]),
    /// Joint angles of the estimated joints, rad: the attractor acts in joint space.
    Joints(Vec<f64>),
    /// A world point, the initial true end-effector plus this offset (m), projected into
    /// the image with the head camera: the attractor acts in image space, the distance is
    /// measured to the world point.
    WorldOffset([f64; 3]),
}

/// A reaching trial ([`crate::Lab::run_reaching`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReachOptions {
    /// The world's seed (noise). Default 0.
    pub seed: u64,
    /// The goal. `None` (the default): the study's `[action]` goal if it has one, else
    /// [`ReachOptions::DEFAULT_OFFSET_M`] (10 cm toward the default fake arm's side).
    pub goal: Option<ReachGoal>,
    /// The trial's length, s. Default 5.
    pub duration_s: f64,
    /// "Reached": the true end-effector within this distance of the goal's world point,
    /// cm. Default 1.
    pub tolerance_cm: f64,
    /// The initial belief's error on every estimated joint, rad. Default: the study's
    /// `trial.initial_error_rad` (0.2).
    pub initial_error_rad: Option<f64>,
    /// Keep the per-step record. Default false.
    pub record: bool,
    /// Start the belief at the first encoder reading (the noisy joint angles of the first
    /// tick), as Oliver et al.'s reaching does (`null_start = 0`), instead of
    /// `initial_error_rad` off the true joints. Default false.
    pub belief_from_encoders: bool,
}

impl Default for ReachOptions {
    fn default() -> Self {
        Self {
            seed: 0,
            goal: None,
            duration_s: 5.0,
            tolerance_cm: 1.0,
            initial_error_rad: None,
            record: false,
            belief_from_encoders: false,
        }
    }
}

impl ReachOptions {
    /// Length of the default goal offset, m: 10 cm.
    pub const DEFAULT_OFFSET_M: f64 = 0.10;

    /// Checks the length, the tolerance and the initial error (`default_initial_error_rad`
    /// when not given), and returns the initial error.
    ///
    /// A trial keeps every tick (its record, its log), so its length at `sensor_rate_hz`
    /// is refused above [`rhi_core::limits::MAX_TRIAL_TICKS`] before the world is built,
    /// as a study's `trial.duration_s` is.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `reach.duration_s`, `reach.tolerance_cm` or
    /// `reach.initial_error_rad`.
    pub fn validate(
        &self,
        default_initial_error_rad: f64,
        sensor_rate_hz: f64,
    ) -> Result<f64, ExperimentError> {
        let positive = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ExperimentError::config(
                    key,
                    v,
                    "must be finite and positive",
                ))
            }
        };
        positive("reach.duration_s", self.duration_s)?;
        let ticks = (self.duration_s * sensor_rate_hz).ceil();
        let most = rhi_core::limits::MAX_TRIAL_TICKS;
        if ticks > most as f64 {
            return Err(ExperimentError::config(
                "reach.duration_s",
                self.duration_s,
                format!(
                    "a trial of {} s at world.sensor_rate_hz = {sensor_rate_hz} would have \
                     {ticks} ticks, more than rhi's limit of {most} \
                     (rhi_core::limits::MAX_TRIAL_TICKS)",
                    self.duration_s
                ),
            ));
        }
        positive("reach.tolerance_cm", self.tolerance_cm)?;
        let initial_error = self.initial_error_rad.unwrap_or(default_initial_error_rad);
        if !initial_error.is_finite() {
            return Err(ExperimentError::config(
                "reach.initial_error_rad",
                initial_error,
                "must be finite",
            ));
        }
        Ok(initial_error)
    }
}

/// What a reaching trial did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReachOutcome {
    /// The goal's world point, m (for a joint goal: its forward kinematics; for a pixel
    /// goal: NaN, there is no world point).
    pub goal_m: [f64; 3],
    /// The goal in the image, pixels (for a joint goal: the projection of `goal_m`).
    pub goal_px: [f64; 2],
    /// The true end-effector's distance to `goal_m` at the start, cm.
    pub start_distance_cm: f64,
    /// ... at the end, cm.
    pub final_distance_cm: f64,
    /// ... its smallest value, cm.
    pub min_distance_cm: f64,
    /// The first time the distance was within the tolerance, s (`None`: never).
    pub reached_at_s: Option<f64>,
    /// The true end-effector's image distance to `goal_px` at the end, px.
    pub final_pixel_error_px: f64,
    /// The largest |belief − true joints| at the end, rad.
    pub final_belief_error_rad: f64,
    /// Largest |a| the action commanded, rad/s.
    pub max_command_rad_s: f64,
    /// One [`ActionStep`] per tick, with `record`.
    pub record: Option<Vec<ActionStep>>,
}

/// Distance between two world points, cm.
pub(crate) fn norm_cm(p: [f64; 3], q: [f64; 3]) -> f64 {
    100.0 * ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
}

/// The observer of a reaching trial: the true end-effector's distance to the goal.
pub(crate) struct ReachDistance {
    goal_m: [f64; 3],
    tolerance_cm: f64,
    pub(crate) min_cm: f64,
    pub(crate) last_cm: f64,
    pub(crate) reached_at_s: Option<f64>,
    pub(crate) last_ee: [f64; 3],
}

impl ReachDistance {
    /// Distances to `goal_m` from the start at `ee0`.
    pub(crate) fn new(goal_m: [f64; 3], ee0: [f64; 3], tolerance_cm: f64) -> Self {
        let start = norm_cm(ee0, goal_m);
        Self {
            goal_m,
            tolerance_cm,
            min_cm: start,
            last_cm: start,
            reached_at_s: None,
            last_ee: ee0,
        }
    }
}

impl Observer for ReachDistance {
    fn step(&mut self, s: &Step<'_>) -> Result<(), ExperimentError> {
        let ee = s.tick.truth.end_effector_m;
        let d = norm_cm(ee, self.goal_m);
        self.min_cm = self.min_cm.min(d);
        if self.reached_at_s.is_none() && d <= self.tolerance_cm {
            self.reached_at_s = Some(s.tick.time_s);
        }
        self.last_cm = d;
        self.last_ee = ee;
        Ok(())
    }
}
