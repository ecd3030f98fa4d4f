//! Validation of the converted joints and links, and the primitives that replace meshes.
//!
//! A value that makes the robot meaningless (an axis without direction, a non-finite
//! joint origin) is an error; a value rhi can do without (unusable limits, a primitive of
//! non-positive size, a mesh) is replaced or dropped with a warning in the
//! [`super::LoadReport`] (SPEC.md §3).

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use super::super::{Collision, Inertial, JointKind, Shape};
use super::{LoadReport, UrdfWarningKind, joint_element, link_element, pose_to_isometry};

/// The unit axis of a joint: required for a movable joint, `x` (unused) for a fixed one.
pub(super) fn joint_axis(
    kind: JointKind,
    axis_raw: Vector3<f64>,
) -> Result<Unit<Vector3<f64>>, String> {
    if kind.is_movable() {
        if !(axis_raw.norm() > 1e-12 && axis_raw.iter().all(|v| v.is_finite())) {
            return Err(format!("axis {axis_raw:?} has no direction"));
        }
        Ok(Unit::new_normalize(axis_raw))
    } else {
        Ok(Vector3::x_axis())
    }
}

/// A joint origin must be finite: every pose downstream of it would be NaN.
pub(super) fn joint_origin(origin: &Isometry3<f64>) -> Result<(), String> {
    if !is_finite_pose(origin) {
        return Err("origin is not finite".to_owned());
    }
    Ok(())
}

/// Whether every coordinate of a pose is finite.
pub(super) fn is_finite_pose(pose: &Isometry3<f64>) -> bool {
    pose.translation.vector.iter().all(|v| v.is_finite())
        && pose.rotation.coords.iter().all(|v| v.is_finite())
}

/// The position limits of a revolute or prismatic joint; `None` (unlimited, with a
/// warning) when `lower < upper` does not hold, and for continuous and fixed joints.
pub(super) fn joint_limits(
    joint: &urdf_rs::Joint,
    kind: JointKind,
    report: &mut LoadReport,
) -> Option<[f64; 2]> {
    let lim = &joint.limit;
    match kind {
        JointKind::Revolute | JointKind::Prismatic => {
            if lim.lower < lim.upper {
                Some([lim.lower, lim.upper])
            } else {
                report.warn(
                    joint_element(&joint.name),
                    UrdfWarningKind::UnusableLimits,
                    format!(
                        "no usable limits (lower {}, upper {}); treated as unlimited",
                        lim.lower, lim.upper
                    ),
                );
                None
            }
        }
        JointKind::Continuous | JointKind::Fixed => None,
    }
}

/// An effort or velocity limit: the URDF's value when positive, else none (infinite).
pub(super) fn positive_or_inf(v: f64) -> f64 {
    if v > 0.0 { v } else { f64::INFINITY }
}

/// The link's mass properties; `None` unless the mass is positive and the inertia and its
/// origin are finite. A mass that is negative, NaN, or zero with a non-zero inertia, and a
/// non-finite inertia or origin, are reported (a zero mass with a zero inertia is how
/// urdf-rs reads a link without `<inertial>`, a frame like `tool0`: not reported).
pub(super) fn inertial(link: &urdf_rs::Link, report: &mut LoadReport) -> Option<Inertial> {
    let i = &link.inertial.inertia;
    let mass_kg = link.inertial.mass.value;
    let inertia_kg_m2 = Matrix3::new(
        i.ixx, i.ixy, i.ixz, //
        i.ixy, i.iyy, i.iyz, //
        i.ixz, i.iyz, i.izz,
    );
    let link_from_inertial = pose_to_isometry(&link.inertial.origin);
    let element = || link_element(&link.name);
    if mass_kg.is_nan() || mass_kg <= 0.0 {
        if mass_kg.is_nan() || mass_kg < 0.0 || inertia_kg_m2 != Matrix3::zeros() {
            report.warn(
                element(),
                UrdfWarningKind::InvalidMass,
                format!("mass {mass_kg} kg is not positive; the link is treated as massless"),
            );
        }
        return None;
    }
    if !mass_kg.is_finite() || !inertia_kg_m2.iter().all(|v| v.is_finite()) {
        report.warn(
            element(),
            UrdfWarningKind::InvalidMass,
            format!(
                "mass {mass_kg} kg or inertia {:?} is not finite; the link is treated as massless",
                inertia_kg_m2.as_slice()
            ),
        );
        return None;
    }
    if !is_finite_pose(&link_from_inertial) {
        report.warn(
            element(),
            UrdfWarningKind::NonFiniteOrigin,
            "inertial origin is not finite; the link is treated as massless".to_owned(),
        );
        return None;
    }
    Some(Inertial {
        mass_kg,
        link_from_inertial,
        inertia_kg_m2,
    })
}

/// Whether a primitive has finite, positive sizes (a capsule's length may be 0: a sphere).
pub(super) fn shape_is_valid(shape: &Shape) -> bool {
    let ok = |v: f64| v.is_finite() && v > 0.0;
    match *shape {
        Shape::Box { size_m } => size_m.iter().all(|&v| ok(v)),
        Shape::Cylinder { radius_m, length_m } => ok(radius_m) && ok(length_m),
        Shape::Capsule { radius_m, length_m } => {
            ok(radius_m) && length_m.is_finite() && length_m >= 0.0
        }
        Shape::Sphere { radius_m } => ok(radius_m),
    }
}

/// The primitive that replaces collision `index` of a link, a mesh `filename`, and the
/// reason of the warning that says so.
pub(super) fn mesh_fallback(
    index: usize,
    filename: String,
    inertial: Option<&Inertial>,
    child_offsets: &[Vector3<f64>],
    mesh_dir: Option<&Path>,
) -> (Collision, String) {
    let (link_from_shape, shape, sized_from) = fallback_primitive(inertial, child_offsets);
    let reason = format!(
        "collision {index}: mesh \"{filename}\" {}; replaced by {} sized from {sized_from}",
        mesh_status(&filename, mesh_dir),
        describe(&shape)
    );
    let collision = Collision {
        link_from_shape,
        shape,
        replaces_mesh: Some(filename),
    };
    (collision, reason)
}

fn mesh_status(filename: &str, mesh_dir: Option<&Path>) -> &'static str {
    if filename.starts_with("package://") {
        return "is absent (package:// paths need a ROS installation)";
    }
    let relative = filename.strip_prefix("file://").unwrap_or(filename);
    let candidate = match mesh_dir {
        Some(dir) if Path::new(relative).is_relative() => dir.join(relative),
        _ => PathBuf::from(relative),
    };
    if candidate.is_file() {
        "is not loaded (rhi simulates primitives only)"
    } else {
        "is absent"
    }
}

fn describe(shape: &Shape) -> String {
    match *shape {
        Shape::Box { size_m } => format!(
            "a box {:.3} × {:.3} × {:.3} m",
            size_m[0], size_m[1], size_m[2]
        ),
        Shape::Cylinder { radius_m, length_m } => {
            format!("a cylinder r = {radius_m:.4} m, length {length_m:.4} m")
        }
        Shape::Capsule { radius_m, length_m } => {
            format!("a capsule r = {radius_m:.4} m, length {length_m:.4} m")
        }
        Shape::Sphere { radius_m } => format!("a sphere r = {radius_m:.4} m"),
    }
}

/// The primitive that replaces a mesh: the solid of the link's inertia when it has one
/// (a cylinder when two principal moments agree, as in ur_description's cylinder
/// approximations, else a box), else a capsule from the link origin to its farthest
/// child joint, else a 3 cm sphere. Returns the shape's pose in the link frame and what
/// it was sized from.
fn fallback_primitive(
    inertial: Option<&Inertial>,
    child_offsets: &[Vector3<f64>],
) -> (Isometry3<f64>, Shape, &'static str) {
    const MIN_SIZE_M: f64 = 0.005;
    if let Some(inertial) = inertial
        && let Some((frame, shape)) = solid_from_inertia(inertial)
    {
        return (
            inertial.link_from_inertial * frame,
            shape,
            "the link inertia",
        );
    }
    let farthest = child_offsets
        .iter()
        .copied()
        .max_by(|a, b| a.norm().total_cmp(&b.norm()));
    if let Some(offset) = farthest.filter(|o| o.norm() > MIN_SIZE_M) {
        let length = offset.norm();
        let radius = (0.1 * length).clamp(0.02, 0.06);
        // Capsules run along z: rotate z onto the offset, centre halfway.
        let rotation =
            UnitQuaternion::rotation_between(&Vector3::z(), &offset).unwrap_or_else(|| {
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
            });
        let frame = Isometry3::from_parts(Translation3::from(offset * 0.5), rotation);
        return (
            frame,
            Shape::Capsule {
                radius_m: radius,
                length_m: length,
            },
            "the offset to the child joint",
        );
    }
    (
        Isometry3::identity(),
        Shape::Sphere { radius_m: 0.03 },
        "nothing (no inertia, no child offset): a default",
    )
}

/// The uniform solid with this mass and inertia, in a frame of the inertial frame
/// aligned with its principal axes.
fn solid_from_inertia(inertial: &Inertial) -> Option<(Isometry3<f64>, Shape)> {
    let m = inertial.mass_kg;
    let eig = inertial.inertia_kg_m2.symmetric_eigen();
    let moments = eig.eigenvalues;
    if m.is_nan() || m <= 0.0 || moments.iter().any(|&v| !(v > 0.0 && v.is_finite())) {
        return None;
    }
    let scale = moments.max();
    // The two closest moments are the "perpendicular" pair of a cylinder.
    let pairs = [(0, 1, 2), (0, 2, 1), (1, 2, 0)];
    let &(a, b, axis) = pairs
        .iter()
        .min_by(|p, q| {
            (moments[p.0] - moments[p.1])
                .abs()
                .total_cmp(&(moments[q.0] - moments[q.1]).abs())
        })
        .unwrap_or(&pairs[0]);
    let axis_dir = eig.eigenvectors.column(axis).into_owned();
    if (moments[a] - moments[b]).abs() <= 1e-6 * scale {
        // Solid cylinder: I_axis = m r²/2, I_perp = m (3 r² + L²)/12.
        let r2 = 2.0 * moments[axis] / m;
        let l2 = 12.0 * 0.5 * (moments[a] + moments[b]) / m - 3.0 * r2;
        if r2 > 0.0 && l2 > 0.0 {
            let rotation = UnitQuaternion::rotation_between(&Vector3::z(), &axis_dir)
                .unwrap_or_else(|| {
                    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
                });
            return Some((
                Isometry3::from_parts(Translation3::identity(), rotation),
                Shape::Cylinder {
                    radius_m: r2.sqrt(),
                    length_m: l2.sqrt(),
                },
            ));
        }
    }
    // Solid box: I_x = m (y² + z²)/12 … so x² = 6 (I_y + I_z − I_x)/m.
    let side = |k: usize| {
        let others: f64 = (0..3).filter(|&o| o != k).map(|o| moments[o]).sum();
        (6.0 * (others - moments[k]) / m).max(1e-6).sqrt()
    };
    let rotation_matrix = nalgebra::Rotation3::from_matrix_unchecked(eig.eigenvectors);
    let mut rotation = UnitQuaternion::from_rotation_matrix(&rotation_matrix);
    if eig.eigenvectors.determinant() < 0.0 {
        // A reflection: flip one axis to make it a rotation (a box is symmetric anyway).
        let mut vectors = eig.eigenvectors;
        vectors.set_column(2, &(-vectors.column(2)));
        rotation = UnitQuaternion::from_rotation_matrix(
            &nalgebra::Rotation3::from_matrix_unchecked(vectors),
        );
    }
    Some((
        Isometry3::from_parts(Translation3::identity(), rotation),
        Shape::Box {
            size_m: [side(0), side(1), side(2)],
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_inertia_gives_back_the_cylinder() {
        // ur_description's forearm: m = 2.275, r = 0.06, L = 0.39225.
        let (m, r, l) = (2.275, 0.06, 0.39225);
        let perp = m * (3.0 * r * r + l * l) / 12.0;
        let inertial = Inertial {
            mass_kg: m,
            link_from_inertial: Isometry3::identity(),
            inertia_kg_m2: Matrix3::from_diagonal(&Vector3::new(perp, perp, m * r * r / 2.0)),
        };
        let (frame, shape) = solid_from_inertia(&inertial).unwrap();
        let Shape::Cylinder { radius_m, length_m } = shape else {
            panic!("expected a cylinder, got {shape:?}");
        };
        assert!((radius_m - r).abs() < 1e-9 && (length_m - l).abs() < 1e-9);
        let z = frame.rotation * Vector3::z();
        assert!((z.z.abs() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn box_inertia_gives_back_the_box() {
        let (m, x, y, z) = (3.0, 0.1, 0.2, 0.4);
        let inertia = Vector3::new(y * y + z * z, x * x + z * z, x * x + y * y) * (m / 12.0);
        let inertial = Inertial {
            mass_kg: m,
            link_from_inertial: Isometry3::identity(),
            inertia_kg_m2: Matrix3::from_diagonal(&inertia),
        };
        let (frame, shape) = solid_from_inertia(&inertial).unwrap();
        let Shape::Box { size_m } = shape else {
            panic!("expected a box, got {shape:?}");
        };
        // Sides in the principal frame, mapped back to the inertial axes.
        let mapped = (frame.rotation * Vector3::from(size_m)).abs();
        for (got, want) in mapped.iter().zip([x, y, z]) {
            assert!((got - want).abs() < 1e-9, "{mapped:?}");
        }
    }
}
