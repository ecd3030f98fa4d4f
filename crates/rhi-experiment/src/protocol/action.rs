//! The action of active inference in a trial (SPEC.md "Action (active inference)"): after
//! each estimator step the estimator's [`Action`] commands the live world's joint
//! velocities, or, clamped, the motors hold the arm and the torques the controller asks
//! for are the measurement. The closed-loop trial and reaching both run it.

use nalgebra::{DMatrix, DVector};
use rhi_core::fe::{Action, ActionSenses, State};
use rhi_sim::robot::Arm;
use rhi_sim::world::World;
use serde::Serialize;

use super::observe::{Acted, Observer, Step};
use super::row::TrialRow;
use crate::ExperimentError;

/// When the action acts and what it measures.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ActionTiming {
    /// Whether the action acts at all (off: the arm is held, as in a perceptual trial).
    pub(crate) enabled: bool,
    /// Whether the arm is clamped from `start` on (the torques are the measurement).
    pub(crate) clamped: bool,
    /// The tick the stimulation starts at: the arm's reference is the tick before it, the
    /// commands follow from it (0 for reaching: from the first tick).
    pub(crate) start: usize,
}

/// The action over a trial and what it adds to the trial's row.
pub(crate) struct ActionLoop {
    act: Action,
    timing: ActionTiming,
    arm: Arm,
    estimated: Vec<usize>,
    full_command: Vec<f64>,
    direction: [f64; 3],
    wants_torques: bool,
    torques: Vec<f64>,
    ee_start: Option<[f64; 3]>,
    peak_cm: f64,
    last_displacement_cm: f64,
    force_sum: f64,
    force_n: usize,
    max_command: f64,
}

impl ActionLoop {
    /// The action `act` on the arm `arm` (the world's), displacements measured along
    /// `direction` (toward the fake arm); the requested torques are read after every command
    /// when clamped or when `wants_torques` (a record or a log shows them).
    pub(crate) fn new(
        act: Action,
        timing: ActionTiming,
        arm: Arm,
        direction: [f64; 3],
        wants_torques: bool,
    ) -> Self {
        let estimated = arm.estimated_indices().to_vec();
        let full_command = vec![0.0; arm.robot().dof()];
        Self {
            act,
            wants_torques: wants_torques || timing.clamped,
            timing,
            arm,
            estimated,
            full_command,
            direction,
            torques: Vec::new(),
            ee_start: None,
            peak_cm: 0.0,
            last_displacement_cm: 0.0,
            force_sum: 0.0,
            force_n: 0,
            max_command: 0.0,
        }
    }

    /// Before tick `k` of `world`: the arm is clamped from the stimulation's start.
    pub(crate) fn before_tick(&mut self, k: usize, world: &mut World) {
        if self.timing.enabled && self.timing.clamped && k == self.timing.start {
            world.physics_mut().set_clamped(true);
        }
    }

    fn horizontal_cm(&self, p: [f64; 3], q: [f64; 3]) -> f64 {
        let u = self.direction;
        100.0 * ((p[0] - q[0]) * u[0] + (p[1] - q[1]) * u[1])
    }

    /// After step `k` (estimator state `state`, what the action reads besides it `senses`,
    /// true end-effector `ee`, true estimated joints `x_true`): the command for the next
    /// tick of `world`, from the tick before the stimulation's on.
    ///
    /// # Errors
    /// The action's and the world's.
    pub(crate) fn act(
        &mut self,
        k: usize,
        state: &State,
        senses: &ActionSenses<'_>,
        ee: [f64; 3],
        x_true: &[f64],
        world: &mut World,
    ) -> Result<Acted<'_>, ExperimentError> {
        // From the tick before the stimulation's (its end is the reference) on.
        if !(self.timing.enabled && k + 1 >= self.timing.start) {
            return Ok(Acted::Held);
        }
        let start = *self.ee_start.get_or_insert(ee);
        if k + 1 == self.timing.start {
            return Ok(Acted::Reference);
        }
        self.last_displacement_cm = self.horizontal_cm(ee, start);
        if self.last_displacement_cm.abs() > self.peak_cm.abs() {
            self.peak_cm = self.last_displacement_cm;
        }
        let command = self.act.step_observed(state, Some(senses))?;
        for (d, &i) in self.estimated.iter().enumerate() {
            self.full_command[i] = command[d];
            self.max_command = self.max_command.max(command[d].abs());
        }
        let physics = world.physics_mut();
        physics.set_velocity_command(&self.full_command)?;
        self.torques.clear();
        if self.wants_torques {
            let tau_full = physics.requested_torques()?;
            self.torques
                .extend(self.estimated.iter().map(|&i| tau_full[i]));
        }
        let mut force_n = None;
        if self.timing.clamped {
            // ∂p/∂x of the estimated joints, analytic (rhi-sim's kinematics).
            let (_, jac) = self.arm.end_effector_jacobian(x_true)?;
            let jac = DMatrix::from_iterator(3, jac.ncols(), jac.iter().copied());
            let f = least_squares_force(&jac, &self.torques);
            let toward = f[0] * self.direction[0] + f[1] * self.direction[1];
            self.force_sum += toward;
            self.force_n += 1;
            force_n = Some(toward);
        }
        Ok(Acted::Command {
            command,
            torques: &self.torques,
            displacement_cm: self.last_displacement_cm,
            force_n,
        })
    }

    /// The action's columns of the row, after the last step.
    pub(crate) fn row(&self, row: TrialRow) -> ActionRow {
        ActionRow {
            row,
            action: self.timing.enabled,
            clamped: self.timing.enabled && self.timing.clamped,
            true_displacement_cm: self.last_displacement_cm,
            peak_true_displacement_cm: self.peak_cm,
            force_toward_fake_n: if self.force_n > 0 {
                self.force_sum / self.force_n as f64
            } else {
                f64::NAN
            },
            max_command_rad_s: self.max_command,
        }
    }

    /// The largest |a| commanded so far, rad/s.
    pub(crate) fn max_command_rad_s(&self) -> f64 {
        self.max_command
    }
}

/// A closed-loop trial's row: the perceptual row and what the action did. Its columns are
/// the trial table's followed by the action's (one flat row, for CSV).
#[derive(Debug, Clone, Serialize)]
pub struct ActionRow {
    /// The trial's row, as [`crate::Lab::run_trial`] computes it (its drift is the
    /// estimate's, against the true joints of each step).
    #[serde(flatten)]
    pub row: TrialRow,
    /// Whether the action was on.
    pub action: bool,
    /// Whether the arm was clamped (only with the action on).
    pub clamped: bool,
    /// Displacement of the true end-effector toward the fake arm from the stimulation's
    /// start to the trial's end, cm (horizontal, along the drift's direction; 0 clamped).
    pub true_displacement_cm: f64,
    /// Its largest value during the stimulation, cm (signed: the extreme toward or away).
    pub peak_true_displacement_cm: f64,
    /// Under clamped: the mean over the stimulation of the horizontal end-effector force
    /// toward the fake arm, N, from the requested joint torques through the arm's Jacobian
    /// (least squares F = argmin ‖Jᵀ F − τ‖). NaN when not clamped.
    pub force_toward_fake_n: f64,
    /// Largest |a| the action commanded, rad/s.
    pub max_command_rad_s: f64,
}

impl PartialEq for ActionRow {
    /// As [`TrialRow`]'s: column by column, a NaN equal to a NaN (the free arm's force).
    fn eq(&self, other: &Self) -> bool {
        crate::rows::same_row(self, other)
    }
}

/// The least-squares end-effector force F (3 values, N) with Jᵀ F = τ, for a 3 × n
/// Jacobian `jacobian` (row-major): the normal equations (J Jᵀ) F = J τ, solved by
/// nalgebra's LU. NaN when J Jᵀ is singular.
pub fn end_effector_force(jacobian: &[f64], tau: &[f64]) -> [f64; 3] {
    least_squares_force(&DMatrix::from_row_slice(3, tau.len(), jacobian), tau)
}

fn least_squares_force(j: &DMatrix<f64>, tau: &[f64]) -> [f64; 3] {
    let tau = DVector::from_column_slice(tau);
    (j * j.transpose())
        .lu()
        .solve(&(j * tau))
        .map_or([f64::NAN; 3], |f| [f[0], f[1], f[2]])
}

/// One step of a closed-loop or reaching trial's action record (for the log, the figures).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActionStep {
    /// World time after the tick, s.
    pub time_s: f64,
    /// The command a after this step, rad/s, one per estimated joint (0 before the action
    /// starts).
    pub command_rad_s: Vec<f64>,
    /// The joint torques the controller asks for after this step, N·m, one per estimated
    /// joint ([`rhi_sim::robot::RobotPhysics::requested_torques`]; 0 under position
    /// control).
    pub torques_nm: Vec<f64>,
    /// The true end-effector, world frame, m.
    pub end_effector_m: [f64; 3],
    /// The end-effector at the belief x̂ after this step (forward kinematics), m.
    pub believed_end_effector_m: [f64; 3],
    /// The belief x̂ after this step, rad.
    pub belief_rad: Vec<f64>,
    /// The true estimated joints, rad.
    pub joints_rad: Vec<f64>,
}

/// The observer that keeps one [`ActionStep`] per tick.
#[derive(Debug, Default)]
pub(crate) struct ActionRecord {
    pub(crate) steps: Vec<ActionStep>,
}

impl ActionRecord {
    pub(crate) fn with_capacity(n: usize) -> Self {
        Self {
            steps: Vec::with_capacity(n),
        }
    }
}

impl Observer for ActionRecord {
    fn step(&mut self, s: &Step<'_>) -> Result<(), ExperimentError> {
        let n = s.x_true.len();
        let believed = s.world.arm().end_effector_x(s.state.belief())?;
        // The command and the torques of this step are filled in once known (`acted`).
        self.steps.push(ActionStep {
            time_s: s.tick.time_s,
            command_rad_s: vec![0.0; n],
            torques_nm: vec![0.0; n],
            end_effector_m: s.tick.truth.end_effector_m,
            believed_end_effector_m: [believed.x, believed.y, believed.z],
            belief_rad: s.state.belief().to_vec(),
            joints_rad: s.tick.truth.estimated_joints_rad.clone(),
        });
        Ok(())
    }

    fn acted(&mut self, _time_s: f64, acted: &Acted<'_>) -> Result<(), ExperimentError> {
        if let (
            Acted::Command {
                command, torques, ..
            },
            Some(last),
        ) = (acted, self.steps.last_mut())
        {
            for (to, from) in last.command_rad_s.iter_mut().zip(command.iter()) {
                *to = *from;
            }
            for (to, from) in last.torques_nm.iter_mut().zip(torques.iter()) {
                *to = *from;
            }
        }
        Ok(())
    }
}
