//! Forward kinematics of the arm (SPEC.md §3 "Arm", §4 "Drift").
//!
//! - [`Robot::link_poses`], [`Robot::link_pose`], [`Robot::point_jacobian`]: any link frame
//!   and the positional Jacobian of any point, for a full joint vector `q` (one value per
//!   movable chain joint, root frame).
//! - [`ArmConfig`] / [`Arm`]: the robot placed in the world, which joints are estimated
//!   (the paper's x: shoulder_pan, shoulder_lift, elbow) and the fixed pose of the others;
//!   the end-effector point and its Jacobian with respect to the estimated joints.
//! - [`UR5_DH`], [`dh_forward`]: the published DH model of the UR5, an independent check
//!   of the URDF kinematics.
//!
//! # DH and URDF frames of the UR5
//!
//! The DH model gives frame 6 in the DH base frame. In the project's URDF and in the
//! ROS-Industrial `ur5.urdf`, the DH base frame is the link `base_link_inertia` (also
//! `base`), which is `base_link` rotated by π about z, and frame 6 is `wrist_3_link` =
//! `tool0` (the flange frame `flange` differs by a rotation only). So
//!
//! `base_link_from_tool0(q) = Rz(π) · dh_forward(UR5_DH, q)`, see [`ur5_dh_base_link_from_tool0`].
//!
//! The intermediate links are not DH frames: link i (`shoulder_link` … `wrist_3_link`) is
//! DH frame i−1 moved by Rz(θ_i) Tz(d_i), i.e. DH frame i before its Tx(a_i) Rx(α_i). The
//! joint axis of joint i is the z axis of link i; with a6 = α6 = 0, link 6 is DH frame 6.
//!
//! The old ur_description `ee_link` is not frame 6: it is frame 6 rotated so that its x
//! points out of the flange; its origin is the same point.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

use nalgebra::{Isometry3, Matrix3xX, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::{JointKind, Robot, UR5_JOINTS};
use crate::SimError;

impl Robot {
    /// The transform of one joint's motion: `joint frame → child link frame` for value `v`
    /// (rad for revolute/continuous, m for prismatic).
    fn joint_motion(&self, joint: usize, v: f64) -> Isometry3<f64> {
        let j = &self.joints[joint];
        match j.kind {
            JointKind::Fixed => Isometry3::identity(),
            JointKind::Revolute | JointKind::Continuous => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&j.axis, v),
            ),
            JointKind::Prismatic => Isometry3::from_parts(
                Translation3::from(j.axis.into_inner() * v),
                UnitQuaternion::identity(),
            ),
        }
    }

    /// The parent-from-child transform of joint `joint` at configuration `q`.
    fn joint_transform(&self, joint: usize, q: &[f64]) -> Isometry3<f64> {
        self.joint_transform_with(joint, |k| q[k])
    }

    /// [`Robot::joint_transform`] with chain joint k at `value(k)`.
    fn joint_transform_with(&self, joint: usize, value: impl Fn(usize) -> f64) -> Isometry3<f64> {
        let v = self.chain_index[joint].map_or(0.0, value);
        self.joints[joint].parent_from_joint * self.joint_motion(joint, v)
    }

    /// Pose of every link in the root link frame (`root_from_link`), indexed like
    /// [`Robot::links`], for the full joint vector `q` ([`Robot::dof`] values, chain order).
    pub fn link_poses(&self, q: &[f64]) -> Result<Vec<Isometry3<f64>>, SimError> {
        self.check_dof("joint vector", q.len())?;
        let mut poses = Vec::with_capacity(self.links.len());
        for link in &self.links {
            let pose = match link.parent_joint {
                None => Isometry3::identity(),
                // Parents come before children, so the parent's pose is already there.
                Some(j) => poses[self.joints[j].parent] * self.joint_transform(j, q),
            };
            poses.push(pose);
        }
        Ok(poses)
    }

    /// Pose of one link in the root link frame (`root_from_link`) at `q`.
    pub fn link_pose(&self, link: &str, q: &[f64]) -> Result<Isometry3<f64>, SimError> {
        self.check_dof("joint vector", q.len())?;
        let index = self
            .link_index(link)
            .ok_or_else(|| self.unknown("link", link))?;
        Ok(self.link_pose_by_index(index, q))
    }

    pub(crate) fn link_pose_by_index(&self, index: usize, q: &[f64]) -> Isometry3<f64> {
        self.walk(index, Isometry3::identity(), |k| q[k], |_| false)
            .0
    }

    /// The walk of [`Robot::link_pose_by_index`] from link `index` toward the root,
    /// starting from `pose` (what the walk had accumulated on reaching that link), chain
    /// joint k at `value(k)`, up to the root or to the first joint whose chain index
    /// `stops` the walk: the pose accumulated and the link reached. A walk stopped there and
    /// resumed from its result gives the same bits as the whole walk.
    fn walk(
        &self,
        mut index: usize,
        mut pose: Isometry3<f64>,
        value: impl Fn(usize) -> f64,
        stops: impl Fn(usize) -> bool,
    ) -> (Isometry3<f64>, usize) {
        while let Some(j) = self.links[index].parent_joint {
            if self.chain_index[j].is_some_and(&stops) {
                break;
            }
            pose = self.joint_transform_with(j, &value) * pose;
            index = self.joints[j].parent;
        }
        (pose, index)
    }

    /// The point `point_in_link` of link `link` in the root frame and its positional
    /// Jacobian ∂p/∂q (3 × [`Robot::dof`]; columns of joints not between the root and
    /// the link are zero). Revolute columns are `axis × (p − joint origin)`, prismatic
    /// columns the axis, all in the root frame.
    pub fn point_jacobian(
        &self,
        link: usize,
        point_in_link: &Point3<f64>,
        q: &[f64],
    ) -> Result<(Point3<f64>, Matrix3xX<f64>), SimError> {
        self.check_dof("joint vector", q.len())?;
        if link >= self.links.len() {
            return Err(self.unknown("link", &format!("#{link}")));
        }
        // Joints on the path, tip to root, then walk root to tip accumulating frames.
        let mut path = Vec::new();
        let mut index = link;
        while let Some(j) = self.links[index].parent_joint {
            path.push(j);
            index = self.joints[j].parent;
        }
        let mut frames = Vec::with_capacity(path.len());
        let mut pose = Isometry3::identity();
        for &j in path.iter().rev() {
            // Frame of the joint (before its motion): the axis is expressed there and
            // is unchanged by its own motion.
            let joint_frame = pose * self.joints[j].parent_from_joint;
            pose = joint_frame * self.joint_motion(j, self.chain_index[j].map_or(0.0, |k| q[k]));
            frames.push((j, joint_frame));
        }
        let p = pose * point_in_link;
        let mut jac = Matrix3xX::zeros(self.dof());
        for (j, joint_frame) in frames {
            let Some(k) = self.chain_index[j] else {
                continue;
            };
            let axis = joint_frame.rotation * self.joints[j].axis.into_inner();
            let column = match self.joints[j].kind {
                JointKind::Revolute | JointKind::Continuous => {
                    axis.cross(&(p - Point3::from(joint_frame.translation.vector)))
                }
                JointKind::Prismatic => axis,
                JointKind::Fixed => Vector3::zeros(),
            };
            jac.set_column(k, &column);
        }
        Ok((p, jac))
    }
}

/// One row of a standard (distal) DH table: `T_i = Rz(θ_i + offset) Tz(d) Tx(a) Rx(α)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhJoint {
    /// Offset along the previous z (m).
    pub d_m: f64,
    /// Length along the new x (m).
    pub a_m: f64,
    /// Twist about the new x (rad).
    pub alpha_rad: f64,
    /// Offset added to the joint angle (rad).
    pub theta_offset_rad: f64,
}

/// The published DH parameters of the UR5 (Universal Robots): d1 = 0.089159,
/// a2 = −0.425, a3 = −0.39225, d4 = 0.10915, d5 = 0.09465, d6 = 0.0823 m,
/// α = (π/2, 0, 0, π/2, −π/2, 0), no angle offsets.
pub const UR5_DH: [DhJoint; 6] = [
    DhJoint {
        d_m: 0.089159,
        a_m: 0.0,
        alpha_rad: FRAC_PI_2,
        theta_offset_rad: 0.0,
    },
    DhJoint {
        d_m: 0.0,
        a_m: -0.425,
        alpha_rad: 0.0,
        theta_offset_rad: 0.0,
    },
    DhJoint {
        d_m: 0.0,
        a_m: -0.39225,
        alpha_rad: 0.0,
        theta_offset_rad: 0.0,
    },
    DhJoint {
        d_m: 0.10915,
        a_m: 0.0,
        alpha_rad: FRAC_PI_2,
        theta_offset_rad: 0.0,
    },
    DhJoint {
        d_m: 0.09465,
        a_m: 0.0,
        alpha_rad: -FRAC_PI_2,
        theta_offset_rad: 0.0,
    },
    DhJoint {
        d_m: 0.0823,
        a_m: 0.0,
        alpha_rad: 0.0,
        theta_offset_rad: 0.0,
    },
];

/// The pose of the last DH frame in the DH base frame, `∏ Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)`.
/// Uses `min(table.len(), q.len())` joints.
pub fn dh_forward(table: &[DhJoint], q: &[f64]) -> Isometry3<f64> {
    table
        .iter()
        .zip(q)
        .fold(Isometry3::identity(), |pose, (row, &theta)| {
            pose * Isometry3::rotation(Vector3::z() * (theta + row.theta_offset_rad))
                * Translation3::new(0.0, 0.0, row.d_m)
                * Translation3::new(row.a_m, 0.0, 0.0)
                * Isometry3::rotation(Vector3::x() * row.alpha_rad)
        })
}

/// `base_link_from_tool0` of the UR5 by the DH model: `Rz(π) · dh_forward(UR5_DH, q)`
/// (the URDF `base_link` is the DH base turned by π about z; `tool0` is DH frame 6).
pub fn ur5_dh_base_link_from_tool0(q: &[f64]) -> Isometry3<f64> {
    Isometry3::rotation(Vector3::z() * PI) * dh_forward(&UR5_DH, q)
}

/// Height of the UR5's base above the table top in the default world (m): the arm is
/// mounted on the robot's torso so that, with the default pose, the upper arm reaches
/// down and forward and the forearm lies horizontally just above the table, like a
/// seated person's forearm in the rubber-hand illusion.
pub const DEFAULT_BASE_HEIGHT_M: f64 = 0.32;

/// The default pose of the six UR5 joints (rad): shoulder_pan 0 (arm straight ahead, +x),
/// shoulder_lift π/4 (upper arm 45° below horizontal), elbow −π/4 (forearm horizontal),
/// wrist_1 −π/2 (the wrist continues the forearm), wrist_2 −π/2 (the tool flange faces
/// the table), wrist_3 0. With [`DEFAULT_BASE_HEIGHT_M`] this puts `tool0` at
/// (0.7874, 0.1092, 0.0263) m in the world: 2.6 cm above the table, 79 cm in front of
/// the base; the forearm axis is horizontal at z = 0.109 m.
pub const DEFAULT_POSE_RAD: [f64; 6] = [0.0, FRAC_PI_4, -FRAC_PI_4, -FRAC_PI_2, -FRAC_PI_2, 0.0];

/// Which joints are estimated, the pose of the others, and where the robot stands.
///
/// Serialisable for the experiment config (`[arm]`); every field has a default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArmConfig {
    /// Position of the root link (`base_link`) in the world (m). World: z up, z = 0 on
    /// the table top, x forward. Default: `[0, 0, 0.32]` ([`DEFAULT_BASE_HEIGHT_M`]).
    pub base_xyz_m: [f64; 3],
    /// Orientation of the root link in the world, URDF roll-pitch-yaw (rad).
    /// Default: `[0, 0, 0]` (the arm at pan 0 points along world +x).
    pub base_rpy_rad: [f64; 3],
    /// Names of the estimated joints (the paper's x, n of them), in the order of the
    /// belief vector. Default: `shoulder_pan_joint, shoulder_lift_joint, elbow_joint`.
    pub estimated_joints: Vec<String>,
    /// One angle per chain joint (rad), chain order: the joints that are not estimated
    /// stay here; the entries of the estimated joints are the default (home) value of the
    /// true configuration. Default: [`DEFAULT_POSE_RAD`].
    pub fixed_pose_rad: Vec<f64>,
    /// The end-effector point in the end-effector link frame (m): the "hand" the camera
    /// sees. Default: `[0, 0, 0]` (the origin of `tool0`, the centre of the tool flange).
    pub end_effector_point_m: [f64; 3],
}

impl Default for ArmConfig {
    fn default() -> Self {
        Self {
            base_xyz_m: [0.0, 0.0, DEFAULT_BASE_HEIGHT_M],
            base_rpy_rad: [0.0; 3],
            estimated_joints: UR5_JOINTS[..3].iter().map(|&s| s.to_owned()).collect(),
            fixed_pose_rad: DEFAULT_POSE_RAD.to_vec(),
            end_effector_point_m: [0.0; 3],
        }
    }
}

impl ArmConfig {
    /// The world pose of the root link, `world_from_base`.
    pub fn world_from_base(&self) -> Isometry3<f64> {
        let [x, y, z] = self.base_xyz_m;
        let [r, p, yaw] = self.base_rpy_rad;
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(r, p, yaw),
        )
    }
}

/// A robot placed in the world, with its estimated joints: the kinematics the world,
/// the camera and the drift measure share.
///
/// Vectors named `q` are full ([`Robot::dof`] values, chain order); vectors named `x` are
/// the estimated joints only ([`Arm::n_estimated`] values, [`ArmConfig::estimated_joints`]
/// order). All poses are in the world frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Arm {
    /// Shared by the arm's copies (the fake arm is this one moved).
    robot: std::sync::Arc<Robot>,
    config: ArmConfig,
    world_from_base: Isometry3<f64>,
    estimated: Vec<usize>,
    end_effector_point: Point3<f64>,
    /// For each chain joint, its place in `x` if it is estimated.
    x_slot: Vec<Option<usize>>,
    /// The end-effector's walk to the root over the joints the fixed pose holds, up to the
    /// first estimated one ([`Robot::walk`]): what every `x` shares.
    fixed_tip: (Isometry3<f64>, usize),
}

impl Arm {
    /// Checks `config` against `robot`: known, distinct estimated joints, one fixed angle
    /// per chain joint within that joint's URDF limits, finite numbers. Errors are
    /// [`SimError::Config`] with key `arm.…`.
    pub fn new(robot: Robot, config: ArmConfig) -> Result<Self, SimError> {
        let bad = |key: &str, value: String, reason: String| SimError::Config {
            key: format!("arm.{key}"),
            value,
            reason,
        };
        if config.fixed_pose_rad.len() != robot.dof() {
            return Err(bad(
                "fixed_pose_rad",
                format!("{:?}", config.fixed_pose_rad),
                format!(
                    "needs one angle per chain joint ({}: {:?})",
                    robot.dof(),
                    robot.joint_names()
                ),
            ));
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(&config.fixed_pose_rad) {
            return Err(bad(
                "fixed_pose_rad",
                format!("{:?}", config.fixed_pose_rad),
                "not finite".into(),
            ));
        }
        // The held pose must be reachable: rapier's joint limits would otherwise pull the
        // arm away from it at the first step, and the kinematics would describe a pose
        // the simulated arm never takes.
        for (k, joint) in robot.chain_joints().enumerate() {
            let angle = config.fixed_pose_rad[k];
            if let Some([lower, upper]) = joint.limits
                && !(lower..=upper).contains(&angle)
            {
                return Err(bad(
                    "fixed_pose_rad",
                    format!("{:?}", config.fixed_pose_rad),
                    format!(
                        "entry {k} ({}) = {angle} is outside the joint's URDF limits \
                             [{lower}, {upper}]",
                        joint.name
                    ),
                ));
            }
        }
        for (key, v) in [
            ("base_xyz_m", &config.base_xyz_m),
            ("base_rpy_rad", &config.base_rpy_rad),
            ("end_effector_point_m", &config.end_effector_point_m),
        ] {
            if !finite(v) {
                return Err(bad(key, format!("{v:?}"), "not finite".into()));
            }
        }
        if config.estimated_joints.is_empty() {
            return Err(bad(
                "estimated_joints",
                "[]".into(),
                "at least one joint must be estimated".into(),
            ));
        }
        let mut estimated = Vec::with_capacity(config.estimated_joints.len());
        for name in &config.estimated_joints {
            let k = robot.joint_index(name).ok_or_else(|| {
                bad(
                    "estimated_joints",
                    name.clone(),
                    format!("not a movable joint of the chain {:?}", robot.joint_names()),
                )
            })?;
            if estimated.contains(&k) {
                return Err(bad("estimated_joints", name.clone(), "listed twice".into()));
            }
            estimated.push(k);
        }
        let world_from_base = config.world_from_base();
        let end_effector_point = Point3::from(config.end_effector_point_m);
        let x_slot = (0..robot.dof())
            .map(|k| estimated.iter().position(|&e| e == k))
            .collect();
        let fixed = &config.fixed_pose_rad;
        let fixed_tip = robot.walk(
            robot.end_effector,
            Isometry3::identity(),
            |k| fixed[k],
            |k| estimated.contains(&k),
        );
        Ok(Self {
            robot: std::sync::Arc::new(robot),
            config,
            world_from_base,
            estimated,
            end_effector_point,
            x_slot,
            fixed_tip,
        })
    }

    /// The project's own UR5 ([`super::UR5_URDF`]) with this configuration.
    pub fn ur5(config: ArmConfig) -> Result<Self, SimError> {
        let (robot, _report) = super::urdf::load_ur5()?;
        Self::new(robot, config)
    }

    /// The warnings of loading the URDF the robot was built from (meshes replaced,
    /// unusable limits, invalid masses …): [`Robot::load_report`].
    pub fn load_warnings(&self) -> &[super::UrdfWarning] {
        &self.robot.load_report.warnings
    }

    /// The robot model.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The configuration.
    pub fn config(&self) -> &ArmConfig {
        &self.config
    }

    /// The world pose of the root link.
    pub fn world_from_base(&self) -> Isometry3<f64> {
        self.world_from_base
    }

    /// The same arm moved rigidly: `world_from_base ← offset · world_from_base` (e.g. the
    /// fake arm, translated on the table).
    pub fn moved(&self, offset: &Isometry3<f64>) -> Self {
        let mut arm = self.clone();
        arm.world_from_base = offset * self.world_from_base;
        let t = arm.world_from_base.translation.vector;
        let (r, p, y) = arm.world_from_base.rotation.euler_angles();
        arm.config.base_xyz_m = [t.x, t.y, t.z];
        arm.config.base_rpy_rad = [r, p, y];
        arm
    }

    /// Number of chain joints (6 for the UR5), the length of `q`.
    pub fn dof(&self) -> usize {
        self.robot.dof()
    }

    /// Number of estimated joints n (3 by default), the length of `x`.
    pub fn n_estimated(&self) -> usize {
        self.estimated.len()
    }

    /// For each estimated joint, its index in `q`.
    pub fn estimated_indices(&self) -> &[usize] {
        &self.estimated
    }

    /// The full default pose, [`ArmConfig::fixed_pose_rad`].
    pub fn home_q(&self) -> &[f64] {
        &self.config.fixed_pose_rad
    }

    /// The default values of the estimated joints (their entries of the fixed pose).
    pub fn home_x(&self) -> Vec<f64> {
        self.estimated
            .iter()
            .map(|&k| self.config.fixed_pose_rad[k])
            .collect()
    }

    /// The full joint vector: the fixed pose with the estimated joints set to `x`.
    pub fn q_from_x(&self, x: &[f64]) -> Result<Vec<f64>, SimError> {
        self.check_n("estimated joint vector", x.len())?;
        let mut q = self.config.fixed_pose_rad.clone();
        for (&k, &v) in self.estimated.iter().zip(x) {
            q[k] = v;
        }
        Ok(q)
    }

    /// The estimated joints of a full joint vector.
    pub fn x_from_q(&self, q: &[f64]) -> Result<Vec<f64>, SimError> {
        self.robot.check_dof("joint vector", q.len())?;
        Ok(self.estimated.iter().map(|&k| q[k]).collect())
    }

    fn check_n(&self, what: &'static str, got: usize) -> Result<(), SimError> {
        if got == self.n_estimated() {
            Ok(())
        } else {
            Err(SimError::JointCount {
                what,
                expected: self.n_estimated(),
                got,
            })
        }
    }

    /// World pose of every link (`world_from_link`), indexed like [`Robot::links`].
    pub fn link_poses(&self, q: &[f64]) -> Result<Vec<Isometry3<f64>>, SimError> {
        let mut poses = self.robot.link_poses(q)?;
        for pose in &mut poses {
            *pose = self.world_from_base * *pose;
        }
        Ok(poses)
    }

    /// World pose of one link (`world_from_link`) at `q`.
    pub fn link_pose(&self, link: &str, q: &[f64]) -> Result<Isometry3<f64>, SimError> {
        Ok(self.world_from_base * self.robot.link_pose(link, q)?)
    }

    /// The end-effector point in the world at the full configuration `q` (m).
    pub fn end_effector(&self, q: &[f64]) -> Result<Point3<f64>, SimError> {
        self.robot.check_dof("joint vector", q.len())?;
        let pose = self.robot.link_pose_by_index(self.robot.end_effector, q);
        Ok(self.world_from_base * (pose * self.end_effector_point))
    }

    /// The end-effector point in the world with the estimated joints at `x` and the others
    /// at the fixed pose (m).
    pub fn end_effector_x(&self, x: &[f64]) -> Result<Point3<f64>, SimError> {
        // `end_effector(q_from_x(x))`, the same arithmetic: the walk's fixed tip side is
        // kept, and no joint vector is built.
        self.check_n("estimated joint vector", x.len())?;
        let (tip, link) = self.fixed_tip;
        let fixed = &self.config.fixed_pose_rad;
        let value = |k: usize| self.x_slot[k].map_or(fixed[k], |i| x[i]);
        let (pose, _) = self.robot.walk(link, tip, value, |_| false);
        Ok(self.world_from_base * (pose * self.end_effector_point))
    }

    /// The end-effector point in the world at `q` and its Jacobian ∂p/∂q (3 × dof, m/rad).
    pub fn end_effector_jacobian_q(
        &self,
        q: &[f64],
    ) -> Result<(Point3<f64>, Matrix3xX<f64>), SimError> {
        let (p, jac) =
            self.robot
                .point_jacobian(self.robot.end_effector, &self.end_effector_point, q)?;
        Ok((
            self.world_from_base * p,
            self.world_from_base.rotation.to_rotation_matrix() * jac,
        ))
    }

    /// The end-effector point in the world at `x` and its Jacobian with respect to the
    /// estimated joints ∂p/∂x (3 × n, m/rad): what the camera's projection Jacobian is
    /// chained with.
    pub fn end_effector_jacobian(
        &self,
        x: &[f64],
    ) -> Result<(Point3<f64>, Matrix3xX<f64>), SimError> {
        let (p, full) = self.end_effector_jacobian_q(&self.q_from_x(x)?)?;
        let mut jac = Matrix3xX::zeros(self.n_estimated());
        for (c, &k) in self.estimated.iter().enumerate() {
            jac.set_column(c, &full.column(k));
        }
        Ok((p, jac))
    }
}
