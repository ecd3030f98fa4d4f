//! Profile likelihoods of the calibration (`rhi calibrate --profile`): how well Table I pins each
//! parameter down.
//!
//! For a parameter θ, the profile is χ²_p(θ) = min over the *other* fitted parameters of
//! the calibration's χ² ([`crate::calibrate`]) with θ held fixed. Read as a likelihood
//! (χ² = −2 log L + const for Gaussian errors of the human means), the set where
//! χ²_p(θ) − χ²_min ≤ 1 is the usual 68 % profile interval of θ and ≤ 4 the 95 % one
//! (Wilks; one parameter of interest). A parameter that is not fitted by the calibration
//! (a σ, λ) is profiled the same way: held at each grid value while the fitted ones are
//! re-optimised.
//!
//! The grid of each parameter is log-spaced around its best-fit value (the calibration's
//! result, or the configuration's value for a parameter it does not fit), over a factor
//! `span` each way. Each grid point is re-optimised by Nelder–Mead in log space, started
//! from the optimum of the neighbouring point nearer the centre (continuation), so a
//! profile costs about `points × max_iterations` loss evaluations, each a sweep over the
//! calibration's distances × seeds on the same simulated worlds.
//!
//! Beside χ², every point gives the robot's predicted drift at 5 and 10 cm (the paper's
//! claim of a larger drift at 10 cm than at 15 cm), so each interval of a parameter has an
//! induced interval of those predictions.

use crate::ExperimentError;
use crate::Lab;
use crate::calibrate::{
    Calibration, CalibrationOptions, CalibrationWorlds, SafeLoss, calibrate_with, config_at,
    evaluate, log_simplex, loss_of,
};
use crate::human::HumanDrift;
use argmin::core::{Executor, State};
use argmin::solver::neldermead::NelderMead;
use rhi_core::fe::{EstimatorConfig, Param};
use rhi_sim::cancel::Cancel;
use serde::{Deserialize, Serialize};

/// The distances of the predicted drift of every profile point, cm.
pub const PREDICTED_DISTANCES_CM: [f64; 2] = [5.0, 10.0];

/// How to profile. Every field says its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ProfileOptions {
    /// The parameters to profile. Default a1, b1, b2, sigma_p, sigma_vt, lambda.
    pub params: Vec<Param>,
    /// Grid points per parameter (odd numbers put one at the best fit). Default 11.
    pub points: usize,
    /// The grid spans best / span … best × span, log-spaced. Default 8.
    pub span: f64,
    /// Nelder–Mead iterations at most per grid point. Default 30.
    pub max_iterations: u64,
    /// The calibration whose fit is profiled (its fitted parameters are re-optimised at
    /// every grid point; its seeds are used).
    pub calibration: CalibrationOptions,
}

impl Default for ProfileOptions {
    fn default() -> Self {
        Self {
            params: vec![
                Param::A1,
                Param::B1,
                Param::B2,
                Param::SigmaP,
                Param::SigmaVt,
                Param::Lambda,
            ],
            points: 11,
            span: 8.0,
            max_iterations: 30,
            calibration: CalibrationOptions::default(),
        }
    }
}

/// One grid point of a profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProfilePoint {
    /// The profiled parameter.
    pub parameter: String,
    /// Its value at this point.
    pub value: f64,
    /// χ² against the human table, minimised over the other fitted parameters.
    pub chi2: f64,
    /// χ² − the smallest χ² of the fit and of every profile.
    pub delta_chi2: f64,
    /// The other fitted parameters at the minimum, `name=value; …`.
    pub others: String,
    /// Robot drift at 5 cm at this point (mean over the seeds), cm.
    pub drift_5cm: f64,
    /// Robot drift at 10 cm, cm.
    pub drift_10cm: f64,
}

/// The intervals one profile gives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProfileInterval {
    /// The profiled parameter.
    pub parameter: String,
    /// Its value at the profile's minimum.
    pub best: f64,
    /// Lower and upper ends of Δχ² ≤ 1 (log-linear interpolation between grid points);
    /// NaN where the profile stays below 1 to the grid's edge (the interval is open there).
    pub lo_1: f64,
    /// See `lo_1`.
    pub hi_1: f64,
    /// Lower end of Δχ² ≤ 4 (NaN: open to the grid's edge).
    pub lo_4: f64,
    /// Upper end of Δχ² ≤ 4 (NaN: open).
    pub hi_4: f64,
    /// The smallest and largest predicted drift at 5 cm over the grid points with
    /// Δχ² ≤ 4, cm.
    pub drift_5cm_lo_4: f64,
    /// See `drift_5cm_lo_4`.
    pub drift_5cm_hi_4: f64,
    /// The same at 10 cm.
    pub drift_10cm_lo_4: f64,
    /// See `drift_10cm_lo_4`.
    pub drift_10cm_hi_4: f64,
}

/// Every profile of a calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Profiles {
    /// The calibration that was profiled.
    pub fit: Calibration,
    /// The smallest χ² found (the fit's or a profile point's).
    pub chi2_min: f64,
    /// Every grid point, parameter by parameter, in increasing value.
    pub points: Vec<ProfilePoint>,
    /// One per profiled parameter.
    pub intervals: Vec<ProfileInterval>,
    /// Loss evaluations used by the profiles (besides the fit's).
    pub evaluations: usize,
}

pub(crate) struct Inner<'a> {
    pub(crate) lab: &'a Lab,
    pub(crate) worlds: &'a CalibrationWorlds,
    pub(crate) base: EstimatorConfig,
    pub(crate) free: Vec<Param>,
    pub(crate) human: &'a [HumanDrift],
    pub(crate) cancel: &'a Cancel,
}

impl Inner<'_> {
    pub(crate) fn config_at(&self, log_values: &[f64]) -> EstimatorConfig {
        config_at(&self.base, &self.free, log_values)
    }

    fn chi2_of(&self, c: &EstimatorConfig) -> Result<f64, ExperimentError> {
        self.cancel.check()?;
        loss_of(self.lab, self.worlds, c, self.human)
    }
}

fn bad(key: &str, value: String, reason: &str) -> ExperimentError {
    ExperimentError::Config {
        key: format!("profile.{key}"),
        value,
        reason: reason.to_owned(),
    }
}

impl ProfileOptions {
    /// Checks the options.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `profile.<key>`.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        if self.params.is_empty() {
            return Err(bad(
                "params",
                "[]".to_owned(),
                "name at least one parameter",
            ));
        }
        if !(2..=201).contains(&self.points) {
            return Err(bad(
                "points",
                self.points.to_string(),
                "must be between 2 and 201",
            ));
        }
        if !(self.span.is_finite() && self.span > 1.0) {
            return Err(bad(
                "span",
                self.span.to_string(),
                "must be a finite factor > 1",
            ));
        }
        Ok(())
    }
}

/// Fits the calibration of `options.calibration`, then profiles each parameter of
/// `options.params` (module documentation). `progress` is called once per grid point;
/// `cancel` stops the work between loss evaluations.
///
/// # Errors
/// [`ExperimentError::Config`] for invalid options (naming `profile.<key>` or
/// `calibration.<key>`); errors of the calibration and of the trials;
/// [`ExperimentError::Cancelled`].
pub fn profile(
    lab: &Lab,
    human: &[HumanDrift],
    options: &ProfileOptions,
    progress: &(dyn Fn() + Sync),
    cancel: &Cancel,
) -> Result<Profiles, ExperimentError> {
    options.validate()?;
    let fit = calibrate_with(lab, human, &options.calibration, cancel)?;
    cancel.check()?;
    let mut best = lab.config().estimator.clone();
    for (name, value) in &fit.params {
        if let Some(p) = Param::from_name(name) {
            p.set(&mut best, *value);
        }
    }
    let c = &options.calibration;
    let worlds = CalibrationWorlds::new_with(lab, c.seeds, c.first_seed, cancel)?;
    let predicted = predicted_points();
    let mut points = Vec::new();
    let mut evaluations = 0;
    for &param in &options.params {
        let centre = param.get(&best);
        if !(centre.is_finite() && centre > 0.0) {
            return Err(bad(
                "params",
                param.name().to_owned(),
                &format!("its value {centre} is not positive: a log-spaced grid needs one"),
            ));
        }
        let free: Vec<Param> = c.params.iter().copied().filter(|&p| p != param).collect();
        let n = options.points;
        let values: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / (n - 1) as f64 * 2.0 - 1.0;
                centre * options.span.powf(t)
            })
            .collect();
        // Continuation from the centre outwards: each point starts at its inner neighbour's
        // optimum.
        let mid = values
            .iter()
            .enumerate()
            .min_by(|a, b| {
                (a.1.ln() - centre.ln())
                    .abs()
                    .total_cmp(&(b.1.ln() - centre.ln()).abs())
            })
            .map_or(0, |(i, _)| i);
        let order: Vec<usize> = std::iter::once(mid)
            .chain((mid + 1..n).chain((0..mid).rev()))
            .collect();
        let start: Vec<f64> = free.iter().map(|p| p.get(&best).max(1e-12).ln()).collect();
        let mut optimum: Vec<Option<Vec<f64>>> = vec![None; n];
        let mut found: Vec<Option<ProfilePoint>> = vec![None; n];
        for i in order {
            let inner_start = if i == mid {
                start.clone()
            } else {
                let neighbour = if i > mid { i - 1 } else { i + 1 };
                optimum[neighbour].clone().unwrap_or_else(|| start.clone())
            };
            let mut base = best.clone();
            param.set(&mut base, values[i]);
            let inner = Inner {
                lab,
                worlds: &worlds,
                base,
                free: free.clone(),
                human,
                cancel,
            };
            let (x, at) = minimise(
                &inner,
                inner_start,
                options.max_iterations,
                &mut evaluations,
            )?;
            let config = inner.config_at(&at);
            let drift = evaluate(lab, &worlds, &config, &predicted)?;
            found[i] = Some(ProfilePoint {
                parameter: param.name().to_owned(),
                value: values[i],
                chi2: x,
                delta_chi2: f64::NAN,
                others: free
                    .iter()
                    .zip(&at)
                    .map(|(p, v)| format!("{}={:.6}", p.name(), v.exp()))
                    .collect::<Vec<_>>()
                    .join("; "),
                drift_5cm: drift[0].robot_mean_cm,
                drift_10cm: drift[1].robot_mean_cm,
            });
            optimum[i] = Some(at);
            progress();
        }
        points.extend(found.into_iter().flatten());
    }
    let chi2_min = points.iter().map(|p| p.chi2).fold(fit.chi2, f64::min);
    for p in &mut points {
        p.delta_chi2 = p.chi2 - chi2_min;
    }
    let intervals = options
        .params
        .iter()
        .map(|param| {
            let curve: Vec<&ProfilePoint> = points
                .iter()
                .filter(|p| p.parameter == param.name())
                .collect();
            interval(param.name(), &curve)
        })
        .collect();
    Ok(Profiles {
        fit,
        chi2_min,
        points,
        intervals,
        evaluations,
    })
}

/// The points of [`PREDICTED_DISTANCES_CM`] as [`HumanDrift`] rows for [`evaluate`]; only
/// the robot's side of them is read.
pub(crate) fn predicted_points() -> Vec<HumanDrift> {
    PREDICTED_DISTANCES_CM
        .iter()
        .map(|&d| HumanDrift {
            distance_cm: d,
            mean_mm: 0.0,
            std_mm: 1.0,
            df: 1,
            t: f64::NAN,
            p: f64::NAN,
        })
        .collect()
}

/// Nelder–Mead in log space from `start` (a simplex of ±0.5 per parameter); with nothing
/// free, the loss at the fixed point.
pub(crate) fn minimise(
    inner: &Inner<'_>,
    start: Vec<f64>,
    max_iterations: u64,
    evaluations: &mut usize,
) -> Result<(f64, Vec<f64>), ExperimentError> {
    if start.is_empty() {
        *evaluations += 1;
        return Ok((inner.chi2_of(&inner.config_at(&start))?, start));
    }
    let solver = NelderMead::new(log_simplex(&start))
        .with_sd_tolerance(1e-3)
        .map_err(|e| bad("optimiser", String::new(), &e.to_string()))?;
    let wrapped = SafeLoss::new(|p: &[f64]| inner.chi2_of(&inner.config_at(p)));
    let result = Executor::new(&wrapped, solver)
        .configure(|s| s.max_iters(max_iterations))
        .run();
    *evaluations += wrapped.count.get();
    inner.cancel.check()?;
    let result = wrapped.outcome(result, |e| bad("optimiser", String::new(), &e))?;
    let at = result.state().get_best_param().cloned().unwrap_or(start);
    let x = result.state().get_best_cost();
    Ok((x, at))
}

/// The Δχ² ≤ 1 and ≤ 4 intervals of one profile (points in increasing value).
fn interval(name: &str, curve: &[&ProfilePoint]) -> ProfileInterval {
    let nan = f64::NAN;
    let Some(arg) = curve
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.delta_chi2.total_cmp(&b.1.delta_chi2))
        .map(|(i, _)| i)
    else {
        return ProfileInterval {
            parameter: name.to_owned(),
            best: nan,
            lo_1: nan,
            hi_1: nan,
            lo_4: nan,
            hi_4: nan,
            drift_5cm_lo_4: nan,
            drift_5cm_hi_4: nan,
            drift_10cm_lo_4: nan,
            drift_10cm_hi_4: nan,
        };
    };
    let crossing = |level: f64, step: isize| -> f64 {
        let mut i = arg as isize;
        loop {
            let j = i + step;
            if j < 0 || j as usize >= curve.len() {
                return nan;
            }
            let (a, b) = (curve[i as usize], curve[j as usize]);
            if b.delta_chi2 > level {
                // Log-linear interpolation between a (≤ level) and b (> level).
                let t = (level - a.delta_chi2) / (b.delta_chi2 - a.delta_chi2);
                let t = if t.is_finite() {
                    t.clamp(0.0, 1.0)
                } else {
                    0.0
                };
                return (a.value.ln() + t * (b.value.ln() - a.value.ln())).exp();
            }
            i = j;
        }
    };
    let inside: Vec<&&ProfilePoint> = curve.iter().filter(|p| p.delta_chi2 <= 4.0).collect();
    let range = |f: fn(&ProfilePoint) -> f64| -> (f64, f64) {
        inside
            .iter()
            .map(|p| f(p))
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    };
    let (d5_lo, d5_hi) = range(|p| p.drift_5cm);
    let (d10_lo, d10_hi) = range(|p| p.drift_10cm);
    ProfileInterval {
        parameter: name.to_owned(),
        best: curve[arg].value,
        lo_1: crossing(1.0, -1),
        hi_1: crossing(1.0, 1),
        lo_4: crossing(4.0, -1),
        hi_4: crossing(4.0, 1),
        drift_5cm_lo_4: d5_lo,
        drift_5cm_hi_4: d5_hi,
        drift_10cm_lo_4: d10_lo,
        drift_10cm_hi_4: d10_hi,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(value: f64, delta: f64) -> ProfilePoint {
        ProfilePoint {
            parameter: "b1".to_owned(),
            value,
            chi2: delta,
            delta_chi2: delta,
            others: String::new(),
            drift_5cm: value,
            drift_10cm: -value,
        }
    }

    #[test]
    fn intervals_interpolate_in_log_space_and_stay_open_at_the_edge() {
        // Δχ² = (ln v)² on v = e^-2 … e^2: the Δχ² ≤ 1 interval is exactly [e^-1, e^1]
        // when grid points fall on it; Δχ² ≤ 4 reaches the edges (e^±2) and is closed
        // there only because the edge points equal 4.
        let pts: Vec<ProfilePoint> = (-4..=4)
            .map(|k| {
                let l = f64::from(k) / 2.0;
                point(l.exp(), l * l)
            })
            .collect();
        let refs: Vec<&ProfilePoint> = pts.iter().collect();
        let iv = interval("b1", &refs);
        assert_eq!(iv.best, 1.0);
        assert!((iv.lo_1 - (-1.0f64).exp()).abs() < 1e-12, "{}", iv.lo_1);
        assert!((iv.hi_1 - 1.0f64.exp()).abs() < 1e-12, "{}", iv.hi_1);
        assert!(iv.lo_4.is_nan() && iv.hi_4.is_nan(), "open: {iv:?}");
        // Open at one end only: Δχ² reaches 1 at the last point without exceeding it.
        let curve: Vec<ProfilePoint> = vec![
            point(0.5, 3.0),
            point(1.0, 0.0),
            point(0.5f64.exp(), 0.25),
            point(1.0f64.exp(), 1.0),
        ];
        let refs: Vec<&ProfilePoint> = curve.iter().collect();
        let iv = interval("b1", &refs);
        assert!(iv.hi_1.is_nan());
        // Δχ² 0 at 1 and 3 at 0.5: level 1 at exp(ln 0.5 / 3).
        assert!(
            (iv.lo_1 - (0.5f64.ln() / 3.0).exp()).abs() < 1e-12,
            "{}",
            iv.lo_1
        );
        // The predictions over Δχ² ≤ 4: every point here.
        assert_eq!((iv.drift_5cm_lo_4, iv.drift_5cm_hi_4), (0.5, 1.0f64.exp()));
        assert_eq!(iv.drift_10cm_lo_4, -(1.0f64.exp()));
    }
}
