//! What an experiment is made of: the estimator, the world, g_v learning, the trial
//! protocol and the grid of conditions (SPEC.md §4), with TOML overrides.

mod action;
mod compare;
mod grid;
mod trial;

pub use action::{ActionTrialConfig, DEFAULT_GOAL_GAIN, Saturation};

pub use crate::readout::{LocalisationConfig, Readout};
pub use compare::{Account, CompareConfig};
pub use grid::{
    Condition, Grid, MAX_DISTANCE_CM, MIN_DISTANCE_CM, ROBOT_DISTANCES_CM, check_distance_cm,
    check_trial_count,
};
pub use trial::TrialConfig;

use crate::ExperimentError;
use crate::params::EstimatorParams;
use crate::presets::DEFAULT_PRESET;
use rhi_core::fe::{EstimatorConfig, VisuoTactile};
use rhi_sim::learn::LearnConfig;
use rhi_sim::world::WorldConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A whole experiment. Every field says its default. In a TOML file every key is optional
/// and overrides the preset's value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExperimentConfig {
    /// Name of the estimator preset the `estimator` table overrides. Default
    /// `calibrated-cycle-mean` ([`DEFAULT_PRESET`]).
    pub preset: String,
    /// The free-energy estimator. Default the default preset's (likelihood reading).
    pub estimator: EstimatorConfig,
    /// The simulated world (its fake-arm distance, synchrony and seed are set per
    /// condition). Default [`WorldConfig::default`].
    pub world: WorldConfig,
    /// Learning g_v. Default [`LearnConfig::default`] (46 samples, the paper).
    pub learn: LearnConfig,
    /// The trial protocol. Default [`TrialConfig::default`] with the default preset's
    /// read-out (`cycle_mean`).
    pub trial: TrialConfig,
    /// The conditions of `rhi sweep` and `rhi replicate`. Default [`Grid::default`].
    pub grid: Grid,
    /// The grid and the causal-inference observer of `rhi compare`. Default
    /// [`CompareConfig::default`].
    pub compare: CompareConfig,
    /// Active inference (SPEC.md §1 "Action (active inference)"): the `[action]` table.
    /// Default off; left out of the serialised configuration while it is the default, so
    /// that every configuration (and its hash) without an action is as it was.
    #[serde(skip_serializing_if = "ActionTrialConfig::is_default")]
    pub action: ActionTrialConfig,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        // The shipped presets parse (a test checks it); were they not to, the paper's
        // estimator rather than a panic.
        let preset = crate::presets::get(DEFAULT_PRESET).ok();
        let estimator = preset
            .and_then(|p| p.estimator(VisuoTactile::Likelihood).ok())
            .unwrap_or_else(EstimatorConfig::paper);
        let trial = trial_of(preset);
        Self {
            preset: DEFAULT_PRESET.to_owned(),
            estimator,
            world: WorldConfig::default(),
            learn: LearnConfig::default(),
            trial,
            grid: Grid::default(),
            compare: CompareConfig::default(),
            action: ActionTrialConfig::default(),
        }
    }
}

/// The default trial with the read-out `preset` was fitted under (`end` without one).
fn trial_of(preset: Option<&crate::presets::Preset>) -> TrialConfig {
    TrialConfig {
        readout: preset.and_then(|p| p.readout).unwrap_or_default(),
        ..TrialConfig::default()
    }
}

impl ExperimentConfig {
    /// The defaults with the estimator of preset `preset`, and for the presets fitted under
    /// a read-out (`calibrated-cycle-mean`, `calibrated-localisation`) that read-out as
    /// `trial.readout` (a file's `[trial] readout` or `--readout` still sets another).
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `preset` for an unknown name.
    pub fn with_preset(preset: &str) -> Result<Self, ExperimentError> {
        let p = crate::presets::get(preset)?;
        Ok(Self {
            preset: preset.to_owned(),
            estimator: p.estimator(VisuoTactile::Likelihood)?,
            trial: trial_of(Some(p)),
            ..Self::default()
        })
    }

    /// [`ExperimentConfig::with_preset`], its estimator fitted for `reading` when a file or
    /// a dict names one (`[estimator] visuo_tactile`): the preset's fit belongs to a
    /// reading, so choosing the reading by a key chooses its fit, as `--variant` does. The
    /// file's own `a1` or `b1`, laid over this, still win.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `preset` for an unknown name or a fitted preset
    /// without a fit for `reading`.
    pub fn with_preset_for(
        preset: &str,
        reading: Option<VisuoTactile>,
    ) -> Result<Self, ExperimentError> {
        let mut config = Self::with_preset(preset)?;
        if let Some(reading) = reading {
            config.estimator = crate::presets::estimator(preset, reading)?;
        }
        Ok(config)
    }

    /// Checks every part.
    ///
    /// # Errors
    /// The first invalid value, naming its key.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        self.check_per_trial_keys()?;
        // The world's own values first, named with their `world.` key: the estimator's
        // period below is checked against the world's sensor rate.
        self.world
            .validate()
            .map_err(|e| match ExperimentError::from(e) {
                ExperimentError::Config { key, value, reason } => ExperimentError::Config {
                    key: format!("world.{key}"),
                    value,
                    reason,
                },
                other => other,
            })?;
        self.estimator
            .validate()
            .map_err(|e| ExperimentError::Config {
                key: "estimator".to_owned(),
                value: String::new(),
                reason: e.to_string(),
            })?;
        if (self.estimator.dt_s * self.world.sensor_rate_hz - 1.0).abs() > 1e-9 {
            return Err(ExperimentError::Config {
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
        self.action.validate(&self.estimator)?;
        self.check_trial_ticks()?;
        for (key, values) in &self.grid.params {
            for &value in values {
                for &variant in &self.grid.variants {
                    let mut p = EstimatorParams::default();
                    p.set(key, value)?;
                    self.estimator_with(variant, &p)
                        .map_err(|e| ExperimentError::Config {
                            key: format!("grid.params.{key}"),
                            value: value.to_string(),
                            reason: e.to_string(),
                        })?;
                }
            }
        }
        Ok(())
    }

    /// The sensor ticks of the longest trial (`rhi sweep`'s and `rhi compare`'s) against
    /// [`rhi_core::limits::MAX_TRIAL_TICKS`].
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `trial.duration_s` or `compare.stimulation_s`, stating
    /// the ticks and the limit.
    fn check_trial_ticks(&self) -> Result<(), ExperimentError> {
        let most = rhi_core::limits::MAX_TRIAL_TICKS;
        let rate = self.world.sensor_rate_hz;
        let longest_compare = self.compare.times().last().copied().unwrap_or(0.0);
        for (key, value, seconds) in [
            (
                "trial.duration_s",
                self.trial.duration_s,
                self.trial.duration_s,
            ),
            (
                "compare.stimulation_s",
                longest_compare,
                self.trial.settle_s + longest_compare,
            ),
        ] {
            let ticks = (seconds * rate).ceil();
            if ticks > most as f64 {
                return Err(ExperimentError::Config {
                    key: key.to_owned(),
                    value: value.to_string(),
                    reason: format!(
                        "a trial of {seconds} s at world.sensor_rate_hz = {rate} would have \
                         {ticks} ticks, more than rhi's limit of {most} \
                         (rhi_core::limits::MAX_TRIAL_TICKS)"
                    ),
                });
            }
        }
        Ok(())
    }

    /// The world keys that every trial sets itself (from its condition, the grid and the
    /// trial protocol): a value other than the default would be silently overridden, so
    /// it is rejected with the key to use instead.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming the `world.` key and the key to use.
    fn check_per_trial_keys(&self) -> Result<(), ExperimentError> {
        let default = WorldConfig::default();
        let w = &self.world;
        let set_per_trial = |key: &str, value: String, instead: &str| ExperimentError::Config {
            key: format!("world.{key}"),
            value,
            reason: format!("is set by every trial of an experiment; use {instead}"),
        };
        if w.seed != default.seed {
            return Err(set_per_trial(
                "seed",
                w.seed.to_string(),
                "grid.first_seed (compare.first_seed; --seed on the command line)",
            ));
        }
        if w.fake_arm.distance_cm != default.fake_arm.distance_cm {
            return Err(set_per_trial(
                "fake_arm.distance_cm",
                w.fake_arm.distance_cm.to_string(),
                "grid.distances_cm (compare.distances_cm; --distance-cm for `rhi trial`)",
            ));
        }
        if w.fake_arm.side != default.fake_arm.side {
            return Err(set_per_trial(
                "fake_arm.side",
                crate::serde_name(&w.fake_arm.side),
                "grid.sides (compare.side; --side for `rhi trial`)",
            ));
        }
        if w.experimenter.synchrony != default.experimenter.synchrony {
            return Err(set_per_trial(
                "experimenter.synchrony",
                crate::serde_name(&w.experimenter.synchrony),
                "grid.synchrony (compare.synchrony; --synchrony for `rhi trial`)",
            ));
        }
        if w.experimenter.start_s != default.experimenter.start_s {
            return Err(set_per_trial(
                "experimenter.start_s",
                w.experimenter.start_s.to_string(),
                "trial.settle_s (stroking starts when the settle phase ends)",
            ));
        }
        if let Some(stop) = w.experimenter.stop_s {
            return Err(set_per_trial(
                "experimenter.stop_s",
                stop.to_string(),
                "trial.readout = \"localisation\" (the stroking stops when its stimulation ends)",
            ));
        }
        Ok(())
    }

    /// The estimator of a trial with reading `reading` ([`ExperimentConfig::estimator_for`])
    /// and the parameter overrides `params`, validated.
    ///
    /// # Errors
    /// [`ExperimentError::Core`] if the overridden configuration is invalid.
    pub fn estimator_with(
        &self,
        reading: VisuoTactile,
        params: &EstimatorParams,
    ) -> Result<EstimatorConfig, ExperimentError> {
        let mut e = self.estimator_for(reading);
        params.apply(&mut e);
        e.validate()?;
        Ok(e)
    }

    /// The estimator of a trial with visuo-tactile reading `reading`.
    ///
    /// The fitted values of a preset belong to a reading (`data/presets.toml`, the
    /// [`crate::presets`]): where the configuration still holds the
    /// preset's values for its own reading, a trial of the other reading gets the preset's
    /// values for that one. Values set by the user (any a1 or b1 other than the preset's) are
    /// kept as they are.
    pub fn estimator_for(&self, reading: VisuoTactile) -> EstimatorConfig {
        let mut e = self.estimator.clone();
        if reading == e.visuo_tactile {
            return e;
        }
        let own = crate::presets::estimator(&self.preset, e.visuo_tactile);
        let other = crate::presets::estimator(&self.preset, reading);
        if let (Ok(own), Ok(other)) = (own, other)
            && own.a1 == e.a1
            && own.b1 == e.b1
        {
            e.a1 = other.a1;
            e.b1 = other.b1;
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
    /// [`ExperimentError::Io`] if the file cannot be read; [`ExperimentError::Config`] naming the file and
    /// the key for anything wrong in it.
    pub fn from_toml_file(path: &Path, preset: &str) -> Result<Self, ExperimentError> {
        let text = read_text(path)?;
        Self::from_toml_str(&text, preset, &path.display().to_string())
    }

    /// [`ExperimentConfig::from_toml_file`] on text; `origin` names it in errors.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `origin` and the key.
    pub fn from_toml_str(text: &str, preset: &str, origin: &str) -> Result<Self, ExperimentError> {
        let in_file = |key: String, value: String, reason: String| ExperimentError::Config {
            key: format!("{origin}: {key}"),
            value,
            reason,
        };
        // 1. The schema: unknown keys and wrong types, named by their line, their dotted
        //    key and the text of the value (or key) toml points at.
        let schema = toml::Deserializer::parse(text)
            .map_err(|e| (None, e))
            .and_then(|de| {
                serde_path_to_error::deserialize::<_, Self>(de).map_err(|e| {
                    let path = e.path().to_string();
                    (Some(path).filter(|p| p != "."), e.into_inner())
                })
            });
        schema.map_err(|(path, e)| {
            let (key, value) = located(text, path, &e);
            in_file(key, value, e.message().to_owned())
        })?;
        // 2. The values: the file's keys over the preset's.
        let user: toml::Table = toml::from_str(text)
            .map_err(|e| in_file("file".to_owned(), String::new(), e.message().to_owned()))?;
        let preset = match user.get("preset") {
            Some(toml::Value::String(p)) => p.clone(),
            _ => preset.to_owned(),
        };
        // The schema above has checked the reading's name.
        let reading = user
            .get("estimator")
            .and_then(|e| e.get("visuo_tactile"))
            .and_then(|v| v.clone().try_into::<VisuoTactile>().ok());
        let base = Self::with_preset_for(&preset, reading).map_err(|e| {
            let key = if reading.is_some() {
                "estimator.visuo_tactile"
            } else {
                "preset"
            };
            in_file(key.to_owned(), preset.clone(), e.to_string())
        })?;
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
            ExperimentError::Config { key, value, reason } => in_file(key, value, reason),
            other => in_file("file".to_owned(), String::new(), other.to_string()),
        })?;
        Ok(config)
    }
}

/// Where in `text` a TOML error `e` is: `line N: KEY` (`path`, the dotted key serde was
/// reading, else the key of the line toml points at, under its `[table]`), and the text
/// toml points at (the value or key, at most 80 characters).
fn located(text: &str, path: Option<String>, e: &toml::de::Error) -> (String, String) {
    let span = e
        .span()
        .map(|s| s.start.min(text.len())..s.end.min(text.len()));
    // 1-based: the newlines before the span's start, plus one.
    let line = span
        .as_ref()
        .map(|s| text[..s.start].matches('\n').count() + 1);
    let key = path
        .or_else(|| span.as_ref().map(|s| key_of_line(text, s.start)))
        .filter(|k| !k.is_empty())
        .unwrap_or_else(|| "(the file's top level)".to_owned());
    let value = span
        .and_then(|s| text.get(s))
        .map(|v| {
            let v = v.trim();
            match v.char_indices().nth(80) {
                Some((cut, _)) => format!("{}…", &v[..cut]),
                None => v.to_owned(),
            }
        })
        .unwrap_or_default();
    let key = match line {
        Some(l) => format!("line {l}: {key}"),
        None => key,
    };
    (key, value)
}

/// The dotted key of the line holding byte `at` of `text`: its `[table]` header (the last
/// one above it) and the part of the line before `=`, as written.
fn key_of_line(text: &str, at: usize) -> String {
    let start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let end = text[at..].find('\n').map_or(text.len(), |i| at + i);
    let table = text[..start]
        .lines()
        .map(str::trim)
        .rev()
        .find(|l| l.starts_with('['))
        .map(|h| h.trim_matches(|c| c == '[' || c == ']').trim().to_owned());
    let line = text[start..end].trim();
    let own = if line.starts_with('[') {
        return line
            .trim_matches(|c| c == '[' || c == ']')
            .trim()
            .to_owned();
    } else {
        line.split_once('=').map_or(line, |(k, _)| k).trim()
    };
    match table {
        Some(t) if !t.is_empty() && !own.is_empty() => format!("{t}.{own}"),
        Some(t) if !t.is_empty() => t,
        _ => own.to_owned(),
    }
}

/// The text of the input file `path` (a study file, a human table).
///
/// # Errors
/// [`ExperimentError::Io`] naming the file when it cannot be read;
/// [`ExperimentError::Config`] naming the file and the line when it is not UTF-8 text
/// (the value says at which byte).
pub fn read_text(path: &Path) -> Result<String, ExperimentError> {
    let bytes = std::fs::read(path).map_err(|source| ExperimentError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        ExperimentError::Config {
            key: format!("{}: line {line}", path.display()),
            value: format!("byte {at}"),
            reason: "is not UTF-8 text (save the file as UTF-8)".to_owned(),
        }
    })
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
