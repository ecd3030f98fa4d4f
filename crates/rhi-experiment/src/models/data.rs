//! The human data a model comparison is fitted to: a Table-I-shaped summary (a mean, SD
//! and n per distance) or per-participant drifts (`participant, distance_cm, synchrony,
//! drift_cm`, long format), in cm.

use std::collections::BTreeMap;
use std::path::Path;

use rhi_core::stats::SampleSummary;
use rhi_sim::experimenter::Synchrony;
use serde::{Deserialize, Serialize};

use crate::ExperimentError;
use crate::human::{HumanDrift, parse_checked_csv, read_with};

/// One row of a per-participant CSV (long format; other columns are ignored).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParticipantRow {
    /// The participant's identifier.
    pub participant: String,
    /// Distance between the real and the rubber hand, cm.
    pub distance_cm: f64,
    /// Synchrony of the stroking (`synchronous`/`sync`, `asynchronous`/`async`).
    pub synchrony: Synchrony,
    /// The participant's proprioceptive drift toward the rubber hand, cm.
    pub drift_cm: f64,
}

impl ParticipantRow {
    fn check(&self) -> Result<(), (&'static str, String, &'static str)> {
        if self.participant.trim().is_empty() {
            return Err(("participant", String::new(), "must not be empty"));
        }
        if crate::config::check_distance_cm("distance_cm", self.distance_cm).is_err() {
            return Err((
                "distance_cm",
                self.distance_cm.to_string(),
                "must be a distance in [0.1, 500] cm",
            ));
        }
        if !self.drift_cm.is_finite() {
            return Err(("drift_cm", self.drift_cm.to_string(), "must be finite"));
        }
        Ok(())
    }
}

/// Parses a per-participant CSV (`participant, distance_cm, synchrony, drift_cm`); every
/// row is checked, errors name the file, row and column.
///
/// # Errors
/// [`ExperimentError::Config`] naming the row and column.
pub fn parse_participants(
    text: &str,
    origin: &str,
) -> Result<Vec<ParticipantRow>, ExperimentError> {
    parse_checked_csv(
        text,
        origin,
        "the per-participant table has no rows",
        ParticipantRow::check,
    )
}

/// Reads a per-participant CSV ([`parse_participants`]).
///
/// # Errors
/// [`ExperimentError::Io`] naming the file; as [`parse_participants`].
pub fn read_participants(path: &Path) -> Result<Vec<ParticipantRow>, ExperimentError> {
    read_with(path, parse_participants)
}

/// One participant's drifts, one entry per distance of the [`Observations`] (`None`: not
/// measured or excluded).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Participant {
    /// The identifier.
    pub id: String,
    /// Drift per distance, cm.
    pub drift_cm: Vec<Option<f64>>,
}

/// The data of a model comparison (module documentation), in cm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Observations {
    /// The distances, cm, ascending.
    pub distances_cm: Vec<f64>,
    /// Per distance: sample mean, SD and n, cm.
    pub summaries: Vec<SampleSummary>,
    /// The participants, when the data are per participant (synchronous rows only).
    pub participants: Option<Vec<Participant>>,
    /// Asynchronous rows of a per-participant file, not used (the rivals are fitted to
    /// the synchronous drift).
    pub asynchronous_rows_ignored: usize,
}

impl Observations {
    /// A Table-I-shaped summary (mm) as observations in cm.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `human` for an empty table or a repeated
    /// distance.
    pub fn from_table(rows: &[HumanDrift]) -> Result<Self, ExperimentError> {
        let mut sorted: Vec<&HumanDrift> = rows.iter().collect();
        sorted.sort_by(|a, b| a.distance_cm.total_cmp(&b.distance_cm));
        if sorted.is_empty() {
            return Err(ExperimentError::config(
                "human",
                "[]",
                "the table has no rows",
            ));
        }
        if let Some(w) = sorted
            .windows(2)
            .find(|w| w[0].distance_cm == w[1].distance_cm)
        {
            return Err(ExperimentError::config(
                "human",
                format!("{} cm", w[0].distance_cm),
                "a distance appears twice in the table",
            ));
        }
        Ok(Self {
            distances_cm: sorted.iter().map(|h| h.distance_cm).collect(),
            summaries: sorted
                .iter()
                .map(|h| SampleSummary {
                    mean: h.mean_mm / 10.0,
                    sd: h.std_mm / 10.0,
                    n: h.n(),
                })
                .collect(),
            participants: None,
            asynchronous_rows_ignored: 0,
        })
    }

    /// Per-participant rows as observations: the synchronous rows, one drift per
    /// participant and distance.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `participants` when a participant has two
    /// synchronous rows at one distance, no synchronous row is left, or a distance has
    /// fewer than two participants.
    pub fn from_participants(rows: &[ParticipantRow]) -> Result<Self, ExperimentError> {
        let sync: Vec<&ParticipantRow> = rows
            .iter()
            .filter(|r| r.synchrony == Synchrony::Synchronous)
            .collect();
        let ignored = rows.len() - sync.len();
        let mut distances: Vec<f64> = sync.iter().map(|r| r.distance_cm).collect();
        distances.sort_by(f64::total_cmp);
        distances.dedup();
        if distances.is_empty() {
            return Err(ExperimentError::config(
                "participants",
                format!("{} rows", rows.len()),
                "no synchronous rows: the rivals are fitted to the synchronous drift",
            ));
        }
        let mut by_id: BTreeMap<&str, Vec<Option<f64>>> = BTreeMap::new();
        for r in &sync {
            let j = distances
                .iter()
                .position(|d| *d == r.distance_cm)
                .unwrap_or_default();
            let slot = by_id
                .entry(r.participant.as_str())
                .or_insert_with(|| vec![None; distances.len()]);
            if slot[j].is_some() {
                return Err(ExperimentError::config(
                    "participants",
                    format!("{} at {} cm", r.participant, r.distance_cm),
                    "two synchronous rows of one participant at one distance",
                ));
            }
            slot[j] = Some(r.drift_cm);
        }
        let participants: Vec<Participant> = by_id
            .into_iter()
            .map(|(id, drift_cm)| Participant {
                id: id.to_owned(),
                drift_cm,
            })
            .collect();
        let summaries = (0..distances.len())
            .map(|j| {
                let values: Vec<f64> = participants.iter().filter_map(|p| p.drift_cm[j]).collect();
                SampleSummary::of(&values)
            })
            .collect::<Vec<_>>();
        if let Some((j, _)) = summaries.iter().enumerate().find(|(_, s)| s.n < 2) {
            return Err(ExperimentError::config(
                "participants",
                format!("{} cm", distances[j]),
                "a distance needs at least two participants",
            ));
        }
        Ok(Self {
            distances_cm: distances,
            summaries,
            participants: Some(participants),
            asynchronous_rows_ignored: ignored,
        })
    }

    /// The number of observations a BIC counts: Σ n over the distances (participant ×
    /// distance drifts; the summary likelihood is the raw data's up to a constant).
    pub fn n_obs(&self) -> usize {
        self.summaries.iter().map(|s| s.n as usize).sum()
    }

    /// Whether the data are per participant.
    pub fn per_participant(&self) -> bool {
        self.participants.is_some()
    }
}
