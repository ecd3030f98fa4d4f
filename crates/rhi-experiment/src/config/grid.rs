//! The `[grid]` table: the conditions of `rhi sweep` and `rhi replicate` (SPEC.md §4).

use crate::ExperimentError;
use crate::params::{EstimatorParams, parameter_name};
use rhi_core::fe::{Modality, VisuoTactile};
use rhi_sim::experimenter::Synchrony;
use rhi_sim::fake_arm::Side;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The largest distance between the real and the fake hand a condition may have, cm: far
/// beyond any drift (SPEC.md §5.4: below 1 mm at 100 cm) and within the camera's view.
pub const MAX_DISTANCE_CM: f64 = 500.0;

/// The smallest distance a condition may have, cm: below a millimetre the two hands
/// coincide for the camera (1 px ≈ 2 mm there) and the relative drift (drift / distance)
/// means nothing.
pub const MIN_DISTANCE_CM: f64 = 0.1;

/// Checks a condition's distance, the one rule every entry point shares (study files,
/// `rhi trial --distance-cm`, Python's `run_trial` and condition tables): finite, in
/// [[`MIN_DISTANCE_CM`], [`MAX_DISTANCE_CM`]] cm.
///
/// # Errors
/// [`ExperimentError::Config`] naming `key` and the value.
pub fn check_distance_cm(key: &str, distance_cm: f64) -> Result<(), ExperimentError> {
    if distance_cm.is_finite() && (MIN_DISTANCE_CM..=MAX_DISTANCE_CM).contains(&distance_cm) {
        Ok(())
    } else {
        Err(ExperimentError::Config {
            key: key.to_owned(),
            value: distance_cm.to_string(),
            reason: format!("every distance must be in [{MIN_DISTANCE_CM}, {MAX_DISTANCE_CM}] cm"),
        })
    }
}

/// Checks the trials of a study against [`rhi_core::limits::MAX_TRIALS`] before any
/// condition is built (`rhi sweep` with `seeds = 1000000000000` used to abort the process
/// while listing them).
///
/// # Errors
/// [`ExperimentError::Config`] naming `key` (the seeds, the usual culprit) and stating the count
/// and the limit.
pub fn check_trial_count(key: &str, seeds: u64, trials: u128) -> Result<(), ExperimentError> {
    let limit = rhi_core::limits::MAX_TRIALS;
    if trials <= u128::from(limit) {
        return Ok(());
    }
    Err(ExperimentError::Config {
        key: key.to_owned(),
        value: seeds.to_string(),
        reason: format!(
            "the study would run {trials} trials, more than rhi's limit of {limit} \
             (rhi_core::limits::MAX_TRIALS); split it into several studies"
        ),
    })
}

/// Refuses a list of distances that names one twice: its trials would be run twice and
/// counted twice in every mean of the summaries.
///
/// # Errors
/// [`ExperimentError::Config`] naming `key`, the value and both positions.
pub fn check_no_duplicates(key: &str, values: &[f64]) -> Result<(), ExperimentError> {
    for (j, v) in values.iter().enumerate() {
        if let Some(i) = values[..j].iter().position(|u| u == v) {
            return Err(ExperimentError::Config {
                key: key.to_owned(),
                value: v.to_string(),
                reason: format!(
                    "is listed twice (at positions {i} and {j}); each distance once, with \
                     more seeds for more trials"
                ),
            });
        }
    }
    Ok(())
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

impl Condition {
    /// The paper's stimulation at `distance_cm`: the fake arm on the medial side, both
    /// modalities, the likelihood reading, the lab's estimator parameters.
    #[must_use]
    pub fn medial_both(distance_cm: f64, synchrony: Synchrony, seed: u64) -> Self {
        Self {
            distance_cm,
            side: Side::Medial,
            modality: Modality::Both,
            synchrony,
            variant: VisuoTactile::Likelihood,
            seed,
            params: EstimatorParams::default(),
        }
    }
}

/// The condition in words, for error messages and progress bars: `distance 15 cm, medial,
/// both, synchronous, likelihood, seed 1` and the overridden parameters.
impl std::fmt::Display for Condition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let params = self.params.describe();
        write!(
            f,
            "distance {} cm, {}, {}, {}, {}, seed {}{}{}",
            self.distance_cm,
            crate::serde_name(&self.side),
            crate::serde_name(&self.modality),
            crate::serde_name(&self.synchrony),
            crate::serde_name(&self.variant),
            self.seed,
            if params.is_empty() { "" } else { ", " },
            params
        )
    }
}

impl Condition {
    /// Checks what the condition itself holds (its distance, [`check_distance_cm`]); the
    /// estimator overrides are checked against the lab's configuration when the trial's
    /// estimator is built.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `distance_cm`.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        check_distance_cm("distance_cm", self.distance_cm)
    }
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
    /// Seeds per combination. Default 10. The grid's trials in all (every list's length,
    /// the parameter sets and the seeds multiplied) may be at most
    /// [`rhi_core::limits::MAX_TRIALS`] (one million).
    pub seeds: u64,
    /// First seed. Default 1.
    pub first_seed: u64,
    /// Estimator parameters to sweep, each with its values (`[grid.params]` in a study
    /// file: `b1 = [30.0, 64.5, 90.0]`; a key may also be written `"estimator.b1"`).
    /// Every combination of the values is run (keys in alphabetical order, the first
    /// varying slowest) for every combination of the lists above. Sweepable:
    /// every [`Param`](rhi_core::fe::Param) (a1, b1, a2, b2, lambda, sigma_x, sigma_p,
    /// sigma_v, sigma_vt; a variance is one value for all its components); `world.*`,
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
    /// [`ExperimentError::Config`] naming the key.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        let empty = |key: &str| ExperimentError::Config {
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
            return Err(ExperimentError::Config {
                key: "grid.seeds".to_owned(),
                value: "0".to_owned(),
                reason: "must be at least 1".to_owned(),
            });
        }
        for &d in &self.distances_cm {
            check_distance_cm("grid.distances_cm", d)?;
        }
        check_no_duplicates("grid.distances_cm", &self.distances_cm)?;
        check_trial_count("grid.seeds", self.seeds, self.trial_count())?;
        let mut seen: Vec<rhi_core::fe::Param> = Vec::new();
        for (key, values) in &self.params {
            let name = parameter_name(key)?;
            let at = format!("grid.params.{key}");
            if seen.contains(&name) {
                return Err(ExperimentError::Config {
                    key: at,
                    value: String::new(),
                    reason: format!("parameter `{name}` is given twice"),
                });
            }
            seen.push(name);
            if values.is_empty() {
                return Err(ExperimentError::Config {
                    key: at,
                    value: "[]".to_owned(),
                    reason: "must not be empty".to_owned(),
                });
            }
            if let Some(v) = values.iter().find(|v| !v.is_finite()) {
                return Err(ExperimentError::Config {
                    key: at,
                    value: v.to_string(),
                    reason: "every value must be finite".to_owned(),
                });
            }
        }
        Ok(())
    }

    /// The number of trials (conditions) of the grid: the product of its lists' lengths,
    /// the number of parameter sets and the seeds, computed without overflow (and
    /// without building the conditions).
    pub fn trial_count(&self) -> u128 {
        let param_sets = self
            .params
            .values()
            .fold(1u128, |acc, v| acc.saturating_mul(v.len().max(1) as u128));
        [
            self.distances_cm.len(),
            self.sides.len(),
            self.modalities.len(),
            self.synchrony.len(),
            self.variants.len(),
        ]
        .iter()
        .fold(param_sets, |acc, &len| acc.saturating_mul(len as u128))
        .saturating_mul(u128::from(self.seeds))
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
