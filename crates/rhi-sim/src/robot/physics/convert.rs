//! Between rhi's f64 nalgebra types and rapier's f32 glam types (the only place the
//! precision changes), and rapier's joint-axis convention.

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use rapier3d::math::{Matrix as RMatrix, Pose, Real, Rotation, Vector};

/// A vector in rapier's precision.
pub(super) fn to_vec(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as Real, v.y as Real, v.z as Real)
}

/// A pose in rapier's precision (the rotation renormalised in f32).
pub(super) fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let q = iso.rotation.coords;
    Pose::from_parts(
        to_vec(&iso.translation.vector),
        Rotation::from_xyzw(q.x as Real, q.y as Real, q.z as Real, q.w as Real).normalize(),
    )
}

/// A rapier pose in f64.
pub(super) fn from_pose(pose: &Pose) -> Isometry3<f64> {
    let t = pose.translation;
    let r = pose.rotation;
    Isometry3::from_parts(
        Translation3::new(f64::from(t.x), f64::from(t.y), f64::from(t.z)),
        UnitQuaternion::new_normalize(nalgebra::Quaternion::new(
            f64::from(r.w),
            f64::from(r.x),
            f64::from(r.y),
            f64::from(r.z),
        )),
    )
}

/// A 3 × 3 matrix (an inertia tensor) in rapier's precision.
pub(super) fn to_mat(m: &Matrix3<f64>) -> RMatrix {
    let c = |j: usize| Vector::new(m[(0, j)] as Real, m[(1, j)] as Real, m[(2, j)] as Real);
    RMatrix::from_cols(c(0), c(1), c(2))
}

/// The rotation taking +x onto `axis` (rapier's joints move about / along their frame's x).
pub(super) fn x_to_axis(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}
