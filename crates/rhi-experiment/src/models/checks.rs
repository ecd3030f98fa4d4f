//! Predictive checks of the fitted rivals beside the data: under each rival's fit,
//! `cohorts` cohorts of the data's design are simulated (at each distance the data's n
//! participants), and per distance the cohort's SD, share of participants with a negative
//! drift, skewness and bimodality coefficient are read. Each row gives the data's value
//! (NaN where a summary table does not have it: the share, the skewness and the
//! bimodality need the participants), the median and the 95 % interval of the simulated
//! cohorts, and the share of simulated cohorts at or above the data's value (a predictive
//! p-value; near 0 or 1 the rival misses that feature).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use rhi_sim::cancel::Cancel;
use serde::{Deserialize, Serialize};

use super::ModelComparison;
use super::data::Observations;
use super::rivals::{ModelSet, RivalModel};
use crate::ExperimentError;
use crate::compare::bimodality_coefficient;

/// How to check. Every field says its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CheckOptions {
    /// Simulated cohorts per rival. Default 1000.
    pub cohorts: usize,
    /// Seed. Default 0.
    pub seed: u64,
}

impl Default for CheckOptions {
    fn default() -> Self {
        Self {
            cohorts: 1000,
            seed: 0,
        }
    }
}

/// One quantity at one distance under one rival.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckRow {
    /// The rival.
    pub model: String,
    /// Distance, cm.
    pub distance_cm: f64,
    /// `sd_cm`, `share_negative`, `skewness` or `bimodality`.
    pub quantity: String,
    /// The data's value (NaN where the data do not have it).
    pub data: f64,
    /// Median over the simulated cohorts.
    pub predictive_median: f64,
    /// 2.5 % of the simulated cohorts.
    pub predictive_lo_95: f64,
    /// 97.5 %.
    pub predictive_hi_95: f64,
    /// Share of simulated cohorts at or above the data's value (NaN without data).
    pub p_at_or_above: f64,
}

/// The names of the quantities, in the order of the rows.
pub const QUANTITIES: [&str; 4] = ["sd_cm", "share_negative", "skewness", "bimodality"];

fn quantities(values: &[f64]) -> [f64; 4] {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let m2 = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    let m3 = values.iter().map(|v| (v - mean).powi(3)).sum::<f64>() / n;
    let sd = if n > 1.0 {
        (m2 * n / (n - 1.0)).sqrt()
    } else {
        f64::NAN
    };
    let skew = if m2 > 0.0 && n > 2.0 {
        (n * (n - 1.0)).sqrt() / (n - 2.0) * m3 / m2.powf(1.5)
    } else {
        f64::NAN
    };
    [
        sd,
        values.iter().filter(|v| **v < 0.0).count() as f64 / n,
        skew,
        bimodality_coefficient(values),
    ]
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * q;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// The predictive checks of every fit of `comparison` against `obs` (module
/// documentation).
///
/// # Errors
/// [`ExperimentError::Config`] naming `models.checks.cohorts` outside 10 … 100000;
/// [`ExperimentError::Cancelled`] once `cancel` is set (checked before every cohort).
pub fn predictive_checks(
    set: &ModelSet,
    comparison: &ModelComparison,
    obs: &Observations,
    options: &CheckOptions,
    cancel: &Cancel,
) -> Result<Vec<CheckRow>, ExperimentError> {
    if !(10..=100_000).contains(&options.cohorts) {
        return Err(ExperimentError::config(
            "models.checks.cohorts",
            options.cohorts,
            "must be in 10 … 100000",
        ));
    }
    let data: Vec<[f64; 4]> = (0..obs.distances_cm.len())
        .map(|k| match &obs.participants {
            Some(ps) => {
                let values: Vec<f64> = ps.iter().filter_map(|p| p.drift_cm[k]).collect();
                quantities(&values)
            }
            None => [obs.summaries[k].sd, f64::NAN, f64::NAN, f64::NAN],
        })
        .collect();
    let most = obs
        .summaries
        .iter()
        .map(|s| s.n as usize)
        .max()
        .unwrap_or(2);
    let rows: Vec<Vec<CheckRow>> = comparison
        .fits
        .par_iter()
        .enumerate()
        .filter_map(|(g, f)| RivalModel::new(f.rival, set).map(|m| (g, f, m)))
        .map(|(g, f, model)| -> Result<Vec<CheckRow>, ExperimentError> {
            // Per distance and quantity: the simulated cohorts' values.
            let mut sims: Vec<Vec<Vec<f64>>> = (0..obs.distances_cm.len())
                .map(|_| {
                    (0..4)
                        .map(|_| Vec::with_capacity(options.cohorts))
                        .collect()
                })
                .collect();
            for c in 0..options.cohorts {
                cancel.check()?;
                let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
                rng.set_stream((g * 1_000_003 + c) as u64);
                let people = model.simulate(&f.u, most, &mut rng);
                for (k, s) in obs.summaries.iter().enumerate() {
                    let values: Vec<f64> = people[..s.n as usize].iter().map(|p| p[k]).collect();
                    for (q, v) in quantities(&values).into_iter().enumerate() {
                        sims[k][q].push(v);
                    }
                }
            }
            let mut out = Vec::new();
            for (k, per_q) in sims.iter_mut().enumerate() {
                for (q, values) in per_q.iter_mut().enumerate() {
                    values.retain(|v| v.is_finite());
                    values.sort_by(f64::total_cmp);
                    let d = data[k][q];
                    out.push(CheckRow {
                        model: f.rival.name(),
                        distance_cm: obs.distances_cm[k],
                        quantity: QUANTITIES[q].to_owned(),
                        data: d,
                        predictive_median: quantile(values, 0.5),
                        predictive_lo_95: quantile(values, 0.025),
                        predictive_hi_95: quantile(values, 0.975),
                        p_at_or_above: if d.is_finite() && !values.is_empty() {
                            values.iter().filter(|v| **v >= d).count() as f64 / values.len() as f64
                        } else {
                            f64::NAN
                        },
                    });
                }
            }
            Ok(out)
        })
        .collect::<Result<_, ExperimentError>>()?;
    Ok(rows.into_iter().flatten().collect())
}
