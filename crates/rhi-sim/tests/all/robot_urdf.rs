//! The URDF loader on bad and unusual files: every failure is a typed error naming the
//! file and the element; meshes fall back to primitives with warnings.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use rhi_sim::SimError;
use rhi_sim::robot::urdf::{self, ChainSpec, STRING_SOURCE};
use rhi_sim::robot::{Arm, ArmConfig, JointKind, Robot, Shape, UR5_URDF, UrdfWarningKind};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn two_joint_spec() -> ChainSpec {
    ChainSpec {
        end_effector_link: "tip".into(),
        joint_names: vec!["j1".into(), "j2".into()],
    }
}

/// The (path, element, reason) of a `SimError::Urdf`, or a panic naming what came instead.
fn urdf_error(result: Result<(Robot, urdf::LoadReport), SimError>) -> (PathBuf, String, String) {
    match result {
        Err(SimError::Urdf {
            path,
            element,
            reason,
        }) => (path, element, reason),
        Err(other) => panic!("expected SimError::Urdf, got {other:?}"),
        Ok((robot, _)) => panic!("expected an error, loaded {}", robot.name()),
    }
}

#[test]
fn missing_file_is_an_io_error_naming_it() {
    let path = fixture("no_such_robot.urdf");
    match urdf::load_file(&path, &ChainSpec::default()) {
        Err(SimError::Io { path: p, source }) => {
            assert_eq!(p, path);
            assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn malformed_xml_names_the_file_and_the_position() {
    let path = fixture("robot_malformed.urdf");
    let (p, element, reason) = urdf_error(urdf::load_file(&path, &two_joint_spec()));
    assert_eq!(p, path);
    assert!(reason.starts_with("malformed URDF"), "{reason}");
    // The unclosed <link name="upper"> of line 5, noticed at </robot> on line 16.
    assert_eq!(element, "link \"upper\" (line 5)", "{reason}");
    assert!(reason.contains("</robot> at line 16"), "{reason}");
    let message = SimError::Urdf {
        path: p,
        element,
        reason,
    }
    .to_string();
    assert!(message.contains("robot_malformed.urdf"), "{message}");
}

#[test]
fn unknown_joint_type_names_the_joint() {
    let path = fixture("robot_unknown_joint_type.urdf");
    let (p, element, reason) = urdf_error(urdf::load_file(&path, &two_joint_spec()));
    assert_eq!(p, path);
    assert_eq!(element, "joint \"j2\"");
    assert!(
        reason.contains("\"hinge\"") && reason.contains("line 13"),
        "{reason}"
    );
}

#[test]
fn unsupported_joint_type_names_the_joint() {
    let path = fixture("robot_floating.urdf");
    let (p, element, reason) = urdf_error(urdf::load_file(&path, &two_joint_spec()));
    assert_eq!(p, path);
    assert_eq!(element, "joint \"j2\"");
    assert!(reason.contains("Floating"), "{reason}");
}

#[test]
fn chain_without_a_named_joint_names_it() {
    let path = fixture("robot_missing_joint.urdf");
    let (p, element, reason) = urdf_error(urdf::load_file(&path, &ChainSpec::default()));
    assert_eq!(p, path);
    assert_eq!(element, "joint \"elbow_joint\"");
    assert!(reason.contains("not defined"), "{reason}");
    // A joint that exists but is fixed, named in the spec.
    let spec = ChainSpec {
        joint_names: ["shoulder_pan_joint", "shoulder_lift_joint", "forearm_bolt"]
            .map(String::from)
            .to_vec(),
        ..Default::default()
    };
    let (_, element, reason) = urdf_error(urdf::load_file(&path, &spec));
    assert_eq!(element, "joint \"forearm_bolt\"");
    assert!(reason.contains("fixed"), "{reason}");
    // A chain with a movable joint the spec does not list.
    let spec = ChainSpec {
        joint_names: ["shoulder_pan_joint", "shoulder_lift_joint"]
            .map(String::from)
            .to_vec(),
        ..Default::default()
    };
    let (_, element, _) = urdf_error(urdf::load_file(&path, &spec));
    assert_eq!(element, "joint \"wrist_1_joint\"");
    // Joints out of order.
    let spec = ChainSpec {
        joint_names: ["shoulder_lift_joint", "shoulder_pan_joint"]
            .map(String::from)
            .to_vec(),
        ..Default::default()
    };
    let (_, element, reason) = urdf_error(urdf::load_file(&path, &spec));
    assert_eq!(element, "joint \"shoulder_lift_joint\"");
    assert!(reason.contains("position 1"), "{reason}");
    // An empty spec accepts the chain the file has: five movable joints.
    let spec = ChainSpec {
        joint_names: vec![],
        ..Default::default()
    };
    let (robot, _) = urdf::load_file(&path, &spec).unwrap();
    assert_eq!(robot.dof(), 5);
}

#[test]
fn missing_end_effector_link_names_it() {
    let spec = ChainSpec {
        end_effector_link: "gripper".into(),
        ..Default::default()
    };
    let (p, element, _) = urdf_error(urdf::load_str(UR5_URDF, &spec));
    assert_eq!(p, Path::new(STRING_SOURCE));
    assert_eq!(element, "link \"gripper\"");
}

#[test]
fn joint_off_the_chain_named_in_the_spec() {
    // The chain base → upper only (end effector "upper"), but the spec asks for j2 too.
    let spec = ChainSpec {
        end_effector_link: "upper".into(),
        joint_names: vec!["j1".into(), "j2".into()],
    };
    let (_, element, reason) =
        urdf_error(urdf::load_file(fixture("robot_mesh_fallback.urdf"), &spec));
    assert_eq!(element, "joint \"j2\"");
    assert!(reason.contains("not on the chain base → upper"), "{reason}");
}

#[test]
fn missing_meshes_fall_back_to_primitives_with_warnings() {
    let (robot, report) =
        urdf::load_file(fixture("robot_mesh_fallback.urdf"), &two_joint_spec()).unwrap();
    assert_eq!(robot.joint_names(), vec!["j1", "j2"]);
    assert_eq!(
        robot.chain_joints().next().unwrap().kind,
        JointKind::Continuous
    );
    assert!(robot.chain_joints().next().unwrap().limits.is_none());
    // One warning per replaced mesh, naming the link and the file; one for the finger.
    let warning = |needle: &str| {
        report
            .warnings
            .iter()
            .filter(|w| w.to_string().contains(needle))
            .count()
    };
    assert_eq!(
        warning("package://meshy/base.stl"),
        1,
        "{:?}",
        report.warnings
    );
    assert_eq!(warning("meshes/upper.stl"), 1);
    assert_eq!(warning("tip.dae"), 1);
    assert_eq!(warning("finger_joint"), 1);
    assert_eq!(report.warnings.len(), 4, "{:?}", report.warnings);
    assert!(warning("is absent") == 3, "{:?}", report.warnings);
    assert!(
        robot.link_index("finger").is_none(),
        "the off-chain finger is dropped"
    );

    // base: no inertia; a capsule from its origin to the j1 origin (0, 0, 0.1).
    let base = robot.link("base").unwrap();
    match base.collisions[0].shape {
        Shape::Capsule { length_m, .. } => assert!((length_m - 0.1).abs() < 1e-12),
        other => panic!("base fallback {other:?}"),
    }
    let centre = base.collisions[0].link_from_shape.translation.vector;
    assert!((centre - Vector3::new(0.0, 0.0, 0.05)).norm() < 1e-12);
    // upper: the solid box of its inertia, 0.1 × 0.2 × 0.6 m, at the centre of mass.
    let upper = robot.link("upper").unwrap();
    let c = &upper.collisions[0];
    let Shape::Box { size_m } = c.shape else {
        panic!("upper fallback {:?}", c.shape)
    };
    let sides = (c.link_from_shape.rotation * Vector3::from(size_m)).abs();
    assert!(
        (sides - Vector3::new(0.1, 0.2, 0.6)).norm() < 1e-9,
        "{sides}"
    );
    assert!((c.link_from_shape.translation.vector - Vector3::new(0.0, 0.0, 0.3)).norm() < 1e-12);
    // tip: no inertia, no child offset: a default sphere.
    assert!(matches!(
        robot.link("tip").unwrap().collisions[0].shape,
        Shape::Sphere { .. }
    ));
    assert!(
        robot
            .links()
            .iter()
            .flat_map(|l| &l.collisions)
            .all(|c| c.replaces_mesh.is_some())
    );
}

#[test]
fn string_source_and_mesh_free_project_file() {
    let (robot, report) = urdf::load_str(UR5_URDF, &ChainSpec::default()).unwrap();
    assert_eq!(robot.source(), Path::new(STRING_SOURCE));
    assert!(report.warnings.is_empty());
    // The published masses (kg), base to wrist 3.
    let masses: Vec<f64> = robot
        .links()
        .iter()
        .filter_map(|l| l.inertial.as_ref())
        .map(|i| i.mass_kg)
        .collect();
    assert_eq!(masses, vec![4.0, 3.7, 8.393, 2.275, 1.219, 1.219, 0.1879]);
    let efforts: Vec<f64> = robot.chain_joints().map(|j| j.effort).collect();
    assert_eq!(efforts, vec![150.0, 150.0, 150.0, 28.0, 28.0, 28.0]);
    // Every inertia is the ur_description cylinder: I_axis = m r²/2 with the cylinder radius.
    let forearm = robot.link("forearm_link").unwrap();
    let inertial = forearm.inertial.as_ref().unwrap();
    assert!((inertial.inertia_kg_m2[(2, 2)] - 2.275 * 0.06 * 0.06 / 2.0).abs() < 1e-12);
}

#[test]
fn warnings_are_structured_and_kept_by_the_robot_and_the_arm() {
    let (robot, report) =
        urdf::load_file(fixture("robot_mesh_fallback.urdf"), &two_joint_spec()).unwrap();
    // The fixture: the finger joint off the chain (met while collecting the chain's
    // subtree), then a mesh on each of base, upper and tip (links in tree order).
    let found: Vec<(UrdfWarningKind, &str)> = report
        .warnings
        .iter()
        .map(|w| (w.kind, w.element.as_str()))
        .collect();
    assert_eq!(
        found,
        vec![
            (UrdfWarningKind::JointOffChain, "joint \"finger_joint\""),
            (UrdfWarningKind::MeshReplaced, "link \"base\""),
            (UrdfWarningKind::MeshReplaced, "link \"upper\""),
            (UrdfWarningKind::MeshReplaced, "link \"tip\""),
        ]
    );
    assert!(
        report.warnings[1]
            .to_string()
            .starts_with("link \"base\": collision 0: mesh \"package://meshy/base.stl\" is absent"),
        "{}",
        report.warnings[1]
    );
    assert_eq!(report.of_kind(UrdfWarningKind::MeshReplaced).count(), 3);
    assert_eq!(robot.load_report(), &report);
    let config = ArmConfig {
        estimated_joints: vec!["j1".into()],
        fixed_pose_rad: vec![0.0, 0.0],
        ..ArmConfig::default()
    };
    let arm = Arm::new(robot, config).unwrap();
    assert_eq!(arm.load_warnings().len(), 4);
    assert_eq!(arm.load_warnings()[3].element, "link \"tip\"");
}

#[test]
fn bad_limits_masses_and_origins_are_reported_per_element() {
    let text = r#"<robot name="bad">
  <link name="base"/>
  <link name="a">
    <inertial><mass value="-1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
  </link>
  <link name="b">
    <inertial><mass value="NaN"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
    <collision><origin xyz="NaN 0 0"/><geometry><sphere radius="0.1"/></geometry></collision>
    <collision><geometry><sphere radius="0.1"/></geometry></collision>
  </link>
  <link name="c">
    <inertial><origin xyz="0 NaN 0"/><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
  </link>
  <link name="tip">
    <inertial><mass value="0"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
    <limit lower="1" upper="-1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j3" type="fixed"><parent link="b"/><child link="c"/></joint>
  <joint name="j4" type="continuous"><parent link="c"/><child link="tip"/><axis xyz="0 0 1"/></joint>
</robot>"#;
    let spec = ChainSpec {
        end_effector_link: "tip".into(),
        joint_names: vec!["j1".into(), "j2".into(), "j4".into()],
    };
    let (robot, report) = urdf::load_str(text, &spec).unwrap();
    let found: Vec<(UrdfWarningKind, &str)> = report
        .warnings
        .iter()
        .map(|w| (w.kind, w.element.as_str()))
        .collect();
    // Joints are converted before links; links in tree order; base (no <inertial>) and
    // b's second, finite collision are fine.
    assert_eq!(
        found,
        vec![
            (UrdfWarningKind::UnusableLimits, "joint \"j1\""),
            (UrdfWarningKind::InvalidMass, "link \"a\""),
            (UrdfWarningKind::InvalidMass, "link \"b\""),
            (UrdfWarningKind::NonFiniteOrigin, "link \"b\""),
            (UrdfWarningKind::NonFiniteOrigin, "link \"c\""),
            (UrdfWarningKind::InvalidMass, "link \"tip\""),
        ],
        "{:?}",
        report.warnings
    );
    assert!(report.warnings[0].reason.contains("lower 1, upper -1"));
    assert!(report.warnings[1].reason.contains("mass -1 kg"));
    assert!(report.warnings[3].reason.starts_with("collision 0:"));
    // What the warnings say was done: no limits on j1, no mass on a, b, c, tip, one
    // sphere left on b.
    assert_eq!(robot.chain_joints().next().unwrap().limits, None);
    assert!(robot.links().iter().all(|l| l.inertial.is_none()));
    assert_eq!(robot.link("b").unwrap().collisions.len(), 1);
}
