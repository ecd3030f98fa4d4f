//! The human proprioceptive drift of the paper's Table I, the target of the calibration
//! and the comparison of `rhi replicate`.

use rhi_sim::SimError;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The paper's Table I as shipped with the project (`data/table1_proprioceptive_drift.csv`).
pub const TABLE1_CSV: &str = include_str!("../data/table1_proprioceptive_drift.csv");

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

/// Parses a Table-I-shaped CSV (`distance_cm,mean_mm,std_mm,df,t,p`).
pub fn parse_table(text: &str, origin: &str) -> Result<Vec<HumanDrift>, SimError> {
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let mut rows = Vec::new();
    for (i, record) in reader.deserialize::<HumanDrift>().enumerate() {
        let row = record.map_err(|e| SimError::Config {
            key: format!("{origin}: row {}", i + 2),
            value: String::new(),
            reason: e.to_string(),
        })?;
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(SimError::Config {
            key: origin.to_owned(),
            value: String::new(),
            reason: "the table has no rows".to_owned(),
        });
    }
    Ok(rows)
}

/// The paper's Table I (six distance conditions, 15–40 cm).
pub fn table1() -> Vec<HumanDrift> {
    // The shipped table is parsed by a test; failing here would be a build defect.
    parse_table(TABLE1_CSV, "data/table1_proprioceptive_drift.csv").unwrap_or_default()
}

/// Reads a Table-I-shaped CSV from a file.
pub fn read_table(path: &std::path::Path) -> Result<Vec<HumanDrift>, SimError> {
    let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
        path: PathBuf::from(path),
        source,
    })?;
    parse_table(&text, &path.display().to_string())
}
