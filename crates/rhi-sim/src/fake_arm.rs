//! The fake arm (SPEC.md §3): a visual-only copy of the real arm, in the same pose,
//! translated horizontally on the table by the condition's distance.
//!
//! It exists only as kinematics (it is not in the physics world): the camera sees its
//! end-effector, which is the seen touch location o_v, and the seen brush strokes its
//! forearm. SPEC.md §4 measures the drift along the direction from the real towards the
//! fake end-effector, which is [`FakeArm::direction`] (the translation is horizontal and
//! rigid, so the end-effectors are `distance_cm` apart along it).

use nalgebra::{Isometry3, Point3, Translation3, Vector3};

use crate::SimError;
use crate::camera::Camera;
use crate::robot::{Arm, FOREARM_LINK};

/// On which side of the real arm the fake arm lies.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// Towards the body midline ([`FakeArmConfig::medial_direction`]), as the rubber hand of
    /// the human experiment. Default.
    #[default]
    Medial,
    /// Away from the midline (SPEC.md §5 invariant 6, the mirrored condition).
    Lateral,
}

/// Where the fake arm is. Every field says its default.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FakeArmConfig {
    /// Whether there is a fake arm in view. `false`: o_v is `None`. Default true.
    pub present: bool,
    /// Distance between the real and the fake end-effector, cm (the condition). Default 15.
    pub distance_cm: f64,
    /// Which side. Default [`Side::Medial`].
    pub side: Side,
    /// The horizontal direction, in the world frame, from the real arm towards the robot's
    /// body midline; only its horizontal part is used and it is normalised. Default
    /// `[0, 1, 0]` (world +y: the robot's torso and head stand on the +y side of this arm,
    /// which points along +x).
    pub medial_direction: [f64; 3],
}

impl Default for FakeArmConfig {
    fn default() -> Self {
        Self {
            present: true,
            distance_cm: 15.0,
            side: Side::Medial,
            medial_direction: [0.0, 1.0, 0.0],
        }
    }
}

/// The fake arm placed in the world, in the real arm's default pose.
#[derive(Debug, Clone)]
pub struct FakeArm {
    config: FakeArmConfig,
    arm: Arm,
    direction: Vector3<f64>,
    q: Vec<f64>,
    end_effector: Point3<f64>,
    world_from_forearm: Isometry3<f64>,
}

impl FakeArmConfig {
    /// Checks the distance and the medial direction.
    ///
    /// # Errors
    /// [`SimError::Config`] naming the key (`fake_arm.…`).
    pub fn validate(&self) -> Result<(), SimError> {
        if !(self.distance_cm.is_finite() && self.distance_cm >= 0.0) {
            return Err(SimError::Config {
                key: "fake_arm.distance_cm".to_owned(),
                value: self.distance_cm.to_string(),
                reason: "must be finite and ≥ 0".to_owned(),
            });
        }
        let [mx, my, _] = self.medial_direction;
        let norm = mx.hypot(my);
        if !(norm.is_finite() && norm > 1e-9) {
            return Err(SimError::Config {
                key: "fake_arm.medial_direction".to_owned(),
                value: format!("{:?}", self.medial_direction),
                reason: "needs a finite, non-zero horizontal (x, y) part".to_owned(),
            });
        }
        Ok(())
    }
}

impl FakeArm {
    /// The fake copy of `real` in configuration `q` (the real arm's held pose), translated
    /// by `distance_cm` along the side's horizontal direction.
    pub fn new(real: &Arm, q: &[f64], config: FakeArmConfig) -> Result<Self, SimError> {
        config.validate()?;
        let [mx, my, _] = config.medial_direction;
        let norm = mx.hypot(my);
        let sign = match config.side {
            Side::Medial => 1.0,
            Side::Lateral => -1.0,
        };
        let direction = Vector3::new(sign * mx / norm, sign * my / norm, 0.0);
        let offset = Isometry3::from_parts(
            Translation3::from(direction * (config.distance_cm / 100.0)),
            nalgebra::UnitQuaternion::identity(),
        );
        let arm = real.moved(&offset);
        let end_effector = arm.end_effector(q)?;
        let world_from_forearm = arm.link_pose(FOREARM_LINK, q)?;
        Ok(Self {
            config,
            arm,
            direction,
            q: q.to_vec(),
            end_effector,
            world_from_forearm,
        })
    }

    /// The options.
    pub fn config(&self) -> &FakeArmConfig {
        &self.config
    }

    /// The fake arm's kinematics (the real arm's, moved).
    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// Its (fixed) full joint configuration, rad.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Unit horizontal direction from the real towards the fake arm, world frame: the
    /// direction along which SPEC.md §4 measures the drift (positive towards the fake arm).
    pub fn direction(&self) -> [f64; 3] {
        [self.direction.x, self.direction.y, self.direction.z]
    }

    /// The fake end-effector (the seen touch point), world frame, m.
    pub fn end_effector_m(&self) -> [f64; 3] {
        [
            self.end_effector.x,
            self.end_effector.y,
            self.end_effector.z,
        ]
    }

    /// The fake end-effector as a point, world frame, m.
    pub fn end_effector(&self) -> &Point3<f64> {
        &self.end_effector
    }

    /// The fake forearm's link frame in the world (where the seen brush strokes).
    pub fn world_from_forearm(&self) -> &Isometry3<f64> {
        &self.world_from_forearm
    }

    /// Drift of an estimate (SPEC.md §4), the one definition every table, log and figure
    /// uses: the horizontal displacement of the real arm's end-effector at `x_hat` from the
    /// one at `x_true` (estimated joints, rad; the others at the held pose), along
    /// [`FakeArm::direction`], cm (positive = towards the fake arm).
    ///
    /// # Errors
    /// [`SimError::JointCount`] if `x_hat` or `x_true` has the wrong length.
    pub fn drift_cm(&self, real: &Arm, x_hat: &[f64], x_true: &[f64]) -> Result<f64, SimError> {
        Ok(self.drift_between_cm(&real.end_effector_x(x_hat)?, &real.end_effector_x(x_true)?))
    }

    /// [`FakeArm::drift_cm`] of the end-effectors themselves: `believed` (at the estimate)
    /// minus `truth` (at the true joints), world frame, m (for a caller that keeps the true
    /// end-effector while the arm is held).
    #[must_use]
    pub fn drift_between_cm(&self, believed: &Point3<f64>, truth: &Point3<f64>) -> f64 {
        let d = believed - truth;
        let u = self.direction;
        100.0 * (d.x * u.x + d.y * u.y)
    }

    /// Visual drift of an estimate `r_hat` of the seen (fake) hand's image location,
    /// normalised image units (SPEC.md §4, "Visual drift"): `r_hat` back-projected through
    /// the pinhole `camera` onto the horizontal plane of the fake end-effector (the ray
    /// from the camera centre through the pixel, cut at the fake hand's height), minus the
    /// fake end-effector, along −[`FakeArm::direction`], cm: positive = toward the real
    /// arm. NaN when the ray does not meet that plane in front of the camera.
    pub fn visual_drift_cm(&self, camera: &Camera, r_hat: [f64; 2]) -> f64 {
        let pixel = camera.normalised_to_pixel(r_hat);
        let centre = Point3::from(camera.world_from_camera().translation.vector);
        let ray = camera.unproject(pixel, 1.0) - centre;
        let t = (self.end_effector.z - centre.z) / ray.z;
        if !t.is_finite() || t <= 0.0 {
            return f64::NAN;
        }
        let d = centre + ray * t - self.end_effector;
        let u = self.direction;
        -100.0 * (d.x * u.x + d.y * u.y)
    }
}
