//! The human proprioceptive drift of the paper's Table I, the target of the calibration
//! and the comparison of `rhi replicate`.

use crate::ExperimentError;
use serde::{Deserialize, Serialize};

/// The paper's Table I as shipped with the project (`data/table1_proprioceptive_drift.csv`).
pub const TABLE1_CSV: &str = include_str!("../data/table1_proprioceptive_drift.csv");

/// The human visual drift the paper reports, mm: only in its text ("The visual drift was
/// only significantly different from zero in the 30cm distance condition (M: 14.01, SD:
/// 29.72, p < .01)"), for 30 cm; the other conditions are not given (not significant).
/// The direction of the sign is not stated. `(distance_cm, mean_mm, sd_mm)`.
pub const HUMAN_VISUAL_DRIFT_MM: [(f64, f64, f64); 1] = [(30.0, 14.01, 29.72)];

/// The human visual drift at `distance_cm` ([`HUMAN_VISUAL_DRIFT_MM`]), cm: mean and SD;
/// `None` where the paper gives none.
pub fn human_visual_drift_cm(distance_cm: f64) -> Option<(f64, f64)> {
    HUMAN_VISUAL_DRIFT_MM
        .iter()
        .find(|(d, _, _)| *d == distance_cm)
        .map(|&(_, mean, sd)| (mean / 10.0, sd / 10.0))
}

/// One row of Table I: the human proprioceptive drift in one distance condition.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HumanDrift {
    /// Distance between the real and the rubber hand, cm.
    pub distance_cm: f64,
    /// Mean proprioceptive drift toward the rubber hand, mm.
    pub mean_mm: f64,
    /// Standard deviation of the drift across participants, mm.
    pub std_mm: f64,
    /// Degrees of freedom of the one-sample t-test (participants − 1).
    pub df: u32,
    /// The printed t value.
    pub t: f64,
    /// The printed two-sided p value.
    pub p: f64,
}

impl HumanDrift {
    /// Number of participants in the condition (df + 1).
    pub fn n(&self) -> u32 {
        self.df + 1
    }
    /// Standard error of the mean drift, mm.
    pub fn sem_mm(&self) -> f64 {
        self.std_mm / f64::from(self.n()).sqrt()
    }
    /// Mean drift divided by the distance (dimensionless), as in the paper's relative-drift panel.
    pub fn relative_drift(&self) -> f64 {
        self.mean_mm / 10.0 / self.distance_cm
    }
}

impl HumanDrift {
    /// What a row must hold for the calibration and the comparison to mean anything: a
    /// distance in [0.1, 500] cm, a finite mean, a finite positive SD and at least one degree
    /// of freedom. Returns the column, its value and why it is wrong.
    fn check(&self) -> Result<(), (&'static str, String, &'static str)> {
        if crate::config::check_distance_cm("distance_cm", self.distance_cm).is_err() {
            return Err((
                "distance_cm",
                self.distance_cm.to_string(),
                "must be a distance in [0.1, 500] cm",
            ));
        }
        if !self.mean_mm.is_finite() {
            return Err(("mean_mm", self.mean_mm.to_string(), "must be finite"));
        }
        if !(self.std_mm.is_finite() && self.std_mm > 0.0) {
            return Err((
                "std_mm",
                self.std_mm.to_string(),
                "must be finite and > 0 (it weights the fit)",
            ));
        }
        if self.df == 0 {
            return Err(("df", "0".to_owned(), "needs at least one degree of freedom"));
        }
        Ok(())
    }
}

/// Parses a Table-I-shaped CSV (`distance_cm,mean_mm,std_mm,df,t,p`); every row is
/// checked (a NaN mean, a zero SD, … are rejected naming the row and the column).
pub fn parse_table(text: &str, origin: &str) -> Result<Vec<HumanDrift>, ExperimentError> {
    parse_checked_csv(text, origin, "the table has no rows", HumanDrift::check)
}

/// A check of one CSV row: the column, its value and why it is wrong.
pub(crate) type RowCheck<T> = fn(&T) -> Result<(), (&'static str, String, &'static str)>;

/// The rows of a CSV with a header, each checked by `check`; errors name the file
/// (`origin`), the row (counting the header as row 1) and the column; no rows at all is
/// `empty`.
pub(crate) fn parse_checked_csv<T: serde::de::DeserializeOwned>(
    text: &str,
    origin: &str,
    empty: &str,
    check: RowCheck<T>,
) -> Result<Vec<T>, ExperimentError> {
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let mut rows = Vec::new();
    for (i, record) in reader.deserialize::<T>().enumerate() {
        let at = || format!("{origin}: row {}", i + 2);
        let row = record.map_err(|e| ExperimentError::Config {
            key: at(),
            value: String::new(),
            reason: e.to_string(),
        })?;
        check(&row).map_err(|(column, value, reason)| ExperimentError::Config {
            key: format!("{}, column {column}", at()),
            value,
            reason: reason.to_owned(),
        })?;
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(ExperimentError::Config {
            key: origin.to_owned(),
            value: String::new(),
            reason: empty.to_owned(),
        });
    }
    Ok(rows)
}

/// The text of `path`, parsed by `parse` with the path as its origin.
pub(crate) fn read_with<T>(
    path: &std::path::Path,
    parse: fn(&str, &str) -> Result<T, ExperimentError>,
) -> Result<T, ExperimentError> {
    let text = crate::config::read_text(path)?;
    parse(&text, &path.display().to_string())
}

/// The paper's Table I (six distance conditions, 15–40 cm).
pub fn table1() -> Vec<HumanDrift> {
    // The shipped table is parsed by a test; failing here would be a build defect.
    parse_table(TABLE1_CSV, "data/table1_proprioceptive_drift.csv").unwrap_or_default()
}

/// Reads a Table-I-shaped CSV from a file.
pub fn read_table(path: &std::path::Path) -> Result<Vec<HumanDrift>, ExperimentError> {
    read_with(path, parse_table)
}

/// The human table a study is fitted to: the Table-I-shaped CSV at `path`
/// ([`read_table`]), or without one the paper's Table I ([`table1`]).
///
/// # Errors
/// As [`read_table`].
pub fn table_or_table1(path: Option<&std::path::Path>) -> Result<Vec<HumanDrift>, ExperimentError> {
    path.map_or_else(|| Ok(table1()), read_table)
}
