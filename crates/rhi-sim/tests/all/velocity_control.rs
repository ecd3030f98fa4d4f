//! Velocity control of the UR5 in rapier and the clamped arm (SPEC.md §3, "Velocity control
//! and the clamped arm"): a constant command moves the joint at that velocity (the
//! physical law q(t) = q(t0) + v·(t − t0)), commands are clamped to the URDF limits,
//! holding turns itself off while the arm moves, and clamped the arm stays put while the
//! controller's torque points along the push the clamp resists.
#![allow(clippy::needless_range_loop)]

use std::f64::consts::PI;

use rhi_sim::robot::{Arm, ArmConfig, PhysicsOptions, RobotPhysics};

fn physics() -> RobotPhysics {
    let arm = Arm::ur5(ArmConfig::default()).unwrap();
    RobotPhysics::new(&arm, &PhysicsOptions::default()).unwrap()
}

/// Tolerance of the velocity law. The commanded velocity reaches the command under the
/// acceleration limit (1.4 rad/s²: 0.29 s for 0.4 rad/s); the motors are a critically
/// damped PD law with natural frequency ω = √k = 100 rad/s and the commanded velocity fed
/// forward, so once the command is reached their tracking error decays like
/// (1 + ωt)·e^(−ωt): below 1e-9 of the ramp 0.25 s later. What remains is rapier's f32 arithmetic (a joint coordinate of
/// order 1 rad has a resolution of 1.2e-7 rad) and the coupling between the links, which
/// the stiff motors reject. 1e-3 relative is three orders of magnitude above the first and
/// far below any effect the experiment reads.
const VELOCITY_RTOL: f64 = 1e-3;

#[test]
fn a_constant_command_moves_the_joint_at_that_velocity() {
    for joint in 0..3 {
        let mut p = physics();
        let q0 = p.joint_angles();
        let mut v = vec![0.0; 6];
        v[joint] = if joint == 1 { -0.4 } else { 0.4 };
        // At rest the arm is held ...
        p.advance(0.1);
        let held_before = p.held_steps();
        assert!(held_before > 0);
        p.set_velocity_command(&v).unwrap();
        p.advance(0.6);
        let q_a = p.joint_angles();
        p.advance(1.0);
        let q_b = p.joint_angles();
        let measured = (q_b[joint] - q_a[joint]) / 1.0;
        eprintln!(
            "joint {joint}: commanded {} rad/s, measured {measured:.6} rad/s, reading {:.6}",
            v[joint],
            p.joint_velocities()[joint]
        );
        assert!(
            (measured - v[joint]).abs() <= VELOCITY_RTOL * v[joint].abs(),
            "joint {joint}: {measured} vs {}",
            v[joint]
        );
        // Rapier's velocity reading (the solver's velocity after its position-bias pass)
        // sits a little below the displacement rate; within 3 %.
        assert!((p.joint_velocities()[joint] - v[joint]).abs() <= 0.03 * v[joint].abs());
        // The other joints hold their angles.
        for other in (0..6).filter(|&o| o != joint) {
            assert!((q_b[other] - q0[other]).abs() < 1e-3, "joint {other} moved");
        }
        // ... but holding never skipped a step while it moved.
        assert_eq!(p.held_steps(), held_before, "joint {joint}");
    }
}

#[test]
fn the_command_is_clamped_to_the_urdf_velocity_limit() {
    let arm = Arm::ur5(ArmConfig::default()).unwrap();
    // A faster acceleration limit, so the commanded velocity reaches π in 0.31 s and no
    // joint runs into a position limit (the default 1.4 rad/s² takes 2.2 s).
    let options = PhysicsOptions {
        max_accel_rad_s2: 10.0,
        ..PhysicsOptions::default()
    };
    for joint in 0..3 {
        let mut p = RobotPhysics::new(&arm, &options).unwrap();
        // The UR5's URDF limits every joint to π rad/s.
        let limits: Vec<f64> = p.arm().robot().chain_joints().map(|j| j.velocity).collect();
        assert_eq!(limits, vec![PI; 6]);
        // Toward the joint's farther position limit.
        let q0 = p.joint_angles();
        let [lo, hi] = p
            .arm()
            .robot()
            .chain_joints()
            .nth(joint)
            .unwrap()
            .limits
            .unwrap();
        let toward = if q0[joint] < 0.5 * (lo + hi) {
            1.0
        } else {
            -1.0
        };
        let mut asked = [0.0; 6];
        asked[joint] = 10.0 * toward;
        asked[(joint + 1) % 3] = 0.05;
        let got = p.set_velocity_command(&asked).unwrap().to_vec();
        let mut want = vec![0.0; 6];
        want[joint] = PI * toward;
        want[(joint + 1) % 3] = 0.05;
        assert_eq!(got, want);
        assert_eq!(p.velocity_command().unwrap(), got.as_slice());
        // Never faster than the limit, beyond the servo's overshoot ...
        let mut fastest = 0.0_f64;
        for _ in 0..80 {
            p.step();
            fastest = fastest.max(p.joint_velocities()[joint].abs());
        }
        let q_a = p.joint_angles();
        for _ in 0..100 {
            p.step();
            fastest = fastest.max(p.joint_velocities()[joint].abs());
        }
        let q_b = p.joint_angles();
        eprintln!("joint {joint}: fastest {fastest:.6} rad/s at the limit π");
        // The servo overshoots once, where the acceleration ramp ends: the PD motors,
        // with the velocity fed forward but not the acceleration, lag the ramp and close
        // the lag when it stops (a critically damped law alone would overshoot by
        // a/(e·ω) = 0.037 rad/s; the links' coupling adds to it). Measured at 10 rad/s²:
        // 0.27 %, 1.0 %, 2.1 % above π for joints 0, 1, 2. Asserted: below 3 %, a measured
        // bound, not a derived one. The command itself never exceeds π (above).
        assert!(fastest <= PI * 1.03, "joint {joint}: {fastest}");
        // ... and at it: the displacement over the last 0.5 s is π·0.5.
        let rate = (q_b[joint] - q_a[joint]) / 0.5;
        assert!(
            (rate - got[joint]).abs() <= VELOCITY_RTOL * PI,
            "joint {joint}: {rate}"
        );
        // Bad commands are typed errors and change nothing.
        assert!(p.set_velocity_command(&[0.0; 5]).is_err());
        assert!(
            p.set_velocity_command(&[f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0])
                .is_err()
        );
        assert_eq!(p.velocity_command().unwrap(), got.as_slice());
        // Position control again.
        let q = p.joint_angles();
        p.set_targets(&q).unwrap();
        assert!(p.velocity_command().is_none());
    }
}

#[test]
fn clamped_the_arm_stays_and_the_torque_pushes_along_the_command() {
    let mut p = physics();
    let q0 = p.joint_angles();
    p.set_clamped(true);
    let push = [0.5, -0.3, 0.2, 0.0, 0.0, 0.0];
    p.set_velocity_command(&push).unwrap();
    let mut torques = Vec::new();
    for _ in 0..20 {
        p.advance(0.05);
        torques.push(p.requested_torques().unwrap());
    }
    assert!(p.is_clamped());
    // The arm does not move: bit for bit.
    assert_eq!(p.joint_angles(), q0);
    let efforts: Vec<f64> = p.arm().robot().chain_joints().map(|j| j.effort).collect();
    let last = torques.last().unwrap().clone();
    eprintln!("requested torques (N m) for the push {push:?}: {last:?}");
    for tau in &torques {
        for d in 0..6 {
            assert!(tau[d].is_finite() && tau[d].abs() <= efforts[d], "{tau:?}");
            if push[d] != 0.0 {
                // Along the push: the clamp resists it with −τ.
                assert!(tau[d] * push[d] > 0.0, "joint {d}: {tau:?}");
            } else {
                assert!(tau[d].abs() < 1e-9, "joint {d}: {tau:?}");
            }
        }
        // The arm is still, so the torque is constant.
        assert_eq!(tau, &last);
    }
    // Twice the push, twice the torque (below the effort caps): the law is linear.
    let double: Vec<f64> = push.iter().map(|v| 2.0 * v).collect();
    p.set_velocity_command(&double).unwrap();
    let tau2 = p.requested_torques().unwrap();
    for d in 0..3 {
        if tau2[d].abs() < efforts[d] {
            assert!(
                (tau2[d] - 2.0 * last[d]).abs() <= 1e-12 * tau2[d].abs(),
                "joint {d}"
            );
        }
    }
    // Unclamped, the same command moves the arm in the direction of the torque.
    p.set_velocity_command(&push).unwrap();
    p.set_clamped(false);
    p.advance(0.5);
    let q1 = p.joint_angles();
    for d in 0..3 {
        assert!((q1[d] - q0[d]) * last[d] > 0.0, "joint {d}");
    }
}
