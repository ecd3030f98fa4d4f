//! The paper's replication (what `rhi replicate` and `python -m rhi report` run): the
//! configuration's grid, its summary per condition, and the comparison with Table I, with
//! the files they are written to.

use crate::ExperimentError;
use crate::Lab;
use crate::human::{HumanDrift, table1};
use crate::output::{write_csv, write_json};
use crate::protocol::TrialRow;
use crate::results::ResultDir;
use crate::sweep::{Summary, summarise, sweep_with};
use crate::tables::{ComparisonRow, comparison, robot_reference};
use rhi_sim::cancel::Cancel;
use std::path::{Path, PathBuf};

/// The tables of a replication.
#[derive(Debug, Clone, PartialEq)]
pub struct Replication {
    /// One row per trial of the grid, in the grid's order.
    pub rows: Vec<TrialRow>,
    /// Mean ± SD per condition ([`summarise`]).
    pub summaries: Vec<Summary>,
    /// The robot (synchronous, every modality, the configuration's reading) against the
    /// human drift, per distance ([`comparison`]).
    pub comparison: Vec<ComparisonRow>,
}

/// The files [`Replication::write`] writes, in order.
pub const REPLICATION_FILES: [&str; 6] = [
    "trials.csv",
    "trials.json",
    "summary.csv",
    "summary.json",
    "comparison.csv",
    "comparison.json",
];

impl Replication {
    /// The tables of `rows` (trials of `lab`'s grid), compared with `human`.
    #[must_use]
    pub fn of(lab: &Lab, rows: Vec<TrialRow>, human: &[HumanDrift]) -> Self {
        let summaries = summarise(&rows);
        let variant = lab.config().estimator.visuo_tactile;
        let comparison = comparison(human, &robot_reference(&summaries, variant));
        Self {
            rows,
            summaries,
            comparison,
        }
    }

    /// Writes [`REPLICATION_FILES`] into `dir` (which must exist) and returns their paths.
    ///
    /// # Errors
    /// [`ExperimentError::Io`] naming the file.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, ExperimentError> {
        let path = |name: &str| dir.join(name);
        write_csv(&self.rows, &path("trials.csv"))?;
        write_json(&self.rows, &path("trials.json"))?;
        write_csv(&self.summaries, &path("summary.csv"))?;
        write_json(&self.summaries, &path("summary.json"))?;
        write_csv(&self.comparison, &path("comparison.csv"))?;
        write_json(&self.comparison, &path("comparison.json"))?;
        Ok(REPLICATION_FILES.iter().map(|f| path(f)).collect())
    }

    /// Writes [`REPLICATION_FILES`] into a result folder (atomically, listed in its
    /// manifest): the same bytes as [`Replication::write`].
    ///
    /// # Errors
    /// [`ExperimentError::Io`] naming the file.
    pub fn write_into(&self, dir: &mut ResultDir) -> Result<Vec<PathBuf>, ExperimentError> {
        let [
            trials_csv,
            trials_json,
            summary_csv,
            summary_json,
            comparison_csv,
            comparison_json,
        ] = REPLICATION_FILES;
        Ok(vec![
            dir.write_csv(trials_csv, &self.rows)?,
            dir.write_json(trials_json, &self.rows)?,
            dir.write_csv(summary_csv, &self.summaries)?,
            dir.write_json(summary_json, &self.summaries)?,
            dir.write_csv(comparison_csv, &self.comparison)?,
            dir.write_json(comparison_json, &self.comparison)?,
        ])
    }
}

/// Runs every condition of `lab`'s grid ([`sweep`]) and builds the tables against the
/// paper's Table I. `progress` is called once per finished trial.
///
/// # Errors
/// The first failing trial's error, prefixed by its condition.
pub fn replicate(lab: &Lab, progress: &(dyn Fn() + Sync)) -> Result<Replication, ExperimentError> {
    replicate_with(lab, &|_, _| progress(), &Cancel::never())
}

/// [`replicate`] through [`sweep_with`]: each finished row goes to `on_row`, and the run
/// stops once `cancel` is set.
///
/// # Errors
/// [`ExperimentError::Cancelled`]; otherwise as [`replicate`].
pub fn replicate_with(
    lab: &Lab,
    on_row: &(dyn Fn(usize, &TrialRow) + Sync),
    cancel: &Cancel,
) -> Result<Replication, ExperimentError> {
    let conditions = lab.config().grid.conditions();
    let rows = sweep_with(lab, &conditions, on_row, cancel)?;
    Ok(Replication::of(lab, rows, &table1()))
}

/// The distances of the paper's near-distance claim, cm: the paper
/// reports a larger robot drift at 10 cm than at 15 cm; 5 cm shows the trend below.
pub const NEAR_DISTANCES_CM: [f64; 3] = [5.0, 10.0, 15.0];

/// What the paper says of the near distances, printed beside the robot's numbers.
pub const NEAR_CLAIM: &str = "the paper: the robot's drift is larger at 10 cm than at 15 cm";

/// The robot's drift at one of [`NEAR_DISTANCES_CM`]: synchronous, every modality on, the
/// configuration's reading, side and read-out, over the grid's seeds.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NearDistance {
    /// Distance, cm.
    pub distance_cm: f64,
    /// Estimator preset.
    pub preset: String,
    /// How the drift was read.
    pub readout: crate::Readout,
    /// Trials (seeds).
    pub n: usize,
    /// Mean drift over the seeds, cm.
    pub drift_mean_cm: f64,
    /// Sample standard deviation, cm.
    pub drift_sd_cm: f64,
}

/// The paper's near-distance claim on `rows`: the drift at 10 cm minus that at 15 cm with
/// its Welch standard error ([`crate::verdict::Difference::of_means`]); `None` without both
/// distances.
#[must_use]
pub fn near_difference(rows: &[NearDistance]) -> Option<crate::verdict::Difference> {
    let at = |d: f64| rows.iter().find(|r| r.distance_cm == d);
    let (a, b) = (at(10.0)?, at(15.0)?);
    Some(crate::verdict::Difference::of_means(
        (a.drift_mean_cm, a.drift_sd_cm, a.n),
        (b.drift_mean_cm, b.drift_sd_cm, b.n),
    ))
}

/// Runs the near-distance trials of `lab` ([`NEAR_DISTANCES_CM`] × the grid's seeds, the
/// first side, synchronous, modality `both`, the configuration's reading) and returns one
/// row per distance. Measured, not tuned: nothing here depends on the claim.
///
/// # Errors
/// [`ExperimentError::Cancelled`]; the first failing trial's error.
pub fn near_distances(lab: &Lab, cancel: &Cancel) -> Result<Vec<NearDistance>, ExperimentError> {
    let config = lab.config();
    let grid = &config.grid;
    let side = grid.sides.first().copied().unwrap_or_default();
    let conditions: Vec<crate::Condition> = NEAR_DISTANCES_CM
        .iter()
        .flat_map(|&distance_cm| {
            (0..grid.seeds).map(move |k| crate::Condition {
                distance_cm,
                side,
                modality: rhi_core::fe::Modality::Both,
                synchrony: rhi_sim::experimenter::Synchrony::Synchronous,
                variant: config.estimator.visuo_tactile,
                seed: grid.first_seed.wrapping_add(k),
                params: Default::default(),
            })
        })
        .collect();
    let rows = sweep_with(lab, &conditions, &|_, _| {}, cancel)?;
    Ok(NEAR_DISTANCES_CM
        .iter()
        .map(|&d| {
            let drifts: Vec<f64> = rows
                .iter()
                .filter(|r| r.distance_cm == d)
                .map(|r| r.drift_cm)
                .collect();
            let (mean, sd) = crate::sweep::mean_sd(&drifts);
            NearDistance {
                distance_cm: d,
                preset: config.preset.clone(),
                readout: config.trial.readout,
                n: drifts.len(),
                drift_mean_cm: mean,
                drift_sd_cm: sd,
            }
        })
        .collect())
}
