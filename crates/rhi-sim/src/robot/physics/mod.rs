//! The arm as a rapier multibody driven by joint motors (SPEC.md §3 "Arm").
//!
//! [`RobotPhysics::new`] builds one rigid body per movable chain link (links attached by
//! fixed joints are merged into their parent's body), a fixed base body at the arm's
//! world pose, reduced-coordinate multibody joints with the URDF's limits, and a position
//! motor on every joint. The colliders are the URDF's primitives; they belong to
//! [`ARM_GROUP`] and do not collide with one another (no self-collision), while anything
//! with rapier's default groups (a brush, a table) collides with them.
//!
//! Rapier works in f32 with glam types; everything public here is f64 nalgebra, and the
//! conversions happen only in `convert`. The rapier world itself is reachable through
//! [`RobotPhysics::world`] / [`RobotPhysics::world_mut`] so the skin can ray-cast and the
//! experimenter can add a brush collider; [`exclude_arm`] is the query filter that skips
//! the arm's own colliders.
//!
//! World frame: z up, gravity along −z (SPEC.md §3 does not fix it; see [`PhysicsOptions`]).
//!
//! - `build`: [`RobotPhysics::new`], in steps: the bodies (links merged along fixed
//!   joints, mass properties), the colliders, the multibody joints with their motors;
//! - `run`: the controller and the simulation (targets, interpolation, motors, steps),
//!   the joint readings, and teleporting the arm to a configuration;
//! - this file: the options, the collision groups, and the accessors of the built arm.

mod build;
mod convert;
mod run;
mod velocity;

use std::fmt;

use nalgebra::Isometry3;
use rapier3d::dynamics::{MultibodyJointHandle, RigidBodyHandle};
use rapier3d::geometry::{ColliderHandle, Group, InteractionGroups, InteractionTestMode};
use rapier3d::pipeline::{PhysicsWorld, QueryFilter};
use serde::{Deserialize, Serialize};

use super::{Arm, FOREARM_LINK};
use crate::SimError;
use convert::from_pose;

/// The collision group of the arm's colliders. They collide with every group but this one
/// (so the arm never collides with itself); rapier's default colliders (group 1) collide
/// with the arm.
pub const ARM_GROUP: Group = Group::GROUP_2;

/// The interaction groups of the arm's colliders: member of [`ARM_GROUP`], filter = all
/// other groups.
pub fn arm_interaction_groups() -> InteractionGroups {
    InteractionGroups::new(
        ARM_GROUP,
        Group::ALL.difference(ARM_GROUP),
        InteractionTestMode::And,
    )
}

/// A scene-query filter that ignores the arm's own colliders (for the skin's ray casts
/// from the forearm surface outwards).
pub fn exclude_arm<'a>() -> QueryFilter<'a> {
    QueryFilter::default().groups(InteractionGroups::new(
        Group::ALL,
        Group::ALL.difference(ARM_GROUP),
        InteractionTestMode::And,
    ))
}

/// Options of the rigid-body simulation of the arm. Every field has a default.
///
/// The arm is position-controlled like a real UR5: the controller compensates gravity
/// ([`PhysicsOptions::gravity_compensation`]), interpolates the commanded targets with a
/// trapezoidal velocity profile ([`PhysicsOptions::max_speed_rad_s`],
/// [`PhysicsOptions::max_accel_rad_s2`]) and rapier's joint motors track the interpolated
/// position and velocity (a PD law with gains `motor_stiffness`, `motor_damping`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicsOptions {
    /// Physics time step (s). Default 0.005 (200 Hz: 10 steps per 20 Hz sensor tick).
    pub dt_s: f64,
    /// Gravity along world −z (m/s²) for everything in the world; 0 turns it off.
    /// Default 9.81.
    pub gravity_m_s2: f64,
    /// The controller cancels gravity on the arm's links (their gravity scale is 0), as
    /// the UR5 controller's gravity compensation does, so the motors track without droop.
    /// Default true. Without it, the default motors droop by about 1e-2 rad.
    pub gravity_compensation: bool,
    /// Motor stiffness k of rapier's acceleration-based position motors (1/s²: joint
    /// acceleration per radian of error, scaled by the joint's effective inertia).
    /// Default 1e4 (natural frequency √k = 100 rad/s). Setting both k and c to 0 removes
    /// the motors (a rapier motor with both zero is a brake).
    pub motor_stiffness: f64,
    /// Motor damping c (1/s). Default 200 (critical damping 2√k).
    pub motor_damping: f64,
    /// Cap every motor's torque at the URDF `effort` (150 N m for the UR5's large joints,
    /// 28 N m for the wrists). Default true.
    pub effort_limits: bool,
    /// Speed limit of the target interpolation (rad/s, or m/s for prismatic joints);
    /// ≤ 0: none. Default 1.05, the UR `movej` default. Without interpolation a large
    /// target step saturates the effort caps and the stiff motors overshoot.
    pub max_speed_rad_s: f64,
    /// Acceleration limit of the target interpolation (rad/s²); ≤ 0: none.
    /// Default 1.4, the UR `movej` default.
    pub max_accel_rad_s2: f64,
    /// Velocity-solver iterations per step. Default 4 (rapier's default).
    pub solver_iterations: usize,
    /// Holding: while the arm holds still, skip rapier's integration. A step is skipped
    /// when the last [`HOLD_AFTER_STEPS`] steps left every joint coordinate and velocity
    /// bit for bit as they were, the motors' commanded positions do not move, and the
    /// rapier world holds nothing but the arm and the kinematic bodies its owner drives
    /// (the brush, which does not collide with the arm). Rapier's step is then a fixed
    /// point, so skipping it changes no number (`tests/world_stream.rs` compares streams
    /// with holding on and off bit for bit); kinematic bodies still move and the scene
    /// queries follow them. Anything else changes the rule: new targets, a teleport, or
    /// any body or collider added through [`RobotPhysics::world_mut`]. Default true.
    pub holding: bool,
}

impl PhysicsOptions {
    /// Checks the options rapier cannot run with.
    ///
    /// # Errors
    /// [`SimError::Config`] naming the key `physics.<field>`.
    pub fn validate(&self) -> Result<(), SimError> {
        build::check_options(self)
    }
}

impl Default for PhysicsOptions {
    fn default() -> Self {
        Self {
            dt_s: 0.005,
            gravity_m_s2: 9.81,
            gravity_compensation: true,
            motor_stiffness: 1.0e4,
            motor_damping: 200.0,
            effort_limits: true,
            max_speed_rad_s: 1.05,
            max_accel_rad_s2: 1.4,
            solver_iterations: 4,
            holding: true,
        }
    }
}

impl PhysicsOptions {
    /// Whether the joints have motors (`motor_stiffness` or `motor_damping` non-zero).
    pub fn motors_on(&self) -> bool {
        self.motor_stiffness > 0.0 || self.motor_damping > 0.0
    }
}

/// The simulated arm: a rapier world holding the arm's multibody, its motors and colliders.
pub struct RobotPhysics {
    world: PhysicsWorld,
    arm: Arm,
    options: PhysicsOptions,
    /// One rapier body per movable link (index 0: the fixed base).
    bodies: Vec<RigidBodyHandle>,
    /// Per link of the robot: (body index, `body_from_link`).
    link_body: Vec<(usize, Isometry3<f64>)>,
    /// Per link of the robot: its colliders.
    link_colliders: Vec<Vec<ColliderHandle>>,
    /// Per chain joint: the multibody joint (its handle is the child body's).
    joints: Vec<MultibodyJointHandle>,
    /// Per chain joint: whether it is prismatic (its coordinate is linear).
    prismatic: Vec<bool>,
    /// What the user asked for ([`RobotPhysics::set_targets`]).
    targets: Vec<f64>,
    /// The interpolated position and velocity the motors track now.
    commanded: Vec<f64>,
    commanded_velocity: Vec<f64>,
    /// Velocity control (`velocity`): the joint-velocity command, or `None` under
    /// position control; and whether the arm is clamped.
    velocity: Option<Vec<f64>>,
    clamped: bool,
    time_s: f64,
    warnings: Vec<String>,
    /// The holding rule's state ([`PhysicsOptions::holding`]).
    hold: Hold,
}

/// Physics steps that must leave the arm bit for bit unchanged before the simulation
/// holds it ([`PhysicsOptions::holding`]).
pub const HOLD_AFTER_STEPS: u32 = 2;

/// What [`PhysicsOptions::holding`] keeps between steps.
#[derive(Debug, Clone, Default)]
struct Hold {
    /// Consecutive rapier steps that left the arm's coordinates and velocities unchanged.
    still_steps: u32,
    /// Kinematic bodies the owner drives (e.g. the brush): holding allows them, and the
    /// number of colliders they carry.
    driven: Vec<RigidBodyHandle>,
    driven_colliders: usize,
    /// The arm's state after the last step, as bits, and a buffer for the next one.
    bits: Vec<u32>,
    scratch: Vec<u32>,
    /// Steps skipped since the simulation was built.
    held_steps: u64,
}

/// A copy of the simulation: every body, collider, joint, contact and island as they are,
/// and rapier's pipelines new (they hold workspace only, rebuilt at every step), so the
/// copy steps exactly as the original would.
impl Clone for RobotPhysics {
    fn clone(&self) -> Self {
        let w = &self.world;
        let mut world = PhysicsWorld::new();
        world.gravity = w.gravity;
        world.integration_parameters = w.integration_parameters;
        world.islands = w.islands.clone();
        world.broad_phase = w.broad_phase.clone();
        world.narrow_phase = w.narrow_phase.clone();
        world.bodies = w.bodies.clone();
        world.colliders = w.colliders.clone();
        world.impulse_joints = w.impulse_joints.clone();
        world.multibody_joints = w.multibody_joints.clone();
        world.soft_bodies = w.soft_bodies.clone();
        world.ccd_solver = w.ccd_solver.clone();
        Self {
            world,
            arm: self.arm.clone(),
            options: self.options.clone(),
            bodies: self.bodies.clone(),
            link_body: self.link_body.clone(),
            link_colliders: self.link_colliders.clone(),
            joints: self.joints.clone(),
            prismatic: self.prismatic.clone(),
            targets: self.targets.clone(),
            commanded: self.commanded.clone(),
            commanded_velocity: self.commanded_velocity.clone(),
            velocity: self.velocity.clone(),
            clamped: self.clamped,
            time_s: self.time_s,
            warnings: self.warnings.clone(),
            hold: self.hold.clone(),
        }
    }
}

impl fmt::Debug for RobotPhysics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RobotPhysics")
            .field("robot", &self.arm.robot().name())
            .field("options", &self.options)
            .field("time_s", &self.time_s)
            .field("targets", &self.targets)
            .field("bodies", &self.bodies.len())
            .field("colliders", &self.world.colliders.len())
            .finish_non_exhaustive()
    }
}

impl RobotPhysics {
    /// The arm (kinematics and configuration) this simulation was built from.
    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// The options it was built with.
    pub fn options(&self) -> &PhysicsOptions {
        &self.options
    }

    /// Warnings from building (e.g. a massless link given a default mass).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Simulated time since construction (s).
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The physics step (s).
    pub fn dt_s(&self) -> f64 {
        self.options.dt_s
    }

    /// World pose of a link (`world_from_link`) as simulated.
    pub fn link_pose(&self, link: &str) -> Result<Isometry3<f64>, SimError> {
        let robot = self.arm.robot();
        let index = robot
            .link_index(link)
            .ok_or_else(|| robot.unknown("link", link))?;
        Ok(self.link_pose_by_index(index))
    }

    fn link_pose_by_index(&self, index: usize) -> Isometry3<f64> {
        let (b, body_from_link) = self.link_body[index];
        from_pose(self.world.bodies[self.bodies[b]].position()) * body_from_link
    }

    /// World pose of every link as simulated, indexed like [`super::Robot::links`].
    pub fn link_poses(&self) -> Vec<Isometry3<f64>> {
        (0..self.link_body.len())
            .map(|l| self.link_pose_by_index(l))
            .collect()
    }

    /// The rapier body carrying a link (links attached by fixed joints share their
    /// parent's body).
    pub fn body(&self, link: &str) -> Result<RigidBodyHandle, SimError> {
        let robot = self.arm.robot();
        let index = robot
            .link_index(link)
            .ok_or_else(|| robot.unknown("link", link))?;
        Ok(self.bodies[self.link_body[index].0])
    }

    /// The colliders of a link (empty for frames without geometry, e.g. `tool0`).
    pub fn colliders(&self, link: &str) -> Result<&[ColliderHandle], SimError> {
        let robot = self.arm.robot();
        let index = robot
            .link_index(link)
            .ok_or_else(|| robot.unknown("link", link))?;
        Ok(&self.link_colliders[index])
    }

    /// The collider of the forearm (`forearm_link`), where the skin lives.
    pub fn forearm_collider(&self) -> Result<ColliderHandle, SimError> {
        self.colliders(FOREARM_LINK)?
            .first()
            .copied()
            .ok_or_else(|| SimError::Physics {
                robot: self.arm.robot().name().to_owned(),
                reason: format!("link \"{FOREARM_LINK}\" has no collider"),
            })
    }

    /// Every collider of the arm.
    pub fn arm_colliders(&self) -> impl Iterator<Item = ColliderHandle> + '_ {
        self.link_colliders.iter().flatten().copied()
    }

    /// The rapier world (bodies, colliders, broad phase for scene queries).
    pub fn world(&self) -> &PhysicsWorld {
        &self.world
    }

    /// The rapier world, mutable: add colliders (a brush), bodies, or step it yourself.
    /// Stepping through [`RobotPhysics::step`] keeps [`RobotPhysics::time_s`] right.
    /// Holding ([`PhysicsOptions::holding`]) starts over: the arm must again be seen
    /// still, and a body or collider added here stops it for good.
    pub fn world_mut(&mut self) -> &mut PhysicsWorld {
        self.hold.still_steps = 0;
        &mut self.world
    }

    /// Declares `body` (kinematic, position-based) as driven by the owner through
    /// [`RobotPhysics::step_driving`]: holding allows it in the world.
    ///
    /// # Errors
    /// [`SimError::Physics`] if `body` is not a kinematic position-based body of this
    /// world.
    pub fn drive(&mut self, body: RigidBodyHandle) -> Result<(), SimError> {
        let Some(b) = self.world.bodies.get(body) else {
            return Err(self.physics_error("the driven body is not in the world"));
        };
        if !b.is_kinematic() {
            return Err(self.physics_error("a driven body must be kinematic"));
        }
        if !self.hold.driven.contains(&body) {
            self.hold.driven.push(body);
            self.hold.driven_colliders += b.colliders().len();
        }
        Ok(())
    }

    /// Physics steps skipped by holding since the simulation was built.
    pub fn held_steps(&self) -> u64 {
        self.hold.held_steps
    }

    fn physics_error(&self, reason: &str) -> SimError {
        SimError::Physics {
            robot: self.arm.robot().name().to_owned(),
            reason: reason.to_owned(),
        }
    }
}
