//! What a difference lets one say: a printed verdict ("larger at 10 cm", "fusion over
//! selection", "graded") comes with its standard error and says "undecided" when the
//! difference is smaller than [`DECIDED_SE`] standard errors.

use serde::{Deserialize, Serialize};

/// A verdict is stated only when the difference is at least this many standard errors
/// (≈ a two-sided 95 % test); below it the verdict is "undecided".
pub const DECIDED_SE: f64 = 2.0;

/// The difference `a − b` of two estimates with its standard error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Difference {
    /// `a − b`.
    pub diff: f64,
    /// Its standard error (NaN when there is none: fewer than two trials on a side).
    pub se: f64,
}

/// Which way a [`Difference`] goes, if it goes one way by at least [`DECIDED_SE`] SE.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// `a > b` by at least [`DECIDED_SE`] standard errors.
    Larger,
    /// `a < b` by at least [`DECIDED_SE`] standard errors.
    Smaller,
    /// Within [`DECIDED_SE`] standard errors of 0, or without a standard error.
    Undecided,
}

impl Difference {
    /// The difference of two sample means, each given as (mean, sample SD, n), with the
    /// Welch standard error √(s_a²/n_a + s_b²/n_b) (NaN when a side has fewer than two
    /// values: one trial has no spread to judge by).
    #[must_use]
    pub fn of_means(a: (f64, f64, usize), b: (f64, f64, usize)) -> Self {
        let (ma, sa, na) = a;
        let (mb, sb, nb) = b;
        let se = if na < 2 || nb < 2 {
            f64::NAN
        } else {
            (sa * sa / na as f64 + sb * sb / nb as f64).sqrt()
        };
        Self { diff: ma - mb, se }
    }

    /// `diff / se` (±∞ for a nonzero difference without spread; NaN without an SE).
    #[must_use]
    pub fn z(&self) -> f64 {
        if self.se == 0.0 && self.diff == 0.0 {
            0.0
        } else {
            self.diff / self.se
        }
    }

    /// Which way it goes ([`DECIDED_SE`]).
    #[must_use]
    pub fn direction(&self) -> Direction {
        let z = self.z();
        if z >= DECIDED_SE {
            Direction::Larger
        } else if z <= -DECIDED_SE {
            Direction::Smaller
        } else {
            Direction::Undecided
        }
    }

    /// `+0.123 cm ± 0.045 SE (+2.7 SE)` in `unit`; without an SE, `(no SE: …)`.
    #[must_use]
    pub fn describe(&self, unit: &str) -> String {
        if self.se.is_nan() {
            format!(
                "{:+.3} {unit} (no standard error: fewer than two trials)",
                self.diff
            )
        } else {
            format!(
                "{:+.3} {unit} ± {:.3} SE ({:+.1} SE)",
                self.diff,
                self.se,
                self.z()
            )
        }
    }
}
