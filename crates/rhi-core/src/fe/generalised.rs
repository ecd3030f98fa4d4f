//! A second-order belief for reaching: generalised coordinates (x̂, x̂′), the belief over
//! the estimated joints' angles and their velocities (SPEC.md "Reaching", "The
//! second-order belief"), as in Oliver, Lanillos & Cheng (IEEE TCDS 2021; their code
//! `ActiveInference-iCub`, `FreeEnergyOptimization::updateInternalState`, with the
//! belief's velocity `mu'` and the goal's attractor as the derivative term `dd_attractor`).
//!
//! ```text
//! dx̂/dt  = x̂′ + (the estimator's rate of SPEC.md §1, without the static prior's −e_x
//!                unless `static_prior`)
//! dx̂′/dt = (f(x̂) − x̂′)/σ_f + (ṡ_p − x̂′)/σ_ṡ          |x̂′| ≤ max_rate_rad_s
//! ```
//!
//! f is the goal's attractor ([`crate::fe::Goal::drive`]; 0 without a goal: the belief's
//! velocity then relaxes to the sensed one), ṡ_p the joints' sensed velocity. The first
//! line is `Estimator::step_driven` with the drive x̂′ (+ e_x, which cancels the static
//! prior's pull: their reaching runs without a prior term, `on_prior = 0`); the second is
//! [`VelocityBelief::update`], an explicit Euler step at the same (current) state. The
//! action reads x̂′ through its velocity term ([`crate::fe::Action::step_observed`]).
//!
//! Their code also adds −(x̂′ − f)/σ_a to dx̂/dt (`d_attractor`, ∂f/∂x̂ taken as −I); with
//! their σ_a = 1 and ρ = 1 it makes dx̂/dt = f + … again, the first-order belief. It is
//! left out: the belief moves at its velocity, and the arm, following x̂′, moves with it
//! (SPEC.md "The second-order belief").

use serde::{Deserialize, Serialize};

use super::config::EstimatorConfig;
use super::estimator::State;
use crate::CoreError;

/// ±5 °/s in rad/s: Oliver et al.'s saturation of the belief's velocity (`mu1p_saturation`
/// … in every shipped `*_config.ini`) and of the action (`action_saturation`).
pub const ICUB_CONFIG_LIMIT_RAD_S: f64 = 5.0 * std::f64::consts::PI / 180.0;

/// Parameters of the second-order belief. Every field has a default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SecondOrderConfig {
    /// σ_f > 0: variance of the belief velocity's prior dynamics x̂′ = f(x̂) (their
    /// `var_dd_attractor`, 0.1 in the 2D and left-arm configurations). Default 0.1.
    pub sigma_dynamics: f64,
    /// σ_ṡ > 0: variance of the sensed joint velocity in dx̂′/dt. Default 0.2.
    pub sigma_velocity: f64,
    /// |x̂′_d| ≤ this, rad/s. Default ±5 °/s ([`ICUB_CONFIG_LIMIT_RAD_S`]).
    pub max_rate_rad_s: f64,
    /// Keep the static prior's pull −e_x on x̂ (the paper's prior level). Default false:
    /// the dynamical prior x̂′ → f replaces it, as in their reaching (`on_prior = 0`).
    pub static_prior: bool,
}

impl Default for SecondOrderConfig {
    fn default() -> Self {
        Self {
            sigma_dynamics: 0.1,
            sigma_velocity: 0.2,
            max_rate_rad_s: ICUB_CONFIG_LIMIT_RAD_S,
            static_prior: false,
        }
    }
}

impl SecondOrderConfig {
    /// Checks the configuration against the estimator's Δt.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming `second_order.sigma_dynamics`,
    /// `second_order.sigma_velocity` (not finite and positive; or together
    /// Δt·(1/σ_f + 1/σ_ṡ) > 1, where x̂′'s explicit step would overshoot: linearised it
    /// keeps 1 − Δt·(1/σ_f + 1/σ_ṡ) of its distance to its target per step) or
    /// `second_order.max_rate_rad_s` (not finite and positive); the errors of
    /// [`EstimatorConfig::validate`].
    pub fn validate(&self, estimator: &EstimatorConfig) -> Result<(), CoreError> {
        estimator.validate()?;
        for (name, value) in [
            ("second_order.sigma_dynamics", self.sigma_dynamics),
            ("second_order.sigma_velocity", self.sigma_velocity),
            ("second_order.max_rate_rad_s", self.max_rate_rad_s),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(CoreError::InvalidParameter {
                    name,
                    value,
                    reason: "must be finite and positive",
                });
            }
        }
        let decay = estimator.dt_s * (1.0 / self.sigma_dynamics + 1.0 / self.sigma_velocity);
        if decay > 1.0 {
            return Err(CoreError::InvalidParameter {
                name: "second_order.sigma_dynamics",
                value: self.sigma_dynamics,
                reason: "with second_order.sigma_velocity, dt·(1/sigma_dynamics + \
                         1/sigma_velocity) must be at most 1 (the belief's velocity would \
                         overshoot its target every step)",
            });
        }
        Ok(())
    }
}

/// The belief's velocity x̂′ (module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct VelocityBelief {
    config: SecondOrderConfig,
    dt_s: f64,
    rate: Vec<f64>,
    drive: Vec<f64>,
}

impl VelocityBelief {
    /// x̂′ = 0 for an estimator with this configuration.
    ///
    /// # Errors
    /// The errors of [`SecondOrderConfig::validate`].
    pub fn new(config: SecondOrderConfig, estimator: &EstimatorConfig) -> Result<Self, CoreError> {
        config.validate(estimator)?;
        let n = estimator.n_joints;
        Ok(Self {
            config,
            dt_s: estimator.dt_s,
            rate: vec![0.0; n],
            drive: vec![0.0; n],
        })
    }

    /// The configuration (validated).
    #[must_use]
    pub fn config(&self) -> &SecondOrderConfig {
        &self.config
    }

    /// x̂′, rad/s, one per estimated joint.
    #[must_use]
    pub fn rate(&self) -> &[f64] {
        &self.rate
    }

    /// The drive of the belief's step at `state`: x̂′, plus e_x without the static prior
    /// (the estimator's rate has −e_x). For [`crate::fe::Estimator::step_driven`].
    ///
    /// # Errors
    /// [`CoreError::ShapeMismatch`] if `state` is not of this belief's n joints.
    pub fn drive(&mut self, state: &State) -> Result<&[f64], CoreError> {
        let n = self.rate.len();
        check_len("state.e_x", n, state.e_x().len())?;
        for d in 0..n {
            self.drive[d] = if self.config.static_prior {
                self.rate[d]
            } else {
                self.rate[d] + state.e_x()[d]
            };
        }
        Ok(&self.drive)
    }

    /// One explicit Euler step x̂′ ← clamp(x̂′ + Δt·((f − x̂′)/σ_f + (ṡ_p − x̂′)/σ_ṡ)) with the
    /// goal's attractor `attractor` (f; zeros without a goal) and the sensed joint velocity
    /// `sensed_rad_s` (ṡ_p), both at the state the belief's step started from.
    ///
    /// # Errors
    /// [`CoreError::ShapeMismatch`] naming `attractor` or `sensed velocity` for a wrong
    /// length; [`CoreError::NonFinite`] naming them for a non-finite value. x̂′ is unchanged
    /// on error.
    pub fn update(&mut self, attractor: &[f64], sensed_rad_s: &[f64]) -> Result<(), CoreError> {
        let n = self.rate.len();
        for (what, values) in [("attractor", attractor), ("sensed velocity", sensed_rad_s)] {
            check_len(what, n, values.len())?;
            if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(CoreError::NonFinite { what, index, value });
            }
        }
        let (sf, ss, limit) = (
            self.config.sigma_dynamics,
            self.config.sigma_velocity,
            self.config.max_rate_rad_s,
        );
        for d in 0..n {
            let v = self.rate[d];
            let rate = (attractor[d] - v) / sf + (sensed_rad_s[d] - v) / ss;
            self.rate[d] = (v + self.dt_s * rate).clamp(-limit, limit);
        }
        Ok(())
    }

    /// x̂′ back to 0.
    pub fn reset(&mut self) {
        self.rate.fill(0.0);
    }
}

fn check_len(what: &'static str, n: usize, got: usize) -> Result<(), CoreError> {
    if got == n {
        Ok(())
    } else {
        Err(CoreError::ShapeMismatch {
            what,
            expected: n.to_string(),
            got: got.to_string(),
        })
    }
}
