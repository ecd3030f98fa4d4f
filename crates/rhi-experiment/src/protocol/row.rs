//! The trial table's row.

use serde::{Deserialize, Serialize};

use crate::params::EstimatorParams;
use crate::readout::Readout;
use rhi_core::fe::Modality;

/// One row of the result table: the outcome of one trial.
///
/// Its columns (CSV, JSON, Python) are what serde writes of it ([`crate::rows`]): the
/// fields in order, the overridden estimator parameters ([`TrialRow::params`]) as one
/// column each right after `seed` (none without a parameter sweep).
///
/// Equality is column by column, with a NaN equal to a NaN (a value that does not exist:
/// `illusion_index` without a felt touch, `visual_drift_cm` without the rubber hand's
/// latent), so that the same trial twice compares equal.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrialRow {
    /// Distance between the real and the fake end-effector, cm.
    pub distance_cm: f64,
    /// The fake arm's side.
    pub side: rhi_sim::fake_arm::Side,
    /// The modality of the stimulation phase.
    pub modality: Modality,
    /// Synchronous or asynchronous stroking.
    pub synchrony: rhi_sim::experimenter::Synchrony,
    /// The visuo-tactile reading.
    pub variant: rhi_core::fe::VisuoTactile,
    /// The trial's seed.
    pub seed: u64,
    /// The estimator parameters this trial overrode (a model-parameter sweep).
    #[serde(flatten)]
    pub params: EstimatorParams,
    /// Drift of the estimated end-effector toward the fake arm at the end of the trial, cm
    /// (SPEC.md §4: horizontal, along the direction toward the fake arm; positive = toward).
    pub drift_cm: f64,
    /// `drift_cm / distance_cm`.
    pub relative_drift: f64,
    /// Largest |x̂ − x| over the estimated joints at the end of the settle phase, rad.
    pub settle_error_rad: f64,
    /// Tactile onsets (skin) during the trial.
    pub tactile_onsets: u32,
    /// Visual touch onsets (the fake arm's brush) during the trial.
    pub visual_onsets: u32,
    /// Trial length, s (the world's: under the localisation read-out with its
    /// localisation phases).
    pub duration_s: f64,
    /// How `drift_cm` was read ([`Readout`]).
    #[serde(default)]
    pub readout: Readout,
    /// The robot illusion index (SPEC.md §4): the mean over the stimulation's steps with a
    /// felt touch of g_t / (a1·a2) = exp(−b1·‖g_v(x̂) − o_v‖²)·exp(−b2·δ²), in [0, 1]: how
    /// plausible the model finds it that the touch it feels is the one it sees. NaN when
    /// no touch was felt during the stimulation (or a1·a2 = 0).
    #[serde(
        default = "crate::rows::nan",
        deserialize_with = "crate::rows::nan_if_null"
    )]
    pub illusion_index: f64,
    /// Visual drift, cm (SPEC.md §4, "Visual drift"): the rubber hand's estimate r̂
    /// back-projected onto the fake hand's horizontal plane, minus the true fake hand,
    /// along the direction toward the real arm (positive = toward the real arm), read as
    /// `drift_cm` is (`readout`: under `localisation` post − pre). NaN without the rubber
    /// hand's latent (`estimator.rubber_hand` unset: the paper's model has none).
    #[serde(
        default = "crate::rows::nan",
        deserialize_with = "crate::rows::nan_if_null"
    )]
    pub visual_drift_cm: f64,
    /// The b1 the trial's estimator ran with: the preset's fit for the trial's reading, or
    /// the value set (a study file, an override), 1/(normalised image unit)².
    #[serde(
        default = "crate::rows::nan",
        deserialize_with = "crate::rows::nan_if_null"
    )]
    pub estimator_b1: f64,
    /// The a1 the trial's estimator ran with (as `estimator_b1`).
    #[serde(
        default = "crate::rows::nan",
        deserialize_with = "crate::rows::nan_if_null"
    )]
    pub estimator_a1: f64,
}

impl PartialEq for TrialRow {
    /// Column by column ([`crate::rows::same_row`]), a NaN equal to a NaN.
    fn eq(&self, other: &Self) -> bool {
        crate::rows::same_row(self, other)
    }
}
