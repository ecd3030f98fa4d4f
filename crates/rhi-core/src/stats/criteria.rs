//! Information criteria of fitted models (Akaike 1974; Schwarz 1978; Burnham & Anderson
//! 2002 for the weights).

/// AIC = 2k − 2 ln L̂ for a model of `k` free parameters with maximum log-likelihood
/// `ln_l`.
pub fn aic(ln_l: f64, k: usize) -> f64 {
    2.0 * k as f64 - 2.0 * ln_l
}

/// BIC = k ln n − 2 ln L̂ for `n` observations.
pub fn bic(ln_l: f64, k: usize, n: usize) -> f64 {
    k as f64 * (n as f64).ln() - 2.0 * ln_l
}

/// Akaike weights exp(−Δᵢ/2) / Σⱼ exp(−Δⱼ/2), Δᵢ = AICᵢ − min AIC (any criterion on the
/// deviance scale works the same way). Non-finite criteria get weight 0.
pub fn akaike_weights(criteria: &[f64]) -> Vec<f64> {
    let min = criteria
        .iter()
        .copied()
        .filter(|c| c.is_finite())
        .fold(f64::INFINITY, f64::min);
    let raw: Vec<f64> = criteria
        .iter()
        .map(|c| {
            if c.is_finite() {
                (-(c - min) / 2.0).exp()
            } else {
                0.0
            }
        })
        .collect();
    let total: f64 = raw.iter().sum();
    raw.iter()
        .map(|r| if total > 0.0 { r / total } else { f64::NAN })
        .collect()
}
