//! The head camera against hand computations and finite differences.

use nalgebra::{Isometry3, Matrix2x3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rhi_sim::SimError;
use rhi_sim::camera::{
    Camera, CameraConfig, CameraPose, DEFAULT_POSITION_M, DEFAULT_TARGET_M, Visibility,
};

/// Camera 1 m above the world origin looking straight down (−z), image up = world +y,
/// fx = 500, fy = 400 (distinct on purpose), principal point (320, 240).
///
/// By hand: forward f = (0,0,−1); right = f × up = (0,0,−1)×(0,1,0) = (1,0,0);
/// down = f × right = (0,0,−1)×(1,0,0) = (0,−1,0). So p_c = (x, −y, 1 − z).
fn looking_down() -> Camera {
    Camera::new(CameraConfig {
        fx_px: 500.0,
        fy_px: 400.0,
        pose: CameraPose::LookAt {
            position_m: [0.0, 0.0, 1.0],
            target_m: [0.0, 0.0, 0.0],
            up: [0.0, 1.0, 0.0],
        },
        ..Default::default()
    })
    .unwrap()
}

#[test]
fn projection_of_a_point_below_a_downward_camera_matches_the_hand_computation() {
    let camera = looking_down();
    // p = (0.1, 0.2, 0): p_c = (0.1, −0.2, 1).
    // u = 500·0.1/1 + 320 = 370, v = 400·(−0.2)/1 + 240 = 160.
    let pr = camera.project(&Point3::new(0.1, 0.2, 0.0));
    assert!((pr.pixel_uv[0] - 370.0).abs() < 1e-9, "{pr:?}");
    assert!((pr.pixel_uv[1] - 160.0).abs() < 1e-9, "{pr:?}");
    assert!((pr.depth_m - 1.0).abs() < 1e-12);
    assert_eq!(pr.visible, Visibility::Visible);
    // Normalised = px / 640 (SPEC.md §1): 370/640 = 0.578125, 160/640 = 0.25.
    assert!((pr.normalised[0] - 0.578125).abs() < 1e-12);
    assert!((pr.normalised[1] - 0.25).abs() < 1e-12);

    // p = (−0.2, −0.1, 0.5): p_c = (−0.2, 0.1, 0.5).
    // u = 500·(−0.2)/0.5 + 320 = 120, v = 400·0.1/0.5 + 240 = 320.
    let pr = camera.project(&Point3::new(-0.2, -0.1, 0.5));
    assert!((pr.pixel_uv[0] - 120.0).abs() < 1e-9, "{pr:?}");
    assert!((pr.pixel_uv[1] - 320.0).abs() < 1e-9, "{pr:?}");
    assert!((pr.depth_m - 0.5).abs() < 1e-12);
}

#[test]
fn projection_from_a_horizontal_camera_matches_the_hand_computation() {
    // Camera at (−2, 0, 0) looking along +x with up +z: right = (1,0,0)×(0,0,1) = (0,−1,0),
    // down = (1,0,0)×(0,−1,0) = (0,0,−1). p = (1, 0.3, −0.15): p − c = (3, 0.3, −0.15),
    // p_c = (−0.3, 0.15, 3). u = 500·(−0.3)/3 + 320 = 270, v = 400·0.15/3 + 240 = 260.
    let camera = Camera::new(CameraConfig {
        fx_px: 500.0,
        fy_px: 400.0,
        pose: CameraPose::LookAt {
            position_m: [-2.0, 0.0, 0.0],
            target_m: [5.0, 0.0, 0.0],
            up: [0.0, 0.0, 2.0],
        },
        ..Default::default()
    })
    .unwrap();
    let pr = camera.project(&Point3::new(1.0, 0.3, -0.15));
    assert!((pr.pixel_uv[0] - 270.0).abs() < 1e-9, "{pr:?}");
    assert!((pr.pixel_uv[1] - 260.0).abs() < 1e-9, "{pr:?}");
    assert!((pr.depth_m - 3.0).abs() < 1e-12);
}

#[test]
fn an_explicit_world_from_camera_pose_equals_the_look_at_pose() {
    // The downward camera's rotation has columns (1,0,0), (0,−1,0), (0,0,−1): a half turn
    // about world x, quaternion (x, y, z, w) = (1, 0, 0, 0).
    let explicit = Camera::new(CameraConfig {
        fx_px: 500.0,
        fy_px: 400.0,
        pose: CameraPose::WorldFromCamera {
            translation_m: [0.0, 0.0, 1.0],
            rotation_xyzw: [2.0, 0.0, 0.0, 0.0], // normalised on use
        },
        ..Default::default()
    })
    .unwrap();
    let pr = explicit.project(&Point3::new(0.1, 0.2, 0.0));
    assert!((pr.pixel_uv[0] - 370.0).abs() < 1e-9, "{pr:?}");
    assert!((pr.pixel_uv[1] - 160.0).abs() < 1e-9, "{pr:?}");

    // from_isometry round-trips through the config.
    let iso = Isometry3::from_parts(
        Translation3::new(0.3, -0.2, 1.1),
        UnitQuaternion::from_euler_angles(0.4, -2.0, 0.7),
    );
    let camera = Camera::new(CameraConfig {
        pose: CameraPose::from_isometry(&iso),
        ..Default::default()
    })
    .unwrap();
    let p = Point3::new(0.2, -0.5, 0.1);
    assert!((camera.camera_from_world() * p - iso.inverse() * p).norm() < 1e-12);
}

#[test]
fn the_default_camera_sits_above_and_behind_the_base_and_looks_at_its_target() {
    let config = CameraConfig::default();
    assert_eq!((config.width_px, config.height_px), (640, 480));
    let camera = Camera::new(config).unwrap();
    let c = camera.world_from_camera().translation.vector;
    assert!(c.z > 0.5, "above the base: {c}");
    // The workspace lies toward −y, so "behind" is +y.
    assert!(c.y > 0.0, "behind the base: {c}");
    assert_eq!([c.x, c.y, c.z], DEFAULT_POSITION_M);
    // The target is on the optical axis, so it projects to the principal point.
    let pr = camera.project(&Point3::from(DEFAULT_TARGET_M));
    assert!((pr.pixel_uv[0] - 320.0).abs() < 1e-9 && (pr.pixel_uv[1] - 240.0).abs() < 1e-9);
    // Horizontal field of view 2·atan(320/fx) within the 60–70° asked for.
    let fov_deg = 2.0 * (320.0 / camera.focal_px()[0]).atan().to_degrees();
    assert!((60.0..70.0).contains(&fov_deg), "{fov_deg}");
    // A 1.2 m wide row of the table through the target, perpendicular to the view, is seen.
    for x in [-0.6, -0.3, 0.0, 0.3, 0.6] {
        let p = Point3::new(x, DEFAULT_TARGET_M[1], DEFAULT_TARGET_M[2]);
        assert_eq!(camera.project(&p).visible, Visibility::Visible, "x = {x}");
    }
    // The image's up is world up: a point above the target appears higher (smaller v).
    let above = camera.project(&Point3::new(0.0, DEFAULT_TARGET_M[1], 0.2));
    assert!(above.pixel_uv[1] < 240.0);
    // The image's right is world −x (the camera looks toward −y).
    let left_of_base = camera.project(&Point3::new(-0.3, DEFAULT_TARGET_M[1], 0.0));
    assert!(left_of_base.pixel_uv[0] > 320.0);
}

fn central_difference(f: impl Fn(&Point3<f64>) -> [f64; 2], p: &Point3<f64>) -> Matrix2x3<f64> {
    let h = 1e-5;
    let mut jac = Matrix2x3::zeros();
    for d in 0..3 {
        let mut step = Vector3::zeros();
        step[d] = h;
        let plus = f(&(p + step));
        let minus = f(&(p - step));
        for o in 0..2 {
            jac[(o, d)] = (plus[o] - minus[o]) / (2.0 * h);
        }
    }
    jac
}

fn assert_close(analytic: &Matrix2x3<f64>, numeric: &Matrix2x3<f64>, rtol: f64) {
    let scale = analytic.amax().max(numeric.amax());
    let err = (analytic - numeric).amax();
    assert!(
        err <= rtol * scale,
        "err {err} > {rtol}·{scale}\n{analytic}\n{numeric}"
    );
}

#[test]
fn the_jacobian_agrees_with_central_finite_differences() {
    let cameras = [
        Camera::new(CameraConfig::default()).unwrap(),
        looking_down(),
        Camera::new(CameraConfig {
            fx_px: 610.0,
            fy_px: 590.0,
            cx_px: 300.5,
            cy_px: 251.0,
            pose: CameraPose::from_isometry(&Isometry3::from_parts(
                Translation3::new(0.2, 0.5, 0.8),
                UnitQuaternion::from_euler_angles(-2.2, 0.3, 1.9),
            )),
            ..Default::default()
        })
        .unwrap(),
    ];
    let points = [
        Point3::new(0.0, -0.45, 0.0),
        Point3::new(0.31, -0.62, 0.12),
        Point3::new(-0.55, -0.2, 0.05),
        Point3::new(0.1, 0.2, -0.3),
    ];
    let mut checked = 0;
    for camera in &cameras {
        for p in &points {
            if camera.project(p).depth_m < 0.2 {
                continue; // The Jacobian is only meaningful in front of the camera.
            }
            let fd = central_difference(|q| camera.project(q).pixel_uv, p);
            assert_close(&camera.project_jacobian(p), &fd, 1e-6);
            let fd_n = central_difference(|q| camera.project(q).normalised, p);
            assert_close(&camera.project_jacobian_normalised(p), &fd_n, 1e-6);
            checked += 1;
        }
    }
    assert!(checked >= 8, "only {checked} point/camera pairs in front");
}

#[test]
fn points_behind_the_camera_or_outside_the_image_are_flagged() {
    let camera = looking_down(); // p_c = (x, −y, 1 − z)
    let behind = camera.project(&Point3::new(0.0, 0.0, 1.5));
    assert_eq!(behind.visible, Visibility::BehindCamera);
    assert!(behind.depth_m < 0.0);
    // A point behind the camera that would mirror into the image centre is still behind.
    assert_eq!(
        camera.project(&Point3::new(0.01, 0.0, 2.0)).visible,
        Visibility::BehindCamera
    );
    // In the image plane through the optical centre (depth 0).
    assert_eq!(
        camera.project(&Point3::new(0.3, 0.0, 1.0)).visible,
        Visibility::BehindCamera
    );

    // u = 500·x + 320 at depth 1: x = 0.6398 → u = 639.9 (in), x = 0.6402 → 640.1 (out).
    assert_eq!(
        camera.project(&Point3::new(0.6398, 0.0, 0.0)).visible,
        Visibility::Visible
    );
    assert_eq!(
        camera.project(&Point3::new(0.6402, 0.0, 0.0)).visible,
        Visibility::OutsideImage
    );
    // u = −0.1 (out), u = 0.1 (in).
    assert_eq!(
        camera.project(&Point3::new(-0.6402, 0.0, 0.0)).visible,
        Visibility::OutsideImage
    );
    assert_eq!(
        camera.project(&Point3::new(-0.6398, 0.0, 0.0)).visible,
        Visibility::Visible
    );
    // v = 400·(−y) + 240: y = −0.59975 → v = 479.9 (in), y = −0.60025 → 480.1 (out),
    // y = 0.60025 → v = −0.1 (out).
    assert_eq!(
        camera.project(&Point3::new(0.0, -0.59975, 0.0)).visible,
        Visibility::Visible
    );
    assert_eq!(
        camera.project(&Point3::new(0.0, -0.60025, 0.0)).visible,
        Visibility::OutsideImage
    );
    assert_eq!(
        camera.project(&Point3::new(0.0, 0.60025, 0.0)).visible,
        Visibility::OutsideImage
    );

    let mut rng = ChaCha8Rng::seed_from_u64(1);
    assert!(
        camera
            .observe(&Point3::new(0.0, 0.0, 1.5), 1.0, &mut rng)
            .is_none()
    );
    assert!(
        camera
            .observe(&Point3::new(0.6402, 0.0, 0.0), 1.0, &mut rng)
            .is_none()
    );
    assert!(
        camera
            .observe(&Point3::new(0.0, 0.0, 0.0), 1.0, &mut rng)
            .is_some()
    );
}

#[test]
fn pixel_noise_has_zero_mean_and_the_requested_sd() {
    let camera = looking_down();
    let p = Point3::new(0.1, 0.2, 0.0); // true pixel (370, 160)
    let sigma = 1.5;
    let n = 20_000;
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let (mut sum, mut sum_sq, mut sum_uv) = ([0.0; 2], [0.0; 2], 0.0);
    for _ in 0..n {
        let obs = camera.observe(&p, sigma, &mut rng).unwrap();
        let e = [obs[0] - 370.0, obs[1] - 160.0];
        for k in 0..2 {
            sum[k] += e[k];
            sum_sq[k] += e[k] * e[k];
        }
        sum_uv += e[0] * e[1];
    }
    let nf = f64::from(n);
    for k in 0..2 {
        let mean = sum[k] / nf;
        let sd = (sum_sq[k] / nf - mean * mean).sqrt();
        // Standard errors: σ/√n = 0.0106 for the mean, σ/√(2n) = 0.0075 for the SD;
        // 4 standard errors fail a correct sampler with probability < 1e-4.
        assert!(mean.abs() < 4.0 * sigma / nf.sqrt(), "mean[{k}] = {mean}");
        assert!(
            (sd - sigma).abs() < 4.0 * sigma / (2.0 * nf).sqrt(),
            "sd[{k}] = {sd}"
        );
    }
    // u and v noise independent: correlation within 4/√n.
    let corr = (sum_uv / nf) / (sigma * sigma);
    assert!(corr.abs() < 4.0 / nf.sqrt(), "corr = {corr}");

    // σ = 0 gives the noise-free projection.
    let exact = camera.observe(&p, 0.0, &mut rng).unwrap();
    assert!((exact[0] - 370.0).abs() < 1e-9 && (exact[1] - 160.0).abs() < 1e-9);
}

#[test]
fn the_same_seed_gives_the_same_draws_and_unseen_points_still_consume_them() {
    let camera = looking_down();
    let seen = Point3::new(0.1, 0.2, 0.0);
    let unseen = Point3::new(0.0, 0.0, 1.5);
    let draws = |seed: u64, first: &Point3<f64>| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let _ = camera.observe(first, 1.0, &mut rng);
        (0..50)
            .map(|_| camera.observe(&seen, 1.0, &mut rng).unwrap())
            .collect::<Vec<_>>()
    };
    let a = draws(7, &seen);
    assert_eq!(a, draws(7, &seen), "same seed, same draws bit for bit");
    assert_ne!(a, draws(8, &seen), "another seed, other draws");
    // Whether the first point was seen does not shift the later draws.
    assert_eq!(a, draws(7, &unseen));
}

#[test]
fn unproject_inverts_project_and_normalisation_divides_by_the_width() {
    let camera = Camera::new(CameraConfig::default()).unwrap();
    let p = Point3::new(0.27, -0.61, 0.08);
    let pr = camera.project(&p);
    let back = camera.unproject(pr.pixel_uv, pr.depth_m);
    assert!((back - p).norm() < 1e-12, "{back} vs {p}");
    assert_eq!(camera.pixel_to_normalised([320.0, 160.0]), [0.5, 0.25]);
    assert_eq!(camera.normalised_to_pixel([0.5, 0.25]), [320.0, 160.0]);
}

fn config_key(config: CameraConfig) -> String {
    match Camera::new(config) {
        Err(SimError::Config { key, .. }) => key,
        other => panic!("expected a config error, got {other:?}"),
    }
}

#[test]
fn invalid_configurations_name_their_key() {
    let d = CameraConfig::default;
    assert_eq!(
        config_key(CameraConfig { width_px: 0, ..d() }),
        "camera.width_px"
    );
    assert_eq!(
        config_key(CameraConfig {
            height_px: 0,
            ..d()
        }),
        "camera.height_px"
    );
    assert_eq!(
        config_key(CameraConfig {
            fx_px: -500.0,
            ..d()
        }),
        "camera.fx_px"
    );
    assert_eq!(
        config_key(CameraConfig { fx_px: 0.0, ..d() }),
        "camera.fx_px"
    );
    assert_eq!(
        config_key(CameraConfig {
            fy_px: f64::NAN,
            ..d()
        }),
        "camera.fy_px"
    );
    assert_eq!(
        config_key(CameraConfig {
            cx_px: f64::INFINITY,
            ..d()
        }),
        "camera.cx_px"
    );
    let look = |position_m, target_m, up| CameraConfig {
        pose: CameraPose::LookAt {
            position_m,
            target_m,
            up,
        },
        ..d()
    };
    assert_eq!(
        config_key(look([0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0])),
        "camera.pose.target_m"
    );
    assert_eq!(
        config_key(look([0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0])),
        "camera.pose.up"
    );
    assert_eq!(
        config_key(look([0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])),
        "camera.pose.up"
    );
    assert_eq!(
        config_key(look([f64::NAN, 0.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0])),
        "camera.pose.position_m"
    );
    assert_eq!(
        config_key(CameraConfig {
            pose: CameraPose::WorldFromCamera {
                translation_m: [0.0; 3],
                rotation_xyzw: [0.0; 4]
            },
            ..d()
        }),
        "camera.pose.rotation_xyzw"
    );
}

#[test]
fn a_partial_config_file_keeps_the_documented_defaults() {
    let config: CameraConfig = serde_json::from_str(
        r#"{"fx_px": 450.0, "pose": {"kind": "look_at", "position_m": [0, 0.4, 1],
            "target_m": [0, -0.5, 0], "up": [0, 0, 1]}}"#,
    )
    .unwrap();
    assert_eq!(config.fx_px, 450.0);
    assert_eq!(config.fy_px, 500.0);
    assert_eq!((config.width_px, config.cx_px), (640, 320.0));
    assert!(serde_json::from_str::<CameraConfig>(r#"{"fxpx": 1.0}"#).is_err());
}
