//! Fusion against hypothesis selection on the same stimuli (`rhi compare`): the free-energy
//! estimator ([`rhi_core::fe`], both visuo-tactile readings) and the Bayesian
//! causal-inference observer ([`rhi_core::bci`], each read-out) run on the very same
//! simulated trials, and the per-trial drifts are summarised so that the difference
//! between a graded and an all-or-none account is a number.
//!
//! # The same stimuli
//!
//! For each seed and synchrony the world is simulated once ([`Lab::stream`]): physics,
//! sensor noise, the experimenter's strokes and their detected onsets. Every distance
//! replays it, as in [`crate::sweep`].
//!
//! - **Free energy.** The trial of SPEC.md §4 in modality `both` (settle with
//!   proprioception, then stimulation), exactly as [`Lab::run_trial`] runs it. Its drift
//!   (end-effector toward the fake arm) rises during each stroke and relaxes between
//!   strokes, within each 2 s stroke cycle (at 15 cm between about 0.1 and 1.4 cm). So the drift at stimulation time t is the mean
//!   over the window of `fe_window_s` (default one stroke period) ending at
//!   `settle_s + t`. The end-of-trial drift of `rhi replicate` is the instant value at
//!   12 s, 0.1 s after a stroke, near the cycle's peak; `fe_window_s = 0` gives
//!   that instant reading here.
//! - **Causal inference.** One stroke of the observer per stroke of the experimenter
//!   that was both seen (visual onset on the fake arm) and felt (tactile onset on the
//!   skin) in the trial. Its touch times are those detected onsets, measured from the
//!   stroke's scheduled visual start (so the prior N(μ_τ, σ_τ²) is over when within a
//!   stroke a touch is detected). Space is the line through both hands: the real hand
//!   at 0 cm and the rubber hand at the condition's distance, the felt and seen
//!   position cues drawn with the observer's noise (ChaCha8 seeded with the trial's
//!   seed: the same draws at every distance and for every read-out, common random
//!   numbers). The drift at stimulation time t is that of the read-out after the last
//!   stroke whose two onsets were detected by `settle_s + t` (0 before the first).
//!
//! # Measures of the per-trial drift distribution ([`CompareSummary`])
//!
//! - **Bimodality coefficient** (SAS; Pfister et al. 2013, Front. Psychol. 4:700):
//!   BC = (G₁² + 1) / (G₂ + 3(n−1)²/((n−2)(n−3))), G₁ and G₂ the sample skewness and
//!   excess kurtosis with the small-sample corrections (scipy's `skew(bias=False)`,
//!   `kurtosis(bias=False)`). 1/3 for a normal distribution, 5/9 for a uniform one; above
//!   5/9 suggests bimodality. NaN for fewer than 4 trials or no spread.
//! - **Fraction intermediate**: the fraction of trials whose drift lies strictly inside
//!   the middle half of the range between the 5th and the 95th percentile (linear
//!   interpolation, numpy's default) of the condition's trial drifts. About 0.59 for a
//!   normal distribution, 0.5 for a uniform one, and near 0 for two separated clusters
//!   (all-or-none drift: no trial lies between "no drift" and "captured"). NaN if the
//!   two percentiles coincide.

use crate::ExperimentError;
use crate::Lab;
use crate::config::{Account, CompareConfig, Condition, ExperimentConfig};
use crate::protocol::TrialOptions;
use crate::protocol::TrialRecord;
use crate::sweep::mean_sd;
use rayon::prelude::*;
use rhi_core::bci::{CausalInference, Stimulus, TouchTimes, simulate_trial};
use rhi_core::fe::{Modality, VisuoTactile};
use rhi_sim::cancel::Cancel;
use rhi_sim::experimenter::Synchrony;
use rhi_sim::perception::TouchLog;
use serde::Serialize;

/// The drift of one trial of one account at one stimulation time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareRow {
    /// The account (`fe_likelihood`, …, `bci_matching`).
    pub account: Account,
    /// Distance between the real and the rubber hand, cm.
    pub distance_cm: f64,
    /// Synchrony of the stroking.
    pub synchrony: Synchrony,
    /// Seed of the trial's world (and of the observer's cue noise).
    pub seed: u64,
    /// Stimulation time of the read-out, s after the start of the stimulation.
    pub stimulation_s: f64,
    /// Strokes both seen and felt by then (the causal-inference observer's evidence).
    pub strokes: u32,
    /// Drift of the (estimated or reported) real hand toward the rubber hand, cm.
    pub drift_cm: f64,
    /// drift_cm / distance_cm.
    pub relative_drift: f64,
    /// P(C = 1 | strokes so far) of the causal-inference observer (its prior p_common
    /// before the first stroke); NaN for the free-energy estimator.
    pub posterior_common: f64,
}

/// The per-trial drift distribution of one account in one condition.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareSummary {
    /// The account.
    pub account: Account,
    /// Distance, cm.
    pub distance_cm: f64,
    /// Synchrony.
    pub synchrony: Synchrony,
    /// Stimulation time, s.
    pub stimulation_s: f64,
    /// Trials.
    pub n: usize,
    /// Mean drift, cm.
    pub drift_mean_cm: f64,
    /// Sample standard deviation of the drift, cm.
    pub drift_sd_cm: f64,
    /// Bimodality coefficient of the trial drifts ([`bimodality_coefficient`]).
    pub bimodality: f64,
    /// Fraction of trials with intermediate drift ([`intermediate_fraction`]).
    pub intermediate_fraction: f64,
    /// Mean posterior probability of a common cause (NaN for the free-energy estimator).
    pub posterior_mean: f64,
}

/// The bimodality coefficient of `values` (module documentation); NaN for fewer than 4
/// values, a non-finite value, or no spread.
pub fn bimodality_coefficient(values: &[f64]) -> f64 {
    let n = values.len();
    if n < 4 || values.iter().any(|v| !v.is_finite()) {
        return f64::NAN;
    }
    let nf = n as f64;
    let mean = values.iter().sum::<f64>() / nf;
    let (mut m2, mut m3, mut m4) = (0.0, 0.0, 0.0);
    for v in values {
        let d = v - mean;
        m2 += d * d;
        m3 += d * d * d;
        m4 += d * d * d * d;
    }
    m2 /= nf;
    m3 /= nf;
    m4 /= nf;
    // Relative to the values' own scale: float noise of equal values is no spread.
    let scale = values
        .iter()
        .fold(0.0f64, |a, v| a.max(v.abs()))
        .max(1e-300);
    if m2.sqrt() <= 1e-12 * scale {
        return f64::NAN;
    }
    let g1 = m3 / m2.powf(1.5);
    let g2 = m4 / (m2 * m2) - 3.0;
    let skew = (nf * (nf - 1.0)).sqrt() / (nf - 2.0) * g1;
    let kurt = (nf - 1.0) / ((nf - 2.0) * (nf - 3.0)) * ((nf + 1.0) * g2 + 6.0);
    (skew * skew + 1.0) / (kurt + 3.0 * (nf - 1.0).powi(2) / ((nf - 2.0) * (nf - 3.0)))
}

/// The q-quantile of sorted values by linear interpolation (numpy's default).
fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q;
    let (lo, frac) = (h.floor() as usize, h - h.floor());
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + frac * (sorted[hi] - sorted[lo])
}

/// The fraction of `values` strictly inside the middle half of the range between their
/// 5th and 95th percentiles (module documentation); NaN for no values, a non-finite
/// value, or coinciding percentiles.
pub fn intermediate_fraction(values: &[f64]) -> f64 {
    if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
        return f64::NAN;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let (p5, p95) = (
        quantile_sorted(&sorted, 0.05),
        quantile_sorted(&sorted, 0.95),
    );
    let span = p95 - p5;
    let scale = p5.abs().max(p95.abs()).max(1e-300);
    if span <= 1e-12 * scale {
        return f64::NAN;
    }
    let (lo, hi) = (p5 + 0.25 * span, p95 - 0.25 * span);
    values.iter().filter(|&&v| v > lo && v < hi).count() as f64 / values.len() as f64
}

/// The observer's stroke of each stroke that was both seen and felt (the stream's
/// [`TouchLog::pairs`]): its onsets measured from the stroke's scheduled visual start.
fn observer_strokes(touch: &TouchLog) -> Vec<TouchTimes> {
    touch
        .pairs()
        .iter()
        .map(|p| TouchTimes {
            seen_s: p.seen_s - p.start_s,
            felt_s: p.felt_s - p.start_s,
        })
        .collect()
}

/// Runs the comparison: every distance × synchrony × seed of `compare`, each account,
/// each stimulation time, on `lab`'s learned g_v and configuration (the trial is
/// lengthened to `settle_s` + the largest stimulation time). Rows come in a fixed order
/// (synchrony, seed, distance, account, time), whatever the number of threads.
/// `progress` is called once per simulated world (seed and synchrony).
///
/// # Errors
/// [`ExperimentError::Config`] for an invalid `compare` (naming the key); the first failing
/// trial's error, prefixed by its condition.
pub fn compare(
    lab: &Lab,
    compare: &CompareConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<CompareRow>, ExperimentError> {
    compare_with(lab, compare, progress, &Cancel::never())
}

/// [`compare`] that stops once `cancel` is set (polled before every world tick and
/// estimator step).
///
/// # Errors
/// [`ExperimentError::Cancelled`]; otherwise as [`compare`].
pub fn compare_with(
    lab: &Lab,
    compare: &CompareConfig,
    progress: &(dyn Fn() + Sync),
    cancel: &Cancel,
) -> Result<Vec<CompareRow>, ExperimentError> {
    compare.validate()?;
    if lab.config().trial.readout == crate::config::Readout::Localisation {
        // The localisation protocol moves the stimulation and stops the stroking: the
        // stimulation times below would read the wrong phase.
        return Err(ExperimentError::Config {
            key: "trial.readout".to_owned(),
            value: "localisation".to_owned(),
            reason: "the comparison reads the drift at stimulation times during the stroking \
                     (compare.fe_window_s); use end or cycle_mean"
                .to_owned(),
        });
    }
    let times = compare.times();
    let last = times.last().copied().unwrap_or(0.0);
    let mut config: ExperimentConfig = lab.config().clone();
    // One more step than needed, so that the read-out at the last time exists.
    config.trial.duration_s = config.trial.settle_s + last + config.estimator.dt_s;
    let lab = lab.with_config(config)?;
    let settle_s = lab.config().trial.settle_s;
    let observer = CausalInference::new(compare.bci)?;
    let accounts = compare.accounts();
    let worlds: Vec<(Synchrony, u64)> = compare
        .synchrony
        .iter()
        .flat_map(|&s| (0..compare.seeds).map(move |k| (s, compare.first_seed.wrapping_add(k))))
        .collect();
    let options = TrialOptions {
        record: true,
        mcap: None,
        cancel: cancel.clone(),
        live: None,
        image_rate_hz: None,
        keep_live: None,
    };
    let done: Vec<Vec<CompareRow>> = worlds
        .par_iter()
        .map(|&(synchrony, seed)| {
            let condition = |distance_cm: f64, variant: VisuoTactile| Condition {
                distance_cm,
                side: compare.side,
                modality: Modality::Both,
                synchrony,
                variant,
                seed,
                params: Default::default(),
            };
            let first = condition(compare.distances_cm[0], VisuoTactile::Likelihood);
            let failed = |c: &Condition, e: ExperimentError| match e {
                ExperimentError::Cancelled => e,
                e => ExperimentError::Trial {
                    condition: c.to_string(),
                    source: Box::new(e),
                },
            };
            let stream = lab
                .simulate_stream_with(seed, synchrony, cancel)
                .map_err(|e| failed(&first, e))?;
            let touch = stream.touch_log();
            let strokes = observer_strokes(touch);
            let mut rows = Vec::new();
            for &distance_cm in &compare.distances_cm {
                for &account in &accounts {
                    // (drift, posterior) at each read-out time.
                    let readings: Vec<(f64, f64)> = match account {
                        Account::FreeEnergy(variant) => {
                            let c = condition(distance_cm, variant);
                            let outcome = lab
                                .run_on(&stream, &c, &options)
                                .map_err(|e| failed(&c, e))?;
                            times
                                .iter()
                                .map(|&t| {
                                    let at = settle_s + t + 1e-9;
                                    (
                                        fe_drift(outcome.record.as_ref(), at, compare.fe_window_s),
                                        f64::NAN,
                                    )
                                })
                                .collect()
                        }
                        Account::CausalInference(readout) => {
                            let stimuli: Vec<Stimulus> = strokes
                                .iter()
                                .map(|&touch| Stimulus {
                                    real_hand_cm: 0.0,
                                    rubber_hand_cm: distance_cm,
                                    touch: Some(touch),
                                })
                                .collect();
                            let c = condition(distance_cm, VisuoTactile::Likelihood);
                            let reads = simulate_trial(&observer, readout, &stimuli, seed)
                                .map_err(|e| failed(&c, e.into()))?;
                            times
                                .iter()
                                .map(|&t| {
                                    let k = touch.pairs_by(settle_s + t + 1e-9);
                                    match k.checked_sub(1).and_then(|i| reads.get(i)) {
                                        Some(r) => (r.drift_cm, r.estimates.p_common_posterior),
                                        None => (0.0, compare.bci.p_common),
                                    }
                                })
                                .collect()
                        }
                    };
                    for (&t, (drift_cm, posterior_common)) in times.iter().zip(readings) {
                        rows.push(CompareRow {
                            account,
                            distance_cm,
                            synchrony,
                            seed,
                            stimulation_s: t,
                            strokes: touch.pairs_by(settle_s + t + 1e-9) as u32,
                            drift_cm,
                            relative_drift: drift_cm / distance_cm,
                            posterior_common,
                        });
                    }
                }
            }
            progress();
            Ok(rows)
        })
        .collect::<Result<_, ExperimentError>>()?;
    Ok(done.into_iter().flatten().collect())
}

/// The free-energy drift read out at time `at_s`: its mean over the steps in
/// (`at_s − window_s`, `at_s`], or the last step's drift at or before `at_s` when that
/// window holds no step (`window_s` = 0: the instant value); 0 without a record.
fn fe_drift(record: Option<&TrialRecord>, at_s: f64, window_s: f64) -> f64 {
    let Some(record) = record else {
        return 0.0;
    };
    let upto = || record.world().iter().take_while(|s| s.time_s <= at_s);
    let (sum, n) = upto()
        .filter(|s| s.time_s > at_s - window_s)
        .fold((0.0, 0usize), |(sum, n), s| (sum + s.drift_cm, n + 1));
    if n > 0 {
        sum / n as f64
    } else {
        upto().last().map_or(0.0, |s| s.drift_cm)
    }
}

/// Mean, spread and the two shape measures per account, distance, synchrony and
/// stimulation time, in order of first appearance.
pub fn summarise_compare(rows: &[CompareRow]) -> Vec<CompareSummary> {
    type Key = (Account, u64, Synchrony, u64);
    let key = |r: &CompareRow| -> Key {
        (
            r.account,
            r.distance_cm.to_bits(),
            r.synchrony,
            r.stimulation_s.to_bits(),
        )
    };
    let mut order: Vec<Key> = Vec::new();
    let mut groups: std::collections::HashMap<Key, Vec<&CompareRow>> =
        std::collections::HashMap::new();
    for r in rows {
        let k = key(r);
        let group = groups.entry(k).or_default();
        if group.is_empty() {
            order.push(k);
        }
        group.push(r);
    }
    order
        .into_iter()
        .filter_map(|k| {
            let group = groups.get(&k)?;
            let first = group.first()?;
            let drifts: Vec<f64> = group.iter().map(|r| r.drift_cm).collect();
            let (drift_mean_cm, drift_sd_cm) = mean_sd(&drifts);
            let posterior: Vec<f64> = group.iter().map(|r| r.posterior_common).collect();
            Some(CompareSummary {
                account: first.account,
                distance_cm: first.distance_cm,
                synchrony: first.synchrony,
                stimulation_s: first.stimulation_s,
                n: group.len(),
                drift_mean_cm,
                drift_sd_cm,
                bimodality: bimodality_coefficient(&drifts),
                intermediate_fraction: intermediate_fraction(&drifts),
                posterior_mean: mean_sd(&posterior).0,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rhi_core::bci::BciConfig;

    #[test]
    fn bimodality_of_known_shapes() {
        // A two-point distribution with equal weights: skewness 0, excess kurtosis −2
        // (population); the sample formula tends to 1 as n grows.
        let two: Vec<f64> = (0..1000).map(|i| f64::from(i % 2)).collect();
        assert!((bimodality_coefficient(&two) - 1.0).abs() < 0.01);
        // A uniform grid: population BC = 1/(−1.2 + 3) = 5/9.
        let uniform: Vec<f64> = (0..10_000).map(f64::from).collect();
        assert!((bimodality_coefficient(&uniform) - 5.0 / 9.0).abs() < 1e-3);
        assert!(bimodality_coefficient(&[1.0, 2.0, 3.0]).is_nan());
        assert!(bimodality_coefficient(&[2.0; 10]).is_nan());
    }

    #[test]
    fn intermediate_fraction_of_known_shapes() {
        let uniform: Vec<f64> = (0..10_001).map(f64::from).collect();
        // p5 = 500, p95 = 9500: strictly inside (2750, 7250) are 2751..=7249.
        let f = intermediate_fraction(&uniform);
        assert!((f - 4499.0 / 10_001.0).abs() < 1e-12, "{f}");
        let clusters: Vec<f64> = (0..100)
            .map(|i| if i % 2 == 0 { 0.0 } else { 10.0 } + f64::from(i % 7) * 0.01)
            .collect();
        assert_eq!(intermediate_fraction(&clusters), 0.0);
        assert!(intermediate_fraction(&[3.0; 5]).is_nan());
    }

    #[test]
    fn bad_config_names_the_key() {
        let bad = CompareConfig {
            stimulation_s: vec![5.0, -1.0],
            ..CompareConfig::default()
        };
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.contains("compare.stimulation_s"), "{e}");
        let bci = BciConfig {
            p_common: 1.5,
            ..BciConfig::default()
        };
        let bad = CompareConfig {
            bci,
            ..CompareConfig::default()
        };
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.contains("compare.bci"), "{e}");
    }
}
