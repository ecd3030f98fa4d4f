//! The estimator's parameters (SPEC.md §1), the paper's values as the default.

use serde::{Deserialize, Serialize};

/// Which sensory terms drive the belief (SPEC.md §1, §4; the paper's Fig. 6a).
///
/// The prior term is always on. Serde names: `"proprioception"`, `"visuotactile"`, `"both"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Modality {
    /// Prior and proprioception only (s_p); no vision of any kind, no visuo-tactile term.
    Proprioception,
    /// Prior and the visuo-tactile term, without proprioception (and the own-arm visual
    /// term s_v if [`EstimatorConfig::own_arm_vision`] is on).
    VisuoTactile,
    /// Every term (the default): prior, proprioception, visuo-tactile, and s_v if
    /// [`EstimatorConfig::own_arm_vision`] is on.
    #[default]
    Both,
}

impl Modality {
    /// Whether the proprioceptive term (s_p, e_p) is on.
    #[must_use]
    pub fn uses_proprioception(self) -> bool {
        matches!(self, Self::Proprioception | Self::Both)
    }

    /// Whether the visual terms (the visuo-tactile term and, if enabled, s_v) are on.
    #[must_use]
    pub fn uses_vision(self) -> bool {
        matches!(self, Self::VisuoTactile | Self::Both)
    }
}

/// How the visuo-tactile term enters the estimator (SPEC.md §1, "The visuo-tactile term").
///
/// Serde names: `"likelihood"`, `"gated_fusion"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VisuoTactile {
    /// The paper's reading (default): the sensation is the felt touch, s_vt = s_t, predicted
    /// by the scalar likelihood g_vt = g_t(x̂); its gradient goes through g_v by the chain
    /// rule, g_t'(x̂) = g_t(x̂)·(−2·b1)·(g_v(x̂) − o_v)ᵀ·g_v'(x̂). One error unit, variance
    /// `sigma_vt[0]`.
    #[default]
    Likelihood,
    /// The seen touch location is a visual sensation of the own hand, s_vt = o_v,
    /// g_vt = g_v(x̂), with its error gated by the plausibility w = g_t(x̂):
    /// ė_vt = w·(o_v − g_v(x̂)) − σ_vt·e_vt. Two error units, variances `sigma_vt`.
    GatedFusion,
}

impl VisuoTactile {
    /// Number of visuo-tactile error units: 1 for [`VisuoTactile::Likelihood`], 2 (one per
    /// image coordinate) for [`VisuoTactile::GatedFusion`].
    #[must_use]
    pub fn error_units(self) -> usize {
        match self {
            Self::Likelihood => 1,
            Self::GatedFusion => 2,
        }
    }
}

/// The paper's spatial width b1 = σ_t/d_max² = 0.001/0.0016² (SPEC.md §1, "Units of b1").
pub const PAPER_B1: f64 = 390.625;

/// Every parameter of the free-energy body estimator (SPEC.md §1).
///
/// Variances σ are variances (not standard deviations), as in the paper's
/// −(s − g)²/2σ. The dynamics take every time constant as 1 s, as the paper does, so
/// dt·σ must stay below 2 for the explicit Euler step of an error unit to be stable.
///
/// `Default` is the paper's estimator ([`EstimatorConfig::paper`]): this crate knows no
/// fitted values (the presets, with the values fitted to human data, are rhi-experiment's
/// data). Deserialising (e.g. from TOML) starts from the default and overrides the fields
/// present; unknown fields are rejected. Build an
/// [`Estimator`](super::Estimator) to validate, or call [`EstimatorConfig::validate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorConfig {
    /// Integration step Δt of the explicit Euler scheme, s. Default 0.05 (the paper).
    pub dt_s: f64,
    /// Number n of estimated joints (x̂, μ_x, s_p are n-vectors). Default 3 (the paper:
    /// shoulder_pan, shoulder_lift, elbow of a UR5).
    pub n_joints: usize,
    /// Prior variance σ_x per joint, rad². Length `n_joints`. Default [1, 1, 1] (the paper).
    pub sigma_x: Vec<f64>,
    /// Proprioceptive variance σ_p per joint, rad². Length `n_joints`. Default [1, 1, 1]
    /// (the paper).
    pub sigma_p: Vec<f64>,
    /// Variance σ_v of the own-arm visual sensation s_v per image coordinate, (normalised
    /// image units)². Default [1, 1]: the paper prints no value (s_v is off in the
    /// illusion), so it takes the value of σ_x and σ_p.
    pub sigma_v: [f64; 2],
    /// Visuo-tactile variance σ_vt. Default [2, 2] (the paper). [`VisuoTactile::Likelihood`]
    /// uses `sigma_vt[0]` (its one error unit is a scalar, SPEC.md §1);
    /// [`VisuoTactile::GatedFusion`] uses both, one per image coordinate, in
    /// (normalised image units)².
    pub sigma_vt: [f64; 2],
    /// Learning rate λ of the prior, μ̇_x = λ·e_x, 1/s. Default 1 (the paper). 0 freezes the
    /// prior.
    pub lambda: f64,
    /// Amplitude a1 of the spatial plausibility h_s = a1·exp(−b1·‖g_v(x̂) − o_v‖²),
    /// dimensionless. Default 1 (the paper).
    pub a1: f64,
    /// Spatial width b1, 1/(normalised image unit)². Default [`PAPER_B1`] = 390.625 (the
    /// paper; see SPEC.md §1, "Units of b1").
    pub b1: f64,
    /// Amplitude a2 of the temporal plausibility h_t = a2·exp(−b2·δ²), dimensionless.
    /// Default 1 (the paper).
    pub a2: f64,
    /// Temporal width b2, 1/s² (δ in seconds). Default 25 (the paper).
    pub b2: f64,
    /// Which sensory terms drive the belief. Default [`Modality::Both`].
    pub modality: Modality,
    /// Reading of the visuo-tactile term. Default [`VisuoTactile::Likelihood`] (the paper's).
    pub visuo_tactile: VisuoTactile,
    /// Whether the own-arm visual sensation s_v (term e_v) is used. Default `false`: the
    /// arm is hidden in the illusion (SPEC.md §1).
    pub own_arm_vision: bool,
    /// The slow level, a documented extension of the paper (SPEC.md §1, "The slow
    /// level"): a proprioceptive offset b learned slowly by gradient descent on −F. `None`
    /// (the default of every preset): the paper's model, bit for bit. In TOML the table
    /// `[estimator.slow]` switches it on (its keys default to [`SlowLevel::default`]).
    pub slow: Option<SlowLevel>,
    /// The rubber hand's own estimate (SPEC.md §1, "The rubber hand's
    /// estimate"): a second latent r̂, the seen hand's image location, with its own prior,
    /// the visual sensation o_v and the coupling through the visuo-tactile term. `None`
    /// (the default of every preset): the paper's model, bit for bit. In TOML the table
    /// `[estimator.rubber_hand]` switches it on (its keys default to
    /// [`RubberHandConfig::default`]). Serialised as `null` when off, so that Python's
    /// config merge knows the key.
    pub rubber_hand: Option<RubberHandConfig>,
}

/// The slow level (SPEC.md §1, "The slow level"): proprioception is predicted as
/// g_p(x̂) = x̂ + b with an offset b per joint that recalibrates slowly,
///
/// ```text
/// −F  += (s_p − x̂ − b)²/2σ_p − (s_p − x̂)²/2σ_p + b²/2σ_b
/// ė_p  = s_p − x̂ − b − σ_p e_p
/// ḃ    = κ (e_p − b/σ_b)                          (= κ ∂F/∂b)
/// ```
///
/// with b = 0 at the start (the robot's proprioception is calibrated). Every other
/// equation is the paper's. Every field says its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SlowLevel {
    /// Learning rate κ of the offset, 1/s. Default 0.02: a sustained proprioceptive
    /// error e_p builds an offset as large as the error itself (σ_p·e_p) in σ_p/κ = 50 s,
    /// the "first minute" of Tsakiris & Haggard's rise. 0 freezes b at 0 (the paper's
    /// model with b held at 0).
    pub kappa: f64,
    /// Prior variance σ_b of the offset, rad² (the prior says proprioception is
    /// calibrated, b = 0). Default 20: without errors the offset decays with time constant
    /// σ_b/κ = 1000 s, longer than any trial.
    pub sigma_b: f64,
}

impl Default for SlowLevel {
    fn default() -> Self {
        Self {
            kappa: 0.02,
            sigma_b: 20.0,
        }
    }
}

/// The rubber hand's latent r̂ (SPEC.md §1, "The rubber hand's estimate").
///
/// Terms added to −F: (r̂ − μ_r)²/2σ_r (prior, μ_r fixed at the first o_v the estimator
/// receives), (o_v − r̂)²/2σ_o (while the fake arm is seen: modality with vision and o_v
/// present), and o_v replaced by r̂ in the visuo-tactile term.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RubberHandConfig {
    /// Prior variance σ_r of r̂ per image coordinate, (normalised image units)². Default 1:
    /// the value the paper gives every prior (σ_x).
    pub sigma_r: f64,
    /// Variance σ_o of the seen location o_v as a sensation of r̂, (normalised image
    /// units)². Default 2: the variance the paper gives the visuo-tactile (seen touch)
    /// term, σ_vt.
    pub sigma_o: f64,
}

impl Default for RubberHandConfig {
    fn default() -> Self {
        Self {
            sigma_r: 1.0,
            sigma_o: 2.0,
        }
    }
}

impl Default for EstimatorConfig {
    /// The paper's estimator ([`EstimatorConfig::paper`]).
    fn default() -> Self {
        Self::paper()
    }
}

impl EstimatorConfig {
    /// The paper's estimator: every value exactly as the paper prints it (SPEC.md §1): Δt = 0.05 s,
    /// σ_x = σ_p = [1, 1, 1], σ_vt = [2, 2], λ = 1, a1 = a2 = 1, b1 = 390.625, b2 = 25,
    /// n = 3, modality both, the likelihood reading, own-arm vision off; σ_v = [1, 1]
    /// (not printed by the paper).
    #[must_use]
    pub fn paper() -> Self {
        Self {
            dt_s: 0.05,
            n_joints: 3,
            sigma_x: vec![1.0; 3],
            sigma_p: vec![1.0; 3],
            sigma_v: [1.0, 1.0],
            sigma_vt: [2.0, 2.0],
            lambda: 1.0,
            a1: 1.0,
            b1: PAPER_B1,
            a2: 1.0,
            b2: 25.0,
            modality: Modality::Both,
            visuo_tactile: VisuoTactile::Likelihood,
            own_arm_vision: false,
            slow: None,
            rubber_hand: None,
        }
    }
}
