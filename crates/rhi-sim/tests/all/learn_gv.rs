//! Learning g_v in the simulated world: the GP trained on 46 noisy samples of one random
//! horizontal trajectory predicts the camera projection of the forward kinematics (the
//! independent truth: kinematics + pinhole, no GP) within 2 px RMS on held-out
//! configurations from other trajectories of the same distribution.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rhi_sim::camera::Camera;
use rhi_sim::learn::{LearnConfig, Trajectory, learn_gv, sample_training_set};
use rhi_sim::robot::{Arm, ArmConfig};
use rhi_sim::world::default_camera;

fn setup() -> (Arm, Camera) {
    (
        Arm::ur5(ArmConfig::default()).unwrap(),
        Camera::new(default_camera()).unwrap(),
    )
}

/// Held-out configurations: 10 other trajectories, 20 random times each, hand in view.
fn held_out(arm: &Arm, camera: &Camera, config: &LearnConfig) -> Vec<(Vec<f64>, [f64; 2])> {
    use rand::RngExt;
    let mut out = Vec::new();
    for seed in 1000..1010u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let trajectory = Trajectory::random(arm, &config.trajectory, &mut rng).unwrap();
        let span = config.samples as f64 * config.trajectory.sample_interval_s;
        for _ in 0..20 {
            let t: f64 = rng.random_range(0.0..span);
            let x = trajectory.at(t);
            let p = camera.project(&arm.end_effector_x(&x).unwrap());
            if p.visible.is_visible() {
                out.push((x, p.pixel_uv));
            }
        }
    }
    out
}

/// RMS of the Euclidean pixel error and the largest error, px.
fn errors(config: &LearnConfig) -> (f64, f64, f64) {
    let (arm, camera) = setup();
    let learned = learn_gv(&arm, &camera, config).unwrap();
    let test = held_out(&arm, &camera, config);
    assert!(test.len() > 150);
    let mut sq = 0.0;
    let mut max: f64 = 0.0;
    let mut mean = [0.0; 2];
    for (x, truth) in &test {
        learned.gp.predict(x, &mut mean).unwrap();
        let px = [mean[0] * 640.0, mean[1] * 640.0];
        let e = (px[0] - truth[0]).hypot(px[1] - truth[1]);
        sq += e * e;
        max = max.max(e);
    }
    let rms = (sq / test.len() as f64).sqrt();
    (
        rms,
        max,
        learned.gp.hyperparameters().signal_variance.sqrt() * 640.0,
    )
}

#[test]
fn gp_from_46_samples_predicts_projection_within_2_px_rms() {
    for seed in 0..5 {
        let config = LearnConfig {
            seed,
            ..Default::default()
        };
        let (rms, max, sigma_f_px) = errors(&config);
        eprintln!(
            "N = 46, seed {seed}: held-out RMS {rms:.3} px, max {max:.3} px, σ_f = {sigma_f_px:.1} px"
        );
        assert!(rms < 2.0, "seed {seed}: RMS {rms} px");
    }
}

#[test]
fn training_set_follows_the_configured_noise_and_moves_horizontally() {
    let (arm, camera) = setup();
    let config = LearnConfig {
        samples: 400,
        ..Default::default()
    };
    let set = sample_training_set(&arm, &camera, &config).unwrap();
    assert_eq!(set.x_measured.len(), 400);
    // Joint noise: N(0, 0.005²) per joint (sample SD within 10 %).
    let e: Vec<f64> = set
        .x_measured
        .iter()
        .zip(&set.x_true)
        .flat_map(|(m, t)| m.iter().zip(t).map(|(a, b)| a - b).collect::<Vec<_>>())
        .collect();
    let sd = (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt();
    assert!((sd - 0.005).abs() < 0.0005, "joint noise sd {sd}");
    // Pixel noise: N(0, 1 px²) per coordinate.
    let p: Vec<f64> = set
        .y_observed
        .iter()
        .zip(&set.y_true)
        .flat_map(|(o, t)| [(o[0] - t[0]) * 640.0, (o[1] - t[1]) * 640.0])
        .collect();
    let sd = (p.iter().map(|v| v * v).sum::<f64>() / p.len() as f64).sqrt();
    assert!((sd - 1.0).abs() < 0.1, "pixel noise sd {sd}");
    // Horizontal: the hand's height varies far less than its horizontal position.
    let hands: Vec<_> = set
        .x_true
        .iter()
        .map(|x| arm.end_effector_x(x).unwrap())
        .collect();
    let spread = |f: &dyn Fn(&nalgebra::Point3<f64>) -> f64| {
        let v: Vec<f64> = hands.iter().map(f).collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|a| (a - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
    };
    let (sx, sy, sz) = (spread(&|p| p.x), spread(&|p| p.y), spread(&|p| p.z));
    eprintln!("hand spread: x {sx:.3} m, y {sy:.3} m, z {sz:.3} m");
    assert!(
        sz < 0.2 * sx.hypot(sy),
        "z spread {sz} vs horizontal {}",
        sx.hypot(sy)
    );
    // Same seed, same data.
    assert_eq!(set, sample_training_set(&arm, &camera, &config).unwrap());
}
