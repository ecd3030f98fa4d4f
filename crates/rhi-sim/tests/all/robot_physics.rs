//! The rapier multibody of the UR5 against the kinematics: link poses after teleporting
//! and after the motors settle, motor tracking with and without gravity, no
//! self-collision, and the scene queries the skin relies on.

use std::f64::consts::PI;

use nalgebra::{Point3, Vector3};
use rapier3d::dynamics::RigidBodyBuilder;
use rapier3d::geometry::{ColliderBuilder, InteractionGroups, Ray};
use rapier3d::math::Vector;
use rapier3d::pipeline::QueryFilter;
use rhi_sim::robot::physics::exclude_arm;
use rhi_sim::robot::{Arm, ArmConfig, FOREARM_LINK, PhysicsOptions, RobotPhysics, Shape};

struct Uniform(u64);
impl Uniform {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn arm() -> Arm {
    Arm::ur5(ArmConfig::default()).unwrap()
}

/// Largest distance between the simulated and the kinematic origin of any link, and the
/// largest difference of their rotation matrices.
fn pose_error(physics: &RobotPhysics, q: &[f64]) -> (f64, f64) {
    let arm = physics.arm();
    let fk = arm.link_poses(q).unwrap();
    let sim = physics.link_poses();
    fk.iter()
        .zip(&sim)
        .fold((0.0f64, 0.0f64), |(dp, dr), (a, b)| {
            let p = (a.translation.vector - b.translation.vector).norm();
            let r = (a.rotation.to_rotation_matrix().matrix()
                - b.rotation.to_rotation_matrix().matrix())
            .abs()
            .max();
            (dp.max(p), dr.max(r))
        })
}

#[test]
fn teleported_multibody_matches_forward_kinematics() {
    let arm = arm();
    let mut physics = RobotPhysics::new(&arm, &PhysicsOptions::default()).unwrap();
    assert!(physics.warnings().is_empty(), "{:?}", physics.warnings());
    // At construction the arm stands at its fixed pose.
    let (dp, dr) = pose_error(&physics, arm.home_q());
    assert!(dp < 1e-5 && dr < 1e-5, "home: {dp} m, {dr}");
    let mut rng = Uniform(11);
    for _ in 0..20 {
        let q: Vec<f64> = (0..6)
            .map(|_| (2.0 * rng.next() - 1.0) * PI * 0.9)
            .collect();
        physics.set_configuration(&q).unwrap();
        let angles = physics.joint_angles();
        for (a, b) in angles.iter().zip(&q) {
            assert!((a - b).abs() < 1e-6, "{angles:?} vs {q:?}");
        }
        // f32 poses: a few 1e-7 relative over a 1 m arm.
        let (dp, dr) = pose_error(&physics, &q);
        assert!(dp < 1e-5 && dr < 1e-5, "{dp} m, {dr} at {q:?}");
    }
}

/// Steps until `time_s` with targets `q`; returns the tracking error (rad).
fn track(options: PhysicsOptions, seconds: f64) -> (RobotPhysics, Vec<f64>, f64) {
    let arm = arm();
    let mut physics = RobotPhysics::new(&arm, &options).unwrap();
    let offsets = [0.3, -0.25, 0.35, 0.2, -0.2, 0.3];
    let target: Vec<f64> = arm
        .home_q()
        .iter()
        .zip(offsets)
        .map(|(h, o)| h + o)
        .collect();
    physics.set_targets(&target).unwrap();
    let steps = physics.advance(seconds);
    assert_eq!(steps, (seconds / options.dt_s).round() as usize);
    let err = physics
        .joint_angles()
        .iter()
        .zip(&target)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    (physics, target, err)
}

#[test]
fn motors_track_targets() {
    let (physics, target, err) = track(PhysicsOptions::default(), 2.0);
    assert!(err < 1e-4, "tracking error {err} rad");
    assert!((physics.time_s() - 2.0).abs() < 1e-9);
    assert_eq!(physics.commanded(), &target[..]);
    // At rest.
    let speed = physics
        .joint_velocities()
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(speed < 1e-3, "{speed} rad/s");
    // Rapier's link poses agree with the forward kinematics of the target.
    let (dp, dr) = pose_error(&physics, &target);
    assert!(dp < 1e-4 && dr < 1e-4, "{dp} m, {dr}");
}

#[test]
fn without_gravity_compensation_the_arm_sags_a_little() {
    let options = PhysicsOptions {
        gravity_compensation: false,
        motor_stiffness: 1e6,
        motor_damping: 2e3,
        ..Default::default()
    };
    let (physics, target, err) = track(options, 2.0);
    assert!(err < 1e-3, "tracking error {err} rad");
    // Gravity pulls the upper arm down: shoulder_lift grows (positive = down in the
    // default pose, where the upper arm points 45° below horizontal).
    let sag = physics.joint_angles()[1] - target[1];
    assert!(sag > 1e-6, "{sag}");
}

#[test]
fn target_interpolation_obeys_the_speed_and_acceleration_limits() {
    let arm = arm();
    let options = PhysicsOptions::default();
    let mut physics = RobotPhysics::new(&arm, &options).unwrap();
    let distance = 0.35;
    let mut target = arm.home_q().to_vec();
    target[0] += distance;
    physics.set_targets(&target).unwrap();
    let dt = options.dt_s;
    let (mut previous, mut previous_v) = (physics.commanded()[0], 0.0);
    let mut arrival = None;
    for step in 1..=400 {
        physics.step();
        let p = physics.commanded()[0];
        let v = (p - previous) / dt;
        assert!(v <= options.max_speed_rad_s + 1e-9, "speed {v}");
        // The acceleration bound holds except on the final snap onto the target.
        if p != target[0] {
            assert!((v - previous_v).abs() / dt <= options.max_accel_rad_s2 + 1e-6);
        }
        if arrival.is_none() && p == target[0] {
            arrival = Some(step as f64 * dt);
        }
        previous = p;
        previous_v = v;
    }
    // 0.35 rad at 1.4 rad/s² never reaches 1.05 rad/s: a triangle of 2 √(d/a) = 1.0 s.
    let expected = 2.0 * (distance / options.max_accel_rad_s2).sqrt();
    let arrival = arrival.expect("the command reaches the target");
    assert!((arrival - expected).abs() < 0.03, "{arrival} vs {expected}");
    assert!((physics.joint_angles()[0] - target[0]).abs() < 1e-4);
}

#[test]
fn unpowered_arm_falls_under_gravity() {
    // With neither motors nor gravity compensation the arm must fall: the tracking above
    // is the controller's work.
    let options = PhysicsOptions {
        motor_stiffness: 0.0,
        motor_damping: 0.0,
        gravity_compensation: false,
        ..Default::default()
    };
    let arm = arm();
    let mut physics = RobotPhysics::new(&arm, &options).unwrap();
    let before = physics.link_pose("tool0").unwrap().translation.vector;
    physics.advance(0.2);
    let after = physics.link_pose("tool0").unwrap().translation.vector;
    let fall = before.z - after.z;
    assert!(fall > 0.05, "fell {fall} m");
    // With compensation and no motors it floats where it is.
    let floating = PhysicsOptions {
        motor_stiffness: 0.0,
        motor_damping: 0.0,
        ..Default::default()
    };
    let mut physics = RobotPhysics::new(&arm, &floating).unwrap();
    physics.advance(0.2);
    let still = physics.link_pose("tool0").unwrap().translation.vector;
    assert!(
        (still - before).norm() < 1e-4,
        "{}",
        (still - before).norm()
    );
}

#[test]
fn the_arm_does_not_collide_with_itself() {
    // Base housing and shoulder cylinder overlap, and so do the links at every joint:
    // without the collision groups they would be in contact.
    let arm = arm();
    let mut physics = RobotPhysics::new(&arm, &PhysicsOptions::default()).unwrap();
    physics.advance(0.5);
    let arm_colliders: Vec<_> = physics.arm_colliders().collect();
    assert_eq!(arm_colliders.len(), 7);
    let contacts = physics
        .world()
        .contact_pairs()
        .filter(|pair| pair.has_any_active_contact())
        .count();
    assert_eq!(contacts, 0);
    // By the collision groups too (so the experimenter's and the skin's filters can rely
    // on them): no two arm colliders interact, a collider with rapier's default groups
    // interacts with every arm collider, and the arm-excluding query filter skips them.
    let world = physics.world();
    for &a in &arm_colliders {
        let ga = world.colliders[a].collision_groups();
        assert!(InteractionGroups::default().test(ga));
        assert!(!exclude_arm().groups.unwrap().test(ga));
        for &b in &arm_colliders {
            assert!(!ga.test(world.colliders[b].collision_groups()));
        }
    }
    // The motion is undisturbed: still at the home pose.
    let err = physics
        .joint_angles()
        .iter()
        .zip(arm.home_q())
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(err < 1e-3, "{err}");
}

#[test]
fn rays_hit_the_forearm_and_the_arm_filter_skips_it() {
    let arm = arm();
    let mut physics = RobotPhysics::new(&arm, &PhysicsOptions::default()).unwrap();
    let forearm = physics.forearm_collider().unwrap();
    let check = |physics: &RobotPhysics| {
        // The forearm cylinder: its centre and radius from the URDF.
        let link = physics.arm().robot().link(FOREARM_LINK).unwrap();
        let Shape::Cylinder { radius_m, .. } = link.collisions[0].shape else {
            panic!()
        };
        let centre = physics.link_pose(FOREARM_LINK).unwrap()
            * link.collisions[0].link_from_shape
            * Point3::origin();
        let axis = physics.link_pose(FOREARM_LINK).unwrap().rotation
            * link.collisions[0].link_from_shape.rotation
            * Vector3::z();
        // Shoot at the centre from 0.3 m away, perpendicular to the cylinder axis.
        let side = axis.cross(&Vector3::new(0.3, 0.7, 0.2)).normalize();
        let origin = centre + side * 0.3;
        let ray = Ray::new(
            Vector::new(origin.x as f32, origin.y as f32, origin.z as f32),
            Vector::new(-side.x as f32, -side.y as f32, -side.z as f32),
        );
        let hit = physics
            .world()
            .cast_ray(&ray, 1.0, true, QueryFilter::default());
        let (handle, toi) = hit.expect("the ray hits the forearm");
        assert_eq!(handle, forearm);
        assert!((f64::from(toi) - (0.3 - radius_m)).abs() < 1e-4, "{toi}");
        assert!(
            physics
                .world()
                .cast_ray(&ray, 1.0, true, exclude_arm())
                .is_none()
        );
    };
    check(&physics);
    // After a teleport the scene queries follow at once.
    physics
        .set_configuration(&[0.7, 0.3, -0.9, -1.0, -1.2, 0.4])
        .unwrap();
    check(&physics);
    // And after stepping.
    physics
        .set_targets(&[0.2, 0.6, -0.4, -1.5, -1.5, 0.0])
        .unwrap();
    physics.advance(1.0);
    check(&physics);
}

#[test]
fn bad_inputs_are_typed_errors() {
    let arm = arm();
    let bad = PhysicsOptions {
        dt_s: 0.0,
        ..Default::default()
    };
    assert!(matches!(
        RobotPhysics::new(&arm, &bad),
        Err(rhi_sim::SimError::Config { key, .. }) if key == "physics.dt_s"
    ));
    let mut physics = RobotPhysics::new(&arm, &PhysicsOptions::default()).unwrap();
    assert!(matches!(
        physics.set_targets(&[0.0; 3]),
        Err(rhi_sim::SimError::JointCount {
            expected: 6,
            got: 3,
            ..
        })
    ));
    assert!(physics.link_pose("hand").is_err());
}

#[test]
fn bodies_added_by_others_are_simulated_after_a_teleport() {
    // A ball the experimenter might add, then a teleport before the first step: the ball
    // must still fall freely (½ g t² after t) and the arm must still be driven.
    let arm = arm();
    let mut physics = RobotPhysics::new(&arm, &PhysicsOptions::default()).unwrap();
    let world = physics.world_mut();
    let (ball, _) = world.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(-1.0, -1.0, 2.0)),
        ColliderBuilder::ball(0.05),
    );
    physics
        .set_configuration(&[0.3, 0.5, -0.6, -1.2, -1.5, 0.0])
        .unwrap();
    let mut target = physics.targets().to_vec();
    target[0] += 0.1;
    physics.set_targets(&target).unwrap();
    let seconds = 0.5;
    physics.advance(seconds);
    let z = f64::from(physics.world().bodies[ball].translation().z);
    let expected = 2.0 - 0.5 * 9.81 * seconds * seconds;
    assert!(
        (z - expected).abs() < 0.02,
        "ball at {z}, free fall {expected}"
    );
    assert!((physics.joint_angles()[0] - target[0]).abs() < 1e-3);
}

#[test]
fn the_official_urdf_runs_in_rapier_on_its_fallback_primitives() {
    // Vendored with its licence (tests/data/ros-industrial/README.md).
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/ros-industrial/ur5.urdf");
    let (robot, _) = rhi_sim::robot::urdf::load_file(&path, &Default::default()).unwrap();
    let arm = Arm::new(robot, ArmConfig::default()).unwrap();
    let mut physics = RobotPhysics::new(&arm, &PhysicsOptions::default()).unwrap();
    assert_eq!(physics.arm_colliders().count(), 7);
    let mut target = arm.home_q().to_vec();
    target[1] -= 0.2;
    physics.set_targets(&target).unwrap();
    physics.advance(1.5);
    let (dp, dr) = pose_error(&physics, &target);
    assert!(dp < 1e-4 && dr < 1e-4, "{dp} m, {dr}");
}
