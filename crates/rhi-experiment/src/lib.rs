//! rhi-experiment: the protocol layer of rhi (SPEC.md §4) — configuration and study
//! files, conditions, the trial runner, sweeps, calibration, the fusion-vs-selection
//! comparison, the human data of Table I, and every table with its CSV/JSON writers.
//!
//! It depends on [`rhi_core`] (the estimator, causal inference) and [`rhi_sim`] (the world
//! alone); the facade `rhi`, its command and the Python bindings depend on it.
//!
//! Data flows one way: [`ExperimentConfig`] → [`Lab`] (the world and the learned g_v) →
//! [`Lab::run_trial`] per [`Condition`] (every trial runs on the one driver of
//! [`protocol`]) → [`TrialRow`]s → [`summarise`] / CSV / JSON.

pub mod bootstrap;
pub mod cache;
pub mod calibrate;
pub mod compare;
pub mod config;
pub mod design;
pub mod error;
pub mod human;
mod lab;
pub mod models;
pub mod output;
pub mod params;
pub mod phase;
pub mod presets;
pub mod profile;
pub mod protocol;
pub mod readout;
pub mod region;
pub mod replicate;
pub mod results;
pub mod rows;
pub mod sweep;
pub mod tables;
pub mod timecourse;
pub mod verdict;

pub use cache::{DEFAULT_STREAM_CACHE_BYTES, StreamCache, StreamCacheStats};
pub use compare::{
    CompareRow, CompareSummary, bimodality_coefficient, compare, compare_with,
    intermediate_fraction, summarise_compare,
};
pub use config::{
    Account, ActionTrialConfig, CompareConfig, Condition, ExperimentConfig, Grid,
    LocalisationConfig, MAX_DISTANCE_CM, MIN_DISTANCE_CM, ROBOT_DISTANCES_CM, Readout, Saturation,
    TrialConfig, check_distance_cm,
};
pub use error::ExperimentError;
pub use human::{HumanDrift, table1};
pub use lab::Lab;
pub use output::{write_csv, write_json};
pub use params::{EstimatorParams, SWEEPABLE, parameter_name};
pub use protocol::{
    ActionRow, ActionStep, ClosedLoopOutcome, DEFAULT_IMAGE_RATE_HZ, KeepLive, ReachGoal,
    ReachOptions, ReachOutcome, StepWorld, TrialOptions, TrialOutcome, TrialRecord, TrialRow,
    end_effector_force,
};
pub use replicate::{
    NEAR_CLAIM, NEAR_DISTANCES_CM, NearDistance, REPLICATION_FILES, Replication, near_distances,
    replicate, replicate_with,
};
pub use results::{Journal, MANIFEST_FILE, Manifest, ResultDir, config_hash};
pub use rhi_sim::cancel::Cancel;
pub use sweep::{
    Conditions, GridConditions, Listed, StreamKey, Subset, Summariser, Summary, mean_sd,
    plan_chunks, stream_groups, summarise, sweep, sweep_closed_loop, sweep_each, sweep_into,
    sweep_set, sweep_with,
};

/// The serde name of a value (e.g. `"synchronous"` for [`Synchrony::Synchronous`]), as the
/// tables and logs write it.
///
/// [`Synchrony::Synchronous`]: rhi_sim::experimenter::Synchrony::Synchronous
pub fn serde_name<T: serde::Serialize>(value: &T) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::String(s)) => s,
        Ok(other) => other.to_string(),
        Err(_) => "?".to_owned(),
    }
}
