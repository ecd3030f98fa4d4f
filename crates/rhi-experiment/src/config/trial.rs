//! The `[trial]` table: the protocol of one trial (SPEC.md §4).

use crate::ExperimentError;
use serde::{Deserialize, Serialize};

/// How a trial's drift is read (SPEC.md §4, "Read-outs").
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Readout {
    /// The drift at the trial's last step (the paper's figure; near the peak of a stroke
    /// with the default timing).
    #[default]
    End,
    /// The mean drift over the last `cycle_window_s` of the stimulation (default one
    /// stroke period).
    CycleMean,
    /// The human protocol: `localisation.count` localisations before the stimulation and
    /// as many after it, the stroking stopped (no touch, no seen touch) and
    /// `localisation.delay_s` after the last stroke; drift = mean post − mean pre.
    Localisation,
}

/// The localisations of [`Readout::Localisation`]. Every field says its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LocalisationConfig {
    /// Localisations per phase (before and after the stimulation). Default 10, as the
    /// paper's participants.
    pub count: u32,
    /// Time between two localisations of a phase, s. Default 2.
    pub spacing_s: f64,
    /// Time from the end of the stimulation (when the stroking stops) to the first
    /// post-stimulation localisation, s. Default 2 (one stroke period).
    pub delay_s: f64,
}

impl Default for LocalisationConfig {
    fn default() -> Self {
        Self {
            count: 10,
            spacing_s: 2.0,
            delay_s: 2.0,
        }
    }
}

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

    /// The stimulation's length, s: `duration_s − settle_s` for every read-out.
    pub fn stimulation_s(&self) -> f64 {
        self.duration_s - self.settle_s
    }

    /// The window of [`Readout::CycleMean`], s, given the stroke period `period_s`:
    /// `cycle_window_s`, or one stroke period when unset, at most the stimulation (a
    /// stimulation shorter than a period is averaged whole, never the settle phase).
    pub fn cycle_window(&self, period_s: f64) -> f64 {
        self.cycle_window_s
            .unwrap_or(period_s)
            .min(self.stimulation_s())
    }

    /// Length of one localisation phase, s (`count × spacing_s`).
    pub fn localisation_phase_s(&self) -> f64 {
        f64::from(self.localisation.count) * self.localisation.spacing_s
    }

    /// When the stimulation starts, s of world time: after the settle phase, and under
    /// [`Readout::Localisation`] after the pre-stimulation localisations.
    pub fn stimulation_start_s(&self) -> f64 {
        match self.readout {
            Readout::Localisation => self.settle_s + self.localisation_phase_s(),
            _ => self.settle_s,
        }
    }

    /// When the stroking stops (no stroke starts after it), s of world time; `None` for
    /// the read-outs that stroke to the end.
    pub fn stimulation_stop_s(&self) -> Option<f64> {
        match self.readout {
            Readout::Localisation => Some(self.stimulation_start_s() + self.stimulation_s()),
            _ => None,
        }
    }

    /// How long the world runs, s: `duration_s`, and under [`Readout::Localisation`] the
    /// pre-stimulation phase, the delay and the post-stimulation phase as well.
    pub fn world_duration_s(&self) -> f64 {
        match self.readout {
            Readout::Localisation => {
                self.duration_s
                    + self.localisation_phase_s()
                    + self.localisation.delay_s
                    + self.localisation_phase_s()
            }
            _ => self.duration_s,
        }
    }

    /// The times of the localisations, s of world time: (before, after) the stimulation.
    pub fn localisation_times_s(&self) -> (Vec<f64>, Vec<f64>) {
        let l = &self.localisation;
        let pre0 = self.settle_s;
        let post0 = self.stimulation_stop_s().unwrap_or(self.duration_s) + l.delay_s;
        let at = |t0: f64| -> Vec<f64> {
            (0..l.count)
                .map(|i| t0 + f64::from(i) * l.spacing_s)
                .collect()
        };
        (at(pre0), at(post0))
    }
}
