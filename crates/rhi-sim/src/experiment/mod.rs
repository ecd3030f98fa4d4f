//! The experiment of SPEC.md §4: trials, sweeps, calibration, and the human data they are
//! compared with.
//!
//! Data flows one way: [`ExperimentConfig`] → [`Lab`] (the world and the learned g_v) →
//! [`Lab::run_trial`] per [`Condition`] → [`TrialRow`]s → [`summarise`] / CSV / JSON.

pub mod calibrate;
pub mod compare;
pub mod config;
pub mod human;
pub mod params;
pub mod runner;
pub mod sweep;

pub use compare::{
    Account, CompareConfig, CompareRow, CompareSummary, bimodality_coefficient, compare,
    intermediate_fraction, summarise_compare,
};
pub use config::{Condition, ExperimentConfig, Grid, ROBOT_DISTANCES_CM, TrialConfig};
pub use human::{HumanDrift, table1};
pub use params::{EstimatorParams, SWEEPABLE, parameter_name};
pub use runner::{Lab, StepRecord, Stream, TrialOptions, TrialOutcome, TrialRow};
pub use sweep::{Summary, describe, mean_sd, summarise, sweep, write_csv, write_json};

/// The serde name of a value (e.g. `"sync"` for [`Synchrony::Synchronous`]), as the
/// tables and logs write it.
///
/// [`Synchrony::Synchronous`]: crate::experimenter::Synchrony::Synchronous
pub fn serde_name<T: serde::Serialize>(value: &T) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::String(s)) => s,
        Ok(other) => other.to_string(),
        Err(_) => "?".to_owned(),
    }
}
