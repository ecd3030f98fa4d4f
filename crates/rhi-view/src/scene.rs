//! Everything visible in the world at one time, in world coordinates (SPEC.md §3, "Scene").
//!
//! A [`Scene`] lists primitives (boxes, cylinders, capsules, spheres, as
//! [`rhi_sim::robot::Shape`], each with a world pose) and the skin cells:
//!
//! - the real arm at its true joints, one [`Primitive`] per URDF collision shape of every
//!   link (the project's UR5 has one cylinder per link and no meshes);
//! - the fake arm of a condition ([`rhi_sim::stream::FakeArmView`]) when present;
//! - the arm at an estimated belief x̂ ([`rhi_sim::robot::Arm::q_from_x`]) when given;
//! - the two brushes of the experimenter (the one stroking the real forearm and the one
//!   seen on the fake forearm): a bristle capsule of the rapier brush's size, along the
//!   forearm, and a handle cylinder rising from it along the skin's facing direction;
//! - the board that hides the real arm from the head camera, when the condition hides it
//!   ([`real_arm_hidden`], [`BoardConfig`]);
//! - the 117 skin cells with their world positions, normals and filtered proximity.
//!
//! No rendering here: [`crate::render`] rasterises a scene through the head camera, and
//! the Foxglove log turns it into scene entities. Build one with [`Scene::of_tick`] (from a
//! world tick's ground truth and a fake arm's view) or [`Scene::new`] (from explicit
//! inputs).

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::ViewError;
use rhi_core::fe::{EstimatorConfig, Modality};
use rhi_sim::fake_arm::FakeArm;
use rhi_sim::robot::{Arm, FOREARM_LINK, Shape};
use rhi_sim::stream::FakeArmView;
use rhi_sim::world::{Tick, World};

/// Default centre of the board, world frame, m: over the real forearm and hand of the
/// default world (forearm axis at y ≈ 0.016, z ≈ 0.11 from x ≈ 0.30 to 0.69; wrist and
/// hand at y ≈ 0.11, x ≈ 0.69–0.79), 35 cm above the table, high enough for the brush
/// and its handle to pass under it.
pub const DEFAULT_BOARD_CENTRE_M: [f64; 3] = [0.45, 0.04, 0.35];
/// Default full size of the board along world x, y, z, m: 60 × 20 × 1 cm, a horizontal
/// board spanning x ∈ [0.15, 0.75], y ∈ [−0.06, 0.14]. Seen from the default head camera
/// (−0.25, 0.15, 1.0) it covers the real forearm, wrist and hand; its medial edge at
/// y = 0.14 lies between the rays to the real hand's medial side and those to the fake
/// forearm of the default 15 cm medial distance, which stays in sight (found by
/// rendering: `crates/rhi-sim/tests/all/render_camera.rs` checks both at 15 and 25 cm).
pub const DEFAULT_BOARD_SIZE_M: [f64; 3] = [0.60, 0.20, 0.01];

/// The board that hides the real arm from the head camera: a box, axis-aligned with the
/// world frame unless `rpy_rad` turns it. Every field says its default; the defaults fit the
/// default world (see [`DEFAULT_BOARD_CENTRE_M`], [`DEFAULT_BOARD_SIZE_M`]) and do not
/// follow a moved arm or camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoardConfig {
    /// Centre of the box, world frame, m. Default [`DEFAULT_BOARD_CENTRE_M`].
    pub centre_m: [f64; 3],
    /// Full side lengths of the box along its own x, y, z, m. Default
    /// [`DEFAULT_BOARD_SIZE_M`].
    pub size_m: [f64; 3],
    /// Orientation of the box in the world, roll-pitch-yaw (rad). Default `[0, 0, 0]`.
    pub rpy_rad: [f64; 3],
}

impl Default for BoardConfig {
    fn default() -> Self {
        Self {
            centre_m: DEFAULT_BOARD_CENTRE_M,
            size_m: DEFAULT_BOARD_SIZE_M,
            rpy_rad: [0.0; 3],
        }
    }
}

/// Centre of the board for a fake arm on the lateral side (−y), world frame, m.
pub const LATERAL_BOARD_CENTRE_M: [f64; 3] = [0.45, 0.12, 0.35];
/// Size of the board for a fake arm on the lateral side, m: 60 × 18 × 1 cm, spanning
/// y ∈ [0.03, 0.21]: seen from the default head camera (at y = 0.15, medial of the real
/// arm) it covers the real arm and its lateral edge leaves the lateral fake forearm in
/// sight. (From that camera the real arm itself hides the lateral fake hand, board or
/// not.)
pub const LATERAL_BOARD_SIZE_M: [f64; 3] = [0.60, 0.18, 0.01];

impl BoardConfig {
    /// The default board for a fake arm on `side`: [`BoardConfig::default`] (medial) or
    /// the one of [`LATERAL_BOARD_CENTRE_M`] and [`LATERAL_BOARD_SIZE_M`] (lateral), each
    /// covering the real arm and leaving the fake arm of the default world in sight.
    pub fn for_side(side: rhi_sim::fake_arm::Side) -> Self {
        match side {
            rhi_sim::fake_arm::Side::Medial => Self::default(),
            rhi_sim::fake_arm::Side::Lateral => Self {
                centre_m: LATERAL_BOARD_CENTRE_M,
                size_m: LATERAL_BOARD_SIZE_M,
                rpy_rad: [0.0; 3],
            },
        }
    }

    /// The board as a primitive named `"board"`.
    ///
    /// # Errors
    /// [`ViewError::Config`] naming `board.…` for a non-finite value or a side ≤ 0.
    pub fn primitive(&self) -> Result<Primitive, ViewError> {
        for (key, v) in [
            ("board.centre_m", &self.centre_m),
            ("board.size_m", &self.size_m),
            ("board.rpy_rad", &self.rpy_rad),
        ] {
            if !v.iter().all(|c| c.is_finite()) {
                return Err(config_error(key, v, "must be finite"));
            }
        }
        if self.size_m.iter().any(|&s| s <= 0.0) {
            return Err(config_error(
                "board.size_m",
                &self.size_m,
                "every side must be > 0",
            ));
        }
        let [r, p, y] = self.rpy_rad;
        Ok(Primitive {
            name: "board".to_owned(),
            pose: Isometry3::from_parts(
                Translation3::from(Vector3::from(self.centre_m)),
                UnitQuaternion::from_euler_angles(r, p, y),
            ),
            shape: Shape::Box {
                size_m: self.size_m,
            },
        })
    }
}

/// Whether a condition hides the real arm from the head camera (and so puts the board up):
/// the same rule by which the estimator uses the seen own hand s_v. The own hand is seen
/// exactly when `own_arm_vision` is on and the modality uses vision; otherwise the real
/// arm is hidden, as in the paper, where the participant (robot) does not see its own arm.
pub fn real_arm_hidden(config: &EstimatorConfig, modality: Modality) -> bool {
    !(config.own_arm_vision && modality.uses_vision())
}

/// One visible solid: a shape (cylinders and capsules along the z axis of `pose`, boxes
/// with their sides along its axes, all centred on its origin) placed in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Primitive {
    /// What it is: the link name for a link's collision shape (`"forearm_link"`), or
    /// `"board"`, `"brush_bristles"`, `"brush_handle"`.
    pub name: String,
    /// `world_from_shape`: the shape's frame in the world, m.
    pub pose: Isometry3<f64>,
    /// The shape, in the URDF's conventions ([`Shape`]).
    pub shape: Shape,
}

/// One skin cell in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkinCellState {
    /// Position on the real forearm's surface, world frame, m.
    pub position_m: [f64; 3],
    /// Outward unit normal, world frame.
    pub normal: [f64; 3],
    /// Filtered proximity ∈ [0, 1] (SPEC.md §3, "Skin"); > 0.7 is an active cell.
    pub proximity: f64,
}

/// Everything visible at one time, world frame. Arms are lists of link primitives.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// World time, s.
    pub time_s: f64,
    /// The real arm at its true joints.
    pub real_arm: Vec<Primitive>,
    /// The fake arm, `None` without one.
    pub fake_arm: Option<Vec<Primitive>>,
    /// The real arm's kinematics at the estimated belief x̂, `None` when not given.
    pub estimated_arm: Option<Vec<Primitive>>,
    /// The brush stroking the real forearm: bristles then handle.
    pub real_brush: Vec<Primitive>,
    /// The brush seen on the fake forearm, `None` without a fake arm.
    pub seen_brush: Option<Vec<Primitive>>,
    /// The board hiding the real arm, `None` when the real arm is in sight.
    pub board: Option<Primitive>,
    /// The skin cells, in the skin's order (ring-major).
    pub skin: Vec<SkinCellState>,
}

/// Radius of a brush's handle, m.
pub const BRUSH_HANDLE_RADIUS_M: f64 = 0.006;
/// Length of a brush's handle, m, from the bristles' centre along the skin's facing.
pub const BRUSH_HANDLE_LENGTH_M: f64 = 0.06;

/// The explicit inputs of [`Scene::new`].
#[derive(Debug, Clone, Copy)]
pub struct SceneInput<'a> {
    /// World time, s.
    pub time_s: f64,
    /// The real arm's full joint configuration ([`rhi_sim::robot::Robot::dof`] values), rad.
    pub q_true: &'a [f64],
    /// The estimated joints x̂ (the belief), rad; `None` draws no estimated arm.
    pub x_hat: Option<&'a [f64]>,
    /// Filtered proximity of every skin cell (as many as the world's skin has).
    pub proximity: &'a [f64],
    /// Centre of the brush on the real forearm, world, m.
    pub real_brush_m: [f64; 3],
    /// Centre of the brush seen on the fake forearm, world, m.
    pub seen_brush_m: [f64; 3],
    /// The fake arm (drawn with its seen brush when present); `None`: none.
    pub fake_arm: Option<&'a FakeArm>,
    /// Whether the board is up ([`real_arm_hidden`]).
    pub hide_real_arm: bool,
}

/// The primitives of every link of `arm` at `q`, world frame: one per collision shape,
/// named after its link, in the order of [`rhi_sim::robot::Robot::links`].
///
/// # Errors
/// [`rhi_sim::SimError::JointCount`] when `q` has the wrong length.
pub fn arm_primitives(arm: &Arm, q: &[f64]) -> Result<Vec<Primitive>, ViewError> {
    let poses = arm.link_poses(q)?;
    Ok(arm
        .robot()
        .links()
        .iter()
        .zip(&poses)
        .flat_map(|(link, world_from_link)| {
            link.collisions.iter().map(move |c| Primitive {
                name: link.name.clone(),
                pose: world_from_link * c.link_from_shape,
                shape: c.shape,
            })
        })
        .collect())
}

impl Scene {
    /// The scene of `world` with explicit inputs; the board, when up, is `board`.
    ///
    /// # Errors
    /// [`rhi_sim::SimError::JointCount`] for a `q_true` or `x_hat` of the wrong length;
    /// [`ViewError::Config`] naming `scene.proximity` when the proximities are not one per
    /// skin cell, or naming `board.…` for a bad board.
    pub fn new(
        world: &World,
        input: &SceneInput<'_>,
        board: &BoardConfig,
    ) -> Result<Self, ViewError> {
        let arm = world.arm();
        let skin = world.skin();
        if input.proximity.len() != skin.cells().len() {
            return Err(config_error(
                "scene.proximity",
                &input.proximity.len(),
                format!("needs one value per skin cell ({})", skin.cells().len()),
            ));
        }
        let real_arm = arm_primitives(arm, input.q_true)?;
        let fake = input.fake_arm.filter(|f| f.config().present);
        let fake_arm = match fake {
            Some(f) => Some(arm_primitives(f.arm(), f.q())?),
            None => None,
        };
        let estimated_arm = match input.x_hat {
            Some(x) => Some(arm_primitives(arm, &arm.q_from_x(x)?)?),
            None => None,
        };
        let world_from_forearm = arm.link_pose(FOREARM_LINK, input.q_true)?;
        let stroke = &world.config().experimenter.stroke;
        let patch = skin.patch();
        let brush_on = |forearm: &Isometry3<f64>, centre: [f64; 3]| {
            brush_primitives(
                forearm,
                centre,
                Vector3::from(patch.axis),
                Vector3::from(patch.facing),
                stroke.brush_radius_m,
                2.0 * stroke.brush_half_length_m,
            )
        };
        let real_brush = brush_on(&world_from_forearm, input.real_brush_m);
        let seen_brush = fake.map(|f| brush_on(f.world_from_forearm(), input.seen_brush_m));
        let board = if input.hide_real_arm {
            Some(board.primitive()?)
        } else {
            None
        };
        let skin = skin
            .cells()
            .iter()
            .zip(input.proximity)
            .map(|(cell, &proximity)| {
                let p = world_from_forearm * Point3::from(cell.position_m);
                let n = world_from_forearm.rotation * Vector3::from(cell.normal);
                SkinCellState {
                    position_m: [p.x, p.y, p.z],
                    normal: [n.x, n.y, n.z],
                    proximity,
                }
            })
            .collect();
        Ok(Self {
            time_s: input.time_s,
            real_arm,
            fake_arm,
            estimated_arm,
            real_brush,
            seen_brush,
            board,
            skin,
        })
    }

    /// The scene of a tick of `world` (its ground truth: joints, brushes, proximity) seen
    /// with the fake arm of `view`, with the arm at belief `x_hat` when given and the board
    /// up when `hide_real_arm`.
    ///
    /// # Errors
    /// As [`Scene::new`].
    pub fn of_tick(
        world: &World,
        tick: &Tick,
        view: &FakeArmView,
        x_hat: Option<&[f64]>,
        hide_real_arm: bool,
        board: &BoardConfig,
    ) -> Result<Self, ViewError> {
        let truth = &tick.truth;
        Self::new(
            world,
            &SceneInput {
                time_s: tick.time_s,
                q_true: &truth.joints_rad,
                x_hat,
                proximity: &truth.proximity,
                real_brush_m: truth.real_brush_m,
                seen_brush_m: view.seen_brush_m(tick),
                fake_arm: Some(view.arm()),
                hide_real_arm,
            },
            board,
        )
    }

    /// Every primitive, each with its [`Part`]: the opaque ones (board, arms, brushes)
    /// first, the estimated arm last.
    pub fn primitives(&self) -> impl Iterator<Item = (Part, &Primitive)> {
        fn tag(part: Part, v: &[Primitive]) -> impl Iterator<Item = (Part, &Primitive)> {
            v.iter().map(move |p| (part, p))
        }
        tag(Part::Board, self.board.as_slice())
            .chain(tag(Part::RealArm, &self.real_arm))
            .chain(tag(
                Part::FakeArm,
                self.fake_arm.as_deref().unwrap_or_default(),
            ))
            .chain(tag(Part::RealBrush, &self.real_brush))
            .chain(tag(
                Part::SeenBrush,
                self.seen_brush.as_deref().unwrap_or_default(),
            ))
            .chain(tag(
                Part::EstimatedArm,
                self.estimated_arm.as_deref().unwrap_or_default(),
            ))
    }
}

/// Which object of the scene a primitive belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Part {
    /// The board hiding the real arm.
    Board,
    /// The real arm.
    RealArm,
    /// The fake arm.
    FakeArm,
    /// The arm at the estimated belief.
    EstimatedArm,
    /// The brush on the real forearm.
    RealBrush,
    /// The brush seen on the fake forearm.
    SeenBrush,
}

/// A brush at `centre_m` on a forearm at `world_from_forearm`: bristles (a capsule of
/// radius `radius_m` and segment `length_m` along the forearm axis `axis_in_link`) and a
/// handle cylinder from the centre along the skin's facing `facing_in_link`.
fn brush_primitives(
    world_from_forearm: &Isometry3<f64>,
    centre_m: [f64; 3],
    axis_in_link: Vector3<f64>,
    facing_in_link: Vector3<f64>,
    radius_m: f64,
    length_m: f64,
) -> Vec<Primitive> {
    let centre = Vector3::from(centre_m);
    let axis = world_from_forearm.rotation * axis_in_link;
    let facing = world_from_forearm.rotation * facing_in_link;
    let along = |dir: Vector3<f64>, at: Vector3<f64>| {
        let rotation = UnitQuaternion::rotation_between(&Vector3::z(), &dir).unwrap_or_else(|| {
            // Antiparallel to z: half a turn about x.
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_axis_angle(
                &Vector3::x_axis(),
                std::f64::consts::PI,
            ))
        });
        Isometry3::from_parts(Translation3::from(at), rotation)
    };
    vec![
        Primitive {
            name: "brush_bristles".to_owned(),
            pose: along(axis, centre),
            shape: Shape::Capsule { radius_m, length_m },
        },
        Primitive {
            name: "brush_handle".to_owned(),
            pose: along(facing, centre + facing * (0.5 * BRUSH_HANDLE_LENGTH_M)),
            shape: Shape::Cylinder {
                radius_m: BRUSH_HANDLE_RADIUS_M,
                length_m: BRUSH_HANDLE_LENGTH_M,
            },
        },
    ]
}

fn config_error(key: &str, value: &impl std::fmt::Debug, reason: impl Into<String>) -> ViewError {
    ViewError::Config {
        key: key.to_owned(),
        value: format!("{value:?}"),
        reason: reason.into(),
    }
}
