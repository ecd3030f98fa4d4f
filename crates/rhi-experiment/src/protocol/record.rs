//! The one step record of a trial (an [`Observer`] of its steps): rhi-core's [`Trace`] (the estimator's side of every
//! step) beside one [`StepWorld`] per step (the world's side). The Python steps table, the
//! MCAP log and the figures all read this record.

use rhi_core::fe::{State, Trace};

use super::observe::{Observer, Step};
use crate::ExperimentError;

/// The world's side of one estimator step: what the estimator's [`Trace`] does not know.
/// Equality is column by column, with a NaN equal to a NaN (`visual_drift_cm` without the
/// rubber hand's latent).
#[derive(Debug, Clone, serde::Serialize)]
pub struct StepWorld {
    /// World time of the tick the step used (when the sensors were read), s.
    pub time_s: f64,
    /// The true angles of the estimated joints x, rad.
    pub x_true_rad: Vec<f64>,
    /// Tactile activation s_t.
    pub touch: f64,
    /// Seen touch location o_v of the condition's fake arm, normalised image units.
    pub seen_touch: Option<[f64; 2]>,
    /// Synchrony δ of the step, s.
    pub synchrony_s: Option<f64>,
    /// Drift toward the condition's fake arm after the step, cm
    /// ([`rhi_sim::fake_arm::FakeArm::drift_cm`]).
    pub drift_cm: f64,
    /// Visual drift of the rubber hand's estimate toward the real arm after the step, cm
    /// ([`rhi_sim::fake_arm::FakeArm::visual_drift_cm`]); NaN without the latent.
    pub visual_drift_cm: f64,
}

impl PartialEq for StepWorld {
    /// Column by column ([`crate::rows::same_row`]), a NaN equal to a NaN.
    fn eq(&self, other: &Self) -> bool {
        crate::rows::same_row(self, other)
    }
}

/// Every step of a recorded trial: row k of [`TrialRecord::trace`] and
/// `TrialRecord::world()[k]` are the same step.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialRecord {
    trace: Trace,
    world: Vec<StepWorld>,
}

impl TrialRecord {
    /// An empty record around an empty trace (from
    /// [`Estimator::empty_trace`](rhi_core::fe::Estimator::empty_trace)), with room for
    /// `steps` steps.
    #[must_use]
    pub fn with_capacity(trace: Trace, steps: usize) -> Self {
        Self {
            trace,
            world: Vec::with_capacity(steps),
        }
    }

    /// Appends one step: the estimator's state after it and the world's side.
    pub fn push(&mut self, state: &State, world: StepWorld) {
        self.trace.push(state);
        self.world.push(world);
    }

    /// The estimator's side of every step.
    #[must_use]
    pub fn trace(&self) -> &Trace {
        &self.trace
    }

    /// The world's side of every step.
    #[must_use]
    pub fn world(&self) -> &[StepWorld] {
        &self.world
    }

    /// Number of steps.
    #[must_use]
    pub fn len(&self) -> usize {
        self.world.len()
    }

    /// Whether no step was recorded.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.world.is_empty()
    }

    /// The drift after every step, cm.
    pub fn drift_cm(&self) -> impl Iterator<Item = f64> + '_ {
        self.world.iter().map(|w| w.drift_cm)
    }
}

impl Observer for TrialRecord {
    fn reads_every_step(&self) -> bool {
        true
    }

    fn step(&mut self, s: &Step<'_>) -> Result<(), ExperimentError> {
        self.push(
            s.state,
            StepWorld {
                time_s: s.tick.time_s,
                x_true_rad: s.x_true.to_vec(),
                touch: s.sensations.touch,
                seen_touch: s.sensations.seen_touch,
                synchrony_s: s.sensations.synchrony_s,
                drift_cm: s.drift_cm,
                visual_drift_cm: s.visual_drift_cm,
            },
        );
        Ok(())
    }
}
