//! Bootstrap intervals of the calibration (`rhi calibrate --bootstrap`): the second estimate, beside
//! the profile likelihoods of [`crate::profile`], of how well the human data pin the
//! fitted parameters down.
//!
//! Each replicate draws a new human data set of the same shape, refits the calibration's
//! parameters to it, and records the fit and the predicted drift at 5 and 10 cm. Two ways
//! to draw the human data:
//!
//! - **From a Table-I-shaped summary** (parametric): per distance, n = df + 1 participants
//!   drawn from N(mean, SD²) of the table; the replicate's row holds their sample mean and
//!   sample SD (n − 1 in the denominator) with the same n.
//! - **From per-participant drifts** ([`ParticipantDrift`], non-parametric): per distance,
//!   the participants of that distance resampled with replacement, n of n.
//!
//! A replicate's fit is Nelder–Mead in log space started at the point estimate (the
//! calibration of the original data), on the same simulated worlds (the calibration's
//! seeds, streams simulated once): the world is not resampled, only the humans. The
//! intervals are percentiles of the replicates' values (linear interpolation between order
//! statistics, numpy's default): 16–84 % (≈ the profile's Δχ² ≤ 1) and 2.5–97.5 % (≈ Δχ² ≤
//! 4).

use crate::ExperimentError;
use crate::Lab;
use crate::calibrate::{
    Calibration, CalibrationOptions, CalibrationWorlds, calibrate_with, evaluate,
};
use crate::human::HumanDrift;
use crate::profile::{Inner, minimise, predicted_points};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rhi_core::fe::Param;
use rhi_sim::cancel::Cancel;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// How to bootstrap. Every field says its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BootstrapOptions {
    /// Replicates. Default 200.
    pub replicates: usize,
    /// Seed of the resampling (the worlds keep the calibration's seeds). Default 0.
    pub seed: u64,
    /// Nelder–Mead iterations at most per replicate. Default 40.
    pub max_iterations: u64,
    /// The calibration whose fit is bootstrapped (its parameters are refitted; its seeds
    /// simulate the worlds).
    pub calibration: CalibrationOptions,
}

impl Default for BootstrapOptions {
    fn default() -> Self {
        Self {
            replicates: 200,
            seed: 0,
            max_iterations: 40,
            calibration: CalibrationOptions::default(),
        }
    }
}

/// The most replicates a bootstrap may ask for.
pub const MAX_REPLICATES: usize = 100_000;

impl BootstrapOptions {
    /// Checks the options.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `bootstrap.<key>`.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        if !(2..=MAX_REPLICATES).contains(&self.replicates) {
            return Err(bad(
                "replicates",
                self.replicates.to_string(),
                &format!("must be between 2 and {MAX_REPLICATES}"),
            ));
        }
        if self.max_iterations == 0 {
            return Err(bad("max_iterations", "0".to_owned(), "must be at least 1"));
        }
        Ok(())
    }
}

/// One participant's proprioceptive drift in one distance condition (a row of a
/// per-participant CSV: `distance_cm,drift_mm`, other columns ignored).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ParticipantDrift {
    /// Distance between the real and the rubber hand, cm.
    pub distance_cm: f64,
    /// The participant's drift toward the rubber hand, mm.
    pub drift_mm: f64,
}

impl ParticipantDrift {
    /// A distance in [0.1, 500] cm and a finite drift; else the column, its value and why.
    fn check(&self) -> Result<(), (&'static str, String, &'static str)> {
        if crate::config::check_distance_cm("distance_cm", self.distance_cm).is_err() {
            return Err((
                "distance_cm",
                self.distance_cm.to_string(),
                "must be a distance in [0.1, 500] cm",
            ));
        }
        if !self.drift_mm.is_finite() {
            return Err(("drift_mm", self.drift_mm.to_string(), "must be finite"));
        }
        Ok(())
    }
}

/// The human data a bootstrap resamples.
#[derive(Debug, Clone, PartialEq)]
pub enum HumanData {
    /// A Table-I-shaped summary: resampled from a normal per distance.
    Table(Vec<HumanDrift>),
    /// Per-participant drifts: resampled with replacement per distance.
    Participants(Vec<ParticipantDrift>),
}

impl HumanData {
    /// The summary table of the data (per distance: mean, SD with n − 1, df = n − 1), what
    /// the calibration fits. A per-participant distance needs at least two participants
    /// and a non-zero SD.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming the distance that cannot be summarised.
    pub fn table(&self) -> Result<Vec<HumanDrift>, ExperimentError> {
        match self {
            Self::Table(rows) => Ok(rows.clone()),
            Self::Participants(rows) => {
                let mut out = Vec::new();
                for (d, values) in by_distance(rows) {
                    let (mean, sd) = mean_sd(&values);
                    if values.len() < 2 || sd.is_nan() || sd <= 0.0 {
                        return Err(bad(
                            "participants",
                            format!("{d} cm"),
                            "a distance needs at least two participants with different drifts",
                        ));
                    }
                    out.push(summary_row(d, mean, sd, values.len()));
                }
                Ok(out)
            }
        }
    }

    /// One resampled summary table (module documentation). A resample whose SD is 0 (every
    /// draw the same participant) keeps the original SD as its weight.
    fn resample(&self, original: &[HumanDrift], rng: &mut ChaCha8Rng) -> Vec<HumanDrift> {
        match self {
            Self::Table(rows) => rows
                .iter()
                .map(|h| {
                    let n = h.n() as usize;
                    let draws: Vec<f64> = (0..n)
                        .map(|_| {
                            let z: f64 = rng.sample(StandardNormal);
                            h.mean_mm + h.std_mm * z
                        })
                        .collect();
                    let (mean, sd) = mean_sd(&draws);
                    summary_row(h.distance_cm, mean, if sd > 0.0 { sd } else { h.std_mm }, n)
                })
                .collect(),
            Self::Participants(rows) => by_distance(rows)
                .into_iter()
                .zip(original)
                .map(|((d, values), h)| {
                    let n = values.len();
                    let draws: Vec<f64> = (0..n).map(|_| values[rng.random_range(0..n)]).collect();
                    let (mean, sd) = mean_sd(&draws);
                    summary_row(d, mean, if sd > 0.0 { sd } else { h.std_mm }, n)
                })
                .collect(),
        }
    }
}

/// Resamples `data` `replicates` times with `seed` (the summaries a bootstrap fits), without
/// fitting anything: for checks of the resampling itself.
///
/// # Errors
/// As [`HumanData::table`].
pub fn resample_tables(
    data: &HumanData,
    replicates: usize,
    seed: u64,
) -> Result<Vec<Vec<HumanDrift>>, ExperimentError> {
    let original = data.table()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Ok((0..replicates)
        .map(|_| data.resample(&original, &mut rng))
        .collect())
}

fn summary_row(distance_cm: f64, mean_mm: f64, std_mm: f64, n: usize) -> HumanDrift {
    let df = u32::try_from(n.saturating_sub(1)).unwrap_or(u32::MAX);
    let sem = std_mm / (n as f64).sqrt();
    HumanDrift {
        distance_cm,
        mean_mm,
        std_mm,
        df,
        t: mean_mm / sem,
        p: f64::NAN,
    }
}

/// The participants' drifts grouped by distance, distances in increasing order.
fn by_distance(rows: &[ParticipantDrift]) -> Vec<(f64, Vec<f64>)> {
    let mut out: Vec<(f64, Vec<f64>)> = Vec::new();
    for r in rows {
        match out.iter_mut().find(|(d, _)| *d == r.distance_cm) {
            Some((_, v)) => v.push(r.drift_mm),
            None => out.push((r.distance_cm, vec![r.drift_mm])),
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

/// Mean and SD (n − 1) of `v`; SD 0 for one value.
fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return (mean, 0.0);
    }
    let ss: f64 = v.iter().map(|x| (x - mean).powi(2)).sum();
    (mean, (ss / (n - 1.0)).sqrt())
}

/// Parses a per-participant CSV: a header with at least `distance_cm` and `drift_mm`
/// (other columns, e.g. `participant`, are ignored); every value finite, distances in
/// [0.1, 500] cm.
///
/// # Errors
/// [`ExperimentError::Config`] naming the row and the column.
pub fn parse_participants(
    text: &str,
    origin: &str,
) -> Result<Vec<ParticipantDrift>, ExperimentError> {
    crate::human::parse_checked_csv(
        text,
        origin,
        "the file has no participants",
        ParticipantDrift::check,
    )
}

/// Reads a per-participant CSV ([`parse_participants`]) from a file.
///
/// # Errors
/// [`ExperimentError::Io`]; as [`parse_participants`].
pub fn read_participants(path: &Path) -> Result<Vec<ParticipantDrift>, ExperimentError> {
    crate::human::read_with(path, parse_participants)
}

/// One replicate's fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BootstrapReplicate {
    /// Replicate number, from 0.
    pub replicate: usize,
    /// The fitted parameters, in the calibration's order.
    pub params: Vec<(String, f64)>,
    /// χ² of the fit against the replicate's human data.
    pub chi2: f64,
    /// Robot drift at 5 cm at the replicate's fit (mean over the seeds), cm.
    pub drift_5cm: f64,
    /// The same at 10 cm.
    pub drift_10cm: f64,
}

/// The percentile intervals of one quantity over the replicates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BootstrapInterval {
    /// A fitted parameter, or `drift_5cm` / `drift_10cm`.
    pub quantity: String,
    /// Its value at the fit of the original data.
    pub estimate: f64,
    /// The 16 % and 84 % percentiles of the replicates.
    pub lo_68: f64,
    /// See `lo_68`.
    pub hi_68: f64,
    /// The 2.5 % and 97.5 % percentiles.
    pub lo_95: f64,
    /// See `lo_95`.
    pub hi_95: f64,
    /// Median of the replicates.
    pub median: f64,
}

/// The result of [`bootstrap`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bootstrap {
    /// The calibration of the original data.
    pub fit: Calibration,
    /// Every replicate.
    pub replicates: Vec<BootstrapReplicate>,
    /// One per fitted parameter, then drift_5cm and drift_10cm.
    pub intervals: Vec<BootstrapInterval>,
    /// Loss evaluations of the replicates (besides the fit's).
    pub evaluations: usize,
}

/// A replicate as a flat row (a CSV's): one column per fitted parameter would change the
/// file's shape with the options, so the parameters are one `name=value; …` column.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplicateRow {
    /// Replicate number, from 0.
    pub replicate: usize,
    /// The fitted parameters, `name=value; …`.
    pub params: String,
    /// χ² of the replicate's fit.
    pub chi2: f64,
    /// Robot drift at 5 cm, cm.
    pub drift_5cm: f64,
    /// Robot drift at 10 cm, cm.
    pub drift_10cm: f64,
}

impl Bootstrap {
    /// The replicates as flat rows ([`ReplicateRow`]).
    pub fn rows(&self) -> Vec<ReplicateRow> {
        self.replicates
            .iter()
            .map(|r| ReplicateRow {
                replicate: r.replicate,
                params: r
                    .params
                    .iter()
                    .map(|(n, v)| format!("{n}={v}"))
                    .collect::<Vec<_>>()
                    .join("; "),
                chi2: r.chi2,
                drift_5cm: r.drift_5cm,
                drift_10cm: r.drift_10cm,
            })
            .collect()
    }
}

fn bad(key: &str, value: String, reason: &str) -> ExperimentError {
    ExperimentError::Config {
        key: format!("bootstrap.{key}"),
        value,
        reason: reason.to_owned(),
    }
}

/// The `q` quantile (0 ≤ q ≤ 1) of `sorted` (increasing, finite) by linear interpolation
/// between order statistics (numpy's default, Hyndman & Fan type 7); NaN when empty.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        n => {
            let h = (n - 1) as f64 * q.clamp(0.0, 1.0);
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(n - 1);
            sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
        }
    }
}

fn interval(quantity: &str, estimate: f64, values: impl Iterator<Item = f64>) -> BootstrapInterval {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    BootstrapInterval {
        quantity: quantity.to_owned(),
        estimate,
        lo_68: quantile(&v, 0.16),
        hi_68: quantile(&v, 0.84),
        lo_95: quantile(&v, 0.025),
        hi_95: quantile(&v, 0.975),
        median: quantile(&v, 0.5),
    }
}

/// Fits the calibration to `data`, then refits it to `options.replicates` resamples of
/// `data` (module documentation). `progress` is called once per replicate; `cancel` stops
/// the work between loss evaluations.
///
/// # Errors
/// [`ExperimentError::Config`] for invalid options or data (naming `bootstrap.<key>` or
/// `calibration.<key>`); errors of the trials; [`ExperimentError::Cancelled`].
pub fn bootstrap(
    lab: &Lab,
    data: &HumanData,
    options: &BootstrapOptions,
    progress: &(dyn Fn() + Sync),
    cancel: &Cancel,
) -> Result<Bootstrap, ExperimentError> {
    options.validate()?;
    let original = data.table()?;
    let fit = calibrate_with(lab, &original, &options.calibration, cancel)?;
    let mut best = lab.config().estimator.clone();
    let mut free = Vec::new();
    for (name, value) in &fit.params {
        if let Some(p) = Param::from_name(name) {
            p.set(&mut best, *value);
            free.push(p);
        }
    }
    let c = &options.calibration;
    let worlds = CalibrationWorlds::new_with(lab, c.seeds, c.first_seed, cancel)?;
    let predicted = predicted_points();
    let at_fit = evaluate(lab, &worlds, &best, &predicted)?;
    let start: Vec<f64> = free.iter().map(|p| p.get(&best).max(1e-12).ln()).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut replicates = Vec::with_capacity(options.replicates);
    let mut evaluations = 0;
    for b in 0..options.replicates {
        let human = data.resample(&original, &mut rng);
        let inner = Inner {
            lab,
            worlds: &worlds,
            base: best.clone(),
            free: free.clone(),
            human: &human,
            cancel,
        };
        let (chi2, at) = minimise(
            &inner,
            start.clone(),
            options.max_iterations,
            &mut evaluations,
        )?;
        let config = inner.config_at(&at);
        let drift = evaluate(lab, &worlds, &config, &predicted)?;
        replicates.push(BootstrapReplicate {
            replicate: b,
            params: free
                .iter()
                .map(|p| (p.name().to_owned(), p.get(&config)))
                .collect(),
            chi2,
            drift_5cm: drift[0].robot_mean_cm,
            drift_10cm: drift[1].robot_mean_cm,
        });
        progress();
    }
    let mut intervals: Vec<BootstrapInterval> = fit
        .params
        .iter()
        .enumerate()
        .map(|(i, (name, value))| interval(name, *value, replicates.iter().map(|r| r.params[i].1)))
        .collect();
    intervals.push(interval(
        "drift_5cm",
        at_fit[0].robot_mean_cm,
        replicates.iter().map(|r| r.drift_5cm),
    ));
    intervals.push(interval(
        "drift_10cm",
        at_fit[1].robot_mean_cm,
        replicates.iter().map(|r| r.drift_10cm),
    ));
    Ok(Bootstrap {
        fit,
        replicates,
        intervals,
        evaluations,
    })
}
