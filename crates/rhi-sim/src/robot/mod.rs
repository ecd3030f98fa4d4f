//! The robot: a UR5 arm loaded from URDF (SPEC.md §3, "Arm").
//!
//! - [`urdf`]: the loader, the only module of the project that touches urdf-rs. It turns a
//!   URDF file into a [`Robot`]: the serial chain from the root link to the end-effector
//!   link, every link frame hanging off it by fixed joints, inertias and primitive
//!   collision shapes (meshes fall back to primitives, with a warning in [`LoadReport`]).
//! - [`kinematics`]: forward kinematics of any link frame, the end-effector point and its
//!   Jacobian, the configuration of which joints are estimated ([`ArmConfig`], [`Arm`]),
//!   and the DH model of the UR5 used as an independent check.
//! - [`physics`]: the arm as a rapier multibody with joint motors ([`RobotPhysics`]).
//!
//! # Frames
//!
//! All kinematics is in f64 with nalgebra. A [`Robot`] computes poses in its root link
//! frame (`base_link` for the UR5); an [`Arm`] places the root in the world with
//! [`ArmConfig::base_xyz_m`] / [`ArmConfig::base_rpy_rad`]. The world frame of rhi is
//! z up, x forward (away from the robot), z = 0 on the table top. In the UR5 URDFs
//! (the project's and ROS-Industrial's) the DH base frame is `base_link_inertia` (and
//! `base`), rotated by π about z relative to `base_link`; `tool0` is the DH frame 6.

pub mod kinematics;
pub mod physics;
pub mod urdf;

use std::path::PathBuf;

use nalgebra::{Isometry3, Matrix3, Unit, Vector3};

pub use kinematics::{Arm, ArmConfig, DhJoint, UR5_DH};
pub use physics::{ARM_GROUP, PhysicsOptions, RobotPhysics, arm_interaction_groups, exclude_arm};
pub use urdf::{ChainSpec, LoadReport, UrdfWarning, UrdfWarningKind};

/// The six joint names of the UR5, root to tip, as in every UR5 URDF.
pub const UR5_JOINTS: [&str; 6] = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
];

/// The link of the UR5 that carries the skin (SPEC.md §3, "Skin": 117 cells on the forearm).
pub const FOREARM_LINK: &str = "forearm_link";

/// The end-effector link of the UR5 (the tool flange frame, DH frame 6).
pub const UR5_END_EFFECTOR: &str = "tool0";

/// The project's own UR5 URDF (`crates/rhi-sim/assets/ur5.urdf`), compiled in so that the
/// default robot never depends on the working directory.
pub const UR5_URDF: &str = include_str!("../../assets/ur5.urdf");

/// A primitive collision shape, in the URDF's conventions (cylinders and capsules along
/// the z axis of their origin frame, `length` without the capsule's caps).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A box with these full side lengths along x, y, z (m).
    Box {
        /// Full side lengths (m).
        size_m: [f64; 3],
    },
    /// A cylinder along z, centred on its origin.
    Cylinder {
        /// Radius (m).
        radius_m: f64,
        /// Full length along z (m).
        length_m: f64,
    },
    /// A capsule along z, centred on its origin: a cylinder of `length_m` with two caps.
    Capsule {
        /// Radius (m).
        radius_m: f64,
        /// Length of the cylindrical part along z (m).
        length_m: f64,
    },
    /// A sphere centred on its origin.
    Sphere {
        /// Radius (m).
        radius_m: f64,
    },
}

/// One collision primitive of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct Collision {
    /// Pose of the shape in its link frame.
    pub link_from_shape: Isometry3<f64>,
    /// The shape.
    pub shape: Shape,
    /// `Some(filename)` when the URDF gave a mesh and this primitive replaces it.
    pub replaces_mesh: Option<String>,
}

/// Mass properties of a link, as in the URDF `<inertial>` element.
#[derive(Debug, Clone, PartialEq)]
pub struct Inertial {
    /// Mass (kg).
    pub mass_kg: f64,
    /// Pose of the inertial frame (centre of mass, inertia axes) in the link frame.
    pub link_from_inertial: Isometry3<f64>,
    /// Inertia tensor about the centre of mass, in the inertial frame (kg m²).
    pub inertia_kg_m2: Matrix3<f64>,
}

/// A link of the robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// Name, as in the URDF.
    pub name: String,
    /// Index into [`Robot::joints`] of the joint whose child this link is (`None` for the root).
    pub parent_joint: Option<usize>,
    /// Mass properties, `None` when the URDF gives none (or a zero mass).
    pub inertial: Option<Inertial>,
    /// Collision primitives, in the link frame.
    pub collisions: Vec<Collision>,
}

/// The kind of motion of a joint. Floating and planar joints are rejected by the loader.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rigid connection.
    Fixed,
    /// Rotation about the axis, within limits (rad).
    Revolute,
    /// Rotation about the axis without limits (rad).
    Continuous,
    /// Translation along the axis, within limits (m).
    Prismatic,
}

impl JointKind {
    /// Whether the joint has one degree of freedom (every kind but `Fixed`).
    pub fn is_movable(self) -> bool {
        !matches!(self, JointKind::Fixed)
    }
}

/// A joint of the robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Name, as in the URDF.
    pub name: String,
    /// Kind of motion.
    pub kind: JointKind,
    /// Index into [`Robot::links`] of the parent link.
    pub parent: usize,
    /// Index into [`Robot::links`] of the child link.
    pub child: usize,
    /// Pose of the joint frame in the parent link frame (the URDF `<origin>`); the child
    /// link frame is this frame moved by the joint value.
    pub parent_from_joint: Isometry3<f64>,
    /// Axis of motion in the joint (= child) frame, unit length.
    pub axis: Unit<Vector3<f64>>,
    /// Position limits `[lower, upper]` (rad or m); `None` for continuous and fixed joints.
    pub limits: Option<[f64; 2]>,
    /// Maximum effort (N m or N); infinite when the URDF gives none.
    pub effort: f64,
    /// Maximum speed (rad/s or m/s); infinite when the URDF gives none.
    pub velocity: f64,
}

/// A robot loaded from URDF: a serial chain of movable joints from the root link to the
/// end-effector link, with every link frame attached to it by fixed joints.
///
/// Built by [`urdf::load_file`] / [`urdf::load_str`]; its kinematics are in
/// [`kinematics`]. Joint vectors (`q`) always list the chain's movable joints in chain
/// order ([`Robot::joint_names`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    pub(crate) name: String,
    pub(crate) source: PathBuf,
    /// Links, parents before children; index 0 is the root.
    pub(crate) links: Vec<Link>,
    pub(crate) joints: Vec<Joint>,
    /// Indices into `joints` of the movable joints of the chain, root to tip.
    pub(crate) chain: Vec<usize>,
    /// For every joint: its index in `chain` if movable.
    pub(crate) chain_index: Vec<Option<usize>>,
    pub(crate) end_effector: usize,
    /// What the loader substituted or dropped when building it.
    pub(crate) load_report: LoadReport,
}

impl Robot {
    /// The robot's name (URDF `<robot name>`).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// What the loader substituted or dropped when it built this robot from its URDF
    /// (the [`LoadReport`] that [`urdf::load_file`] also returns).
    pub fn load_report(&self) -> &LoadReport {
        &self.load_report
    }

    /// The URDF file it came from (`<string>` for in-memory text).
    pub fn source(&self) -> &std::path::Path {
        &self.source
    }

    /// All kept links, parents before children; index 0 is the root link.
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// All kept joints (fixed and movable).
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The number of movable joints of the chain (6 for the UR5): the length of every `q`.
    pub fn dof(&self) -> usize {
        self.chain.len()
    }

    /// The movable joints of the chain, root to tip: the meaning of each entry of `q`.
    pub fn chain_joints(&self) -> impl Iterator<Item = &Joint> {
        self.chain.iter().map(|&j| &self.joints[j])
    }

    /// The names of the movable joints of the chain, root to tip.
    pub fn joint_names(&self) -> Vec<&str> {
        self.chain_joints().map(|j| j.name.as_str()).collect()
    }

    /// Index in `q` of the movable chain joint with this name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.chain_joints().position(|j| j.name == name)
    }

    /// Index into [`Robot::links`] of the link with this name.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// The link with this name, or [`crate::SimError::UnknownFrame`].
    pub fn link(&self, name: &str) -> Result<&Link, crate::SimError> {
        self.link_index(name)
            .map(|i| &self.links[i])
            .ok_or_else(|| self.unknown("link", name))
    }

    /// The root link (`base_link` for the UR5).
    pub fn root_link(&self) -> &Link {
        &self.links[0]
    }

    /// The end-effector link (`tool0` by default).
    pub fn end_effector_link(&self) -> &Link {
        &self.links[self.end_effector]
    }

    /// Index into [`Robot::links`] of the end-effector link.
    pub fn end_effector_index(&self) -> usize {
        self.end_effector
    }

    pub(crate) fn unknown(&self, kind: &'static str, name: &str) -> crate::SimError {
        crate::SimError::UnknownFrame {
            robot: self.name.clone(),
            kind,
            name: name.to_owned(),
        }
    }

    pub(crate) fn check_dof(&self, what: &'static str, got: usize) -> Result<(), crate::SimError> {
        if got == self.dof() {
            Ok(())
        } else {
            Err(crate::SimError::JointCount {
                what,
                expected: self.dof(),
                got,
            })
        }
    }
}
