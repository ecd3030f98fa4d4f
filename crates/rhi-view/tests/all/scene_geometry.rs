//! The scene's geometry against independent facts: the skin lies on the forearm's surface,
//! the fake arm is the real one translated by its distance, the brushes sit at the ground
//! truth's centres, and the board is up by the estimator's own rule for the seen own hand.

use nalgebra::{Point3, Vector3};
use rhi_core::fe::{EstimatorConfig, Modality};
use rhi_sim::robot::{FOREARM_LINK, Shape};
use rhi_sim::stream::LiveWorld;
use rhi_sim::world::WorldConfig;
use rhi_view::scene::{BoardConfig, Part, Scene, real_arm_hidden};

fn scene(hide: bool) -> (LiveWorld, Scene) {
    let mut world = LiveWorld::new(WorldConfig::default()).unwrap();
    let tick = world.tick().unwrap();
    let x_hat = world.home_x();
    let scene = Scene::of_tick(
        &world,
        &tick,
        world.view(),
        Some(&x_hat),
        hide,
        &BoardConfig::default(),
    )
    .unwrap();
    (world, scene)
}

#[test]
fn skin_cells_lie_on_the_forearm_cylinder() {
    let (_, scene) = scene(true);
    let forearm = scene
        .real_arm
        .iter()
        .find(|p| p.name == FOREARM_LINK)
        .unwrap();
    let Shape::Cylinder { radius_m, length_m } = forearm.shape else {
        panic!("the UR5's forearm is a cylinder");
    };
    assert_eq!(scene.skin.len(), 117);
    for cell in &scene.skin {
        // In the cylinder's frame: distance from the z axis = radius, |z| ≤ length/2.
        let p = forearm.pose.inverse() * Point3::from(cell.position_m);
        assert!((p.x.hypot(p.y) - radius_m).abs() < 1e-9, "{p:?}");
        assert!(p.z.abs() <= 0.5 * length_m + 1e-9);
        // The normal is radial (perpendicular to the axis, pointing out through the cell).
        let n = forearm.pose.rotation.inverse() * Vector3::from(cell.normal);
        let radial = Vector3::new(p.x, p.y, 0.0).normalize();
        assert!((n - radial).norm() < 1e-9);
    }
}

#[test]
fn the_fake_arm_is_the_real_arm_translated_by_its_distance() {
    let (world, scene) = scene(true);
    let fake = scene.fake_arm.as_ref().unwrap();
    let d = world.view().arm().direction();
    let offset = Vector3::from(d) * (world.config().fake_arm.distance_cm / 100.0);
    assert_eq!(fake.len(), scene.real_arm.len());
    // The real arm holds its pose to within the motors' error; the held pose is exact.
    let held = rhi_view::scene::arm_primitives(world.arm(), world.home_q()).unwrap();
    for (f, r) in fake.iter().zip(&held) {
        assert_eq!(f.name, r.name);
        let t = f.pose.translation.vector - r.pose.translation.vector;
        assert!((t - offset).norm() < 1e-12);
        assert!(f.pose.rotation.angle_to(&r.pose.rotation) < 1e-12);
    }
}

#[test]
fn brushes_sit_at_the_ground_truth_centres() {
    let mut world = LiveWorld::new(WorldConfig::default()).unwrap();
    let mut tick = world.tick().unwrap();
    for _ in 0..120 {
        tick = world.tick().unwrap(); // 6 s: the first stroke has started
    }
    let scene = Scene::of_tick(
        &world,
        &tick,
        world.view(),
        None,
        true,
        &BoardConfig::default(),
    )
    .unwrap();
    let bristles = &scene.real_brush[0];
    assert_eq!(bristles.name, "brush_bristles");
    let c = bristles.pose.translation.vector;
    assert!((c - Vector3::from(tick.truth.real_brush_m)).norm() < 1e-12);
    let seen = &scene.seen_brush.as_ref().unwrap()[0];
    assert!(
        (seen.pose.translation.vector - Vector3::from(world.view().seen_brush_m(&tick))).norm()
            < 1e-12
    );
    // The bristles lie along the forearm axis.
    let forearm = world
        .arm()
        .link_pose(FOREARM_LINK, &tick.truth.joints_rad)
        .unwrap();
    let axis = forearm.rotation * Vector3::from(world.skin().patch().axis);
    let z = bristles.pose.rotation * Vector3::z();
    assert!(z.cross(&axis).norm() < 1e-9);
    assert!(scene.estimated_arm.is_none());
}

#[test]
fn the_board_is_up_exactly_when_the_own_hand_is_not_used() {
    let on = EstimatorConfig {
        own_arm_vision: true,
        ..Default::default()
    };
    let off = EstimatorConfig::default();
    assert!(!real_arm_hidden(&on, Modality::Both));
    assert!(!real_arm_hidden(&on, Modality::VisuoTactile));
    assert!(real_arm_hidden(&on, Modality::Proprioception));
    assert!(real_arm_hidden(&off, Modality::Both));
    let (_, hidden) = scene(true);
    assert!(hidden.board.is_some());
    assert_eq!(
        hidden
            .primitives()
            .filter(|(p, _)| *p == Part::Board)
            .count(),
        1
    );
    let (_, seen) = scene(false);
    assert!(seen.board.is_none());
}

#[test]
fn a_bad_board_is_a_typed_error() {
    let mut world = LiveWorld::new(WorldConfig::default()).unwrap();
    let tick = world.tick().unwrap();
    let board = BoardConfig {
        size_m: [0.1, 0.0, 0.1],
        ..Default::default()
    };
    let e = Scene::of_tick(&world, &tick, world.view(), None, true, &board).unwrap_err();
    assert!(e.to_string().contains("board.size_m"), "{e}");
    let e = Scene::of_tick(
        &world,
        &tick,
        world.view(),
        Some(&[0.0]),
        true,
        &BoardConfig::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            rhi_view::ViewError::Sim(rhi_sim::SimError::JointCount { .. })
        ),
        "{e}"
    );
}
