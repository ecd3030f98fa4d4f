//! Active inference: an action that ascends the same negative free energy F as the
//! perceptual estimator (SPEC.md §1, "Action (active inference)").
//!
//! The action a is a joint-velocity command, one per estimated joint. Under velocity
//! control, as in Oliver, Lanillos & Cheng (IEEE TCDS 2021), the sensations change with
//! the action over one sensor tick Δt as
//!
//! ```text
//! ∂s_p/∂a = Δt·I                 (the joints integrate the commanded velocity)
//! ∂s_v/∂a = Δt·g_v'(x̂)           (the seen hand moves as the model predicts, at the belief)
//! ∂s_t/∂a = ∂o_v/∂a = ∂δ/∂a = 0  (touch events and the fake arm do not depend on a)
//! ```
//!
//! so that ȧ = κ_a·∂F/∂a = κ_a·(∂s/∂a)ᵀ·∂F/∂s = −κ_a·Δt·(e_p + g_v'(x̂)ᵀ·e_v), with the
//! error units e (whose equilibria are the precision-weighted errors (s − g)/σ = −∂F/∂s)
//! standing for the gradient, as they do in the belief update. The action is an explicit
//! Euler step a ← a + Δt·ȧ, each component clamped to ±`max_velocity_rad_s`.
//!
//! The perceptual estimator is not changed: an [`Action`] only reads the estimator's
//! [`State`], so "action off" is today's estimator by construction.

use serde::{Deserialize, Serialize};

use super::config::EstimatorConfig;
use super::estimator::State;
use super::sensations::Sensations;
use crate::CoreError;

/// The UR5's joint velocity limit (rad/s): the `velocity` of its URDF joints (π).
pub const UR5_MAX_VELOCITY_RAD_S: f64 = std::f64::consts::PI;

/// Parameters of the action. Every field has a default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActionConfig {
    /// κ_a ≥ 0: ȧ = κ_a·∂F/∂a. With the estimator's Δt the proprioceptive loop has the
    /// stiffness κ_a·Δt (rad/s² per unit of e_p). 0 leaves the command at 0.
    /// Default 2 (at the paper's Δt = 0.05 s, σ = λ = 1 the fastest-decaying gain of the
    /// linearised loop; it is unstable from about 12.9 on, see [`loop_spectral_radius`]).
    pub gain: f64,
    /// |a_d| ≤ this, rad/s, one value per estimated joint: the URDF's joint velocity
    /// limits. Default π for each of 3 joints (the UR5).
    pub max_velocity_rad_s: Vec<f64>,
    /// The action's own variance of proprioception σ_a,p, one per estimated joint (Oliver
    /// et al.'s `var_a_encoders`, 0.1, separate from perception's): the action then reads
    /// the raw error (s_p − x̂ − b)/σ_a,p instead of perception's error unit e_p. `None`
    /// (the default): it reads e_p.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_p: Option<Vec<f64>>,
    /// The action's own variance of the seen hand σ_a,v, normalised image units (their
    /// `var_a_3d` / `var_a_vision`): the action reads (s_v − g_v)/σ_a,v instead of e_v.
    /// `None` (the default): it reads e_v.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_v: Option<[f64; 2]>,
    /// σ_a,ṡ: the action's variance of the sensed joint velocity, read only with a
    /// second-order belief ([`Action::step_observed`] with a [`VelocityTerm`]). Default 0.2.
    pub sigma_velocity: f64,
}

/// The action's default σ_a,ṡ.
pub const DEFAULT_ACTION_SIGMA_VELOCITY: f64 = 0.2;

impl Default for ActionConfig {
    fn default() -> Self {
        Self {
            gain: 2.0,
            max_velocity_rad_s: vec![UR5_MAX_VELOCITY_RAD_S; 3],
            sigma_p: None,
            sigma_v: None,
            sigma_velocity: DEFAULT_ACTION_SIGMA_VELOCITY,
        }
    }
}

/// What the action reads besides the estimator's state ([`Action::step_observed`]).
#[derive(Debug, Clone, Copy)]
pub struct ActionSenses<'a> {
    /// This tick's sensations (the raw errors of [`ActionConfig::sigma_p`] and
    /// [`ActionConfig::sigma_v`]).
    pub sensations: &'a Sensations,
    /// Whether proprioception is active this step (the estimator's modality).
    pub proprioception: bool,
    /// Whether the own hand's vision is active this step (own-arm vision on, a modality
    /// with vision).
    pub own_vision: bool,
    /// With a second-order belief: its velocity and the sensed one.
    pub velocity: Option<VelocityTerm<'a>>,
}

/// The velocity term of the action under a second-order belief: ∂ṡ_p/∂a = I (velocity
/// control), so ȧ gains −κ_a·(ṡ_p − x̂′)/σ_a,ṡ.
#[derive(Debug, Clone, Copy)]
pub struct VelocityTerm<'a> {
    /// ṡ_p, the joints' sensed velocity, rad/s.
    pub sensed_rad_s: &'a [f64],
    /// x̂′, the belief's velocity, rad/s.
    pub belief_rad_s: &'a [f64],
}

impl ActionConfig {
    /// Checks the configuration against the estimator it acts with.
    ///
    /// # Errors
    /// - [`CoreError::InvalidParameter`] naming `action.gain` (negative or non-finite, or a
    ///   positive gain at which the linearised action–perception loop is unstable at the
    ///   estimator's Δt: [`loop_spectral_radius`] ≥ 1 for some joint; a gain of 0 is inert,
    ///   the command stays 0) or
    ///   `action.max_velocity_rad_s` (a non-positive or non-finite limit);
    /// - [`CoreError::ShapeMismatch`] naming `action.max_velocity_rad_s` if it does not
    ///   have one value per estimated joint;
    /// - the errors of [`EstimatorConfig::validate`].
    pub fn validate(&self, estimator: &EstimatorConfig) -> Result<(), CoreError> {
        estimator.validate()?;
        if !(self.gain.is_finite() && self.gain >= 0.0) {
            return Err(CoreError::InvalidParameter {
                name: "action.gain",
                value: self.gain,
                reason: "must be finite and non-negative",
            });
        }
        let n = estimator.n_joints;
        if self.max_velocity_rad_s.len() != n {
            return Err(CoreError::ShapeMismatch {
                what: "action.max_velocity_rad_s",
                expected: n.to_string(),
                got: self.max_velocity_rad_s.len().to_string(),
            });
        }
        if let Some(&bad) = self
            .max_velocity_rad_s
            .iter()
            .find(|v| !(v.is_finite() && **v > 0.0))
        {
            return Err(CoreError::InvalidParameter {
                name: "action.max_velocity_rad_s",
                value: bad,
                reason: "every limit must be finite and positive",
            });
        }
        if let Some(sigma) = &self.sigma_p
            && sigma.len() != n
        {
            return Err(CoreError::ShapeMismatch {
                what: "action.sigma_p",
                expected: n.to_string(),
                got: sigma.len().to_string(),
            });
        }
        let sigmas = self
            .sigma_p
            .iter()
            .flatten()
            .map(|&v| ("action.sigma_p", v));
        let sigmas = sigmas
            .chain(
                self.sigma_v
                    .iter()
                    .flatten()
                    .map(|&v| ("action.sigma_v", v)),
            )
            .chain(std::iter::once((
                "action.sigma_velocity",
                self.sigma_velocity,
            )));
        for (name, value) in sigmas {
            if !(value.is_finite() && value > 0.0) {
                return Err(CoreError::InvalidParameter {
                    name,
                    value,
                    reason: "every variance must be finite and positive",
                });
            }
        }
        // With κ_a = 0 the command stays at 0 (a ← a: eigenvalue 1 of the loop, a neutral
        // mode, not an instability) and the joints do not move: the loop is the estimator's
        // own, already checked.
        let acting = self.gain > 0.0;
        for d in (0..n).filter(|_| acting) {
            let sigma_a = self.sigma_p.as_ref().and_then(|s| s.get(d).copied());
            let rho = spectral_radius(self.gain, sigma_a, estimator, d)?;
            if rho >= 1.0 {
                return Err(CoreError::InvalidParameter {
                    name: "action.gain",
                    value: self.gain,
                    reason: "makes the linearised action-perception loop unstable at the \
                             estimator's dt (spectral radius of one tick >= 1, SPEC.md \
                             \"Action (active inference)\")",
                });
            }
        }
        Ok(())
    }

    /// Checks the velocity term of a second-order belief: with ṡ_p = a (velocity control)
    /// the term moves a toward x̂′ by Δt·κ_a/σ_a,ṡ of the gap per step, which must be at
    /// most 1 (beyond, the command overshoots x̂′ every step).
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming `action.sigma_velocity`; those of
    /// [`ActionConfig::validate`].
    pub fn validate_velocity_term(&self, estimator: &EstimatorConfig) -> Result<(), CoreError> {
        self.validate(estimator)?;
        if estimator.dt_s * self.gain / self.sigma_velocity > 1.0 {
            return Err(CoreError::InvalidParameter {
                name: "action.sigma_velocity",
                value: self.sigma_velocity,
                reason: "dt·gain/sigma_velocity must be at most 1 under a second-order \
                         belief (the command would overshoot the belief's velocity every \
                         step)",
            });
        }
        Ok(())
    }
}

/// The spectral radius of one sensor tick of the linearised closed loop of joint `d`:
/// the estimator's Euler step (proprioception only, the slow level if configured), then
/// the action's step a ← a − Δt·κ_a·Δt·e_p, then the joint's q ← q + Δt·a (ideal velocity
/// control). The loop is stable when it is below 1.
///
/// The state is (q − μ_x, a, x̂ − μ_x, e_x, e_p, b): differences from the prior, since
/// moving q, x̂ and μ_x together is an equilibrium (a neutral mode with eigenvalue 1 that
/// is not an instability). SPEC.md, "Action (active inference)", writes the matrix out.
///
/// # Errors
/// [`CoreError::ShapeMismatch`] if `d` is not an estimated joint; [`CoreError::Optimisation`]
/// if the eigenvalue solver fails (it does not for finite inputs).
pub fn loop_spectral_radius(
    gain: f64,
    estimator: &EstimatorConfig,
    d: usize,
) -> Result<f64, CoreError> {
    spectral_radius(gain, None, estimator, d)
}

/// [`loop_spectral_radius`] of an action that reads its own raw proprioceptive error
/// (s_p − x̂ − b)/σ_a ([`ActionConfig::sigma_p`]) instead of e_p.
///
/// # Errors
/// As [`loop_spectral_radius`].
pub fn loop_spectral_radius_own_precision(
    gain: f64,
    sigma_a: f64,
    estimator: &EstimatorConfig,
    d: usize,
) -> Result<f64, CoreError> {
    spectral_radius(gain, Some(sigma_a), estimator, d)
}

fn spectral_radius(
    gain: f64,
    sigma_a: Option<f64>,
    estimator: &EstimatorConfig,
    d: usize,
) -> Result<f64, CoreError> {
    if d >= estimator.n_joints || d >= estimator.sigma_x.len() || d >= estimator.sigma_p.len() {
        return Err(CoreError::ShapeMismatch {
            what: "joint index of the action's loop",
            expected: format!("< {}", estimator.n_joints),
            got: d.to_string(),
        });
    }
    let matrix = loop_matrix(gain, sigma_a, estimator, d);
    let m = faer::Mat::<f64>::from_fn(LOOP_DIM, LOOP_DIM, |i, j| matrix[i][j]);
    let eigenvalues = m.eigenvalues().map_err(|e| CoreError::Optimisation {
        message: format!("eigenvalues of the action's loop: {e:?}"),
    })?;
    Ok(eigenvalues
        .iter()
        .map(|z| z.re.hypot(z.im))
        .fold(0.0, f64::max))
}

const LOOP_DIM: usize = 6;

/// The one-tick matrix of [`loop_spectral_radius`], state (u, a, w, e_x, e_p, b) with
/// u = q − μ_x and w = x̂ − μ_x.
fn loop_matrix(
    gain: f64,
    sigma_a: Option<f64>,
    estimator: &EstimatorConfig,
    d: usize,
) -> [[f64; LOOP_DIM]; LOOP_DIM] {
    let dt = estimator.dt_s;
    let (sx, sp, lambda) = (estimator.sigma_x[d], estimator.sigma_p[d], estimator.lambda);
    let (u, a, w, ex, ep, b) = (0, 1, 2, 3, 4, 5);
    let mut est = identity();
    // μ̇ = λ e_x moves u = q − μ and w = x̂ − μ.
    est[u][ex] -= dt * lambda;
    // ẇ = −e_x + e_p − λ e_x.
    est[w][ex] -= dt * (1.0 + lambda);
    est[w][ep] += dt;
    // ė_x = x̂ − μ − σ_x e_x = w − σ_x e_x.
    est[ex][w] += dt;
    est[ex][ex] -= dt * sx;
    // ė_p = s_p − x̂ − b − σ_p e_p = u − w − b − σ_p e_p (s_p = q; noise is an input).
    est[ep][u] += dt;
    est[ep][w] -= dt;
    est[ep][ep] -= dt * sp;
    match &estimator.slow {
        Some(slow) => {
            est[ep][b] -= dt;
            // ḃ = κ (e_p − b/σ_b).
            est[b][ep] += dt * slow.kappa;
            est[b][b] -= dt * slow.kappa / slow.sigma_b;
        }
        // Without a slow level b stays 0: a decoupled, decaying coordinate.
        None => est[b][b] = 0.0,
    }
    let mut act = identity();
    match sigma_a {
        // The action reads the new e_p: a ← a − Δt·κ_a·Δt·e_p.
        None => act[a][ep] = -dt * gain * dt,
        // Its own raw error (s_p − x̂ − b)/σ_a = (u − w − b)/σ_a at the new w and b.
        Some(sigma) => {
            let c = dt * gain * dt / sigma;
            act[a][u] = -c;
            act[a][w] = c;
            act[a][b] = c;
        }
    }
    // The joint integrates the new command over the tick: u ← u + Δt·a.
    let mut arm = identity();
    arm[u][a] = dt;
    multiply(&arm, &multiply(&act, &est))
}

fn identity() -> [[f64; LOOP_DIM]; LOOP_DIM] {
    std::array::from_fn(|i| std::array::from_fn(|j| if i == j { 1.0 } else { 0.0 }))
}

fn multiply(
    x: &[[f64; LOOP_DIM]; LOOP_DIM],
    y: &[[f64; LOOP_DIM]; LOOP_DIM],
) -> [[f64; LOOP_DIM]; LOOP_DIM] {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..LOOP_DIM).map(|k| x[i][k] * y[k][j]).sum()))
}

/// The action of active inference: a joint-velocity command per estimated joint that
/// ascends the estimator's negative free energy (module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Action {
    config: ActionConfig,
    dt_s: f64,
    n: usize,
    command: Vec<f64>,
    rate: Vec<f64>,
}

impl Action {
    /// An action at rest (a = 0) for an estimator with this configuration.
    ///
    /// # Errors
    /// The errors of [`ActionConfig::validate`].
    pub fn new(config: ActionConfig, estimator: &EstimatorConfig) -> Result<Self, CoreError> {
        config.validate(estimator)?;
        let n = estimator.n_joints;
        Ok(Self {
            config,
            dt_s: estimator.dt_s,
            n,
            command: vec![0.0; n],
            rate: vec![0.0; n],
        })
    }

    /// The configuration (validated).
    #[must_use]
    pub fn config(&self) -> &ActionConfig {
        &self.config
    }

    /// The current command a, rad/s, one per estimated joint.
    #[must_use]
    pub fn command(&self) -> &[f64] {
        &self.command
    }

    /// ȧ of the last [`Action::step`] (before clamping), one per estimated joint.
    #[must_use]
    pub fn rate(&self) -> &[f64] {
        &self.rate
    }

    /// Sets the command back to 0 (e.g. for the next trial).
    pub fn reset(&mut self) {
        self.command.fill(0.0);
        self.rate.fill(0.0);
    }

    /// ȧ = κ_a·(∂s/∂a)ᵀ·∂F/∂s = −κ_a·Δt·(e_p + g_v'(x̂)ᵀ e_v) at `state`, into `out`
    /// (n values). e_v is 0 while own-arm vision is off, e_p while proprioception is off.
    ///
    /// # Errors
    /// [`CoreError::ShapeMismatch`] if `state` or `out` is not of this action's n joints.
    pub fn rate_at(&self, state: &State, out: &mut [f64]) -> Result<(), CoreError> {
        self.rate_observed(state, None, out)
    }

    /// ȧ at `state` with what the action reads besides it (`senses`): with
    /// [`ActionConfig::sigma_p`] the proprioceptive term is (s_p − x̂ − b)/σ_a,p, with
    /// [`ActionConfig::sigma_v`] the visual one g_v'ᵀ(s_v − g_v)/σ_a,v (0 while own-arm
    /// vision is off or the hand unseen), each in place of the error unit; with a
    /// [`VelocityTerm`] ȧ gains −κ_a·(ṡ_p − x̂′)/σ_a,ṡ. Without `senses` it is
    /// [`Action::rate_at`].
    ///
    /// # Errors
    /// As [`Action::rate_at`]; [`CoreError::ShapeMismatch`] naming `action senses` if the
    /// configuration has its own variances and `senses` is `None`, or naming the
    /// sensations' or the velocity term's slices if they are not of n joints.
    pub fn rate_observed(
        &self,
        state: &State,
        senses: Option<&ActionSenses<'_>>,
        out: &mut [f64],
    ) -> Result<(), CoreError> {
        let n = self.n;
        let own = self.config.sigma_p.is_some() || self.config.sigma_v.is_some();
        if own && senses.is_none() {
            return Err(CoreError::ShapeMismatch {
                what: "action senses",
                expected: "the sensations (the action has its own variances)".into(),
                got: "none".into(),
            });
        }
        if let Some(senses) = senses {
            // Fixed-size, on the closed loop's every tick: no allocation.
            let velocity = senses
                .velocity
                .map(|v| (v.sensed_rad_s.len(), v.belief_rad_s.len()));
            let lengths = [
                (
                    "sensations.joints_rad",
                    Some(senses.sensations.joints_rad.len()),
                ),
                ("velocity.sensed_rad_s", velocity.map(|v| v.0)),
                ("velocity.belief_rad_s", velocity.map(|v| v.1)),
            ];
            for (what, got) in lengths {
                if let Some(got) = got.filter(|&g| g != n) {
                    return Err(CoreError::ShapeMismatch {
                        what,
                        expected: n.to_string(),
                        got: got.to_string(),
                    });
                }
            }
        }
        for (what, got) in [
            ("state.e_p", state.e_p().len()),
            ("action rate", out.len()),
            ("state.g_v_jacobian / 2", state.g_v_jacobian().len() / 2),
        ] {
            if got != n {
                return Err(CoreError::ShapeMismatch {
                    what,
                    expected: n.to_string(),
                    got: got.to_string(),
                });
            }
        }
        let (e_p, e_v, jac) = (state.e_p(), state.e_v(), state.g_v_jacobian());
        // The visual error the action reads: e_v, or its own (s_v − g_v)/σ_a,v.
        let visual_error: [f64; 2] = match (self.config.sigma_v, senses) {
            (Some(sigma), Some(senses)) => match senses.sensations.own_hand {
                Some(s_v) if senses.own_vision => {
                    std::array::from_fn(|o| (s_v[o] - state.g_v()[o]) / sigma[o])
                }
                _ => [0.0; 2],
            },
            _ => *e_v,
        };
        let scale = -self.config.gain * self.dt_s;
        for (d, out_d) in out.iter_mut().enumerate() {
            let visual: f64 = (0..2).map(|o| jac[o * n + d] * visual_error[o]).sum();
            let proprio = match (&self.config.sigma_p, senses) {
                (Some(sigma), Some(senses)) if senses.proprioception => {
                    (senses.sensations.joints_rad[d]
                        - state.belief()[d]
                        - state.proprioceptive_offset()[d])
                        / sigma[d]
                }
                (Some(_), _) => 0.0,
                (None, _) => e_p[d],
            };
            *out_d = scale * (proprio + visual);
            if let Some(v) = senses.and_then(|s| s.velocity) {
                *out_d -= self.config.gain * (v.sensed_rad_s[d] - v.belief_rad_s[d])
                    / self.config.sigma_velocity;
            }
        }
        Ok(())
    }

    /// One Euler step a ← clamp(a + Δt·ȧ, ±max_velocity) with ȧ at `state` (the
    /// estimator's state after its step); returns the new command.
    ///
    /// # Errors
    /// As [`Action::rate_at`]; [`CoreError::Diverged`] (term `action`) if the command
    /// became non-finite. The command is unchanged on error.
    pub fn step(&mut self, state: &State) -> Result<&[f64], CoreError> {
        self.step_observed(state, None)
    }

    /// [`Action::step`] with ȧ from [`Action::rate_observed`].
    ///
    /// # Errors
    /// As [`Action::rate_observed`]; [`CoreError::Diverged`] (term `action`) if the
    /// command became non-finite. The command is unchanged on error.
    pub fn step_observed(
        &mut self,
        state: &State,
        senses: Option<&ActionSenses<'_>>,
    ) -> Result<&[f64], CoreError> {
        let mut rate = std::mem::take(&mut self.rate);
        let result = self.rate_observed(state, senses, &mut rate);
        self.rate = rate;
        result?;
        if self.rate.iter().any(|v| !v.is_finite()) {
            return Err(CoreError::Diverged {
                step: state.steps(),
                term: "action",
            });
        }
        for d in 0..self.n {
            let limit = self.config.max_velocity_rad_s[d];
            self.command[d] = (self.command[d] + self.dt_s * self.rate[d]).clamp(-limit, limit);
        }
        Ok(&self.command)
    }
}
