//! Model-parameter overrides of a trial: the estimator parameters a grid may sweep
//! (`[grid.params]` in a study file), carried by each [`Condition`](crate::Condition) and
//! written as columns of the trial table. The parameters are rhi-core's one registry,
//! [`Param`]: every parameter there can be swept, fitted and overridden by name.
//!
//! Only estimator parameters can be swept: they change neither the simulated world nor
//! g_v, so one world stream per seed and synchrony still serves every trial of a sweep
//! ([`Lab::stream`](crate::Lab::stream)) and a parameter sweep costs no extra world
//! simulation. Parameters of the world, of g_v learning or of the trial protocol
//! (`world.*`, `learn.*`, `trial.*`) would change the stream or g_v: they are rejected with
//! [`ExperimentError::Config`]; run one study file (one lab) per value instead.

use crate::ExperimentError;
use rhi_core::fe::{EstimatorConfig, Param};
use serde::de::{MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The parameters a grid may sweep, in the order of the table's columns: [`Param::ALL`].
pub const SWEEPABLE: [Param; 9] = Param::ALL;

/// Overrides of the estimator's scalar parameters for one trial; an unset parameter keeps
/// the lab's value (for the trial's reading, see [`ExperimentConfig::estimator_for`]).
/// Default: no override. Serialised as a map of the overridden parameters' names to their
/// values.
///
/// [`ExperimentConfig::estimator_for`]: crate::ExperimentConfig::estimator_for
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EstimatorParams {
    values: [Option<f64>; Param::ALL.len()],
}

/// The parameter a grid key names: `"b1"` or `"estimator.b1"` → [`Param::B1`].
///
/// # Errors
/// [`ExperimentError::Config`] with key `grid.params.<key>`: a parameter of the world, of g_v
/// learning or of the trial (it would change the simulated world that the sweep shares),
/// or a name that is no estimator parameter.
pub fn parameter_name(key: &str) -> Result<Param, ExperimentError> {
    let bare = key.strip_prefix("estimator.").unwrap_or(key);
    if let Some(p) = Param::from_name(bare) {
        return Ok(p);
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
            Param::names()
        )
    };
    Err(ExperimentError::Config {
        key: format!("grid.params.{key}"),
        value: String::new(),
        reason,
    })
}

fn index(p: Param) -> usize {
    Param::ALL.iter().position(|q| *q == p).unwrap_or(0)
}

impl EstimatorParams {
    /// The overrides as bits, equal exactly when the overrides are `==` (a zero of either
    /// sign as +0); `None` if a value is NaN, which `==` never matches.
    pub(crate) fn key_bits(&self) -> Option<[(bool, u64); Param::ALL.len()]> {
        let mut out = [(false, 0); Param::ALL.len()];
        for (o, v) in out.iter_mut().zip(&self.values) {
            if let Some(v) = v {
                if v.is_nan() {
                    return None;
                }
                *o = (true, (v + 0.0).to_bits());
            }
        }
        Some(out)
    }

    /// Whether no parameter is overridden.
    pub fn is_empty(&self) -> bool {
        self.values.iter().all(Option::is_none)
    }

    /// The override of `param`, if any.
    pub fn get(&self, param: Param) -> Option<f64> {
        self.values[index(param)]
    }

    /// Overrides `param` with `value`.
    pub fn insert(&mut self, param: Param, value: f64) {
        self.values[index(param)] = Some(value);
    }

    /// Overrides the parameter of grid key `key` (see [`parameter_name`]) with `value`.
    ///
    /// # Errors
    /// As [`parameter_name`].
    pub fn set(&mut self, key: &str, value: f64) -> Result<(), ExperimentError> {
        self.insert(parameter_name(key)?, value);
        Ok(())
    }

    /// The overridden parameters with their values, in the order of [`Param::ALL`].
    pub fn iter(&self) -> impl Iterator<Item = (Param, f64)> + '_ {
        Param::ALL
            .iter()
            .zip(&self.values)
            .filter_map(|(p, v)| v.map(|v| (*p, v)))
    }

    /// Lays the overrides onto an estimator configuration.
    pub fn apply(&self, estimator: &mut EstimatorConfig) {
        for (p, v) in self.iter() {
            p.set(estimator, v);
        }
    }

    /// The overrides in words (`b1 = 30, lambda = 0.5`), empty without any.
    pub fn describe(&self) -> String {
        self.iter()
            .map(|(n, v)| format!("{n} = {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl Serialize for EstimatorParams {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(None)?;
        for (p, v) in self.iter() {
            map.serialize_entry(p.name(), &v)?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for EstimatorParams {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct ParamsVisitor;
        impl<'de> Visitor<'de> for ParamsVisitor {
            type Value = EstimatorParams;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "a map of estimator parameters ({})", Param::names())
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut out = EstimatorParams::default();
                while let Some(key) = map.next_key::<String>()? {
                    let value: Option<f64> = map.next_value()?;
                    let param = Param::from_name(&key).ok_or_else(|| {
                        serde::de::Error::custom(format!(
                            "unknown estimator parameter `{key}`; known: {}",
                            Param::names()
                        ))
                    })?;
                    if let Some(v) = value {
                        out.insert(param, v);
                    }
                }
                Ok(out)
            }
        }
        deserializer.deserialize_map(ParamsVisitor)
    }
}
