//! rhi-core: the mathematics of rhi.
//!
//! - [`gp`]: the Gaussian process that learns the visual forward model g_v (SPEC.md §2).
//! - [`fe`]: the free-energy body estimator (SPEC.md §1).
//! - [`bci`]: Bayesian causal inference of body ownership, the competing account.
//! - [`stats`]: the statistics of the model comparison (Gauss–Hermite quadrature, the
//!   likelihood of a summary table, AIC/BIC, interpolation, Nelder–Mead).
//! - [`limits`]: every resource limit (GP size, trials per study, results in memory).
//! - [`ForwardModel`]: what the estimator needs of a learned forward model.
//!
//! Nothing in this crate knows the robot exists: the estimator sees sensation vectors
//! and a forward model behind a trait.

pub mod bci;
pub mod error;
pub mod fe;
pub mod forward;
pub mod gp;
pub mod limits;
pub mod simd;
pub mod stats;

pub use error::CoreError;
pub use forward::ForwardModel;

/// faer, re-exported so that callers build matrices with the same version.
pub use faer;
