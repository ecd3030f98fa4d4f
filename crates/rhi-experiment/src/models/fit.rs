//! Maximum-likelihood fits of a rival to the data, on all distances or on a subset (the
//! leave-one-distance-out cross-validation), and the held-out log-likelihood.

use rhi_core::stats::curves::{Curve, weighted_constant};
use rhi_core::stats::{MinimiseOptions, minimise, summary_ln_likelihood};
use rhi_sim::cancel::Cancel;
use serde::{Deserialize, Serialize};

use super::data::Observations;
use super::rivals::{Rival, RivalModel};
use crate::ExperimentError;

/// A rival's maximum-likelihood fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RivalFit {
    /// The rival.
    pub rival: Rival,
    /// The fitted point in the fit's parametrisation (logarithms of scales, the logit of
    /// a probability; the free-energy population's τ signed).
    pub u: Vec<f64>,
    /// The parameters in their own units.
    pub params: Vec<(String, f64)>,
    /// The maximum log-likelihood.
    pub log_lik: f64,
    /// Likelihood evaluations.
    pub evaluations: usize,
    /// Whether a quadrature node of the fitted population lies outside the free-energy
    /// surface (where it is clamped): the fit then extrapolates.
    pub leaves_grid: bool,
}

/// The log-likelihood of the data at `u`, over the distances where `mask` is true.
pub fn ln_likelihood(model: &RivalModel, obs: &Observations, u: &[f64], mask: &[bool]) -> f64 {
    match &obs.participants {
        None => match model.predictive(u) {
            None => f64::NEG_INFINITY,
            Some(pred) => pred
                .iter()
                .zip(&obs.summaries)
                .zip(mask)
                .filter(|(_, keep)| **keep)
                .map(|(((m, s), o), _)| summary_ln_likelihood(*m, *s, o))
                .sum(),
        },
        Some(ps) => {
            let y: Vec<Vec<Option<f64>>> = ps
                .iter()
                .map(|p| {
                    p.drift_cm
                        .iter()
                        .zip(mask)
                        .map(|(v, keep)| if *keep { *v } else { None })
                        .collect()
                })
                .filter(|row: &Vec<Option<f64>>| row.iter().any(Option::is_some))
                .collect();
            model.participants_ln_likelihood(u, &y)
        }
    }
}

/// Starting points of a fit of `model` to `obs` (over the distances of `mask`).
fn starts(model: &RivalModel, obs: &Observations, mask: &[bool]) -> Vec<Vec<f64>> {
    let kept: Vec<usize> = (0..mask.len()).filter(|&k| mask[k]).collect();
    let d: Vec<f64> = kept.iter().map(|&k| obs.distances_cm[k]).collect();
    let m: Vec<f64> = kept.iter().map(|&k| obs.summaries[k].mean).collect();
    let w: Vec<f64> = kept
        .iter()
        .map(|&k| f64::from(obs.summaries[k].n))
        .collect();
    let pooled = {
        let num: f64 = kept
            .iter()
            .map(|&k| {
                let s = &obs.summaries[k];
                f64::from(s.n.saturating_sub(1)) * s.sd * s.sd
            })
            .sum();
        let den: f64 = kept
            .iter()
            .map(|&k| f64::from(obs.summaries[k].n.saturating_sub(1)))
            .sum();
        if den > 0.0 && num > 0.0 {
            (num / den).sqrt()
        } else {
            1.0
        }
    };
    let ln_sd = pooled.ln();
    match model.rival {
        // Crude starts on purpose: the fit, not the start, must find the optimum.
        Rival::Null(Curve::Constant) => vec![vec![0.0, ln_sd]],
        Rival::Null(Curve::Linear) => vec![vec![weighted_constant(&m, &w), 0.0, ln_sd]],
        Rival::Null(Curve::Bump) => [1e-4, 1e-3, 5e-3]
            .iter()
            .map(|&beta: &f64| {
                let g: Vec<f64> = d.iter().map(|x| x * (-beta * x * x).exp()).collect();
                let num: f64 = g.iter().zip(&m).zip(&w).map(|((g, m), w)| w * g * m).sum();
                let den: f64 = g.iter().zip(&w).map(|(g, w)| w * g * g).sum();
                vec![if den > 0.0 { num / den } else { 0.0 }, beta.ln(), ln_sd]
            })
            .collect(),
        Rival::FreeEnergy(_) => {
            let (b1, a1) = model
                .set()
                .surfaces
                .iter()
                .find(|s| Rival::FreeEnergy(s.reading) == model.rival)
                .map_or((64.0, 0.04), |s| s.centre);
            [0.2, 0.8]
                .iter()
                .map(|&tau| vec![b1.ln(), a1.ln(), tau, tau, (0.95 * pooled).ln()])
                .collect()
        }
        Rival::CausalInference(_) => {
            let mut out = Vec::new();
            for p in [0.2f64, 0.5, 0.8] {
                for felt in [5.0f64, 15.0, 40.0] {
                    for seen in [0.5f64, 2.0] {
                        out.push(vec![(p / (1.0 - p)).ln(), felt.ln(), seen.ln(), ln_sd]);
                    }
                }
            }
            out
        }
    }
}

/// The first simplex's step per coordinate.
pub(crate) fn steps(rival: Rival, n: usize) -> Vec<f64> {
    match rival {
        Rival::Null(Curve::Constant) => vec![0.5, 0.3],
        Rival::Null(Curve::Linear) => vec![0.5, 0.02, 0.3],
        Rival::Null(Curve::Bump) => vec![0.05, 0.5, 0.3],
        Rival::FreeEnergy(_) => vec![0.4, 0.4, 0.3, 0.3, 0.3],
        Rival::CausalInference(_) => vec![1.0, 0.5, 0.5, 0.3],
    }
    .into_iter()
    .take(n)
    .collect()
}

/// How hard a fit searches. Every field says its default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FitOptions {
    /// Nelder–Mead iterations per run at most. Default 600.
    pub max_iterations: u64,
    /// Restarts of the best run. Default 2.
    pub restarts: usize,
    /// Iterations of the short runs that screen several starts (the best one is then
    /// polished). Default 120.
    pub screen_iterations: u64,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            max_iterations: 600,
            restarts: 2,
            screen_iterations: 120,
        }
    }
}

/// Fits `model` to `obs` over the distances of `mask` by maximum likelihood; `start`
/// replaces the rival's own starting points (e.g. a recovery study starting every rival
/// at its fit to the real data).
///
/// # Errors
/// [`ExperimentError::Core`] if the optimiser fails.
pub fn fit(
    model: &RivalModel,
    obs: &Observations,
    mask: &[bool],
    start: Option<&[f64]>,
    options: &FitOptions,
) -> Result<RivalFit, ExperimentError> {
    fit_until(model, obs, mask, start, options, &Cancel::never())
}

/// [`fit`] that stops once `cancel` is set: from then on every evaluation of the loss
/// answers +∞ at once (the optimiser runs out its iterations without computing) and the
/// fit returns [`ExperimentError::Cancelled`].
///
/// # Errors
/// As [`fit`]; [`ExperimentError::Cancelled`].
pub fn fit_until(
    model: &RivalModel,
    obs: &Observations,
    mask: &[bool],
    start: Option<&[f64]>,
    options: &FitOptions,
    cancel: &Cancel,
) -> Result<RivalFit, ExperimentError> {
    let cost = |u: &[f64]| {
        if cancel.is_cancelled() {
            f64::INFINITY
        } else {
            -ln_likelihood(model, obs, u, mask)
        }
    };
    let candidates: Vec<Vec<f64>> = match start {
        Some(s) => vec![s.to_vec()],
        None => starts(model, obs, mask),
    };
    let n = candidates.first().map_or(0, Vec::len);
    let step = steps(model.rival, n);
    let mut evaluations = 0;
    let best_start = if candidates.len() > 1 {
        let screen = MinimiseOptions {
            max_iterations: options.screen_iterations,
            restarts: 0,
            ..MinimiseOptions::default()
        };
        let mut best: Option<(f64, Vec<f64>)> = None;
        for c in &candidates {
            let m = minimise(&cost, c, &step, &screen)?;
            cancel.check()?;
            evaluations += m.evaluations;
            if best.as_ref().is_none_or(|(v, _)| m.value < *v) {
                best = Some((m.value, m.x));
            }
        }
        best.map_or_else(|| candidates[0].clone(), |b| b.1)
    } else {
        candidates[0].clone()
    };
    let polish = MinimiseOptions {
        max_iterations: options.max_iterations,
        restarts: options.restarts,
        ..MinimiseOptions::default()
    };
    let m = minimise(&cost, &best_start, &step, &polish)?;
    cancel.check()?;
    evaluations += m.evaluations;
    Ok(RivalFit {
        rival: model.rival,
        params: model.natural(&m.x),
        log_lik: -m.value,
        evaluations,
        leaves_grid: model.leaves_grid(&m.x),
        u: m.x,
    })
}

/// The log-likelihood of the data at distance index `k` alone, at the point `u` (the
/// held-out score of a cross-validation fold).
pub fn held_out_ln_likelihood(model: &RivalModel, obs: &Observations, u: &[f64], k: usize) -> f64 {
    let mask: Vec<bool> = (0..obs.distances_cm.len()).map(|j| j == k).collect();
    ln_likelihood(model, obs, u, &mask)
}
