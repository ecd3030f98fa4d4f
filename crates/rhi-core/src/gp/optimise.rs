//! Hyperparameter fitting: maximise the log marginal likelihood over the free
//! log-hyperparameters with L-BFGS and a More–Thuente line search (argmin), any subset held
//! fixed, from a few deterministic starts (SPEC.md §2).

use super::fit::{Training, factorise_and_solve};
use super::{FitOptions, GaussianProcess, Hyper, HyperFit, Hyperparameters, Mean, lml};
use crate::CoreError;
use argmin::core::{CostFunction, Executor, Gradient, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use faer::MatRef;
use std::cell::RefCell;

/// Number of past steps L-BFGS keeps for its inverse-Hessian estimate.
const LBFGS_MEMORY: usize = 10;

/// Offsets (in log units) applied to the free log length scales at start k.
fn start_offset(k: usize) -> f64 {
    // 0, −1, +1, −2, +2, …
    let step = k.div_ceil(2) as f64;
    if k % 2 == 1 { -step } else { step }
}

/// One evaluation of the objective: free θ, cost, gradient.
type Evaluation = (Vec<f64>, f64, Vec<f64>);

/// −LML/(N·O) as a function of the free log-hyperparameters. Dividing by N·O keeps the
/// gradient of order one whatever the data size, so that L-BFGS's first unit step along the
/// negative gradient stays in a sensible region.
struct Objective<'a> {
    training: &'a Training,
    options: &'a FitOptions,
    /// The full log vector [log l_1..D, log σ_f², log σ_n²] at the start; fixed entries are
    /// taken from here.
    base: Vec<f64>,
    /// Indices into the full log vector of the free parameters.
    free: Vec<usize>,
    scale: f64,
    /// The last evaluation (free θ, cost, gradient): argmin asks for cost and gradient
    /// separately at the same point.
    cache: RefCell<Option<Evaluation>>,
    /// Polled before every evaluation: `true` stops the search with
    /// [`CoreError::Cancelled`].
    stop: &'a (dyn Fn() -> bool + Sync),
}

impl Objective<'_> {
    fn full(&self, theta: &[f64]) -> Vec<f64> {
        let mut phi = self.base.clone();
        for (&i, &t) in self.free.iter().zip(theta) {
            phi[i] = t;
        }
        phi
    }

    fn evaluate(&self, theta: &[f64]) -> Result<(f64, Vec<f64>), CoreError> {
        if let Some((t, c, g)) = &*self.cache.borrow()
            && t.as_slice() == theta
        {
            return Ok((*c, g.clone()));
        }
        // Each evaluation is one O(N³) factorisation: the search stops within one.
        if (self.stop)() {
            return Err(CoreError::Cancelled);
        }
        let hyper = Hyperparameters::from_log_vector(&self.full(theta))?;
        let f = factorise_and_solve(self.training, &hyper, self.options)?;
        let n = self.training.inputs.n;
        let l = MatRef::from_column_major_slice(&f.chol, n, n);
        let g_full = lml::gradient(&self.training.inputs, &hyper, l, &f.alpha);
        let cost = -f.lml * self.scale;
        let grad: Vec<f64> = self.free.iter().map(|&i| -g_full[i] * self.scale).collect();
        if let Some((index, &value)) = grad.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(CoreError::NonFinite {
                what: "gradient of the log marginal likelihood",
                index,
                value,
            });
        }
        *self.cache.borrow_mut() = Some((theta.to_vec(), cost, grad.clone()));
        Ok((cost, grad))
    }
}

impl CostFunction for Objective<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, theta: &Self::Param) -> Result<Self::Output, argmin::core::Error> {
        Ok(self.evaluate(theta)?.0)
    }
}

impl Gradient for Objective<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;

    fn gradient(&self, theta: &Self::Param) -> Result<Self::Gradient, argmin::core::Error> {
        Ok(self.evaluate(theta)?.1)
    }
}

impl GaussianProcess {
    /// Fits the hyperparameters by maximising the log marginal likelihood (summed over
    /// outputs) with its analytic gradient, over the log of every hyperparameter not listed
    /// in `fixed`, starting from `initial`, with the default [`FitOptions`]; returns the GP
    /// trained at the best hyperparameters found and a report.
    ///
    /// Errors: those of [`GaussianProcess::fit`] at `initial`;
    /// [`CoreError::InvalidParameter`] for a length-scale index in `fixed` that is ≥ D;
    /// [`CoreError::Optimisation`] if every start failed.
    pub fn fit_hyperparameters(
        x: MatRef<'_, f64>,
        y: MatRef<'_, f64>,
        initial: Hyperparameters,
        fixed: &[Hyper],
        mean: Mean,
    ) -> Result<(Self, HyperFit), CoreError> {
        Self::fit_hyperparameters_with_options(x, y, initial, fixed, mean, &FitOptions::default())
    }

    /// [`GaussianProcess::fit_hyperparameters`] with explicit options (starts, iteration
    /// limit, tolerance, jitter schedule).
    pub fn fit_hyperparameters_with_options(
        x: MatRef<'_, f64>,
        y: MatRef<'_, f64>,
        initial: Hyperparameters,
        fixed: &[Hyper],
        mean: Mean,
        options: &FitOptions,
    ) -> Result<(Self, HyperFit), CoreError> {
        Self::fit_hyperparameters_until(x, y, initial, fixed, mean, options, &|| false)
    }

    /// [`GaussianProcess::fit_hyperparameters_with_options`] that stops once `stop()`
    /// returns `true` (polled before every evaluation of the marginal likelihood, each one
    /// factorisation of the N×N covariance): Ctrl-C or a `KeyboardInterrupt` ends the
    /// search within one evaluation.
    ///
    /// # Errors
    /// [`CoreError::Cancelled`] once stopped; otherwise as
    /// [`GaussianProcess::fit_hyperparameters`].
    pub fn fit_hyperparameters_until(
        x: MatRef<'_, f64>,
        y: MatRef<'_, f64>,
        initial: Hyperparameters,
        fixed: &[Hyper],
        mean: Mean,
        options: &FitOptions,
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<(Self, HyperFit), CoreError> {
        options.validate()?;
        let training = Training::new(x, y, mean)?;
        let d = training.inputs.d;
        let start_gp = Self::from_training(&training, initial.clone(), options)?;
        let lml_initial = start_gp.log_marginal_likelihood();

        let mut is_fixed = vec![false; d + 2];
        for h in fixed {
            let index = match *h {
                Hyper::LengthScale(k) if k < d => k,
                Hyper::LengthScale(k) => {
                    return Err(CoreError::InvalidParameter {
                        name: "fixed length-scale index",
                        value: k as f64,
                        reason: "must be below the input dimension D",
                    });
                }
                Hyper::SignalVariance => d,
                Hyper::NoiseVariance => d + 1,
            };
            is_fixed[index] = true;
        }
        let free: Vec<usize> = (0..d + 2).filter(|&i| !is_fixed[i]).collect();
        if free.is_empty() {
            let report = HyperFit {
                iterations: 0,
                starts: 0,
                failed_starts: 0,
                lml_initial,
                lml_final: lml_initial,
            };
            return Ok((start_gp, report));
        }

        let base = initial.to_log_vector();
        let scale = 1.0 / (training.inputs.n * training.o) as f64;
        let mut best: Option<(f64, Vec<f64>)> = None;
        let mut iterations = 0;
        let mut failed_starts = 0;
        let mut last_error = String::new();
        for k in 0..options.starts {
            let offset = start_offset(k);
            let theta0: Vec<f64> = free
                .iter()
                .map(|&i| if i < d { base[i] + offset } else { base[i] })
                .collect();
            let objective = Objective {
                training: &training,
                options,
                base: base.clone(),
                free: free.clone(),
                scale,
                cache: RefCell::new(None),
                stop,
            };
            let outcome = run_lbfgs(objective, theta0, options);
            if stop() {
                return Err(CoreError::Cancelled);
            }
            match outcome {
                Ok((cost, theta, iters)) => {
                    iterations += iters;
                    if best.as_ref().is_none_or(|(c, _)| cost < *c) {
                        best = Some((cost, theta));
                    }
                }
                Err(message) => {
                    failed_starts += 1;
                    last_error = message;
                }
            }
        }
        let Some((best_cost, best_theta)) = best else {
            return Err(CoreError::Optimisation {
                message: format!("all {} starts failed; last: {last_error}", options.starts),
            });
        };
        let report = |gp: &Self| HyperFit {
            iterations,
            starts: options.starts,
            failed_starts,
            lml_initial,
            lml_final: gp.log_marginal_likelihood(),
        };
        if -best_cost / scale <= lml_initial {
            // No start improved on the initial values (e.g. they already were the optimum).
            let r = report(&start_gp);
            return Ok((start_gp, r));
        }
        let mut phi = base;
        for (&i, &t) in free.iter().zip(&best_theta) {
            phi[i] = t;
        }
        let mut hyper = Hyperparameters::from_log_vector(&phi)?;
        // Fixed values are returned exactly as given, not through exp(ln(·)).
        for (k, l) in hyper.length_scales.iter_mut().enumerate() {
            if is_fixed[k] {
                *l = initial.length_scales[k];
            }
        }
        if is_fixed[d] {
            hyper.signal_variance = initial.signal_variance;
        }
        if is_fixed[d + 1] {
            hyper.noise_variance = initial.noise_variance;
        }
        let gp = Self::from_training(&training, hyper, options)?;
        let r = report(&gp);
        Ok((gp, r))
    }
}

/// One L-BFGS run; returns (best cost, best θ, iterations) or the optimiser's message.
fn run_lbfgs(
    objective: Objective<'_>,
    theta0: Vec<f64>,
    options: &FitOptions,
) -> Result<(f64, Vec<f64>, u64), String> {
    let line_search = MoreThuenteLineSearch::new();
    let solver = LBFGS::new(line_search, LBFGS_MEMORY)
        .with_tolerance_grad(options.gradient_tolerance)
        .and_then(|s| s.with_tolerance_cost(1e-12))
        .map_err(|e| e.to_string())?;
    let result = Executor::new(objective, solver)
        .configure(|state| state.param(theta0).max_iters(options.max_iterations))
        .run()
        .map_err(|e| e.to_string())?;
    let state = result.state();
    let theta = state
        .get_best_param()
        .cloned()
        .ok_or_else(|| "L-BFGS returned no parameter".to_string())?;
    Ok((state.get_best_cost(), theta, state.get_iter()))
}
