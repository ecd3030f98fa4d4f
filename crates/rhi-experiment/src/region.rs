//! The fusion-vs-selection verdict over a region of parameters, not one point
//! (`rhi compare --region`).
//!
//! `rhi compare` reads the shape of the per-trial drift distribution at one parameter
//! point. Here the shape is read at many:
//!
//! - **Free energy.** Points drawn uniformly in log space from the box ÷`span` … ×`span`
//!   around the calibration's fit (its fitted parameters only; the rest of the estimator
//!   as configured) are kept when their χ² against the human table is within
//!   `delta_chi2` of the smallest χ² found (the fit's or a draw's): a sample of the
//!   Δχ² ≤ 4 region of the profile likelihoods ([`crate::profile`]). The fit itself is
//!   sample 0. At each kept point, `seeds` synchronous trials per distance (the lab's
//!   trial protocol and read-out, every modality on).
//! - **Causal inference.** Points drawn uniformly (σ's in log space, p_common linearly)
//!   from the given ranges of the observer's felt and seen noise and prior of a common
//!   cause, the rest of [`BciConfig`] as configured (draws of their own, independent of
//!   the free-energy draws); each read-out, on the strokes both seen and felt in the same
//!   simulated trials, read after the last stroke of the trial.
//!
//! At each point and distance the trials' drifts are classified with the measures of
//! [`crate::compare`]: **graded** when the fraction intermediate is ≥ 0.3 and the
//! bimodality coefficient < 5/9; **all-or-none** when the fraction intermediate is < 0.3
//! and the coefficient ≥ 5/9; **neither** otherwise; **no spread** when the measures are
//! undefined (every trial the same drift, e.g. none). The summary gives, per account and
//! distance, the fraction of the region's points in each class.

use crate::ExperimentError;
use crate::Lab;
use crate::calibrate::{
    Calibration, CalibrationOptions, CalibrationWorlds, calibrate_with, config_at, loss_of,
};
use crate::compare::{bimodality_coefficient, intermediate_fraction};
use crate::config::{Account, Condition, ROBOT_DISTANCES_CM, check_trial_count};
use crate::human::HumanDrift;
use crate::protocol::TrialOptions;
use crate::sweep::mean_sd;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use rhi_core::bci::{
    BciConfig, CausalInference, DecisionRule, Stimulus, TouchTimes, simulate_trial,
};
use rhi_core::fe::{EstimatorConfig, Modality, Param};
use rhi_sim::cancel::Cancel;
use rhi_sim::experimenter::Synchrony;
use rhi_sim::stream::WorldStream;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// How to sample the region. Every field says its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RegionOptions {
    /// Free-energy points kept (the fit included). Default 24.
    pub samples: usize,
    /// Free-energy points drawn at most (each costs one loss evaluation). Default 600.
    pub max_draws: usize,
    /// The box of the draws: ÷span … ×span around the fit, per fitted parameter. Default 4.
    pub span: f64,
    /// Points within this Δχ² of the smallest χ² are kept. Default 4 (≈ 95 %).
    pub delta_chi2: f64,
    /// Trials per distance at each point, per block. Default 120 (with 30 the shares'
    /// seed-to-seed SE reached 0.18; with 120 it is at most 0.06).
    pub seeds: u64,
    /// Blocks of trials: block b runs its own `seeds` trials (seeds `first_seed` +
    /// b·`seeds` …), every point is classified in every block, and each share is the mean
    /// over the blocks with its seed-to-seed standard error (SD over blocks / √blocks).
    /// Default 4.
    pub blocks: usize,
    /// First seed of those trials (the calibration keeps its own). Default 1001.
    pub first_seed: u64,
    /// Distances, cm. Default the robot's 10 … 40.
    pub distances_cm: Vec<f64>,
    /// Seed of the draws. Default 0.
    pub seed: u64,
    /// Causal-inference points drawn. Default 24.
    pub bci_samples: usize,
    /// Range of the observer's felt-position noise σ₁, cm. Default [5, 30].
    pub sigma_felt_cm: [f64; 2],
    /// Range of its seen-position noise σ₂, cm. Default [0.5, 4].
    pub sigma_seen_cm: [f64; 2],
    /// Range of its prior of a common cause. Default [0.2, 0.8].
    pub p_common: [f64; 2],
    /// The observer's other parameters. Default [`BciConfig::default`].
    pub bci: BciConfig,
    /// The causal-inference read-outs. Default all three.
    pub bci_readouts: Vec<DecisionRule>,
    /// The calibration whose Δχ² region is sampled.
    pub calibration: CalibrationOptions,
}

impl Default for RegionOptions {
    fn default() -> Self {
        Self {
            samples: 24,
            max_draws: 600,
            span: 4.0,
            delta_chi2: 4.0,
            seeds: 120,
            blocks: 4,
            first_seed: 1001,
            distances_cm: ROBOT_DISTANCES_CM.to_vec(),
            seed: 0,
            bci_samples: 24,
            sigma_felt_cm: [5.0, 30.0],
            sigma_seen_cm: [0.5, 4.0],
            p_common: [0.2, 0.8],
            bci: BciConfig::default(),
            bci_readouts: DecisionRule::ALL.to_vec(),
            calibration: CalibrationOptions::default(),
        }
    }
}

fn bad(key: &str, value: String, reason: &str) -> ExperimentError {
    ExperimentError::Config {
        key: format!("region.{key}"),
        value,
        reason: reason.to_owned(),
    }
}

impl RegionOptions {
    /// Checks the options.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `region.<key>`.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        if !(1..=10_000).contains(&self.samples) {
            return Err(bad(
                "samples",
                self.samples.to_string(),
                "must be in 1 … 10000",
            ));
        }
        if !(self.samples..=1_000_000).contains(&self.max_draws) {
            return Err(bad(
                "max_draws",
                self.max_draws.to_string(),
                "must be at least `samples` and at most 1000000",
            ));
        }
        if !(self.span.is_finite() && self.span > 1.0) {
            return Err(bad(
                "span",
                self.span.to_string(),
                "must be a finite factor > 1",
            ));
        }
        if !(self.delta_chi2.is_finite() && self.delta_chi2 > 0.0) {
            return Err(bad(
                "delta_chi2",
                self.delta_chi2.to_string(),
                "must be > 0",
            ));
        }
        if !(4..=100_000).contains(&self.seeds) {
            return Err(bad(
                "seeds",
                self.seeds.to_string(),
                "must be in 4 … 100000 (the shape measures need 4 trials)",
            ));
        }
        if !(1..=100).contains(&self.blocks) {
            return Err(bad("blocks", self.blocks.to_string(), "must be in 1 … 100"));
        }
        if self.distances_cm.is_empty() {
            return Err(bad("distances_cm", "[]".to_owned(), "needs a distance"));
        }
        for &d in &self.distances_cm {
            crate::config::check_distance_cm("region.distances_cm", d)?;
        }
        let trials = (self.distances_cm.len() as u128)
            .saturating_mul(u128::from(self.seeds))
            .saturating_mul(self.blocks as u128)
            .saturating_mul(self.samples.max(self.bci_samples) as u128);
        check_trial_count("region.seeds", self.seeds, trials)?;
        for (key, [lo, hi], positive) in [
            ("sigma_felt_cm", self.sigma_felt_cm, true),
            ("sigma_seen_cm", self.sigma_seen_cm, true),
            ("p_common", self.p_common, false),
        ] {
            let ok = lo.is_finite()
                && hi.is_finite()
                && lo <= hi
                && if positive {
                    lo > 0.0
                } else {
                    lo >= 0.0 && hi <= 1.0
                };
            if !ok {
                return Err(bad(
                    key,
                    format!("[{lo}, {hi}]"),
                    if positive {
                        "must be [low, high] with 0 < low ≤ high"
                    } else {
                        "must be [low, high] inside [0, 1]"
                    },
                ));
            }
        }
        Ok(())
    }
}

/// The class of a per-trial drift distribution (module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// Fraction intermediate ≥ 0.3 and bimodality coefficient < 5/9.
    Graded,
    /// Fraction intermediate < 0.3 and bimodality coefficient ≥ 5/9.
    AllOrNone,
    /// Any other combination.
    Neither,
    /// The measures are undefined (no spread).
    NoSpread,
}

impl Shape {
    /// The class of drifts with these two measures.
    pub fn of(bimodality: f64, intermediate: f64) -> Self {
        if !(bimodality.is_finite() && intermediate.is_finite()) {
            Shape::NoSpread
        } else if intermediate >= 0.3 && bimodality < 5.0 / 9.0 {
            Shape::Graded
        } else if intermediate < 0.3 && bimodality >= 5.0 / 9.0 {
            Shape::AllOrNone
        } else {
            Shape::Neither
        }
    }
}

/// The drift distribution of one account at one point of the region and one distance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegionPoint {
    /// The account.
    pub account: Account,
    /// The point's number within its account (free energy: 0 is the fit).
    pub sample: usize,
    /// The block of trials (module documentation of [`RegionOptions::blocks`]).
    pub block: usize,
    /// The point, `name=value; …`.
    pub params: String,
    /// Its χ² against the human table (free energy; NaN for causal inference).
    pub chi2: f64,
    /// Distance, cm.
    pub distance_cm: f64,
    /// Trials.
    pub n: usize,
    /// Mean drift, cm.
    pub drift_mean_cm: f64,
    /// SD of the drift, cm.
    pub drift_sd_cm: f64,
    /// Bimodality coefficient of the trial drifts.
    pub bimodality: f64,
    /// Fraction of trials intermediate.
    pub intermediate_fraction: f64,
    /// The class.
    pub shape: Shape,
}

/// Per account and distance: the fraction of the region's points in each class.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegionSummary {
    /// The account.
    pub account: Account,
    /// Distance, cm.
    pub distance_cm: f64,
    /// Points of the region.
    pub points: usize,
    /// Blocks of trials the shares are averaged over.
    pub blocks: usize,
    /// Fraction graded (mean over the blocks).
    pub graded: f64,
    /// Its seed-to-seed standard error (SD over blocks / √blocks; NaN for one block).
    pub graded_se: f64,
    /// Fraction all-or-none (mean over the blocks).
    pub all_or_none: f64,
    /// Its seed-to-seed standard error.
    pub all_or_none_se: f64,
    /// Fraction neither.
    pub neither: f64,
    /// Fraction without spread.
    pub no_spread: f64,
}

/// The result of [`region`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Region {
    /// The calibration whose region was sampled.
    pub fit: Calibration,
    /// The smallest χ² found.
    pub chi2_min: f64,
    /// Free-energy points drawn, and kept (the fit included).
    pub draws: usize,
    /// See `draws`.
    pub kept: usize,
    /// Every point × distance.
    pub points: Vec<RegionPoint>,
    /// Per account and distance.
    pub summary: Vec<RegionSummary>,
}

/// The synchronous streams of the region's trials.
fn streams(
    lab: &Lab,
    options: &RegionOptions,
    block: usize,
) -> Result<Vec<Arc<WorldStream>>, ExperimentError> {
    let first = options
        .first_seed
        .wrapping_add(block as u64 * options.seeds);
    (0..options.seeds)
        .into_par_iter()
        .map(|k| lab.stream(first.wrapping_add(k), Synchrony::Synchronous))
        .collect()
}

/// The free-energy rows of the estimator `estimator` at every distance (its trials on
/// `streams`).
fn fe_points(
    lab: &Lab,
    streams: &[Arc<WorldStream>],
    estimator: &EstimatorConfig,
    distances_cm: &[f64],
    cancel: &Cancel,
) -> Result<Vec<(f64, Vec<f64>)>, ExperimentError> {
    let mut config = lab.config().clone();
    config.estimator = estimator.clone();
    let lab = lab.with_config(config)?;
    let side = lab.config().grid.sides.first().copied().unwrap_or_default();
    let options = TrialOptions {
        cancel: cancel.clone(),
        ..TrialOptions::default()
    };
    distances_cm
        .par_iter()
        .map(|&d| {
            let drifts = streams
                .iter()
                .map(|stream| {
                    let c = Condition {
                        distance_cm: d,
                        side,
                        modality: Modality::Both,
                        synchrony: Synchrony::Synchronous,
                        variant: estimator.visuo_tactile,
                        seed: stream.seed(),
                        params: Default::default(),
                    };
                    lab.run_on(stream, &c, &options).map(|o| o.row.drift_cm)
                })
                .collect::<Result<Vec<f64>, _>>()?;
            Ok((d, drifts))
        })
        .collect()
}

/// The shape of the free-energy drift at each distance for one estimator: the region's
/// measurement at a single point (e.g. the paper's preset).
///
/// # Errors
/// Invalid options; errors of the trials.
pub fn fe_shapes(
    lab: &Lab,
    estimator: &EstimatorConfig,
    options: &RegionOptions,
    cancel: &Cancel,
) -> Result<Vec<RegionPoint>, ExperimentError> {
    options.validate()?;
    let streams = streams(lab, options, 0)?;
    let account = Account::FreeEnergy(estimator.visuo_tactile);
    Ok(
        fe_points(lab, &streams, estimator, &options.distances_cm, cancel)?
            .into_iter()
            .map(|(d, drifts)| point(account, 0, 0, String::new(), f64::NAN, d, &drifts))
            .collect(),
    )
}

fn point(
    account: Account,
    sample: usize,
    block: usize,
    params: String,
    chi2: f64,
    distance_cm: f64,
    drifts: &[f64],
) -> RegionPoint {
    let (drift_mean_cm, drift_sd_cm) = mean_sd(drifts);
    let bimodality = bimodality_coefficient(drifts);
    let intermediate = intermediate_fraction(drifts);
    RegionPoint {
        account,
        sample,
        block,
        params,
        chi2,
        distance_cm,
        n: drifts.len(),
        drift_mean_cm,
        drift_sd_cm,
        bimodality,
        intermediate_fraction: intermediate,
        shape: Shape::of(bimodality, intermediate),
    }
}

/// Samples the region (module documentation). `progress` is called once per point
/// measured (free-energy points kept, then causal-inference points × read-outs).
///
/// # Errors
/// [`ExperimentError::Config`] for invalid options (naming `region.<key>` or
/// `calibration.<key>`); errors of the calibration and the trials;
/// [`ExperimentError::Cancelled`].
pub fn region(
    lab: &Lab,
    human: &[HumanDrift],
    options: &RegionOptions,
    progress: &(dyn Fn() + Sync),
    cancel: &Cancel,
) -> Result<Region, ExperimentError> {
    options.validate()?;
    let fit = calibrate_with(lab, human, &options.calibration, cancel)?;
    let mut best = lab.config().estimator.clone();
    let mut free: Vec<Param> = Vec::new();
    for (name, value) in &fit.params {
        if let Some(p) = Param::from_name(name) {
            p.set(&mut best, *value);
            free.push(p);
        }
    }
    let c = &options.calibration;
    let worlds = CalibrationWorlds::new_with(lab, c.seeds, c.first_seed, cancel)?;
    // 1. Draws in the log box, each with its χ².
    let centre: Vec<f64> = free.iter().map(|p| p.get(&best).max(1e-12).ln()).collect();
    let half = options.span.ln();
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut draws: Vec<(Vec<f64>, f64)> = vec![(centre.clone(), fit.chi2)];
    let mut chi2_min = fit.chi2;
    let kept_of = |draws: &[(Vec<f64>, f64)], min: f64| {
        draws
            .iter()
            .filter(|(_, x)| *x <= min + options.delta_chi2)
            .count()
    };
    while draws.len() < options.max_draws && kept_of(&draws, chi2_min) < options.samples {
        cancel.check()?;
        let at: Vec<f64> = centre
            .iter()
            .map(|m| m + rng.random_range(-half..=half))
            .collect();
        let x = loss_of(lab, &worlds, &config_at(&best, &free, &at), human)?;
        chi2_min = chi2_min.min(x);
        draws.push((at, x));
    }
    let n_draws = draws.len() - 1;
    let kept: Vec<(usize, &Vec<f64>, f64)> = draws
        .iter()
        .filter(|(_, x)| *x <= chi2_min + options.delta_chi2)
        .take(options.samples)
        .enumerate()
        .map(|(i, (at, x))| (i, at, *x))
        .collect();
    let mut points = Vec::new();
    for block in 0..options.blocks {
        // 2. The free-energy shapes at each kept point.
        let streams = streams(lab, options, block)?;
        for &(sample, at, x) in &kept {
            let estimator = config_at(&best, &free, at);
            let params = free
                .iter()
                .map(|p| format!("{}={:.6}", p.name(), p.get(&estimator)))
                .collect::<Vec<_>>()
                .join("; ");
            let account = Account::FreeEnergy(estimator.visuo_tactile);
            for (d, drifts) in fe_points(lab, &streams, &estimator, &options.distances_cm, cancel)?
            {
                points.push(point(account, sample, block, params.clone(), x, d, &drifts));
            }
            progress();
        }
        // 3. The causal-inference observer over its ranges, on the same trials' strokes.
        let end_s = lab.config().trial.world_duration_s();
        let strokes: Vec<(u64, Vec<TouchTimes>)> = streams
            .iter()
            .map(|s| {
                let touch = s.touch_log();
                let n = touch.pairs_by(end_s + 1e-9);
                let times = touch.pairs()[..n]
                    .iter()
                    .map(|p| TouchTimes {
                        seen_s: p.seen_s - p.start_s,
                        felt_s: p.felt_s - p.start_s,
                    })
                    .collect();
                (s.seed(), times)
            })
            .collect();
        let log_uniform = |rng: &mut ChaCha8Rng, [lo, hi]: [f64; 2]| {
            if hi > lo {
                rng.random_range(lo.ln()..=hi.ln()).exp()
            } else {
                lo
            }
        };
        // Its own stream of draws, so the observer's points do not depend on how many
        // free-energy points were drawn.
        let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
        rng.set_stream(1);
        for sample in 0..options.bci_samples {
            cancel.check()?;
            let mut bci = options.bci;
            bci.space.sigma_felt_cm = log_uniform(&mut rng, options.sigma_felt_cm);
            bci.space.sigma_seen_cm = log_uniform(&mut rng, options.sigma_seen_cm);
            let [lo, hi] = options.p_common;
            bci.p_common = if hi > lo {
                rng.random_range(lo..=hi)
            } else {
                lo
            };
            let observer =
                CausalInference::new(bci).map_err(|e| bad("bci", String::new(), &e.to_string()))?;
            let params = format!(
                "sigma_felt_cm={:.4}; sigma_seen_cm={:.4}; p_common={:.4}",
                bci.space.sigma_felt_cm, bci.space.sigma_seen_cm, bci.p_common
            );
            for &readout in &options.bci_readouts {
                let rows: Vec<RegionPoint> = options
                    .distances_cm
                    .par_iter()
                    .map(|&d| {
                        let drifts = strokes
                            .iter()
                            .map(|(seed, times)| {
                                let stimuli: Vec<Stimulus> = times
                                    .iter()
                                    .map(|&touch| Stimulus {
                                        real_hand_cm: 0.0,
                                        rubber_hand_cm: d,
                                        touch: Some(touch),
                                    })
                                    .collect();
                                let reads = simulate_trial(&observer, readout, &stimuli, *seed)?;
                                Ok(reads.last().map_or(0.0, |r| r.drift_cm))
                            })
                            .collect::<Result<Vec<f64>, rhi_core::CoreError>>()?;
                        Ok(point(
                            Account::CausalInference(readout),
                            sample,
                            block,
                            params.clone(),
                            f64::NAN,
                            d,
                            &drifts,
                        ))
                    })
                    .collect::<Result<_, ExperimentError>>()?;
                points.extend(rows);
                progress();
            }
        }
    }
    let summary = summarise(&points);
    Ok(Region {
        fit,
        chi2_min,
        draws: n_draws,
        kept: kept.len(),
        points,
        summary,
    })
}

/// The fraction of each class per account and distance, in order of first appearance:
/// per block of trials, then the mean over the blocks with its standard error.
pub fn summarise(points: &[RegionPoint]) -> Vec<RegionSummary> {
    let mut order: Vec<(Account, u64)> = Vec::new();
    for p in points {
        let k = (p.account, p.distance_cm.to_bits());
        if !order.contains(&k) {
            order.push(k);
        }
    }
    let mut blocks: Vec<usize> = points.iter().map(|p| p.block).collect();
    blocks.sort_unstable();
    blocks.dedup();
    let mean_se = |v: &[f64]| -> (f64, f64) {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let se = if v.len() > 1 {
            (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0) / n).sqrt()
        } else {
            f64::NAN
        };
        (m, se)
    };
    order
        .into_iter()
        .map(|(account, d)| {
            let shares: Vec<[f64; 4]> = blocks
                .iter()
                .map(|&b| {
                    let group: Vec<&RegionPoint> = points
                        .iter()
                        .filter(|p| {
                            p.account == account && p.distance_cm.to_bits() == d && p.block == b
                        })
                        .collect();
                    let n = group.len().max(1) as f64;
                    let share = |s: Shape| group.iter().filter(|p| p.shape == s).count() as f64 / n;
                    [
                        share(Shape::Graded),
                        share(Shape::AllOrNone),
                        share(Shape::Neither),
                        share(Shape::NoSpread),
                    ]
                })
                .collect();
            let column = |i: usize| shares.iter().map(|s| s[i]).collect::<Vec<f64>>();
            let (graded, graded_se) = mean_se(&column(0));
            let (all_or_none, all_or_none_se) = mean_se(&column(1));
            let points_per_block = points
                .iter()
                .filter(|p| {
                    p.account == account && p.distance_cm.to_bits() == d && p.block == blocks[0]
                })
                .count();
            RegionSummary {
                account,
                distance_cm: f64::from_bits(d),
                points: points_per_block,
                blocks: blocks.len(),
                graded,
                graded_se,
                all_or_none,
                all_or_none_se,
                neither: mean_se(&column(2)).0,
                no_spread: mean_se(&column(3)).0,
            }
        })
        .collect()
}
