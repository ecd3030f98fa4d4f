//! The per-step protocol every trial shares (SPEC.md §4): the settle phase with
//! proprioception only, the trial's modality from the stimulation's start, proprioception
//! only again once the box is covered (localisation read-out), the error units started at
//! their equilibrium, the settle error, the illusion index's sum and both read-outs.

use super::row::TrialRow;
use crate::ExperimentError;
use crate::config::{Condition, TrialConfig};
use crate::readout::ReadoutAccumulator;
use crate::rows::max_abs_diff;
use rhi_core::ForwardModel;
use rhi_core::fe::{
    ActionSenses, Estimator, EstimatorConfig, Goal, Modality, Sensations, State, VelocityBelief,
    VelocityTerm,
};
use rhi_sim::camera::Camera;
use rhi_sim::perception::{Sense, TouchLog};
use rhi_sim::robot::Arm;
use rhi_sim::stream::FakeArmView;
use rhi_sim::world::Tick;

/// When a trial's phases begin, in ticks.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PhaseTicks {
    /// Estimator steps of the trial.
    pub(crate) n_ticks: usize,
    /// The settle phase ends (its error is read) at this tick.
    pub(crate) settle: usize,
    /// The trial's modality from this tick on.
    pub(crate) stimulation: usize,
    /// Proprioception only again from this tick on (`usize::MAX`: never).
    pub(crate) covered: usize,
}

impl PhaseTicks {
    /// The phases of a trial of `trial` at step `dt_s`, `n_ticks` long.
    pub(crate) fn of(trial: &TrialConfig, dt_s: f64, n_ticks: usize) -> Self {
        Self {
            n_ticks,
            settle: (trial.settle_s / dt_s).round() as usize,
            // Under the localisation read-out the box is covered outside the stimulation:
            // the pre-stimulation localisations and everything after the stroking stops
            // use proprioception only (no sight of the fake arm, no touch), SPEC.md §4.
            stimulation: (trial.stimulation_start_s() / dt_s).round() as usize,
            covered: trial
                .stimulation_stop_s()
                .map_or(usize::MAX, |stop| (stop / dt_s).round() as usize),
        }
    }

    /// A trial that runs its modality from the first tick (no settle phase): reaching.
    pub(crate) fn from_start(n_ticks: usize) -> Self {
        Self {
            n_ticks,
            settle: 0,
            stimulation: 0,
            covered: usize::MAX,
        }
    }
}

/// Where a trial's drifts are read: the real arm, the condition's fake arm and the camera.
pub(crate) struct DriftFrame<'a> {
    pub(crate) arm: &'a Arm,
    pub(crate) view: &'a FakeArmView,
    pub(crate) camera: &'a Camera,
}

/// What a trial's row takes from its steps.
pub(crate) struct TrialTotals {
    pub(crate) settle_error_rad: f64,
    pub(crate) drift_cm: f64,
    pub(crate) visual_drift_cm: f64,
    pub(crate) illusion_index: f64,
}

impl TrialTotals {
    /// The row of the trial of `c` with these totals, the touches of `touch` and the
    /// estimator it ran with.
    pub(crate) fn row(
        &self,
        c: &Condition,
        touch: &TouchLog,
        trial: &TrialConfig,
        estimator: &EstimatorConfig,
    ) -> TrialRow {
        TrialRow {
            distance_cm: c.distance_cm,
            side: c.side,
            modality: c.modality,
            synchrony: c.synchrony,
            variant: c.variant,
            seed: c.seed,
            params: c.params,
            drift_cm: self.drift_cm,
            relative_drift: self.drift_cm / c.distance_cm,
            settle_error_rad: self.settle_error_rad,
            tactile_onsets: touch.onsets(Sense::Tactile),
            visual_onsets: touch.onsets(Sense::Visual),
            duration_s: trial.world_duration_s(),
            readout: trial.readout,
            illusion_index: self.illusion_index,
            visual_drift_cm: self.visual_drift_cm,
            estimator_b1: estimator.b1,
            estimator_a1: estimator.a1,
        }
    }
}

/// The largest g_t a touch can give, a1·a2: the illusion index's scale.
fn likelihood_scale(config: &EstimatorConfig) -> f64 {
    config.a1 * config.a2
}

/// The protocol's state over a trial's steps.
#[derive(Clone)]
pub(crate) struct TrialSteps {
    modality: Modality,
    phases: PhaseTicks,
    /// The true estimated joints of the latest step (the initial pose before the first).
    pub(crate) x_true: Vec<f64>,
    settle_error_rad: f64,
    readout: ReadoutAccumulator,
    visual_readout: ReadoutAccumulator,
    /// The drift at the latest step that read it, cm.
    pub(crate) drift_cm: f64,
    /// The visual drift at the latest step that read it (NaN without the rubber hand's
    /// latent), cm.
    pub(crate) visual_drift_cm: f64,
    plausibility_sum: f64,
    plausibility_steps: usize,
    likelihood_scale: f64,
    drive: Vec<f64>,
    /// The estimated joints' velocity over the latest tick (their change over Δt), rad/s:
    /// the sensed velocity ṡ_p of a second-order belief.
    velocity: Vec<f64>,
    /// Start the belief (and the prior) at the first sensation's joint angles, the
    /// encoders, before the first step (reaching's `belief_from_encoders`).
    pub(crate) belief_from_first_reading: bool,
    /// The true end-effector and the joints it is at (bit for bit), kept while the arm is
    /// held so that a drift's read computes only the believed one.
    true_end_effector: Option<(Vec<f64>, nalgebra::Point3<f64>)>,
    /// The modality's terms this step (the action's raw errors follow them).
    proprioception: bool,
    own_vision: bool,
}

impl TrialSteps {
    /// A trial with `phases`, the stimulation in modality `modality`, the arm at
    /// `x_true0`, the drift read by `readout` (the rubber hand's estimate likewise).
    pub(crate) fn new<M: ForwardModel>(
        phases: PhaseTicks,
        modality: Modality,
        readout: ReadoutAccumulator,
        estimator: &Estimator<M>,
        x_true0: Vec<f64>,
    ) -> Self {
        let n = x_true0.len();
        Self {
            modality,
            phases,
            x_true: x_true0,
            settle_error_rad: f64::NAN,
            visual_readout: readout.clone(),
            readout,
            drift_cm: 0.0,
            visual_drift_cm: f64::NAN,
            plausibility_sum: 0.0,
            plausibility_steps: 0,
            likelihood_scale: likelihood_scale(estimator.config()),
            drive: vec![0.0; n],
            velocity: vec![0.0; n],
            belief_from_first_reading: false,
            true_end_effector: None,
            proprioception: false,
            own_vision: false,
        }
    }

    /// These steps under the estimator configuration `config` (the one
    /// [`Estimator::reconfigured`] carried the estimator over to): the illusion index's
    /// scale is its a1·a2.
    pub(crate) fn reconfigured(&self, config: &EstimatorConfig) -> Self {
        Self {
            likelihood_scale: likelihood_scale(config),
            ..self.clone()
        }
    }

    /// What the action reads besides the state after this step: the sensations, the
    /// modality's terms, and with a second-order belief its velocity and the sensed one.
    pub(crate) fn senses<'s>(
        &'s self,
        sensations: &'s Sensations,
        second_order: Option<&'s VelocityBelief>,
    ) -> ActionSenses<'s> {
        ActionSenses {
            sensations,
            proprioception: self.proprioception,
            own_vision: self.own_vision && sensations.own_hand.is_some(),
            velocity: second_order.map(|v| VelocityTerm {
                sensed_rad_s: &self.velocity,
                belief_rad_s: v.rate(),
            }),
        }
    }

    /// The trial's phases.
    pub(crate) fn phases(&self) -> &PhaseTicks {
        &self.phases
    }

    /// How many first steps of a replayed trial whose ticks are `ticks` are the same
    /// computation whatever the trial's fake arm: the steps before the stimulation (in
    /// proprioception only, where o_v reaches no term) in which nothing is felt (so the
    /// touch likelihood is not evaluated at o_v) and no drift is read, and never the last
    /// step (its drift is read). 0 with the rubber hand's latent, which starts at the first
    /// seen o_v.
    pub(crate) fn fake_arm_free(&self, config: &EstimatorConfig, ticks: &[Tick]) -> usize {
        if config.rubber_hand.is_some() {
            return 0;
        }
        let p = self.phases;
        let end = p
            .stimulation
            .min(p.covered)
            .min(p.n_ticks.saturating_sub(1))
            .min(ticks.len());
        ticks[..end]
            .iter()
            .position(|t| t.sensations.touch != 0.0 || self.readout.reads(t.time_s))
            .unwrap_or(end)
    }

    /// Step `k` (world time `time_s`, true estimated joints `x_true`, sensations
    /// `sensations`): the protocol's switches, then one estimator step (driven by `goal`'s
    /// attractor when there is one; with a second-order belief `second_order` by its
    /// velocity, which then steps toward the attractor and the sensed velocity) and its
    /// bookkeeping. The drifts are read where the
    /// read-out reads them and at the last step, or at every step with `read_every_step`.
    ///
    /// # Errors
    /// The estimator's and the drift's.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn step<'e, M: ForwardModel>(
        &mut self,
        estimator: &'e mut Estimator<M>,
        k: usize,
        time_s: f64,
        x_true: &[f64],
        sensations: &Sensations,
        goal: Option<&Goal>,
        second_order: Option<&mut VelocityBelief>,
        read_every_step: bool,
        at: &DriftFrame<'_>,
    ) -> Result<&'e State, ExperimentError> {
        let p = self.phases;
        if k == p.settle {
            self.settle_error_rad = max_abs_diff(estimator.state().belief(), &self.x_true);
        }
        if k == p.stimulation {
            estimator.set_modality(self.modality);
        }
        if k == p.covered {
            estimator.set_modality(Modality::Proprioception);
        }
        self.proprioception = estimator.modality().uses_proprioception();
        self.own_vision = estimator.config().own_arm_vision && estimator.modality().uses_vision();
        if second_order.is_some() {
            let dt = estimator.config().dt_s;
            for ((v, now), before) in self.velocity.iter_mut().zip(x_true).zip(&self.x_true) {
                *v = (now - before) / dt;
            }
        }
        self.x_true.clear();
        self.x_true.extend_from_slice(x_true);
        if k == 0 && self.belief_from_first_reading {
            estimator.reset(&sensations.joints_rad)?;
        }
        if k == 0 {
            // Start the error units at their equilibrium for the first sensation (the
            // fast-error-unit limit): from zero error units the paper's values need
            // 5.2 s, not 5 s, to bring a 0.2 rad error below 0.01 rad (SPEC.md §5.1).
            estimator.equilibrate_error_units(sensations)?;
        }
        let state = match (goal, second_order) {
            (goal, Some(belief)) => {
                // f at the current state (0 without a goal), the belief's velocity as the
                // drive, then x̂′'s step from the same state.
                match goal {
                    Some(goal) => goal.drive(estimator.state(), &mut self.drive)?,
                    None => self.drive.fill(0.0),
                }
                let drive = belief.drive(estimator.state())?;
                estimator.step_driven(sensations, drive)?;
                belief.update(&self.drive, &self.velocity)?;
                estimator.state()
            }
            (Some(goal), None) => {
                goal.drive(estimator.state(), &mut self.drive)?;
                estimator.step_driven(sensations, &self.drive)?
            }
            (None, None) => estimator.step(sensations)?,
        };
        if (p.stimulation..p.covered).contains(&k) && sensations.touch > 0.0 {
            self.plausibility_sum += state.g_t();
            self.plausibility_steps += 1;
        }
        // The drifts' forward kinematics and back-projection are a large share of a trial
        // without a record: they run only at the steps the read-out reads (the two
        // accumulators read at the same times) and the last one.
        if read_every_step || k + 1 == p.n_ticks || self.readout.reads(time_s) {
            let believed = at.arm.end_effector_x(state.belief())?;
            let truth = self.true_end_effector(at.arm)?;
            self.drift_cm = at.view.arm().drift_between_cm(&believed, &truth);
            self.readout.add(time_s, self.drift_cm);
            self.visual_drift_cm = state.rubber_hand().map_or(f64::NAN, |r| {
                at.view.arm().visual_drift_cm(at.camera, r.estimate)
            });
            self.visual_readout.add(time_s, self.visual_drift_cm);
        }
        Ok(state)
    }

    /// The real arm's end-effector at the latest true joints: computed again only when
    /// they changed (a held arm's never do).
    fn true_end_effector(&mut self, arm: &Arm) -> Result<nalgebra::Point3<f64>, ExperimentError> {
        if let Some((joints, p)) = &self.true_end_effector
            && joints
                .iter()
                .map(|x| x.to_bits())
                .eq(self.x_true.iter().map(|x| x.to_bits()))
        {
            return Ok(*p);
        }
        let p = arm.end_effector_x(&self.x_true)?;
        // A moving arm's joints go into the kept vector (no allocation after the first).
        let (joints, kept) = self
            .true_end_effector
            .get_or_insert_with(|| (Vec::new(), p));
        joints.clone_from(&self.x_true);
        *kept = p;
        Ok(p)
    }

    /// The row's numbers after the last step.
    pub(crate) fn finish<M: ForwardModel>(&self, estimator: &Estimator<M>) -> TrialTotals {
        let settle_error_rad = if self.phases.settle >= self.phases.n_ticks {
            max_abs_diff(estimator.state().belief(), &self.x_true)
        } else {
            self.settle_error_rad
        };
        TrialTotals {
            settle_error_rad,
            drift_cm: self.readout.drift_cm(self.drift_cm),
            visual_drift_cm: self.visual_readout.drift_cm(self.visual_drift_cm),
            // The mean g_t/(a1·a2) over the stimulation's touched steps (SPEC.md §4).
            illusion_index: if self.plausibility_steps > 0 && self.likelihood_scale > 0.0 {
                self.plausibility_sum / self.plausibility_steps as f64 / self.likelihood_scale
            } else {
                f64::NAN
            },
        }
    }
}
