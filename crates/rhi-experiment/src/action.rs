//! The closed-loop trial of active inference (SPEC.md "Action (active inference)"): the
//! world is ticked live, since the action changes it, and after the settle phase the
//! estimator's [`Action`] drives the UR5's motors (velocity control), or, clamped, the
//! motors hold the arm and the torques the controller asks for are the measurement.
//!
//! With the action disabled the trial is [`Lab::run_trial`]'s, row for row
//! (`tests/active_inference.rs` compares them over the replication's conditions).

use crate::ExperimentError;
use nalgebra::{DMatrix, DVector};
use rhi_core::fe::{Action, ActionConfig, Estimator, Goal, GoalTarget, Modality};
use rhi_sim::cancel::Cancel;
use rhi_sim::perception::TouchLog;
use rhi_sim::robot::Arm;
use serde::{Deserialize, Serialize};

use crate::config::Condition;
use crate::record::{StepWorld, TrialRecord};
use crate::runner::{Lab, TrialFake, TrialRow, TrialSteps};
use crate::trial_log;
use rhi_view::log::messages::{ActionCommand, EndEffectorPath, JointTorques};
use rhi_view::log::topics::{ACTION_COMMAND, ACTION_END_EFFECTOR, ACTION_TORQUES};

/// The `[action]` table of a study file: the [`ActionConfig`] keys, `enabled`, `clamped`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActionTrialConfig {
    /// Whether the action acts at all. Default false: the paper's perceptual trial.
    pub enabled: bool,
    /// Clamped: the motors hold the arm where it is and the controller's torques are
    /// recorded (a force measurement). Default false.
    pub clamped: bool,
    /// [`ActionConfig::gain`].
    pub gain: f64,
    /// [`ActionConfig::max_velocity_rad_s`]; empty (the default): the URDF's velocity
    /// limits of the estimated joints.
    pub max_velocity_rad_s: Vec<f64>,
    /// Reaching ([`Lab::run_reaching`]): a goal in the camera image, pixels `[u, v]`.
    /// `None` (the default): no image goal. At most one of `goal_px`, `goal_joint_rad`.
    pub goal_px: Option<[f64; 2]>,
    /// Reaching: a goal in joint space, one angle per estimated joint, rad. `None` (the
    /// default): no joint goal.
    pub goal_joint_rad: Option<Vec<f64>>,
    /// Reaching: the goal's gain ρ, 1/s ([`Goal`]; ρ·Δt < 1). Default 1.
    pub goal_gain: f64,
}

/// The goal's default gain ρ (1/s).
pub const DEFAULT_GOAL_GAIN: f64 = 1.0;

impl Default for ActionTrialConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            clamped: false,
            gain: ActionConfig::default().gain,
            max_velocity_rad_s: Vec::new(),
            goal_px: None,
            goal_joint_rad: None,
            goal_gain: DEFAULT_GOAL_GAIN,
        }
    }
}

impl ActionTrialConfig {
    /// Whether this is the default (off, default gain): left out of a serialised
    /// configuration.
    #[must_use]
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// Checks the gain and the limits against `estimator` (the limits' values do not enter
    /// the stability bound, so without `max_velocity_rad_s` the check uses placeholders).
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `action.gain` or `action.max_velocity_rad_s`.
    pub fn validate(
        &self,
        estimator: &rhi_core::fe::EstimatorConfig,
    ) -> Result<(), ExperimentError> {
        let max_velocity_rad_s = if self.max_velocity_rad_s.is_empty() {
            vec![1.0; estimator.n_joints]
        } else {
            self.max_velocity_rad_s.clone()
        };
        self.validate_goal(estimator)?;
        let config = ActionConfig {
            gain: self.gain,
            max_velocity_rad_s,
        };
        config.validate(estimator).map_err(|e| {
            let key = match &e {
                rhi_core::CoreError::InvalidParameter { name, .. } => (*name).to_owned(),
                rhi_core::CoreError::ShapeMismatch { what, .. } => (*what).to_owned(),
                _ => "action".to_owned(),
            };
            ExperimentError::Config {
                key,
                value: if key_is_gain(&e) {
                    self.gain.to_string()
                } else {
                    format!("{:?}", self.max_velocity_rad_s)
                },
                reason: e.to_string(),
            }
        })
    }

    /// The goal's keys: at most one goal, ρ finite, non-negative and ρ·Δt < 1, the
    /// joint goal one finite angle per estimated joint, the image goal finite.
    fn validate_goal(
        &self,
        estimator: &rhi_core::fe::EstimatorConfig,
    ) -> Result<(), ExperimentError> {
        if self.goal_px.is_some() && self.goal_joint_rad.is_some() {
            return Err(ExperimentError::Config {
                key: "action.goal_px".into(),
                value: format!("{:?}", self.goal_px),
                reason: "give at most one of action.goal_px and action.goal_joint_rad".into(),
            });
        }
        let (key, target, value) = match (&self.goal_px, &self.goal_joint_rad) {
            (Some(px), _) => ("action.goal_px", GoalTarget::Image(*px), format!("{px:?}")),
            (_, Some(x)) => (
                "action.goal_joint_rad",
                GoalTarget::Joints(x.clone()),
                format!("{x:?}"),
            ),
            (None, None) => (
                "action.goal_gain",
                GoalTarget::Image([0.0; 2]),
                String::new(),
            ),
        };
        Goal::new(target, self.goal_gain, estimator)
            .map(|_| ())
            .map_err(|e| {
                let gain = matches!(
                    e,
                    rhi_core::CoreError::InvalidParameter {
                        name: "goal.gain",
                        ..
                    }
                );
                ExperimentError::Config {
                    key: if gain { "action.goal_gain" } else { key }.into(),
                    value: if gain {
                        self.goal_gain.to_string()
                    } else {
                        value
                    },
                    reason: e.to_string(),
                }
            })
    }

    /// Whether a goal is configured (`goal_px` or `goal_joint_rad`).
    #[must_use]
    pub fn has_goal(&self) -> bool {
        self.goal_px.is_some() || self.goal_joint_rad.is_some()
    }

    /// The action enabled with the default gain, free or clamped.
    #[must_use]
    pub fn on(clamped: bool) -> Self {
        Self {
            enabled: true,
            clamped,
            ..Self::default()
        }
    }

    /// The [`ActionConfig`] for `arm`: the URDF's velocity limits of its estimated joints
    /// unless `max_velocity_rad_s` is given.
    #[must_use]
    pub fn action_config(&self, arm: &Arm) -> ActionConfig {
        let max_velocity_rad_s = if self.max_velocity_rad_s.is_empty() {
            let joints: Vec<_> = arm.robot().chain_joints().collect();
            arm.estimated_indices()
                .iter()
                .map(|&i| joints.get(i).map_or(f64::NAN, |j| j.velocity))
                .collect()
        } else {
            self.max_velocity_rad_s.clone()
        };
        ActionConfig {
            gain: self.gain,
            max_velocity_rad_s,
        }
    }
}

fn key_is_gain(e: &rhi_core::CoreError) -> bool {
    matches!(
        e,
        rhi_core::CoreError::InvalidParameter {
            name: "action.gain",
            ..
        }
    )
}

/// A closed-loop trial's row: the perceptual row and what the action did. Serialised as
/// the trial table's columns followed by the action's (one flat row, for CSV).
#[derive(Debug, Clone)]
pub struct ActionRow {
    /// The trial's row, as [`Lab::run_trial`] computes it (its drift is the estimate's,
    /// against the true joints of each step).
    pub row: TrialRow,
    /// Whether the action was on.
    pub action: bool,
    /// Whether the arm was clamped (only with the action on).
    pub clamped: bool,
    /// Displacement of the true end-effector toward the fake arm from the stimulation's
    /// start to the trial's end, cm (horizontal, along the drift's direction; 0 clamped).
    pub true_displacement_cm: f64,
    /// Its largest value during the stimulation, cm (signed: the extreme toward or away).
    pub peak_true_displacement_cm: f64,
    /// Under clamped: the mean over the stimulation of the horizontal end-effector force
    /// toward the fake arm, N, from the requested joint torques through the arm's Jacobian
    /// (least squares F = argmin ‖Jᵀ F − τ‖). NaN when not clamped.
    pub force_toward_fake_n: f64,
    /// Largest |a| the action commanded, rad/s.
    pub max_command_rad_s: f64,
}

impl PartialEq for ActionRow {
    /// As [`TrialRow`]'s: a NaN equals a NaN (the free arm's force).
    fn eq(&self, other: &Self) -> bool {
        use crate::runner::same_f64;
        // Exhaustive on purpose: a new field fails to compile here.
        let ActionRow {
            row,
            action,
            clamped,
            true_displacement_cm,
            peak_true_displacement_cm,
            force_toward_fake_n,
            max_command_rad_s,
        } = self;
        *row == other.row
            && *action == other.action
            && *clamped == other.clamped
            && same_f64(*true_displacement_cm, other.true_displacement_cm)
            && same_f64(*peak_true_displacement_cm, other.peak_true_displacement_cm)
            && same_f64(*force_toward_fake_n, other.force_toward_fake_n)
            && same_f64(*max_command_rad_s, other.max_command_rad_s)
    }
}

impl Serialize for ActionRow {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        // Exhaustive on purpose: a new field fails to compile here.
        let ActionRow {
            row,
            action,
            clamped,
            true_displacement_cm,
            peak_true_displacement_cm,
            force_toward_fake_n,
            max_command_rad_s,
        } = self;
        let mut s = serializer.serialize_struct("ActionRow", 26)?;
        row.serialize_fields(&mut s)?;
        s.serialize_field("action", action)?;
        s.serialize_field("clamped", clamped)?;
        s.serialize_field("true_displacement_cm", true_displacement_cm)?;
        s.serialize_field("peak_true_displacement_cm", peak_true_displacement_cm)?;
        s.serialize_field("force_toward_fake_n", force_toward_fake_n)?;
        s.serialize_field("max_command_rad_s", max_command_rad_s)?;
        s.end()
    }
}

/// Runs the closed-loop trial of every condition ([`Lab::run_closed_loop`]) in parallel
/// (rayon), rows in the conditions' order; `on_row(i, row)` after each. Each trial ticks
/// its own live world (the action changes it), so no stream is shared.
///
/// # Errors
/// The first failing trial's error, as [`ExperimentError::Trial`] naming its condition;
/// [`ExperimentError::Cancelled`].
pub fn sweep_closed_loop(
    lab: &Lab,
    conditions: &[Condition],
    action: &ActionTrialConfig,
    on_row: &(dyn Fn(usize, &ActionRow) + Sync),
    cancel: &Cancel,
) -> Result<Vec<ActionRow>, ExperimentError> {
    use rayon::prelude::*;
    conditions
        .par_iter()
        .enumerate()
        .map(|(i, c)| {
            cancel.check()?;
            let row = lab
                .run_closed_loop(c, action, cancel)
                .map_err(|e| match e {
                    ExperimentError::Cancelled => e,
                    e => ExperimentError::Trial {
                        condition: c.to_string(),
                        source: Box::new(e),
                    },
                })?;
            on_row(i, &row);
            Ok(row)
        })
        .collect()
}

/// The least-squares end-effector force F (3 values, N) with Jᵀ F = τ, for a 3 × n
/// Jacobian `jacobian` (row-major): the normal equations (J Jᵀ) F = J τ, solved by
/// nalgebra's LU. NaN when J Jᵀ is singular.
pub fn end_effector_force(jacobian: &[f64], tau: &[f64]) -> [f64; 3] {
    least_squares_force(&DMatrix::from_row_slice(3, tau.len(), jacobian), tau)
}

fn least_squares_force(j: &DMatrix<f64>, tau: &[f64]) -> [f64; 3] {
    let tau = DVector::from_column_slice(tau);
    (j * j.transpose())
        .lu()
        .solve(&(j * tau))
        .map_or([f64::NAN; 3], |f| [f[0], f[1], f[2]])
}

/// One step of a closed-loop trial's action record (for the log, the figures).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActionStep {
    /// World time after the tick, s.
    pub time_s: f64,
    /// The command a after this step, rad/s, one per estimated joint (0 before the action
    /// starts).
    pub command_rad_s: Vec<f64>,
    /// The joint torques the controller asks for after this step, N·m, one per estimated
    /// joint ([`rhi_sim::robot::RobotPhysics::requested_torques`]; 0 under position
    /// control).
    pub torques_nm: Vec<f64>,
    /// The true end-effector, world frame, m.
    pub end_effector_m: [f64; 3],
    /// The end-effector at the belief x̂ after this step (forward kinematics), m.
    pub believed_end_effector_m: [f64; 3],
    /// The belief x̂ after this step, rad.
    pub belief_rad: Vec<f64>,
    /// The true estimated joints, rad.
    pub joints_rad: Vec<f64>,
}

/// A closed-loop trial's outcome: its row and, if asked for, the per-step action record.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClosedLoopOutcome {
    /// The row.
    pub row: ActionRow,
    /// One [`ActionStep`] per tick, with `record`.
    pub record: Option<Vec<ActionStep>>,
}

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

/// A reaching trial ([`Lab::run_reaching`]).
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
        }
    }
}

impl ReachOptions {
    /// Length of the default goal offset, m: the 10 cm.
    pub const DEFAULT_OFFSET_M: f64 = 0.10;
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

fn norm_cm(p: [f64; 3], q: [f64; 3]) -> f64 {
    100.0 * ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
}

fn point(p: &nalgebra::Point3<f64>) -> [f64; 3] {
    [p.x, p.y, p.z]
}

impl Lab {
    /// Runs the trial of `condition` in a live world with the action `action` (SPEC.md
    /// "Action (active inference)"): the settle phase is the paper's (perception only, the
    /// arm held); from the stimulation's start the action commands the estimated joints'
    /// velocities after every estimator step (the other joints: 0), or, clamped, the arm is
    /// held and the requested torques are read after every tick. Disabled, the row is
    /// [`Lab::run_trial`]'s.
    ///
    /// # Errors
    /// The errors of the world, the estimator and the action's configuration
    /// ([`rhi_core::CoreError`] naming `action.*`); [`ExperimentError::Cancelled`].
    pub fn run_closed_loop(
        &self,
        c: &Condition,
        action: &ActionTrialConfig,
        cancel: &Cancel,
    ) -> Result<ActionRow, ExperimentError> {
        Ok(self.run_closed_loop_with(c, action, false, cancel)?.row)
    }

    /// [`Lab::run_closed_loop`], with the per-step action record if `record` (the
    /// command, the requested torques, the true and the believed end-effector of every
    /// tick; [`Lab::run_closed_loop_logged`] writes them to the MCAP log). The row is the
    /// same either way.
    ///
    /// # Errors
    /// Those of [`Lab::run_closed_loop`]; [`ExperimentError::Config`] naming `action.goal_px` or
    /// `action.goal_joint_rad` if the action has a goal (goals are for
    /// [`Lab::run_reaching`]).
    pub fn run_closed_loop_with(
        &self,
        c: &Condition,
        action: &ActionTrialConfig,
        record: bool,
        cancel: &Cancel,
    ) -> Result<ClosedLoopOutcome, ExperimentError> {
        self.closed_loop(c, action, record, None, cancel)
    }

    /// [`Lab::run_closed_loop_with`], writing the trial's MCAP log to `mcap` as it runs:
    /// every topic of a replayed trial's log ([`rhi_view::log::topics::ALL`], `/tf`,
    /// `/scene`, `/camera/*` at `image_rate_hz`, default 10 Hz, 0 for none) and the
    /// action's ([`rhi_view::log::topics::ACTION`]: the command and the requested torques
    /// while the action acts, the true end-effector's path every step). On an error or a
    /// cancel the log is finished (readable, every step so far) before the error returns.
    /// Returns the outcome and the log's path.
    ///
    /// # Errors
    /// Those of [`Lab::run_closed_loop_with`] and of the log.
    pub fn run_closed_loop_logged(
        &self,
        c: &Condition,
        action: &ActionTrialConfig,
        record: bool,
        mcap: &std::path::Path,
        image_rate_hz: Option<f64>,
        cancel: &Cancel,
    ) -> Result<(ClosedLoopOutcome, std::path::PathBuf), ExperimentError> {
        c.validate()?;
        // The log's scene needs the world as the trial sees it: the condition's.
        let world = self.world(self.world_config(c))?;
        let mut log = trial_log::open(mcap, c, self.config(), &world, None, image_rate_hz)?;
        drop(world);
        match self.closed_loop(c, action, record, Some(&mut log), cancel) {
            Ok(outcome) => Ok((outcome, log.finish()?)),
            Err(e) => {
                // Keep the trial's error; the log is closed (and readable) either way.
                let _ = log.finish();
                Err(e)
            }
        }
    }

    fn closed_loop(
        &self,
        c: &Condition,
        action: &ActionTrialConfig,
        record: bool,
        mut log: Option<&mut trial_log::Logger>,
        cancel: &Cancel,
    ) -> Result<ClosedLoopOutcome, ExperimentError> {
        c.validate()?;
        if action.has_goal() {
            return Err(ExperimentError::Config {
                key: if action.goal_px.is_some() {
                    "action.goal_px"
                } else {
                    "action.goal_joint_rad"
                }
                .into(),
                value: format!(
                    "{:?}",
                    action
                        .goal_px
                        .map(Vec::from)
                        .or(action.goal_joint_rad.clone())
                ),
                reason: "a goal is for reaching trials (`rhi trial --reach`, Lab::run_reaching); \
                         the rubber-hand trial's closed loop has none"
                    .into(),
            });
        }
        let config = self.config();
        let trial = &config.trial;
        let mut world = self.world(self.world_config(c))?;
        let arm = world.arm().clone();
        let fake = world.fake_arm().clone();
        let direction = fake.direction();

        let mut est_config = config.estimator_with(c.variant, &c.params)?;
        est_config.modality = c.modality;
        let mut act = Action::new(action.action_config(&arm), &est_config)?;
        let x_true0 = world.home_x();
        let x0: Vec<f64> = x_true0
            .iter()
            .map(|x| x + trial.initial_error_rad)
            .collect();
        let mut estimator = Estimator::new(est_config, self.gp().clone(), &x0)?;
        estimator.set_modality(Modality::Proprioception);

        let n_ticks = self.n_ticks();
        let mut steps = TrialSteps::new(config, c.modality, &estimator, n_ticks, x_true0);
        let stimulation_ticks = steps.stimulation_ticks();
        let mut events = Vec::new();

        let estimated = arm.estimated_indices().to_vec();
        let mut full_command = vec![0.0; arm.robot().dof()];
        let mut ee_start: Option<[f64; 3]> = None;
        let (mut peak, mut last_displacement) = (0.0_f64, 0.0);
        let (mut force_sum, mut force_n) = (0.0, 0usize);
        let mut max_command = 0.0_f64;
        let horizontal = |p: [f64; 3], q: [f64; 3]| {
            100.0 * ((p[0] - q[0]) * direction[0] + (p[1] - q[1]) * direction[1])
        };
        let mut steps_record: Option<Vec<ActionStep>> = record.then(|| Vec::with_capacity(n_ticks));
        // The log writes the last row of the estimator's record at every step.
        let mut log_record = log
            .is_some()
            .then(|| TrialRecord::with_capacity(estimator.empty_trace(n_ticks), n_ticks));
        for k in 0..n_ticks {
            cancel.check()?;
            if action.enabled && k == stimulation_ticks && action.clamped {
                world.physics_mut().set_clamped(true);
            }
            let tick = world.tick()?;
            events.extend_from_slice(&tick.truth.touch_events);
            let at = TrialFake {
                arm: &arm,
                fake: &fake,
                camera: world.camera(),
            };
            let state = steps.step(
                &mut estimator,
                k,
                tick.time_s,
                &tick.truth.estimated_joints_rad,
                &tick.sensations,
                log_record.is_some(),
                &at,
            )?;
            if let (Some(rec), Some(log)) = (log_record.as_mut(), log.as_deref_mut()) {
                rec.push(
                    state,
                    StepWorld {
                        time_s: tick.time_s,
                        x_true_rad: steps.x_true.clone(),
                        touch: tick.sensations.touch,
                        seen_touch: tick.sensations.seen_touch,
                        synchrony_s: tick.sensations.synchrony_s,
                        drift_cm: steps.drift_cm,
                        visual_drift_cm: steps.visual_drift_cm,
                    },
                );
                trial_log::step(log, &world, &tick, &tick.sensations, &fake, rec)?;
            }
            // From the tick before the stimulation's (its end is the reference) on.
            let acting = action.enabled && k + 1 >= stimulation_ticks;
            if let Some(rec) = steps_record.as_mut() {
                // The command and the torques of this step are filled in below once known.
                rec.push(ActionStep {
                    time_s: tick.time_s,
                    command_rad_s: vec![0.0; estimated.len()],
                    torques_nm: vec![0.0; estimated.len()],
                    end_effector_m: tick.truth.end_effector_m,
                    believed_end_effector_m: point(&arm.end_effector_x(state.belief())?),
                    belief_rad: state.belief().to_vec(),
                    joints_rad: tick.truth.estimated_joints_rad.clone(),
                });
            }
            let ee = tick.truth.end_effector_m;
            let path = |displacement: Option<f64>, force: Option<f64>| EndEffectorPath {
                position_m: ee,
                displacement_toward_fake_cm: displacement,
                force_toward_fake_n: force,
            };
            if !acting {
                if let Some(log) = log.as_deref_mut() {
                    log.write(ACTION_END_EFFECTOR, tick.time_s, &path(None, None))?;
                }
                continue;
            }
            // From the tick before the stimulation's: its end is the reference.
            let start = *ee_start.get_or_insert(ee);
            if k + 1 == stimulation_ticks {
                if let Some(log) = log.as_deref_mut() {
                    log.write(ACTION_END_EFFECTOR, tick.time_s, &path(Some(0.0), None))?;
                }
                continue;
            }
            last_displacement = horizontal(ee, start);
            if last_displacement.abs() > peak.abs() {
                peak = last_displacement;
            }
            let command = act.step(state)?;
            for (d, &i) in estimated.iter().enumerate() {
                full_command[i] = command[d];
                max_command = max_command.max(command[d].abs());
            }
            let physics = world.physics_mut();
            physics.set_velocity_command(&full_command)?;
            let wants_torques = action.clamped || steps_record.is_some() || log.is_some();
            let tau: Vec<f64> = if wants_torques {
                let tau_full = physics.requested_torques()?;
                estimated.iter().map(|&i| tau_full[i]).collect()
            } else {
                Vec::new()
            };
            if let Some(last) = steps_record.as_mut().and_then(|r| r.last_mut()) {
                last.command_rad_s.copy_from_slice(command);
                last.torques_nm.copy_from_slice(&tau);
            }
            let mut step_force = None;
            if action.clamped {
                // ∂p/∂x of the estimated joints, analytic (rhi-sim's kinematics).
                let (_, jac) = arm.end_effector_jacobian(&steps.x_true)?;
                let jac = DMatrix::from_iterator(3, jac.ncols(), jac.iter().copied());
                let f = least_squares_force(&jac, &tau);
                force_sum += f[0] * direction[0] + f[1] * direction[1];
                force_n += 1;
                step_force = Some(f[0] * direction[0] + f[1] * direction[1]);
            }
            if let Some(log) = log.as_deref_mut() {
                let time = tick.time_s;
                log.write(
                    ACTION_COMMAND,
                    time,
                    &ActionCommand {
                        command_rad_s: command.to_vec(),
                    },
                )?;
                log.write(ACTION_TORQUES, time, &JointTorques { torques_nm: tau })?;
                log.write(
                    ACTION_END_EFFECTOR,
                    time,
                    &path(Some(last_displacement), step_force),
                )?;
            }
        }
        let totals = steps.finish(&estimator);
        let touch = TouchLog::new(
            events,
            world.experimenter().schedule().visual_starts_s(),
            world.config().experimenter.stroke.period_s,
        );
        let row = ActionRow {
            row: totals.row(c, &touch, trial),
            action: action.enabled,
            clamped: action.enabled && action.clamped,
            true_displacement_cm: last_displacement,
            peak_true_displacement_cm: peak,
            force_toward_fake_n: if force_n > 0 {
                force_sum / force_n as f64
            } else {
                f64::NAN
            },
            max_command_rad_s: max_command,
        };
        Ok(ClosedLoopOutcome {
            row,
            record: steps_record,
        })
    }
}

impl Lab {
    /// A reaching trial (SPEC.md "Reaching"): a live world without the fake arm and
    /// without stroking, the own hand visible (own-arm vision on, the study's σ_v), the
    /// belief started `initial_error_rad` off the true joints on every estimated joint; from
    /// the first tick the goal's attractor drives the belief ([`Goal`],
    /// [`Estimator::step_driven`]) and the action (`action`'s gain and limits, the URDF's
    /// by default; `enabled` and `clamped` are not read) commands the joint velocities.
    /// "Reached": the true end-effector within `tolerance_cm` of the goal's world point.
    ///
    /// The goal: `options.goal`, else `action`'s `goal_px` / `goal_joint_rad`, else
    /// [`ReachGoal::WorldOffset`] of [`ReachOptions::DEFAULT_OFFSET_M`] along the default
    /// fake arm's direction (horizontal, toward the body's midline).
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `reach.duration_s`, `reach.tolerance_cm`,
    /// `reach.initial_error_rad` or `reach.goal` (behind the camera, non-finite), or the
    /// `action.*` key of a bad gain, limit or goal; the errors of the world and the
    /// estimator; [`ExperimentError::Cancelled`].
    pub fn run_reaching(
        &self,
        options: &ReachOptions,
        action: &ActionTrialConfig,
        cancel: &Cancel,
    ) -> Result<ReachOutcome, ExperimentError> {
        let bad = |key: &str, value: String, reason: &str| ExperimentError::Config {
            key: key.into(),
            value,
            reason: reason.into(),
        };
        if !(options.duration_s.is_finite() && options.duration_s > 0.0) {
            return Err(bad(
                "reach.duration_s",
                options.duration_s.to_string(),
                "must be finite and positive",
            ));
        }
        if !(options.tolerance_cm.is_finite() && options.tolerance_cm > 0.0) {
            return Err(bad(
                "reach.tolerance_cm",
                options.tolerance_cm.to_string(),
                "must be finite and positive",
            ));
        }
        let config = self.config();
        let initial_error = options
            .initial_error_rad
            .unwrap_or(config.trial.initial_error_rad);
        if !initial_error.is_finite() {
            return Err(bad(
                "reach.initial_error_rad",
                initial_error.to_string(),
                "must be finite",
            ));
        }
        let mut est_config = config.estimator_with(
            rhi_core::fe::VisuoTactile::Likelihood,
            &crate::params::EstimatorParams::default(),
        )?;
        est_config.own_arm_vision = true;
        est_config.modality = Modality::Both;
        action.validate(&est_config)?;

        let mut w = self.stream_config(options.seed, rhi_sim::experimenter::Synchrony::Synchronous);
        w.experimenter.stroking = false;
        // The default goal's direction is the default fake arm's; then it is taken away.
        let direction = {
            let world = self.world(w.clone())?;
            world.fake_arm().direction()
        };
        w.fake_arm.present = false;
        let mut world = self.world(w)?;
        let arm = world.arm().clone();
        let camera = world.camera().clone();
        let x_true0 = world.home_x();
        let ee0 = point(&arm.end_effector_x(&x_true0)?);

        let goal = options.goal.clone().or_else(|| {
            action
                .goal_px
                .map(ReachGoal::Pixel)
                .or_else(|| action.goal_joint_rad.clone().map(ReachGoal::Joints))
        });
        let goal = goal.unwrap_or_else(|| {
            ReachGoal::WorldOffset(direction.map(|d| d * ReachOptions::DEFAULT_OFFSET_M))
        });
        let project = |p: [f64; 3]| camera.project(&nalgebra::Point3::new(p[0], p[1], p[2]));
        let (target, goal_m, goal_px) = match &goal {
            ReachGoal::Pixel(px) => (
                GoalTarget::Image(camera.pixel_to_normalised(*px)),
                [f64::NAN; 3],
                *px,
            ),
            ReachGoal::Joints(x) => {
                let p = point(&arm.end_effector_x(x).map_err(|_| {
                    bad(
                        "reach.goal",
                        format!("{x:?}"),
                        "needs one angle per estimated joint",
                    )
                })?);
                (GoalTarget::Joints(x.clone()), p, project(p).pixel_uv)
            }
            ReachGoal::WorldOffset(offset) => {
                let p = [ee0[0] + offset[0], ee0[1] + offset[1], ee0[2] + offset[2]];
                let projection = project(p);
                if !projection.visible.is_visible() {
                    return Err(bad(
                        "reach.goal",
                        format!("{offset:?}"),
                        "the goal's world point is not in the camera image",
                    ));
                }
                (
                    GoalTarget::Image(projection.normalised),
                    p,
                    projection.pixel_uv,
                )
            }
        };
        let goal_attractor = Goal::new(target, action.goal_gain, &est_config)
            .map_err(|e| bad("reach.goal", format!("{goal:?}"), &e.to_string()))?;

        let mut act = Action::new(action.action_config(&arm), &est_config)?;
        let x0: Vec<f64> = x_true0.iter().map(|x| x + initial_error).collect();
        let mut estimator = Estimator::new(est_config, self.gp().clone(), &x0)?;
        let estimated = arm.estimated_indices().to_vec();
        let mut full_command = vec![0.0; arm.robot().dof()];
        let mut drive = vec![0.0; estimated.len()];
        let dt = config.estimator.dt_s;
        let n_ticks = (options.duration_s / dt).round().max(1.0) as usize;
        let mut record: Option<Vec<ActionStep>> =
            options.record.then(|| Vec::with_capacity(n_ticks));
        let start_distance_cm = norm_cm(ee0, goal_m);
        let (mut min_distance, mut reached_at_s) = (start_distance_cm, None);
        let (mut last_distance, mut last_ee, mut max_command) = (start_distance_cm, ee0, 0.0_f64);
        let mut last_x_true = x_true0;
        for k in 0..n_ticks {
            cancel.check()?;
            let tick = world.tick()?;
            if k == 0 {
                estimator.equilibrate_error_units(&tick.sensations)?;
            }
            goal_attractor.drive(estimator.state(), &mut drive)?;
            let state = estimator.step_driven(&tick.sensations, &drive)?;
            let command = act.step(state)?;
            for (d, &i) in estimated.iter().enumerate() {
                full_command[i] = command[d];
                max_command = max_command.max(command[d].abs());
            }
            let physics = world.physics_mut();
            physics.set_velocity_command(&full_command)?;
            let ee = tick.truth.end_effector_m;
            let distance = norm_cm(ee, goal_m);
            min_distance = min_distance.min(distance);
            if reached_at_s.is_none() && distance <= options.tolerance_cm {
                reached_at_s = Some(tick.time_s);
            }
            if let Some(rec) = record.as_mut() {
                let tau_full = physics.requested_torques()?;
                rec.push(ActionStep {
                    time_s: tick.time_s,
                    command_rad_s: command.to_vec(),
                    torques_nm: estimated.iter().map(|&i| tau_full[i]).collect(),
                    end_effector_m: ee,
                    believed_end_effector_m: point(&arm.end_effector_x(state.belief())?),
                    belief_rad: state.belief().to_vec(),
                    joints_rad: tick.truth.estimated_joints_rad.clone(),
                });
            }
            last_distance = distance;
            last_ee = ee;
            last_x_true = tick.truth.estimated_joints_rad;
        }
        let seen = project(last_ee).pixel_uv;
        Ok(ReachOutcome {
            goal_m,
            goal_px,
            start_distance_cm,
            final_distance_cm: last_distance,
            min_distance_cm: min_distance,
            reached_at_s,
            final_pixel_error_px: (seen[0] - goal_px[0]).hypot(seen[1] - goal_px[1]),
            final_belief_error_rad: crate::runner::max_abs_diff(
                estimator.state().belief(),
                &last_x_true,
            ),
            max_command_rad_s: max_command,
            record,
        })
    }
}
