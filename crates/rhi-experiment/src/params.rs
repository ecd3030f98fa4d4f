//! Model-parameter overrides of a trial: the estimator parameters a grid may sweep
//! (`[grid.params]` in a study file), carried by each [`Condition`](crate::Condition) and
//! written as columns of the trial table.
//!
//! Only estimator parameters can be swept: they change neither the simulated world nor
//! g_v, so one world stream per seed and synchrony still serves every trial of a sweep
//! ([`Lab::stream`](crate::Lab::stream)) and a parameter sweep costs no extra world
//! simulation. Parameters of the world, of g_v learning or of the trial protocol
//! (`world.*`, `learn.*`, `trial.*`) would change the stream or g_v: they are rejected with
//! [`SimError::Config`]; run one study file (one lab) per value instead.

use rhi_sim::SimError;
use rhi_core::fe::EstimatorConfig;
use serde::ser::SerializeStruct;
use serde::{Deserialize, Serialize};

/// The estimator parameters a grid may sweep, in the order of the table's columns
/// (SPEC.md §1): a1, b1 (spatial plausibility h_s), a2, b2 (temporal plausibility h_t),
/// lambda (learning rate λ of the prior).
pub const SWEEPABLE: [&str; 5] = ["a1", "b1", "a2", "b2", "lambda"];

/// Overrides of the estimator's scalar parameters for one trial; `None` keeps the lab's
/// value (for the trial's reading, see [`ExperimentConfig::estimator_for`]). Default: no
/// override.
///
/// [`ExperimentConfig::estimator_for`]: crate::ExperimentConfig::estimator_for
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EstimatorParams {
    /// Amplitude a1 of h_s, dimensionless.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub a1: Option<f64>,
    /// Spatial width b1, 1/(normalised image unit)².
    #[serde(skip_serializing_if = "Option::is_none")]
    pub b1: Option<f64>,
    /// Amplitude a2 of h_t, dimensionless.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub a2: Option<f64>,
    /// Temporal width b2, 1/s².
    #[serde(skip_serializing_if = "Option::is_none")]
    pub b2: Option<f64>,
    /// Learning rate λ of the prior, 1/s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda: Option<f64>,
}

/// The parameter a grid key names: `"b1"` or `"estimator.b1"` → `"b1"`.
///
/// # Errors
/// [`SimError::Config`] with key `grid.params.<key>`: a parameter of the world, of g_v
/// learning or of the trial (it would change the simulated world that the sweep shares),
/// or a name that is no sweepable estimator parameter.
pub fn parameter_name(key: &str) -> Result<&'static str, SimError> {
    let bare = key.strip_prefix("estimator.").unwrap_or(key);
    if let Some(name) = SWEEPABLE.iter().find(|n| **n == bare) {
        return Ok(name);
    }
    let section = key.split('.').next().unwrap_or(key);
    let reason = if key.contains('.') && ["world", "learn", "trial", "grid"].contains(&section) {
        format!(
            "`{section}.*` parameters cannot be swept: they change the simulated world, g_v \
             or the trial, which every trial of a sweep shares; run one study file per value"
        )
    } else {
        format!(
            "not a sweepable estimator parameter; known: {} (optionally as `estimator.<name>`)",
            SWEEPABLE.join(", ")
        )
    };
    Err(SimError::Config {
        key: format!("grid.params.{key}"),
        value: String::new(),
        reason,
    })
}

impl EstimatorParams {
    /// Whether no parameter is overridden.
    pub fn is_empty(&self) -> bool {
        self.iter().next().is_none()
    }

    /// The override of parameter `name` (one of [`SWEEPABLE`]), if any.
    pub fn get(&self, name: &str) -> Option<f64> {
        match name {
            "a1" => self.a1,
            "b1" => self.b1,
            "a2" => self.a2,
            "b2" => self.b2,
            "lambda" => self.lambda,
            _ => None,
        }
    }

    /// Overrides the parameter of grid key `key` (see [`parameter_name`]) with `value`.
    ///
    /// # Errors
    /// As [`parameter_name`].
    pub fn set(&mut self, key: &str, value: f64) -> Result<(), SimError> {
        let slot = match parameter_name(key)? {
            "a1" => &mut self.a1,
            "b1" => &mut self.b1,
            "a2" => &mut self.a2,
            "b2" => &mut self.b2,
            _ => &mut self.lambda,
        };
        *slot = Some(value);
        Ok(())
    }

    /// The overridden parameters with their values, in the order of [`SWEEPABLE`].
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        SWEEPABLE
            .iter()
            .filter_map(|&name| self.get(name).map(|v| (name, v)))
    }

    /// Lays the overrides onto an estimator configuration.
    pub fn apply(&self, estimator: &mut EstimatorConfig) {
        let EstimatorParams {
            a1,
            b1,
            a2,
            b2,
            lambda,
        } = *self;
        let set = |slot: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *slot = v;
            }
        };
        set(&mut estimator.a1, a1);
        set(&mut estimator.b1, b1);
        set(&mut estimator.a2, a2);
        set(&mut estimator.b2, b2);
        set(&mut estimator.lambda, lambda);
    }

    /// The overrides in words (`b1 = 30, lambda = 0.5`), empty without any.
    pub fn describe(&self) -> String {
        self.iter()
            .map(|(n, v)| format!("{n} = {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Serialises the overrides as further fields of a struct (flat columns of a table).
    ///
    /// # Errors
    /// The serializer's.
    pub(crate) fn serialize_fields<S: SerializeStruct>(&self, s: &mut S) -> Result<(), S::Error> {
        for name in SWEEPABLE {
            match self.get(name) {
                Some(v) => s.serialize_field(name, &v)?,
                None => s.skip_field(name)?,
            }
        }
        Ok(())
    }
}
