//! Learning the visual forward model g_v from simulated data (SPEC.md §2, §3; the paper's
//! "Robot experiment details": "random trajectories in the joint space that resembled
//! horizontal displacements of the arm", 46 samples of noisy joint angles and the
//! colour-segmented end-effector location, GP regression).
//!
//! A trajectory moves the estimated joints around the arm's default pose as a sum of a few
//! random sinusoids along directions of joint space that move the hand horizontally: at the
//! default pose, the directions orthogonal to the gradient of the hand's height (for the
//! UR5's pan, lift and elbow: the pan joint and a lift–elbow combination that reaches in
//! and out), plus a small motion along the height gradient itself so the model is not blind
//! to it. Samples are taken at evenly spaced times; a sample whose hand is not in the image
//! is skipped (the next time is taken), so the hand stays in view. Each sample records the
//! measured joint angles (true + N(0, σ_q²)) and the camera's observation of the hand (true
//! projection + N(0, σ_px²) pixel noise), in normalised image units. The GP is the paper's:
//! [`GaussianProcess::fit_paper`] (l = exp(0.1) rad per joint and σ_n = exp(0.02)/640 held,
//! σ_f² by maximum marginal likelihood, training mean).

use nalgebra::DVector;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rhi_core::faer::Mat;
use rhi_core::gp::{GaussianProcess, HyperFit};

use crate::SimError;
use crate::camera::Camera;
use crate::cancel::Cancel;
use crate::robot::Arm;

/// The random smooth trajectories. Every field says its default.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrajectoryConfig {
    /// Sinusoids summed per direction of motion. Default 3.
    pub components: usize,
    /// Peak excursion along each horizontal direction (unit vectors of joint space), rad.
    /// Default 0.3 (for the pan joint: ±24 cm of the hand at the default reach).
    pub horizontal_amplitude_rad: f64,
    /// Peak excursion along the direction that changes the hand's height, rad. Default 0.03.
    pub vertical_amplitude_rad: f64,
    /// Frequency range of the sinusoids, Hz. Default [0.1, 0.5]: the 46 samples at 0.5 s
    /// then span 2.3–11.5 periods of every component, so one trajectory covers the range the
    /// distribution of trajectories covers (with [0.02, 0.2] Hz the slowest components
    /// are seen over less than a period and the held-out error of 46 samples reaches 4 px).
    pub frequency_hz: [f64; 2],
    /// Time between two samples, s. Default 0.5.
    pub sample_interval_s: f64,
}

impl Default for TrajectoryConfig {
    fn default() -> Self {
        Self {
            components: 3,
            horizontal_amplitude_rad: 0.3,
            vertical_amplitude_rad: 0.03,
            frequency_hz: [0.1, 0.5],
            sample_interval_s: 0.5,
        }
    }
}

/// How g_v is learned. Every field says its default.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LearnConfig {
    /// Number of training samples N. Default 46 (the paper). At most
    /// [`rhi_core::limits::MAX_GP_TRAINING_POINTS`] (23 170: g_v's N×N matrix ≤ 4 GiB).
    pub samples: usize,
    /// Joint-angle measurement noise σ_q, rad. Default 0.005 (SPEC.md §4).
    pub joint_noise_sd_rad: f64,
    /// Pixel noise of the seen hand σ_px, px. Default 1 (SPEC.md §4).
    pub pixel_noise_sd_px: f64,
    /// The trajectory.
    pub trajectory: TrajectoryConfig,
    /// Seed of the trajectory and the noise. Default 0.
    pub seed: u64,
}

impl Default for LearnConfig {
    fn default() -> Self {
        Self {
            samples: 46,
            joint_noise_sd_rad: 0.005,
            pixel_noise_sd_px: 1.0,
            trajectory: TrajectoryConfig::default(),
            seed: 0,
        }
    }
}

fn config_error(key: &str, value: impl std::fmt::Debug, reason: &str) -> SimError {
    SimError::Config {
        key: key.to_owned(),
        value: format!("{value:?}"),
        reason: reason.to_owned(),
    }
}

impl LearnConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.samples < 2 {
            return Err(config_error(
                "learn.samples",
                self.samples,
                "need at least 2",
            ));
        }
        // g_v is a GP on the samples: past its limit the N×N matrix would not fit.
        if let Err(e) = rhi_core::limits::check_gp_training_points(self.samples) {
            return Err(config_error(
                "learn.samples",
                self.samples,
                &format!("g_v's training set is too large: {e}"),
            ));
        }
        for (key, v) in [
            ("learn.joint_noise_sd_rad", self.joint_noise_sd_rad),
            ("learn.pixel_noise_sd_px", self.pixel_noise_sd_px),
            (
                "learn.trajectory.horizontal_amplitude_rad",
                self.trajectory.horizontal_amplitude_rad,
            ),
            (
                "learn.trajectory.vertical_amplitude_rad",
                self.trajectory.vertical_amplitude_rad,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(config_error(key, v, "must be finite and ≥ 0"));
            }
        }
        let t = &self.trajectory;
        if t.components == 0 {
            return Err(config_error(
                "learn.trajectory.components",
                0,
                "need at least 1",
            ));
        }
        let [lo, hi] = t.frequency_hz;
        if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo <= hi) {
            return Err(config_error(
                "learn.trajectory.frequency_hz",
                t.frequency_hz,
                "need 0 < min ≤ max",
            ));
        }
        if !(t.sample_interval_s.is_finite() && t.sample_interval_s > 0.0) {
            return Err(config_error(
                "learn.trajectory.sample_interval_s",
                t.sample_interval_s,
                "must be finite and > 0",
            ));
        }
        Ok(())
    }
}

/// One random smooth trajectory of the estimated joints, x(t) = x₀ + Σ_d e_d·s_d(t) with
/// s_d(t) = A_d/C · Σ_c w_c·sin(2π f_c t + φ_c), w_c ∈ [0.5, 1], so |s_d| ≤ A_d.
#[derive(Debug, Clone)]
pub struct Trajectory {
    home_x: Vec<f64>,
    directions: Vec<Vec<f64>>,
    /// Per direction: (amplitude·weight, frequency, phase) of each component.
    components: Vec<Vec<(f64, f64, f64)>>,
    limits: Vec<Option<[f64; 2]>>,
}

impl Trajectory {
    /// A random trajectory around `arm`'s default pose, drawn from `rng`.
    pub fn random<R: rand::Rng + ?Sized>(
        arm: &Arm,
        config: &TrajectoryConfig,
        rng: &mut R,
    ) -> Result<Self, SimError> {
        let home_x = arm.home_x();
        let n = home_x.len();
        let (_, jac) = arm.end_effector_jacobian(&home_x)?;
        // Gradient of the hand's height (world z) with respect to the estimated joints.
        let grad: DVector<f64> = jac.row(2).transpose();
        let vertical = if grad.norm() > 1e-9 {
            Some(grad.normalize())
        } else {
            None
        };
        // Gram–Schmidt on the joint axes against the height gradient: n − 1 horizontal
        // directions (all n when the height does not depend on the joints), then the
        // vertical one.
        let mut basis: Vec<DVector<f64>> = Vec::with_capacity(n);
        basis.extend(vertical.iter().cloned());
        for k in 0..n {
            let mut v = DVector::zeros(n);
            v[k] = 1.0;
            for b in &basis {
                let d = b.dot(&v);
                v -= b * d;
            }
            if v.norm() > 1e-6 && basis.len() < n {
                basis.push(v.normalize());
            }
        }
        let mut directions_with_amplitude: Vec<(DVector<f64>, f64)> = Vec::with_capacity(n);
        let skip = usize::from(vertical.is_some());
        for b in &basis[skip..] {
            directions_with_amplitude.push((b.clone(), config.horizontal_amplitude_rad));
        }
        if let Some(v) = vertical {
            directions_with_amplitude.push((v, config.vertical_amplitude_rad));
        }
        let [f_lo, f_hi] = config.frequency_hz;
        let c = config.components as f64;
        let mut directions = Vec::with_capacity(n);
        let mut components = Vec::with_capacity(n);
        for (dir, amplitude) in directions_with_amplitude {
            directions.push(dir.iter().copied().collect());
            components.push(
                (0..config.components)
                    .map(|_| {
                        let w: f64 = rng.random_range(0.5..=1.0);
                        let f = if f_hi > f_lo {
                            rng.random_range(f_lo..f_hi)
                        } else {
                            f_lo
                        };
                        let phase: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                        (amplitude * w / c, f, phase)
                    })
                    .collect(),
            );
        }
        let limits = arm
            .estimated_indices()
            .iter()
            .map(|&k| arm.robot().chain_joints().nth(k).and_then(|j| j.limits))
            .collect();
        Ok(Self {
            home_x,
            directions,
            components,
            limits,
        })
    }

    /// The estimated joints at time `t_s`, clamped to the joint limits, rad.
    pub fn at(&self, t_s: f64) -> Vec<f64> {
        let mut x = self.home_x.clone();
        for (dir, comps) in self.directions.iter().zip(&self.components) {
            let s: f64 = comps
                .iter()
                .map(|&(a, f, phase)| a * (std::f64::consts::TAU * f * t_s + phase).sin())
                .sum();
            for (xi, di) in x.iter_mut().zip(dir) {
                *xi += di * s;
            }
        }
        for (xi, limit) in x.iter_mut().zip(&self.limits) {
            if let Some([lo, hi]) = limit {
                *xi = xi.clamp(*lo, *hi);
            }
        }
        x
    }
}

/// The training data of g_v.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainingSet {
    /// True estimated-joint angles of each sample, rad (N × n).
    pub x_true: Vec<Vec<f64>>,
    /// Measured (noisy) angles, rad: the GP's inputs.
    pub x_measured: Vec<Vec<f64>>,
    /// True projection of the hand, normalised image units.
    pub y_true: Vec<[f64; 2]>,
    /// Observed (noisy) projection of the hand, normalised image units: the GP's targets.
    pub y_observed: Vec<[f64; 2]>,
    /// Trajectory time of each sample, s.
    pub time_s: Vec<f64>,
}

/// The learned g_v with its data.
#[derive(Debug, Clone)]
pub struct LearnedGv {
    /// The Gaussian process from estimated joints (rad) to normalised image units, shared
    /// (every trial's estimator holds the same one).
    pub gp: std::sync::Arc<GaussianProcess>,
    /// The report of the σ_f² fit.
    pub fit: HyperFit,
    /// What it was trained on.
    pub data: TrainingSet,
}

/// Samples `config.samples` configurations along one random trajectory (a trajectory per
/// seed; the noise comes from the same seeded stream, after the trajectory).
pub fn sample_training_set(
    arm: &Arm,
    camera: &Camera,
    config: &LearnConfig,
) -> Result<TrainingSet, SimError> {
    config.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let trajectory = Trajectory::random(arm, &config.trajectory, &mut rng)?;
    let mut noise = ChaCha8Rng::seed_from_u64(config.seed);
    noise.set_stream(1);
    let n = config.samples;
    let mut set = TrainingSet {
        x_true: Vec::with_capacity(n),
        x_measured: Vec::with_capacity(n),
        y_true: Vec::with_capacity(n),
        y_observed: Vec::with_capacity(n),
        time_s: Vec::with_capacity(n),
    };
    // A trajectory with the hand mostly out of view would loop for ever: give up after
    // 100 N sample times.
    let max_tries = 100 * n;
    let mut i = 0;
    while set.time_s.len() < n {
        if i >= max_tries {
            return Err(config_error(
                "learn.trajectory",
                &config.trajectory,
                "the hand left the image at too many sample times",
            ));
        }
        let t = i as f64 * config.trajectory.sample_interval_s;
        i += 1;
        let x = trajectory.at(t);
        let hand = arm.end_effector_x(&x)?;
        let projection = camera.project(&hand);
        if !projection.visible.is_visible() {
            continue;
        }
        let Some(observed) = camera.observe(&hand, config.pixel_noise_sd_px, &mut noise) else {
            continue;
        };
        let measured: Vec<f64> = x
            .iter()
            .map(|&xi| {
                let e: f64 = StandardNormal.sample(&mut noise);
                xi + config.joint_noise_sd_rad * e
            })
            .collect();
        set.x_true.push(x);
        set.x_measured.push(measured);
        set.y_true.push(projection.normalised);
        set.y_observed.push(camera.pixel_to_normalised(observed));
        set.time_s.push(t);
    }
    Ok(set)
}

/// Learns g_v: samples the training set and fits the paper's GP to it.
pub fn learn_gv(arm: &Arm, camera: &Camera, config: &LearnConfig) -> Result<LearnedGv, SimError> {
    learn_gv_with(arm, camera, config, &Cancel::never())
}

/// [`learn_gv`] that stops once `cancel` is set (polled between sampled configurations
/// and before every evaluation of the GP's marginal likelihood).
///
/// # Errors
/// [`SimError::Cancelled`]; otherwise as [`learn_gv`].
pub fn learn_gv_with(
    arm: &Arm,
    camera: &Camera,
    config: &LearnConfig,
    cancel: &Cancel,
) -> Result<LearnedGv, SimError> {
    let data = sample_training_set(arm, camera, config)?;
    cancel.check()?;
    let gp_fit = fit_gp_with(&data, cancel)?;
    Ok(LearnedGv {
        gp: std::sync::Arc::new(gp_fit.0),
        fit: gp_fit.1,
        data,
    })
}

/// Fits the paper's GP ([`GaussianProcess::fit_paper`]) to measured joints → observed hand.
pub fn fit_gp(data: &TrainingSet) -> Result<(GaussianProcess, HyperFit), SimError> {
    fit_gp_with(data, &Cancel::never())
}

/// [`fit_gp`] that stops once `cancel` is set (before every evaluation of the marginal
/// likelihood: one factorisation of the N×N covariance).
///
/// # Errors
/// [`SimError::Cancelled`]; otherwise as [`fit_gp`].
pub fn fit_gp_with(
    data: &TrainingSet,
    cancel: &Cancel,
) -> Result<(GaussianProcess, HyperFit), SimError> {
    let n = data.x_measured.len();
    let d = data.x_measured.first().map_or(0, Vec::len);
    let x = Mat::from_fn(n, d, |i, j| data.x_measured[i][j]);
    let y = Mat::from_fn(n, 2, |i, j| data.y_observed[i][j]);
    match GaussianProcess::fit_paper_until(x.as_ref(), y.as_ref(), &|| cancel.is_cancelled()) {
        Ok(fit) => Ok(fit),
        Err(rhi_core::CoreError::Cancelled) => Err(SimError::Cancelled),
        Err(e) => Err(e.into()),
    }
}
