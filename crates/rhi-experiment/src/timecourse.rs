//! Drift over stimulation time (`rhi timecourse`): how the drift of each read-out grows
//! (or not) with the length of the stimulation.
//!
//! For every stimulation length T of the grid, every read-out and each synchrony, `seeds`
//! trials at one distance run the lab's protocol with `trial.duration_s = settle_s + T`
//! (under the localisation read-out the stroking stops at T and the post-stimulation
//! localisations follow). Under `end` and `cycle_mean` a shorter trial is the first steps
//! of a longer one, so each (synchrony, seed) is simulated once, to the longest T, and
//! every T is read from that trial's record by its own read-out; under `localisation`
//! (whose post-stimulation phase follows T) the worlds of one (synchrony, seed) are one
//! world until the brushes part before the earliest stop, each length's world going on
//! from a copy of it there. Streams are simulated once and not cached (the streams of a
//! 300 s grid would fill the cache).
//!
//! The paper's Discussion (with Tsakiris & Haggard 2005) claims that the drift rises over
//! the first minute of stimulation and further over the next minutes; the figure draws
//! that claim as a reference (its shape only: the paper gives no numbers).

use crate::ExperimentError;
use crate::Lab;
use crate::config::{Condition, Readout};
use crate::protocol::{StepWorld, TrialOptions};
use crate::sweep::mean_sd;
use rayon::prelude::*;
use rhi_core::fe::Modality;
use rhi_sim::cancel::Cancel;
use rhi_sim::experimenter::Synchrony;
use rhi_sim::stream::WorldStream;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// The time course's grid. Every field says its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TimecourseOptions {
    /// Stimulation lengths, s. Default 2, 5, 10, 20, 30, 60, 90, 120, 180, 240, 300.
    pub stimulation_s: Vec<f64>,
    /// The read-outs. Default all three.
    pub readouts: Vec<Readout>,
    /// Synchrony. Default synchronous and asynchronous.
    pub synchrony: Vec<Synchrony>,
    /// Trials per cell. Default 4.
    pub seeds: u64,
    /// First seed. Default 1.
    pub first_seed: u64,
    /// Distance between the real and the fake hand, cm. Default 15.
    pub distance_cm: f64,
}

impl Default for TimecourseOptions {
    fn default() -> Self {
        Self {
            stimulation_s: vec![
                2.0, 5.0, 10.0, 20.0, 30.0, 60.0, 90.0, 120.0, 180.0, 240.0, 300.0,
            ],
            readouts: vec![Readout::End, Readout::CycleMean, Readout::Localisation],
            synchrony: vec![Synchrony::Synchronous, Synchrony::Asynchronous],
            seeds: 4,
            first_seed: 1,
            distance_cm: 15.0,
        }
    }
}

impl TimecourseOptions {
    /// Checks the grid.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `timecourse.<key>`.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        let bad = |key: &str, value: String, reason: &str| ExperimentError::Config {
            key: format!("timecourse.{key}"),
            value,
            reason: reason.to_owned(),
        };
        if self.stimulation_s.is_empty() {
            return Err(bad("stimulation_s", "[]".to_owned(), "needs a length"));
        }
        if let Some(t) = self
            .stimulation_s
            .iter()
            .find(|t| !(t.is_finite() && **t > 0.0 && **t <= 3000.0))
        {
            return Err(bad(
                "stimulation_s",
                t.to_string(),
                "must be in (0, 3000] s",
            ));
        }
        if self.readouts.is_empty() {
            return Err(bad("readouts", "[]".to_owned(), "needs a read-out"));
        }
        if self.synchrony.is_empty() {
            return Err(bad("synchrony", "[]".to_owned(), "needs one"));
        }
        if self.seeds == 0 {
            return Err(bad("seeds", "0".to_owned(), "needs at least one trial"));
        }
        crate::config::check_distance_cm("timecourse.distance_cm", self.distance_cm)?;
        let trials = (self.stimulation_s.len() as u128)
            .saturating_mul(self.readouts.len() as u128)
            .saturating_mul(self.synchrony.len() as u128)
            .saturating_mul(u128::from(self.seeds));
        crate::config::check_trial_count("timecourse.seeds", self.seeds, trials)
    }
}

/// One trial of the time course.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimecourseRow {
    /// The read-out.
    pub readout: Readout,
    /// Synchrony.
    pub synchrony: Synchrony,
    /// Stimulation length, s.
    pub stimulation_s: f64,
    /// Seed.
    pub seed: u64,
    /// Drift toward the fake arm under the read-out, cm.
    pub drift_cm: f64,
}

/// One cell of the time course: mean and spread over the seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimecoursePoint {
    /// The read-out.
    pub readout: Readout,
    /// Synchrony.
    pub synchrony: Synchrony,
    /// Stimulation length, s.
    pub stimulation_s: f64,
    /// Trials.
    pub n: usize,
    /// Mean drift, cm.
    pub drift_mean_cm: f64,
    /// Sample SD of the drift, cm.
    pub drift_sd_cm: f64,
}

/// Runs the time course (module documentation) on `lab`'s g_v and configuration.
/// `progress` is called once per trial. Rows come in the order (read-out, synchrony,
/// stimulation length, seed) whatever the number of threads.
///
/// # Errors
/// Invalid options; the first failing trial's error, prefixed by its condition;
/// [`ExperimentError::Cancelled`].
pub fn timecourse(
    lab: &Lab,
    options: &TimecourseOptions,
    progress: &(dyn Fn() + Sync),
    cancel: &Cancel,
) -> Result<(Vec<TimecourseRow>, Vec<TimecoursePoint>), ExperimentError> {
    options.validate()?;
    let mut cells = Vec::new();
    for &readout in &options.readouts {
        for &synchrony in &options.synchrony {
            for &t in &options.stimulation_s {
                for k in 0..options.seeds {
                    cells.push((readout, synchrony, t, options.first_seed.wrapping_add(k)));
                }
            }
        }
    }
    let mut drifts = prefix_drifts(lab, options, progress, cancel)?;
    drifts.extend(stopped_drifts(lab, options, progress, cancel)?);
    let rows = cells
        .into_iter()
        .map(|(readout, synchrony, t, seed)| {
            let drift_cm = *drifts
                .get(&(readout, synchrony, t.to_bits(), seed))
                .ok_or_else(|| {
                    ExperimentError::config(
                        "timecourse.readouts",
                        format!("{readout:?}"),
                        "no trial of the time course read it",
                    )
                })?;
            Ok(TimecourseRow {
                readout,
                synchrony,
                stimulation_s: t,
                seed,
                drift_cm,
            })
        })
        .collect::<Result<Vec<_>, ExperimentError>>()?;
    let points = summarise(&rows);
    Ok((rows, points))
}

/// A time-course trial read from a prefix: (read-out, synchrony, stimulation length's
/// bits, seed).
type PrefixKey = (Readout, Synchrony, u64, u64);

/// The condition of a time-course trial.
fn condition(lab: &Lab, options: &TimecourseOptions, synchrony: Synchrony, seed: u64) -> Condition {
    Condition {
        distance_cm: options.distance_cm,
        side: lab.config().grid.sides.first().copied().unwrap_or_default(),
        modality: Modality::Both,
        synchrony,
        variant: lab.config().estimator.visuo_tactile,
        seed,
        params: Default::default(),
    }
}

/// The lab's configuration for `t` s of stimulation read by `readout`.
fn config_for(lab: &Lab, readout: Readout, t: f64) -> crate::ExperimentConfig {
    let mut config = lab.config().clone();
    config.trial.readout = readout;
    config.trial.duration_s = config.trial.settle_s + t;
    // A window longer than a short stimulation is clamped by the read-out itself.
    config.trial.cycle_window_s = config.trial.cycle_window_s.map(|w| w.min(t));
    config
}

/// A trial's error, prefixed by its condition and `what` (once: an error already
/// prefixed is returned as it is).
fn failed(c: &Condition, what: &str, e: ExperimentError) -> ExperimentError {
    match e {
        ExperimentError::Cancelled | ExperimentError::Trial { .. } => e,
        e => ExperimentError::Trial {
            condition: format!("{c}, {what}"),
            source: Box::new(e),
        },
    }
}

/// Every (synchrony, seed) of the grid, in the grid's order.
fn runs(options: &TimecourseOptions) -> Vec<(Synchrony, u64)> {
    options
        .synchrony
        .iter()
        .flat_map(|&synchrony| {
            (0..options.seeds).map(move |k| (synchrony, options.first_seed.wrapping_add(k)))
        })
        .collect()
}

/// Under `end` and `cycle_mean` a trial of stimulation T is the first steps of a longer
/// one (the world, the strokes and the estimator do not look ahead), so each (synchrony,
/// seed) runs once, to the longest T, and every shorter trial is read from its record by
/// that trial's own read-out: the same numbers, bit for bit, as running it.
fn prefix_drifts(
    lab: &Lab,
    options: &TimecourseOptions,
    progress: &(dyn Fn() + Sync),
    cancel: &Cancel,
) -> Result<HashMap<PrefixKey, f64>, ExperimentError> {
    let prefixed = |r: Readout| matches!(r, Readout::End | Readout::CycleMean);
    let longest = options.stimulation_s.iter().copied().fold(0.0, f64::max);
    let runs = if options.readouts.iter().any(|&r| prefixed(r)) {
        runs(options)
    } else {
        Vec::new()
    };
    let record_options = TrialOptions {
        record: true,
        cancel: cancel.clone(),
        ..TrialOptions::default()
    };
    let long_runs: Vec<Vec<(PrefixKey, f64)>> = runs
        .par_iter()
        .map(|&(synchrony, seed)| {
            let c = condition(lab, options, synchrony, seed);
            let what = format!("stimulation {longest} s (the prefix of the shorter ones)");
            let long = lab
                .with_config(config_for(lab, Readout::End, longest))
                .map_err(|e| failed(&c, &what, e))?;
            let stream = long
                .simulate_stream_with(seed, synchrony, cancel)
                .map_err(|e| failed(&c, &what, e))?;
            let outcome = long
                .run_on(&stream, &c, &record_options)
                .map_err(|e| failed(&c, &what, e))?;
            let steps = outcome.record.as_ref().map_or(&[][..], |r| r.world());
            let mut out = Vec::new();
            for &readout in options.readouts.iter().filter(|&&r| prefixed(r)) {
                for &t in &options.stimulation_s {
                    let drift = read_from_prefix(&config_for(lab, readout, t), steps);
                    progress();
                    out.push(((readout, synchrony, t.to_bits(), seed), drift));
                }
            }
            Ok(out)
        })
        .collect::<Result<_, ExperimentError>>()?;
    Ok(long_runs.into_iter().flatten().collect())
}

/// Under `localisation` the trials of one (synchrony, seed) differ only in when the
/// stroking stops, so their worlds are one world until the brushes part before the
/// earliest stop ([`WorldStream::simulate_stops`]): the shared ticks are simulated once and
/// each length's world goes on from a copy, bit for bit the world of that length alone.
/// The estimator runs every trial from its start.
fn stopped_drifts(
    lab: &Lab,
    options: &TimecourseOptions,
    progress: &(dyn Fn() + Sync),
    cancel: &Cancel,
) -> Result<HashMap<PrefixKey, f64>, ExperimentError> {
    if !options.readouts.contains(&Readout::Localisation) {
        return Ok(HashMap::new());
    }
    let longest = options.stimulation_s.iter().copied().fold(0.0, f64::max);
    let long = lab.with_config(config_for(lab, Readout::Localisation, longest))?;
    let labs = options
        .stimulation_s
        .iter()
        .map(|&t| lab.with_config(config_for(lab, Readout::Localisation, t)))
        .collect::<Result<Vec<_>, _>>()?;
    let stops: Vec<(f64, usize)> = labs
        .iter()
        .map(|l| {
            let stop = l
                .config()
                .trial
                .stimulation_stop_s()
                .unwrap_or(f64::INFINITY);
            (stop, l.n_ticks())
        })
        .collect();
    let trial_options = TrialOptions {
        cancel: cancel.clone(),
        ..TrialOptions::default()
    };
    let done: Vec<Vec<(PrefixKey, f64)>> = runs(options)
        .par_iter()
        .map(|&(synchrony, seed)| {
            let c = condition(lab, options, synchrony, seed);
            let what = |t: f64| format!("stimulation {t} s, read-out Localisation");
            let world = long
                .world(long.stream_config(seed, synchrony))
                .map_err(|e| failed(&c, &what(longest), e))?;
            let mut out = Vec::with_capacity(labs.len());
            WorldStream::simulate_stops(world, &stops, cancel, |i, stream| {
                let t = options.stimulation_s[i];
                let outcome = labs[i]
                    .run_on(&stream, &c, &trial_options)
                    .map_err(|e| failed(&c, &what(t), e))?;
                progress();
                out.push((
                    (Readout::Localisation, synchrony, t.to_bits(), seed),
                    outcome.row.drift_cm,
                ));
                Ok::<(), ExperimentError>(())
            })
            .map_err(|e| failed(&c, &what(longest), e))?;
            Ok(out)
        })
        .collect::<Result<_, ExperimentError>>()?;
    Ok(done.into_iter().flatten().collect())
}

/// The drift of a trial of `config` (read-out `end` or `cycle_mean`) read from the first
/// steps of a longer trial's record: its read-out fed every step of its own length.
fn read_from_prefix(config: &crate::ExperimentConfig, steps: &[StepWorld]) -> f64 {
    let dt_s = config.estimator.dt_s;
    let n = (config.trial.world_duration_s() / dt_s).round() as usize;
    let mut readout = config
        .trial
        .readout_accumulator(dt_s, config.world.experimenter.stroke.period_s);
    let steps = &steps[..n.min(steps.len())];
    for w in steps {
        readout.add(w.time_s, w.drift_cm);
    }
    readout.drift_cm(steps.last().map_or(f64::NAN, |w| w.drift_cm))
}

/// Mean and SD per (read-out, synchrony, stimulation length), in order of first
/// appearance.
pub fn summarise(rows: &[TimecourseRow]) -> Vec<TimecoursePoint> {
    let mut out: Vec<TimecoursePoint> = Vec::new();
    let mut groups: Vec<Vec<f64>> = Vec::new();
    for r in rows {
        let at = out.iter().position(|p| {
            p.readout == r.readout
                && p.synchrony == r.synchrony
                && p.stimulation_s == r.stimulation_s
        });
        match at {
            Some(i) => groups[i].push(r.drift_cm),
            None => {
                out.push(TimecoursePoint {
                    readout: r.readout,
                    synchrony: r.synchrony,
                    stimulation_s: r.stimulation_s,
                    n: 0,
                    drift_mean_cm: f64::NAN,
                    drift_sd_cm: f64::NAN,
                });
                groups.push(vec![r.drift_cm]);
            }
        }
    }
    for (p, g) in out.iter_mut().zip(&groups) {
        let (m, sd) = mean_sd(g);
        p.n = g.len();
        p.drift_mean_cm = m;
        p.drift_sd_cm = sd;
    }
    out
}
