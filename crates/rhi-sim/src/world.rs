//! The simulated world and its sensation stream (SPEC.md §3, §4).
//!
//! A [`World`] holds the UR5 multibody in rapier (motors holding the default pose), the
//! experimenter's kinematic brush on the real forearm, the 117-cell skin, the head camera
//! and the motion of the brush seen on a fake forearm. Where a fake arm stands, and what the
//! robot sees of it (o_v), is a condition's [`crate::stream::FakeArmView`]: the world places
//! no fake arm. [`World::tick`] advances physics by one
//! sensor period (default 10 steps of 5 ms = 50 ms, the estimator's Δt of 20 Hz), sampling
//! the skin and the touch-event detectors after every physics step, and then reads the
//! sensors into the estimator's [`Sensations`] plus the ground truth.
//!
//! # Default geometry (world frame: z up, z = 0 on the table top, x forward)
//!
//! - UR5 base (`base_link`) at (0, 0, 0.32) m, the arm along +x in the default pose
//!   (pan 0, lift π/4, elbow −π/4, wrists −π/2, −π/2, 0): the forearm horizontal at
//!   z ≈ 0.11 m, the hand (`tool0`) at (0.787, 0.109, 0.026) m, 2.6 cm above the table.
//! - Head camera at (−0.25, 0.15, 1.0) m (above and behind the base, towards the body's
//!   midline at +y), looking at (0.7, 0.11, 0) m, 640×480 px, f = 500 px.
//! - Fake arm (a condition's view, [`crate::stream::FakeArmView`]): the same arm in the
//!   same pose, translated by `distance_cm` along +y (medial, towards the midline; −y
//!   lateral). Drift is measured along that direction.
//! - Skin: 9 rings × 13 cells on the upper half of the forearm tube (r = 6 cm), 4 cm from
//!   each end.
//! - Brush: a capsule (r 1 cm, segment 5 cm along the forearm) stroking the top of the
//!   forearm from 15 % to 85 % of its length, elbow → wrist, from `start_s` = 5 s on.
//!
//! # Random streams
//!
//! All from `seed`, one ChaCha8 stream each ([`STREAM_JOINTS`], …), so changing one noise
//! source (or the experimenter) leaves the others' draws unchanged.

use std::path::PathBuf;

use nalgebra::{Isometry3, Point3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rapier3d::math::{Pose, Real, Rotation, Vector};
use rapier3d::prelude::RigidBodyHandle;
use rhi_core::fe::Sensations;

use crate::SimError;
use crate::camera::{Camera, CameraConfig, CameraPose};
use crate::experimenter::{
    Experimenter, ExperimenterConfig, brush_body, brush_collider, brush_pose,
};
use crate::fake_arm::FakeArmConfig;
use crate::perception::{SynchronyTracker, TactileEventDetector, TouchEvent, VisualEventDetector};
use crate::robot::{
    Arm, ArmConfig, ChainSpec, FOREARM_LINK, PhysicsOptions, RobotPhysics, Shape, urdf,
};
use crate::skin::{CylinderPatch, Skin, SkinConfig};

/// A seen image location, normalised image units; `None` when not seen.
pub type Observation = Option<[f64; 2]>;

/// Random stream of the joint-angle noise.
pub const STREAM_JOINTS: u64 = 0;
/// Random stream of the pixel noise of the own hand.
pub const STREAM_OWN_HAND: u64 = 1;
/// Random stream of the pixel noise of the fake hand.
pub const STREAM_FAKE_HAND: u64 = 2;
/// Random stream of the experimenter's delays.
pub const STREAM_EXPERIMENTER: u64 = 3;
/// Random stream of the own hand's misdetections (drawn only with
/// [`NoiseConfig::own_hand_miss_rate`] > 0).
pub const STREAM_OWN_HAND_MISS: u64 = 4;

/// Sensor noise (SPEC.md §4: the paper gives none). Every field says its default.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseConfig {
    /// Joint-angle noise σ_q, rad, per sample. Default 0.005.
    pub joint_sd_rad: f64,
    /// Pixel noise of a seen hand σ_px, px, per coordinate and sample. Default 1.
    pub pixel_sd_px: f64,
    /// Probability that a frame misses the own hand although it is in view (a
    /// misdetection: s_v is absent that tick), each tick independently, in [0, 1).
    /// Default 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub own_hand_miss_rate: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self {
            joint_sd_rad: 0.005,
            pixel_sd_px: 1.0,
            own_hand_miss_rate: 0.0,
        }
    }
}

/// The head camera of the default world: above and behind the arm base, looking at the
/// hands (see the module documentation).
pub fn default_camera() -> CameraConfig {
    CameraConfig {
        pose: CameraPose::LookAt {
            position_m: [-0.25, 0.15, 1.0],
            target_m: [0.7, 0.11, 0.0],
            up: [0.0, 0.0, 1.0],
        },
        ..Default::default()
    }
}

/// Everything the world is made of. Every field says its default.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorldConfig {
    /// URDF of the arm; `None` = the project's own UR5 (`assets/ur5.urdf`). Default `None`.
    pub urdf: Option<PathBuf>,
    /// Which joints are estimated, the held pose, where the base stands. Default
    /// [`ArmConfig::default`] (pan, lift, elbow estimated; see the module doc).
    pub arm: ArmConfig,
    /// The rigid-body simulation; its `dt_s` is the physics period. Default
    /// [`PhysicsOptions::default`] (5 ms, 200 Hz, gravity on, stiff motors).
    pub physics: PhysicsOptions,
    /// Sensor (and estimator) rate, Hz; the sensor period must be a whole number of
    /// physics steps. Default 20 (Δt = 0.05 s, the paper).
    pub sensor_rate_hz: f64,
    /// The head camera. Default [`default_camera`].
    pub camera: CameraConfig,
    /// The skin cells. Default [`SkinConfig::default`].
    pub skin: SkinConfig,
    /// The direction, in the world, that the middle of the skin patch faces in the held pose
    /// (where the brush comes from). Default `[0, 0, 1]` (up).
    pub skin_facing: [f64; 3],
    /// The experimenter. Default [`ExperimenterConfig::default`] (synchronous, from 5 s).
    pub experimenter: ExperimenterConfig,
    /// The fake arm. The world itself uses only `present` (whether the brush seen on a
    /// fake forearm is detected as visual touch events); its place is a condition's
    /// ([`crate::stream::FakeArmView`], [`crate::stream::LiveWorld`]). Default
    /// [`FakeArmConfig::default`] (present, 15 cm, medial).
    pub fake_arm: FakeArmConfig,
    /// Sensor noise. Default [`NoiseConfig::default`].
    pub noise: NoiseConfig,
    /// Seed of every random stream of the world. Default 0.
    pub seed: u64,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            urdf: None,
            arm: ArmConfig::default(),
            physics: PhysicsOptions::default(),
            sensor_rate_hz: 20.0,
            camera: default_camera(),
            skin: SkinConfig::default(),
            skin_facing: [0.0, 0.0, 1.0],
            experimenter: ExperimenterConfig::default(),
            fake_arm: FakeArmConfig::default(),
            noise: NoiseConfig::default(),
            seed: 0,
        }
    }
}

/// What really happened during a tick (for logs, drift and tests), at the tick's end.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundTruth {
    /// Simulated angles of every chain joint, rad (chain order).
    pub joints_rad: Vec<f64>,
    /// Simulated angles of the estimated joints (the true x), rad.
    pub estimated_joints_rad: Vec<f64>,
    /// The own hand (end-effector point) in the world, m.
    pub end_effector_m: [f64; 3],
    /// Its true projection, px (`None` when not in the image).
    pub end_effector_px: Option<[f64; 2]>,
    /// The own hand as observed (with noise), px: the pixels behind `own_hand`.
    pub own_hand_observed_px: Option<[f64; 2]>,
    /// The fake hand in the world, m (`None` without a fake arm, and from a bare world: a
    /// [`crate::stream::FakeArmView`] fills it in).
    pub fake_end_effector_m: Option<[f64; 3]>,
    /// Its true projection, px (filled in by the view).
    pub fake_end_effector_px: Option<[f64; 2]>,
    /// The fake hand as observed (with noise), px: the pixels behind o_v (filled in by the
    /// view).
    pub fake_hand_observed_px: Option<[f64; 2]>,
    /// Filtered proximity of the 117 skin cells at the tick's end.
    pub proximity: Vec<f64>,
    /// Touch events detected during this tick, in time order.
    pub touch_events: Vec<TouchEvent>,
    /// Centre of the real brush, world, m.
    pub real_brush_m: [f64; 3],
    /// Centre of the brush seen on the fake forearm relative to that forearm's origin,
    /// world axes, m: the same wherever the fake arm stands (a fake arm's view places it:
    /// [`crate::stream::FakeArmView::seen_brush_m`]).
    pub seen_brush_offset_m: [f64; 3],
    /// The latest visual touch onset so far, s.
    pub visual_onset_s: Option<f64>,
    /// The latest tactile onset so far, s.
    pub tactile_onset_s: Option<f64>,
}

/// One sensor sample of the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    /// Index of the tick, from 1.
    pub index: u64,
    /// World time at the end of the tick (when the sensors were read), s.
    pub time_s: f64,
    /// What the estimator gets.
    pub sensations: Sensations,
    /// What really happened.
    pub truth: GroundTruth,
}

/// The simulated world. A clone is the world as it is (physics, skin filter, detectors,
/// random streams): it ticks as the original would.
#[derive(Debug, Clone)]
pub struct World {
    config: WorldConfig,
    physics: RobotPhysics,
    camera: Camera,
    skin: Skin,
    experimenter: Experimenter,
    // The seen brush's frame: the real forearm's orientation in the held pose (the fake
    // arm is the real one translated).
    fake_forearm_rotation: nalgebra::UnitQuaternion<f64>,
    brush: RigidBodyHandle,
    home_q: Vec<f64>,
    substeps: usize,
    step: u64,
    tick: u64,
    rng_joints: ChaCha8Rng,
    rng_own: ChaCha8Rng,
    rng_miss: ChaCha8Rng,
    visual: VisualEventDetector,
    tactile: TactileEventDetector,
    synchrony: SynchronyTracker,
    events: Vec<TouchEvent>,
}

/// Random stream `stream` of seed `seed` (one of [`STREAM_JOINTS`], …).
pub fn random_stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// nalgebra (f64) to rapier (f32) pose.
pub fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.coords;
    Pose::from_parts(
        Vector::new(t.x as Real, t.y as Real, t.z as Real),
        Rotation::from_xyzw(q.x as Real, q.y as Real, q.z as Real, q.w as Real).normalize(),
    )
}

fn arr(p: &Point3<f64>) -> [f64; 3] {
    [p.x, p.y, p.z]
}

/// The skin's patch on the forearm: the cylinder (or capsule) of the forearm's first
/// collision primitive, from its end nearer the link origin (the elbow), facing
/// `facing_in_link`.
fn forearm_patch(arm: &Arm, facing_in_link: Vector3<f64>) -> Result<CylinderPatch, SimError> {
    let link = arm.robot().link(FOREARM_LINK)?;
    let bad = |reason: &str| SimError::Urdf {
        path: arm.robot().source().to_path_buf(),
        element: format!("link \"{FOREARM_LINK}\""),
        reason: reason.to_owned(),
    };
    let collision = link
        .collisions
        .first()
        .ok_or_else(|| bad("has no collision shape for the skin"))?;
    let (radius_m, length_m, axis_in_shape) = match collision.shape {
        Shape::Cylinder { radius_m, length_m } | Shape::Capsule { radius_m, length_m } => {
            (radius_m, length_m, Vector3::z())
        }
        Shape::Box { size_m } => {
            // The longest side is the forearm's axis; the skin lies on the inscribed cylinder.
            let k = (0..3).fold(0, |k, i| if size_m[i] > size_m[k] { i } else { k });
            let others: Vec<f64> = (0..3).filter(|&i| i != k).map(|i| size_m[i]).collect();
            let mut axis = Vector3::zeros();
            axis[k] = 1.0;
            (
                0.5 * others.iter().cloned().fold(f64::INFINITY, f64::min),
                size_m[k],
                axis,
            )
        }
        Shape::Sphere { .. } => {
            return Err(bad(
                "a sphere cannot carry the skin (needs a cylinder, capsule or box)",
            ));
        }
    };
    let centre = collision.link_from_shape.translation.vector;
    let mut axis = collision.link_from_shape.rotation * axis_in_shape;
    let a = centre - axis * (0.5 * length_m);
    let b = centre + axis * (0.5 * length_m);
    let origin = if a.norm() <= b.norm() {
        a
    } else {
        axis = -axis;
        b
    };
    Ok(CylinderPatch {
        origin_m: [origin.x, origin.y, origin.z],
        axis: [axis.x, axis.y, axis.z],
        facing: [facing_in_link.x, facing_in_link.y, facing_in_link.z],
        radius_m,
        length_m,
    })
}

impl WorldConfig {
    /// Checks every value that does not depend on the robot, before anything is built:
    /// the physics options first (the sensor rate is checked against `physics.dt_s`), the
    /// sensor rate, the noise, the camera, the skin, the experimenter and the fake arm.
    /// [`World::new`] calls it; a study file's check calls it too, so that its errors name
    /// the file and the `world.` key.
    ///
    /// # Errors
    /// [`SimError::Config`] naming the key relative to the world (`physics.dt_s`,
    /// `camera.width_px`, …).
    pub fn validate(&self) -> Result<(), SimError> {
        self.physics.validate()?;
        let rate = self.sensor_rate_hz;
        let period = 1.0 / rate;
        let ratio = period / self.physics.dt_s;
        let substeps = ratio.round();
        let most = rhi_core::limits::MAX_PHYSICS_STEPS_PER_TICK;
        if rate.is_finite() && rate > 0.0 && substeps > most as f64 {
            return Err(SimError::Config {
                key: "sensor_rate_hz".to_owned(),
                value: rate.to_string(),
                reason: format!(
                    "one sensor period would take {substeps} physics steps of {} s, more than \
                     rhi's limit of {most} (rhi_core::limits::MAX_PHYSICS_STEPS_PER_TICK)",
                    self.physics.dt_s
                ),
            });
        }
        if !(rate.is_finite() && rate > 0.0 && substeps >= 1.0 && (ratio - substeps).abs() < 1e-6) {
            return Err(SimError::Config {
                key: "sensor_rate_hz".to_owned(),
                value: rate.to_string(),
                reason: format!(
                    "the sensor period must be a whole number of physics steps of {} s",
                    self.physics.dt_s
                ),
            });
        }
        for (key, v) in [
            ("noise.joint_sd_rad", self.noise.joint_sd_rad),
            ("noise.pixel_sd_px", self.noise.pixel_sd_px),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SimError::Config {
                    key: key.to_owned(),
                    value: v.to_string(),
                    reason: "must be finite and ≥ 0".to_owned(),
                });
            }
        }
        let miss = self.noise.own_hand_miss_rate;
        if !(0.0..1.0).contains(&miss) {
            return Err(SimError::Config {
                key: "noise.own_hand_miss_rate".to_owned(),
                value: miss.to_string(),
                reason: "must be in [0, 1)".to_owned(),
            });
        }
        Camera::new(self.camera.clone())?;
        self.skin.validate()?;
        let [fx, fy, fz] = self.skin_facing;
        let norm = (fx * fx + fy * fy + fz * fz).sqrt();
        if !(norm.is_finite() && norm > 1e-9) {
            return Err(SimError::Config {
                key: "skin_facing".to_owned(),
                value: format!("{:?}", self.skin_facing),
                reason: "must be a finite non-zero vector".to_owned(),
            });
        }
        self.experimenter.validate()?;
        self.fake_arm.validate()?;
        Ok(())
    }
}

impl World {
    /// Builds the world: loads the arm, places it at its held pose with the motors holding
    /// it, lays the skin, inserts the brush, places the camera and the fake arm.
    pub fn new(config: WorldConfig) -> Result<Self, SimError> {
        config.validate()?;
        let arm = Self::load_arm(&config)?;
        Self::build(config, arm)
    }

    /// The arm of `config`: its URDF (`urdf`, or the project's own UR5) read and checked
    /// against `arm`. [`World::with_arm`] builds worlds from it without reading the file
    /// again (a study reads its URDF once).
    ///
    /// # Errors
    /// Errors of the URDF ([`SimError::Urdf`], naming the file) or of `arm.…`.
    pub fn load_arm(config: &WorldConfig) -> Result<Arm, SimError> {
        match &config.urdf {
            None => Arm::ur5(config.arm.clone()),
            Some(path) => {
                let (robot, _report) = urdf::load_file(path, &ChainSpec::default())?;
                Arm::new(robot, config.arm.clone())
            }
        }
    }

    /// [`World::new`] with an arm already loaded by [`World::load_arm`] from the same
    /// `urdf` and `arm` keys (checked: an arm of another `arm` configuration is a
    /// [`SimError::Config`] naming `arm`).
    ///
    /// # Errors
    /// As [`World::new`].
    pub fn with_arm(config: WorldConfig, arm: Arm) -> Result<Self, SimError> {
        config.validate()?;
        if arm.config() != &config.arm {
            return Err(SimError::Config {
                key: "arm".to_owned(),
                value: format!("{:?}", config.arm),
                reason: "the arm given was built from another `arm` configuration".to_owned(),
            });
        }
        Self::build(config, arm)
    }

    /// The world of a validated `config` and its arm.
    fn build(config: WorldConfig, arm: Arm) -> Result<Self, SimError> {
        let home_q = arm.home_q().to_vec();
        // Built at the held pose with the motors holding it.
        let mut physics = RobotPhysics::new(&arm, &config.physics)?;

        let world_from_forearm = arm.link_pose(FOREARM_LINK, &home_q)?;
        let facing = world_from_forearm.rotation.inverse() * Vector3::from(config.skin_facing);
        let patch = forearm_patch(&arm, facing)?;
        let skin = Skin::new(config.skin.clone(), patch)?;
        let patch = *skin.patch();
        let camera = Camera::new(config.camera.clone())?;
        // The fake arm's place is a condition's; its configuration must still be valid.
        config.fake_arm.validate()?;
        let mut experimenter = Experimenter::new(
            config.experimenter.clone(),
            patch,
            random_stream(config.seed, STREAM_EXPERIMENTER),
        )?;

        let start = brush_pose(
            &to_pose(&physics.link_pose(FOREARM_LINK)?),
            experimenter.real_centre_in_link(0.0),
        );
        let collider = brush_collider(&config.experimenter.stroke, patch.axis);
        // Inserted without refreshing the scene queries: the brush enters the broad phase at
        // the first physics step, before the skin's first sample.
        let (brush, _) = physics
            .world_mut()
            .insert(brush_body().pose(start), collider);
        physics.drive(brush)?;
        // A whole number in [1, MAX_PHYSICS_STEPS_PER_TICK] (checked by `validate`).
        let substeps = (1.0 / config.sensor_rate_hz / config.physics.dt_s).round() as usize;
        Ok(Self {
            visual: VisualEventDetector::new(config.experimenter.visual_speed_threshold_m_s),
            rng_joints: random_stream(config.seed, STREAM_JOINTS),
            rng_own: random_stream(config.seed, STREAM_OWN_HAND),
            rng_miss: random_stream(config.seed, STREAM_OWN_HAND_MISS),
            config,
            physics,
            camera,
            skin,
            experimenter,
            fake_forearm_rotation: world_from_forearm.rotation,
            brush,
            home_q,
            substeps,
            step: 0,
            tick: 0,
            tactile: TactileEventDetector::default(),
            synchrony: SynchronyTracker::default(),
            events: Vec::new(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// The real arm's kinematics.
    pub fn arm(&self) -> &Arm {
        self.physics.arm()
    }

    /// The rapier simulation of the arm (and the brush).
    pub fn physics(&self) -> &RobotPhysics {
        &self.physics
    }

    /// The rapier simulation, mutable (e.g. to add obstacles). Stepping it directly moves
    /// physics time without the sensors, the skin or the brush following: use
    /// [`World::tick`] for a trial.
    pub fn physics_mut(&mut self) -> &mut RobotPhysics {
        &mut self.physics
    }

    /// The head camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The skin.
    pub fn skin(&self) -> &Skin {
        &self.skin
    }

    /// The skin, mutable (e.g. [`Skin::set_ray_culling`]). Its filter state is the
    /// world's: resetting it mid-trial changes the stream.
    pub fn skin_mut(&mut self) -> &mut Skin {
        &mut self.skin
    }

    /// The experimenter (schedule and stroke path).
    pub fn experimenter(&self) -> &Experimenter {
        &self.experimenter
    }

    /// The held configuration of the real arm (all chain joints), rad.
    pub fn home_q(&self) -> &[f64] {
        &self.home_q
    }

    /// The held configuration of the estimated joints (the true x of a trial), rad.
    pub fn home_x(&self) -> Vec<f64> {
        self.physics.arm().home_x()
    }

    /// World time, s.
    pub fn time_s(&self) -> f64 {
        self.step as f64 * self.config.physics.dt_s
    }

    /// Sensor period Δt, s.
    pub fn sensor_period_s(&self) -> f64 {
        self.substeps as f64 * self.config.physics.dt_s
    }

    /// Physics steps per tick.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// The touch log of `events`, this world's touch events (a whole trial's), with the
    /// experimenter's schedule of the seen strokes.
    #[must_use]
    pub fn touch_log(&self, events: Vec<TouchEvent>) -> crate::perception::TouchLog {
        crate::perception::TouchLog::new(
            events,
            self.experimenter.schedule().visual_starts_s(),
            self.config.experimenter.stroke.period_s,
        )
    }

    /// The world time of the last physics step of the next tick, s (the brushes are placed
    /// at every physics step's time).
    fn next_tick_end_s(&self) -> f64 {
        (self.step + self.substeps as u64) as f64 * self.config.physics.dt_s
    }

    /// Whether this world, stopped at `stop_s` now ([`World::stopped_at`]), is still the
    /// world built with that stop after one more tick: the next tick places no brush at
    /// or after the time their paths part ([`Experimenter::paths_part_at`]).
    pub(crate) fn next_tick_shared_with_stop(&mut self, stop_s: f64) -> bool {
        self.next_tick_end_s() < self.experimenter.paths_part_at(stop_s)
    }

    /// A copy of this world whose experimenter stops stroking at `stop_s`
    /// (`experimenter.stop_s`): from here on the world built with that stop, as long as
    /// every tick so far was [`World::next_tick_shared_with_stop`].
    ///
    /// # Errors
    /// [`SimError::Config`] naming `experimenter.stop_s` if it is invalid (before
    /// `experimenter.start_s`, not finite).
    pub(crate) fn stopped_at(&self, stop_s: f64) -> Result<Self, SimError> {
        let mut experimenter_config = self.config.experimenter.clone();
        experimenter_config.stop_s = Some(stop_s);
        experimenter_config.validate()?;
        let mut world = self.clone();
        world.config.experimenter = experimenter_config;
        world.experimenter.stop_at(stop_s);
        Ok(world)
    }

    /// Advances one sensor period and reads the sensors.
    pub fn tick(&mut self) -> Result<Tick, SimError> {
        let dt = self.config.physics.dt_s;
        // The seen brush moves on the fake forearm, which is the real forearm translated
        // (SPEC.md §3): its velocity, and so the visual touch events, depend only on the
        // forearm's orientation. They are detected on the brush's offset from the fake
        // forearm's origin, so the stream is the same (bit for bit) wherever the fake arm
        // stands; a fake arm's view adds its origin back.
        let rotation = self.fake_forearm_rotation;
        let stroke_dir = rotation * Vector3::from(self.skin.patch().axis);
        let stroke_dir = [stroke_dir.x, stroke_dir.y, stroke_dir.z];
        let fake_present = self.config.fake_arm.present;
        self.events.clear();
        let mut seen_brush_offset = [0.0; 3];
        for _ in 0..self.substeps {
            let t = (self.step + 1) as f64 * dt;
            // The experimenter follows the forearm where it is.
            let forearm = to_pose(&self.physics.link_pose(FOREARM_LINK)?);
            let target = brush_pose(&forearm, self.experimenter.real_centre_in_link(t));
            self.physics.step_driving(Some((self.brush, target)));
            self.step += 1;
            let forearm = to_pose(&self.physics.link_pose(FOREARM_LINK)?);
            self.skin
                .sample(&self.physics.world().query_pipeline(), &forearm, dt)?;
            let offset = rotation * Vector3::from(self.experimenter.visual_centre_in_link(t));
            seen_brush_offset = [offset.x, offset.y, offset.z];
            if fake_present
                && let Some(e) = self
                    .visual
                    .update(t, [offset.x, offset.y, offset.z], stroke_dir)
            {
                self.synchrony.record(&e);
                self.events.push(e);
            }
            if let Some(e) = self.tactile.update(t, self.skin.is_active()) {
                self.synchrony.record(&e);
                self.events.push(e);
            }
        }
        self.tick += 1;
        self.read_sensors(seen_brush_offset)
    }

    fn read_sensors(&mut self, seen_brush_offset_m: [f64; 3]) -> Result<Tick, SimError> {
        let arm = self.physics.arm();
        let q = self.physics.joint_angles();
        let x = arm.x_from_q(&q)?;
        let sd = self.config.noise.joint_sd_rad;
        let joints_rad: Vec<f64> = x
            .iter()
            .map(|&xi| {
                let e: f64 = StandardNormal.sample(&mut self.rng_joints);
                xi + sd * e
            })
            .collect();
        let px = self.config.noise.pixel_sd_px;
        let hand = arm.end_effector(&q)?;
        let hand_projection = self.camera.project(&hand);
        let mut own_observed = self.camera.observe(&hand, px, &mut self.rng_own);
        let miss = self.config.noise.own_hand_miss_rate;
        if miss > 0.0 && own_observed.is_some() {
            let u: f64 = rand::distr::StandardUniform.sample(&mut self.rng_miss);
            if u < miss {
                own_observed = None;
            }
        }
        let brush = self
            .physics
            .world()
            .bodies
            .get(self.brush)
            .map_or([f64::NAN; 3], |b| {
                let t = b.translation();
                [f64::from(t.x), f64::from(t.y), f64::from(t.z)]
            });
        let sensations = Sensations {
            joints_rad,
            own_hand: own_observed.map(|p| self.camera.pixel_to_normalised(p)),
            touch: self.skin.touch(),
            // What the robot sees of a fake arm is a condition's view's.
            seen_touch: None,
            synchrony_s: self.synchrony.synchrony_s(),
        };
        let truth = GroundTruth {
            joints_rad: q,
            estimated_joints_rad: x,
            end_effector_m: arr(&hand),
            end_effector_px: hand_projection
                .visible
                .is_visible()
                .then_some(hand_projection.pixel_uv),
            own_hand_observed_px: own_observed,
            fake_end_effector_m: None,
            fake_end_effector_px: None,
            fake_hand_observed_px: None,
            proximity: self.skin.proximity().to_vec(),
            touch_events: self.events.clone(),
            real_brush_m: brush,
            seen_brush_offset_m,
            visual_onset_s: self.synchrony.visual_onset_s(),
            tactile_onset_s: self.synchrony.tactile_onset_s(),
        };
        Ok(Tick {
            index: self.tick,
            time_s: self.time_s(),
            sensations,
            truth,
        })
    }

    /// Runs `n` ticks.
    ///
    /// # Errors
    /// [`rhi_core::CoreError::TooLarge`] (before anything runs) when `n` ticks would take
    /// more than [`rhi_core::limits::MAX_RESULT_BYTES`]; an error of [`World::tick`].
    pub fn run(&mut self, n: usize) -> Result<Vec<Tick>, SimError> {
        Self::check_run(n)?;
        (0..n).map(|_| self.tick()).collect()
    }

    /// Whether `n` ticks may be held in memory ([`World::run`]'s check).
    ///
    /// # Errors
    /// [`rhi_core::CoreError::TooLarge`] above [`rhi_core::limits::MAX_RESULT_BYTES`].
    pub fn check_run(n: usize) -> Result<(), SimError> {
        rhi_core::limits::check_result(
            "World.run(n): the ticks",
            n as u64,
            std::mem::size_of::<Tick>() as u64,
        )?;
        Ok(())
    }
}
