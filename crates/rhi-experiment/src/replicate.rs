//! The paper's replication (what `rhi replicate` and `python -m rhi report` run): the
//! configuration's grid, its summary per condition, and the comparison with Table I, with
//! the files they are written to.

use crate::human::{HumanDrift, table1};
use crate::output::{write_csv, write_json};
use crate::runner::{Lab, TrialRow};
use crate::sweep::{Summary, summarise, sweep};
use crate::tables::{ComparisonRow, comparison, robot_reference};
use rhi_sim::SimError;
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
}

/// Runs every condition of `lab`'s grid ([`sweep`]) and builds the tables against the
/// paper's Table I. `progress` is called once per finished trial.
///
/// # Errors
/// The first failing trial's error, prefixed by its condition.
pub fn replicate(lab: &Lab, progress: &(dyn Fn() + Sync)) -> Result<Replication, SimError> {
    let conditions = lab.config().grid.conditions();
    let rows = sweep(lab, &conditions, progress)?;
    Ok(Replication::of(lab, rows, &table1()))
}
