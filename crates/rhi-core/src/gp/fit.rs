//! Training: validate the data, factorise K, solve α for all outputs at once (SPEC.md §2).

use super::kernel::{Inputs, factorise, inverse_squared};
use super::{
    FitOptions, GaussianProcess, Hyper, HyperFit, Hyperparameters, Mean, check_finite, lml,
    parallelism,
};
use crate::CoreError;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::solve::{solve_in_place, solve_in_place_scratch};
use faer::{Mat, MatRef};

/// Validated training data: inputs in both layouts, targets with their constant mean removed.
#[derive(Debug, Clone)]
pub(super) struct Training {
    pub inputs: Inputs,
    pub o: usize,
    /// Y − m, N×O.
    pub y_centred: Mat<f64>,
    /// m, one constant per output.
    pub mean: Vec<f64>,
    pub mean_kind: Mean,
}

impl Training {
    pub fn new(x: MatRef<'_, f64>, y: MatRef<'_, f64>, mean_kind: Mean) -> Result<Self, CoreError> {
        let (n, d) = (x.nrows(), x.ncols());
        if n == 0 {
            return Err(CoreError::InsufficientData {
                what: "training inputs x",
                reason: "at least one training point is needed",
            });
        }
        if d == 0 {
            return Err(CoreError::InsufficientData {
                what: "training inputs x",
                reason: "at least one input dimension is needed",
            });
        }
        if y.nrows() != n {
            return Err(CoreError::ShapeMismatch {
                what: "training targets y",
                expected: format!("({n}, O): one row per row of x"),
                got: format!("({}, {})", y.nrows(), y.ncols()),
            });
        }
        // Before anything of size N² (or even N·D) is allocated.
        crate::limits::check_gp_training_points(n)?;
        let o = y.ncols();
        if o == 0 {
            return Err(CoreError::InsufficientData {
                what: "training targets y",
                reason: "at least one output is needed",
            });
        }
        let mut rows = Vec::with_capacity(n * d);
        for i in 0..n {
            rows.extend((0..d).map(|k| x[(i, k)]));
        }
        check_finite("training inputs x", rows.iter().copied())?;
        check_finite(
            "training targets y",
            (0..n).flat_map(|i| (0..o).map(move |k| y[(i, k)])),
        )?;
        let mean: Vec<f64> = match mean_kind {
            Mean::Data => (0..o)
                .map(|k| (0..n).map(|i| y[(i, k)]).sum::<f64>() / n as f64)
                .collect(),
            Mean::Zero => vec![0.0; o],
        };
        let y_centred = Mat::from_fn(n, o, |i, k| y[(i, k)] - mean[k]);
        Ok(Self {
            inputs: Inputs::from_rows(rows, n, d),
            o,
            y_centred,
            mean,
            mean_kind,
        })
    }
}

/// The factorisation at one set of hyperparameters: L, α, the jitter and the LML.
pub(super) struct Factorised {
    /// L, column-major N×N, lower triangle.
    pub chol: Vec<f64>,
    /// α, N×O.
    pub alpha: Mat<f64>,
    pub jitter: f64,
    pub lml: f64,
}

pub(super) fn factorise_and_solve(
    training: &Training,
    hyper: &Hyperparameters,
    options: &FitOptions,
) -> Result<Factorised, CoreError> {
    hyper.validate(training.inputs.d)?;
    let n = training.inputs.n;
    let (chol, jitter) = factorise(&training.inputs, hyper, options)?;
    let mut alpha = training.y_centred.clone();
    let par = parallelism(n);
    let mut mem = MemBuffer::new(solve_in_place_scratch::<f64>(n, training.o, par));
    let l = MatRef::from_column_major_slice(&chol, n, n);
    solve_in_place(l, alpha.as_mut(), par, MemStack::new(&mut mem));
    let lml = lml::value(l, alpha.as_ref(), training.y_centred.as_ref());
    if !lml.is_finite() {
        // Only reachable with hyperparameters so extreme that K's entries lose all precision.
        return Err(CoreError::NonFinite {
            what: "log marginal likelihood",
            index: 0,
            value: lml,
        });
    }
    Ok(Factorised {
        chol,
        alpha,
        jitter,
        lml,
    })
}

impl GaussianProcess {
    /// Trains a GP on inputs `x` (N×D) and targets `y` (N×O) with the given hyperparameters
    /// and mean, with the default [`FitOptions`].
    ///
    /// Errors: [`CoreError::InsufficientData`] for N, D or O = 0,
    /// [`CoreError::ShapeMismatch`] when `y` has not N rows or the length scales are not D,
    /// [`CoreError::NonFinite`] for a NaN or infinity in `x` or `y`,
    /// [`CoreError::InvalidParameter`] for a non-positive hyperparameter,
    /// [`CoreError::NotPositiveDefinite`] when K stays indefinite after the jitter retries,
    /// [`CoreError::TooLarge`] for more than [`crate::limits::MAX_GP_TRAINING_POINTS`]
    /// points (refused before K is allocated).
    pub fn fit(
        x: MatRef<'_, f64>,
        y: MatRef<'_, f64>,
        hyper: Hyperparameters,
        mean: Mean,
    ) -> Result<Self, CoreError> {
        Self::fit_with_options(x, y, hyper, mean, &FitOptions::default())
    }

    /// [`GaussianProcess::fit`] with explicit numerical options (the jitter schedule).
    pub fn fit_with_options(
        x: MatRef<'_, f64>,
        y: MatRef<'_, f64>,
        hyper: Hyperparameters,
        mean: Mean,
        options: &FitOptions,
    ) -> Result<Self, CoreError> {
        options.validate()?;
        let training = Training::new(x, y, mean)?;
        Self::from_training(&training, hyper, options)
    }

    /// The paper's GP (SPEC.md §2) on targets in normalised image units: l = exp(0.1) rad
    /// on every joint and σ_n = exp(0.02)/640 held fixed, σ_f² fitted by maximum marginal
    /// likelihood starting from the mean variance of the outputs, training mean.
    pub fn fit_paper(
        x: MatRef<'_, f64>,
        y: MatRef<'_, f64>,
    ) -> Result<(Self, HyperFit), CoreError> {
        Self::fit_paper_until(x, y, &|| false)
    }

    /// [`GaussianProcess::fit_paper`] that stops once `stop()` returns `true` (polled
    /// before every evaluation of the marginal likelihood; see
    /// [`GaussianProcess::fit_hyperparameters_until`]).
    ///
    /// # Errors
    /// [`CoreError::Cancelled`] once stopped; otherwise as [`GaussianProcess::fit_paper`].
    pub fn fit_paper_until(
        x: MatRef<'_, f64>,
        y: MatRef<'_, f64>,
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<(Self, HyperFit), CoreError> {
        let training = Training::new(x, y, Mean::Data)?;
        let (n, o) = (training.inputs.n, training.o);
        let yc = training.y_centred.as_ref();
        let mut variance = 0.0;
        for k in 0..o {
            variance += (0..n).map(|i| yc[(i, k)] * yc[(i, k)]).sum::<f64>() / n as f64;
        }
        variance /= o as f64;
        let initial_signal_variance = if variance > 0.0 { variance } else { 1.0 };
        let hyper = Hyperparameters::paper(training.inputs.d, initial_signal_variance);
        let fixed = Hyper::paper_fixed(training.inputs.d);
        Self::fit_hyperparameters_until(
            x,
            y,
            hyper,
            &fixed,
            Mean::Data,
            &FitOptions::default(),
            stop,
        )
    }

    pub(super) fn from_training(
        training: &Training,
        hyper: Hyperparameters,
        options: &FitOptions,
    ) -> Result<Self, CoreError> {
        let f = factorise_and_solve(training, &hyper, options)?;
        let (n, d, o) = (training.inputs.n, training.inputs.d, training.o);
        let mut alpha = Vec::with_capacity(n * o);
        for k in 0..o {
            alpha.extend_from_slice(f.alpha.col_as_slice(k));
        }
        let sf2 = hyper.signal_variance;
        let alpha_sf2 = alpha.iter().map(|a| a * sf2).collect();
        Ok(Self {
            inv_l2: inverse_squared(&hyper.length_scales),
            hyper,
            mean_kind: training.mean_kind,
            n,
            d,
            o,
            inputs: training.inputs.clone(),
            mean: training.mean.clone(),
            alpha,
            alpha_sf2,
            chol: f.chol,
            jitter: f.jitter,
            lml: f.lml,
        })
    }
}
