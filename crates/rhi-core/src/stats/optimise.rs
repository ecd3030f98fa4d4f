//! Minimising a cost given as a closure: argmin's Nelder–Mead from a simplex of one
//! step per coordinate, restarted from the best point with a fresh simplex (a stalled
//! simplex is the method's known failure; a restart costs little and finds it out).
//! A non-finite cost counts as +∞, so a search steps back from an invalid region.

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;

use crate::CoreError;

/// How to minimise. Every field says its default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinimiseOptions {
    /// Iterations of each Nelder–Mead run at most. Default 400.
    pub max_iterations: u64,
    /// A run stops when the SD of the cost over the simplex falls below this. Default 1e-7.
    pub tolerance: f64,
    /// Further runs from the best point so far. Default 2.
    pub restarts: usize,
}

impl Default for MinimiseOptions {
    fn default() -> Self {
        Self {
            max_iterations: 400,
            tolerance: 1e-7,
            restarts: 2,
        }
    }
}

/// The result of [`minimise`].
#[derive(Debug, Clone, PartialEq)]
pub struct Minimum {
    /// The best point found.
    pub x: Vec<f64>,
    /// The cost there.
    pub value: f64,
    /// Cost evaluations.
    pub evaluations: usize,
}

struct Closure<'a, F: Fn(&[f64]) -> f64> {
    f: &'a F,
    count: &'a std::cell::Cell<usize>,
}

impl<F: Fn(&[f64]) -> f64> CostFunction for Closure<'_, F> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Self::Param) -> Result<f64, argmin::core::Error> {
        self.count.set(self.count.get() + 1);
        let v = (self.f)(p);
        Ok(if v.is_finite() { v } else { f64::INFINITY })
    }
}

/// Minimises `f` from `start`, the first simplex `start` and `start` + `step[i]` along
/// each coordinate i.
///
/// # Errors
/// [`CoreError::ShapeMismatch`] if `step` is not as long as `start`;
/// [`CoreError::Optimisation`] if argmin fails (e.g. a tolerance it refuses).
pub fn minimise<F: Fn(&[f64]) -> f64>(
    f: &F,
    start: &[f64],
    step: &[f64],
    options: &MinimiseOptions,
) -> Result<Minimum, CoreError> {
    if step.len() != start.len() {
        return Err(CoreError::ShapeMismatch {
            what: "minimise step",
            expected: start.len().to_string(),
            got: step.len().to_string(),
        });
    }
    let count = std::cell::Cell::new(0);
    let mut best = start.to_vec();
    let mut best_value = {
        let v = f(start);
        count.set(1);
        if v.is_finite() { v } else { f64::INFINITY }
    };
    if start.is_empty() {
        return Ok(Minimum {
            x: best,
            value: best_value,
            evaluations: 1,
        });
    }
    for run in 0..=options.restarts {
        // Each restart shrinks the simplex: the later runs polish.
        let scale = 0.5f64.powi(run as i32);
        let mut simplex = vec![best.clone()];
        for (i, s) in step.iter().enumerate() {
            let mut v = best.clone();
            v[i] += s * scale;
            simplex.push(v);
        }
        let solver = NelderMead::new(simplex)
            .with_sd_tolerance(options.tolerance)
            .map_err(|e| CoreError::Optimisation {
                message: e.to_string(),
            })?;
        let result = Executor::new(Closure { f, count: &count }, solver)
            .configure(|s| s.max_iters(options.max_iterations))
            .run()
            .map_err(|e| CoreError::Optimisation {
                message: e.to_string(),
            })?;
        let state = result.state();
        if let Some(p) = state.get_best_param()
            && state.get_best_cost() < best_value
        {
            best_value = state.get_best_cost();
            best = p.clone();
        }
    }
    Ok(Minimum {
        x: best,
        value: best_value,
        evaluations: count.get(),
    })
}
