//! What Foxglove draws: the arm's frames (`/tf`), its URDF (`/robot_description`) and the
//! head camera's calibration (`/camera/calibration`), in Foxglove's published schemas
//! ([`foxglove::schemas`]).
//!
//! Frames. `world` is the world (robot base) frame of [`rhi_sim::world`]. The true arm's
//! links are frames named as in the URDF (`base_link`, `shoulder_link`, …), the
//! estimated arm's the same names under [`ESTIMATE_PREFIX`] (`estimate/base_link`, …):
//! `world → base_link` is the arm's base pose, and every URDF joint gives
//! `parent link → child link` at the joint's angle, as Foxglove's URDF layer composes
//! them (a URDF layer with frame prefix `estimate/` draws the estimate). The camera is
//! the frame `camera` (`world → camera`, optical convention: z forward, x right, y down).

use foxglove::schemas::{
    CameraCalibration, Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms,
    Pose, Quaternion, RawImage, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, Vector3,
};
use nalgebra::{Isometry3, Point3, Translation3};
use serde::{Deserialize, Serialize};

use super::messages::LogMessage;
use crate::ViewError;
use crate::scene::{Primitive, Scene};
use rhi_sim::camera::Camera;
use rhi_sim::robot::{Arm, Shape};

/// The world frame's id.
pub const WORLD_FRAME: &str = "world";
/// The head camera's frame id.
pub const CAMERA_FRAME: &str = "camera";
/// The prefix of the estimated arm's frames.
pub const ESTIMATE_PREFIX: &str = "estimate/";

/// The URDF text, as a message with one string field `data` (schema `std_msgs/String`
/// in JSON, the shape Foxglove's URDF layer reads from a topic). Topic
/// `/robot_description`, written once at time 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct RobotDescription {
    /// The URDF XML.
    pub data: String,
}

impl LogMessage for RobotDescription {
    const SCHEMA_NAME: &'static str = "std_msgs/String";
}

/// Trial time in s as a Foxglove timestamp (0 for a negative or non-finite time).
pub fn timestamp(time_s: f64) -> Timestamp {
    Timestamp::try_from_epoch_secs_f64(time_s).unwrap_or_default()
}

fn vector(v: &nalgebra::Vector3<f64>) -> Vector3 {
    Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

fn quaternion(pose: &Isometry3<f64>) -> Quaternion {
    let r = pose.rotation.quaternion();
    Quaternion {
        x: r.i,
        y: r.j,
        z: r.k,
        w: r.w,
    }
}

fn transform(time_s: f64, parent: String, child: String, pose: &Isometry3<f64>) -> FrameTransform {
    FrameTransform {
        timestamp: Some(timestamp(time_s)),
        parent_frame_id: parent,
        child_frame_id: child,
        translation: Some(vector(&pose.translation.vector)),
        rotation: Some(quaternion(pose)),
    }
}

fn pose(pose: &Isometry3<f64>) -> Pose {
    Pose {
        position: Some(vector(&pose.translation.vector)),
        orientation: Some(quaternion(pose)),
    }
}

fn color([r, g, b]: [u8; 3], a: f64) -> Color {
    Color {
        r: f64::from(r) / 255.0,
        g: f64::from(g) / 255.0,
        b: f64::from(b) / 255.0,
        a,
    }
}

/// Colours of the `/scene` entities (RGB8, as [`crate::render::Palette`]'s defaults).
const FAKE_ARM_RGB: [u8; 3] = [238, 150, 64];
const BOARD_RGB: [u8; 3] = [112, 84, 58];
const HANDLE_RGB: [u8; 3] = [140, 90, 40];
const BRISTLES_RGB: [u8; 3] = [245, 240, 225];
const SKIN_IDLE_RGB: [u8; 3] = [40, 60, 140];
const SKIN_ACTIVE_RGB: [u8; 3] = [230, 40, 40];
const SEEN_TOUCH_RGB: [u8; 3] = [255, 0, 200];
/// Radius of a skin cell's sphere and of the seen touch's, m.
const SKIN_CELL_RADIUS_M: f64 = 0.006;
const SEEN_TOUCH_RADIUS_M: f64 = 0.015;

/// Adds `primitive` to `entity` as Foxglove primitives: a box as a cube, a cylinder as a
/// cylinder (Foxglove's are along z too), a capsule as its cylinder and two end spheres,
/// a sphere as a sphere.
fn add_primitive(entity: &mut SceneEntity, primitive: &Primitive, rgb: [u8; 3]) {
    let c = Some(color(rgb, 1.0));
    match primitive.shape {
        Shape::Box { size_m: [x, y, z] } => entity.cubes.push(CubePrimitive {
            pose: Some(pose(&primitive.pose)),
            size: Some(Vector3 { x, y, z }),
            color: c,
        }),
        Shape::Cylinder { radius_m, length_m } | Shape::Capsule { radius_m, length_m } => {
            entity.cylinders.push(CylinderPrimitive {
                pose: Some(pose(&primitive.pose)),
                size: Some(Vector3 {
                    x: 2.0 * radius_m,
                    y: 2.0 * radius_m,
                    z: length_m,
                }),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: c,
            });
            if matches!(primitive.shape, Shape::Capsule { .. }) {
                for end in [-0.5, 0.5] {
                    let at = primitive.pose * Translation3::new(0.0, 0.0, end * length_m);
                    entity.spheres.push(SpherePrimitive {
                        pose: Some(pose(&at)),
                        size: Some(Vector3 {
                            x: 2.0 * radius_m,
                            y: 2.0 * radius_m,
                            z: 2.0 * radius_m,
                        }),
                        color: c,
                    });
                }
            }
        }
        Shape::Sphere { radius_m } => entity.spheres.push(SpherePrimitive {
            pose: Some(pose(&primitive.pose)),
            size: Some(Vector3 {
                x: 2.0 * radius_m,
                y: 2.0 * radius_m,
                z: 2.0 * radius_m,
            }),
            color: c,
        }),
    }
}

fn entity(id: &str, time_s: f64) -> SceneEntity {
    SceneEntity {
        timestamp: Some(timestamp(time_s)),
        frame_id: WORLD_FRAME.to_owned(),
        id: id.to_owned(),
        ..SceneEntity::default()
    }
}

fn sphere(at: &Point3<f64>, radius_m: f64, rgb: [u8; 3]) -> SpherePrimitive {
    SpherePrimitive {
        pose: Some(pose(&Isometry3::translation(at.x, at.y, at.z))),
        size: Some(Vector3 {
            x: 2.0 * radius_m,
            y: 2.0 * radius_m,
            z: 2.0 * radius_m,
        }),
        color: Some(color(rgb, 1.0)),
    }
}

/// The `/scene` message of `scene` (frame [`WORLD_FRAME`]): entities `fake_arm`,
/// `real_brush`, `seen_brush`, `board` (each present when the scene has it), `skin` (one
/// sphere per cell, blue at proximity 0 to red at 1) and `seen_touch` (a sphere at the
/// fake arm's touch point when the camera sees it, `seen_touch_m`). The real and the
/// estimated arms are drawn by the URDF layers from `/tf`.
pub fn scene_update(scene: &Scene, seen_touch_m: Option<&Point3<f64>>) -> SceneUpdate {
    let time = scene.time_s;
    let mut entities = Vec::with_capacity(6);
    if let Some(fake) = &scene.fake_arm {
        let mut e = entity("fake_arm", time);
        for p in fake {
            add_primitive(&mut e, p, FAKE_ARM_RGB);
        }
        entities.push(e);
    }
    let brush = |id: &str, parts: &[Primitive]| {
        let mut e = entity(id, time);
        for p in parts {
            let rgb = if p.name.contains("bristles") {
                BRISTLES_RGB
            } else {
                HANDLE_RGB
            };
            add_primitive(&mut e, p, rgb);
        }
        e
    };
    entities.push(brush("real_brush", &scene.real_brush));
    if let Some(seen) = &scene.seen_brush {
        entities.push(brush("seen_brush", seen));
    }
    if let Some(board) = &scene.board {
        let mut e = entity("board", time);
        add_primitive(&mut e, board, BOARD_RGB);
        entities.push(e);
    }
    let mut skin = entity("skin", time);
    for cell in &scene.skin {
        let w = cell.proximity.clamp(0.0, 1.0);
        let mix = |k: usize| {
            let (a, b) = (f64::from(SKIN_IDLE_RGB[k]), f64::from(SKIN_ACTIVE_RGB[k]));
            // In [0, 255] by construction.
            (a + w * (b - a)).round() as u8
        };
        skin.spheres.push(sphere(
            &Point3::from(cell.position_m),
            SKIN_CELL_RADIUS_M,
            [mix(0), mix(1), mix(2)],
        ));
    }
    entities.push(skin);
    let mut touch = entity("seen_touch", time);
    if let Some(at) = seen_touch_m {
        touch
            .spheres
            .push(sphere(at, SEEN_TOUCH_RADIUS_M, SEEN_TOUCH_RGB));
    }
    entities.push(touch);
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}

/// The `/camera/image` message of a rendered picture, `width × height` pixels of `rgb`
/// (row-major RGB8, as [`Renderer::render_rgb`](crate::render::Renderer::render_rgb)
/// returns them): `rgb8`, frame [`CAMERA_FRAME`].
pub fn raw_image(width: u32, height: u32, rgb: Vec<u8>, time_s: f64) -> RawImage {
    RawImage {
        timestamp: Some(timestamp(time_s)),
        frame_id: CAMERA_FRAME.to_owned(),
        width,
        height,
        encoding: "rgb8".to_owned(),
        step: 3 * width,
        data: rgb.into(),
    }
}

/// The frames of `arm` at the full joint vector `q`, named with `prefix` (`""` for the
/// true arm, [`ESTIMATE_PREFIX`] for the estimate): `world → <prefix><root>` and one
/// `<prefix><parent> → <prefix><child>` per URDF joint, appended to `out`.
///
/// # Errors
/// [`rhi_sim::SimError::JointCount`] when `q` has the wrong length.
pub fn arm_transforms(
    arm: &Arm,
    q: &[f64],
    prefix: &str,
    time_s: f64,
    out: &mut Vec<FrameTransform>,
) -> Result<(), ViewError> {
    let poses = arm.link_poses(q)?;
    let robot = arm.robot();
    let links = robot.links();
    let name = |i: usize| format!("{prefix}{}", links[i].name);
    out.push(transform(
        time_s,
        WORLD_FRAME.to_owned(),
        name(0),
        &poses[0],
    ));
    for joint in robot.joints() {
        let parent_from_child = poses[joint.parent].inverse() * poses[joint.child];
        out.push(transform(
            time_s,
            name(joint.parent),
            name(joint.child),
            &parent_from_child,
        ));
    }
    Ok(())
}

/// The `/tf` message of one step: the true arm at `q_true`, the estimated arm at
/// `q_estimate` (under [`ESTIMATE_PREFIX`]) and the camera.
///
/// # Errors
/// [`rhi_sim::SimError::JointCount`] when a joint vector has the wrong length.
pub fn frame_transforms(
    arm: &Arm,
    camera: &Camera,
    q_true: &[f64],
    q_estimate: &[f64],
    time_s: f64,
) -> Result<FrameTransforms, ViewError> {
    let mut transforms = Vec::with_capacity(2 * (arm.robot().joints().len() + 1) + 1);
    arm_transforms(arm, q_true, "", time_s, &mut transforms)?;
    arm_transforms(arm, q_estimate, ESTIMATE_PREFIX, time_s, &mut transforms)?;
    transforms.push(transform(
        time_s,
        WORLD_FRAME.to_owned(),
        CAMERA_FRAME.to_owned(),
        camera.world_from_camera(),
    ));
    Ok(FrameTransforms { transforms })
}

/// The head camera's calibration in the ROS/Foxglove convention (frame [`CAMERA_FRAME`]):
/// no distortion (`plumb_bob`, d = 0), K = [fx 0 cx′; 0 fy cy′; 0 0 1], R = I,
/// P = [K | 0]. The principal point is shifted by −½ px: [`rhi_sim::camera`] puts (0, 0)
/// at the top-left pixel's corner, ROS at its centre.
pub fn camera_calibration(camera: &Camera, time_s: f64) -> CameraCalibration {
    let [fx, fy] = camera.focal_px();
    let [cx, cy] = camera.principal_point_px();
    let (cx, cy) = (cx - 0.5, cy - 0.5);
    CameraCalibration {
        timestamp: Some(timestamp(time_s)),
        frame_id: CAMERA_FRAME.to_owned(),
        width: camera.image_width_px(),
        height: camera.image_height_px(),
        distortion_model: "plumb_bob".to_owned(),
        d: vec![0.0; 5],
        k: vec![fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
        r: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: vec![fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
    }
}

/// The URDF `text` with a `<visual>` copy of every `<collision>` element (same origin and
/// geometry, a grey material), since Foxglove draws visuals and the project's URDF has
/// collision primitives only. Text outside the collision elements is kept as is.
pub fn urdf_with_visuals(text: &str) -> String {
    const OPEN: &str = "<collision";
    const CLOSE: &str = "</collision>";
    let mut out = String::with_capacity(text.len() * 2);
    let mut rest = text;
    while let Some(start) = rest.find(OPEN) {
        let Some(len) = rest[start..].find(CLOSE) else {
            break;
        };
        let end = start + len + CLOSE.len();
        let element = &rest[start..end];
        out.push_str(&rest[..end]);
        let body_start = element.find('>').map_or(element.len(), |i| i + 1);
        let attributes = &element[OPEN.len()..body_start.saturating_sub(1)];
        let body = &element[body_start..element.len() - CLOSE.len()];
        out.push_str("\n    <visual");
        out.push_str(attributes);
        out.push('>');
        out.push_str(body);
        out.push_str(
            "  <material name=\"ur_grey\"><color rgba=\"0.7 0.7 0.72 1\"/></material>\n    </visual>",
        );
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::urdf_with_visuals;

    /// The project's UR5 with visuals, read by urdf-rs (the URDF parser the loader uses):
    /// every link's visuals are its collisions, same origin and geometry.
    #[test]
    fn the_ur5_with_visuals_parses_and_matches_its_collisions() {
        let text = rhi_sim::robot::UR5_URDF;
        let robot = urdf_rs::read_from_string(&urdf_with_visuals(text)).unwrap();
        let original = urdf_rs::read_from_string(text).unwrap();
        assert_eq!(robot.links.len(), original.links.len());
        let mut visuals = 0;
        for link in &robot.links {
            assert_eq!(link.visual.len(), link.collision.len(), "{}", link.name);
            for (v, c) in link.visual.iter().zip(&link.collision) {
                assert_eq!(
                    format!("{:?}", v.geometry),
                    format!("{:?}", c.geometry),
                    "{}",
                    link.name
                );
                assert_eq!(v.origin.xyz.0, c.origin.xyz.0, "{}", link.name);
                assert_eq!(v.origin.rpy.0, c.origin.rpy.0, "{}", link.name);
                assert!(v.material.is_some());
            }
            visuals += link.visual.len();
        }
        assert_eq!(visuals, 7, "the UR5 asset has 7 collision cylinders");
    }

    #[test]
    fn every_collision_gets_a_visual_with_its_geometry() {
        let urdf = r#"<robot name="r"><link name="a">
    <collision name="c">
      <origin xyz="0 0 1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.2"/></geometry>
    </collision>
  </link><link name="b"/></robot>"#;
        let out = urdf_with_visuals(urdf);
        assert_eq!(out.matches("<visual name=\"c\">").count(), 1);
        assert_eq!(
            out.matches("<cylinder radius=\"0.1\" length=\"0.2\"/>")
                .count(),
            2
        );
        assert_eq!(out.matches("<origin xyz=\"0 0 1\"").count(), 2);
        assert!(out.ends_with("<link name=\"b\"/></robot>"));
        let visual = out.find("<visual").unwrap_or(0);
        assert!(out.find("</collision>").unwrap_or(usize::MAX) < visual);
    }
}
