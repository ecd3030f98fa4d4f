//! The one registry of the estimator's scalar parameters: every parameter that can be
//! overridden by name, swept (`[grid.params]`), fitted (`rhi calibrate --fit`,
//! `rhi.fit_participants`) or passed to `rhi.BodyEstimator(**overrides)` is one variant of
//! [`Param`], with its name, unit, getter, setter and search bounds. Adding a sweepable or
//! fittable parameter is adding a variant here.

use serde::{Deserialize, Serialize};

use super::config::EstimatorConfig;

/// A scalar parameter of [`EstimatorConfig`] (SPEC.md §1).
///
/// The variances σ_x, σ_p, σ_v, σ_vt are vectors in the configuration (one value per
/// joint or image coordinate); as a parameter each is one value for every component:
/// [`Param::set`] writes it to all of them and [`Param::get`] reads the first (every
/// preset has equal components).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Param {
    /// a1, amplitude of the spatial plausibility h_s, dimensionless.
    A1,
    /// b1, spatial width of h_s, 1/(normalised image unit)².
    B1,
    /// a2, amplitude of the temporal plausibility h_t, dimensionless.
    A2,
    /// b2, temporal width of h_t, 1/s².
    B2,
    /// λ, learning rate of the prior μ_x, 1/s.
    Lambda,
    /// σ_x, prior variance of every joint, rad².
    SigmaX,
    /// σ_p, proprioceptive variance of every joint, rad².
    SigmaP,
    /// σ_v, variance of the own-arm visual sensation, (normalised image unit)².
    SigmaV,
    /// σ_vt, visuo-tactile variance.
    SigmaVt,
}

impl Param {
    /// Every parameter, in the order of the tables' columns.
    pub const ALL: [Param; 9] = [
        Param::A1,
        Param::B1,
        Param::A2,
        Param::B2,
        Param::Lambda,
        Param::SigmaX,
        Param::SigmaP,
        Param::SigmaV,
        Param::SigmaVt,
    ];

    /// The name in configurations, tables, the CLI and Python (`"b1"`, `"sigma_p"`, …):
    /// the field's name in [`EstimatorConfig`].
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Param::A1 => "a1",
            Param::B1 => "b1",
            Param::A2 => "a2",
            Param::B2 => "b2",
            Param::Lambda => "lambda",
            Param::SigmaX => "sigma_x",
            Param::SigmaP => "sigma_p",
            Param::SigmaV => "sigma_v",
            Param::SigmaVt => "sigma_vt",
        }
    }

    /// The parameter of that name, if any.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Param> {
        Param::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The names of every parameter, comma-separated (for error messages).
    #[must_use]
    pub fn names() -> String {
        Param::ALL.map(Param::name).join(", ")
    }

    /// The unit of the value.
    #[must_use]
    pub fn unit(self) -> &'static str {
        match self {
            Param::A1 | Param::A2 => "1",
            Param::B1 => "1/(normalised image unit)²",
            Param::B2 => "1/s²",
            Param::Lambda => "1/s",
            Param::SigmaX | Param::SigmaP => "rad²",
            Param::SigmaV => "(normalised image unit)²",
            Param::SigmaVt => "σ_vt unit (1 for the likelihood reading)",
        }
    }

    /// The value in `config` (for a variance, its first component).
    #[must_use]
    pub fn get(self, config: &EstimatorConfig) -> f64 {
        match self {
            Param::A1 => config.a1,
            Param::B1 => config.b1,
            Param::A2 => config.a2,
            Param::B2 => config.b2,
            Param::Lambda => config.lambda,
            Param::SigmaX => config.sigma_x.first().copied().unwrap_or(f64::NAN),
            Param::SigmaP => config.sigma_p.first().copied().unwrap_or(f64::NAN),
            Param::SigmaV => config.sigma_v[0],
            Param::SigmaVt => config.sigma_vt[0],
        }
    }

    /// Sets the value in `config` (for a variance, every component). Not validated: call
    /// [`EstimatorConfig::validate`].
    pub fn set(self, config: &mut EstimatorConfig, value: f64) {
        match self {
            Param::A1 => config.a1 = value,
            Param::B1 => config.b1 = value,
            Param::A2 => config.a2 = value,
            Param::B2 => config.b2 = value,
            Param::Lambda => config.lambda = value,
            Param::SigmaX => config.sigma_x.fill(value),
            Param::SigmaP => config.sigma_p.fill(value),
            Param::SigmaV => config.sigma_v = [value; 2],
            Param::SigmaVt => config.sigma_vt = [value; 2],
        }
    }

    /// The interval `(low, high)` a fit searches (in log space): positive, and for the
    /// variances below the explicit-Euler limit dt·σ < 2 at the paper's Δt = 0.05 s.
    #[must_use]
    pub fn bounds(self) -> (f64, f64) {
        match self {
            Param::A1 | Param::A2 => (1e-3, 100.0),
            Param::B1 => (1.0, 1000.0),
            Param::B2 => (0.1, 1000.0),
            Param::Lambda => (1e-3, 10.0),
            Param::SigmaX | Param::SigmaP | Param::SigmaV | Param::SigmaVt => (1e-2, 30.0),
        }
    }
}

impl std::fmt::Display for Param {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
