//! How a trial's drift is read (SPEC.md §4 "Read-outs"), in one place: the [`Readout`]
//! and its names, the protocol's timing under each read-out ([`Timing`]: when the
//! stimulation starts and stops, how long the world runs, when the localisations are),
//! what the read-out averages ([`ReadoutAccumulator`]) and the line that says how a table's
//! drift was read ([`Timing::describe`]).
//!
//! Adding a read-out: a variant here, its arms in [`Timing`] and [`ReadoutAccumulator`],
//! and its name in [`Readout::ALL`]; the command line, study files and Python parse it by
//! its serde name.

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

impl Readout {
    /// Every read-out, in the order of the tables.
    pub const ALL: [Readout; 3] = [Readout::End, Readout::CycleMean, Readout::Localisation];

    /// Its name, as study files, tables and logs write it (`end`, `cycle_mean`,
    /// `localisation`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Readout::End => "end",
            Readout::CycleMean => "cycle_mean",
            Readout::Localisation => "localisation",
        }
    }
}

impl std::fmt::Display for Readout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Readout {
    type Err = String;

    /// By its name; `-` may stand for `_` (`cycle-mean`, as the command line writes it).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let name = s.replace('-', "_");
        Readout::ALL
            .into_iter()
            .find(|r| r.name() == name)
            .ok_or_else(|| {
                format!(
                    "unknown read-out `{s}`: one of {}",
                    Readout::ALL.map(Readout::name).join(", ")
                )
            })
    }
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

/// A trial's timing under its read-out: what the `[trial]` table's times mean for the
/// world, the stroking and the localisations.
#[derive(Debug, Clone, Copy)]
pub struct Timing<'a> {
    /// The read-out.
    pub readout: Readout,
    /// `trial.duration_s`: settle phase and stimulation, s.
    pub duration_s: f64,
    /// `trial.settle_s`, s.
    pub settle_s: f64,
    /// `trial.cycle_window_s`.
    pub cycle_window_s: Option<f64>,
    /// `trial.localisation`.
    pub localisation: &'a LocalisationConfig,
}

impl Timing<'_> {
    /// The stimulation's length, s: `duration_s − settle_s` for every read-out.
    #[must_use]
    pub fn stimulation_s(&self) -> f64 {
        self.duration_s - self.settle_s
    }

    /// The window of [`Readout::CycleMean`], s, given the stroke period `period_s`:
    /// `cycle_window_s`, or one stroke period when unset, at most the stimulation (a
    /// stimulation shorter than a period is averaged whole, never the settle phase).
    #[must_use]
    pub fn cycle_window(&self, period_s: f64) -> f64 {
        self.cycle_window_s
            .unwrap_or(period_s)
            .min(self.stimulation_s())
    }

    /// Length of one localisation phase, s (`count × spacing_s`).
    #[must_use]
    pub fn localisation_phase_s(&self) -> f64 {
        f64::from(self.localisation.count) * self.localisation.spacing_s
    }

    /// When the stimulation starts, s of world time: after the settle phase, and under
    /// [`Readout::Localisation`] after the pre-stimulation localisations.
    #[must_use]
    pub fn stimulation_start_s(&self) -> f64 {
        match self.readout {
            Readout::Localisation => self.settle_s + self.localisation_phase_s(),
            Readout::End | Readout::CycleMean => self.settle_s,
        }
    }

    /// When the stroking stops (no stroke starts after it), s of world time; `None` for
    /// the read-outs that stroke to the end.
    #[must_use]
    pub fn stimulation_stop_s(&self) -> Option<f64> {
        match self.readout {
            Readout::Localisation => Some(self.stimulation_start_s() + self.stimulation_s()),
            Readout::End | Readout::CycleMean => None,
        }
    }

    /// How long the world runs, s: `duration_s`, and under [`Readout::Localisation`] the
    /// pre-stimulation phase, the delay and the post-stimulation phase as well.
    #[must_use]
    pub fn world_duration_s(&self) -> f64 {
        match self.readout {
            Readout::Localisation => {
                self.duration_s
                    + self.localisation_phase_s()
                    + self.localisation.delay_s
                    + self.localisation_phase_s()
            }
            Readout::End | Readout::CycleMean => self.duration_s,
        }
    }

    /// The times of the localisations, s of world time: (before, after) the stimulation.
    #[must_use]
    pub fn localisation_times_s(&self) -> (Vec<f64>, Vec<f64>) {
        let l = self.localisation;
        let pre0 = self.settle_s;
        let post0 = self.stimulation_stop_s().unwrap_or(self.duration_s) + l.delay_s;
        let at = |t0: f64| -> Vec<f64> {
            (0..l.count)
                .map(|i| t0 + f64::from(i) * l.spacing_s)
                .collect()
        };
        (at(pre0), at(post0))
    }

    /// One line saying how the drift was read, for the printed tables (`period_s`: the
    /// stroke period).
    #[must_use]
    pub fn describe(&self, period_s: f64) -> String {
        match self.readout {
            Readout::End => format!(
                "read-out: end (the drift at the trial's last step, {} s)",
                self.duration_s
            ),
            Readout::CycleMean => format!(
                "read-out: cycle_mean (mean drift over the last {} s of the stimulation)",
                self.cycle_window(period_s)
            ),
            Readout::Localisation => format!(
                "read-out: localisation (mean of {n} localisations {sp} s apart from {d} s after \
                 the stroking stops − mean of {n} before the stimulation; fake arm covered \
                 outside it)",
                n = self.localisation.count,
                sp = self.localisation.spacing_s,
                d = self.localisation.delay_s
            ),
        }
    }

    /// What the read-out averages, by world time, at estimator step `dt_s` (half a step of
    /// slack on the times, against rounding) with the stroke period `period_s`.
    #[must_use]
    pub fn accumulator(&self, dt_s: f64, period_s: f64) -> ReadoutAccumulator {
        let slack = 0.5 * dt_s;
        let (pre, post) = match self.readout {
            Readout::Localisation => self.localisation_times_s(),
            Readout::End | Readout::CycleMean => (Vec::new(), Vec::new()),
        };
        let shift = |v: Vec<f64>| v.into_iter().map(|t| t - slack).collect();
        ReadoutAccumulator {
            readout: self.readout,
            window_start_s: self.world_duration_s() - self.cycle_window(period_s) + slack,
            pre_s: shift(pre),
            post_s: shift(post),
            sum_pre: 0.0,
            n_pre: 0,
            sum_post: 0.0,
            n_post: 0,
        }
    }
}

/// What a trial's read-out averages, by world time, and the sums.
#[derive(Debug, Clone)]
pub struct ReadoutAccumulator {
    readout: Readout,
    // Under `CycleMean`: steps at or after this time are averaged.
    window_start_s: f64,
    // Under `Localisation`: the times still to read (each read at the first step at or
    // after it), in order.
    pre_s: std::collections::VecDeque<f64>,
    post_s: std::collections::VecDeque<f64>,
    sum_pre: f64,
    n_pre: usize,
    sum_post: f64,
    n_post: usize,
}

impl ReadoutAccumulator {
    /// The `End` read-out's accumulator (it reads only the last step).
    #[must_use]
    pub fn end() -> Self {
        Self {
            readout: Readout::End,
            window_start_s: f64::INFINITY,
            pre_s: Default::default(),
            post_s: Default::default(),
            sum_pre: 0.0,
            n_pre: 0,
            sum_post: 0.0,
            n_post: 0,
        }
    }

    /// Whether [`ReadoutAccumulator::add`] at world time `time_s` would use the drift
    /// (`End` reads only the last step's, which the caller passes to `drift_cm`).
    #[must_use]
    pub fn reads(&self, time_s: f64) -> bool {
        match self.readout {
            Readout::End => false,
            Readout::CycleMean => time_s >= self.window_start_s,
            Readout::Localisation => {
                self.pre_s.front().is_some_and(|&t| time_s >= t)
                    || self.post_s.front().is_some_and(|&t| time_s >= t)
            }
        }
    }

    /// The drift of the step at world time `time_s`.
    pub fn add(&mut self, time_s: f64, drift_cm: f64) {
        match self.readout {
            Readout::End => {}
            Readout::CycleMean => {
                if time_s >= self.window_start_s {
                    self.sum_post += drift_cm;
                    self.n_post += 1;
                }
            }
            Readout::Localisation => {
                while self.pre_s.front().is_some_and(|&t| time_s >= t) {
                    self.pre_s.pop_front();
                    self.sum_pre += drift_cm;
                    self.n_pre += 1;
                }
                while self.post_s.front().is_some_and(|&t| time_s >= t) {
                    self.post_s.pop_front();
                    self.sum_post += drift_cm;
                    self.n_post += 1;
                }
            }
        }
    }

    /// The trial's drift, given the drift at its last step (NaN if a phase read nothing).
    #[must_use]
    pub fn drift_cm(&self, last_cm: f64) -> f64 {
        let mean = |sum: f64, n: usize| if n == 0 { f64::NAN } else { sum / n as f64 };
        match self.readout {
            Readout::End => last_cm,
            Readout::CycleMean => mean(self.sum_post, self.n_post),
            Readout::Localisation => {
                mean(self.sum_post, self.n_post) - mean(self.sum_pre, self.n_pre)
            }
        }
    }
}
