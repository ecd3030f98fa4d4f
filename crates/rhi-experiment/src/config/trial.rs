//! The `[trial]` table: the protocol of one trial (SPEC.md §4).

use crate::ExperimentError;
use crate::readout::{LocalisationConfig, Readout, ReadoutAccumulator, Timing};
use serde::{Deserialize, Serialize};

/// The trial protocol (SPEC.md §4). Every field says its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrialConfig {
    /// Whole trial length, s, settle phase included. Default 12 (the paper's figure). At
    /// most 3600 s and [`rhi_core::limits::MAX_TRIAL_TICKS`] sensor ticks.
    pub duration_s: f64,
    /// Settle phase without touch at the start of the trial, s; the estimator uses
    /// proprioception only, so that every condition starts its stimulation from the same
    /// converged belief. Stimulation starts at this time. Default 5.
    pub settle_s: f64,
    /// Initial error of the belief on every estimated joint, rad (x̂₀ = x + error).
    /// Default 0.2.
    pub initial_error_rad: f64,
    /// How the drift is read. Default `end`.
    pub readout: Readout,
    /// The window of [`Readout::CycleMean`], s; `None`: one stroke period
    /// (`world.experimenter.stroke.period_s`), or the whole stimulation if that is
    /// shorter ([`TrialConfig::cycle_window`]). Default `None`.
    pub cycle_window_s: Option<f64>,
    /// The localisations of [`Readout::Localisation`].
    pub localisation: LocalisationConfig,
}

impl Default for TrialConfig {
    fn default() -> Self {
        Self {
            duration_s: 12.0,
            settle_s: 5.0,
            initial_error_rad: 0.2,
            readout: Readout::End,
            cycle_window_s: None,
            localisation: LocalisationConfig::default(),
        }
    }
}

impl TrialConfig {
    /// Checks the ranges.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming the key.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        let bad = |key: &str, value: f64, reason: &str| ExperimentError::Config {
            key: format!("trial.{key}"),
            value: value.to_string(),
            reason: reason.to_owned(),
        };
        if !(self.duration_s.is_finite() && self.duration_s > 0.0 && self.duration_s <= 3600.0) {
            return Err(bad("duration_s", self.duration_s, "must be in (0, 3600] s"));
        }
        if !(self.settle_s.is_finite() && self.settle_s >= 0.0 && self.settle_s < self.duration_s) {
            return Err(bad("settle_s", self.settle_s, "must be in [0, duration_s)"));
        }
        if !self.initial_error_rad.is_finite() || self.initial_error_rad.abs() > 1.5 {
            return Err(bad(
                "initial_error_rad",
                self.initial_error_rad,
                "must be finite and at most 1.5 rad in magnitude",
            ));
        }
        if let Some(w) = self.cycle_window_s
            && !(w.is_finite() && w > 0.0 && w <= self.duration_s - self.settle_s)
        {
            return Err(bad(
                "cycle_window_s",
                w,
                "must be in (0, duration_s − settle_s]: a window inside the stimulation",
            ));
        }
        let l = &self.localisation;
        if !(1..=1000).contains(&l.count) {
            return Err(bad(
                "localisation.count",
                f64::from(l.count),
                "must be between 1 and 1000",
            ));
        }
        if !(l.spacing_s.is_finite() && l.spacing_s > 0.0 && l.spacing_s <= 600.0) {
            return Err(bad(
                "localisation.spacing_s",
                l.spacing_s,
                "must be in (0, 600] s",
            ));
        }
        if !(l.delay_s.is_finite() && l.delay_s >= 0.0 && l.delay_s <= 3600.0) {
            return Err(bad(
                "localisation.delay_s",
                l.delay_s,
                "must be in [0, 3600] s",
            ));
        }
        if self.world_duration_s() > 7200.0 {
            return Err(bad(
                "localisation",
                self.world_duration_s(),
                "the trial with its localisation phases must last at most 7200 s",
            ));
        }
        Ok(())
    }

    /// The trial's timing under its read-out ([`Timing`]: the one place that says what
    /// the read-out does to the protocol).
    #[must_use]
    pub fn timing(&self) -> Timing<'_> {
        Timing {
            readout: self.readout,
            duration_s: self.duration_s,
            settle_s: self.settle_s,
            cycle_window_s: self.cycle_window_s,
            localisation: &self.localisation,
        }
    }

    /// The stimulation's length, s ([`Timing::stimulation_s`]).
    #[must_use]
    pub fn stimulation_s(&self) -> f64 {
        self.timing().stimulation_s()
    }

    /// The window of [`Readout::CycleMean`], s ([`Timing::cycle_window`]).
    #[must_use]
    pub fn cycle_window(&self, period_s: f64) -> f64 {
        self.timing().cycle_window(period_s)
    }

    /// When the stimulation starts, s of world time ([`Timing::stimulation_start_s`]).
    #[must_use]
    pub fn stimulation_start_s(&self) -> f64 {
        self.timing().stimulation_start_s()
    }

    /// When the stroking stops, s of world time ([`Timing::stimulation_stop_s`]).
    #[must_use]
    pub fn stimulation_stop_s(&self) -> Option<f64> {
        self.timing().stimulation_stop_s()
    }

    /// How long the world runs, s ([`Timing::world_duration_s`]).
    #[must_use]
    pub fn world_duration_s(&self) -> f64 {
        self.timing().world_duration_s()
    }

    /// The times of the localisations, s of world time ([`Timing::localisation_times_s`]).
    #[must_use]
    pub fn localisation_times_s(&self) -> (Vec<f64>, Vec<f64>) {
        self.timing().localisation_times_s()
    }

    /// What the read-out averages at estimator step `dt_s` with stroke period `period_s`.
    #[must_use]
    pub fn readout_accumulator(&self, dt_s: f64, period_s: f64) -> ReadoutAccumulator {
        self.timing().accumulator(dt_s, period_s)
    }
}
