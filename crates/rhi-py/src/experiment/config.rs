//! Configurations from Python: dicts nested like the TOML file, laid over a preset by
//! serde (every default from Rust), and study files read by Rust's own loader.

use rhi_experiment::presets::DEFAULT_PRESET;
use std::collections::BTreeMap;
use std::path::PathBuf;

use pyo3::prelude::*;
use rhi_core::fe::Param;
use rhi_experiment::ExperimentConfig;
use serde_json::Value;

use crate::conv;
use crate::errors::{self, RhiResult};

/// The experiment configuration: `config` (a dict nested like the TOML file: "preset",
/// "estimator", "world", "learn", "trial", "grid") laid over preset `preset` (the dict's
/// own "preset" wins), validated.
pub fn experiment_config_of(
    config: Option<&Bound<'_, PyAny>>,
    preset: &str,
) -> RhiResult<ExperimentConfig> {
    let over = conv::optional_dict(config, "config")?;
    let preset = match over.get("preset") {
        Some(Value::String(p)) => p.clone(),
        _ => preset.to_owned(),
    };
    // Choosing the reading by its key chooses the preset's fit for it (as a study file
    // does: ExperimentConfig::with_preset_for); an a1 or b1 of the dict still wins.
    let reading = over
        .get("estimator")
        .and_then(|e| e.get("visuo_tactile"))
        .and_then(|v| serde_json::from_value::<rhi_core::fe::VisuoTactile>(v.clone()).ok());
    let base = ExperimentConfig::with_preset_for(&preset, reading)?;
    let mut over = over;
    // `grid.params` is a map of any sweepable parameter: it replaces the preset's (empty)
    // one whole instead of being merged key by key.
    let params = match over.get_mut("grid").and_then(Value::as_object_mut) {
        Some(grid) => match grid.remove("params") {
            Some(p) => Some(params_of(p, "grid.params")?),
            None => None,
        },
        None => None,
    };
    let mut config: ExperimentConfig =
        conv::deserialize_over(conv::json_of(&base)?, over, "config", "")?;
    if let Some(p) = params {
        config.grid.params = p;
    }
    config.validate()?;
    Ok(config)
}

/// A `{name: [values]}` map of swept parameters (a single number is a list of one).
pub(crate) fn params_of(value: Value, at: &str) -> PyResult<BTreeMap<String, Vec<f64>>> {
    let Value::Object(map) = value else {
        return Err(errors::error(
            errors::Kind::Config,
            format!("config `{at}` = {value}: must be a dict of parameter → list of values"),
        ));
    };
    map.into_iter()
        .map(|(key, v)| {
            let values = match v {
                Value::Number(_) => serde_json::from_value::<f64>(v.clone()).map(|x| vec![x]),
                _ => serde_json::from_value::<Vec<f64>>(v.clone()),
            };
            values.map(|values| (key.clone(), values)).map_err(|e| {
                errors::error(
                    errors::Kind::Config,
                    format!("config `{at}.{key}` = {v}: must be a list of numbers ({e})"),
                )
            })
        })
        .collect()
}

/// Whether a top-level key of a Python grid dict names a model parameter (`"b1"`,
/// `"estimator.b1"`) or another section's parameter (`"world.seed"`, rejected later with the
/// reason) rather than a key of the grid itself.
pub(crate) fn is_parameter_key(key: &str) -> bool {
    Param::from_name(key).is_some()
        || ["estimator.", "world.", "learn.", "trial."]
            .iter()
            .any(|p| key.starts_with(p))
}

/// Study file (TOML) → the whole configuration, as `rhi sweep --config` reads it.
#[pyfunction]
#[pyo3(signature = (path, *, preset = DEFAULT_PRESET))]
pub fn load_study<'py>(
    py: Python<'py>,
    path: PathBuf,
    preset: &str,
) -> RhiResult<Bound<'py, PyAny>> {
    let config = ExperimentConfig::from_toml_file(&path, preset)?;
    Ok(conv::to_py(py, &config)?)
}

/// The whole experiment configuration as a dict: `config` over preset `preset`, with
/// every default from Rust.
#[pyfunction]
#[pyo3(signature = (config = None, *, preset = DEFAULT_PRESET))]
pub fn experiment_config<'py>(
    py: Python<'py>,
    config: Option<&Bound<'py, PyAny>>,
    preset: &str,
) -> RhiResult<Bound<'py, PyAny>> {
    Ok(conv::to_py(py, &experiment_config_of(config, preset)?)?)
}
