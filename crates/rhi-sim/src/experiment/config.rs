//! What an experiment is made of: the estimator, the world, g_v learning, the trial
//! protocol and the grid of conditions (SPEC.md §4), with TOML overrides.

use super::compare::CompareConfig;
use super::params::{EstimatorParams, parameter_name};
use crate::SimError;
use crate::experimenter::Synchrony;
use crate::fake_arm::Side;
use crate::learn::LearnConfig;
use crate::world::WorldConfig;
use rhi_core::fe::{EstimatorConfig, Modality, VisuoTactile};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The trial protocol (SPEC.md §4). Every field says its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrialConfig {
    /// Whole trial length, s, settle phase included. Default 12 (the paper's figure).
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

/// One condition of the experiment: one trial is run per condition.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Condition {
    /// Distance between the real and the fake end-effector, cm.
    pub distance_cm: f64,
    /// Which side of the real arm the fake arm lies on.
    pub side: Side,
    /// Which terms drive the belief during stimulation.
    pub modality: Modality,
    /// Synchronous or asynchronous stroking.
    pub synchrony: Synchrony,
    /// The visuo-tactile reading.
    pub variant: VisuoTactile,
    /// Seed of the trial's world (sensor noise, the experimenter's delays).
    pub seed: u64,
    /// Estimator parameters overridden for this trial (a model-parameter sweep). Default
    /// none: the lab's estimator.
    #[serde(default, skip_serializing_if = "EstimatorParams::is_empty")]
    pub params: EstimatorParams,
}

/// A grid of conditions: every combination of the lists, each with `seeds` seeds
/// (`first_seed`, `first_seed + 1`, …). Every field says its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Grid {
    /// Distances, cm. Default the robot's 10, 15, …, 40 (SPEC.md §4).
    pub distances_cm: Vec<f64>,
    /// Sides. Default medial only.
    pub sides: Vec<Side>,
    /// Modalities. Default all three.
    pub modalities: Vec<Modality>,
    /// Synchrony. Default synchronous and asynchronous.
    pub synchrony: Vec<Synchrony>,
    /// Visuo-tactile readings. Default the paper's (`likelihood`).
    pub variants: Vec<VisuoTactile>,
    /// Seeds per combination. Default 10.
    pub seeds: u64,
    /// First seed. Default 1.
    pub first_seed: u64,
    /// Estimator parameters to sweep, each with its values (`[grid.params]` in a study
    /// file: `b1 = [30.0, 64.5, 90.0]`; a key may also be written `"estimator.b1"`).
    /// Every combination of the values is run (keys in alphabetical order, the first
    /// varying slowest) for every combination of the lists above. Sweepable:
    /// [`SWEEPABLE`](super::params::SWEEPABLE) (a1, b1, a2, b2, lambda); `world.*`,
    /// `learn.*` and `trial.*` keys are rejected, because they change the world stream or
    /// g_v that the sweep shares. Default none: the configuration's estimator.
    pub params: BTreeMap<String, Vec<f64>>,
}

/// The robot's distances of SPEC.md §4, cm.
pub const ROBOT_DISTANCES_CM: [f64; 7] = [10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0];

impl Default for Grid {
    fn default() -> Self {
        Self {
            distances_cm: ROBOT_DISTANCES_CM.to_vec(),
            sides: vec![Side::Medial],
            modalities: vec![
                Modality::Proprioception,
                Modality::VisuoTactile,
                Modality::Both,
            ],
            synchrony: vec![Synchrony::Synchronous, Synchrony::Asynchronous],
            variants: vec![VisuoTactile::Likelihood],
            seeds: 10,
            first_seed: 1,
            params: BTreeMap::new(),
        }
    }
}

impl Grid {
    /// Checks the lists.
    ///
    /// # Errors
    /// [`SimError::Config`] naming the key.
    pub fn validate(&self) -> Result<(), SimError> {
        let empty = |key: &str| SimError::Config {
            key: format!("grid.{key}"),
            value: "[]".to_owned(),
            reason: "must not be empty".to_owned(),
        };
        if self.distances_cm.is_empty() {
            return Err(empty("distances_cm"));
        }
        if self.sides.is_empty() {
            return Err(empty("sides"));
        }
        if self.modalities.is_empty() {
            return Err(empty("modalities"));
        }
        if self.synchrony.is_empty() {
            return Err(empty("synchrony"));
        }
        if self.variants.is_empty() {
            return Err(empty("variants"));
        }
        if self.seeds == 0 {
            return Err(SimError::Config {
                key: "grid.seeds".to_owned(),
                value: "0".to_owned(),
                reason: "must be at least 1".to_owned(),
            });
        }
        for &d in &self.distances_cm {
            if !(d.is_finite() && d > 0.0 && d <= 500.0) {
                return Err(SimError::Config {
                    key: "grid.distances_cm".to_owned(),
                    value: d.to_string(),
                    reason: "every distance must be in (0, 500] cm".to_owned(),
                });
            }
        }
        let mut seen: Vec<&str> = Vec::new();
        for (key, values) in &self.params {
            let name = parameter_name(key)?;
            let at = format!("grid.params.{key}");
            if seen.contains(&name) {
                return Err(SimError::Config {
                    key: at,
                    value: String::new(),
                    reason: format!("parameter `{name}` is given twice"),
                });
            }
            seen.push(name);
            if values.is_empty() {
                return Err(SimError::Config {
                    key: at,
                    value: "[]".to_owned(),
                    reason: "must not be empty".to_owned(),
                });
            }
            if let Some(v) = values.iter().find(|v| !v.is_finite()) {
                return Err(SimError::Config {
                    key: at,
                    value: v.to_string(),
                    reason: "every value must be finite".to_owned(),
                });
            }
        }
        Ok(())
    }

    /// Every combination of the swept parameters' values ([`Grid::params`]), in key order
    /// with the first key varying slowest; one empty override without parameters. Keys
    /// that name no sweepable parameter are skipped ([`Grid::validate`] rejects them).
    pub fn param_sets(&self) -> Vec<EstimatorParams> {
        let mut sets = vec![EstimatorParams::default()];
        for (key, values) in &self.params {
            let mut next = Vec::with_capacity(sets.len() * values.len());
            for set in &sets {
                for &v in values {
                    let mut p = *set;
                    if p.set(key, v).is_ok() {
                        next.push(p);
                    }
                }
            }
            if !next.is_empty() {
                sets = next;
            }
        }
        sets
    }

    /// Every condition of the grid, in a fixed order (distance, side, modality, synchrony,
    /// variant, parameter set ([`Grid::param_sets`]), seed: the last varies fastest).
    #[must_use]
    pub fn conditions(&self) -> Vec<Condition> {
        let param_sets = self.param_sets();
        let mut out = Vec::new();
        for &distance_cm in &self.distances_cm {
            for &side in &self.sides {
                for &modality in &self.modalities {
                    for &synchrony in &self.synchrony {
                        for &variant in &self.variants {
                            for &params in &param_sets {
                                for k in 0..self.seeds {
                                    out.push(Condition {
                                        distance_cm,
                                        side,
                                        modality,
                                        synchrony,
                                        variant,
                                        seed: self.first_seed.wrapping_add(k),
                                        params,
                                    });
                                }
                            }
                        }
                    }
                }
            }
        }
        out
    }
}

/// A whole experiment. Every field says its default. In a TOML file every key is optional
/// and overrides the preset's value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExperimentConfig {
    /// Name of the estimator preset the `estimator` table overrides. Default `calibrated`.
    pub preset: String,
    /// The free-energy estimator. Default preset `calibrated`.
    pub estimator: EstimatorConfig,
    /// The simulated world (its fake-arm distance, synchrony and seed are set per
    /// condition). Default [`WorldConfig::default`].
    pub world: WorldConfig,
    /// Learning g_v. Default [`LearnConfig::default`] (46 samples, the paper).
    pub learn: LearnConfig,
    /// The trial protocol. Default [`TrialConfig::default`].
    pub trial: TrialConfig,
    /// The conditions of `rhi sweep` and `rhi replicate`. Default [`Grid::default`].
    pub grid: Grid,
    /// The grid and the causal-inference observer of `rhi compare`. Default
    /// [`CompareConfig::default`].
    pub compare: CompareConfig,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        Self {
            preset: "calibrated".to_owned(),
            estimator: EstimatorConfig::default(),
            world: WorldConfig::default(),
            learn: LearnConfig::default(),
            trial: TrialConfig::default(),
            grid: Grid::default(),
            compare: CompareConfig::default(),
        }
    }
}

impl ExperimentConfig {
    /// The defaults with the estimator of preset `preset`.
    ///
    /// # Errors
    /// [`SimError::Core`] with `UnknownPreset` for an unknown name.
    pub fn with_preset(preset: &str) -> Result<Self, SimError> {
        Ok(Self {
            preset: preset.to_owned(),
            estimator: EstimatorConfig::preset(preset)?,
            ..Self::default()
        })
    }

    /// Checks every part.
    ///
    /// # Errors
    /// The first invalid value, naming its key.
    pub fn validate(&self) -> Result<(), SimError> {
        self.estimator.validate().map_err(|e| SimError::Config {
            key: "estimator".to_owned(),
            value: String::new(),
            reason: e.to_string(),
        })?;
        if (self.estimator.dt_s * self.world.sensor_rate_hz - 1.0).abs() > 1e-9 {
            return Err(SimError::Config {
                key: "estimator.dt_s".to_owned(),
                value: self.estimator.dt_s.to_string(),
                reason: format!(
                    "must equal the world's sensor period 1/world.sensor_rate_hz = {} s",
                    1.0 / self.world.sensor_rate_hz
                ),
            });
        }
        self.learn.validate()?;
        self.trial.validate()?;
        self.grid.validate()?;
        self.compare.validate()?;
        for (key, values) in &self.grid.params {
            for &value in values {
                for &variant in &self.grid.variants {
                    let mut p = EstimatorParams::default();
                    p.set(key, value)?;
                    self.estimator_with(variant, &p)
                        .map_err(|e| SimError::Config {
                            key: format!("grid.params.{key}"),
                            value: value.to_string(),
                            reason: e.to_string(),
                        })?;
                }
            }
        }
        Ok(())
    }

    /// The estimator of a trial with reading `reading` ([`ExperimentConfig::estimator_for`])
    /// and the parameter overrides `params`, validated.
    ///
    /// # Errors
    /// [`SimError::Core`] if the overridden configuration is invalid.
    pub fn estimator_with(
        &self,
        reading: VisuoTactile,
        params: &EstimatorParams,
    ) -> Result<EstimatorConfig, SimError> {
        let mut e = self.estimator_for(reading);
        params.apply(&mut e);
        e.validate()?;
        Ok(e)
    }

    /// The estimator of a trial with visuo-tactile reading `reading`.
    ///
    /// The fitted values of preset `calibrated` belong to a reading (see
    /// `rhi_core::fe::CALIBRATED_GATED_FUSION_A1`): where the configuration still holds the
    /// preset's values for its own reading, a trial of the other reading gets the preset's
    /// values for that one. Values set by the user (any a1 or b1 other than the preset's) are
    /// kept as they are.
    pub fn estimator_for(&self, reading: VisuoTactile) -> EstimatorConfig {
        let mut e = self.estimator.clone();
        if reading == e.visuo_tactile {
            return e;
        }
        let own = EstimatorConfig::preset_for(&self.preset, e.visuo_tactile);
        let other = EstimatorConfig::preset_for(&self.preset, reading);
        if let (Ok(own), Ok(other)) = (own, other) {
            if own.a1 == e.a1 && own.b1 == e.b1 {
                e.a1 = other.a1;
                e.b1 = other.b1;
            }
        }
        e.visuo_tactile = reading;
        e
    }

    /// Reads a TOML file over preset `preset` (or the file's own `preset` key, which wins).
    ///
    /// Every key of the file is checked against the schema first, so that an unknown key or a
    /// wrong type is reported with its key, line and the file; then the file's values are
    /// laid over the preset and the result is validated.
    ///
    /// # Errors
    /// [`SimError::Io`] if the file cannot be read; [`SimError::Config`] naming the file and
    /// the key for anything wrong in it.
    pub fn from_toml_file(path: &Path, preset: &str) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, preset, &path.display().to_string())
    }

    /// [`ExperimentConfig::from_toml_file`] on text; `origin` names it in errors.
    ///
    /// # Errors
    /// [`SimError::Config`] naming `origin` and the key.
    pub fn from_toml_str(text: &str, preset: &str, origin: &str) -> Result<Self, SimError> {
        let in_file = |key: String, value: String, reason: String| SimError::Config {
            key: format!("{origin}: {key}"),
            value,
            reason,
        };
        // 1. The schema: unknown keys and wrong types, with toml's line and column.
        toml::from_str::<Self>(text).map_err(|e| {
            let key = e.message().to_owned();
            let line = e
                .span()
                // 1-based: the newlines before the span's start, plus one.
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            in_file(
                line.map_or_else(|| "file".to_owned(), |l| format!("line {l}")),
                String::new(),
                key,
            )
        })?;
        // 2. The values: the file's keys over the preset's.
        let user: toml::Table = toml::from_str(text)
            .map_err(|e| in_file("file".to_owned(), String::new(), e.message().to_owned()))?;
        let preset = match user.get("preset") {
            Some(toml::Value::String(p)) => p.clone(),
            _ => preset.to_owned(),
        };
        let base = Self::with_preset(&preset)
            .map_err(|e| in_file("preset".to_owned(), preset.clone(), e.to_string()))?;
        let mut merged = toml::Table::try_from(&base)
            .map_err(|e| in_file("preset".to_owned(), preset.clone(), e.to_string()))?;
        merge(&mut merged, user);
        let config: Self =
            toml::Value::Table(merged)
                .try_into()
                .map_err(|e: toml::de::Error| {
                    in_file("file".to_owned(), String::new(), e.to_string())
                })?;
        config.validate().map_err(|e| match e {
            SimError::Config { key, value, reason } => in_file(key, value, reason),
            other => in_file("file".to_owned(), String::new(), other.to_string()),
        })?;
        Ok(config)
    }
}

/// Lays `over` onto `base`, table by table (arrays and scalars are replaced whole).
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(key, v);
            }
        }
    }
}
