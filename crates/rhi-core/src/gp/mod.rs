//! The Gaussian process that learns the visual forward model g_v (SPEC.md §2).
//!
//! Squared-exponential kernel with one length scale per input dimension (automatic relevance
//! determination) and a signal variance,
//!
//! k(a, b) = σ_f² · exp(−½ Σ_d (a_d − b_d)² / l_d²),
//!
//! plus a noise variance σ_n² on the diagonal of the training covariance,
//! K = k(X, X) + σ_n² I. Several outputs share one kernel; each output has a constant mean
//! ([`Mean::Data`], the training mean, by default). Training factorises K by Cholesky (faer)
//! and solves α = K⁻¹ (Y − m) for all outputs at once.
//!
//! One file per operation, as faer does it:
//! - `kernel.rs`: the kernel, the covariance matrix, the jitter retry;
//! - `fit.rs`: [`GaussianProcess::fit`];
//! - `predict.rs`: mean, latent variance, Jacobian of the mean, gradient of the variance;
//! - `lml.rs`: the log marginal likelihood and its gradient w.r.t. the log-hyperparameters;
//! - `optimise.rs`: [`GaussianProcess::fit_hyperparameters`] (L-BFGS from argmin).
//!
//! The paper's values are in [`PAPER_LENGTH_SCALE_RAD`], [`PAPER_NOISE_STD_PX`],
//! [`PAPER_NOISE_STD_NORMALISED`], [`Hyperparameters::paper`] and
//! [`GaussianProcess::fit_paper`].

mod fit;
mod kernel;
mod lml;
mod optimise;
mod predict;

use crate::{CoreError, ForwardModel};
use faer::MatRef;
use serde::{Deserialize, Serialize};

/// The paper's log length scale, GPML style: log l = 0.1 on every joint (SPEC.md §2).
pub const PAPER_LOG_LENGTH_SCALE: f64 = 0.1;

/// The paper's length scale l = exp(0.1) ≈ 1.105 rad, the same on every joint (SPEC.md §2).
pub const PAPER_LENGTH_SCALE_RAD: f64 = 1.105_170_918_075_647_7;

/// The paper's log noise standard deviation, GPML style: log σ_n = 0.02, σ_n in pixels.
/// The paper calls it "signal variance"; SPEC.md §2 reads it as the noise of the colour
/// segmentation, about one pixel.
pub const PAPER_LOG_NOISE_STD_PX: f64 = 0.02;

/// The paper's noise standard deviation σ_n = exp(0.02) ≈ 1.020 px (SPEC.md §2).
pub const PAPER_NOISE_STD_PX: f64 = 1.020_201_340_026_755_8;

/// The paper's noise standard deviation in normalised image units (pixels / 640):
/// σ_n = exp(0.02) / 640 ≈ 1.594e-3 (SPEC.md §2).
pub const PAPER_NOISE_STD_NORMALISED: f64 = 1.594_064_593_791_806e-3;

/// Below this many training points the Cholesky factorisation and the triangular solves run
/// on one thread: for small N the cost of waking rayon's workers exceeds the work.
const PARALLEL_MIN_TRAINING_POINTS: usize = 256;

/// Hyperparameters of the squared-exponential kernel and the noise (SPEC.md §2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hyperparameters {
    /// Length scales l_d, one per input dimension, in the unit of the input (rad for joint
    /// angles). Λ = diag(l²) in the paper's Jacobian. Must be positive and finite.
    pub length_scales: Vec<f64>,
    /// Signal variance σ_f², in squared output units. Must be positive and finite.
    pub signal_variance: f64,
    /// Noise variance σ_n², in squared output units, added to the diagonal of K.
    /// Must be positive and finite.
    pub noise_variance: f64,
}

impl Hyperparameters {
    /// The paper's hyperparameters for outputs in normalised image units (SPEC.md §2):
    /// l = exp(0.1) rad on each of `input_dim` joints, σ_n = exp(0.02)/640, and the given
    /// signal variance σ_f² (the paper does not give it; [`GaussianProcess::fit_paper`] fits
    /// it by maximum marginal likelihood).
    pub fn paper(input_dim: usize, signal_variance: f64) -> Self {
        Self {
            length_scales: vec![PAPER_LENGTH_SCALE_RAD; input_dim],
            signal_variance,
            noise_variance: PAPER_NOISE_STD_NORMALISED * PAPER_NOISE_STD_NORMALISED,
        }
    }

    /// The log-hyperparameters in the order of [`GaussianProcess::log_marginal_likelihood_gradient`]:
    /// `[log l_1, …, log l_D, log σ_f², log σ_n²]`.
    pub fn to_log_vector(&self) -> Vec<f64> {
        let mut v: Vec<f64> = self.length_scales.iter().map(|l| l.ln()).collect();
        v.push(self.signal_variance.ln());
        v.push(self.noise_variance.ln());
        v
    }

    /// The inverse of [`Hyperparameters::to_log_vector`]. `log_vector` has length D + 2.
    pub fn from_log_vector(log_vector: &[f64]) -> Result<Self, CoreError> {
        if log_vector.len() < 3 {
            return Err(CoreError::ShapeMismatch {
                what: "log-hyperparameter vector",
                expected: "at least 3 (D length scales, σ_f², σ_n²)".to_string(),
                got: log_vector.len().to_string(),
            });
        }
        let d = log_vector.len() - 2;
        Ok(Self {
            length_scales: log_vector[..d].iter().map(|v| v.exp()).collect(),
            signal_variance: log_vector[d].exp(),
            noise_variance: log_vector[d + 1].exp(),
        })
    }

    /// Checks the values, whatever the input dimension: every length scale in
    /// [[`MIN_LENGTH_SCALE`], [`MAX_LENGTH_SCALE`]] (so that 1/l² is a finite, non-zero
    /// double: below, the kernel's derivatives are 0·∞ = NaN), the variances positive and
    /// finite. What the Python constructor checks before any data is seen.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming the hyperparameter.
    pub fn validate_values(&self) -> Result<(), CoreError> {
        for &l in &self.length_scales {
            check_positive("length_scales", l)?;
            if !(MIN_LENGTH_SCALE..=MAX_LENGTH_SCALE).contains(&l) {
                return Err(CoreError::InvalidParameter {
                    name: "length_scales",
                    value: l,
                    reason: "must be in [1e-150, 1e150]: 1/l² must be a finite non-zero \
                             double, else the Jacobian of the mean is NaN",
                });
            }
        }
        check_positive("signal_variance", self.signal_variance)?;
        check_positive("noise_variance", self.noise_variance)?;
        Ok(())
    }

    /// Checks dimension and values against input dimension `d`.
    fn validate(&self, d: usize) -> Result<(), CoreError> {
        if self.length_scales.len() != d {
            return Err(CoreError::ShapeMismatch {
                what: "length_scales",
                expected: d.to_string(),
                got: self.length_scales.len().to_string(),
            });
        }
        self.validate_values()
    }
}

/// The smallest length scale a GP accepts: 1e-150 (1/l² = 1e300 is still finite; at
/// 1e-155 it overflows to ∞ and the Jacobian of the mean becomes 0·∞ = NaN).
pub const MIN_LENGTH_SCALE: f64 = 1e-150;

/// The largest length scale a GP accepts: 1e150 (l² = 1e300 is still finite).
pub const MAX_LENGTH_SCALE: f64 = 1e150;

fn check_positive(name: &'static str, value: f64) -> Result<(), CoreError> {
    if !(value.is_finite() && value > 0.0) {
        return Err(CoreError::InvalidParameter {
            name,
            value,
            reason: "must be positive and finite",
        });
    }
    Ok(())
}

/// The constant prior mean of each output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mean {
    /// The training mean of each output (default).
    #[default]
    Data,
    /// Zero for every output; predictions then equal scikit-learn's
    /// `GaussianProcessRegressor(ConstantKernel(σ_f²) * RBF(l), alpha=σ_n², optimizer=None,
    /// normalize_y=False)` (SPEC.md §2).
    Zero,
}

/// A hyperparameter, to name the ones held fixed in [`GaussianProcess::fit_hyperparameters`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Hyper {
    /// The length scale l_d of input dimension d (0-based).
    LengthScale(usize),
    /// The signal variance σ_f².
    SignalVariance,
    /// The noise variance σ_n².
    NoiseVariance,
}

impl Hyper {
    /// What preset `paper` holds fixed (SPEC.md §2): every length scale and the noise, so
    /// that only σ_f² is fitted.
    pub fn paper_fixed(input_dim: usize) -> Vec<Hyper> {
        let mut v: Vec<Hyper> = (0..input_dim).map(Hyper::LengthScale).collect();
        v.push(Hyper::NoiseVariance);
        v
    }
}

/// Numerical options of fitting. Users write `FitOptions { starts: 1, ..Default::default() }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FitOptions {
    /// First diagonal jitter tried when K is not positive definite, relative to the mean of
    /// diag(K). Default 1e-10.
    pub jitter_initial: f64,
    /// Factor by which the jitter grows from one attempt to the next. Default 10.
    pub jitter_growth: f64,
    /// Largest relative jitter tried before giving up with
    /// [`CoreError::NotPositiveDefinite`]. Default 1e-4 (a jitter of 1e-4·σ_f² changes
    /// predictions by far less than the paper's pixel noise).
    pub jitter_max: f64,
    /// Iteration limit of each L-BFGS run in [`GaussianProcess::fit_hyperparameters`].
    /// Default 200.
    pub max_iterations: u64,
    /// Number of deterministic starts of the hyperparameter search: start k multiplies every
    /// free length scale by the k-th of e⁰, e⁻¹, e⁺¹, e⁻², e⁺², …. Default 3.
    pub starts: usize,
    /// L-BFGS stops when the gradient norm of −LML/(N·O) in log-hyperparameters falls below
    /// this. Default 1e-8.
    pub gradient_tolerance: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            jitter_initial: 1e-10,
            jitter_growth: 10.0,
            jitter_max: 1e-4,
            max_iterations: 200,
            starts: 3,
            gradient_tolerance: 1e-8,
        }
    }
}

impl FitOptions {
    fn validate(&self) -> Result<(), CoreError> {
        check_positive("jitter_initial", self.jitter_initial)?;
        check_positive("jitter_max", self.jitter_max)?;
        if !(self.jitter_growth.is_finite() && self.jitter_growth > 1.0) {
            return Err(CoreError::InvalidParameter {
                name: "jitter_growth",
                value: self.jitter_growth,
                reason: "must be finite and greater than 1",
            });
        }
        if self.starts == 0 {
            return Err(CoreError::InvalidParameter {
                name: "starts",
                value: 0.0,
                reason: "at least one start is needed",
            });
        }
        check_positive("gradient_tolerance", self.gradient_tolerance)?;
        Ok(())
    }
}

/// What [`GaussianProcess::fit_hyperparameters`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct HyperFit {
    /// L-BFGS iterations, summed over all starts.
    pub iterations: u64,
    /// Number of starts run ([`FitOptions::starts`], or 0 when every hyperparameter is fixed).
    pub starts: usize,
    /// Starts that ended in an error (e.g. a step into a region where K could not be
    /// factorised); the best of the others is returned.
    pub failed_starts: usize,
    /// Log marginal likelihood at the initial hyperparameters, nats.
    pub lml_initial: f64,
    /// Log marginal likelihood at the returned hyperparameters, nats.
    pub lml_final: f64,
}

/// A trained Gaussian process with D inputs and O outputs sharing one SE kernel.
///
/// Implements [`ForwardModel`]: [`ForwardModel::value_and_jacobian`] is
/// [`GaussianProcess::predict_jacobian`], which does not allocate.
#[derive(Clone)]
pub struct GaussianProcess {
    hyper: Hyperparameters,
    mean_kind: Mean,
    n: usize,
    d: usize,
    o: usize,
    /// Training inputs X, both row-major (one point per row) and dimension-major (one input
    /// dimension per row, so that loops over training points vectorise).
    inputs: kernel::Inputs,
    /// 1/l_d², so that the inner loop multiplies instead of divides.
    inv_l2: Vec<f64>,
    /// The constant mean m_o of each output.
    mean: Vec<f64>,
    /// α = K⁻¹(Y − m), N×O column-major (output-major: the weights of one output are
    /// contiguous, as the prediction loop reads them).
    alpha: Vec<f64>,
    /// σ_f²·α, same layout: the prediction loop computes exp(·) without σ_f².
    alpha_sf2: Vec<f64>,
    /// Cholesky factor L of K + jitter·I, column-major N×N, in the lower triangle (the
    /// strict upper triangle is zero and not used).
    chol: Vec<f64>,
    /// The diagonal jitter that was added to K (0 when none was needed), absolute.
    jitter: f64,
    lml: f64,
}

impl std::fmt::Debug for GaussianProcess {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GaussianProcess")
            .field("n_train", &self.n)
            .field("input_dim", &self.d)
            .field("output_dim", &self.o)
            .field("hyperparameters", &self.hyper)
            .field("mean", &self.mean_kind)
            .field("mean_constants", &self.mean)
            .field("jitter", &self.jitter)
            .field("log_marginal_likelihood", &self.lml)
            .finish_non_exhaustive()
    }
}

impl GaussianProcess {
    /// The hyperparameters the process was fitted with.
    pub fn hyperparameters(&self) -> &Hyperparameters {
        &self.hyper
    }

    /// Input dimension D.
    pub fn input_dim(&self) -> usize {
        self.d
    }

    /// Output dimension O.
    pub fn output_dim(&self) -> usize {
        self.o
    }

    /// Number of training points N.
    pub fn n_train(&self) -> usize {
        self.n
    }

    /// Which mean was requested.
    pub fn mean_kind(&self) -> Mean {
        self.mean_kind
    }

    /// The constant mean m_o of each output (length O).
    pub fn mean_constants(&self) -> &[f64] {
        &self.mean
    }

    /// α = (K + jitter·I)⁻¹ (Y − m), N×O.
    pub fn alpha(&self) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(&self.alpha, self.n, self.o)
    }

    /// The absolute diagonal jitter that had to be added to K (0 when K factorised as is).
    pub fn jitter(&self) -> f64 {
        self.jitter
    }

    /// The training inputs X, N×D.
    pub fn training_inputs(&self) -> MatRef<'_, f64> {
        MatRef::from_row_major_slice(&self.inputs.rows, self.n, self.d)
    }

    /// The Cholesky factor L of K + jitter·I (lower triangular), N×N.
    pub fn cholesky_factor(&self) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(&self.chol, self.n, self.n)
    }

    /// Checks a query point: length D and finite.
    #[inline]
    fn check_query(&self, x: &[f64]) -> Result<(), CoreError> {
        if x.len() != self.d {
            return Err(shape_mismatch("query point x", x.len(), self.d));
        }
        if crate::simd::all_finite(x) {
            return Ok(());
        }
        check_finite("query point x", x.iter().copied())
    }

    #[inline]
    fn check_out(what: &'static str, got: usize, expected: usize) -> Result<(), CoreError> {
        if got != expected {
            return Err(shape_mismatch(what, got, expected));
        }
        Ok(())
    }
}

/// [`CoreError::ShapeMismatch`] for `got` values of `what` where `expected` were due (kept
/// out of line: the checks that call it sit on every prediction's path).
#[cold]
fn shape_mismatch(what: &'static str, got: usize, expected: usize) -> CoreError {
    CoreError::ShapeMismatch {
        what,
        expected: expected.to_string(),
        got: got.to_string(),
    }
}

/// The first non-finite value of `values`, as a [`CoreError::NonFinite`].
fn check_finite(what: &'static str, values: impl Iterator<Item = f64>) -> Result<(), CoreError> {
    for (index, value) in values.enumerate() {
        if !value.is_finite() {
            return Err(CoreError::NonFinite { what, index, value });
        }
    }
    Ok(())
}

/// The faer parallelism for a problem with `n` training points.
fn parallelism(n: usize) -> faer::Par {
    if n >= PARALLEL_MIN_TRAINING_POINTS {
        faer::Par::rayon(0)
    } else {
        faer::Par::Seq
    }
}

impl ForwardModel for GaussianProcess {
    fn input_dim(&self) -> usize {
        self.d
    }

    fn output_dim(&self) -> usize {
        self.o
    }

    fn value(&self, x: &[f64], value: &mut [f64]) -> Result<(), CoreError> {
        self.predict(x, value)
    }

    fn value_and_jacobian(
        &self,
        x: &[f64],
        value: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), CoreError> {
        self.predict_jacobian(x, value, jacobian)
    }
}
