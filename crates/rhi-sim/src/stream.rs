//! A world simulated once and replayed, and what the robot sees of the fake arm (SPEC.md
//! §3, §4).
//!
//! - [`WorldStream`] holds every tick of a whole trial and its [`TouchLog`].
//! - [`FakeArmView`] is a condition's fake arm and the one producer of what the robot sees
//!   of it: the seen touch location o_v of every tick, drawn from the world's seed, for a
//!   replayed stream and a live world alike.
//! - [`LiveWorld`] is a world ticked live and seen through a fake arm's view.
//!
//! The world itself places no fake arm: the fake arm is visual only and static, so where it
//! stands changes o_v, the seen brush's place and the direction of the drift, and nothing
//! else of the world (physics, skin, the brushes' timing, the touch events, the other noise
//! streams; see [`World::tick`]). A sweep therefore simulates one stream per seed and
//! synchrony and views it through the fake arm of each condition.

use rand_chacha::ChaCha8Rng;

use crate::SimError;
use crate::camera::{Camera, Projection};
use crate::cancel::Cancel;
use crate::experimenter::Synchrony;
use crate::fake_arm::{FakeArm, FakeArmConfig};
use crate::perception::TouchLog;
use crate::robot::Arm;
use crate::world::{Observation, STREAM_FAKE_HAND, Tick, World, WorldConfig, random_stream};

/// Ticks `world` while `more(world, ticks)`, polling `cancel` before every tick, appending
/// each tick to `ticks` and its touch events to `events`.
fn tick_while(
    world: &mut World,
    ticks: &mut Vec<Tick>,
    events: &mut Vec<crate::perception::TouchEvent>,
    cancel: &Cancel,
    mut more: impl FnMut(&mut World, &[Tick]) -> bool,
) -> Result<(), SimError> {
    while more(world, ticks) {
        cancel.check()?;
        let tick = world.tick()?;
        events.extend_from_slice(&tick.truth.touch_events);
        ticks.push(tick);
    }
    Ok(())
}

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
        tick_while(&mut world, &mut ticks, &mut events, cancel, |_, t| {
            t.len() < n_ticks
        })?;
        let touch = world.touch_log(events);
        Ok(Self {
            world,
            ticks,
            touch,
        })
    }

    /// The streams of `world` with its stroking stopped at each `(stop_s, n_ticks)` of
    /// `stops` (`experimenter.stop_s`), each of `n_ticks` ticks, handed to `each` with its
    /// index in `stops`, in the order of the stops: each equals, bit for bit, the stream
    /// [`WorldStream::simulate_with`] gives of the world built with that stop. Worlds that
    /// differ only in when the stroking stops are the same world until their brushes part
    /// (the last stroke before the earlier stop ends), so the shared ticks are simulated
    /// once and each stream goes on from a copy of the world there. `world`, fresh, must
    /// stroke at least as long as every stop (its own stop `None` or not earlier).
    ///
    /// # Errors
    /// [`SimError::Config`] naming `experimenter.stop_s` for a stop before the world's own
    /// or before `experimenter.start_s`; errors of the world and of `each`;
    /// [`SimError::Cancelled`] as soon as `cancel` is set.
    pub fn simulate_stops<E: From<SimError>>(
        world: World,
        stops: &[(f64, usize)],
        cancel: &Cancel,
        mut each: impl FnMut(usize, Self) -> Result<(), E>,
    ) -> Result<(), E> {
        let own = world.config().experimenter.stop_s;
        let mut order: Vec<usize> = (0..stops.len()).collect();
        order.sort_by(|&a, &b| stops[a].0.total_cmp(&stops[b].0));
        let (fresh, mut shared) = (world.clone(), world);
        let mut ticks: Vec<Tick> = Vec::new();
        let mut events = Vec::new();
        for i in order {
            let (stop_s, n_ticks) = stops[i];
            // A stop after the world's own (or not a number) is refused.
            let within = |own: f64| stop_s.partial_cmp(&own).is_some_and(|o| o.is_le());
            if own.is_some_and(|own| !within(own)) {
                return Err(SimError::Config {
                    key: "experimenter.stop_s".to_owned(),
                    value: stop_s.to_string(),
                    reason: format!("a branch cannot stroke longer than its world ({own:?} s)"),
                }
                .into());
            }
            tick_while(&mut shared, &mut ticks, &mut events, cancel, |w, t| {
                t.len() < n_ticks && w.next_tick_shared_with_stop(stop_s)
            })?;
            // A shorter stream than the ticks shared so far starts again from the fresh
            // world (the shared one cannot go back).
            let (mut branch, mut branch_ticks, mut branch_events) = if ticks.len() <= n_ticks {
                (shared.stopped_at(stop_s)?, ticks.clone(), events.clone())
            } else {
                (fresh.stopped_at(stop_s)?, Vec::new(), Vec::new())
            };
            branch_ticks.reserve_exact(n_ticks - branch_ticks.len());
            tick_while(
                &mut branch,
                &mut branch_ticks,
                &mut branch_events,
                cancel,
                |_, t| t.len() < n_ticks,
            )?;
            let touch = branch.touch_log(branch_events);
            each(
                i,
                Self {
                    world: branch,
                    ticks: branch_ticks,
                    touch,
                },
            )?;
        }
        Ok(())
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

    /// The ticks, one per estimator step. Their `sensations.seen_touch` is `None`: the
    /// world sees no fake arm; a [`FakeArmView`] says what a condition's robot sees.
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

    /// The stream seen through the fake arm `fake`, from its first tick.
    ///
    /// # Errors
    /// An invalid `fake` configuration.
    pub fn fake_view(&self, fake: &FakeArmConfig) -> Result<FakeArmView, SimError> {
        FakeArmView::new(&self.world, fake)
    }
}

/// A condition's fake arm in a world, and what the robot sees of it: the one producer of
/// o_v (SPEC.md §3). Each call of [`FakeArmView::observe`] is the next tick's seen touch
/// location, drawn from the world's seed on its own random stream ([`STREAM_FAKE_HAND`]),
/// so a stream replayed through a view sees, bit for bit, what a live world seen through
/// the same view sees.
#[derive(Debug, Clone)]
pub struct FakeArmView {
    arm: FakeArm,
    rng: ChaCha8Rng,
    pixel_sd_px: f64,
    last_px: Option<[f64; 2]>,
    /// The world's camera, and the fake hand's projection through it (neither moves).
    camera: Camera,
    projection: Projection,
}

impl FakeArmView {
    /// The fake arm `fake` of `world`'s arm in its held pose, before the world's first
    /// tick's observation. Only `fake`'s place and presence are used; whether the seen brush
    /// is detected is the world's (`world.fake_arm.present`).
    ///
    /// # Errors
    /// An invalid `fake` configuration.
    pub fn new(world: &World, fake: &FakeArmConfig) -> Result<Self, SimError> {
        let config = world.config();
        let arm = FakeArm::new(world.arm(), world.home_q(), fake.clone())?;
        let camera = world.camera().clone();
        let projection = camera.project(arm.end_effector());
        Ok(Self {
            arm,
            rng: random_stream(config.seed, STREAM_FAKE_HAND),
            pixel_sd_px: config.noise.pixel_sd_px,
            last_px: None,
            camera,
            projection,
        })
    }

    /// The fake arm.
    #[must_use]
    pub fn arm(&self) -> &FakeArm {
        &self.arm
    }

    /// Whether the fake arm is there to be seen.
    #[must_use]
    pub fn present(&self) -> bool {
        self.arm.config().present
    }

    /// The next tick's o_v: the fake hand through the world's camera with pixel noise,
    /// normalised image units; `None` when it is not in the image or there is no fake arm.
    pub fn observe(&mut self) -> Observation {
        if !self.present() {
            self.last_px = None;
            return None;
        }
        self.last_px =
            Camera::observe_projection(&self.projection, self.pixel_sd_px, &mut self.rng);
        self.last_px.map(|p| self.camera.pixel_to_normalised(p))
    }

    /// The pixels behind the latest o_v ([`FakeArmView::observe`]), with noise.
    #[must_use]
    pub fn last_observed_px(&self) -> Option<[f64; 2]> {
        self.last_px
    }

    /// The centre of the brush seen on this fake forearm at `tick`, world frame, m: the
    /// world's seen-brush offset (from the fake forearm's origin) at this arm's origin.
    #[must_use]
    pub fn seen_brush_m(&self, tick: &Tick) -> [f64; 3] {
        let origin = self.arm.world_from_forearm().translation.vector;
        let o = tick.truth.seen_brush_offset_m;
        [origin.x + o[0], origin.y + o[1], origin.z + o[2]]
    }

    /// Fills in what the robot sees of this fake arm at `tick` (the next observation):
    /// `sensations.seen_touch` and the ground truth's fake hand.
    pub fn see(&mut self, tick: &mut Tick) {
        tick.sensations.seen_touch = self.observe();
        let truth = &mut tick.truth;
        if self.present() {
            let p = self.arm.end_effector();
            let projection = self.projection;
            truth.fake_end_effector_m = Some([p.x, p.y, p.z]);
            truth.fake_end_effector_px = projection
                .visible
                .is_visible()
                .then_some(projection.pixel_uv);
            truth.fake_hand_observed_px = self.last_px;
        } else {
            truth.fake_end_effector_m = None;
            truth.fake_end_effector_px = None;
            truth.fake_hand_observed_px = None;
        }
    }

    /// Drift of an estimate toward this fake arm, cm ([`FakeArm::drift_cm`]).
    ///
    /// # Errors
    /// As [`FakeArm::drift_cm`].
    pub fn drift_cm(&self, real: &Arm, x_hat: &[f64], x_true: &[f64]) -> Result<f64, SimError> {
        self.arm.drift_cm(real, x_hat, x_true)
    }
}

/// A world ticked live and seen through a fake arm's [`FakeArmView`]: each tick's
/// sensations hold the view's o_v and its ground truth the fake hand and the seen brush.
/// It reads as its [`World`] (`Deref`); ticking goes through [`LiveWorld::tick`], so that
/// every tick is seen.
#[derive(Debug)]
pub struct LiveWorld {
    world: World,
    view: FakeArmView,
}

impl std::ops::Deref for LiveWorld {
    type Target = World;

    fn deref(&self) -> &World {
        &self.world
    }
}

impl LiveWorld {
    /// The world of `config`, seen through its own `fake_arm`.
    ///
    /// # Errors
    /// Errors of the world and of the fake arm's configuration.
    pub fn new(config: WorldConfig) -> Result<Self, SimError> {
        let fake = config.fake_arm.clone();
        Self::seen_through(World::new(config)?, &fake)
    }

    /// `world` (before its first tick) seen through the fake arm `fake`.
    ///
    /// # Errors
    /// An invalid `fake` configuration.
    pub fn seen_through(world: World, fake: &FakeArmConfig) -> Result<Self, SimError> {
        let view = FakeArmView::new(&world, fake)?;
        Ok(Self { world, view })
    }

    /// Advances one sensor period and reads the sensors, the fake arm's included.
    ///
    /// # Errors
    /// As [`World::tick`].
    pub fn tick(&mut self) -> Result<Tick, SimError> {
        let mut tick = self.world.tick()?;
        self.view.see(&mut tick);
        Ok(tick)
    }

    /// Runs `n` ticks.
    ///
    /// # Errors
    /// As [`World::run`].
    pub fn run(&mut self, n: usize) -> Result<Vec<Tick>, SimError> {
        self.run_with(n, &crate::cancel::Cancel::never())
    }

    /// [`LiveWorld::run`] that stops once `cancel` is set (polled before every tick); the
    /// ticks run until then are kept in the world's state.
    ///
    /// # Errors
    /// [`SimError::Cancelled`]; otherwise as [`World::run`].
    pub fn run_with(
        &mut self,
        n: usize,
        cancel: &crate::cancel::Cancel,
    ) -> Result<Vec<Tick>, SimError> {
        World::check_run(n)?;
        (0..n)
            .map(|_| {
                cancel.check()?;
                self.tick()
            })
            .collect()
    }

    /// The world.
    #[must_use]
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The world, mutable (its physics, e.g. the motors' commands).
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    /// The fake arm's view.
    #[must_use]
    pub fn view(&self) -> &FakeArmView {
        &self.view
    }

    /// Drift of an estimate toward the fake arm, cm ([`FakeArm::drift_cm`]).
    ///
    /// # Errors
    /// As [`FakeArm::drift_cm`].
    pub fn drift_cm(&self, x_hat: &[f64], x_true: &[f64]) -> Result<f64, SimError> {
        self.view.drift_cm(self.world.arm(), x_hat, x_true)
    }
}
