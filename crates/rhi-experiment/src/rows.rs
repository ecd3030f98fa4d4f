//! What every table row shares: NaN-aware equality and the serde helpers for a value that
//! does not exist (a NaN, written as JSON null).

use serde::Deserialize;

/// `a == b`, or both NaN.
pub(crate) fn same_f64(a: f64, b: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan())
}

/// NaN: a column's default when a journal's row lacks it.
pub(crate) fn nan() -> f64 {
    f64::NAN
}

/// JSON writes a NaN as `null`; read it back as NaN (a journal's row of a trial without a
/// felt touch).
pub(crate) fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// The largest |aᵢ − bᵢ|.
pub(crate) fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
