//! The `[trial]` table: the protocol of one trial (SPEC.md §4).

use rhi_sim::SimError;
use serde::{Deserialize, Serialize};

/// The trial protocol (SPEC.md §4). Every field says its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrialConfig {
    /// Whole trial length, s, settle phase included. Default 12 (the paper's figure). At
    /// most 3600 s and [`rhi_core::limits::MAX_TRIAL_TICKS`] sensor ticks.
    pub duration_s: f64,
    /// Settle phase without touch at the start of the trial, s; the estimator uses
    /// proprioception only, so that every condition starts its stimulation from the same
    /// converged belief. Stimulation starts at this time. Default 5.
    pub settle_s: f64,
    /// Initial error of the belief on every estimated joint, rad (x̂₀ = x + error).
    /// Default 0.2.
    pub initial_error_rad: f64,
}

impl Default for TrialConfig {
    fn default() -> Self {
        Self {
            duration_s: 12.0,
            settle_s: 5.0,
            initial_error_rad: 0.2,
        }
    }
}

impl TrialConfig {
    /// Checks the ranges.
    ///
    /// # Errors
    /// [`SimError::Config`] naming the key.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |key: &str, value: f64, reason: &str| SimError::Config {
            key: format!("trial.{key}"),
            value: value.to_string(),
            reason: reason.to_owned(),
        };
        if !(self.duration_s.is_finite() && self.duration_s > 0.0 && self.duration_s <= 3600.0) {
            return Err(bad("duration_s", self.duration_s, "must be in (0, 3600] s"));
        }
        if !(self.settle_s.is_finite() && self.settle_s >= 0.0 && self.settle_s < self.duration_s) {
            return Err(bad("settle_s", self.settle_s, "must be in [0, duration_s)"));
        }
        if !self.initial_error_rad.is_finite() || self.initial_error_rad.abs() > 1.5 {
            return Err(bad(
                "initial_error_rad",
                self.initial_error_rad,
                "must be finite and at most 1.5 rad in magnitude",
            ));
        }
        Ok(())
    }
}
