//! The one error type of rhi-core.

/// Everything that can go wrong in rhi-core. Every variant names what was wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CoreError {
    /// An array had the wrong length or shape.
    #[error("{what}: expected {expected}, got {got}")]
    ShapeMismatch {
        /// Which argument or field.
        what: &'static str,
        /// The expected shape, e.g. "(46, 3)" or "3".
        expected: String,
        /// The shape that came.
        got: String,
    },
    /// A NaN or an infinity where a finite number is required.
    #[error("{what}: non-finite value {value} at index {index}")]
    NonFinite {
        /// Which argument or field.
        what: &'static str,
        /// Flat index of the first offending value.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A parameter outside its allowed range.
    #[error("parameter `{name}` = {value} is invalid: {reason}")]
    InvalidParameter {
        /// The parameter's name as in the config.
        name: &'static str,
        /// Its value.
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// Not enough data to do the requested operation.
    #[error("{what}: {reason}")]
    InsufficientData {
        /// Which argument or field.
        what: &'static str,
        /// Why.
        reason: &'static str,
    },
    /// The covariance matrix stayed non-positive-definite after adding jitter.
    #[error(
        "covariance matrix is not positive definite (pivot {pivot}) even with jitter up to {max_jitter_tried:e} (tried {attempts} jitters)"
    )]
    NotPositiveDefinite {
        /// Index of the failing pivot in the last attempt.
        pivot: usize,
        /// The largest diagonal jitter that was tried.
        max_jitter_tried: f64,
        /// How many jitter values were tried.
        attempts: usize,
    },
    /// The hyperparameter optimiser failed.
    #[error("hyperparameter optimisation failed: {message}")]
    Optimisation {
        /// The optimiser's message.
        message: String,
    },
    /// An integration step of the estimator produced a non-finite value.
    #[error("estimator diverged at step {step}: `{term}` became non-finite")]
    Diverged {
        /// Index of the failing step.
        step: usize,
        /// The term (state variable) that became non-finite.
        term: &'static str,
    },
    /// The Euler step is too large for the error units to be stable (dt·σ ≥ 2).
    #[error("dt = {dt_s} s is unstable for `{name}` = {sigma}: dt·σ must be below 2")]
    UnstableStep {
        /// The variance parameter's name.
        name: &'static str,
        /// Its value.
        sigma: f64,
        /// The integration step in seconds.
        dt_s: f64,
    },
    /// The estimator's Euler step would be unstable: the Euler map of one of its linear
    /// loops (SPEC.md §1, "Stability of the Euler step") has a spectral radius ≥ 1, so an
    /// error in it grows from step to step where the continuous dynamics let it decay.
    #[error(
        "`estimator.{name}` = {value} makes the Euler step of {dynamics} unstable at dt = {dt_s} s \
         (spectral radius {spectral_radius:.6} ≥ 1; the loop's keys: {keys}); it is stable \
         for {name} {relation} {bound:.6} with the other keys as they are"
    )]
    UnstableDynamics {
        /// The key the bound is about, relative to the estimator's table (`lambda`,
        /// `dt_s`, `slow.kappa`, `rubber_hand.sigma_r`, …).
        name: &'static str,
        /// Its value.
        value: f64,
        /// The stable limit of that key with every other key held: stable for values
        /// `relation` `bound` (to 1e-6 relative).
        bound: f64,
        /// `"<"` or `">"`.
        relation: &'static str,
        /// Which loop is unstable.
        dynamics: &'static str,
        /// Every key the loop's Euler map depends on, comma-separated.
        keys: &'static str,
        /// The spectral radius of the loop's Euler map at the configured values.
        spectral_radius: f64,
        /// The integration step in seconds.
        dt_s: f64,
    },
    /// A request larger than a limit of [`crate::limits`]: refused before allocating.
    #[error("{what}: {size} is more than rhi's limit of {limit}")]
    TooLarge {
        /// What was asked for.
        what: &'static str,
        /// Its size, in words (count and bytes).
        size: String,
        /// The limit, in words, naming the constant.
        limit: String,
    },
    /// Inputs that are each valid but contradict one another.
    #[error("{what}: {reason}")]
    Inconsistent {
        /// Which arguments or fields.
        what: &'static str,
        /// How they contradict one another.
        reason: &'static str,
    },
    /// The work was stopped by its caller (a stop flag polled between steps: Ctrl-C, a
    /// `KeyboardInterrupt`) before it finished.
    #[error("cancelled (interrupted before it finished)")]
    Cancelled,
}
