//! The causal-inference observer: parameters, cues, closed-form likelihoods, the
//! posterior of a common cause and the fused and separate estimates.
//!
//! See the module documentation of [`crate::bci`] for the equations.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::CoreError;

/// Parameters of the spatial dimension: felt position of the real hand (x₁) and seen
/// position of the rubber hand (x₂), in cm along the horizontal line through both hands.
///
/// Defaults are this project's choice, not values taken from Samad et al. 2015 (their
/// parameter values were not available to this project); they are
/// chosen so that, with [`TimeParams::default`] and p_common = 0.5, a common cause
/// wins after many synchronous strokes (onset asynchrony 0.05 s) up to a hand distance
/// of about 29 cm (d* of the module documentation) and loses beyond: the spatial extent
/// of Samad et al.'s simulation (their Fig 3, the illusion vanishing toward 30 cm) and
/// of Lloyd 2007's human data that they compare with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpaceParams {
    /// Proprioceptive noise SD of one felt-position cue of the real hand (σ₁), cm.
    /// Default 15 cm.
    ///
    /// Much larger than the centimetre or two of a static proprioceptive localisation
    /// (e.g. van Beers, Sittig & Denier van der Gon 1998): with σ₁ = 2–3 cm the observer
    /// rejects a common cause beyond 5–10 cm after a few strokes, while the paper's
    /// human drift is significant (p < 0.05 uncorrected) at 15, 20 and 25 cm (SPEC.md §6,
    /// Table I). The value is a choice, documented as such; pass another to study it.
    pub sigma_felt_cm: f64,
    /// Visual noise SD of one seen-position cue of the rubber hand (σ₂), cm. Default
    /// 1 cm: vision localises a visible hand to about a centimetre (van Beers et al.
    /// 1998); this project's choice within that range.
    pub sigma_seen_cm: f64,
    /// Mean of the Gaussian prior over hand positions (μ_p), cm. Default 0 cm; callers
    /// put the origin at the real hand's resting place, so the prior says "hands are
    /// usually about here".
    pub prior_mean_cm: f64,
    /// SD of the Gaussian prior over hand positions (σ_p), cm. Default 30 cm: a broad
    /// prior over the reachable table-top (this project's choice).
    pub prior_sd_cm: f64,
}

impl Default for SpaceParams {
    fn default() -> Self {
        Self {
            sigma_felt_cm: 15.0,
            sigma_seen_cm: 1.0,
            prior_mean_cm: 0.0,
            prior_sd_cm: 30.0,
        }
    }
}

/// Parameters of the temporal dimension (Samad et al. 2015): seen touch onset on the
/// rubber hand (τ_v) and felt touch onset on the real hand (τ_t), in s, measured from a
/// reference time fixed for each stroke (the comparison uses the stroke's nominal
/// onset), so the prior is about when within a stroke the touch happens.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TimeParams {
    /// Visual timing noise SD of a seen touch onset (σ_vτ), s. Default 0.1 s (this
    /// project's choice: of the order of visuo-tactile simultaneity thresholds).
    pub sigma_seen_s: f64,
    /// Tactile timing noise SD of a felt touch onset (σ_tτ), s. Default 0.1 s (choice,
    /// as `sigma_seen_s`).
    pub sigma_felt_s: f64,
    /// Mean of the Gaussian prior over touch times within a stroke (μ_τ), s. Default 0 s.
    pub prior_mean_s: f64,
    /// SD of the Gaussian prior over touch times within a stroke (σ_τ), s. Default 1 s
    /// (choice: with a stroke about every 2 s, SPEC.md §3, a touch may come anywhere
    /// within ±1 s of the reference).
    pub prior_sd_s: f64,
}

impl Default for TimeParams {
    fn default() -> Self {
        Self {
            sigma_seen_s: 0.1,
            sigma_felt_s: 0.1,
            prior_mean_s: 0.0,
            prior_sd_s: 1.0,
        }
    }
}

/// Configuration of the causal-inference observer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BciConfig {
    /// The spatial dimension. Default [`SpaceParams::default`].
    pub space: SpaceParams,
    /// The temporal dimension; `None` = a spatial-only observer (Körding et al. 2007;
    /// Samad et al.'s no-stroking simulation). Default `Some(TimeParams::default())`.
    pub time: Option<TimeParams>,
    /// Prior probability of a common cause, P(C = 1) (p_common), in [0, 1]. Default 0.5
    /// (the value scikit-neuromsi's `Kording2007` uses; no preference between the
    /// hypotheses).
    pub p_common: f64,
}

impl Default for BciConfig {
    fn default() -> Self {
        Self {
            space: SpaceParams::default(),
            time: Some(TimeParams::default()),
            p_common: 0.5,
        }
    }
}

/// Onsets of one touch: seen on the rubber hand and felt on the real hand, s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TouchTimes {
    /// Seen touch onset on the rubber hand (τ_v), s.
    pub seen_s: f64,
    /// Felt touch onset on the real hand (τ_t), s.
    pub felt_s: f64,
}

/// The cues of one observation (one stroke).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Cues {
    /// Felt (proprioceptive) position of the real hand (x₁), cm.
    pub felt_cm: f64,
    /// Seen position of the rubber hand (x₂), cm.
    pub seen_cm: f64,
    /// Touch onsets; `None` = no touch in this observation (only the spatial dimension
    /// contributes). Must be `None` when the model has no temporal dimension.
    pub touch: Option<TouchTimes>,
}

/// What the experimenter presents in one stroke (the true values the cues are noisy
/// measurements of).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stimulus {
    /// True position of the real hand, cm.
    pub real_hand_cm: f64,
    /// True position of the rubber hand, cm.
    pub rubber_hand_cm: f64,
    /// True touch onsets; `None` = no stroking.
    pub touch: Option<TouchTimes>,
}

/// Natural logarithms of the likelihood of the cues under each causal structure,
/// summed over the dimensions present (they are independent given C).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogLikelihoods {
    /// ln p(x₁, x₂[, τ_v, τ_t] | C = 1).
    pub common: f64,
    /// ln p(x₁, x₂[, τ_v, τ_t] | C = 2).
    pub separate: f64,
}

impl LogLikelihoods {
    /// The log-likelihood ratio ln p(cues | C = 1) − ln p(cues | C = 2).
    pub fn ratio(&self) -> f64 {
        self.common - self.separate
    }
}

/// Spatial estimates of the two hands under each causal structure, and the posterior
/// of a common cause. Positions in cm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimates {
    /// Fused estimate ŝ_{C=1} of the one source of both cues (both hands at one place), cm.
    pub fused: f64,
    /// Separate estimate ŝ_{1,C=2} of the real hand from the felt cue and the prior, cm.
    pub separate_real: f64,
    /// Separate estimate ŝ_{2,C=2} of the rubber hand from the seen cue and the prior, cm.
    pub separate_rubber: f64,
    /// Posterior probability of a common cause, P(C = 1 | cues).
    pub p_common_posterior: f64,
}

/// One dimension of the Körding model in variances: cue variances σ₁², σ₂², prior
/// variance σ_p² and prior mean μ_p. Shared by space and time: the mathematics is the
/// same, only the units differ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Dimension {
    pub(crate) var_1: f64,
    pub(crate) var_2: f64,
    pub(crate) var_p: f64,
    pub(crate) mu_p: f64,
}

/// ln(2π).
const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// The parts of a dimension's likelihoods that depend on the count n only
/// ([`Dimension::at_count`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AtCount {
    a: f64,
    b: f64,
    v: f64,
    common: f64,
    v1: f64,
    v2: f64,
    separate: f64,
}

impl Dimension {
    fn from_sds(sigma_1: f64, sigma_2: f64, prior_sd: f64, prior_mean: f64) -> Self {
        Self {
            var_1: sigma_1 * sigma_1,
            var_2: sigma_2 * sigma_2,
            var_p: prior_sd * prior_sd,
            mu_p: prior_mean,
        }
    }

    /// ln p(m₁, m₂ | C = 1) for the means m₁, m₂ of n cue pairs (n = 1: the cues).
    ///
    /// With a = σ₁²/n, b = σ₂²/n, p = σ_p²: V = ab + ap + bp and
    /// p = exp(−[(m₁−m₂)² p + (m₁−μ_p)² b + (m₂−μ_p)² a] / 2V) / (2π √V).
    pub(crate) fn ln_common(&self, m_1: f64, m_2: f64, n: f64) -> f64 {
        let a = self.var_1 / n;
        let b = self.var_2 / n;
        let p = self.var_p;
        let v = a * b + a * p + b * p;
        let d12 = m_1 - m_2;
        let d1 = m_1 - self.mu_p;
        let d2 = m_2 - self.mu_p;
        -LN_2PI - 0.5 * v.ln() - (d12 * d12 * p + d1 * d1 * b + d2 * d2 * a) / (2.0 * v)
    }

    /// ln p(m₁, m₂ | C = 2) = ln N(m₁; μ_p, σ₁²/n + σ_p²) + ln N(m₂; μ_p, σ₂²/n + σ_p²).
    pub(crate) fn ln_separate(&self, m_1: f64, m_2: f64, n: f64) -> f64 {
        let v1 = self.var_1 / n + self.var_p;
        let v2 = self.var_2 / n + self.var_p;
        let d1 = m_1 - self.mu_p;
        let d2 = m_2 - self.mu_p;
        -LN_2PI - 0.5 * (v1 * v2).ln() - d1 * d1 / (2.0 * v1) - d2 * d2 / (2.0 * v2)
    }

    /// What [`Dimension::ln_common`] and [`Dimension::ln_separate`] compute from n alone
    /// (their variances and the logarithms of their normalisers), for many means of n
    /// cue pairs.
    pub(crate) fn at_count(&self, n: f64) -> AtCount {
        let a = self.var_1 / n;
        let b = self.var_2 / n;
        let p = self.var_p;
        let v = a * b + a * p + b * p;
        let v1 = self.var_1 / n + self.var_p;
        let v2 = self.var_2 / n + self.var_p;
        AtCount {
            a,
            b,
            v,
            common: -LN_2PI - 0.5 * v.ln(),
            v1,
            v2,
            separate: -LN_2PI - 0.5 * (v1 * v2).ln(),
        }
    }

    /// ln p(m₁, m₂ | C = 1) − ln p(m₁, m₂ | C = 2) from [`Dimension::at_count`]: the same
    /// operations in the same order as the two functions, so the same bits.
    pub(crate) fn ln_ratio_at(&self, c: &AtCount, m_1: f64, m_2: f64) -> f64 {
        let p = self.var_p;
        let d12 = m_1 - m_2;
        let d1 = m_1 - self.mu_p;
        let d2 = m_2 - self.mu_p;
        let common = c.common - (d12 * d12 * p + d1 * d1 * c.b + d2 * d2 * c.a) / (2.0 * c.v);
        let separate = c.separate - d1 * d1 / (2.0 * c.v1) - d2 * d2 / (2.0 * c.v2);
        common - separate
    }

    /// ŝ_{C=1} = (n m₁/σ₁² + n m₂/σ₂² + μ_p/σ_p²) / (n/σ₁² + n/σ₂² + 1/σ_p²).
    pub(crate) fn fused(&self, m_1: f64, m_2: f64, n: f64) -> f64 {
        let w1 = n / self.var_1;
        let w2 = n / self.var_2;
        let wp = 1.0 / self.var_p;
        (w1 * m_1 + w2 * m_2 + wp * self.mu_p) / (w1 + w2 + wp)
    }

    /// ŝ_{i,C=2} = (n mᵢ/σᵢ² + μ_p/σ_p²) / (n/σᵢ² + 1/σ_p²) for the cue of variance `var_i`.
    pub(crate) fn separate(&self, m_i: f64, var_i: f64, n: f64) -> f64 {
        let wi = n / var_i;
        let wp = 1.0 / self.var_p;
        (wi * m_i + wp * self.mu_p) / (wi + wp)
    }
}

/// The posterior probability of a common cause from the prior p_common and the
/// log-likelihood ratio Λ: P = σ(ln p_common − ln(1 − p_common) + Λ), σ the logistic
/// function. p_common = 0 and 1 give exactly 0 and 1.
pub(crate) fn posterior_from_ratio(p_common: f64, log_ratio: f64) -> f64 {
    posterior_from_log_odds(p_common.ln() - (1.0 - p_common).ln(), log_ratio)
}

/// [`posterior_from_ratio`] with the prior's log-odds ln p_common − ln(1 − p_common)
/// given: the same bits.
pub(crate) fn posterior_from_log_odds(prior_log_odds: f64, log_ratio: f64) -> f64 {
    let log_odds = prior_log_odds + log_ratio;
    if log_odds >= 0.0 {
        1.0 / (1.0 + (-log_odds).exp())
    } else {
        let e = log_odds.exp();
        e / (1.0 + e)
    }
}

fn check_sd(name: &'static str, value: f64) -> Result<(), CoreError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(CoreError::InvalidParameter {
            name,
            value,
            reason: "a standard deviation must be finite and positive",
        })
    }
}

fn check_finite_param(name: &'static str, value: f64) -> Result<(), CoreError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(CoreError::InvalidParameter {
            name,
            value,
            reason: "must be finite",
        })
    }
}

pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<(), CoreError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(CoreError::NonFinite {
            what,
            index,
            value: values[index],
        }),
    }
}

impl BciConfig {
    /// Checks every parameter: standard deviations finite and positive, means finite,
    /// p_common in [0, 1].
    pub fn validate(&self) -> Result<(), CoreError> {
        check_sd("space.sigma_felt_cm", self.space.sigma_felt_cm)?;
        check_sd("space.sigma_seen_cm", self.space.sigma_seen_cm)?;
        check_sd("space.prior_sd_cm", self.space.prior_sd_cm)?;
        check_finite_param("space.prior_mean_cm", self.space.prior_mean_cm)?;
        if let Some(time) = &self.time {
            check_sd("time.sigma_seen_s", time.sigma_seen_s)?;
            check_sd("time.sigma_felt_s", time.sigma_felt_s)?;
            check_sd("time.prior_sd_s", time.prior_sd_s)?;
            check_finite_param("time.prior_mean_s", time.prior_mean_s)?;
        }
        if !(0.0..=1.0).contains(&self.p_common) {
            return Err(CoreError::InvalidParameter {
                name: "p_common",
                value: self.p_common,
                reason: "a probability must lie in [0, 1]",
            });
        }
        Ok(())
    }
}

/// The Bayesian causal-inference observer of Körding et al. 2007, with the temporal
/// dimension of Samad et al. 2015. Built from a validated [`BciConfig`].
#[derive(Debug, Clone, PartialEq)]
pub struct CausalInference {
    config: BciConfig,
    pub(crate) space: Dimension,
    /// Time as a Körding dimension with x₁ = felt onset τ_t and x₂ = seen onset τ_v.
    pub(crate) time: Option<Dimension>,
}

impl CausalInference {
    /// Validates the configuration ([`BciConfig::validate`]) and builds the observer.
    pub fn new(config: BciConfig) -> Result<Self, CoreError> {
        config.validate()?;
        let s = &config.space;
        let space = Dimension::from_sds(
            s.sigma_felt_cm,
            s.sigma_seen_cm,
            s.prior_sd_cm,
            s.prior_mean_cm,
        );
        let time = config.time.map(|t| {
            Dimension::from_sds(t.sigma_felt_s, t.sigma_seen_s, t.prior_sd_s, t.prior_mean_s)
        });
        Ok(Self {
            config,
            space,
            time,
        })
    }

    /// The configuration the observer was built from.
    pub fn config(&self) -> &BciConfig {
        &self.config
    }

    /// Checks that the cues are finite and that touch cues come only with a temporal
    /// dimension. NonFinite indices: 0 felt_cm, 1 seen_cm, 2 touch.seen_s, 3 touch.felt_s.
    pub(crate) fn check_cues(&self, cues: &Cues) -> Result<(), CoreError> {
        check_finite("cues", &[cues.felt_cm, cues.seen_cm])?;
        if let Some(touch) = &cues.touch {
            if let Err(CoreError::NonFinite { index, value, .. }) =
                check_finite("cues", &[touch.seen_s, touch.felt_s])
            {
                return Err(CoreError::NonFinite {
                    what: "cues",
                    index: index + 2,
                    value,
                });
            }
            if self.time.is_none() {
                return Err(CoreError::Inconsistent {
                    what: "cues.touch, BciConfig::time",
                    reason: "touch cues were given but the model has no temporal dimension",
                });
            }
        }
        Ok(())
    }

    /// ln p(cues | C = 1) and ln p(cues | C = 2) of one observation, closed form
    /// (module documentation, equations (1)–(3)).
    pub fn log_likelihoods(&self, cues: &Cues) -> Result<LogLikelihoods, CoreError> {
        self.check_cues(cues)?;
        let mut common = self.space.ln_common(cues.felt_cm, cues.seen_cm, 1.0);
        let mut separate = self.space.ln_separate(cues.felt_cm, cues.seen_cm, 1.0);
        if let (Some(time), Some(touch)) = (&self.time, &cues.touch) {
            common += time.ln_common(touch.felt_s, touch.seen_s, 1.0);
            separate += time.ln_separate(touch.felt_s, touch.seen_s, 1.0);
        }
        Ok(LogLikelihoods { common, separate })
    }

    /// Posterior probability of a common cause, P(C = 1 | cues) (equation (4)).
    pub fn posterior_common(&self, cues: &Cues) -> Result<f64, CoreError> {
        let ll = self.log_likelihoods(cues)?;
        Ok(posterior_from_ratio(self.config.p_common, ll.ratio()))
    }

    /// The fused and separate spatial estimates and the posterior of a common cause
    /// (equations (4)–(6)).
    pub fn estimates(&self, cues: &Cues) -> Result<Estimates, CoreError> {
        let p = self.posterior_common(cues)?;
        Ok(self.spatial_estimates(cues.felt_cm, cues.seen_cm, 1.0, p))
    }

    /// Spatial estimates from the mean cues of n observations and a posterior.
    pub(crate) fn spatial_estimates(
        &self,
        mean_felt_cm: f64,
        mean_seen_cm: f64,
        n: f64,
        p_common_posterior: f64,
    ) -> Estimates {
        let d = &self.space;
        Estimates {
            fused: d.fused(mean_felt_cm, mean_seen_cm, n),
            separate_real: d.separate(mean_felt_cm, d.var_1, n),
            separate_rubber: d.separate(mean_seen_cm, d.var_2, n),
            p_common_posterior,
        }
    }

    /// Draws the cues of one stroke from the generative model's noise: felt position
    /// = real hand + σ₁·z, seen position = rubber hand + σ₂·z, seen onset + σ_vτ·z, felt
    /// onset + σ_tτ·z, independent standard normal z (the ideal observer knows its noise).
    /// Touch times are dropped when the model has no temporal dimension.
    pub fn sample_cues<R: Rng + ?Sized>(
        &self,
        stimulus: &Stimulus,
        rng: &mut R,
    ) -> Result<Cues, CoreError> {
        check_finite(
            "stimulus",
            &[stimulus.real_hand_cm, stimulus.rubber_hand_cm],
        )?;
        let s = &self.config.space;
        let mut z = || -> f64 { StandardNormal.sample(rng) };
        let felt_cm = stimulus.real_hand_cm + s.sigma_felt_cm * z();
        let seen_cm = stimulus.rubber_hand_cm + s.sigma_seen_cm * z();
        let touch = match (&self.config.time, &stimulus.touch) {
            (Some(t), Some(touch)) => {
                check_finite("stimulus.touch", &[touch.seen_s, touch.felt_s])?;
                Some(TouchTimes {
                    seen_s: touch.seen_s + t.sigma_seen_s * z(),
                    felt_s: touch.felt_s + t.sigma_felt_s * z(),
                })
            }
            _ => None,
        };
        Ok(Cues {
            felt_cm,
            seen_cm,
            touch,
        })
    }
}
