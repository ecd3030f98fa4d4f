//! The head camera: a pinhole camera that sees the workspace (SPEC.md §3).
//!
//! Frames. The world frame is the robot base frame, z up. The camera frame follows the
//! computer-vision convention: z along the optical axis (forward), x to the right of the
//! image, y down the image. A world point `p` maps to the camera frame as
//! `p_c = camera_from_world · p` and to pixels as
//!
//! ```text
//! u = fx · x_c / z_c + cx,    v = fy · y_c / z_c + cy
//! ```
//!
//! Pixel coordinates are continuous: (0, 0) is the top-left corner of the top-left pixel,
//! u grows to the right, v grows downwards, pixel centres sit at half-integers, and the
//! image covers `[0, width) × [0, height)`. With the default principal point
//! (320, 240) the optical axis hits the exact centre of a 640×480 image.
//!
//! Normalised image units (SPEC.md §1) are pixels divided by the image width, for both
//! coordinates, so the model's Jacobians are of order one per radian.

use nalgebra::{
    Isometry3, Matrix2x3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3,
};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::SimError;

/// Default image width, px (the TOMM head camera of the paper: 640×480).
pub const DEFAULT_WIDTH_PX: u32 = 640;
/// Default image height, px.
pub const DEFAULT_HEIGHT_PX: u32 = 480;
/// Default focal length, px, for both axes: a horizontal field of view of
/// 2·atan(320/500) ≈ 65.2° (vertical ≈ 51.3°), which spans about 1.3 m at 1 m distance,
/// enough for a 1.2 m wide table workspace.
pub const DEFAULT_FOCAL_PX: f64 = 500.0;
/// Default camera position in the world (robot base) frame, m: on the robot head, above
/// (z) and behind (+y, the workspace lies toward −y) the arm base.
pub const DEFAULT_POSITION_M: [f64; 3] = [0.0, 0.3, 0.9];
/// Default look-at target in the world frame, m: the middle of the assumed table
/// workspace x ∈ [−0.7, 0.7], y ∈ [−0.8, −0.1] at the height of the arm base. The world
/// should move this to wherever it puts the table and the hands.
pub const DEFAULT_TARGET_M: [f64; 3] = [0.0, -0.45, 0.0];
/// Default up direction of the image, in the world frame: world z. The image's "up" is
/// the projection of this vector; it must not be parallel to the viewing direction.
pub const DEFAULT_UP: [f64; 3] = [0.0, 0.0, 1.0];

/// Smallest accepted distance between the camera position and its look-at target, m.
const MIN_LOOK_DISTANCE_M: f64 = 1e-6;
/// Smallest accepted sine of the angle between the viewing direction and `up`.
const MIN_UP_SINE: f64 = 1e-6;

/// Where the camera is and where it looks, in the world (robot base) frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum CameraPose {
    /// Camera at `position_m` looking at `target_m`; `up` fixes the roll (the image's up is
    /// the projection of `up` onto the image plane).
    LookAt {
        /// Optical centre, m, world frame. Default [`DEFAULT_POSITION_M`].
        position_m: [f64; 3],
        /// Point on the optical axis, m, world frame. Default [`DEFAULT_TARGET_M`].
        target_m: [f64; 3],
        /// Up direction, world frame, any length > 0. Default [`DEFAULT_UP`].
        up: [f64; 3],
    },
    /// The camera frame given directly as `world_from_camera` (camera axes: x right,
    /// y down, z forward). See [`CameraPose::from_isometry`].
    WorldFromCamera {
        /// Optical centre, m, world frame.
        translation_m: [f64; 3],
        /// Rotation as a quaternion `[x, y, z, w]`; normalised on use, must be non-zero.
        rotation_xyzw: [f64; 4],
    },
}

impl Default for CameraPose {
    fn default() -> Self {
        CameraPose::LookAt {
            position_m: DEFAULT_POSITION_M,
            target_m: DEFAULT_TARGET_M,
            up: DEFAULT_UP,
        }
    }
}

impl CameraPose {
    /// The pose of a given `world_from_camera` isometry (camera axes x right, y down,
    /// z forward).
    pub fn from_isometry(world_from_camera: &Isometry3<f64>) -> Self {
        let t = world_from_camera.translation.vector;
        let q = world_from_camera.rotation.into_inner();
        CameraPose::WorldFromCamera {
            translation_m: [t.x, t.y, t.z],
            rotation_xyzw: [q.i, q.j, q.k, q.w],
        }
    }

    /// The validated `world_from_camera` isometry of this pose.
    ///
    /// # Errors
    /// [`SimError::Config`] naming the key when a value is not finite, the target
    /// coincides with the position, `up` is zero or parallel to the viewing direction, or
    /// the quaternion is zero.
    pub fn world_from_camera(&self) -> Result<Isometry3<f64>, SimError> {
        match self {
            CameraPose::LookAt {
                position_m,
                target_m,
                up,
            } => {
                let position = finite_vector("camera.pose.position_m", position_m)?;
                let target = finite_vector("camera.pose.target_m", target_m)?;
                let up_v = finite_vector("camera.pose.up", up)?;
                let forward = target - position;
                let distance = forward.norm();
                if distance < MIN_LOOK_DISTANCE_M {
                    return Err(config_error(
                        "camera.pose.target_m",
                        target_m,
                        format!("coincides with camera.pose.position_m = {position_m:?}"),
                    ));
                }
                let up_norm = up_v.norm();
                if up_norm == 0.0 {
                    return Err(config_error("camera.pose.up", up, "is the zero vector"));
                }
                let z_axis = forward / distance;
                // Image x (right) = forward × up; image y (down) = forward × right.
                let right = z_axis.cross(&(up_v / up_norm));
                let sine = right.norm();
                if sine < MIN_UP_SINE {
                    return Err(config_error(
                        "camera.pose.up",
                        up,
                        "is parallel to the viewing direction (target − position)",
                    ));
                }
                let x_axis = right / sine;
                let y_axis = z_axis.cross(&x_axis);
                let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
                    x_axis, y_axis, z_axis,
                ]));
                Ok(Isometry3::from_parts(
                    Translation3::from(position),
                    UnitQuaternion::from_rotation_matrix(&rotation),
                ))
            }
            CameraPose::WorldFromCamera {
                translation_m,
                rotation_xyzw,
            } => {
                let translation = finite_vector("camera.pose.translation_m", translation_m)?;
                let [x, y, z, w] = *rotation_xyzw;
                let q = nalgebra::Quaternion::new(w, x, y, z);
                let norm = q.norm();
                if !norm.is_finite() || norm < 1e-12 {
                    return Err(config_error(
                        "camera.pose.rotation_xyzw",
                        rotation_xyzw,
                        "must be a finite, non-zero quaternion",
                    ));
                }
                Ok(Isometry3::from_parts(
                    Translation3::from(translation),
                    UnitQuaternion::from_quaternion(q),
                ))
            }
        }
    }
}

/// Intrinsics, image size and pose of the head camera. Every field has a documented
/// default; write `CameraConfig { fx_px: 450.0, ..Default::default() }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraConfig {
    /// Image width, px. Default 640 ([`DEFAULT_WIDTH_PX`]). Also the divisor of the
    /// normalised image units (SPEC.md §1).
    pub width_px: u32,
    /// Image height, px. Default 480 ([`DEFAULT_HEIGHT_PX`]).
    pub height_px: u32,
    /// Horizontal focal length fx, px. Default 500 ([`DEFAULT_FOCAL_PX`]; ≈ 65° horizontal
    /// field of view at 640 px).
    pub fx_px: f64,
    /// Vertical focal length fy, px. Default 500 (square pixels).
    pub fy_px: f64,
    /// Principal point, horizontal, px. Default 320 (image centre).
    pub cx_px: f64,
    /// Principal point, vertical, px. Default 240 (image centre).
    pub cy_px: f64,
    /// Camera pose in the world frame. Default: [`CameraPose::LookAt`] from
    /// [`DEFAULT_POSITION_M`] to [`DEFAULT_TARGET_M`] with up [`DEFAULT_UP`].
    pub pose: CameraPose,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            width_px: DEFAULT_WIDTH_PX,
            height_px: DEFAULT_HEIGHT_PX,
            fx_px: DEFAULT_FOCAL_PX,
            fy_px: DEFAULT_FOCAL_PX,
            cx_px: f64::from(DEFAULT_WIDTH_PX) / 2.0,
            cy_px: f64::from(DEFAULT_HEIGHT_PX) / 2.0,
            pose: CameraPose::default(),
        }
    }
}

/// Whether a projected point is seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Visibility {
    /// In front of the camera and inside the image.
    Visible,
    /// On or behind the image plane through the optical centre (depth ≤ 0).
    BehindCamera,
    /// In front of the camera but outside `[0, width) × [0, height)`.
    OutsideImage,
}

impl Visibility {
    /// `true` for [`Visibility::Visible`].
    pub fn is_visible(self) -> bool {
        self == Visibility::Visible
    }
}

/// The projection of one world point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Pixel coordinates (u right, v down), px. Only meaningful when the point is not
    /// [`Visibility::BehindCamera`] (at depth 0 they are infinite).
    pub pixel_uv: [f64; 2],
    /// The same in normalised image units (pixels / image width, SPEC.md §1).
    pub normalised: [f64; 2],
    /// Depth along the optical axis (z in the camera frame), m; ≤ 0 behind the camera.
    pub depth_m: f64,
    /// Whether the point is seen.
    pub visible: Visibility,
}

/// The pinhole head camera (SPEC.md §3). Build it with [`Camera::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    config: CameraConfig,
    world_from_camera: Isometry3<f64>,
    camera_from_world: Isometry3<f64>,
}

impl Camera {
    /// A camera from its configuration.
    ///
    /// # Errors
    /// [`SimError::Config`] naming the key (`camera.width_px`, `camera.fx_px`,
    /// `camera.pose.up`, …) when the image size is zero, a focal length is not positive
    /// and finite, the principal point is not finite, or the pose is degenerate.
    pub fn new(config: CameraConfig) -> Result<Self, SimError> {
        if config.width_px == 0 {
            return Err(config_error("camera.width_px", &0, "must be > 0"));
        }
        if config.height_px == 0 {
            return Err(config_error("camera.height_px", &0, "must be > 0"));
        }
        for (key, value) in [
            ("camera.fx_px", config.fx_px),
            ("camera.fy_px", config.fy_px),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(config_error(key, &value, "must be finite and > 0"));
            }
        }
        for (key, value) in [
            ("camera.cx_px", config.cx_px),
            ("camera.cy_px", config.cy_px),
        ] {
            if !value.is_finite() {
                return Err(config_error(key, &value, "must be finite"));
            }
        }
        let world_from_camera = config.pose.world_from_camera()?;
        Ok(Self {
            camera_from_world: world_from_camera.inverse(),
            world_from_camera,
            config,
        })
    }

    /// The configuration the camera was built from.
    pub fn config(&self) -> &CameraConfig {
        &self.config
    }

    /// Image width, px.
    pub fn image_width_px(&self) -> u32 {
        self.config.width_px
    }

    /// Image height, px.
    pub fn image_height_px(&self) -> u32 {
        self.config.height_px
    }

    /// Focal lengths `[fx, fy]`, px.
    pub fn focal_px(&self) -> [f64; 2] {
        [self.config.fx_px, self.config.fy_px]
    }

    /// Principal point `[cx, cy]`, px.
    pub fn principal_point_px(&self) -> [f64; 2] {
        [self.config.cx_px, self.config.cy_px]
    }

    /// The camera frame in the world frame (x right, y down, z forward).
    pub fn world_from_camera(&self) -> &Isometry3<f64> {
        &self.world_from_camera
    }

    /// The world frame in the camera frame (inverse of [`Camera::world_from_camera`]).
    pub fn camera_from_world(&self) -> &Isometry3<f64> {
        &self.camera_from_world
    }

    /// Pixels to normalised image units: both coordinates divided by the image width.
    pub fn pixel_to_normalised(&self, pixel_uv: [f64; 2]) -> [f64; 2] {
        let w = f64::from(self.config.width_px);
        [pixel_uv[0] / w, pixel_uv[1] / w]
    }

    /// Normalised image units to pixels: both coordinates times the image width.
    pub fn normalised_to_pixel(&self, normalised: [f64; 2]) -> [f64; 2] {
        let w = f64::from(self.config.width_px);
        [normalised[0] * w, normalised[1] * w]
    }

    /// Projects a world point into the image.
    pub fn project(&self, p_world: &Point3<f64>) -> Projection {
        let p = self.camera_from_world * p_world;
        let pixel_uv = [
            self.config.fx_px * p.x / p.z + self.config.cx_px,
            self.config.fy_px * p.y / p.z + self.config.cy_px,
        ];
        let visible = if p.z.is_nan() || p.z <= 0.0 {
            Visibility::BehindCamera
        } else if (0.0..f64::from(self.config.width_px)).contains(&pixel_uv[0])
            && (0.0..f64::from(self.config.height_px)).contains(&pixel_uv[1])
        {
            Visibility::Visible
        } else {
            Visibility::OutsideImage
        };
        Projection {
            pixel_uv,
            normalised: self.pixel_to_normalised(pixel_uv),
            depth_m: p.z,
            visible,
        }
    }

    /// Jacobian of the pixel coordinates with respect to the world point, ∂(u, v)/∂p,
    /// px per m. Meaningful in front of the camera (infinite at depth 0).
    pub fn project_jacobian(&self, p_world: &Point3<f64>) -> Matrix2x3<f64> {
        let p = self.camera_from_world * p_world;
        let inv_z = 1.0 / p.z;
        let (fx, fy) = (self.config.fx_px, self.config.fy_px);
        // ∂(u, v)/∂p_c of the pinhole, then the chain rule through p_c = R_cw·p + t.
        let d_pixel_d_camera = Matrix2x3::new(
            fx * inv_z,
            0.0,
            -fx * p.x * inv_z * inv_z,
            0.0,
            fy * inv_z,
            -fy * p.y * inv_z * inv_z,
        );
        d_pixel_d_camera
            * self
                .camera_from_world
                .rotation
                .to_rotation_matrix()
                .matrix()
    }

    /// Jacobian of the normalised image coordinates with respect to the world point,
    /// normalised units per m ([`Camera::project_jacobian`] / image width).
    pub fn project_jacobian_normalised(&self, p_world: &Point3<f64>) -> Matrix2x3<f64> {
        self.project_jacobian(p_world) / f64::from(self.config.width_px)
    }

    /// The world point at pixel `pixel_uv` and depth `depth_m` (the inverse of
    /// [`Camera::project`] for a known depth).
    pub fn unproject(&self, pixel_uv: [f64; 2], depth_m: f64) -> Point3<f64> {
        let p_camera = Point3::new(
            (pixel_uv[0] - self.config.cx_px) / self.config.fx_px * depth_m,
            (pixel_uv[1] - self.config.cy_px) / self.config.fy_px * depth_m,
            depth_m,
        );
        self.world_from_camera * p_camera
    }

    /// A noisy observation of a world point, px: its projection plus independent
    /// Gaussian noise N(0, σ²) on u and v (σ = `pixel_noise_sd_px`, px; SPEC.md §4
    /// default 1 px, a colour-segmentation error). `None` when the true point is not
    /// [`Visibility::Visible`]; a visible point may land just outside the image after
    /// the noise, as a segmented blob at the border would.
    ///
    /// Two standard normal draws are taken from `rng` on every call, seen or not, so a
    /// point leaving the image does not shift the random stream of later draws.
    /// σ should be finite and ≥ 0 (a negative σ gives the same distribution as |σ|).
    pub fn observe<R: Rng + ?Sized>(
        &self,
        p_world: &Point3<f64>,
        pixel_noise_sd_px: f64,
        rng: &mut R,
    ) -> Option<[f64; 2]> {
        Self::observe_projection(&self.project(p_world), pixel_noise_sd_px, rng)
    }

    /// [`Camera::observe`] of a point already projected ([`Camera::project`]): the same
    /// draws and the same pixels, for a point that does not move.
    pub fn observe_projection<R: Rng + ?Sized>(
        projection: &Projection,
        pixel_noise_sd_px: f64,
        rng: &mut R,
    ) -> Option<[f64; 2]> {
        let noise_u: f64 = StandardNormal.sample(rng);
        let noise_v: f64 = StandardNormal.sample(rng);
        projection.visible.is_visible().then(|| {
            [
                projection.pixel_uv[0] + pixel_noise_sd_px * noise_u,
                projection.pixel_uv[1] + pixel_noise_sd_px * noise_v,
            ]
        })
    }
}

fn finite_vector(key: &str, v: &[f64; 3]) -> Result<Vector3<f64>, SimError> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(Vector3::from(*v))
    } else {
        Err(config_error(key, v, "must be finite"))
    }
}

fn config_error(key: &str, value: &impl std::fmt::Debug, reason: impl Into<String>) -> SimError {
    SimError::Config {
        key: key.to_owned(),
        value: format!("{value:?}"),
        reason: reason.into(),
    }
}
