//! Does a fit hang on an instant? χ² against Table I as the trial's length moves across a
//! stroke cycle.
//!
//! The humans' trials are not phase-locked to the 2 s stroke, while a read-out at the
//! trial's last step reads the drift at one phase of the stroke cycle (SPEC.md note 7).
//! So a fit that holds only at 12 s holds at an instant. [`chi2_by_length`] evaluates the
//! lab's estimator (both readings: each its preset's fit) on the calibration's worlds
//! with `trial.duration_s` set to each length, the rest of the configuration (the
//! read-out included) as it is; a phase-robust fit stays within Δχ² ≤ 2 of its best
//! over one cycle.

use rhi_core::fe::VisuoTactile;
use rhi_sim::cancel::Cancel;
use serde::{Deserialize, Serialize};

use crate::calibrate::{CalibrationOptions, CalibrationWorlds, chi2, evaluate};
use crate::human::HumanDrift;
use crate::readout::Readout;
use crate::{ExperimentError, Lab};

/// The default lengths: 11 … 13 s in steps of 0.25 s (one stroke cycle of 2 s around the
/// paper's 12 s).
pub fn default_lengths_s() -> Vec<f64> {
    (0..=8).map(|i| 11.0 + 0.25 * f64::from(i)).collect()
}

/// χ² of one reading at one trial length.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhaseRow {
    /// The preset of the lab's configuration.
    pub preset: String,
    /// The visuo-tactile reading.
    pub reading: VisuoTactile,
    /// The read-out.
    pub readout: Readout,
    /// b1 and a1 of the reading.
    pub b1: f64,
    /// See `b1`.
    pub a1: f64,
    /// The trial's length, s.
    pub duration_s: f64,
    /// χ² against the human table.
    pub chi2: f64,
    /// χ² − the smallest χ² of this reading over the lengths.
    pub delta_chi2: f64,
}

/// χ² of the lab's estimator against `human` at each of `lengths_s` (module
/// documentation), for each of `readings`, on the calibration's worlds of `calibration`
/// (its seeds). `progress` is called once per length.
///
/// # Errors
/// [`ExperimentError::Config`] naming `phase.lengths_s` for no length or a length not
/// longer than the settle phase; errors of the trials; [`ExperimentError::Cancelled`].
pub fn chi2_by_length(
    lab: &Lab,
    human: &[HumanDrift],
    lengths_s: &[f64],
    readings: &[VisuoTactile],
    calibration: &CalibrationOptions,
    progress: &(dyn Fn() + Sync),
    cancel: &Cancel,
) -> Result<Vec<PhaseRow>, ExperimentError> {
    if lengths_s.is_empty() {
        return Err(ExperimentError::config(
            "phase.lengths_s",
            "[]",
            "needs at least one trial length",
        ));
    }
    let settle = lab.config().trial.settle_s;
    if let Some(t) = lengths_s
        .iter()
        .find(|t| !(t.is_finite() && **t > settle && **t <= 3600.0))
    {
        return Err(ExperimentError::config(
            "phase.lengths_s",
            t,
            format!("a trial length must be in ({settle}, 3600] s (after the settle phase)"),
        ));
    }
    let mut rows = Vec::new();
    for &t in lengths_s {
        cancel.check()?;
        let mut config = lab.config().clone();
        config.trial.duration_s = t;
        let at = lab.with_config(config)?;
        let worlds = CalibrationWorlds::new(&at, calibration.seeds, calibration.first_seed)?;
        for &reading in readings {
            let estimator = at.config().estimator_for(reading);
            let points = evaluate(&at, &worlds, &estimator, human)?;
            rows.push(PhaseRow {
                preset: at.config().preset.clone(),
                reading,
                readout: at.config().trial.readout,
                b1: estimator.b1,
                a1: estimator.a1,
                duration_s: t,
                chi2: chi2(&points),
                delta_chi2: f64::NAN,
            });
        }
        progress();
    }
    for &reading in readings {
        let best = rows
            .iter()
            .filter(|r| r.reading == reading)
            .map(|r| r.chi2)
            .fold(f64::INFINITY, f64::min);
        for r in rows.iter_mut().filter(|r| r.reading == reading) {
            r.delta_chi2 = r.chi2 - best;
        }
    }
    Ok(rows)
}
