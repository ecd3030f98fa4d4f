//! The URDF loader: the only module of rhi that touches urdf-rs (STYLE.md).
//!
//! [`load_file`] and [`load_str`] parse a URDF with urdf-rs 0.10 and build a [`Robot`]:
//! the serial chain of movable joints from the root link to the end-effector link
//! ([`ChainSpec`]), plus every link attached to that chain by fixed joints. Errors are
//! [`SimError::Urdf`] naming the file and the element (`joint "elbow_joint"`,
//! `link "tool0"`, `robot`, `line 3, column 7`), or [`SimError::Io`] for an unreadable file.
//!
//! Meshes are never loaded (the ROS-Industrial UR5's `package://` meshes are absent, and
//! the simulation needs only primitives): each collision mesh becomes a primitive sized
//! from its link, and the substitution is reported in [`LoadReport::warnings`]
//! (SPEC.md §3: "a missing mesh falls back to a primitive sized from the link, with a
//! warning, never a crash"). Visual elements are ignored: nothing in rhi renders meshes.
//!
//! The loader runs in three stages, one file each:
//!
//! - `xml`: a scan of the raw text, before and after urdf-rs, so that errors name the
//!   element and line urdf-rs cannot (an unknown joint type, an unclosed tag);
//! - `build`: the tree of links and joints, the chain from the root to the end-effector,
//!   what hangs off it, and the conversion of each kept joint and link;
//! - `check`: the validation of each joint and link (axes, origins, limits, shapes) and
//!   the primitives that replace meshes, sized from the link's inertia.

mod build;
mod check;
mod xml;

use std::fmt;
use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion};

use super::{Robot, UR5_END_EFFECTOR, UR5_JOINTS};
use crate::SimError;

/// Which chain of the URDF is the arm.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainSpec {
    /// Name of the end-effector link; the chain runs from the root of the tree to it.
    /// Default: `tool0` (the UR5 tool flange, DH frame 6).
    pub end_effector_link: String,
    /// The movable joints the chain must consist of, root to tip, in this order; any
    /// missing, extra or reordered joint is an error naming it. Empty: accept whatever
    /// chain the file has. Default: the six UR5 joints ([`UR5_JOINTS`]).
    pub joint_names: Vec<String>,
}

impl Default for ChainSpec {
    fn default() -> Self {
        Self {
            end_effector_link: UR5_END_EFFECTOR.to_owned(),
            joint_names: UR5_JOINTS.iter().map(|&s| s.to_owned()).collect(),
        }
    }
}

/// What the loader substituted or dropped (never fatal), in the order it met them.
///
/// A [`Robot`] keeps the report of the file it was built from ([`Robot::load_report`],
/// [`crate::robot::Arm::load_warnings`]), so the world, the CLI and Python can show it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LoadReport {
    /// One warning per substitution, e.g. `link "forearm_link": collision 0: mesh
    /// "package://…" is absent; replaced by a cylinder …` (its [`fmt::Display`]).
    pub warnings: Vec<UrdfWarning>,
}

impl LoadReport {
    fn warn(&mut self, element: String, kind: UrdfWarningKind, reason: String) {
        self.warnings.push(UrdfWarning {
            element,
            kind,
            reason,
        });
    }

    /// The warnings of one kind.
    pub fn of_kind(&self, kind: UrdfWarningKind) -> impl Iterator<Item = &UrdfWarning> {
        self.warnings.iter().filter(move |w| w.kind == kind)
    }
}

/// One thing the loader substituted or dropped.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfWarning {
    /// The element concerned, named as in [`SimError::Urdf`]: `link "forearm_link"`,
    /// `joint "finger_joint"`, or `robot` for the file as a whole.
    pub element: String,
    /// What kind of substitution it is.
    pub kind: UrdfWarningKind,
    /// What the loader found and what it did instead, e.g. `collision 0: mesh
    /// "package://…" is absent; replaced by a cylinder …`.
    pub reason: String,
}

impl fmt::Display for UrdfWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.element, self.reason)
    }
}

/// The kinds of [`UrdfWarning`]. Values that would make the robot meaningless (a joint
/// axis without direction, a non-finite joint origin) are errors, not warnings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum UrdfWarningKind {
    /// A collision mesh is replaced by a primitive sized from the link (rhi never loads
    /// meshes; SPEC.md §3).
    MeshReplaced,
    /// A collision primitive with a non-positive or non-finite size is dropped.
    InvalidShape,
    /// A revolute or prismatic joint without `lower < upper` (inverted, equal or NaN
    /// limits) is treated as unlimited.
    UnusableLimits,
    /// A link's mass is negative or NaN, or zero with a non-zero inertia, or its inertia
    /// tensor is not finite: the link is treated as massless. (A zero mass with a zero
    /// inertia is what urdf-rs gives for a link without `<inertial>`, e.g. `tool0`: no
    /// warning.)
    InvalidMass,
    /// A link's `<inertial>` or collision `<origin>` is not finite: that element is
    /// dropped.
    NonFiniteOrigin,
    /// A movable joint off the chain is dropped with its child link's subtree.
    JointOffChain,
    /// Links not connected to the root link (and not below a dropped joint) are dropped.
    UnattachedLinks,
}

/// The name used in errors for URDF text that did not come from a file.
pub const STRING_SOURCE: &str = "<string>";

/// Loads the project's own UR5 ([`super::UR5_URDF`], compiled in) with the default chain.
pub fn load_ur5() -> Result<(Robot, LoadReport), SimError> {
    load_text(
        super::UR5_URDF,
        Path::new("crates/rhi-sim/assets/ur5.urdf"),
        None,
        &ChainSpec::default(),
    )
}

/// Loads a URDF file. Relative mesh paths are resolved against the file's folder.
pub fn load_file(
    path: impl AsRef<Path>,
    spec: &ChainSpec,
) -> Result<(Robot, LoadReport), SimError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    load_text(&text, path, path.parent(), spec)
}

/// Loads URDF text; errors name the source [`STRING_SOURCE`].
pub fn load_str(text: &str, spec: &ChainSpec) -> Result<(Robot, LoadReport), SimError> {
    load_text(text, Path::new(STRING_SOURCE), None, spec)
}

fn load_text(
    text: &str,
    path: &Path,
    mesh_dir: Option<&Path>,
    spec: &ChainSpec,
) -> Result<(Robot, LoadReport), SimError> {
    // urdf-rs rejects an unknown joint type with serde's "unknown variant" and no hint of
    // which joint; scanning the joint tags first lets the error name the element.
    if let Some((element, reason)) = xml::unknown_joint_type(text) {
        return Err(urdf_error(path, element, reason));
    }

    let urdf = urdf_rs::read_from_string(text).map_err(|e| {
        let message = e.to_string();
        // RustyXML's nesting errors carry no position: find the culprit ourselves.
        match xml::locate_xml_problem(text) {
            Some((element, problem)) => urdf_error(
                path,
                element,
                format!("malformed URDF: {problem} ({message})"),
            ),
            None => urdf_error(
                path,
                xml::locate_parse_error(&message),
                format!("malformed URDF: {message}"),
            ),
        }
    })?;

    let mut report = LoadReport::default();
    let mut robot = build::build_robot(&urdf, path, mesh_dir, spec, &mut report)?;
    robot.load_report = report.clone();
    Ok((robot, report))
}

/// Every joint type of the URDF format (urdf-rs knows them all).
const KNOWN_JOINT_TYPES: [&str; 7] = [
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
    "spherical",
];

/// The joint types rhi builds; the others are rejected with an error naming the joint.
const SUPPORTED_JOINT_TYPES: [&str; 4] = ["revolute", "continuous", "prismatic", "fixed"];

/// The [`SimError::Urdf`] of the file `path`.
fn urdf_error(path: &Path, element: String, reason: String) -> SimError {
    SimError::Urdf {
        path: path.to_path_buf(),
        element,
        reason,
    }
}

fn joint_element(name: &str) -> String {
    format!("joint \"{name}\"")
}

fn link_element(name: &str) -> String {
    format!("link \"{name}\"")
}

fn pose_to_isometry(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.xyz.0;
    let [roll, pitch, yaw] = pose.rpy.0;
    // URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll), which is nalgebra's euler convention.
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}
