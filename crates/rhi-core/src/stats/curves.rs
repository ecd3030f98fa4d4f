//! The null models of the drift against distance d (cm): curves with a normal spread of
//! one SD σ shared by every distance.
//!
//! - constant: m(d) = c;
//! - linear: m(d) = a + b·d;
//! - bump: m(d) = A·d·exp(−β d²) (β > 0): the relative drift m/d a half-Gaussian in d,
//!   the closed form of a likelihood window of fixed width with a pull proportional to
//!   the distance.
//!
//! Fitted to condition means Mⱼ of nⱼ values and SDs Sⱼ by maximum likelihood under a
//! normal population (the summary likelihood of [`super::likelihood`]), the curve is the
//! weighted least-squares fit of the means with weights nⱼ (σ drops out), and
//! σ̂² = Σⱼ [nⱼ(Mⱼ − m(dⱼ))² + (nⱼ − 1)Sⱼ²] / Σⱼ nⱼ: the pooled maximum-likelihood variance
//! of the values about the curve. [`weighted_constant`] and [`weighted_line`] are those
//! closed forms.

/// A null curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Curve {
    /// m(d) = c.
    Constant,
    /// m(d) = a + b·d.
    Linear,
    /// m(d) = A·d·exp(−β d²).
    Bump,
}

impl Curve {
    /// Every curve, in the order of the tables.
    pub const ALL: [Curve; 3] = [Curve::Constant, Curve::Linear, Curve::Bump];

    /// The curve's parameters' names, in the order of [`Curve::mean`]'s `params`.
    pub fn params(self) -> &'static [&'static str] {
        match self {
            Curve::Constant => &["c_cm"],
            Curve::Linear => &["a_cm", "b"],
            Curve::Bump => &["amplitude", "beta_per_cm2"],
        }
    }

    /// m(d) for the curve's parameters.
    pub fn mean(self, params: &[f64], d: f64) -> f64 {
        match self {
            Curve::Constant => params[0],
            Curve::Linear => params[0] + params[1] * d,
            Curve::Bump => params[0] * d * (-params[1] * d * d).exp(),
        }
    }
}

/// The weighted mean Σ wⱼ yⱼ / Σ wⱼ (the constant curve's fit).
pub fn weighted_constant(y: &[f64], w: &[f64]) -> f64 {
    let sw: f64 = w.iter().sum();
    y.iter().zip(w).map(|(y, w)| y * w).sum::<f64>() / sw
}

/// The weighted least-squares line (a, b) of y on x (the linear curve's fit).
pub fn weighted_line(x: &[f64], y: &[f64], w: &[f64]) -> (f64, f64) {
    let sw: f64 = w.iter().sum();
    let mx = x.iter().zip(w).map(|(x, w)| x * w).sum::<f64>() / sw;
    let my = weighted_constant(y, w);
    let sxy: f64 = x
        .iter()
        .zip(y)
        .zip(w)
        .map(|((x, y), w)| w * (x - mx) * (y - my))
        .sum();
    let sxx: f64 = x.iter().zip(w).map(|(x, w)| w * (x - mx) * (x - mx)).sum();
    let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (my - b * mx, b)
}
