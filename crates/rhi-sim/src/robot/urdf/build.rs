//! From the parsed URDF to a [`Robot`], in named steps: index the tree of links and
//! joints ([`Tree::index`]), extract the chain from the root to the end-effector and
//! match it against the [`ChainSpec`] ([`extract_chain`]), keep what is attached to the
//! chain ([`keep_attached`]), then convert the kept joints and links ([`convert_joint`],
//! [`convert_link`]) with the checks of [`super::check`].

use std::collections::{HashMap, HashSet, VecDeque};
use std::path::Path;

use nalgebra::Vector3;

use super::super::{Collision, Joint, JointKind, Link, Robot, Shape};
use super::{
    ChainSpec, LoadReport, SUPPORTED_JOINT_TYPES, UrdfWarningKind, check, joint_element,
    link_element, pose_to_isometry, urdf_error,
};
use crate::SimError;

/// Builds the robot of a parsed URDF; warnings go to `report`.
pub(super) fn build_robot(
    urdf: &urdf_rs::Robot,
    path: &Path,
    mesh_dir: Option<&Path>,
    spec: &ChainSpec,
    report: &mut LoadReport,
) -> Result<Robot, SimError> {
    let err = |(element, reason): (String, String)| urdf_error(path, element, reason);
    let tree = Tree::index(urdf).map_err(err)?;
    let chain = extract_chain(urdf, &tree, spec).map_err(err)?;
    let kept = keep_attached(urdf, &tree, &chain, report);

    // Joints, in kept order, with their new link indices.
    let mut joints = Vec::with_capacity(kept.joints.len());
    let mut joint_new_index: HashMap<usize, usize> = HashMap::new();
    for &j in &kept.joints {
        let joint = &urdf.joints[j];
        joint_new_index.insert(j, joints.len());
        joints.push(
            convert_joint(joint, &kept.new_index, &tree.link_by_name, report)
                .map_err(|reason| urdf_error(path, joint_element(&joint.name), reason))?,
        );
    }

    // Links, with mesh fallbacks sized from their inertia or their child joints.
    let mut links = Vec::with_capacity(kept.links.len());
    for &l in &kept.links {
        let link = &urdf.links[l];
        let child_offsets: Vec<Vector3<f64>> = tree
            .children_of(l)
            .iter()
            .map(|&j| pose_to_isometry(&urdf.joints[j].origin).translation.vector)
            .collect();
        links.push(convert_link(
            link,
            tree.parent_joint_of
                .get(&l)
                .and_then(|j| joint_new_index.get(j))
                .copied(),
            &child_offsets,
            mesh_dir,
            report,
        ));
    }

    let chain_joints: Vec<usize> = chain.movable.iter().map(|j| joint_new_index[j]).collect();
    let mut chain_index = vec![None; joints.len()];
    for (k, &j) in chain_joints.iter().enumerate() {
        chain_index[j] = Some(k);
    }
    Ok(Robot {
        name: urdf.name.clone(),
        source: path.to_path_buf(),
        links,
        joints,
        chain: chain_joints,
        chain_index,
        end_effector: kept.new_index[&chain.end_effector],
        load_report: LoadReport::default(),
    })
}

/// An error of a build step: the element it names and the reason.
type Problem = (String, String);

/// The links and joints of the URDF as a tree, with indices into `urdf.links` and
/// `urdf.joints`.
struct Tree<'a> {
    link_by_name: HashMap<&'a str, usize>,
    /// For every link that is a joint's child: that joint.
    parent_joint_of: HashMap<usize, usize>,
    /// For every link that is a joint's parent: those joints, in file order.
    children: HashMap<usize, Vec<usize>>,
}

impl<'a> Tree<'a> {
    /// Checks that links are unique and that every joint joins two distinct defined links,
    /// gives each link at most one parent and has a supported type.
    fn index(urdf: &'a urdf_rs::Robot) -> Result<Self, Problem> {
        let mut link_by_name: HashMap<&str, usize> = HashMap::new();
        for (i, link) in urdf.links.iter().enumerate() {
            if link_by_name.insert(link.name.as_str(), i).is_some() {
                return Err((link_element(&link.name), "defined twice".to_owned()));
            }
        }
        if urdf.links.is_empty() {
            return Err(("robot".to_owned(), "no <link> elements".to_owned()));
        }

        let mut parent_joint_of: HashMap<usize, usize> = HashMap::new();
        let mut joint_names_seen: HashSet<&str> = HashSet::new();
        for (j, joint) in urdf.joints.iter().enumerate() {
            let element = joint_element(&joint.name);
            if !joint_names_seen.insert(joint.name.as_str()) {
                return Err((element, "defined twice".to_owned()));
            }
            let parent = *link_by_name
                .get(joint.parent.link.as_str())
                .ok_or_else(|| {
                    (
                        element.clone(),
                        format!("parent link \"{}\" is not defined", joint.parent.link),
                    )
                })?;
            let child = *link_by_name.get(joint.child.link.as_str()).ok_or_else(|| {
                (
                    element.clone(),
                    format!("child link \"{}\" is not defined", joint.child.link),
                )
            })?;
            if parent == child {
                return Err((element, "parent and child are the same link".to_owned()));
            }
            if let Some(&other) = parent_joint_of.get(&child) {
                return Err((
                    element,
                    format!(
                        "link \"{}\" is already the child of joint \"{}\" (a URDF is a tree)",
                        joint.child.link, urdf.joints[other].name
                    ),
                ));
            }
            parent_joint_of.insert(child, j);
            joint_kind(&joint.joint_type).ok_or_else(|| {
                (
                    element.clone(),
                    format!(
                        "unsupported joint type {:?}; rhi handles {}",
                        joint.joint_type,
                        SUPPORTED_JOINT_TYPES.join(", ")
                    ),
                )
            })?;
        }

        let mut children: HashMap<usize, Vec<usize>> = HashMap::new();
        for (j, joint) in urdf.joints.iter().enumerate() {
            children
                .entry(link_by_name[joint.parent.link.as_str()])
                .or_default()
                .push(j);
        }
        Ok(Self {
            link_by_name,
            parent_joint_of,
            children,
        })
    }

    /// The joints whose parent is link `l`.
    fn children_of(&self, l: usize) -> &[usize] {
        self.children.get(&l).map(Vec::as_slice).unwrap_or(&[])
    }

    /// The link index of a joint's child (the joint was checked by [`Tree::index`]).
    fn child_link(&self, joint: &urdf_rs::Joint) -> usize {
        self.link_by_name[joint.child.link.as_str()]
    }
}

/// The chain from the root link to the end-effector link.
struct Chain {
    root: usize,
    end_effector: usize,
    /// Every joint on the path, root to tip (fixed ones included).
    path: Vec<usize>,
    /// The movable joints of the path, root to tip: the robot's `q`.
    movable: Vec<usize>,
}

impl Chain {
    /// `root → end-effector`, by link names, for messages.
    fn describe(&self, urdf: &urdf_rs::Robot) -> String {
        format!(
            "{} → {}",
            urdf.links[self.root].name, urdf.links[self.end_effector].name
        )
    }
}

/// Walks from the end-effector link up to the root and checks the movable joints met on
/// the way against `spec.joint_names` (when given): each present, movable, in order, and
/// no others.
fn extract_chain(urdf: &urdf_rs::Robot, tree: &Tree, spec: &ChainSpec) -> Result<Chain, Problem> {
    let ee = *tree
        .link_by_name
        .get(spec.end_effector_link.as_str())
        .ok_or_else(|| {
            (
                link_element(&spec.end_effector_link),
                "the end-effector link is not defined".to_owned(),
            )
        })?;
    let mut path_joints = Vec::new(); // tip to root
    let mut root = ee;
    let mut visited = HashSet::from([ee]);
    while let Some(&j) = tree.parent_joint_of.get(&root) {
        path_joints.push(j);
        root = tree.link_by_name[urdf.joints[j].parent.link.as_str()];
        if !visited.insert(root) {
            return Err((
                joint_element(&urdf.joints[j].name),
                "closes a kinematic loop".to_owned(),
            ));
        }
    }
    path_joints.reverse();
    let movable: Vec<usize> = path_joints
        .iter()
        .copied()
        .filter(|&j| joint_kind(&urdf.joints[j].joint_type).is_some_and(JointKind::is_movable))
        .collect();
    let chain = Chain {
        root,
        end_effector: ee,
        path: path_joints,
        movable,
    };
    check_chain_names(urdf, &chain, spec)?;
    Ok(chain)
}

/// The chain must be exactly the joints named by `spec` (when it names any).
fn check_chain_names(
    urdf: &urdf_rs::Robot,
    chain: &Chain,
    spec: &ChainSpec,
) -> Result<(), Problem> {
    if spec.joint_names.is_empty() {
        return Ok(());
    }
    let chain_text = || chain.describe(urdf);
    for (k, name) in spec.joint_names.iter().enumerate() {
        let Some(j) = urdf.joints.iter().position(|jt| &jt.name == name) else {
            return Err((
                joint_element(name),
                format!(
                    "not defined in the file (needed on the chain {})",
                    chain_text()
                ),
            ));
        };
        match chain.movable.iter().position(|&c| c == j) {
            None => {
                let why = if chain.path.contains(&j) {
                    "is fixed but must be movable".to_owned()
                } else {
                    format!("is not on the chain {}", chain_text())
                };
                return Err((joint_element(name), why));
            }
            Some(pos) if pos != k => {
                return Err((
                    joint_element(name),
                    format!(
                        "is movable joint {} of the chain {}, expected position {}",
                        pos + 1,
                        chain_text(),
                        k + 1
                    ),
                ));
            }
            Some(_) => {}
        }
    }
    if let Some(&extra) = chain.movable.get(spec.joint_names.len()) {
        return Err((
            joint_element(&urdf.joints[extra].name),
            format!(
                "movable joint on the chain {} that is not in the expected list {:?}",
                chain_text(),
                spec.joint_names
            ),
        ));
    }
    Ok(())
}

/// What the robot keeps of the URDF.
struct Kept {
    /// Kept links (indices into `urdf.links`), breadth-first from the root: parents
    /// before children.
    links: Vec<usize>,
    /// For every kept link: its index in [`Kept::links`], i.e. in [`Robot::links`].
    new_index: HashMap<usize, usize>,
    /// Kept joints (indices into `urdf.joints`), in the order their child links were kept.
    joints: Vec<usize>,
}

/// Keeps the root's subtree reachable through fixed joints and chain joints, ordered
/// breadth-first so parents come before children. Movable joints off the chain (with
/// their subtrees) and links not attached to the root are dropped with a warning.
fn keep_attached(
    urdf: &urdf_rs::Robot,
    tree: &Tree,
    chain: &Chain,
    report: &mut LoadReport,
) -> Kept {
    let chain_set: HashSet<usize> = chain.movable.iter().copied().collect();
    let mut order = vec![chain.root];
    let mut new_index: HashMap<usize, usize> = HashMap::from([(chain.root, 0)]);
    let mut kept_joints: Vec<usize> = Vec::new();
    let mut queue = VecDeque::from([chain.root]);
    let mut dropped_roots = Vec::new();
    while let Some(l) = queue.pop_front() {
        for &j in tree.children_of(l) {
            let joint = &urdf.joints[j];
            let child = tree.child_link(joint);
            let kind = joint_kind(&joint.joint_type).unwrap_or(JointKind::Fixed);
            if kind.is_movable() && !chain_set.contains(&j) {
                report.warn(
                    joint_element(&joint.name),
                    UrdfWarningKind::JointOffChain,
                    format!(
                        "movable joint off the chain {}; it and link \"{}\" with its subtree are ignored",
                        chain.describe(urdf),
                        joint.child.link
                    ),
                );
                dropped_roots.push(child);
                continue;
            }
            new_index.insert(child, order.len());
            order.push(child);
            kept_joints.push(j);
            queue.push_back(child);
        }
    }
    // Links in the subtrees of those joints were reported with them.
    let mut reported: HashSet<usize> = HashSet::new();
    while let Some(l) = dropped_roots.pop() {
        if reported.insert(l) {
            for &j in tree.children_of(l) {
                dropped_roots.push(tree.child_link(&urdf.joints[j]));
            }
        }
    }
    let unattached: Vec<&str> = urdf
        .links
        .iter()
        .enumerate()
        .filter(|(i, _)| !new_index.contains_key(i) && !reported.contains(i))
        .map(|(_, l)| l.name.as_str())
        .collect();
    let unreachable = unattached.len();
    if unreachable > 0 {
        let dropped: Vec<&str> = unattached.iter().copied().take(8).collect();
        report.warn(
            "robot".to_owned(),
            UrdfWarningKind::UnattachedLinks,
            format!(
                "{unreachable} link(s) not attached to the chain {} are ignored: {}",
                chain.describe(urdf),
                dropped.join(", ")
            ),
        );
    }
    Kept {
        links: order,
        new_index,
        joints: kept_joints,
    }
}

/// rhi's kind of a URDF joint type; `None` for the unsupported ones.
fn joint_kind(kind: &urdf_rs::JointType) -> Option<JointKind> {
    match kind {
        urdf_rs::JointType::Revolute => Some(JointKind::Revolute),
        urdf_rs::JointType::Continuous => Some(JointKind::Continuous),
        urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
        urdf_rs::JointType::Fixed => Some(JointKind::Fixed),
        urdf_rs::JointType::Floating
        | urdf_rs::JointType::Planar
        | urdf_rs::JointType::Spherical => None,
    }
}

/// A kept joint, with the robot's link indices; an error is the reason, for the joint's
/// element.
fn convert_joint(
    joint: &urdf_rs::Joint,
    new_index: &HashMap<usize, usize>,
    link_by_name: &HashMap<&str, usize>,
    report: &mut LoadReport,
) -> Result<Joint, String> {
    let kind = joint_kind(&joint.joint_type).unwrap_or(JointKind::Fixed);
    let [ax, ay, az] = joint.axis.xyz.0;
    let axis = check::joint_axis(kind, Vector3::new(ax, ay, az))?;
    let origin = pose_to_isometry(&joint.origin);
    check::joint_origin(&origin)?;
    let limits = check::joint_limits(joint, kind, report);
    Ok(Joint {
        name: joint.name.clone(),
        kind,
        parent: new_index[&link_by_name[joint.parent.link.as_str()]],
        child: new_index[&link_by_name[joint.child.link.as_str()]],
        parent_from_joint: origin,
        axis,
        limits,
        effort: check::positive_or_inf(joint.limit.effort),
        velocity: check::positive_or_inf(joint.limit.velocity),
    })
}

/// A kept link: its inertia and its collision primitives, meshes replaced.
fn convert_link(
    link: &urdf_rs::Link,
    parent_joint: Option<usize>,
    child_offsets: &[Vector3<f64>],
    mesh_dir: Option<&Path>,
    report: &mut LoadReport,
) -> Link {
    let inertial = check::inertial(link, report);
    let mut collisions = Vec::with_capacity(link.collision.len());
    for (c, collision) in link.collision.iter().enumerate() {
        let origin = pose_to_isometry(&collision.origin);
        match primitive_shape(&collision.geometry) {
            Some(shape) if !check::shape_is_valid(&shape) => report.warn(
                link_element(&link.name),
                UrdfWarningKind::InvalidShape,
                format!("collision {c}: {shape:?} has a non-positive size; ignored"),
            ),
            Some(_) if !check::is_finite_pose(&origin) => report.warn(
                link_element(&link.name),
                UrdfWarningKind::NonFiniteOrigin,
                format!("collision {c}: origin is not finite; ignored"),
            ),
            Some(shape) => collisions.push(Collision {
                link_from_shape: origin,
                shape,
                replaces_mesh: None,
            }),
            None => {
                let filename = match &collision.geometry {
                    urdf_rs::Geometry::Mesh { filename, .. } => filename.clone(),
                    _ => String::new(),
                };
                let (replacement, reason) =
                    check::mesh_fallback(c, filename, inertial.as_ref(), child_offsets, mesh_dir);
                report.warn(
                    link_element(&link.name),
                    UrdfWarningKind::MeshReplaced,
                    reason,
                );
                collisions.push(replacement);
            }
        }
    }
    Link {
        name: link.name.clone(),
        parent_joint,
        inertial,
        collisions,
    }
}

/// The primitive of a URDF geometry; `None` for a mesh.
fn primitive_shape(geometry: &urdf_rs::Geometry) -> Option<Shape> {
    match geometry {
        urdf_rs::Geometry::Box { size } => Some(Shape::Box { size_m: size.0 }),
        urdf_rs::Geometry::Cylinder { radius, length } => Some(Shape::Cylinder {
            radius_m: *radius,
            length_m: *length,
        }),
        urdf_rs::Geometry::Capsule { radius, length } => Some(Shape::Capsule {
            radius_m: *radius,
            length_m: *length,
        }),
        urdf_rs::Geometry::Sphere { radius } => Some(Shape::Sphere { radius_m: *radius }),
        urdf_rs::Geometry::Mesh { .. } => None,
    }
}
