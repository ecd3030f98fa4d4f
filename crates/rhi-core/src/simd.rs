//! The CPU's vector extensions, for the loops compiled once per extension and chosen at
//! run time (`pulp`'s dispatch): the GP's prediction, the head camera's rasteriser; and
//! the checks written so that the compiler keeps them in vector registers.

use pulp::Arch;
use std::sync::OnceLock;

/// The CPU's vector extensions, detected once.
pub fn arch() -> Arch {
    static ARCH: OnceLock<Arch> = OnceLock::new();
    *ARCH.get_or_init(Arch::new)
}

/// Whether every value is finite: one pass without an early exit, which the compiler keeps
/// in vector registers (a caller that names the culprit looks for it only when this fails).
#[inline]
#[must_use]
pub fn all_finite(values: &[f64]) -> bool {
    !values.iter().fold(false, |bad, v| bad | !v.is_finite())
}
