//! Statistics of the model comparison, knowing nothing of the robot.
//!
//! - [`quadrature`]: Gauss–Hermite rules for expectations over a normal population
//!   (one dimension, and the product rule over independent dimensions).
//! - [`likelihood`]: the likelihood of a summary table (a sample mean and a sample SD per
//!   condition) under a normal population, the normal density and log-mean-exp.
//! - [`population`]: a population of participants with normal latent parameters and a
//!   measurement noise, marginalised by quadrature.
//! - [`curves`]: the null models' curves of drift against distance and their closed-form fits.
//! - [`criteria`]: AIC, BIC and Akaike weights.
//! - [`interp`]: a bicubic (Catmull–Rom) interpolant on a regular two-dimensional grid.
//! - [`optimise`]: Nelder–Mead (argmin) with restarts, for a cost given as a closure.
//!
//! rhi-experiment builds the rivals of the model comparison on these (the robot's drift
//! at a latent parameter point is its business, not this module's).

pub mod criteria;
pub mod curves;
pub mod interp;
pub mod likelihood;
pub mod optimise;
pub mod population;
pub mod quadrature;

pub use criteria::{aic, akaike_weights, bic};
pub use curves::Curve;
pub use interp::{Grid2, Stencil};
pub use likelihood::{SampleSummary, ln_mean_exp, normal_ln_pdf, summary_ln_likelihood};
pub use optimise::{MinimiseOptions, Minimum, minimise};
pub use population::{Hyper, LatentDrift, Population};
pub use quadrature::{NormalRule, ProductRule};
