//! Forward kinematics of the UR5 URDFs against the published DH model, the end-effector
//! Jacobian against finite differences, and the default arm configuration.
//!
//! Frames compared (see `rhi_sim::robot::kinematics`): the DH model gives DH frame 6 in
//! the DH base frame; in both URDFs the DH base is `base_link_inertia` (= `base_link`
//! turned by π about z) and frame 6 is `wrist_3_link` = `tool0`. So the tests compare
//! `base_link_from_tool0(q)` with `Rz(π) · A1(q1) ⋯ A6(q6)`, the A_i written out here
//! from the textbook formula, independent of the library's DH code. Intermediate link i
//! is DH frame i−1 · Rz(θ_i) Tz(d_i), i.e. DH frame i before its Tx(a_i) Rx(α_i).

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
use std::path::PathBuf;

use nalgebra::{Isometry3, Matrix4, Point3, Vector3};
use rhi_sim::SimError;
use rhi_sim::robot::kinematics::ur5_dh_base_link_from_tool0;
use rhi_sim::robot::urdf::{self, ChainSpec};
use rhi_sim::robot::{Arm, ArmConfig, Robot, Shape, UR5_URDF, UrdfWarningKind};

/// The published UR5 DH table (d, a, α), standard convention.
const D: [f64; 6] = [0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823];
const A: [f64; 6] = [0.0, -0.425, -0.39225, 0.0, 0.0, 0.0];
const ALPHA: [f64; 6] = [FRAC_PI_2, 0.0, 0.0, FRAC_PI_2, -FRAC_PI_2, 0.0];

/// A_i = Rz(θ) Tz(d) Tx(a) Rx(α) as the textbook matrix.
fn dh_matrix(i: usize, theta: f64) -> Matrix4<f64> {
    let (ct, st) = (theta.cos(), theta.sin());
    let (ca, sa) = (ALPHA[i].cos(), ALPHA[i].sin());
    Matrix4::new(
        ct,
        -st * ca,
        st * sa,
        A[i] * ct, //
        st,
        ct * ca,
        -ct * sa,
        A[i] * st, //
        0.0,
        sa,
        ca,
        D[i], //
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// DH frame `n` (1..=6) in the DH base frame.
fn dh_frame(n: usize, q: &[f64]) -> Matrix4<f64> {
    (0..n).fold(Matrix4::identity(), |m, i| m * dh_matrix(i, q[i]))
}

fn rz_pi() -> Matrix4<f64> {
    Matrix4::new(
        -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    )
}

/// Deterministic uniform numbers in [0, 1) (SplitMix64), so the tests need no RNG crate.
struct Uniform(u64);
impl Uniform {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn angles(&mut self, n: usize) -> Vec<f64> {
        (0..n).map(|_| (2.0 * self.next() - 1.0) * PI).collect()
    }
}

fn max_abs(m: &Matrix4<f64>) -> f64 {
    m.iter().fold(0.0, |a: f64, v| a.max(v.abs()))
}

fn project_robot() -> Robot {
    let (robot, report) = urdf::load_ur5().unwrap();
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    robot
}

/// Compares `tool0` (position 1e-6 m, rotation entries 1e-9) and every DH frame link with
/// the DH model at random configurations.
fn check_against_dh(robot: &Robot, seed: u64, n: usize) {
    let mut rng = Uniform(seed);
    let dh_links = [
        "shoulder_link",
        "upper_arm_link",
        "forearm_link",
        "wrist_1_link",
        "wrist_2_link",
        "wrist_3_link",
    ];
    for _ in 0..n {
        let q = rng.angles(6);
        let tool0 = robot.link_pose("tool0", &q).unwrap().to_homogeneous();
        let expected = rz_pi() * dh_frame(6, &q);
        let dp = (tool0.fixed_view::<3, 1>(0, 3) - expected.fixed_view::<3, 1>(0, 3)).norm();
        assert!(dp < 1e-6, "tool0 position off by {dp} m at {q:?}");
        let dr = (tool0.fixed_view::<3, 3>(0, 0) - expected.fixed_view::<3, 3>(0, 0))
            .abs()
            .max();
        assert!(dr < 1e-9, "tool0 rotation off by {dr} at {q:?}");
        // Any link frame: the DH base and every DH frame.
        let base = robot
            .link_pose("base_link_inertia", &q)
            .unwrap()
            .to_homogeneous();
        for (i, name) in dh_links.iter().enumerate() {
            let frame = robot.link_pose(name, &q).unwrap().to_homogeneous();
            let got = base.try_inverse().unwrap() * frame;
            // URDF link i = DH frame i−1 · Rz(θ_i) Tz(d_i): DH frame i before its
            // Tx(a_i) Rx(α_i) (which vanish for i = 6).
            let (ct, st) = (q[i].cos(), q[i].sin());
            let rz_tz = Matrix4::new(
                ct, -st, 0.0, 0.0, st, ct, 0.0, 0.0, 0.0, 0.0, 1.0, D[i], 0.0, 0.0, 0.0, 1.0,
            );
            let err = max_abs(&(got - dh_frame(i, &q) * rz_tz));
            assert!(err < 1e-6, "{name} off by {err} at {q:?}");
        }
    }
}

#[test]
fn project_urdf_fk_matches_the_dh_model() {
    let robot = project_robot();
    assert_eq!(robot.joint_names(), rhi_sim::robot::UR5_JOINTS.to_vec());
    assert_eq!(robot.root_link().name, "base_link");
    assert_eq!(robot.end_effector_link().name, "tool0");
    check_against_dh(&robot, 1, 300);
}

#[test]
fn library_dh_model_matches_the_textbook_matrices() {
    let mut rng = Uniform(2);
    for _ in 0..100 {
        let q = rng.angles(6);
        let err = max_abs(
            &(ur5_dh_base_link_from_tool0(&q).to_homogeneous() - rz_pi() * dh_frame(6, &q)),
        );
        assert!(err < 1e-12, "{err}");
    }
}

#[test]
fn link_poses_agree_with_link_pose() {
    let robot = project_robot();
    let q = Uniform(3).angles(6);
    let all = robot.link_poses(&q).unwrap();
    for (link, pose) in robot.links().iter().zip(&all) {
        let one = robot.link_pose(&link.name, &q).unwrap();
        assert!(
            (one.to_homogeneous() - pose.to_homogeneous()).abs().max() < 1e-12,
            "{}",
            link.name
        );
    }
}

/// The official ROS-Industrial file, vendored with its licence in
/// `tests/data/ros-industrial/` (see the README there).
fn official_urdf() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/ros-industrial/ur5.urdf")
}

#[test]
fn official_urdf_loads_with_mesh_fallbacks_and_matches_the_dh_model() {
    let path = official_urdf();
    let (robot, report) = urdf::load_file(&path, &ChainSpec::default()).unwrap();
    assert_eq!(robot.joint_names(), rhi_sim::robot::UR5_JOINTS.to_vec());
    // Seven links carry a collision mesh; each is replaced and reported.
    let replaced: Vec<&str> = robot
        .links()
        .iter()
        .filter(|l| l.collisions.iter().any(|c| c.replaces_mesh.is_some()))
        .map(|l| l.name.as_str())
        .collect();
    assert_eq!(replaced.len(), 7, "{replaced:?}");
    let mesh_warnings = report
        .warnings
        .iter()
        .filter(|w| w.kind == UrdfWarningKind::MeshReplaced && w.reason.contains("package://"))
        .count();
    assert_eq!(mesh_warnings, 7, "{:?}", report.warnings);
    // The fallback is the solid of the link inertia: ur_description's inertias are
    // cylinders (forearm r = 0.06 m, L = 0.39225 m).
    let forearm = robot.link("forearm_link").unwrap();
    match forearm.collisions[0].shape {
        Shape::Cylinder { radius_m, length_m } => {
            assert!(
                (radius_m - 0.06).abs() < 1e-6 && (length_m - 0.39225).abs() < 1e-5,
                "{radius_m} {length_m}"
            );
        }
        other => panic!("forearm fallback {other:?}"),
    }
    check_against_dh(&robot, 4, 300);
    println!(
        "official {}: {} warnings, tool0 FK = DH model at 300 random configurations",
        path.display(),
        report.warnings.len()
    );
    for warning in &report.warnings {
        println!("  {warning}");
    }

    // Same FK as the project's URDF for every link both have.
    let project = project_robot();
    let mut rng = Uniform(5);
    for _ in 0..50 {
        let q = rng.angles(6);
        for link in project.links() {
            let a = project.link_pose(&link.name, &q).unwrap();
            let b = robot.link_pose(&link.name, &q).unwrap();
            let err = (a.translation.vector - b.translation.vector).norm();
            assert!(err < 1e-6, "{} differs by {err} m", link.name);
        }
    }
}

#[test]
fn end_effector_jacobian_matches_finite_differences() {
    let arm = Arm::ur5(ArmConfig::default()).unwrap();
    let mut rng = Uniform(6);
    let h = 1e-6;
    for _ in 0..50 {
        let x = rng.angles(3);
        let (p, jac) = arm.end_effector_jacobian(&x).unwrap();
        assert!((p - arm.end_effector_x(&x).unwrap()).norm() < 1e-12);
        for d in 0..3 {
            let (mut plus, mut minus) = (x.clone(), x.clone());
            plus[d] += h;
            minus[d] -= h;
            let fd = (arm.end_effector_x(&plus).unwrap() - arm.end_effector_x(&minus).unwrap())
                / (2.0 * h);
            let err = (fd - jac.column(d)).norm();
            assert!(err < 1e-8, "column {d}: {err}");
        }
        // The full Jacobian over all six joints, with a tilted, offset base.
        let config = ArmConfig {
            base_xyz_m: [0.1, -0.2, 0.5],
            base_rpy_rad: [0.1, -0.2, 0.7],
            end_effector_point_m: [0.01, 0.02, 0.05],
            ..Default::default()
        };
        let tilted = Arm::ur5(config).unwrap();
        let q = rng.angles(6);
        let (_, jq) = tilted.end_effector_jacobian_q(&q).unwrap();
        for d in 0..6 {
            let (mut plus, mut minus) = (q.clone(), q.clone());
            plus[d] += h;
            minus[d] -= h;
            let fd = (tilted.end_effector(&plus).unwrap() - tilted.end_effector(&minus).unwrap())
                / (2.0 * h);
            assert!((fd - jq.column(d)).norm() < 1e-8, "joint {d}");
        }
    }
}

#[test]
fn default_pose_puts_the_hand_on_the_table() {
    let arm = Arm::ur5(ArmConfig::default()).unwrap();
    assert_eq!(arm.n_estimated(), 3);
    assert_eq!(arm.estimated_indices(), &[0, 1, 2]);
    let hand = arm.end_effector(arm.home_q()).unwrap();
    // By hand: upper arm 45° down, forearm horizontal, wrist continuing it, flange down.
    let (d1, a2, a3, d4, d5, d6) = (0.089159, 0.425, 0.39225, 0.10915, 0.09465, 0.0823);
    let c = FRAC_PI_4.cos();
    let expected = Point3::new(a2 * c + a3 + d5, d4, 0.32 + d1 - a2 * c - d6);
    assert!((hand - expected).norm() < 1e-9, "{hand} vs {expected}");
    assert!(
        hand.z > 0.0 && hand.z < 0.05,
        "the hand is just above the table top"
    );
    // The forearm is horizontal: its x axis has no vertical component.
    let forearm = arm.link_pose("forearm_link", arm.home_q()).unwrap();
    assert!((forearm.rotation * Vector3::x()).z.abs() < 1e-12);
    // The tool flange faces the table.
    let tool = arm.link_pose("tool0", arm.home_q()).unwrap();
    assert!(((tool.rotation * Vector3::z()) + Vector3::z()).norm() < 1e-9);
    // x ↔ q round trip.
    let x = arm.home_x();
    assert_eq!(arm.q_from_x(&x).unwrap(), arm.home_q().to_vec());
    assert_eq!(arm.x_from_q(arm.home_q()).unwrap(), x);
}

#[test]
fn moved_arm_is_translated() {
    let arm = Arm::ur5(ArmConfig::default()).unwrap();
    let offset = Isometry3::translation(0.0, -0.15, 0.0);
    let fake = arm.moved(&offset);
    let x = [0.1, 0.6, -0.5];
    let shift = fake.end_effector_x(&x).unwrap() - arm.end_effector_x(&x).unwrap();
    assert!((shift - Vector3::new(0.0, -0.15, 0.0)).norm() < 1e-12);
    assert!((fake.config().base_xyz_m[1] + 0.15).abs() < 1e-12);
}

#[test]
fn bad_arm_configurations_are_typed_errors() {
    let unknown = ArmConfig {
        estimated_joints: vec!["shoulder_pan_joint".into(), "knee_joint".into()],
        ..Default::default()
    };
    match Arm::ur5(unknown) {
        Err(SimError::Config { key, value, .. }) => {
            assert_eq!(key, "arm.estimated_joints");
            assert_eq!(value, "knee_joint");
        }
        other => panic!("{other:?}"),
    }
    let short = ArmConfig {
        fixed_pose_rad: vec![0.0; 5],
        ..Default::default()
    };
    assert!(
        matches!(Arm::ur5(short), Err(SimError::Config { key, .. }) if key == "arm.fixed_pose_rad")
    );
    let arm = Arm::ur5(ArmConfig::default()).unwrap();
    assert!(matches!(
        arm.end_effector_x(&[0.0; 2]),
        Err(SimError::JointCount {
            expected: 3,
            got: 2,
            ..
        })
    ));
    assert!(matches!(
        arm.link_pose("hand", arm.home_q()),
        Err(SimError::UnknownFrame { .. })
    ));
}

#[test]
fn a_held_pose_outside_the_urdf_limits_is_rejected() {
    // The project's UR5 with the elbow limited to [0, 0.1] rad; the default pose holds
    // the elbow at −π/4 = −0.785 rad, outside.
    let block = UR5_URDF.find("name=\"elbow_joint\"").unwrap();
    let full = "<limit lower=\"-3.141592653589793\" upper=\"3.141592653589793\"";
    let at = block + UR5_URDF[block..].find(full).unwrap();
    let limited = format!(
        "{}<limit lower=\"0\" upper=\"0.1\"{}",
        &UR5_URDF[..at],
        &UR5_URDF[at + full.len()..]
    );
    let (robot, _) = urdf::load_str(&limited, &ChainSpec::default()).unwrap();
    let elbow = robot.joint_index("elbow_joint").unwrap();
    assert_eq!(
        robot.chain_joints().nth(elbow).unwrap().limits,
        Some([0.0, 0.1])
    );
    assert!((ArmConfig::default().fixed_pose_rad[elbow] + FRAC_PI_4).abs() < 1e-15);
    match Arm::new(robot.clone(), ArmConfig::default()) {
        Err(SimError::Config { key, reason, .. }) => {
            assert_eq!(key, "arm.fixed_pose_rad");
            assert!(reason.contains("elbow_joint"), "{reason}");
            assert!(reason.contains("[0, 0.1]"), "{reason}");
        }
        other => panic!("expected a config error, got {other:?}"),
    }
    // Inside the limits (and on a bound) the same robot is accepted.
    for angle in [0.05, 0.0, 0.1] {
        let mut config = ArmConfig::default();
        config.fixed_pose_rad[elbow] = angle;
        assert!(Arm::new(robot.clone(), config).is_ok(), "{angle}");
    }
}

#[test]
fn the_end_effector_of_the_estimated_joints_is_that_of_the_full_joint_vector_bit_for_bit() {
    // end_effector_x keeps the tip side of the walk that the fixed pose holds: with the
    // paper's proximal joints estimated (the wrist side kept), with the wrist estimated
    // (nothing kept), and with joints out of chain order.
    let joints = |names: &[&str]| names.iter().map(|n| (*n).to_owned()).collect::<Vec<_>>();
    let configs = [
        ArmConfig::default(),
        ArmConfig {
            estimated_joints: joints(&["wrist_3_joint"]),
            ..ArmConfig::default()
        },
        ArmConfig {
            estimated_joints: joints(&["elbow_joint", "shoulder_pan_joint", "wrist_1_joint"]),
            ..ArmConfig::default()
        },
    ];
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for config in configs {
        let arm = Arm::ur5(config).unwrap();
        let moved = arm.moved(&Isometry3::translation(0.3, -0.1, 0.0));
        for _ in 0..50 {
            let x: Vec<f64> = (0..arm.n_estimated())
                .map(|_| (uniform() - 0.5) * 2.0 * PI)
                .collect();
            for a in [&arm, &moved] {
                let via_q = a.end_effector(&a.q_from_x(&x).unwrap()).unwrap();
                let direct = a.end_effector_x(&x).unwrap();
                for k in 0..3 {
                    assert_eq!(direct[k].to_bits(), via_q[k].to_bits(), "{x:?}");
                }
            }
        }
    }
}
