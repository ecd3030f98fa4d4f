//! Calibration of the visuo-tactile likelihood to the human drift of Table I (SPEC.md §1,
//! "Units of b1"; the paper: a1, b1, a2, b2 "have been tuned in accordance with the data
//! acquired from human participants").
//!
//! The loss is the weighted sum of squares
//!
//! χ² = Σ_d ((robot_mean(d) − human_mean(d)) / human_sem(d))²
//!
//! over the human distances d (15–40 cm), where robot_mean(d) is the mean drift over the
//! calibration seeds of synchronous trials with every modality on (the configuration's
//! visuo-tactile reading) and human_sem is the standard error SD/√n of Table I. The fitted
//! parameters are optimised in log space: a coarse scan of b1 picks the start (the loss is
//! flat where the spatial window is closed), then Nelder–Mead (argmin) refines every fitted
//! parameter. Everything is seeded, so the same options give the same numbers.

use crate::ExperimentError;
use crate::Lab;
use crate::config::Condition;
use crate::human::HumanDrift;
use crate::protocol::TrialOptions;
use crate::sweep::mean_sd;
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use rayon::prelude::*;
use rhi_core::fe::{EstimatorConfig, Modality, Param};
use rhi_sim::cancel::Cancel;
use rhi_sim::experimenter::Synchrony;
use rhi_sim::stream::WorldStream;
use serde::{Deserialize, Serialize};
use std::cell::Cell;

/// How to calibrate. Every field says its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CalibrationOptions {
    /// The fitted parameters (any of rhi-core's registry, [`Param`]). Default b1 and a1.
    pub params: Vec<Param>,
    /// Seeds per distance. Default 4.
    pub seeds: u64,
    /// First seed. Default 1.
    pub first_seed: u64,
    /// Values of b1 scanned for the start (log-spaced), 1/(normalised unit)².
    /// Default 1, 2, 5, 10, 20, 50, 100, 200, 400.
    pub b1_scan: Vec<f64>,
    /// Nelder–Mead iterations at most. Default 60.
    pub max_iterations: u64,
    /// Nelder–Mead stops when the spread of χ² over the simplex falls below this. Default 1e-3.
    pub tolerance: f64,
}

impl Default for CalibrationOptions {
    fn default() -> Self {
        Self {
            params: vec![Param::B1, Param::A1],
            seeds: 4,
            first_seed: 1,
            b1_scan: vec![1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 400.0],
            max_iterations: 60,
            tolerance: 1e-3,
        }
    }
}

/// Robot against human at one distance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationPoint {
    /// Distance, cm.
    pub distance_cm: f64,
    /// Human mean drift (Table I), cm.
    pub human_mean_cm: f64,
    /// Human standard error of the mean, cm.
    pub human_sem_cm: f64,
    /// Robot mean drift over the calibration seeds, cm.
    pub robot_mean_cm: f64,
    /// Robot standard deviation over the seeds, cm.
    pub robot_sd_cm: f64,
    /// (robot − human) / human_sem.
    pub z: f64,
}

/// The result of [`calibrate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// The fitted parameters and their values, in the order of the options.
    pub params: Vec<(String, f64)>,
    /// χ² at the fitted values.
    pub chi2: f64,
    /// Per-distance comparison at the fitted values.
    pub points: Vec<CalibrationPoint>,
    /// Loss evaluations used (each one a sweep over distances × seeds).
    pub evaluations: usize,
}

/// The simulated worlds of the calibration seeds (synchronous), shared by every evaluation
/// of the loss: only the estimator changes between evaluations.
#[derive(Debug)]
pub struct CalibrationWorlds {
    streams: Vec<std::sync::Arc<WorldStream>>,
}

impl CalibrationWorlds {
    /// Simulates the synchronous world of seeds `first_seed..first_seed + seeds`.
    ///
    /// # Errors
    /// Errors of the world.
    pub fn new(lab: &Lab, seeds: u64, first_seed: u64) -> Result<Self, ExperimentError> {
        Self::new_with(lab, seeds, first_seed, &Cancel::never())
    }

    /// [`CalibrationWorlds::new`] that stops once `cancel` is set (polled every world
    /// tick). The seeds are checked before anything is simulated: at most
    /// [`rhi_core::limits::MAX_TRIALS`], and all their streams together (estimated from
    /// the first) within [`rhi_core::limits::MAX_RESULT_BYTES`], since every one is held
    /// for the whole fit.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `seeds` above a limit;
    /// [`ExperimentError::Cancelled`]; errors of the world.
    pub fn new_with(
        lab: &Lab,
        seeds: u64,
        first_seed: u64,
        cancel: &Cancel,
    ) -> Result<Self, ExperimentError> {
        crate::config::check_trial_count("seeds", seeds, u128::from(seeds))?;
        if seeds == 0 {
            return Ok(Self {
                streams: Vec::new(),
            });
        }
        let first = lab.stream_with(first_seed, Synchrony::Synchronous, cancel)?;
        let bytes = u128::from(seeds) * first.approx_bytes() as u128;
        let limit = rhi_core::limits::MAX_RESULT_BYTES;
        if bytes > u128::from(limit) {
            return Err(ExperimentError::Config {
                key: "seeds".to_owned(),
                value: seeds.to_string(),
                reason: format!(
                    "the calibration holds one simulated world per seed, {} for {seeds} seeds, \
                     more than rhi's limit of {} (rhi_core::limits::MAX_RESULT_BYTES: at most \
                     {} seeds of this trial length)",
                    rhi_core::limits::bytes_str(bytes),
                    rhi_core::limits::bytes_str(u128::from(limit)),
                    u128::from(limit) / (first.approx_bytes().max(1) as u128)
                ),
            });
        }
        let rest = (1..seeds)
            .into_par_iter()
            .map(|k| lab.stream_with(first_seed.wrapping_add(k), Synchrony::Synchronous, cancel))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            streams: std::iter::once(first).chain(rest).collect(),
        })
    }
}

/// Robot drift at the human distances with the estimator `estimator` (synchronous, every
/// modality on, on the worlds of `worlds`), compared with `human`.
///
/// # Errors
/// Errors of the trials.
pub fn evaluate(
    lab: &Lab,
    worlds: &CalibrationWorlds,
    estimator: &EstimatorConfig,
    human: &[HumanDrift],
) -> Result<Vec<CalibrationPoint>, ExperimentError> {
    let mut config = lab.config().clone();
    config.estimator = estimator.clone();
    let lab = lab.with_config(config)?;
    let side = lab.config().grid.sides.first().copied().unwrap_or_default();
    let options = TrialOptions::default();
    human
        .par_iter()
        .map(|h| {
            let drifts = worlds
                .streams
                .iter()
                .map(|stream| {
                    let c = Condition {
                        distance_cm: h.distance_cm,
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
            let (mean, sd) = mean_sd(&drifts);
            let human_mean = h.mean_mm / 10.0;
            let sem = h.sem_mm() / 10.0;
            Ok(CalibrationPoint {
                distance_cm: h.distance_cm,
                human_mean_cm: human_mean,
                human_sem_cm: sem,
                robot_mean_cm: mean,
                robot_sd_cm: sd,
                z: (mean - human_mean) / sem,
            })
        })
        .collect()
}

/// χ² of a comparison.
pub fn chi2(points: &[CalibrationPoint]) -> f64 {
    points.iter().map(|p| p.z * p.z).sum()
}

struct Loss<'a> {
    lab: &'a Lab,
    worlds: &'a CalibrationWorlds,
    base: EstimatorConfig,
    human: &'a [HumanDrift],
    options: &'a CalibrationOptions,
    evaluations: &'a Cell<usize>,
    cancel: &'a Cancel,
}

impl Loss<'_> {
    fn config_at(&self, log_values: &[f64]) -> EstimatorConfig {
        config_at(&self.base, &self.options.params, log_values)
    }

    fn chi2_at(&self, c: &EstimatorConfig) -> Result<f64, ExperimentError> {
        self.cancel.check()?;
        self.evaluations.set(self.evaluations.get() + 1);
        loss_of(self.lab, self.worlds, c, self.human)
    }
}

/// The starting simplex of the Nelder–Mead searches in log space: `start` and, per
/// parameter, `start` with that parameter 0.5 higher (a factor 1.65).
pub(crate) fn log_simplex(start: &[f64]) -> Vec<Vec<f64>> {
    let mut simplex = vec![start.to_vec()];
    for i in 0..start.len() {
        let mut v = start.to_vec();
        v[i] += 0.5;
        simplex.push(v);
    }
    simplex
}

/// `base` with each of `params` set to the exponential of its `log_values` entry (the
/// optimisers work in log space).
pub(crate) fn config_at(
    base: &EstimatorConfig,
    params: &[Param],
    log_values: &[f64],
) -> EstimatorConfig {
    let mut c = base.clone();
    for (p, v) in params.iter().zip(log_values) {
        p.set(&mut c, v.exp());
    }
    c
}

/// The loss the optimisers minimise: χ² of `c` on `worlds` against `human`, and infinity
/// for an invalid estimator or a non-finite χ² (so a search steps back from it).
///
/// # Errors
/// Errors of the trials.
pub(crate) fn loss_of(
    lab: &Lab,
    worlds: &CalibrationWorlds,
    c: &EstimatorConfig,
    human: &[HumanDrift],
) -> Result<f64, ExperimentError> {
    if c.validate().is_err() {
        return Ok(f64::INFINITY);
    }
    let x = chi2(&evaluate(lab, worlds, c, human)?);
    Ok(if x.is_finite() { x } else { f64::INFINITY })
}

/// A loss for argmin's Nelder–Mead that never returns an error. argmin 0.11 unwraps the
/// costs of the initial simplex (`NelderMead::init`), so an error there (a cancellation
/// by Ctrl-C, a failed trial) panicked. Here the first error is kept, it and every later
/// evaluation return +∞ at once (no trial runs, so the search ends within its iteration
/// limit in microseconds), and [`SafeLoss::outcome`] hands the error back.
pub(crate) struct SafeLoss<F> {
    f: F,
    failure: std::cell::RefCell<Option<ExperimentError>>,
    /// Evaluations that ran (not those answered +∞ after a failure).
    pub(crate) count: Cell<usize>,
}

impl<F: Fn(&[f64]) -> Result<f64, ExperimentError>> SafeLoss<F> {
    pub(crate) fn new(f: F) -> Self {
        Self {
            f,
            failure: std::cell::RefCell::new(None),
            count: Cell::new(0),
        }
    }

    /// The optimiser's result, or the first error of the loss (which wins: the optimiser's
    /// own outcome after it is meaningless).
    pub(crate) fn outcome<T>(
        &self,
        result: Result<T, argmin::core::Error>,
        bad: impl FnOnce(String) -> ExperimentError,
    ) -> Result<T, ExperimentError> {
        if let Some(e) = self.failure.borrow_mut().take() {
            return Err(e);
        }
        result.map_err(|e| bad(e.to_string()))
    }
}

impl<F: Fn(&[f64]) -> Result<f64, ExperimentError>> CostFunction for &SafeLoss<F> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Self::Param) -> Result<f64, argmin::core::Error> {
        if self.failure.borrow().is_some() {
            return Ok(f64::INFINITY);
        }
        self.count.set(self.count.get() + 1);
        match (self.f)(p) {
            Ok(x) => Ok(x),
            Err(e) => {
                *self.failure.borrow_mut() = Some(e);
                Ok(f64::INFINITY)
            }
        }
    }
}

/// Fits `options.params` of the lab's estimator so that the robot's drift matches `human`.
///
/// # Errors
/// [`ExperimentError::Config`] for empty options or data; errors of the trials; the optimiser's
/// failure as [`ExperimentError::Config`] naming `calibration`.
pub fn calibrate(
    lab: &Lab,
    human: &[HumanDrift],
    options: &CalibrationOptions,
) -> Result<Calibration, ExperimentError> {
    calibrate_with(lab, human, options, &Cancel::never())
}

/// [`calibrate`] that stops once `cancel` is set (polled before every loss evaluation).
///
/// # Errors
/// [`ExperimentError::Cancelled`]; otherwise as [`calibrate`].
pub fn calibrate_with(
    lab: &Lab,
    human: &[HumanDrift],
    options: &CalibrationOptions,
    cancel: &Cancel,
) -> Result<Calibration, ExperimentError> {
    let bad = |key: &str, reason: &str| ExperimentError::Config {
        key: format!("calibration.{key}"),
        value: String::new(),
        reason: reason.to_owned(),
    };
    if options.params.is_empty() {
        return Err(bad("params", "name at least one parameter to fit"));
    }
    if human.is_empty() {
        return Err(bad("human", "the human table is empty"));
    }
    if options.seeds == 0 {
        return Err(bad("seeds", "must be at least 1"));
    }
    let evaluations = Cell::new(0);
    let mut base = lab.config().estimator.clone();
    let worlds = CalibrationWorlds::new_with(lab, options.seeds, options.first_seed, cancel)?;
    let loss = Loss {
        lab,
        worlds: &worlds,
        base: base.clone(),
        human,
        options,
        evaluations: &evaluations,
        cancel,
    };
    // 1. Scan b1 (if fitted): where the window is closed the loss is flat, which would stall
    //    a local search started there.
    if options.params.contains(&Param::B1) && !options.b1_scan.is_empty() {
        let mut best = (f64::INFINITY, base.b1);
        for &b1 in &options.b1_scan {
            let mut c = base.clone();
            c.b1 = b1;
            let x = loss.chi2_at(&c)?;
            if x < best.0 {
                best = (x, b1);
            }
        }
        base.b1 = best.1;
    }
    let start: Vec<f64> = options
        .params
        .iter()
        .map(|p| p.get(&base).max(1e-12).ln())
        .collect();
    // 2. Nelder–Mead in log space from a simplex of ±0.5 (a factor 1.65) per parameter.
    let solver = NelderMead::new(log_simplex(&start))
        .with_sd_tolerance(options.tolerance)
        .map_err(|e| bad("tolerance", &e.to_string()))?;
    let loss = Loss { base, ..loss };
    let safe = SafeLoss::new(|p: &[f64]| loss.chi2_at(&loss.config_at(p)));
    let result = Executor::new(&safe, solver)
        .configure(|s| s.max_iters(options.max_iterations))
        .run();
    // A cancelled or failed loss ends the search at once: report that, not the optimiser.
    cancel.check()?;
    let result = safe.outcome(result, |e| bad("optimiser", &e))?;
    let fitted_loss = &loss;
    let best = result.state().get_best_param().cloned().unwrap_or(start);
    let fitted = fitted_loss.config_at(&best);
    let points = evaluate(lab, &worlds, &fitted, human)?;
    let fit_chi2 = chi2(&points);
    if !fit_chi2.is_finite() {
        return Err(bad(
            "optimiser",
            &format!(
                "the fit ended with χ² = {fit_chi2}: no finite fit was found for the human table"
            ),
        ));
    }
    Ok(Calibration {
        params: options
            .params
            .iter()
            .map(|p| (p.name().to_owned(), p.get(&fitted)))
            .collect(),
        chi2: chi2(&points),
        points,
        evaluations: evaluations.get() + 1,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A loss that fails from its `fail_from`-th evaluation on, as a trial cancelled by
    /// Ctrl-C does.
    fn failing(fail_from: usize) -> impl Fn(&[f64]) -> Result<f64, ExperimentError> {
        let calls = Cell::new(0);
        move |p: &[f64]| {
            calls.set(calls.get() + 1);
            if calls.get() >= fail_from {
                Err(ExperimentError::Cancelled)
            } else {
                Ok(p.iter().map(|x| x * x).sum())
            }
        }
    }

    fn nelder_mead() -> NelderMead<Vec<f64>, f64> {
        NelderMead::new(log_simplex(&[0.3, -0.2]))
            .with_sd_tolerance(1e-6)
            .unwrap_or_else(|e| unreachable!("{e}"))
    }

    /// The defect: argmin 0.11 unwraps the costs of its first simplex, so an error there
    /// is a panic (5 of ~70 Ctrl-Cs of `rhi calibrate` ended with exit 101).
    #[test]
    fn argmin_panics_on_an_error_in_its_first_simplex() {
        struct Raw<F>(F);
        impl<F: Fn(&[f64]) -> Result<f64, ExperimentError>> CostFunction for Raw<F> {
            type Param = Vec<f64>;
            type Output = f64;
            fn cost(&self, p: &Self::Param) -> Result<f64, argmin::core::Error> {
                (self.0)(p).map_err(|e| argmin::core::Error::msg(e.to_string()))
            }
        }
        let run = std::panic::catch_unwind(|| {
            let _ = Executor::new(Raw(failing(2)), nelder_mead())
                .configure(|s| s.max_iters(50))
                .run();
        });
        assert!(
            run.is_err(),
            "argmin no longer unwraps: SafeLoss may be dropped"
        );
    }

    /// Wherever the error comes (in the first simplex or any later step), the search ends
    /// without a panic and the error is handed back, after at most the evaluations up to it.
    #[test]
    fn a_failing_loss_ends_the_search_with_its_error_never_a_panic() {
        for fail_from in [1, 2, 3, 5, 10, 40] {
            let safe = SafeLoss::new(failing(fail_from));
            let result = Executor::new(&safe, nelder_mead())
                .configure(|s| s.max_iters(50))
                .run();
            let outcome = safe.outcome(result, |e| ExperimentError::config("optimiser", "", e));
            assert!(
                matches!(outcome, Err(ExperimentError::Cancelled)),
                "failing from evaluation {fail_from}: {:?}",
                outcome.map(|_| ())
            );
            assert_eq!(
                safe.count.get(),
                fail_from,
                "no trial runs after the failure"
            );
        }
    }
}
