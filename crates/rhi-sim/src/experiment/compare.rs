//! Fusion against hypothesis selection on the same stimuli (issue 7): the free-energy
//! estimator ([`rhi_core::fe`], both visuo-tactile readings) and the Bayesian
//! causal-inference observer ([`rhi_core::bci`], each read-out) run on the very same
//! simulated trials, and the per-trial drifts are summarised so that the difference
//! between a graded and an all-or-none account is a number.
//!
//! # The same stimuli
//!
//! For each seed and synchrony the world is simulated once ([`Lab::stream`]): physics,
//! sensor noise, the experimenter's strokes and their detected onsets. Every distance
//! replays it, as in [`super::sweep`].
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

use super::config::{Condition, ExperimentConfig, ROBOT_DISTANCES_CM};
use super::runner::{Lab, StepRecord, Stream, TrialOptions};
use super::sweep::{describe, mean_sd};
use crate::SimError;
use crate::experimenter::{Edge, Sense, Synchrony};
use crate::fake_arm::Side;
use rayon::prelude::*;
use rhi_core::bci::{BciConfig, CausalInference, Readout, Stimulus, TouchTimes, simulate_trial};
use rhi_core::fe::{Modality, VisuoTactile};
use serde::{Deserialize, Serialize};

/// The comparison's grid and the causal-inference observer (`[compare]` in a TOML file).
/// Every field says its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CompareConfig {
    /// Distances between the real and the rubber hand, cm. Default the robot's 10, 15,
    /// …, 40 (SPEC.md §4).
    pub distances_cm: Vec<f64>,
    /// Synchrony of the stroking. Default synchronous and asynchronous.
    pub synchrony: Vec<Synchrony>,
    /// Side of the fake arm. Default medial.
    pub side: Side,
    /// Trials (seeds) per distance and synchrony. Default 30.
    pub seeds: u64,
    /// First seed. Default 1.
    pub first_seed: u64,
    /// Stimulation times at which the drift is read out, s after the start of the
    /// stimulation (the trial lasts `trial.settle_s` + the largest). Default 6, 20, 60:
    /// the robot's 7 s of stimulation (SPEC.md §4) and up to the minute or so of a
    /// human experiment.
    pub stimulation_s: Vec<f64>,
    /// Window of the free-energy drift's read-out, s: its mean over the `fe_window_s`
    /// before the read-out time (module documentation); 0 = the instant value. Default
    /// 2 s, one stroke period (SPEC.md §3).
    pub fe_window_s: f64,
    /// The free-energy readings compared. Default both (`likelihood`, `gated_fusion`).
    pub variants: Vec<VisuoTactile>,
    /// The causal-inference read-outs compared. Default all three (`selection`,
    /// `averaging`, `matching`).
    pub readouts: Vec<Readout>,
    /// The causal-inference observer. Default [`BciConfig::default`] (space and time,
    /// p_common 0.5).
    pub bci: BciConfig,
}

impl Default for CompareConfig {
    fn default() -> Self {
        Self {
            distances_cm: ROBOT_DISTANCES_CM.to_vec(),
            synchrony: vec![Synchrony::Synchronous, Synchrony::Asynchronous],
            side: Side::Medial,
            seeds: 30,
            first_seed: 1,
            stimulation_s: vec![7.0, 20.0, 60.0],
            fe_window_s: 2.0,
            variants: vec![VisuoTactile::Likelihood, VisuoTactile::GatedFusion],
            readouts: Readout::ALL.to_vec(),
            bci: BciConfig::default(),
        }
    }
}

impl CompareConfig {
    /// Checks the lists and the observer.
    ///
    /// # Errors
    /// [`SimError::Config`] naming the key (`compare.…`).
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |key: &str, value: String, reason: &str| SimError::Config {
            key: format!("compare.{key}"),
            value,
            reason: reason.to_owned(),
        };
        if self.distances_cm.is_empty() {
            return Err(bad(
                "distances_cm",
                "[]".into(),
                "needs at least one distance",
            ));
        }
        if let Some(d) = self
            .distances_cm
            .iter()
            .find(|d| !(d.is_finite() && **d > 0.0 && **d <= 200.0))
        {
            return Err(bad("distances_cm", d.to_string(), "must be in (0, 200] cm"));
        }
        if self.synchrony.is_empty() {
            return Err(bad("synchrony", "[]".into(), "needs at least one"));
        }
        if self.seeds == 0 {
            return Err(bad("seeds", "0".into(), "needs at least one trial"));
        }
        if self.stimulation_s.is_empty() {
            return Err(bad("stimulation_s", "[]".into(), "needs at least one time"));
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
        if !(self.fe_window_s.is_finite() && (0.0..=60.0).contains(&self.fe_window_s)) {
            return Err(bad(
                "fe_window_s",
                self.fe_window_s.to_string(),
                "must be in [0, 60] s",
            ));
        }
        if self.variants.is_empty() && self.readouts.is_empty() {
            return Err(bad(
                "variants",
                "[]".into(),
                "with no readouts either, there is nothing to compare",
            ));
        }
        CausalInference::new(self.bci).map_err(|e| bad("bci", String::new(), &e.to_string()))?;
        Ok(())
    }

    /// The stimulation times, sorted, without repeats.
    fn times(&self) -> Vec<f64> {
        let mut t = self.stimulation_s.clone();
        t.sort_by(f64::total_cmp);
        t.dedup();
        t
    }

    /// The accounts compared, in the order of the tables.
    pub fn accounts(&self) -> Vec<Account> {
        let mut a: Vec<Account> = self
            .variants
            .iter()
            .map(|&v| Account::FreeEnergy(v))
            .collect();
        a.extend(self.readouts.iter().map(|&r| Account::CausalInference(r)));
        a
    }
}

/// One of the compared accounts of the drift.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Account {
    /// The free-energy estimator with this visuo-tactile reading (prediction-error
    /// fusion).
    FreeEnergy(VisuoTactile),
    /// The causal-inference observer with this read-out.
    CausalInference(Readout),
}

impl Account {
    /// The name in tables: `fe_likelihood`, `fe_gated_fusion`, `bci_selection`,
    /// `bci_averaging`, `bci_matching`.
    pub fn name(self) -> String {
        match self {
            Account::FreeEnergy(v) => format!("fe_{}", super::serde_name(&v)),
            Account::CausalInference(r) => format!("bci_{}", r.name()),
        }
    }

    /// A label for figures and printed tables.
    pub fn label(self) -> String {
        match self {
            Account::FreeEnergy(VisuoTactile::Likelihood) => "FE likelihood".to_owned(),
            Account::FreeEnergy(VisuoTactile::GatedFusion) => "FE gated fusion".to_owned(),
            Account::CausalInference(r) => format!("BCI {}", r.name()),
        }
    }
}

impl Serialize for Account {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.name())
    }
}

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

/// One stroke that was both seen and felt: its onsets from the stroke's scheduled
/// visual start, and when the observer had both.
#[derive(Debug, Clone, Copy, PartialEq)]
struct StrokePair {
    touch: TouchTimes,
    available_s: f64,
}

/// The seen-and-felt strokes of a simulated trial, in order: each detected visual onset
/// paired with the first tactile onset within its stroke's period (from its scheduled
/// visual start to the next).
fn stroke_pairs(stream: &Stream) -> Vec<StrokePair> {
    let (mut visual, mut tactile) = (Vec::new(), Vec::new());
    for tick in stream.ticks() {
        for e in &tick.truth.touch_events {
            if e.edge == Edge::Onset {
                match e.sense {
                    Sense::Visual => visual.push((e.stroke as usize, e.time_s)),
                    Sense::Tactile => tactile.push(e.time_s),
                }
            }
        }
    }
    let starts = stream.world().experimenter().schedule().visual_starts_s();
    let period = stream.world().config().experimenter.stroke.period_s;
    visual
        .into_iter()
        .filter_map(|(k, seen)| {
            let start = *starts.get(k)?;
            let end = starts.get(k + 1).copied().unwrap_or(start + period);
            let felt = tactile.iter().copied().find(|&t| t >= start && t < end)?;
            Some(StrokePair {
                touch: TouchTimes {
                    seen_s: seen - start,
                    felt_s: felt - start,
                },
                available_s: seen.max(felt),
            })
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
/// [`SimError::Config`] for an invalid `compare` (naming the key); the first failing
/// trial's error, prefixed by its condition.
pub fn compare(
    lab: &Lab,
    compare: &CompareConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<CompareRow>, SimError> {
    compare.validate()?;
    let times = compare.times();
    let last = times.last().copied().unwrap_or(0.0);
    let mut config: ExperimentConfig = lab.config().clone();
    // One more step than needed, so that the read-out at the last time exists.
    config.trial.duration_s = config.trial.settle_s + last + config.estimator.dt_s;
    let lab = Lab::with_gv(config, lab.gv().clone())?;
    let settle_s = lab.config().trial.settle_s;
    let observer = CausalInference::new(compare.bci)?;
    let accounts = compare.accounts();
    let worlds: Vec<(Synchrony, u64)> = compare
        .synchrony
        .iter()
        .flat_map(|&s| (0..compare.seeds).map(move |k| (s, compare.first_seed + k)))
        .collect();
    let options = TrialOptions {
        record: true,
        mcap: None,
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
            let failed = |c: &Condition, e: SimError| SimError::Trial {
                condition: describe(c),
                source: Box::new(e),
            };
            let stream = lab.stream(&first).map_err(|e| failed(&first, e))?;
            let pairs = stroke_pairs(&stream);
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
                                    (fe_drift(&outcome.steps, at, compare.fe_window_s), f64::NAN)
                                })
                                .collect()
                        }
                        Account::CausalInference(readout) => {
                            let stimuli: Vec<Stimulus> = pairs
                                .iter()
                                .map(|p| Stimulus {
                                    real_hand_cm: 0.0,
                                    rubber_hand_cm: distance_cm,
                                    touch: Some(p.touch),
                                })
                                .collect();
                            let c = condition(distance_cm, VisuoTactile::Likelihood);
                            let reads = simulate_trial(&observer, readout, &stimuli, seed)
                                .map_err(|e| failed(&c, e.into()))?;
                            times
                                .iter()
                                .map(|&t| {
                                    let k = strokes_by(&pairs, settle_s + t + 1e-9) as usize;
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
                            strokes: strokes_by(&pairs, settle_s + t + 1e-9),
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
        .collect::<Result<_, SimError>>()?;
    Ok(done.into_iter().flatten().collect())
}

/// The free-energy drift read out at time `at_s`: its mean over the steps in
/// (`at_s − window_s`, `at_s`], or the last step's drift at or before `at_s` when that
/// window holds no step (`window_s` = 0: the instant value).
fn fe_drift(steps: &[StepRecord], at_s: f64, window_s: f64) -> f64 {
    let upto = || steps.iter().take_while(|s| s.time_s <= at_s);
    let (sum, n) = upto()
        .filter(|s| s.time_s > at_s - window_s)
        .fold((0.0, 0usize), |(sum, n), s| (sum + s.drift_cm, n + 1));
    if n > 0 {
        sum / n as f64
    } else {
        upto().last().map_or(0.0, |s| s.drift_cm)
    }
}

/// Strokes seen and felt by time `t_s`.
fn strokes_by(pairs: &[StrokePair], t_s: f64) -> u32 {
    pairs.iter().filter(|p| p.available_s <= t_s).count() as u32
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
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;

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
