//! The paper's replication (what `rhi replicate` and `python -m rhi report` run): the
//! configuration's grid, its summary per condition, and the comparison with Table I, with
//! the files they are written to.

use crate::human::{HumanDrift, table1};
use crate::output::{write_csv, write_json};
use crate::results::ResultDir;
use crate::runner::{Lab, TrialRow};
use crate::sweep::{Summary, summarise, sweep_with};
use crate::tables::{ComparisonRow, comparison, robot_reference};
use rhi_sim::SimError;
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
    /// [`SimError::Io`] naming the file.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, SimError> {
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
    /// [`SimError::Io`] naming the file.
    pub fn write_into(&self, dir: &mut ResultDir) -> Result<Vec<PathBuf>, SimError> {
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
pub fn replicate(lab: &Lab, progress: &(dyn Fn() + Sync)) -> Result<Replication, SimError> {
    replicate_with(lab, &|_, _| progress(), &Cancel::never())
}

/// [`replicate`] through [`sweep_with`]: each finished row goes to `on_row`, and the run
/// stops once `cancel` is set.
///
/// # Errors
/// [`SimError::Cancelled`]; otherwise as [`replicate`].
pub fn replicate_with(
    lab: &Lab,
    on_row: &(dyn Fn(usize, &TrialRow) + Sync),
    cancel: &Cancel,
) -> Result<Replication, SimError> {
    let conditions = lab.config().grid.conditions();
    let rows = sweep_with(lab, &conditions, on_row, cancel)?;
    Ok(Replication::of(lab, rows, &table1()))
}
