//! Checking an estimator's configuration: every value's range, each error unit's own
//! Euler step, and then the loops they form ([`super::stability`]). Apart from the
//! configuration's type so that the stability test, which reads the configuration, is not
//! reached from it.

use super::config::EstimatorConfig;
use crate::CoreError;

impl EstimatorConfig {
    /// Checks every parameter.
    ///
    /// # Errors
    /// - [`CoreError::InvalidParameter`]: a non-positive or non-finite Δt or variance, a
    ///   negative or non-finite λ, a1, b1, a2, b2, or `n_joints` = 0;
    /// - [`CoreError::ShapeMismatch`]: `sigma_x` or `sigma_p` not of length `n_joints`;
    /// - [`CoreError::UnstableStep`]: dt·σ ≥ 2 for any error unit's variance (the explicit
    ///   Euler step of ė = … − σ·e multiplies e by 1 − dt·σ, which must lie in (−1, 1));
    /// - with a slow level: [`CoreError::InvalidParameter`] naming `slow.kappa` (negative or
    ///   non-finite, or dt·κ/σ_b ≥ 2, where the Euler step of ḃ = −κ·b/σ_b is unstable) or
    ///   `slow.sigma_b` (non-positive or non-finite);
    /// - with the rubber hand's latent: [`CoreError::InvalidParameter`] naming
    ///   `rubber_hand.sigma_r` or `rubber_hand.sigma_o` (non-positive or non-finite), or
    ///   [`CoreError::UnstableStep`] naming it (dt·σ ≥ 2: its error unit's Euler step);
    /// - [`CoreError::UnstableDynamics`]: the Euler map of one of the estimator's linear
    ///   loops has a spectral radius ≥ 1 ([`LinearLoop`](super::LinearLoop): the belief,
    ///   prior and error units of a joint with or without proprioception, with the slow
    ///   level if on; the rubber hand's latent seen or not), e.g. λ ≥ σ_x/Δt − 1 without
    ///   proprioception (19 at the paper's Δt = 0.05 s, σ_x = 1). The error names the key
    ///   that alone makes the loop stable (`lambda`, then `slow.kappa`, a variance, `dt_s`)
    ///   and its bound.
    pub fn validate(&self) -> Result<(), CoreError> {
        positive("dt_s", self.dt_s)?;
        if self.n_joints == 0 {
            return Err(CoreError::InvalidParameter {
                name: "n_joints",
                value: 0.0,
                reason: "at least one joint must be estimated",
            });
        }
        for (name, values) in [("sigma_x", &self.sigma_x), ("sigma_p", &self.sigma_p)] {
            if values.len() != self.n_joints {
                return Err(CoreError::ShapeMismatch {
                    what: name,
                    expected: self.n_joints.to_string(),
                    got: values.len().to_string(),
                });
            }
        }
        let variances: [(&'static str, &[f64]); 4] = [
            ("sigma_x", &self.sigma_x),
            ("sigma_p", &self.sigma_p),
            ("sigma_v", &self.sigma_v),
            ("sigma_vt", &self.sigma_vt),
        ];
        for (name, values) in variances {
            for &sigma in values {
                positive(name, sigma)?;
                if self.dt_s * sigma >= 2.0 {
                    return Err(CoreError::UnstableStep {
                        name,
                        sigma,
                        dt_s: self.dt_s,
                    });
                }
            }
        }
        for (name, value) in [
            ("lambda", self.lambda),
            ("a1", self.a1),
            ("b1", self.b1),
            ("a2", self.a2),
            ("b2", self.b2),
        ] {
            non_negative(name, value)?;
        }
        if let Some(slow) = &self.slow {
            non_negative("slow.kappa", slow.kappa)?;
            positive("slow.sigma_b", slow.sigma_b)?;
            if self.dt_s * slow.kappa / slow.sigma_b >= 2.0 {
                return Err(CoreError::InvalidParameter {
                    name: "slow.kappa",
                    value: slow.kappa,
                    reason: "dt·kappa/sigma_b must be below 2 for the explicit Euler step of b",
                });
            }
        }
        if let Some(rubber) = &self.rubber_hand {
            for (name, sigma) in [
                ("rubber_hand.sigma_r", rubber.sigma_r),
                ("rubber_hand.sigma_o", rubber.sigma_o),
            ] {
                positive(name, sigma)?;
                if self.dt_s * sigma >= 2.0 {
                    return Err(CoreError::UnstableStep {
                        name,
                        sigma,
                        dt_s: self.dt_s,
                    });
                }
            }
        }
        // Each error unit's own decay is stable; now the loops they form with the belief,
        // the prior and the rubber hand's latent (SPEC.md §1, "Stability of the Euler step").
        super::stability::check(self)
    }
}

fn positive(name: &'static str, value: f64) -> Result<(), CoreError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(CoreError::InvalidParameter {
            name,
            value,
            reason: "must be finite and positive",
        })
    }
}

fn non_negative(name: &'static str, value: f64) -> Result<(), CoreError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(CoreError::InvalidParameter {
            name,
            value,
            reason: "must be finite and non-negative",
        })
    }
}
