//! Reaching: a goal that enters the belief's dynamics as an attractor (SPEC.md
//! "Reaching"), as in Oliver, Lanillos & Cheng (IEEE TCDS 2021; their code
//! `ActiveInference-iCub`, `src/activeInference2D/Attractor.cpp`,
//! `calc_attractor_visual_vector` and `calc_attractor_visual_f1`):
//!
//! ```text
//! image goal  o*:  f(x̂) = ρ · g_v'(x̂)⁺ · (o* − g_v(x̂))     (g_v'⁺: the pseudo-inverse)
//! joint goal  x*:  f(x̂) = ρ · (x* − x̂)
//! ```
//!
//! The estimator adds f to the belief's rate ([`crate::fe::Estimator::step_driven`]); the
//! belief moves toward the goal, the proprioceptive error e_p = s_p − x̂ − b follows, and
//! the [`crate::fe::Action`] (which reads e_p and e_v) moves the arm after the belief.

use super::config::EstimatorConfig;
use super::estimator::State;
use crate::CoreError;

/// Where the goal is.
#[derive(Debug, Clone, PartialEq)]
pub enum GoalTarget {
    /// A point of the image, in the forward model's units (the project's g_v: normalised
    /// image units, pixels / image width).
    Image([f64; 2]),
    /// Joint angles of the estimated joints, rad.
    Joints(Vec<f64>),
}

/// A reaching goal: the attractor f(x̂) of the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct Goal {
    target: GoalTarget,
    gain: f64,
}

impl Goal {
    /// A goal at `target` with gain ρ = `gain_per_s` (1/s) for an estimator with this
    /// configuration.
    ///
    /// # Errors
    /// - [`CoreError::InvalidParameter`] naming `goal.gain` if it is negative, not finite,
    ///   or ρ·Δt ≥ 1 (the belief's Euler step would overshoot the goal: linearised,
    ///   x̂ − x* shrinks by 1 − ρ·Δt per step along the attractor);
    /// - [`CoreError::ShapeMismatch`] naming `goal.joints` if a joint goal does not have one
    ///   angle per estimated joint; [`CoreError::NonFinite`] naming `goal.image` or
    ///   `goal.joints` for a non-finite coordinate;
    /// - the errors of [`EstimatorConfig::validate`].
    pub fn new(
        target: GoalTarget,
        gain_per_s: f64,
        estimator: &EstimatorConfig,
    ) -> Result<Self, CoreError> {
        estimator.validate()?;
        if !(gain_per_s.is_finite() && gain_per_s >= 0.0) {
            return Err(CoreError::InvalidParameter {
                name: "goal.gain",
                value: gain_per_s,
                reason: "must be finite and non-negative",
            });
        }
        if gain_per_s * estimator.dt_s >= 1.0 {
            return Err(CoreError::InvalidParameter {
                name: "goal.gain",
                value: gain_per_s,
                reason: "gain·dt must be below 1 (the belief would overshoot the goal)",
            });
        }
        let (what, values): (&'static str, &[f64]) = match &target {
            GoalTarget::Image(o) => ("goal.image", o),
            GoalTarget::Joints(x) => {
                if x.len() != estimator.n_joints {
                    return Err(CoreError::ShapeMismatch {
                        what: "goal.joints",
                        expected: estimator.n_joints.to_string(),
                        got: x.len().to_string(),
                    });
                }
                ("goal.joints", x)
            }
        };
        if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(CoreError::NonFinite { what, index, value });
        }
        Ok(Self {
            target,
            gain: gain_per_s,
        })
    }

    /// The target.
    #[must_use]
    pub fn target(&self) -> &GoalTarget {
        &self.target
    }

    /// ρ, 1/s.
    #[must_use]
    pub fn gain(&self) -> f64 {
        self.gain
    }

    /// f(x̂) at `state` into `out` (n values, rad/s).
    ///
    /// # Errors
    /// [`CoreError::ShapeMismatch`] if `out` or the state is not of the goal's n joints.
    pub fn drive(&self, state: &State, out: &mut [f64]) -> Result<(), CoreError> {
        let n = state.belief().len();
        if out.len() != n || state.g_v_jacobian().len() != 2 * n {
            return Err(CoreError::ShapeMismatch {
                what: "goal drive",
                expected: n.to_string(),
                got: out.len().to_string(),
            });
        }
        match &self.target {
            GoalTarget::Joints(x) => {
                if x.len() != n {
                    return Err(CoreError::ShapeMismatch {
                        what: "goal.joints",
                        expected: n.to_string(),
                        got: x.len().to_string(),
                    });
                }
                for (d, o) in out.iter_mut().enumerate() {
                    *o = self.gain * (x[d] - state.belief()[d]);
                }
            }
            GoalTarget::Image(target) => {
                let g = state.g_v();
                let error = faer::Mat::<f64>::from_fn(2, 1, |o, _| self.gain * (target[o] - g[o]));
                let jac = state.g_v_jacobian();
                let j = faer::Mat::<f64>::from_fn(2, n, |o, d| jac[o * n + d]);
                let step = pseudo_inverse(&j) * &error;
                for (d, o) in out.iter_mut().enumerate() {
                    *o = step[(d, 0)];
                }
            }
        }
        Ok(())
    }
}

/// The Moore–Penrose pseudo-inverse of `j` (rows × cols): faer's, from its thin SVD
/// (their code uses Eigen's JacobiSVD with singular values ≤ 1e-4 dropped; faer drops
/// those below its own relative tolerance; g_v' of the UR5's reaching poses is far from
/// singular). Zero if the SVD fails (it does not for finite input).
fn pseudo_inverse(j: &faer::Mat<f64>) -> faer::Mat<f64> {
    j.thin_svd().map_or_else(
        |_| faer::Mat::zeros(j.ncols(), j.nrows()),
        |svd| svd.pseudoinverse(),
    )
}
