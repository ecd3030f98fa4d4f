//! What observes a trial's steps ([`Observer`]): the step as it sees it ([`Step`]) and what
//! the action did after it ([`Acted`]).

use rhi_core::fe::{Sensations, State};
use rhi_sim::stream::FakeArmView;
use rhi_sim::world::{Tick, World};

use crate::ExperimentError;

/// One step of a trial as the observers see it, after the estimator's step.
pub(crate) struct Step<'s> {
    /// The world (a replayed stream's after its last tick: its arm, camera, experimenter).
    pub(crate) world: &'s World,
    /// The tick the step used.
    pub(crate) tick: &'s Tick,
    /// The sensations the estimator got (o_v from the view).
    pub(crate) sensations: &'s Sensations,
    /// The condition's fake arm.
    pub(crate) view: &'s FakeArmView,
    /// The estimator's state after the step.
    pub(crate) state: &'s State,
    /// The true estimated joints, rad.
    pub(crate) x_true: &'s [f64],
    /// The drift after the step, cm (read at every step when an observer asks for it).
    pub(crate) drift_cm: f64,
    /// The rubber hand's visual drift after the step, cm (NaN without the latent).
    pub(crate) visual_drift_cm: f64,
}

/// Something that sees every step of a trial: the record, the log, a reaching outcome.
pub(crate) trait Observer {
    /// Whether it needs the drift at every step (not only where the read-out reads it).
    fn reads_every_step(&self) -> bool {
        false
    }

    /// Step `step` happened.
    ///
    /// # Errors
    /// Its own (e.g. a log that cannot be written).
    fn step(&mut self, step: &Step<'_>) -> Result<(), ExperimentError>;

    /// The action did `acted` after the step at world time `time_s` (closed loop and
    /// reaching only).
    ///
    /// # Errors
    /// Its own.
    fn acted(&mut self, _time_s: f64, _acted: &Acted<'_>) -> Result<(), ExperimentError> {
        Ok(())
    }
}

/// What the action did after a step.
#[derive(Debug)]
pub(crate) enum Acted<'a> {
    /// Nothing yet: the arm is held (before the stimulation, or the action is off).
    Held,
    /// The step before the stimulation: its end-effector is the displacement's reference.
    Reference,
    /// A command.
    Command {
        /// The command a, rad/s, one per estimated joint.
        command: &'a [f64],
        /// The torques the controller asks for, N·m, one per estimated joint (empty when
        /// nothing asks for them).
        torques: &'a [f64],
        /// The true end-effector's displacement toward the fake arm since the reference, cm.
        displacement_cm: f64,
        /// Clamped: the step's end-effector force toward the fake arm, N.
        force_n: Option<f64>,
    },
}
