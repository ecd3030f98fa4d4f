//! A world simulated once and replayed (SPEC.md §4): [`WorldStream`] holds every tick of a
//! whole trial and its [`TouchLog`]; [`FakeArmView`] is a condition's fake arm on it.
//!
//! The stream is independent of the fake arm's distance and side: the fake arm is visual
//! only and static, so where it stands changes o_v and the direction of the drift and
//! nothing else of the world (physics, skin, the brushes' timing, the touch events, the
//! other noise streams; see [`World::tick`]). A sweep therefore simulates one stream per
//! seed and synchrony and views it through the fake arm of each condition.

use crate::SimError;
use crate::cancel::Cancel;
use crate::experimenter::Synchrony;
use crate::fake_arm::{FakeArm, FakeArmConfig};
use crate::perception::TouchLog;
use crate::robot::Arm;
use crate::world::{Observation, Tick, World, WorldConfig};

/// The ticks of one simulated world over a whole trial, its touch log, and the world
/// after the last tick (its arm, camera, experimenter and configuration).
#[derive(Debug)]
pub struct WorldStream {
    world: World,
    ticks: Vec<Tick>,
    touch: TouchLog,
}

impl WorldStream {
    /// Builds the world of `config` and runs `n_ticks` ticks.
    ///
    /// # Errors
    /// Errors of the world.
    pub fn simulate(config: WorldConfig, n_ticks: usize) -> Result<Self, SimError> {
        Self::simulate_with(World::new(config)?, n_ticks, &Cancel::never())
    }

    /// Runs `n_ticks` ticks of `world` (fresh from [`World::new`] or [`World::with_arm`]),
    /// polling `cancel` before every tick.
    ///
    /// # Errors
    /// Errors of the world; [`SimError::Cancelled`] as soon as `cancel` is set.
    pub fn simulate_with(
        mut world: World,
        n_ticks: usize,
        cancel: &Cancel,
    ) -> Result<Self, SimError> {
        let mut ticks = Vec::with_capacity(n_ticks);
        let mut events = Vec::new();
        for _ in 0..n_ticks {
            cancel.check()?;
            let tick = world.tick()?;
            events.extend_from_slice(&tick.truth.touch_events);
            ticks.push(tick);
        }
        let touch = TouchLog::new(
            events,
            world.experimenter().schedule().visual_starts_s(),
            world.config().experimenter.stroke.period_s,
        );
        Ok(Self {
            world,
            ticks,
            touch,
        })
    }

    /// The seed of every random stream of the world.
    #[must_use]
    pub fn seed(&self) -> u64 {
        self.world.config().seed
    }

    /// The synchrony of the stroking.
    #[must_use]
    pub fn synchrony(&self) -> Synchrony {
        self.world.config().experimenter.synchrony
    }

    /// The ticks, one per estimator step.
    #[must_use]
    pub fn ticks(&self) -> &[Tick] {
        &self.ticks
    }

    /// Every touch event of the stream, its onset counts and seen-and-felt strokes.
    #[must_use]
    pub fn touch_log(&self) -> &TouchLog {
        &self.touch
    }

    /// The world after the last tick.
    #[must_use]
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The real arm's kinematics.
    #[must_use]
    pub fn arm(&self) -> &Arm {
        self.world.arm()
    }

    /// An estimate of the memory the stream holds, bytes: its ticks with every vector they
    /// own, its touch log, and a fixed allowance for the world after the last tick (the
    /// rapier scene of the arm, the skin, the camera; measured at well under 1 MiB).
    #[must_use]
    pub fn approx_bytes(&self) -> usize {
        const WORLD_ALLOWANCE: usize = 1 << 20;
        let f64s = |v: &Vec<f64>| v.capacity() * std::mem::size_of::<f64>();
        let ticks: usize = self
            .ticks
            .iter()
            .map(|t| {
                std::mem::size_of::<Tick>()
                    + f64s(&t.sensations.joints_rad)
                    + f64s(&t.truth.joints_rad)
                    + f64s(&t.truth.estimated_joints_rad)
                    + f64s(&t.truth.proximity)
                    + t.truth.touch_events.capacity()
                        * std::mem::size_of::<crate::perception::TouchEvent>()
            })
            .sum();
        let touch =
            std::mem::size_of_val(self.touch.events()) + std::mem::size_of_val(self.touch.pairs());
        WORLD_ALLOWANCE + ticks + touch
    }

    /// The stream seen through the fake arm `fake`: its o_v at every tick, bit for bit what
    /// [`World::tick`] reports as `seen_touch` in a world with the same configuration but
    /// fake arm `fake`.
    ///
    /// # Errors
    /// An invalid `fake` configuration.
    pub fn fake_view(&self, fake: &FakeArmConfig) -> Result<FakeArmView, SimError> {
        let (arm, seen) = self.world.fake_observations(fake, self.ticks.len())?;
        Ok(FakeArmView { arm, seen })
    }
}

/// One condition's fake arm on a [`WorldStream`]: the arm and its seen touch location o_v
/// at every tick (normalised image units; `None` when not seen or absent).
#[derive(Debug, Clone)]
pub struct FakeArmView {
    arm: FakeArm,
    seen: Vec<Observation>,
}

impl FakeArmView {
    /// The fake arm.
    #[must_use]
    pub fn arm(&self) -> &FakeArm {
        &self.arm
    }

    /// o_v at every tick of the stream.
    #[must_use]
    pub fn seen(&self) -> &[Observation] {
        &self.seen
    }

    /// Drift of an estimate toward this fake arm, cm ([`FakeArm::drift_cm`]).
    ///
    /// # Errors
    /// As [`FakeArm::drift_cm`].
    pub fn drift_cm(&self, real: &Arm, x_hat: &[f64], x_true: &[f64]) -> Result<f64, SimError> {
        self.arm.drift_cm(real, x_hat, x_true)
    }
}
