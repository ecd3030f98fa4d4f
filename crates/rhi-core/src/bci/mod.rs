//! Bayesian causal inference of body ownership: the account the paper argues against.
//!
//! The observer of Körding et al. 2007 (PLoS ONE 2(9): e943), with the spatial and
//! temporal dimensions of Samad, Chung & Shams 2015 (PLoS ONE 10(2): e0117178), and
//! the three read-outs of Wozny, Beierholm & Shams 2010. `rhi compare` runs it on the
//! same stimuli as the free-energy estimator ([`crate::fe`]).
//!
//! # The generative model
//!
//! A binary cause C: C = 1 (common cause: the rubber hand *is* the hand, seen and felt
//! touches are one event), with prior probability p_common; C = 2 (separate causes).
//!
//! - Space (cm): under C = 1 one source s ~ N(μ_p, σ_p²) and the felt position of the
//!   real hand x₁ ~ N(s, σ₁²), the seen position of the rubber hand x₂ ~ N(s, σ₂²);
//!   under C = 2 two independent sources s₁, s₂ ~ N(μ_p, σ_p²), x₁ ~ N(s₁, σ₁²),
//!   x₂ ~ N(s₂, σ₂²). Parameters: [`SpaceParams`].
//! - Time (s, Samad et al.): the same structure for the felt touch onset τ_t (in the
//!   role of x₁, noise σ_tτ) and the seen touch onset τ_v (x₂, noise σ_vτ), prior
//!   N(μ_τ, σ_τ²). Parameters: [`TimeParams`].
//! - Given C, the two dimensions are independent.
//!
//! # Closed forms (one observation)
//!
//! (1) Common cause, integrating s out:
//!
//! p(x₁, x₂ | C=1) = ∫ N(x₁; s, σ₁²) N(x₂; s, σ₂²) N(s; μ_p, σ_p²) ds
//!   = exp(−[(x₁−x₂)² σ_p² + (x₁−μ_p)² σ₂² + (x₂−μ_p)² σ₁²] / 2V) / (2π √V),
//!   V = σ₁²σ₂² + σ₁²σ_p² + σ₂²σ_p².
//!
//! (2) Separate causes: p(x₁, x₂ | C=2) = N(x₁; μ_p, σ₁² + σ_p²) · N(x₂; μ_p, σ₂² + σ_p²).
//!
//! (3) Space and time: p(x₁, x₂, τ_t, τ_v | C) = p(x₁, x₂ | C) · p(τ_t, τ_v | C), each
//! factor from (1)/(2) with its dimension's parameters (an observation without touch
//! has only the spatial factor). [`CausalInference::log_likelihoods`].
//!
//! (4) Posterior: P(C=1 | cues) = p(cues | C=1) p_common / [p(cues | C=1) p_common +
//! p(cues | C=2) (1 − p_common)], computed as the logistic function of
//! ln p_common − ln(1 − p_common) + ln p(cues | C=1) − ln p(cues | C=2), which neither
//! under- nor overflows. [`CausalInference::posterior_common`].
//!
//! (5) Fused estimate (C = 1, posterior mean of s):
//! ŝ_{C=1} = (x₁/σ₁² + x₂/σ₂² + μ_p/σ_p²) / (1/σ₁² + 1/σ₂² + 1/σ_p²).
//!
//! (6) Separate estimates (C = 2): ŝ_{1,C=2} = (x₁/σ₁² + μ_p/σ_p²) / (1/σ₁² + 1/σ_p²) for
//! the real hand, ŝ_{2,C=2} likewise with x₂, σ₂ for the rubber hand.
//! [`CausalInference::estimates`].
//!
//! Decision rules ([`DecisionRule`]), for the real hand (the rubber hand likewise with ŝ_{2,C=2}):
//! selection ŝ = ŝ_{C=1} if P(C=1 | cues) > 0.5 else ŝ_{1,C=2}; averaging
//! ŝ = P ŝ_{C=1} + (1 − P) ŝ_{1,C=2}; matching ŝ = ŝ_{C=1} with probability P, else
//! ŝ_{1,C=2} (sampled with a seeded RNG; its expectation is the averaging value).
//!
//! # Accumulation over strokes ([`Accumulator`])
//!
//! A trial has one causal structure C and hands that do not move; stroke j = 1..k gives
//! a fresh cue pair (x₁ⱼ, x₂ⱼ) of the same hand positions and a touch pair (τ_tⱼ, τ_vⱼ)
//! of its own touch event. The posterior after k strokes is the exact posterior of this
//! model given all k strokes:
//!
//! (7) Space: the mean x̄ᵢ = Σⱼ xᵢⱼ / k is sufficient for the source: Πⱼ N(xᵢⱼ; s, σᵢ²)
//! = N(x̄ᵢ; s, σᵢ²/k) · h(residuals), h the same under C = 1 and C = 2, so it cancels in
//! (4). The spatial factor after k strokes is (1)/(2) with xᵢ → x̄ᵢ and σᵢ² → σᵢ²/k,
//! and the estimates are (5)/(6) with the same replacement (the positions' estimates
//! use all k cues).
//!
//! (8) Time: each stroke is its own touch event (its own τ ~ N(μ_τ, σ_τ²) under C = 1,
//! its own pair under C = 2), so the temporal factor is the product over strokes of
//! the one-stroke factors; its log-likelihood ratio is the sum.
//!
//! (9) ln odds_k = ln p_common − ln(1 − p_common) + Λ_space(x̄₁, x̄₂; k) + Σⱼ Λ_time(τ_tⱼ, τ_vⱼ),
//! Λ = ln p(·|C=1) − ln p(·|C=2); P(C=1 | strokes 1..k) = logistic(ln odds_k).
//!
//! How this drifts against stimulation time: for large k, Λ_space ≈ ½ ln k −
//! k (x̄₁ − x̄₂)² / 2(σ₁² + σ₂²) + const, and each synchronous stroke adds about
//! c_t = E\[Λ_time\] > 0. So the log odds change by about c_t − d²/2(σ₁² + σ₂²) per
//! stroke at hand distance d: the posterior goes toward 1 below the distance
//! d* = √(2 c_t (σ₁² + σ₂²)) and toward 0 above it. Selection turns this into an
//! all-or-none jump of the drift when the posterior crosses 0.5, averaging into a
//! graded drift. The ½ ln k term (the common cause's Occam factor shrinking) can make
//! the posterior rise for a few strokes before it falls when d is within about one
//! combined SD √(σ₁² + σ₂²); that is the exact model, not a numerical artefact.
//!
//! Drift of the real hand ([`StrokeReadout::drift_cm`]): (read-out − true real hand)
//! · sign, positive toward the rubber hand ([`HandLayout`]).

mod accumulate;
mod decision;
mod model;

pub use accumulate::{Accumulator, HandLayout, StrokeReadout, TrialEvidence, simulate_trial};
pub use decision::{DecisionRule, HandEstimates};
pub use model::{
    BciConfig, CausalInference, Cues, Estimates, LogLikelihoods, SpaceParams, Stimulus, TimeParams,
    TouchTimes,
};
