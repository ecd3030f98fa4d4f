//! Recovery studies: can the comparison tell the rivals apart on data of the design?
//!
//! **Model recovery.** From each rival's fit to the real data, `datasets` data sets of a
//! design are simulated (a Table-I-like summary: at each distance the data's n simulated
//! participants' mean and SD; or `N` participants each measured at every distance); every
//! rival is fitted to each (started at its fit to the real data); the winner by AIC and
//! by BIC is counted: the confusion matrix, generating rival × winner. The family rate is
//! the share of data sets simulated from the best fusion and the best selection rival in
//! which the AIC comparison of those two families picks the true one, with its binomial
//! SE.
//!
//! **Parameter recovery** of the free-energy population: on the data sets simulated from
//! a free-energy rival, its own refit's hyperparameters against the generating ones
//! (mean, SD, bias and RMSE of the estimates).
//!
//! Every data set has its own ChaCha8 stream of the study's seed: the same options give
//! the same tables at any thread count.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use rhi_core::stats::{SampleSummary, aic, bic};
use rhi_sim::cancel::Cancel;
use serde::{Deserialize, Serialize};

use super::data::{Observations, Participant};
use super::fit::{FitOptions, RivalFit, fit_until};
use super::rivals::{Family, ModelSet, Rival, RivalModel};
use super::{ModelComparison, best_of};
use crate::ExperimentError;

/// The design of the simulated data sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum RecoveryDesign {
    /// A Table-I-like summary: at each distance, the real data's n participants.
    Summary,
    /// `n` participants, each measured once at every distance.
    Participants {
        /// Participants.
        n: usize,
    },
}

/// How to run a recovery study. Every field says its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecoveryOptions {
    /// Data sets per generating rival. Default 50.
    pub datasets: usize,
    /// Seed of the simulations. Default 0.
    pub seed: u64,
    /// The design. Default the summary of the real data.
    pub design: RecoveryDesign,
    /// The optimiser of the refits (started at each rival's real-data fit). Default 300
    /// iterations, 1 restart, no screening.
    pub fit: FitOptions,
}

impl Default for RecoveryOptions {
    fn default() -> Self {
        Self {
            datasets: 50,
            seed: 0,
            design: RecoveryDesign::Summary,
            fit: FitOptions {
                max_iterations: 300,
                restarts: 1,
                screen_iterations: 0,
            },
        }
    }
}

impl RecoveryOptions {
    /// Checks the options.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `models.recovery.<key>`.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        if !(1..=100_000).contains(&self.datasets) {
            return Err(ExperimentError::config(
                "models.recovery.datasets",
                self.datasets,
                "must be in 1 … 100000",
            ));
        }
        if let RecoveryDesign::Participants { n } = self.design
            && !(2..=100_000).contains(&n)
        {
            return Err(ExperimentError::config(
                "models.recovery.participants",
                n,
                "a design needs 2 … 100000 participants",
            ));
        }
        Ok(())
    }
}

/// One cell of the confusion matrix.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConfusionRow {
    /// The criterion: `aic` or `bic`.
    pub criterion: String,
    /// The rival the data were simulated from.
    pub generating: String,
    /// The rival that won.
    pub winner: String,
    /// Data sets it won.
    pub count: usize,
    /// count / data sets of the generating rival.
    pub share: f64,
}

/// One hyperparameter's recovery.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParameterRecoveryRow {
    /// The free-energy rival.
    pub model: String,
    /// The parameter (its name in the fit's table).
    pub parameter: String,
    /// The generating value.
    pub true_value: f64,
    /// Mean of the estimates.
    pub mean_estimate: f64,
    /// Their SD.
    pub sd_estimate: f64,
    /// Mean − true.
    pub bias: f64,
    /// Root mean squared error.
    pub rmse: f64,
}

/// The result of [`recovery`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Recovery {
    /// The design.
    pub design: RecoveryDesign,
    /// Data sets per generating rival.
    pub datasets: usize,
    /// The confusion matrices (AIC, BIC), long format.
    pub confusion: Vec<ConfusionRow>,
    /// Per generating rival and criterion: the share of data sets its own refit won.
    pub correct: Vec<(String, String, f64)>,
    /// The fusion-vs-selection family rate (module documentation).
    pub family_rate: f64,
    /// Its binomial SE.
    pub family_se: f64,
    /// Data sets behind it.
    pub family_datasets: usize,
    /// Parameter recovery of the free-energy populations.
    pub parameters: Vec<ParameterRecoveryRow>,
}

/// A simulated data set of `design` from `model` at `u` (the summary design takes the
/// n of each distance from `like`).
pub(crate) fn simulate(
    model: &RivalModel,
    u: &[f64],
    design: RecoveryDesign,
    like: &Observations,
    rng: &mut ChaCha8Rng,
) -> Observations {
    let distances = like.distances_cm.clone();
    match design {
        RecoveryDesign::Summary => {
            let most = like
                .summaries
                .iter()
                .map(|s| s.n as usize)
                .max()
                .unwrap_or(2);
            let people = model.simulate(u, most, rng);
            let summaries = like
                .summaries
                .iter()
                .enumerate()
                .map(|(k, s)| {
                    let values: Vec<f64> = people[..s.n as usize].iter().map(|p| p[k]).collect();
                    SampleSummary::of(&values)
                })
                .collect();
            Observations {
                distances_cm: distances,
                summaries,
                participants: None,
                asynchronous_rows_ignored: 0,
            }
        }
        RecoveryDesign::Participants { n } => {
            let people = model.simulate(u, n, rng);
            let summaries = (0..distances.len())
                .map(|k| SampleSummary::of(&people.iter().map(|p| p[k]).collect::<Vec<_>>()))
                .collect();
            Observations {
                distances_cm: distances,
                summaries,
                participants: Some(
                    people
                        .into_iter()
                        .enumerate()
                        .map(|(i, p)| Participant {
                            id: format!("p{i}"),
                            drift_cm: p.into_iter().map(Some).collect(),
                        })
                        .collect(),
                ),
                asynchronous_rows_ignored: 0,
            }
        }
    }
}

/// One data set's refits: (generating index, fits in the order of `fits`).
type Refits = (usize, Vec<RivalFit>);

/// Runs the recovery study of `comparison` (its fits to `like`, the real data) on `set`.
/// `progress` is called once per simulated data set.
///
/// # Errors
/// Invalid options; optimiser failures; [`ExperimentError::Cancelled`].
pub fn recovery(
    set: &ModelSet,
    comparison: &ModelComparison,
    like: &Observations,
    options: &RecoveryOptions,
    progress: &(dyn Fn() + Sync),
    cancel: &Cancel,
) -> Result<Recovery, ExperimentError> {
    options.validate()?;
    let fits = &comparison.fits;
    let models: Vec<RivalModel> = fits
        .iter()
        .map(|f| {
            RivalModel::new(f.rival, set).ok_or_else(|| {
                ExperimentError::config("models.rivals", f.rival.name(), "no surface for it")
            })
        })
        .collect::<Result<_, _>>()?;
    let jobs: Vec<(usize, usize)> = (0..fits.len())
        .flat_map(|g| (0..options.datasets).map(move |r| (g, r)))
        .collect();
    let all = vec![true; like.distances_cm.len()];
    let done: Vec<Refits> = jobs
        .par_iter()
        .map(|&(g, r)| {
            cancel.check()?;
            let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
            rng.set_stream((g * 1_000_003 + r) as u64);
            let data = simulate(&models[g], &fits[g].u, options.design, like, &mut rng);
            let refits = models
                .iter()
                .zip(fits)
                .map(|(m, f)| fit_until(m, &data, &all, Some(&f.u), &options.fit, cancel))
                .collect::<Result<Vec<_>, _>>()?;
            progress();
            Ok((g, refits))
        })
        .collect::<Result<_, ExperimentError>>()?;
    let n_obs = match options.design {
        RecoveryDesign::Summary => like.n_obs(),
        RecoveryDesign::Participants { n } => n * like.distances_cm.len(),
    };
    let names: Vec<String> = fits.iter().map(|f| f.rival.name()).collect();
    let mut confusion = Vec::new();
    let mut correct = Vec::new();
    for criterion in ["aic", "bic"] {
        let score = |f: &RivalFit| match criterion {
            "aic" => aic(f.log_lik, f.rival.k()),
            _ => bic(f.log_lik, f.rival.k(), n_obs),
        };
        for g in 0..fits.len() {
            let mut counts = vec![0usize; fits.len()];
            for (_, refits) in done.iter().filter(|(gg, _)| *gg == g) {
                if let Some(w) = argmin(refits.iter().map(score)) {
                    counts[w] += 1;
                }
            }
            for (w, &count) in counts.iter().enumerate() {
                confusion.push(ConfusionRow {
                    criterion: criterion.to_owned(),
                    generating: names[g].clone(),
                    winner: names[w].clone(),
                    count,
                    share: count as f64 / options.datasets as f64,
                });
            }
            correct.push((
                names[g].clone(),
                criterion.to_owned(),
                counts[g] as f64 / options.datasets as f64,
            ));
        }
    }
    // The family rate: data from the best fusion and the best selection rival (of the
    // real-data comparison), the AIC of the two compared.
    let (mut hits, mut total) = (0usize, 0usize);
    if let (Some(fi), Some(si)) = (
        best_of(&comparison.rows, Family::Fusion),
        best_of(&comparison.rows, Family::Selection),
    ) {
        for (g, refits) in &done {
            if *g != fi && *g != si {
                continue;
            }
            let a_f = aic(refits[fi].log_lik, refits[fi].rival.k());
            let a_s = aic(refits[si].log_lik, refits[si].rival.k());
            let picked_fusion = a_f < a_s;
            total += 1;
            if picked_fusion == (*g == fi) {
                hits += 1;
            }
        }
    }
    let family_rate = hits as f64 / total.max(1) as f64;
    let family_se = (family_rate * (1.0 - family_rate) / total.max(1) as f64).sqrt();
    let parameters = parameter_recovery(fits, &done);
    Ok(Recovery {
        design: options.design,
        datasets: options.datasets,
        confusion,
        correct,
        family_rate: if total > 0 { family_rate } else { f64::NAN },
        family_se: if total > 0 { family_se } else { f64::NAN },
        family_datasets: total,
        parameters,
    })
}

fn argmin(values: impl Iterator<Item = f64>) -> Option<usize> {
    values
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

/// The free-energy rivals' own refits on their own data sets against their generating
/// parameters.
fn parameter_recovery(fits: &[RivalFit], done: &[Refits]) -> Vec<ParameterRecoveryRow> {
    let mut rows = Vec::new();
    for (g, f) in fits.iter().enumerate() {
        if !matches!(f.rival, Rival::FreeEnergy(_)) {
            continue;
        }
        for (p, (name, truth)) in f.params.iter().enumerate() {
            let est: Vec<f64> = done
                .iter()
                .filter(|(gg, _)| *gg == g)
                .map(|(_, refits)| refits[g].params[p].1)
                .collect();
            if est.is_empty() {
                continue;
            }
            let n = est.len() as f64;
            let mean = est.iter().sum::<f64>() / n;
            let sd = if est.len() > 1 {
                (est.iter().map(|e| (e - mean) * (e - mean)).sum::<f64>() / (n - 1.0)).sqrt()
            } else {
                f64::NAN
            };
            let rmse = (est.iter().map(|e| (e - truth) * (e - truth)).sum::<f64>() / n).sqrt();
            rows.push(ParameterRecoveryRow {
                model: f.rival.name(),
                parameter: name.clone(),
                true_value: *truth,
                mean_estimate: mean,
                sd_estimate: sd,
                bias: mean - truth,
                rmse,
            });
        }
    }
    rows
}
