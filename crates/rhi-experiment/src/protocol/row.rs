//! The trial table's row.

use serde::{Deserialize, Serialize};

use crate::params::EstimatorParams;
use crate::readout::Readout;
use crate::rows::same_f64;
use rhi_core::fe::Modality;

/// One row of the result table: the outcome of one trial.
///
/// Serialised (CSV, JSON) as flat columns in the order of the fields, the overridden
/// estimator parameters ([`TrialRow::params`]) as one column each right after `seed`
/// (none without a parameter sweep).
///
/// Equality is field by field, with a NaN equal to a NaN (a value that does not exist:
/// `illusion_index` without a felt touch, `visual_drift_cm` without the rubber hand's
/// latent), so that the same trial twice compares equal.
#[derive(Debug, Clone, Deserialize)]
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
}

impl PartialEq for TrialRow {
    fn eq(&self, other: &Self) -> bool {
        // Exhaustive on purpose: a new field fails to compile here.
        let TrialRow {
            distance_cm,
            side,
            modality,
            synchrony,
            variant,
            seed,
            params,
            drift_cm,
            relative_drift,
            settle_error_rad,
            tactile_onsets,
            visual_onsets,
            duration_s,
            readout,
            illusion_index,
            visual_drift_cm,
        } = self;
        same_f64(*distance_cm, other.distance_cm)
            && *side == other.side
            && *modality == other.modality
            && *synchrony == other.synchrony
            && *variant == other.variant
            && *seed == other.seed
            && *params == other.params
            && same_f64(*drift_cm, other.drift_cm)
            && same_f64(*relative_drift, other.relative_drift)
            && same_f64(*settle_error_rad, other.settle_error_rad)
            && *tactile_onsets == other.tactile_onsets
            && *visual_onsets == other.visual_onsets
            && same_f64(*duration_s, other.duration_s)
            && *readout == other.readout
            && same_f64(*illusion_index, other.illusion_index)
            && same_f64(*visual_drift_cm, other.visual_drift_cm)
    }
}

impl Serialize for TrialRow {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut s = serializer.serialize_struct("TrialRow", 20)?;
        self.serialize_fields(&mut s)?;
        s.end()
    }
}

impl TrialRow {
    /// The row's columns into a struct serializer, in order (for a table that extends the
    /// trial table, e.g. the closed-loop trial's `ActionRow`).
    pub(crate) fn serialize_fields<S: serde::ser::SerializeStruct>(
        &self,
        s: &mut S,
    ) -> Result<(), S::Error> {
        // Exhaustive on purpose: a new field fails to compile here.
        let TrialRow {
            distance_cm,
            side,
            modality,
            synchrony,
            variant,
            seed,
            params,
            drift_cm,
            relative_drift,
            settle_error_rad,
            tactile_onsets,
            visual_onsets,
            duration_s,
            readout,
            illusion_index,
            visual_drift_cm,
        } = self;
        s.serialize_field("distance_cm", distance_cm)?;
        s.serialize_field("side", side)?;
        s.serialize_field("modality", modality)?;
        s.serialize_field("synchrony", synchrony)?;
        s.serialize_field("variant", variant)?;
        s.serialize_field("seed", seed)?;
        params.serialize_fields(s)?;
        s.serialize_field("drift_cm", drift_cm)?;
        s.serialize_field("relative_drift", relative_drift)?;
        s.serialize_field("settle_error_rad", settle_error_rad)?;
        s.serialize_field("tactile_onsets", tactile_onsets)?;
        s.serialize_field("visual_onsets", visual_onsets)?;
        s.serialize_field("duration_s", duration_s)?;
        s.serialize_field("readout", readout)?;
        s.serialize_field("illusion_index", illusion_index)?;
        s.serialize_field("visual_drift_cm", visual_drift_cm)?;
        Ok(())
    }
}
