//! The one trial loop (SPEC.md §4). A [`Source`] yields each tick: a replayed stream, or a
//! live world that takes the action's last command. The condition's [`FakeArmView`] is the
//! only producer of what the robot sees of the fake arm (o_v). [`TrialSteps`] runs the
//! protocol's phases and the estimator, driven by a goal when there is one. [`Observer`]s
//! see every step (the record, the MCAP log, the action's record, reaching's distances),
//! and an [`ActionLoop`] commands a live world after each step.
//!
//! The replayed trial, the closed loop and reaching are configurations of [`run`]:
//!
//! | trial | source | view | goal | action |
//! |---|---|---|---|---|
//! | replayed ([`crate::Lab::run_on`]) | the stream | the condition's | — | — |
//! | closed loop ([`crate::Lab::run_closed_loop`]) | a live world | the condition's | — | the `[action]` |
//! | reaching ([`crate::Lab::run_reaching`]) | a live world, no stroking | none present | the goal | from the first tick |

use std::borrow::Cow;

use rhi_core::ForwardModel;
use rhi_core::fe::{Estimator, Goal, Sensations, VelocityBelief};
use rhi_sim::cancel::Cancel;
use rhi_sim::perception::{TouchEvent, TouchLog};
use rhi_sim::stream::{FakeArmView, WorldStream};
use rhi_sim::world::{Tick, World};

use super::action::ActionLoop;
use super::observe::{Observer, Step};
use super::steps::{DriftFrame, TrialSteps};
use crate::ExperimentError;

/// Where a trial's ticks come from.
pub(crate) enum Source<'a> {
    /// A world simulated once over the whole trial, replayed.
    Replay(&'a WorldStream),
    /// A world ticked live: the action's command reaches it before the next tick (boxed:
    /// a world is large, a replayed stream a reference).
    Live(Box<Live>),
}

/// A live source's world, its latest tick and its touch events so far.
pub(crate) struct Live {
    world: World,
    tick: Option<Tick>,
    events: Vec<TouchEvent>,
}

impl<'a> Source<'a> {
    /// A live source of `world`, before its first tick.
    pub(crate) fn live(world: World) -> Self {
        Self::Live(Box::new(Live {
            world,
            tick: None,
            events: Vec::new(),
        }))
    }

    /// The world (a replayed stream's after its last tick).
    pub(crate) fn world(&self) -> &World {
        match self {
            Self::Replay(stream) => stream.world(),
            Self::Live(live) => &live.world,
        }
    }

    /// Advances to tick `k`: a live world ticks once.
    fn advance(&mut self) -> Result<(), ExperimentError> {
        if let Self::Live(live) = self {
            let t = live.world.tick()?;
            live.events.extend_from_slice(&t.truth.touch_events);
            live.tick = Some(t);
        }
        Ok(())
    }

    /// The world and tick `k` (after [`Source::advance`]).
    fn current(&self, k: usize) -> Result<(&World, &Tick), ExperimentError> {
        let tick = match self {
            Self::Replay(stream) => stream.ticks().get(k),
            Self::Live(live) => live.tick.as_ref(),
        };
        let tick = tick.ok_or_else(|| {
            ExperimentError::config(
                "stream",
                k,
                "the world's stream is shorter than the trial (no tick at this step)",
            )
        })?;
        Ok((self.world(), tick))
    }

    /// The live world, mutable (`None` for a replayed stream, which nothing changes).
    fn live_world_mut(&mut self) -> Option<&mut World> {
        match self {
            Self::Replay(_) => None,
            Self::Live(live) => Some(&mut live.world),
        }
    }

    /// Every touch event of the trial, its onset counts and seen-and-felt strokes.
    pub(crate) fn touch_log(&self) -> Cow<'_, TouchLog> {
        match self {
            Self::Replay(stream) => Cow::Borrowed(stream.touch_log()),
            Self::Live(live) => Cow::Owned(live.world.touch_log(live.events.clone())),
        }
    }
}

/// What drives a trial besides its source: the estimator, its protocol, the condition's
/// view of the fake arm, a goal, an action.
pub(crate) struct Drive<'d, M: ForwardModel> {
    /// The estimator, built at the trial's initial belief.
    pub(crate) estimator: &'d mut Estimator<M>,
    /// The protocol.
    pub(crate) steps: &'d mut TrialSteps,
    /// The condition's fake arm: the one producer of o_v.
    pub(crate) view: &'d mut FakeArmView,
    /// Reaching's attractor of the belief.
    pub(crate) goal: Option<&'d Goal>,
    /// A second-order belief's velocity (x̂′).
    pub(crate) second_order: Option<&'d mut VelocityBelief>,
    /// The closed loop's action.
    pub(crate) action: Option<&'d mut ActionLoop>,
}

impl<'d, M: ForwardModel> Drive<'d, M> {
    /// The drive of a perceiving trial: no goal, no second-order belief, no action.
    pub(crate) fn perceiving(
        estimator: &'d mut Estimator<M>,
        steps: &'d mut TrialSteps,
        view: &'d mut FakeArmView,
    ) -> Self {
        Self {
            estimator,
            steps,
            view,
            goal: None,
            second_order: None,
            action: None,
        }
    }
}

/// Runs the steps `ticks` of a trial (every step: `0..n_ticks`; a replayed trial may run
/// its first steps and its rest in two calls, the drive carried over): for each tick of
/// `source`, the view's o_v, the protocol's step, every observer, and the action on a live
/// world.
///
/// # Errors
/// Those of the world, the estimator, the action and the observers;
/// [`ExperimentError::Cancelled`] once `cancel` is set (polled before every tick).
pub(crate) fn run<M: ForwardModel>(
    source: &mut Source<'_>,
    drive: Drive<'_, M>,
    observers: &mut [&mut dyn Observer],
    cancel: &Cancel,
    ticks: std::ops::Range<usize>,
) -> Result<(), ExperimentError> {
    let Drive {
        estimator,
        steps,
        view,
        goal,
        mut second_order,
        mut action,
    } = drive;
    let read_every_step = observers.iter().any(|o| o.reads_every_step());
    let mut sensations = Sensations::proprioceptive(&steps.x_true);
    for k in ticks {
        cancel.check()?;
        if let (Some(action), Some(world)) = (action.as_deref_mut(), source.live_world_mut()) {
            action.before_tick(k, world);
        }
        source.advance()?;
        let (world, tick) = source.current(k)?;
        sensations.clone_from(&tick.sensations);
        sensations.seen_touch = view.observe();
        let at = DriftFrame {
            arm: world.arm(),
            view,
            camera: world.camera(),
        };
        let state = steps.step(
            estimator,
            k,
            tick.time_s,
            &tick.truth.estimated_joints_rad,
            &sensations,
            goal,
            second_order.as_deref_mut(),
            read_every_step,
            &at,
        )?;
        let step = Step {
            world,
            tick,
            sensations: &sensations,
            view,
            state,
            x_true: &steps.x_true,
            drift_cm: steps.drift_cm,
            visual_drift_cm: steps.visual_drift_cm,
        };
        for o in observers.iter_mut() {
            o.step(&step)?;
        }
        let Some(action) = action.as_deref_mut() else {
            continue;
        };
        let (ee, time_s) = (tick.truth.end_effector_m, tick.time_s);
        let Some(world) = source.live_world_mut() else {
            continue;
        };
        let senses = steps.senses(&sensations, second_order.as_deref());
        let acted = action.act(k, state, &senses, ee, &steps.x_true, world)?;
        for o in observers.iter_mut() {
            o.acted(time_s, &acted)?;
        }
    }
    Ok(())
}
