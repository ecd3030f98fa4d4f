//! Running the arm: the position controller (targets, trapezoidal interpolation, motors),
//! the simulation steps, the joint readings, and teleporting to a configuration.

use rapier3d::dynamics::{JointAxis, RigidBodyHandle};
use rapier3d::math::{Real, Vector};

use super::RobotPhysics;
use crate::SimError;

/// One step of the online trapezoidal interpolation of a joint target: moves the
/// commanded position `p` with velocity `v` toward `target` under the speed limit `v_max`
/// and the acceleration limit `a_max` (infinite = none), braking so as to stop on it.
fn interpolate(p: &mut f64, v: &mut f64, target: f64, v_max: f64, a_max: f64, dt: f64) {
    let e = target - *p;
    if e == 0.0 && *v == 0.0 {
        return;
    }
    if v_max.is_infinite() && a_max.is_infinite() {
        *p = target;
        *v = 0.0;
        return;
    }
    // The speed from which decelerating by a·dt per step (position updated with the new
    // speed) stops exactly on the target: v² + a·dt·v = 2·a·|e|.
    let braking = if a_max.is_finite() {
        0.5 * ((a_max * dt).powi(2) + 8.0 * a_max * e.abs()).sqrt() - 0.5 * a_max * dt
    } else {
        f64::INFINITY
    };
    let v_des = (e.signum() * braking.min(v_max)).clamp(-e.abs() / dt, e.abs() / dt);
    *v += (v_des - *v).clamp(-a_max * dt, a_max * dt);
    *p += *v * dt;
    if (target - *p) * e <= 0.0 {
        *p = target;
        *v = 0.0;
    }
}

impl RobotPhysics {
    /// Sets the position targets, one per chain joint (rad; m for prismatic). The
    /// controller moves toward them under the interpolation limits of
    /// [`super::PhysicsOptions`] during the following steps.
    pub fn set_targets(&mut self, q: &[f64]) -> Result<(), SimError> {
        self.arm.robot().check_dof("motor targets", q.len())?;
        if let Some(bad) = q.iter().find(|v| !v.is_finite()) {
            return Err(SimError::Config {
                key: "motor targets".to_owned(),
                value: bad.to_string(),
                reason: "not finite".to_owned(),
            });
        }
        self.targets.copy_from_slice(q);
        Ok(())
    }

    /// The position targets last set.
    pub fn targets(&self) -> &[f64] {
        &self.targets
    }

    /// The interpolated position the motors track at this moment (rad; m for prismatic).
    pub fn commanded(&self) -> &[f64] {
        &self.commanded
    }

    /// Hands the commanded position and velocity to rapier's motors.
    fn apply_motors(&mut self) {
        if !self.options.motors_on() {
            return;
        }
        let (k, c) = (
            self.options.motor_stiffness as Real,
            self.options.motor_damping as Real,
        );
        for (i, &handle) in self.joints.iter().enumerate() {
            let axis = if self.prismatic[i] {
                JointAxis::LinX
            } else {
                JointAxis::AngX
            };
            if let Some((multibody, link_id)) = self.world.multibody_joints.get_mut(handle)
                && let Some(link) = multibody.link_mut(link_id)
            {
                link.joint.data.set_motor(
                    axis,
                    self.commanded[i] as Real,
                    self.commanded_velocity[i] as Real,
                    k,
                    c,
                );
            }
        }
    }

    /// Advances the simulation by one step of [`super::PhysicsOptions::dt_s`]: interpolates
    /// the targets, updates the motors, steps rapier.
    pub fn step(&mut self) {
        let dt = self.options.dt_s;
        let limit = |v: f64| if v > 0.0 { v } else { f64::INFINITY };
        let (v_max, a_max) = (
            limit(self.options.max_speed_rad_s),
            limit(self.options.max_accel_rad_s2),
        );
        for i in 0..self.targets.len() {
            interpolate(
                &mut self.commanded[i],
                &mut self.commanded_velocity[i],
                self.targets[i],
                v_max,
                a_max,
                dt,
            );
        }
        self.apply_motors();
        self.world.step();
        self.time_s += dt;
    }

    /// Advances by `duration_s`, rounded to whole steps; returns the number of steps.
    pub fn advance(&mut self, duration_s: f64) -> usize {
        let steps = (duration_s / self.options.dt_s).round().max(0.0) as usize;
        for _ in 0..steps {
            self.step();
        }
        steps
    }

    fn coordinate(
        &self,
        i: usize,
        field: impl Fn(&rapier3d::dynamics::Multibody, usize, usize) -> f64,
    ) -> f64 {
        self.world
            .multibody_joints
            .get(self.joints[i])
            .map_or(f64::NAN, |(multibody, link_id)| {
                field(multibody, link_id, i)
            })
    }

    /// The simulated joint angles, one per chain joint (rad; m for prismatic joints).
    pub fn joint_angles(&self) -> Vec<f64> {
        (0..self.joints.len())
            .map(|i| {
                self.coordinate(i, |multibody, link_id, i| {
                    multibody.link(link_id).map_or(f64::NAN, |link| {
                        let coords = link.joint().coords();
                        // Rapier's generalized coordinates: [lin x, y, z, ang x, y, z].
                        f64::from(if self.prismatic[i] {
                            coords[0]
                        } else {
                            coords[3]
                        })
                    })
                })
            })
            .collect()
    }

    /// The simulated joint velocities, one per chain joint (rad/s; m/s for prismatic).
    pub fn joint_velocities(&self) -> Vec<f64> {
        (0..self.joints.len())
            .map(|i| {
                self.coordinate(i, |multibody, link_id, _| {
                    multibody.link(link_id).map_or(f64::NAN, |link| {
                        multibody
                            .generalized_velocity()
                            .get(link.assembly_id())
                            .map_or(f64::NAN, |&v| f64::from(v))
                    })
                })
            })
            .collect()
    }

    /// Teleports the arm to `q` (one value per chain joint) at rest, and sets the motor
    /// targets to `q`. The colliders and the scene queries follow at once.
    pub fn set_configuration(&mut self, q: &[f64]) -> Result<(), SimError> {
        self.teleport(q)?;
        // Move the colliders and refresh the broad phase so scene queries see the new pose.
        self.world.detect_collisions(&(), &());
        // The collision-only pass consumes the bodies' modification flags without telling
        // rapier's island manager, so a body inserted since the last step (a brush) would
        // never be simulated. Flag every body again; the next step registers them.
        let handles: Vec<RigidBodyHandle> = self.world.bodies.iter().map(|(h, _)| h).collect();
        for handle in handles {
            let _ = self.world.bodies.get_mut(handle);
        }
        Ok(())
    }

    pub(super) fn teleport(&mut self, q: &[f64]) -> Result<(), SimError> {
        self.set_targets(q)?;
        self.commanded.copy_from_slice(q);
        self.commanded_velocity.fill(0.0);
        self.apply_motors();
        let Some(&first) = self.joints.first() else {
            return Ok(());
        };
        let robot_name = self.arm.robot().name().to_owned();
        let gone = || SimError::Physics {
            robot: robot_name.clone(),
            reason: "the arm's multibody is gone".to_owned(),
        };
        let mut link_ids = Vec::with_capacity(self.joints.len());
        for &handle in &self.joints {
            link_ids.push(self.world.multibody_joints.get(handle).ok_or_else(gone)?.1);
        }
        let world = &mut self.world;
        let (multibody, _) = world.multibody_joints.get_mut(first).ok_or_else(gone)?;
        // Settle the root type (a fixed base has no root degrees of freedom) before using
        // the links' degree-of-freedom offsets.
        multibody.forward_kinematics(&world.bodies, true);
        let mut displacement = vec![0.0; multibody.ndofs()];
        for (i, &link_id) in link_ids.iter().enumerate() {
            let link = multibody.link(link_id).ok_or_else(gone)?;
            let coords = link.joint().coords();
            let current = if self.prismatic[i] {
                coords[0]
            } else {
                coords[3]
            };
            if let Some(d) = displacement.get_mut(link.assembly_id()) {
                *d = q[i] as Real - current;
            }
        }
        multibody.apply_displacements(&displacement);
        multibody.generalized_velocity_mut().fill(0.0);
        multibody.forward_kinematics(&world.bodies, false);
        multibody.update_rigid_bodies(&mut world.bodies, true);
        for &body in &self.bodies {
            if let Some(rb) = world.bodies.get_mut(body) {
                rb.set_linvel(Vector::ZERO, false);
                rb.set_angvel(Vector::ZERO, false);
            }
        }
        // `update_rigid_bodies` moves the bodies without flagging the move, so the
        // colliders would stay behind: re-attaching them recomputes their world pose.
        for &handle in self.link_colliders.iter().flatten() {
            if let Some(collider) = world.colliders.get_mut(handle)
                && let Some(&local) = collider.position_wrt_parent()
            {
                collider.set_position_wrt_parent(local);
            }
        }
        Ok(())
    }
}
