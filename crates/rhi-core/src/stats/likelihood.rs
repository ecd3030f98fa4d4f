//! The likelihood of a summary table under a normal population.
//!
//! A condition of a study reports n participants' sample mean M and sample SD S (n − 1 in
//! the denominator), as the paper's Table I does. If the participants' values are n
//! independent draws from N(m, s²), then (the normality assumption; Cochran's theorem)
//!
//! - M ~ N(m, s²/n),
//! - (n − 1)S²/s² ~ χ²(n − 1),
//! - M and S are independent,
//!
//! so the log-likelihood of (M, S) is
//!
//! ln N(M; m, s²/n) + ln f_χ²(n−1)((n − 1)S²/s²) + ln(2(n − 1)S/s²),
//!
//! the last term the Jacobian of S ↦ (n − 1)S²/s² (the density is that of S, the SD as
//! printed). Summed over conditions it equals, up to a term free of (m, s), the
//! log-likelihood of the raw values (M and S are sufficient for a normal sample), so a
//! maximum-likelihood fit to a summary is the fit to the participants it summarises.
//! For n = 1 the SD carries no information and only the mean's term is used.
//!
//! A model whose drift is not normal across participants (a mixture of captured and not
//! captured trials) is scored with its mean and SD under this assumption: the mean's
//! term stays right by the central limit theorem, the SD's sampling spread is then that
//! of a normal population (too narrow for a heavy-tailed or bimodal one).

use statrs::distribution::{ChiSquared, Continuous, Normal};

/// One condition's summary: sample mean, sample SD (n − 1 in the denominator), n.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SampleSummary {
    /// Sample mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1 in the denominator).
    pub sd: f64,
    /// Number of values.
    pub n: u32,
}

impl SampleSummary {
    /// The summary of `values` (NaN SD for fewer than two).
    pub fn of(values: &[f64]) -> Self {
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n as f64;
        let sd = if n > 1 {
            (values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            f64::NAN
        };
        Self {
            mean,
            sd,
            n: n as u32,
        }
    }
}

/// ln N(x; mean, sd²); −∞ for a non-positive or non-finite `sd`.
pub fn normal_ln_pdf(x: f64, mean: f64, sd: f64) -> f64 {
    match Normal::new(mean, sd) {
        Ok(d) if sd > 0.0 => d.ln_pdf(x),
        _ => f64::NEG_INFINITY,
    }
}

/// The log-likelihood of the mean alone, ln N(M; m, s²/n).
pub fn mean_ln_likelihood(m: f64, s: f64, obs: &SampleSummary) -> f64 {
    normal_ln_pdf(obs.mean, m, s / f64::from(obs.n.max(1)).sqrt())
}

/// The log-likelihood of the SD alone: ln f_χ²(n−1)((n − 1)S²/s²) + ln(2(n − 1)S/s²);
/// 0 for n < 2 (no information), −∞ for a non-positive `s`.
pub fn sd_ln_likelihood(s: f64, obs: &SampleSummary) -> f64 {
    if obs.n < 2 {
        return 0.0;
    }
    if !(s.is_finite() && s > 0.0 && obs.sd.is_finite() && obs.sd > 0.0) {
        return f64::NEG_INFINITY;
    }
    let k = f64::from(obs.n - 1);
    let q = k * obs.sd * obs.sd / (s * s);
    match ChiSquared::new(k) {
        Ok(chi) => chi.ln_pdf(q) + (2.0 * k * obs.sd / (s * s)).ln(),
        Err(_) => f64::NEG_INFINITY,
    }
}

/// The log-likelihood of one condition's summary (module documentation) under a normal
/// population of mean `m` and SD `s`.
pub fn summary_ln_likelihood(m: f64, s: f64, obs: &SampleSummary) -> f64 {
    mean_ln_likelihood(m, s, obs) + sd_ln_likelihood(s, obs)
}

/// ln((1/n) Σ exp(aᵢ)), computed without overflow; −∞ for no values or all −∞.
pub fn ln_mean_exp(values: &[f64]) -> f64 {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !max.is_finite() {
        return if max == f64::INFINITY {
            f64::INFINITY
        } else {
            f64::NEG_INFINITY
        };
    }
    let sum: f64 = values.iter().map(|v| (v - max).exp()).sum();
    max + (sum / values.len() as f64).ln()
}
