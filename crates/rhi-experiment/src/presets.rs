//! The estimator presets (SPEC.md §1) are data: [`PRESETS_TOML`] (`data/presets.toml`),
//! read once. Each is the paper's estimator ([`EstimatorConfig::paper`]) with the preset's
//! keys laid over it and, for each visuo-tactile reading, the b1 and a1 `rhi calibrate`
//! fitted for that reading (with its χ² against Table I). A preset fitted under a read-out
//! sets it as the trial's default.
//!
//! Adding a preset: a table in `data/presets.toml`; nothing else.

use std::collections::BTreeMap;
use std::sync::OnceLock;

use rhi_core::fe::{EstimatorConfig, VisuoTactile};
use serde::Deserialize;

use crate::ExperimentError;
use crate::readout::Readout;

/// The presets' file, as shipped.
pub const PRESETS_TOML: &str = include_str!("../data/presets.toml");

/// The preset every configuration starts from unless it names another: `calibrated`'s
/// fit under the cycle-mean read-out, which it sets. Its fit does not hang on the instant
/// a trial ends (`rhi calibrate --phase`: χ² within 0.65 of its best over trial lengths
/// 11 … 13 s), as the humans' trials are not phase-locked to the stroke; `calibrated`'s
/// `end` fit rises by up to 15 within that stroke cycle.
pub const DEFAULT_PRESET: &str = "calibrated-cycle-mean";

/// A fit of the visuo-tactile likelihood's width and amplitude for one reading.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fit {
    /// b1, 1/(normalised image unit)².
    pub b1: f64,
    /// a1, dimensionless.
    pub a1: f64,
    /// Its χ² against Table I's six means (weighted by their standard errors), as
    /// `rhi calibrate` printed it.
    pub chi2: f64,
}

/// One preset.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Preset {
    /// Its name (the table's key).
    #[serde(skip)]
    pub name: String,
    /// What it is, in a line.
    pub description: String,
    /// The read-out it was fitted under, which it sets as the trial's default; `None`:
    /// the default read-out.
    #[serde(default)]
    pub readout: Option<Readout>,
    /// Estimator keys common to both readings, over the paper's.
    #[serde(default)]
    estimator: toml::Table,
    /// The fit for the likelihood reading.
    #[serde(default)]
    likelihood: Option<Fit>,
    /// The fit for the gated-fusion reading.
    #[serde(default)]
    gated_fusion: Option<Fit>,
}

impl Preset {
    /// The fit for `reading`, if the preset has one (`paper` has none: its values are the
    /// printed ones for both readings).
    #[must_use]
    pub fn fit(&self, reading: VisuoTactile) -> Option<&Fit> {
        match reading {
            VisuoTactile::Likelihood => self.likelihood.as_ref(),
            VisuoTactile::GatedFusion => self.gated_fusion.as_ref(),
        }
    }

    /// Whether the preset holds fitted values (for either reading).
    #[must_use]
    pub fn is_fitted(&self) -> bool {
        self.likelihood.is_some() || self.gated_fusion.is_some()
    }

    /// The estimator of this preset with reading `reading`: the paper's, the preset's
    /// common keys over it, and the reading's fit.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `preset` if the preset is fitted but not for
    /// `reading`, or if its keys do not make a valid estimator.
    pub fn estimator(&self, reading: VisuoTactile) -> Result<EstimatorConfig, ExperimentError> {
        let bad = |reason: String| ExperimentError::config("preset", &self.name, reason);
        let mut table = toml::Table::try_from(EstimatorConfig::paper())
            .map_err(|e| bad(format!("the paper's estimator as TOML: {e}")))?;
        for (key, value) in &self.estimator {
            table.insert(key.clone(), value.clone());
        }
        let mut e: EstimatorConfig = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| bad(format!("its [estimator] keys: {e}")))?;
        e.visuo_tactile = reading;
        match self.fit(reading) {
            Some(fit) => {
                e.b1 = fit.b1;
                e.a1 = fit.a1;
            }
            None if self.is_fitted() => {
                return Err(bad(format!(
                    "has no fit for the {} reading (fit it with `rhi calibrate --preset paper \
                     --reading {}`)",
                    crate::serde_name(&reading),
                    crate::serde_name(&reading).replace('_', "-"),
                )));
            }
            None => {}
        }
        e.validate().map_err(|err| bad(err.to_string()))?;
        Ok(e)
    }
}

/// Every preset, in the file's order of names (sorted), parsed once.
///
/// # Errors
/// [`ExperimentError::Config`] naming `presets` if the shipped file does not parse (a test
/// checks that it does).
pub fn all() -> Result<&'static [Preset], ExperimentError> {
    static PRESETS: OnceLock<Result<Vec<Preset>, String>> = OnceLock::new();
    PRESETS
        .get_or_init(|| {
            let tables: BTreeMap<String, Preset> =
                toml::from_str(PRESETS_TOML).map_err(|e| e.to_string())?;
            Ok(tables
                .into_iter()
                .map(|(name, mut p)| {
                    p.name = name;
                    p
                })
                .collect())
        })
        .as_deref()
        .map_err(|e| ExperimentError::config("presets", "data/presets.toml", e.clone()))
}

/// The names of the presets, sorted.
///
/// # Errors
/// As [`all`].
pub fn names() -> Result<Vec<&'static str>, ExperimentError> {
    Ok(all()?.iter().map(|p| p.name.as_str()).collect())
}

/// The preset `name`.
///
/// # Errors
/// [`ExperimentError::Config`] naming `preset` for an unknown name (listing the known
/// ones).
pub fn get(name: &str) -> Result<&'static Preset, ExperimentError> {
    let presets = all()?;
    presets.iter().find(|p| p.name == name).ok_or_else(|| {
        ExperimentError::config(
            "preset",
            name,
            format!(
                "unknown preset; known: {}",
                presets
                    .iter()
                    .map(|p| p.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )
    })
}

/// The estimator of preset `name` with reading `reading` ([`Preset::estimator`]).
///
/// # Errors
/// As [`get`] and [`Preset::estimator`].
pub fn estimator(name: &str, reading: VisuoTactile) -> Result<EstimatorConfig, ExperimentError> {
    get(name)?.estimator(reading)
}
