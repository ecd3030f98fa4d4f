//! The `[action]` table: active inference in a trial (SPEC.md "Action (active inference)")
//! and reaching's goal.

use rhi_core::fe::{
    ActionConfig, DEFAULT_ACTION_SIGMA_VELOCITY, Goal, GoalTarget, ICUB_CONFIG_LIMIT_RAD_S,
    SecondOrderConfig,
};
use rhi_sim::robot::Arm;
use serde::{Deserialize, Serialize};

use crate::ExperimentError;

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
    /// Reaching ([`crate::Lab::run_reaching`]): a goal in the camera image, pixels `[u, v]`.
    /// `None` (the default): no image goal. At most one of `goal_px`, `goal_joint_rad`.
    pub goal_px: Option<[f64; 2]>,
    /// Reaching: a goal in joint space, one angle per estimated joint, rad. `None` (the
    /// default): no joint goal.
    pub goal_joint_rad: Option<Vec<f64>>,
    /// Reaching: the goal's gain ρ, 1/s ([`Goal`]; ρ·Δt < 1). Default 1.
    pub goal_gain: f64,
    /// The velocity limits by their source when `max_velocity_rad_s` is empty: `urdf`
    /// (the default: the URDF's, π rad/s for the UR5), `icub-configs` (±5 °/s, Oliver et
    /// al.'s shipped configurations), `icub-code-default` (±1 °/s, their code's default).
    #[serde(skip_serializing_if = "Saturation::is_urdf")]
    pub saturation: Saturation,
    /// [`ActionConfig::sigma_p`]: the action's own proprioceptive variances. `None` (the
    /// default): it reads perception's e_p.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_p: Option<Vec<f64>>,
    /// [`ActionConfig::sigma_v`]: the action's own variances of the seen hand.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_v: Option<[f64; 2]>,
    /// [`ActionConfig::sigma_velocity`] (read only with `second_order`). Default 0.2.
    #[serde(skip_serializing_if = "is_default_sigma_velocity")]
    pub sigma_velocity: f64,
    /// A second-order belief (x̂, x̂′) ([`SecondOrderConfig`], SPEC.md "The second-order
    /// belief"). `None` (the default): the first-order belief, unchanged. Read by the
    /// trials that run the action loop, reaching and the closed loop; a replayed trial (the
    /// paper's perceptual one) keeps the first-order belief.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub second_order: Option<SecondOrderConfig>,
}

fn is_default_sigma_velocity(v: &f64) -> bool {
    *v == DEFAULT_ACTION_SIGMA_VELOCITY
}

/// Velocity limits named after their source ([`ActionTrialConfig::saturation`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Saturation {
    /// The URDF's joint velocity limits (the UR5: π rad/s).
    #[default]
    Urdf,
    /// ±5 °/s: Oliver, Lanillos & Cheng's shipped configurations (`action_saturation_low
    /// = -5`, `action_saturation_high = 5` in every `*_config.ini` of ActiveInference-iCub).
    IcubConfigs,
    /// ±1 °/s: their code's default (`ConfigStructs.h`) when a configuration sets none.
    IcubCodeDefault,
}

impl Saturation {
    fn is_urdf(&self) -> bool {
        *self == Self::Urdf
    }

    /// The limit of every joint, rad/s (`None`: the URDF's, joint by joint).
    #[must_use]
    pub fn limit_rad_s(self) -> Option<f64> {
        match self {
            Self::Urdf => None,
            Self::IcubConfigs => Some(ICUB_CONFIG_LIMIT_RAD_S),
            Self::IcubCodeDefault => Some(ICUB_CONFIG_LIMIT_RAD_S / 5.0),
        }
    }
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
            saturation: Saturation::Urdf,
            sigma_p: None,
            sigma_v: None,
            sigma_velocity: DEFAULT_ACTION_SIGMA_VELOCITY,
            second_order: None,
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
        if !self.max_velocity_rad_s.is_empty() && self.saturation != Saturation::Urdf {
            return Err(ExperimentError::Config {
                key: "action.saturation".into(),
                value: format!("{:?}", self.saturation),
                reason: "give at most one of action.saturation and action.max_velocity_rad_s"
                    .into(),
            });
        }
        let config = self.core_config(max_velocity_rad_s);
        let checked = match &self.second_order {
            Some(second) => second
                .validate(estimator)
                .and_then(|()| config.validate_velocity_term(estimator)),
            None => config.validate(estimator),
        };
        checked.map_err(|e| {
            let key = match &e {
                rhi_core::CoreError::InvalidParameter { name, .. } => (*name).to_owned(),
                rhi_core::CoreError::ShapeMismatch { what, .. } => (*what).to_owned(),
                _ => "action".to_owned(),
            };
            let value = match &e {
                _ if key_is_gain(&e) => self.gain.to_string(),
                rhi_core::CoreError::InvalidParameter { value, .. } => value.to_string(),
                _ if key.ends_with("sigma_p") => format!("{:?}", self.sigma_p),
                _ => format!("{:?}", self.max_velocity_rad_s),
            };
            let key = if key.starts_with("second_order.") {
                format!("action.{key}")
            } else {
                key
            };
            ExperimentError::Config {
                key,
                value,
                reason: e.to_string(),
            }
        })
    }

    /// The core's [`ActionConfig`] of these keys with the limits `max_velocity_rad_s`.
    fn core_config(&self, max_velocity_rad_s: Vec<f64>) -> ActionConfig {
        ActionConfig {
            gain: self.gain,
            max_velocity_rad_s,
            sigma_p: self.sigma_p.clone(),
            sigma_v: self.sigma_v,
            sigma_velocity: self.sigma_velocity,
        }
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

    /// Refuses a goal: goals are for reaching trials, a rubber-hand trial's closed loop has
    /// none.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `action.goal_px` or `action.goal_joint_rad`.
    pub fn refuse_goal(&self) -> Result<(), ExperimentError> {
        if !self.has_goal() {
            return Ok(());
        }
        Err(ExperimentError::Config {
            key: if self.goal_px.is_some() {
                "action.goal_px"
            } else {
                "action.goal_joint_rad"
            }
            .into(),
            value: format!(
                "{:?}",
                self.goal_px.map(Vec::from).or(self.goal_joint_rad.clone())
            ),
            reason: "a goal is for reaching trials (`rhi trial --reach`, Lab::run_reaching); \
                     the rubber-hand trial's closed loop has none"
                .into(),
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
                .map(|&i| {
                    self.saturation
                        .limit_rad_s()
                        .unwrap_or_else(|| joints.get(i).map_or(f64::NAN, |j| j.velocity))
                })
                .collect()
        } else {
            self.max_velocity_rad_s.clone()
        };
        self.core_config(max_velocity_rad_s)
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
