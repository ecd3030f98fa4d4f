//! The robot's drift over the latent parameters of the population model: a grid over
//! ln b1 × ln a1, per distance, of the mean and the second moment of the drift over a few
//! seeds (synchronous trials, every modality on, the lab's trial and read-out), replayed on
//! the lab's cached world streams (one stream per seed serves every grid point and
//! distance), interpolated bicubically ([`Grid2`]). A fit then costs quadrature and
//! interpolation, not trials.
//!
//! Outside the grid the surface is clamped (the edge continues): [`DriftSurface::contains`]
//! says whether a point is inside, and a fit whose quadrature nodes leave the grid says so.

use rayon::prelude::*;
use rhi_core::fe::{Modality, Param, VisuoTactile};
use rhi_core::stats::{Grid2, LatentDrift};
use rhi_sim::cancel::Cancel;
use rhi_sim::experimenter::Synchrony;
use serde::{Deserialize, Serialize};

use crate::config::Condition;
use crate::params::EstimatorParams;
use crate::protocol::TrialOptions;
use crate::readout::Readout;
use crate::{ExperimentError, Lab};

/// How to build a surface. Every field says its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SurfaceOptions {
    /// Seeds per grid point and distance (the worlds of the calibration). Default 4.
    pub seeds: u64,
    /// First seed. Default 1 (the calibration's).
    pub first_seed: u64,
    /// Grid points per axis. Default 21 (a step of a factor 1.74 on each axis).
    pub points: usize,
    /// The b1 axis spans ÷span … ×span around the reading's preset value. Default 256:
    /// a population of ln-SD up to about 1.5 keeps its 7-point quadrature inside.
    pub b1_span: f64,
    /// The a1 axis spans ÷span … ×span around the reading's preset value. Default 256.
    pub a1_span: f64,
}

impl Default for SurfaceOptions {
    fn default() -> Self {
        Self {
            seeds: 4,
            first_seed: 1,
            points: 21,
            b1_span: 256.0,
            a1_span: 256.0,
        }
    }
}

impl SurfaceOptions {
    /// Checks the options.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `models.surface.<key>`.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        let bad = |key: &str, value: String, reason: &str| {
            ExperimentError::config(format!("models.surface.{key}"), value, reason)
        };
        if !(1..=1000).contains(&self.seeds) {
            return Err(bad("seeds", self.seeds.to_string(), "must be in 1 … 1000"));
        }
        if !(4..=101).contains(&self.points) {
            return Err(bad(
                "points",
                self.points.to_string(),
                "must be in 4 … 101 (a bicubic needs 4 per axis)",
            ));
        }
        for (key, v) in [("b1_span", self.b1_span), ("a1_span", self.a1_span)] {
            if !(v.is_finite() && v > 1.0 && v <= 1e6) {
                return Err(bad(key, v.to_string(), "must be a factor in (1, 1e6]"));
            }
        }
        Ok(())
    }
}

/// The drift over ln b1 × ln a1 at each distance (module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriftSurface {
    /// The visuo-tactile reading.
    pub reading: VisuoTactile,
    /// The read-out of the trials.
    pub readout: Readout,
    /// The distances, cm.
    pub distances_cm: Vec<f64>,
    /// The grid's centre (the reading's preset b1, a1).
    pub centre: (f64, f64),
    /// Trials run to build it.
    pub trials: usize,
    mean: Vec<Grid2>,
    second: Vec<Grid2>,
    ln_b1: (f64, f64),
    ln_a1: (f64, f64),
}

/// The log-spaced axis of `points` values from ln(centre/span) to ln(centre·span).
fn axis(centre: f64, span: f64, points: usize) -> (f64, f64, usize) {
    let lo = (centre / span).ln();
    let hi = (centre * span).ln();
    (lo, (hi - lo) / (points - 1) as f64, points)
}

impl DriftSurface {
    /// Runs the trials of the grid on `lab` (module documentation) for `reading` at
    /// `distances_cm`, centred at the reading's b1 and a1 in the lab's configuration.
    /// `progress` is called once per grid point.
    ///
    /// # Errors
    /// Invalid options; errors of the world and the trials; [`ExperimentError::Cancelled`].
    pub fn build(
        lab: &Lab,
        reading: VisuoTactile,
        distances_cm: &[f64],
        options: &SurfaceOptions,
        progress: &(dyn Fn() + Sync),
        cancel: &Cancel,
    ) -> Result<Self, ExperimentError> {
        options.validate()?;
        for &d in distances_cm {
            crate::config::check_distance_cm("models.distances_cm", d)?;
        }
        let base = lab.config().estimator_for(reading);
        let centre = (base.b1, base.a1);
        if !(centre.0 > 0.0 && centre.1 > 0.0) {
            return Err(ExperimentError::config(
                "estimator.b1, estimator.a1",
                format!("{}, {}", centre.0, centre.1),
                "the surface is centred on positive b1 and a1",
            ));
        }
        let bx = axis(centre.0, options.b1_span, options.points);
        let ax = axis(centre.1, options.a1_span, options.points);
        let streams = (0..options.seeds)
            .into_par_iter()
            .map(|k| {
                lab.stream_with(
                    options.first_seed.wrapping_add(k),
                    Synchrony::Synchronous,
                    cancel,
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        let side = lab.config().grid.sides.first().copied().unwrap_or_default();
        let trial_options = TrialOptions {
            cancel: cancel.clone(),
            ..TrialOptions::default()
        };
        let n = options.points;
        // Per grid point: per distance (Σ drift, Σ drift²) over the seeds.
        let cells: Vec<Vec<(f64, f64)>> = (0..n * n)
            .into_par_iter()
            .map(|cell| {
                let (i, j) = (cell / n, cell % n);
                let mut params = EstimatorParams::default();
                params.insert(Param::B1, (bx.0 + i as f64 * bx.1).exp());
                params.insert(Param::A1, (ax.0 + j as f64 * ax.1).exp());
                let out = distances_cm
                    .iter()
                    .map(|&distance_cm| {
                        let mut sums = (0.0, 0.0);
                        for stream in &streams {
                            let c = Condition {
                                distance_cm,
                                side,
                                modality: Modality::Both,
                                synchrony: Synchrony::Synchronous,
                                variant: reading,
                                seed: stream.seed(),
                                params,
                            };
                            let d = lab
                                .run_on(stream, &c, &trial_options)
                                .map_err(|e| e.in_trial(&c))?
                                .row
                                .drift_cm;
                            sums.0 += d;
                            sums.1 += d * d;
                        }
                        let s = streams.len() as f64;
                        Ok((sums.0 / s, sums.1 / s))
                    })
                    .collect::<Result<Vec<_>, ExperimentError>>()?;
                progress();
                Ok(out)
            })
            .collect::<Result<_, ExperimentError>>()?;
        let grid = |k: usize, second: bool| {
            let values = cells
                .iter()
                .map(|c| if second { c[k].1 } else { c[k].0 })
                .collect();
            Grid2::new((bx.0, bx.1, n), (ax.0, ax.1, n), values)
        };
        let mut mean = Vec::new();
        let mut second = Vec::new();
        for k in 0..distances_cm.len() {
            mean.push(grid(k, false)?);
            second.push(grid(k, true)?);
        }
        Ok(Self {
            reading,
            readout: lab.config().trial.readout,
            distances_cm: distances_cm.to_vec(),
            centre,
            trials: n * n * distances_cm.len() * streams.len(),
            mean,
            second,
            ln_b1: (bx.0, bx.0 + bx.1 * (n - 1) as f64),
            ln_a1: (ax.0, ax.0 + ax.1 * (n - 1) as f64),
        })
    }

    /// A surface from a function (ln b1, ln a1) ↦ per distance (mean, variance), sampled on
    /// the grid of `options` around `centre` (for studies of a known drift, and tests).
    ///
    /// # Errors
    /// Invalid options; a non-finite value of `f`.
    pub fn from_fn(
        reading: VisuoTactile,
        distances_cm: &[f64],
        centre: (f64, f64),
        options: &SurfaceOptions,
        f: impl Fn(usize, f64, f64) -> (f64, f64),
    ) -> Result<Self, ExperimentError> {
        options.validate()?;
        let n = options.points;
        let bx = axis(centre.0, options.b1_span, n);
        let ax = axis(centre.1, options.a1_span, n);
        let mut mean = Vec::new();
        let mut second = Vec::new();
        for k in 0..distances_cm.len() {
            let mut m = Vec::with_capacity(n * n);
            let mut s = Vec::with_capacity(n * n);
            for i in 0..n {
                for j in 0..n {
                    let (mu, var) = f(k, bx.0 + i as f64 * bx.1, ax.0 + j as f64 * ax.1);
                    m.push(mu);
                    s.push(var + mu * mu);
                }
            }
            mean.push(Grid2::new((bx.0, bx.1, n), (ax.0, ax.1, n), m)?);
            second.push(Grid2::new((bx.0, bx.1, n), (ax.0, ax.1, n), s)?);
        }
        Ok(Self {
            reading,
            readout: Readout::End,
            distances_cm: distances_cm.to_vec(),
            centre,
            trials: 0,
            mean,
            second,
            ln_b1: (bx.0, bx.0 + bx.1 * (n - 1) as f64),
            ln_a1: (ax.0, ax.0 + ax.1 * (n - 1) as f64),
        })
    }

    /// Whether (ln b1, ln a1) lies inside the grid.
    pub fn contains(&self, ln_b1: f64, ln_a1: f64) -> bool {
        (self.ln_b1.0..=self.ln_b1.1).contains(&ln_b1)
            && (self.ln_a1.0..=self.ln_a1.1).contains(&ln_a1)
    }

    /// The grid's extent: (ln b1 low, high), (ln a1 low, high).
    pub fn extent(&self) -> ((f64, f64), (f64, f64)) {
        (self.ln_b1, self.ln_a1)
    }

    /// The index of `distance_cm` among the surface's distances.
    pub fn index_of(&self, distance_cm: f64) -> Option<usize> {
        self.distances_cm.iter().position(|d| *d == distance_cm)
    }
}

impl LatentDrift for DriftSurface {
    fn conditions(&self) -> usize {
        self.distances_cm.len()
    }

    /// Mean and variance over the seeds at θ = (ln b1, ln a1), interpolated.
    fn moments(&self, c: usize, theta: &[f64]) -> (f64, f64) {
        let m = self.mean[c].eval(theta[0], theta[1]);
        let s = self.second[c].eval(theta[0], theta[1]);
        (m, (s - m * m).max(0.0))
    }

    /// Every distance at θ with one stencil: all grids of a surface share its axes.
    fn moments_all(&self, theta: &[f64], out: &mut [(f64, f64)]) {
        let Some(first) = self.mean.first() else {
            return;
        };
        let stencil = first.stencil(theta[0], theta[1]);
        for ((o, mean), second) in out.iter_mut().zip(&self.mean).zip(&self.second) {
            let m = mean.eval_with(&stencil);
            let s = second.eval_with(&stencil);
            *o = (m, (s - m * m).max(0.0));
        }
    }
}
