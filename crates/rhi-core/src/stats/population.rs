//! A population of participants over conditions, marginalised by quadrature.
//!
//! Each participant i has latent parameters θᵢ ~ N(μ, diag τ²) (d dimensions, e.g. the
//! logarithms of a model's parameters). In condition c the model gives, at θ, a drift of
//! mean f_c(θ) and variance v_c(θ) (the model's own trial-to-trial variability; 0 for a
//! deterministic model), and each measurement adds an independent measurement noise
//! ε ~ N(0, σ_ε²) (a pointing error averaged over a protocol's repeats). So
//!
//! - the population's mean in condition c is m_c = E_θ\[f_c(θ)\] and its variance
//!   s_c² = E_θ\[f_c(θ)² + v_c(θ)\] − m_c² + σ_ε²;
//! - a participant's measurements y = (y_c) over conditions (some missing) share θ, so
//!   their marginal likelihood is ∫ Π_c N(y_c; f_c(θ), v_c(θ) + σ_ε²) N(θ; μ, τ²) dθ, the
//!   model's variability taken as normal given θ.
//!
//! Both expectations are computed with a Gauss–Hermite product rule ([`ProductRule`]):
//! deterministic, smooth in (μ, τ, σ_ε), the same on every run. A τ of either sign gives
//! the same population (the rule's nodes are symmetric), so an optimiser may search τ
//! over the real line; |τ| is reported.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use super::likelihood::normal_ln_pdf;
use super::quadrature::ProductRule;

/// The model's drift at a latent point: what a population needs of it.
pub trait LatentDrift {
    /// The number of conditions.
    fn conditions(&self) -> usize;
    /// Mean and variance of the drift in condition `c` at latent point `theta`.
    fn moments(&self, c: usize, theta: &[f64]) -> (f64, f64);
    /// [`LatentDrift::moments`] of every condition at `theta`, into `out` (one entry per
    /// condition); a model may share work between conditions, never change a value.
    fn moments_all(&self, theta: &[f64], out: &mut [(f64, f64)]) {
        for (c, o) in out.iter_mut().enumerate() {
            *o = self.moments(c, theta);
        }
    }
}

/// The population's hyperparameters.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Hyper {
    /// Mean μ of the latent parameters.
    pub mean: Vec<f64>,
    /// SD τ of each latent parameter (its sign is ignored).
    pub sd: Vec<f64>,
    /// SD σ_ε of the measurement noise.
    pub noise_sd: f64,
}

/// A population of a [`LatentDrift`] model under a quadrature rule.
#[derive(Debug)]
pub struct Population<'a, D: LatentDrift> {
    drift: &'a D,
    rule: &'a ProductRule,
}

impl<'a, D: LatentDrift> Population<'a, D> {
    /// The population of `drift` integrated with `rule` (whose dimension must be the
    /// latent parameters').
    pub fn new(drift: &'a D, rule: &'a ProductRule) -> Self {
        Self { drift, rule }
    }

    fn nodes<'b>(&'b self, h: &'b Hyper) -> impl Iterator<Item = (Vec<f64>, f64)> + 'b {
        self.rule.scaled(&h.mean, &h.sd)
    }

    /// Mean and SD of the population in every condition (module documentation).
    pub fn predictive(&self, h: &Hyper) -> Vec<(f64, f64)> {
        let n = self.drift.conditions();
        let mut m = vec![0.0; n];
        let mut e2 = vec![0.0; n];
        let mut at = vec![(0.0, 0.0); n];
        for (theta, w) in self.nodes(h) {
            self.drift.moments_all(&theta, &mut at);
            for (c, &(f, v)) in at.iter().enumerate() {
                m[c] += w * f;
                e2[c] += w * (f * f + v);
            }
        }
        m.iter()
            .zip(&e2)
            .map(|(m, e2)| (*m, ((e2 - m * m).max(0.0) + h.noise_sd * h.noise_sd).sqrt()))
            .collect()
    }

    /// The marginal log-likelihood of one participant's measurements `y` (one entry per
    /// condition; `None` = not measured).
    pub fn participant_ln_likelihood(&self, h: &Hyper, y: &[Option<f64>]) -> f64 {
        self.participants_ln_likelihood(h, std::slice::from_ref(&y.to_vec()))
    }

    /// Σ over participants of [`Population::participant_ln_likelihood`], the model's
    /// moments at each node computed once.
    pub fn participants_ln_likelihood(&self, h: &Hyper, ys: &[Vec<Option<f64>>]) -> f64 {
        let n = self.drift.conditions();
        let noise = h.noise_sd * h.noise_sd;
        // Per node: ln weight and per condition (mean, SD).
        let nodes: Vec<(f64, Vec<(f64, f64)>)> = self
            .nodes(h)
            .map(|(theta, w)| {
                let m = (0..n)
                    .map(|c| {
                        let (f, v) = self.drift.moments(c, &theta);
                        (f, (v + noise).sqrt())
                    })
                    .collect();
                (w.ln(), m)
            })
            .collect();
        let mut total = 0.0;
        let mut terms = vec![0.0; nodes.len()];
        for y in ys {
            for (t, (lw, m)) in terms.iter_mut().zip(&nodes) {
                *t = lw
                    + y.iter()
                        .zip(m)
                        .filter_map(|(v, (f, sd))| v.map(|v| normal_ln_pdf(v, *f, *sd)))
                        .sum::<f64>();
            }
            let max = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if !max.is_finite() {
                return f64::NEG_INFINITY;
            }
            total += max + terms.iter().map(|t| (t - max).exp()).sum::<f64>().ln();
        }
        total
    }

    /// One simulated participant: θ drawn from N(μ, τ²), then in every condition the
    /// drift f_c(θ) + √v_c(θ)·z + σ_ε·z' (independent standard normals).
    pub fn simulate<R: Rng + ?Sized>(&self, h: &Hyper, rng: &mut R) -> Vec<f64> {
        let theta: Vec<f64> = h
            .mean
            .iter()
            .zip(&h.sd)
            .map(|(m, s)| {
                let z: f64 = StandardNormal.sample(rng);
                m + s.abs() * z
            })
            .collect();
        (0..self.drift.conditions())
            .map(|c| {
                let (f, v) = self.drift.moments(c, &theta);
                let z1: f64 = StandardNormal.sample(rng);
                let z2: f64 = StandardNormal.sample(rng);
                f + v.max(0.0).sqrt() * z1 + h.noise_sd * z2
            })
            .collect()
    }
}
