//! Likelihood-based comparison of fitted rivals on the human data: the study that decides
//! (as far as the data can) whether the drift favours prediction-error fusion over
//! hypothesis selection.
//!
//! # The rivals ([`Rival`]), on one likelihood
//!
//! Every rival says how one participant's drift is distributed at each distance; each
//! measured drift adds a pointing error: a localisation has SD σ_loc, and the drift is
//! the mean of R localisations after minus the mean of R before (R = `repeats`, the
//! paper's 10), so its noise is σ_ε = σ_loc·√(2/R) (the nulls' one SD plays that role).
//!
//! - **Free energy** (`fe_likelihood`, `fe_gated_fusion`; the lab's read-out): a
//!   population of participants, each with its own (ln b1, ln a1) ~ N(μ, diag τ²); at a
//!   latent point the robot's drift is the mean over a few seeds of replayed trials (and
//!   their spread), read off a precomputed grid ([`DriftSurface`]); the latent parameters
//!   are integrated out with a 2-D Gauss–Hermite rule (7 × 7 nodes by default;
//!   [`rhi_core::stats::population`]). k = 5 (μ, τ, σ_ε).
//! - **Causal inference** (`bci_selection`, `bci_averaging`, `bci_matching`): the
//!   observer of [`rhi_core::bci`] with p_common, σ felt and σ seen fitted (its temporal
//!   dimension and prior as configured), one fit per decision rule. Its trial-to-trial
//!   variability is its own: `bci_trials` simulated trials (cue noise drawn once, common
//!   random numbers for every parameter point; the strokes of the lab's simulated
//!   worlds), plus the same pointing noise. k = 4.
//! - **Nulls** (`null_constant`, `null_linear`, `null_bump` = A·d·e^(−βd²)), each with one
//!   SD. k = 2, 3, 3.
//!
//! # The likelihood
//!
//! - A summary (Table I: mean, SD and n per distance): under a normal population of the
//!   rival's mean m_d and SD s_d, mean ~ N(m_d, s_d²/n_d) and (n_d − 1)S_d²/s_d² ~
//!   χ²(n_d − 1) ([`rhi_core::stats::likelihood`]); distances independent.
//! - Per-participant drifts: the free-energy population's marginal likelihood of each
//!   participant's drifts over its latent parameters (shared by its distances); the
//!   observer's and the nulls' independent over distances (the observer's density a
//!   kernel estimate: its simulated trials convolved with the pointing noise).
//!
//! For each rival: the maximum log-likelihood, k, AIC, BIC (n = Σ n_d, participant ×
//! distance drifts) and the leave-one-distance-out predictive log-likelihood (each
//! distance's data scored under the fit to the other distances, summed).
//!
//! # The verdict ([`Verdict`])
//!
//! The best fusion rival against the best selection rival (by AIC): ΔAIC, and the
//! difference of their held-out log-likelihoods with its SE over the held-out distances;
//! "undecided" unless that difference is at least 2 SE from 0. A recovery study
//! ([`recovery`]) says how often the same comparison picks the true family on data sets
//! of the same design simulated from the fitted rivals.

mod checks;
mod data;
mod fit;
mod recovery;
mod rivals;
mod surface;

pub use checks::{CheckOptions, CheckRow, predictive_checks};
pub use data::{Observations, Participant, ParticipantRow, parse_participants, read_participants};
pub(crate) use fit::steps as fit_steps;
pub use fit::{FitOptions, RivalFit, fit, fit_until, held_out_ln_likelihood, ln_likelihood};
pub(crate) use recovery::simulate as simulate_dataset;
pub use recovery::{
    ConfusionRow, ParameterRecoveryRow, Recovery, RecoveryDesign, RecoveryOptions, recovery,
};
pub use rivals::{BciTrials, Family, ModelSet, Rival, RivalModel};
pub use surface::{DriftSurface, SurfaceOptions};

use rayon::prelude::*;
use rhi_core::bci::{BciConfig, DecisionRule, TouchTimes};
use rhi_core::fe::VisuoTactile;
use rhi_core::stats::curves::Curve;
use rhi_core::stats::{ProductRule, aic, akaike_weights, bic};
use rhi_sim::cancel::Cancel;
use rhi_sim::experimenter::Synchrony;
use serde::{Deserialize, Serialize};

use crate::verdict::{Difference, Direction};
use crate::{ExperimentError, Lab};

/// How to compare. Every field says its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelOptions {
    /// The rivals compared, by name ([`Rival::name`]). Default all eight.
    pub rivals: Vec<String>,
    /// The free-energy surfaces (grid, seeds).
    pub surface: SurfaceOptions,
    /// Gauss–Hermite nodes per latent dimension. Default 7.
    pub quadrature_nodes: usize,
    /// Localisations per phase R (the pointing noise of a drift is σ_loc·√(2/R)).
    /// Default 10, as the paper's participants.
    pub repeats: u32,
    /// Simulated trials of the causal-inference observer. Default 400.
    pub bci_trials: usize,
    /// Seed of the observer's cue noise. Default 0.
    pub bci_seed: u64,
    /// The observer's fixed parameters (its temporal dimension and prior over
    /// positions); p_common and the position noises are fitted from the starts of the
    /// fit. Default [`BciConfig::default`].
    pub bci: BciConfig,
    /// The optimiser.
    pub fit: FitOptions,
    /// Leave-one-distance-out cross-validation. Default true.
    pub cross_validate: bool,
}

impl Default for ModelOptions {
    fn default() -> Self {
        Self {
            rivals: Rival::all().iter().map(|r| r.name()).collect(),
            surface: SurfaceOptions::default(),
            quadrature_nodes: 7,
            repeats: 10,
            bci_trials: 400,
            bci_seed: 0,
            bci: BciConfig::default(),
            fit: FitOptions::default(),
            cross_validate: true,
        }
    }
}

impl ModelOptions {
    /// The rivals named in the options.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `models.rivals` for an unknown name or none.
    pub fn parsed_rivals(&self) -> Result<Vec<Rival>, ExperimentError> {
        if self.rivals.is_empty() {
            return Err(ExperimentError::config(
                "models.rivals",
                "[]",
                "name at least one rival",
            ));
        }
        self.rivals
            .iter()
            .map(|name| {
                Rival::from_name(name).ok_or_else(|| {
                    ExperimentError::config(
                        "models.rivals",
                        name,
                        format!(
                            "not a rival; known: {}",
                            Rival::all()
                                .iter()
                                .map(|r| r.name())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    )
                })
            })
            .collect()
    }

    /// Checks the options.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `models.<key>`.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        self.parsed_rivals()?;
        self.surface.validate()?;
        if !(1..=15).contains(&self.quadrature_nodes) {
            return Err(ExperimentError::config(
                "models.quadrature_nodes",
                self.quadrature_nodes,
                "must be in 1 … 15",
            ));
        }
        if !(1..=1000).contains(&self.repeats) {
            return Err(ExperimentError::config(
                "models.repeats",
                self.repeats,
                "must be in 1 … 1000 localisations per phase",
            ));
        }
        if !(10..=100_000).contains(&self.bci_trials) {
            return Err(ExperimentError::config(
                "models.bci_trials",
                self.bci_trials,
                "must be in 10 … 100000",
            ));
        }
        rhi_core::bci::CausalInference::new(self.bci)
            .map_err(|e| ExperimentError::config("models.bci", "", e.to_string()))?;
        if self.fit.max_iterations == 0 {
            return Err(ExperimentError::config(
                "models.fit.max_iterations",
                0,
                "must be at least 1",
            ));
        }
        Ok(())
    }
}

impl ModelSet {
    /// Builds what the rivals of `options` need on `lab` at `distances_cm`: a surface per
    /// free-energy reading (trials on the lab's streams), the observer's simulated trials
    /// (the strokes both seen and felt in the synchronous worlds of the surface's seeds).
    /// `progress` is called once per surface grid point.
    ///
    /// # Errors
    /// Invalid options; errors of the trials; [`ExperimentError::Cancelled`].
    pub fn build(
        lab: &Lab,
        distances_cm: &[f64],
        options: &ModelOptions,
        progress: &(dyn Fn() + Sync),
        cancel: &Cancel,
    ) -> Result<Self, ExperimentError> {
        options.validate()?;
        let rivals = options.parsed_rivals()?;
        let mut readings: Vec<VisuoTactile> = Vec::new();
        for r in &rivals {
            if let Rival::FreeEnergy(v) = r
                && !readings.contains(v)
            {
                readings.push(*v);
            }
        }
        let surfaces = readings
            .iter()
            .map(|&v| DriftSurface::build(lab, v, distances_cm, &options.surface, progress, cancel))
            .collect::<Result<Vec<_>, _>>()?;
        let end_s = lab.config().trial.world_duration_s();
        let s = &options.surface;
        let strokes = (0..s.seeds)
            .map(|k| {
                let stream =
                    lab.stream_with(s.first_seed.wrapping_add(k), Synchrony::Synchronous, cancel)?;
                let touch = stream.touch_log();
                let n = touch.pairs_by(end_s + 1e-9);
                Ok(touch.pairs()[..n]
                    .iter()
                    .map(|p| TouchTimes {
                        seen_s: p.seen_s - p.start_s,
                        felt_s: p.felt_s - p.start_s,
                    })
                    .collect())
            })
            .collect::<Result<Vec<Vec<TouchTimes>>, ExperimentError>>()?;
        let bci = BciTrials::simulate(options.bci, &strokes, options.bci_trials, options.bci_seed)?;
        Ok(Self {
            distances_cm: distances_cm.to_vec(),
            surfaces,
            bci,
            rule: ProductRule::new(options.quadrature_nodes, 2)?,
            repeats: options.repeats,
        })
    }
}

/// One rival's line of the comparison table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelRow {
    /// The rival's name.
    pub model: String,
    /// Its family.
    pub family: Family,
    /// Free parameters.
    pub k: usize,
    /// Observations (Σ n over distances).
    pub n: usize,
    /// Maximum log-likelihood.
    pub log_lik: f64,
    /// AIC = 2k − 2 ln L.
    pub aic: f64,
    /// BIC = k ln n − 2 ln L.
    pub bic: f64,
    /// Leave-one-distance-out predictive log-likelihood (NaN without cross-validation).
    pub cv_log_lik: f64,
    /// AIC − the smallest AIC.
    pub delta_aic: f64,
    /// BIC − the smallest BIC.
    pub delta_bic: f64,
    /// Akaike weight.
    pub aic_weight: f64,
    /// The fitted parameters, `name=value; …`.
    pub params: String,
    /// Whether the fitted free-energy population reaches outside its surface's grid.
    pub leaves_grid: bool,
}

/// One held-out distance of one rival's cross-validation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CvRow {
    /// The rival.
    pub model: String,
    /// The held-out distance, cm.
    pub distance_cm: f64,
    /// Its data's log-likelihood under the fit to the other distances.
    pub held_out_log_lik: f64,
}

/// Fusion against selection (module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// The fusion rival with the smallest AIC.
    pub fusion_model: String,
    /// The selection rival with the smallest AIC.
    pub selection_model: String,
    /// AIC(selection) − AIC(fusion): positive favours fusion.
    pub delta_aic: f64,
    /// Held-out log-likelihood, fusion − selection: positive favours fusion.
    pub delta_cv: f64,
    /// Its standard error over the held-out distances (√K · SD of the K differences).
    pub cv_se: f64,
    /// `fusion`, `selection` or `undecided` (|delta_cv| below
    /// [`crate::verdict::DECIDED_SE`] = 2 SE).
    pub decision: String,
    /// The share of recovery data sets simulated from the fusion or the selection rival
    /// in which the AIC comparison of the two families picks the true one (NaN before a
    /// recovery study).
    pub recovery_rate: f64,
    /// Its binomial standard error.
    pub recovery_se: f64,
    /// Recovery data sets behind the rate.
    pub recovery_datasets: usize,
}

impl Verdict {
    /// The verdict in one sentence, with its uncertainty.
    pub fn describe(&self) -> String {
        let recovery = if self.recovery_datasets > 0 {
            format!(
                "; on {} data sets of this design simulated from the two, the AIC comparison \
                 picks the true family in {:.0} % ± {:.0} %",
                self.recovery_datasets,
                100.0 * self.recovery_rate,
                100.0 * self.recovery_se
            )
        } else {
            String::new()
        };
        format!(
            "fusion ({}) vs selection ({}): ΔAIC = {:+.2} (positive favours fusion); held-out \
             log-likelihood difference {:+.2} ± {:.2} (SE over distances): {}{}",
            self.fusion_model,
            self.selection_model,
            self.delta_aic,
            self.delta_cv,
            self.cv_se,
            self.decision,
            recovery
        )
    }
}

/// The result of [`compare_models`].
#[derive(Debug, Clone, Serialize)]
pub struct ModelComparison {
    /// One row per rival.
    pub rows: Vec<ModelRow>,
    /// Every held-out distance of every rival.
    pub cv: Vec<CvRow>,
    /// The fits to all distances.
    pub fits: Vec<RivalFit>,
    /// Fusion against selection; `None` unless both families were compared.
    pub verdict: Option<Verdict>,
}

/// Fits every rival of `options` (that `set` can evaluate) to `obs`, with
/// leave-one-distance-out cross-validation (module documentation). `progress` is called
/// once per fit.
///
/// # Errors
/// Invalid options; the data's distances not the set's ([`ExperimentError::Config`]
/// naming `models.distances_cm`); optimiser failures; [`ExperimentError::Cancelled`].
pub fn compare_models(
    set: &ModelSet,
    obs: &Observations,
    options: &ModelOptions,
    progress: &(dyn Fn() + Sync),
    cancel: &Cancel,
) -> Result<ModelComparison, ExperimentError> {
    options.validate()?;
    if set.distances_cm != obs.distances_cm {
        return Err(ExperimentError::config(
            "models.distances_cm",
            format!("{:?}", obs.distances_cm),
            format!(
                "the model set was built for {:?}: build it at the data's distances",
                set.distances_cm
            ),
        ));
    }
    let rivals: Vec<Rival> = options
        .parsed_rivals()?
        .into_iter()
        .filter(|r| RivalModel::new(*r, set).is_some())
        .collect();
    let k_d = obs.distances_cm.len();
    let all = vec![true; k_d];
    type Done = (RivalFit, Vec<f64>);
    let done: Vec<Done> = rivals
        .par_iter()
        .map(|&rival| {
            cancel.check()?;
            let model = RivalModel::new(rival, set).ok_or_else(|| {
                ExperimentError::config("models.rivals", rival.name(), "no surface for it")
            })?;
            let full = fit_until(&model, obs, &all, None, &options.fit, cancel)?;
            progress();
            let mut held = Vec::new();
            if options.cross_validate && k_d > 1 {
                for k in 0..k_d {
                    cancel.check()?;
                    let mask: Vec<bool> = (0..k_d).map(|j| j != k).collect();
                    let fold = fit_until(&model, obs, &mask, Some(&full.u), &options.fit, cancel)?;
                    held.push(held_out_ln_likelihood(&model, obs, &fold.u, k));
                }
            }
            Ok((full, held))
        })
        .collect::<Result<_, ExperimentError>>()?;
    Ok(assemble(obs, done))
}

/// The table, the folds and the verdict of fits `done` (fit, held-out log-likelihoods).
fn assemble(obs: &Observations, done: Vec<(RivalFit, Vec<f64>)>) -> ModelComparison {
    let n = obs.n_obs();
    let aics: Vec<f64> = done
        .iter()
        .map(|(f, _)| aic(f.log_lik, f.rival.k()))
        .collect();
    let bics: Vec<f64> = done
        .iter()
        .map(|(f, _)| bic(f.log_lik, f.rival.k(), n))
        .collect();
    let min_aic = aics.iter().copied().fold(f64::INFINITY, f64::min);
    let min_bic = bics.iter().copied().fold(f64::INFINITY, f64::min);
    let weights = akaike_weights(&aics);
    let mut rows = Vec::new();
    let mut cv = Vec::new();
    for (i, (f, held)) in done.iter().enumerate() {
        let cv_log_lik = if held.is_empty() {
            f64::NAN
        } else {
            held.iter().sum()
        };
        for (k, h) in held.iter().enumerate() {
            cv.push(CvRow {
                model: f.rival.name(),
                distance_cm: obs.distances_cm[k],
                held_out_log_lik: *h,
            });
        }
        rows.push(ModelRow {
            model: f.rival.name(),
            family: f.rival.family(),
            k: f.rival.k(),
            n,
            log_lik: f.log_lik,
            aic: aics[i],
            bic: bics[i],
            cv_log_lik,
            delta_aic: aics[i] - min_aic,
            delta_bic: bics[i] - min_bic,
            aic_weight: weights[i],
            params: f
                .params
                .iter()
                .map(|(n, v)| format!("{n}={v:.4}"))
                .collect::<Vec<_>>()
                .join("; "),
            leaves_grid: f.leaves_grid,
        });
    }
    let verdict = verdict(&rows, &done);
    ModelComparison {
        rows,
        cv,
        fits: done.into_iter().map(|(f, _)| f).collect(),
        verdict,
    }
}

/// The index of the row of `family` with the smallest AIC.
pub(crate) fn best_of(rows: &[ModelRow], family: Family) -> Option<usize> {
    rows.iter()
        .enumerate()
        .filter(|(_, r)| r.family == family)
        .min_by(|a, b| a.1.aic.total_cmp(&b.1.aic))
        .map(|(i, _)| i)
}

fn verdict(rows: &[ModelRow], done: &[(RivalFit, Vec<f64>)]) -> Option<Verdict> {
    let f = best_of(rows, Family::Fusion)?;
    let s = best_of(rows, Family::Selection)?;
    let (hf, hs) = (&done[f].1, &done[s].1);
    let (delta_cv, cv_se) = if hf.is_empty() || hf.len() != hs.len() {
        (f64::NAN, f64::NAN)
    } else {
        let diffs: Vec<f64> = hf.iter().zip(hs).map(|(a, b)| a - b).collect();
        let k = diffs.len() as f64;
        let mean = diffs.iter().sum::<f64>() / k;
        let var = if k > 1.0 {
            diffs.iter().map(|d| (d - mean) * (d - mean)).sum::<f64>() / (k - 1.0)
        } else {
            f64::NAN
        };
        (diffs.iter().sum(), (k * var).sqrt())
    };
    // The project's one rule for a printed verdict (crate::verdict): a direction only
    // beyond DECIDED_SE standard errors.
    let decision = if !(delta_cv.is_finite() && cv_se.is_finite()) {
        "undecided"
    } else {
        match (Difference {
            diff: delta_cv,
            se: cv_se,
        })
        .direction()
        {
            Direction::Larger => "fusion",
            Direction::Smaller => "selection",
            Direction::Undecided => "undecided",
        }
    };
    Some(Verdict {
        fusion_model: rows[f].model.clone(),
        selection_model: rows[s].model.clone(),
        delta_aic: rows[s].aic - rows[f].aic,
        delta_cv,
        cv_se,
        decision: decision.to_owned(),
        recovery_rate: f64::NAN,
        recovery_se: f64::NAN,
        recovery_datasets: 0,
    })
}

/// The models of one lab and data: the set built at the data's distances, then
/// [`compare_models`]. `progress(what)` is called with `"surface"` per grid point and
/// `"fit"` per fit.
///
/// # Errors
/// As [`ModelSet::build`] and [`compare_models`].
pub fn model_comparison(
    lab: &Lab,
    obs: &Observations,
    options: &ModelOptions,
    progress: &(dyn Fn(&str) + Sync),
    cancel: &Cancel,
) -> Result<(ModelSet, ModelComparison), ExperimentError> {
    let set = ModelSet::build(
        lab,
        &obs.distances_cm,
        options,
        &|| progress("surface"),
        cancel,
    )?;
    let comparison = compare_models(&set, obs, options, &|| progress("fit"), cancel)?;
    Ok((set, comparison))
}

/// The rivals that are nulls, for callers that list them.
pub fn null_rivals() -> Vec<Rival> {
    Curve::ALL.iter().map(|&c| Rival::Null(c)).collect()
}

/// The causal-inference rivals, one per decision rule.
pub fn bci_rivals() -> Vec<Rival> {
    DecisionRule::ALL
        .iter()
        .map(|&r| Rival::CausalInference(r))
        .collect()
}
