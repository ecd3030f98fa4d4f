//! The [`Lab`]: an experiment with its learned g_v, its worlds and streams, and every kind of
//! trial it runs (SPEC.md §4), each a configuration of the one trial driver
//! ([`crate::protocol`]).

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, PoisonError};

use rhi_core::fe::{
    Action, Estimator, EstimatorConfig, Goal, GoalTarget, Modality, VelocityBelief,
};
use rhi_core::gp::GaussianProcess;
use rhi_sim::cancel::Cancel;
use rhi_sim::experimenter::Synchrony;
use rhi_sim::fake_arm::FakeArmConfig;
use rhi_sim::learn::LearnedGv;
use rhi_sim::robot::Arm;
use rhi_sim::stream::{FakeArmView, LiveWorld, WorldStream};
use rhi_sim::world::{World, WorldConfig};

use crate::ExperimentError;
use crate::cache::StreamCache;
use crate::config::{ActionTrialConfig, Condition, ExperimentConfig};
use crate::protocol::TrialRow;
use crate::protocol::action::{ActionLoop, ActionRecord, ActionTiming};
use crate::protocol::driver::{self, Drive, Source};
use crate::protocol::log::{Logger, finished};
use crate::protocol::observe::Observer;
use crate::protocol::reach::ReachDistance;
use crate::protocol::steps::{PhaseTicks, TrialSteps};
use crate::protocol::{
    ClosedLoopOutcome, ReachGoal, ReachOptions, ReachOutcome, TrialOptions, TrialOutcome,
    TrialRecord,
};
use crate::readout::ReadoutAccumulator;
use crate::rows::max_abs_diff;

/// A replayed trial's estimator and protocol after its first `ticks` steps, which the
/// trials of one stream that differ only in their fake arm share ([`Lab::shared_prefix`]).
#[derive(Clone)]
pub(crate) struct Prefix {
    estimator: Estimator<Arc<GaussianProcess>>,
    steps: TrialSteps,
    ticks: usize,
}

/// The settle phases a lab's sweeps have run, kept for the next sweep's families of the
/// same stream and modality: a fit's or a calibration's next parameter point differs only
/// in parameters the settle phase has not read ([`Estimator::reconfigured`] decides), so
/// it starts from the kept one. At most [`PREFIXES_KEPT`], the oldest dropped first.
#[derive(Default)]
struct Prefixes(Mutex<VecDeque<(PrefixKey, Prefix)>>);

/// What a kept settle phase is of besides its estimator's configuration: the seed, the
/// synchrony and the length of its stream, the stimulation's modality.
type PrefixKey = (u64, Synchrony, usize, Modality);

/// How many settle phases a lab keeps (each a few kilobytes: an estimator's state and a
/// protocol's, the GP shared).
const PREFIXES_KEPT: usize = 64;

impl Prefixes {
    /// A kept prefix of `key` carried over to the estimator configuration `config`, if one
    /// has read nothing that differs.
    fn resumed(&self, key: &PrefixKey, config: &EstimatorConfig) -> Option<Prefix> {
        let kept = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        kept.iter().filter(|(k, _)| k == key).find_map(|(_, p)| {
            let estimator = p.estimator.reconfigured(config.clone()).ok()?;
            Some(Prefix {
                estimator,
                steps: p.steps.reconfigured(config),
                ticks: p.ticks,
            })
        })
    }

    fn keep(&self, key: PrefixKey, prefix: Prefix) {
        let mut kept = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        if kept.len() >= PREFIXES_KEPT {
            kept.pop_front();
        }
        kept.push_back((key, prefix));
    }
}

impl std::fmt::Debug for Prefixes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kept = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        write!(f, "Prefixes({} kept)", kept.len())
    }
}

/// An experiment with its learned visual forward model: runs trials of any condition.
#[derive(Debug, Clone)]
pub struct Lab {
    config: ExperimentConfig,
    // The arm of `config.world`, its URDF read once: every world of the lab is built from it.
    arm: Arm,
    gv: LearnedGv,
    warnings: Vec<String>,
    // Shared by clones of this lab (same configuration, same streams).
    streams: Arc<StreamCache>,
    // Shared by clones of this lab; a lab of another configuration starts its own.
    prefixes: Arc<Prefixes>,
}

impl Lab {
    /// Validates `config`, builds the world without a fake arm and learns g_v in it.
    ///
    /// # Errors
    /// Any configuration error, naming its key; errors of the world or of the GP fit.
    pub fn new(config: ExperimentConfig) -> Result<Self, ExperimentError> {
        Self::new_with(config, &Cancel::never())
    }

    /// [`Lab::new`] that stops once `cancel` is set (while learning g_v: before every
    /// evaluation of the GP's marginal likelihood).
    ///
    /// # Errors
    /// [`ExperimentError::Cancelled`]; otherwise as [`Lab::new`].
    pub fn new_with(config: ExperimentConfig, cancel: &Cancel) -> Result<Self, ExperimentError> {
        config.validate()?;
        let arm = World::load_arm(&config.world)?;
        let world = World::with_arm(config.world.clone(), arm.clone())?;
        let gv = rhi_sim::learn::learn_gv_with(world.arm(), world.camera(), &config.learn, cancel)?;
        let warnings = world
            .arm()
            .load_warnings()
            .iter()
            .map(|w| format!("URDF {}: {w}", world.arm().robot().source().display()))
            .collect();
        Ok(Self {
            config,
            arm,
            gv,
            warnings,
            streams: Arc::default(),
            prefixes: Arc::default(),
        })
    }

    /// A lab with an already learned g_v (e.g. shared between calibration steps).
    ///
    /// # Errors
    /// Any configuration error, naming its key.
    pub fn with_gv(config: ExperimentConfig, gv: LearnedGv) -> Result<Self, ExperimentError> {
        config.validate()?;
        let arm = World::load_arm(&config.world)?;
        Ok(Self {
            config,
            arm,
            gv,
            warnings: Vec::new(),
            streams: Arc::default(),
            prefixes: Arc::default(),
        })
    }

    /// This lab's g_v under another configuration (e.g. other estimator parameters, a
    /// longer trial, more seeds), without learning g_v or reading the URDF again when the
    /// world's `urdf` and `arm` are unchanged. The stream cache is shared when the streams
    /// would be the same (the same `world` and `trial.settle_s`: the cache's key holds the
    /// seed, the synchrony and the trial's length), else the new lab starts an empty one.
    ///
    /// # Errors
    /// Any configuration error, naming its key; errors of the URDF if it changed.
    pub fn with_config(&self, config: ExperimentConfig) -> Result<Self, ExperimentError> {
        config.validate()?;
        let same_arm = config.world.urdf == self.config.world.urdf
            && config.world.arm == self.config.world.arm;
        let arm = if same_arm {
            self.arm.clone()
        } else {
            World::load_arm(&config.world)?
        };
        let same_streams = config.world == self.config.world
            && config.trial.settle_s == self.config.trial.settle_s;
        let streams = if same_streams {
            Arc::clone(&self.streams)
        } else {
            Arc::default()
        };
        Ok(Self {
            config,
            arm,
            gv: self.gv.clone(),
            warnings: self.warnings.clone(),
            streams,
            prefixes: Arc::default(),
        })
    }

    /// A lab whose g_v is refitted to an already sampled training set (the data of
    /// [`Lab::gv`]): what a worker process rebuilds from a shipped lab without sampling the
    /// world again. The fit is deterministic, so the same data give the same g_v, bit for
    /// bit.
    ///
    /// # Errors
    /// Any configuration error, naming its key; [`ExperimentError::Config`] with key
    /// `learn.training_set` if the data's lengths disagree or its inputs are not
    /// `estimator.n_joints` wide; errors of the GP fit.
    pub fn with_training_set(
        config: ExperimentConfig,
        data: rhi_sim::learn::TrainingSet,
    ) -> Result<Self, ExperimentError> {
        Self::with_training_set_with(config, data, &Cancel::never())
    }

    /// [`Lab::with_training_set`] that stops once `cancel` is set (as [`Lab::new_with`]).
    ///
    /// # Errors
    /// [`ExperimentError::Cancelled`]; otherwise as [`Lab::with_training_set`].
    pub fn with_training_set_with(
        config: ExperimentConfig,
        data: rhi_sim::learn::TrainingSet,
        cancel: &Cancel,
    ) -> Result<Self, ExperimentError> {
        config.validate()?;
        let n = data.x_measured.len();
        let width = config.estimator.n_joints;
        let lengths = [
            data.x_true.len(),
            data.y_true.len(),
            data.y_observed.len(),
            data.time_s.len(),
        ];
        let ragged = data
            .x_measured
            .iter()
            .chain(&data.x_true)
            .any(|x| x.len() != width);
        if n == 0 || lengths.iter().any(|&l| l != n) || ragged {
            return Err(ExperimentError::Config {
                key: "learn.training_set".to_owned(),
                value: format!("{n} samples"),
                reason: format!(
                    "every part needs the same number of samples (≥ 1), and the joint \
                     angles {width} values each (estimator.n_joints)"
                ),
            });
        }
        let arm = World::load_arm(&config.world)?;
        let (gp, fit) = rhi_sim::learn::fit_gp_with(&data, cancel)?;
        Ok(Self {
            config,
            arm,
            gv: LearnedGv {
                gp: Arc::new(gp),
                fit,
                data,
            },
            warnings: Vec::new(),
            streams: Arc::default(),
            prefixes: Arc::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ExperimentConfig {
        &self.config
    }

    /// What building the world warned about (the URDF loader's substitutions: a missing
    /// mesh replaced by a primitive, unusable limits, invalid masses, …), one line each;
    /// empty for the project's own UR5 and for labs built from another lab's g_v.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The learned visual forward model and its training data.
    pub fn gv(&self) -> &LearnedGv {
        &self.gv
    }

    /// The Gaussian process g_v.
    pub fn gp(&self) -> &GaussianProcess {
        &self.gv.gp
    }

    /// The world of one seed and synchrony: the lab's world stroked with `synchrony` from
    /// the end of the settle phase, every random stream seeded with `seed`. It places no
    /// fake arm: a condition's fake arm is a view on it ([`FakeArmView`]), which changes
    /// nothing else of it.
    pub fn stream_config(&self, seed: u64, synchrony: Synchrony) -> WorldConfig {
        let mut w = self.config.world.clone();
        w.experimenter.synchrony = synchrony;
        w.experimenter.start_s = self.config.trial.stimulation_start_s();
        w.experimenter.stop_s = self.config.trial.stimulation_stop_s();
        w.seed = seed;
        w
    }

    /// The world of a condition seen through its fake arm, ticked live (for pictures of the
    /// scene): the world of [`Lab::stream_config`] and the condition's [`FakeArmView`].
    ///
    /// # Errors
    /// Errors of the world and of the condition's fake arm.
    pub fn live_world(&self, c: &Condition) -> Result<LiveWorld, ExperimentError> {
        let world = self.world(self.stream_config(c.seed, c.synchrony))?;
        Ok(LiveWorld::seen_through(world, &self.fake_arm(c))?)
    }

    /// The fake arm of a condition: the lab's, at the condition's distance and side.
    pub fn fake_arm(&self, c: &Condition) -> FakeArmConfig {
        FakeArmConfig {
            distance_cm: c.distance_cm,
            side: c.side,
            ..self.config.world.fake_arm.clone()
        }
    }

    /// The world of `seed` and `synchrony` over a whole trial (the physics, the skin, the
    /// brushes and their touch events), shared by every distance, side, modality, reading
    /// and parameter set of that seed and synchrony: simulated once, then kept in the
    /// lab's bounded cache ([`crate::cache`]) for every later trial that needs it.
    ///
    /// # Errors
    /// Errors of the world.
    pub fn stream(
        &self,
        seed: u64,
        synchrony: Synchrony,
    ) -> Result<Arc<WorldStream>, ExperimentError> {
        self.stream_with(seed, synchrony, &Cancel::never())
    }

    /// [`Lab::stream`], polling `cancel` before every tick of a stream it simulates.
    ///
    /// # Errors
    /// Errors of the world; [`ExperimentError::Cancelled`] (nothing is cached then).
    pub fn stream_with(
        &self,
        seed: u64,
        synchrony: Synchrony,
        cancel: &Cancel,
    ) -> Result<Arc<WorldStream>, ExperimentError> {
        self.streams
            .get_or_simulate(seed, synchrony, self.n_ticks(), || {
                self.simulate_stream_with(seed, synchrony, cancel)
            })
    }

    /// [`Lab::stream`] from the cache if it holds it, else simulated without keeping it:
    /// for a study whose streams would not fit the cache anyway (each would evict an
    /// older one before any reuse), so that its memory stays flat.
    ///
    /// # Errors
    /// Errors of the world; [`ExperimentError::Cancelled`].
    pub fn stream_uncached_with(
        &self,
        seed: u64,
        synchrony: Synchrony,
        cancel: &Cancel,
    ) -> Result<Arc<WorldStream>, ExperimentError> {
        match self.streams.get(seed, synchrony, self.n_ticks()) {
            Some(stream) => Ok(stream),
            None => Ok(Arc::new(
                self.simulate_stream_with(seed, synchrony, cancel)?,
            )),
        }
    }

    /// The bound of the lab's stream cache, bytes.
    #[must_use]
    pub fn stream_cache_limit_bytes(&self) -> usize {
        self.streams.limit_bytes()
    }

    /// [`Lab::stream`] simulated anew, without the cache (for streams used once, e.g. the
    /// long trials of `rhi compare`).
    ///
    /// # Errors
    /// Errors of the world.
    pub fn simulate_stream(
        &self,
        seed: u64,
        synchrony: Synchrony,
    ) -> Result<WorldStream, ExperimentError> {
        self.simulate_stream_with(seed, synchrony, &Cancel::never())
    }

    /// [`Lab::simulate_stream`], polling `cancel` before every tick.
    ///
    /// # Errors
    /// Errors of the world; [`ExperimentError::Cancelled`].
    pub fn simulate_stream_with(
        &self,
        seed: u64,
        synchrony: Synchrony,
        cancel: &Cancel,
    ) -> Result<WorldStream, ExperimentError> {
        let world = self.world(self.stream_config(seed, synchrony))?;
        Ok(WorldStream::simulate_with(world, self.n_ticks(), cancel)?)
    }

    /// A world of this lab (e.g. [`Lab::world_config`] of a condition) built from the
    /// lab's arm, without reading its URDF again.
    ///
    /// # Errors
    /// Errors of the world; [`ExperimentError::Config`] naming `arm` if `config.arm` is not the
    /// lab's.
    pub fn world(&self, config: WorldConfig) -> Result<World, ExperimentError> {
        Ok(World::with_arm(config, self.arm.clone())?)
    }

    /// The lab's cache of world streams (its size, hits and misses; [`StreamCache::clear`]).
    pub fn stream_cache(&self) -> &StreamCache {
        &self.streams
    }

    /// This lab with a cache of at most `limit_bytes` (0: streams are not kept), empty.
    #[must_use]
    pub fn with_stream_cache_limit(mut self, limit_bytes: usize) -> Self {
        self.streams = Arc::new(StreamCache::with_limit(limit_bytes));
        self
    }

    /// Estimator steps of a trial (over [`TrialConfig::world_duration_s`]).
    ///
    /// [`TrialConfig::world_duration_s`]: crate::TrialConfig::world_duration_s
    pub fn n_ticks(&self) -> usize {
        (self.config.trial.world_duration_s() / self.config.estimator.dt_s).round() as usize
    }

    /// Runs one trial (SPEC.md §4): the belief starts `initial_error_rad` off on every joint,
    /// settles with proprioception only and no touch, then the condition's modality runs
    /// during the visuo-tactile stimulation until `duration_s`; under the localisation
    /// read-out with the pre- and post-stimulation phases around it (box covered:
    /// proprioception only). The row's drift is read as `trial.readout` says (SPEC.md §4
    /// "Read-outs").
    ///
    /// # Errors
    /// Errors of the world, of the estimator (e.g. divergence, naming the step and the term)
    /// and of the log. A log being written is finished before the error is returned, so it
    /// holds every message up to the failure.
    pub fn run_trial(
        &self,
        condition: &Condition,
        options: &TrialOptions,
    ) -> Result<TrialOutcome, ExperimentError> {
        // A log another writer holds, or bad live options, are refused before the world is
        // simulated (the log itself is opened after it).
        if let Some(path) = &options.mcap {
            drop(rhi_view::files::PathLock::acquire(path)?);
        }
        if let Some(live) = &options.live {
            live.validate()?;
        }
        let stream = self.stream_with(condition.seed, condition.synchrony, &options.cancel)?;
        self.run_on(&stream, condition, options)
    }

    /// Runs the trial of `condition` on an already simulated `stream` (which must have the
    /// condition's seed and synchrony): the same numbers as [`Lab::run_trial`].
    ///
    /// # Errors
    /// As [`Lab::run_trial`]; [`ExperimentError::Config`] if the stream is of another seed
    /// or synchrony.
    pub fn run_on(
        &self,
        stream: &WorldStream,
        condition: &Condition,
        options: &TrialOptions,
    ) -> Result<TrialOutcome, ExperimentError> {
        Self::check_stream(stream, condition)?;
        let log = self.open_log(condition, stream.world(), options)?;
        let (mut outcome, log) = finished(log, options.keep_live.as_ref(), |log| {
            self.replay(stream, condition, options, log)
        })?;
        outcome.log = log;
        Ok(outcome)
    }

    /// The log of `options` for a trial of `c` in `world` (`None` without `options.mcap`).
    fn open_log(
        &self,
        c: &Condition,
        world: &World,
        options: &TrialOptions,
    ) -> Result<Option<Logger>, ExperimentError> {
        options
            .mcap
            .as_ref()
            .map(|path| {
                Logger::open(
                    path,
                    c,
                    &self.config,
                    world,
                    options.live.as_ref(),
                    options.image_rate_hz,
                    &options.cancel,
                )
            })
            .transpose()
    }

    /// The estimator of a trial of `c` and the protocol of its steps, the belief
    /// `trial.initial_error_rad` off the world's held pose, in proprioception only (the
    /// settle phase).
    fn trial_estimator(
        &self,
        c: &Condition,
        world: &World,
        n_ticks: usize,
    ) -> Result<(Estimator<Arc<GaussianProcess>>, TrialSteps), ExperimentError> {
        self.trial_estimator_with(c, self.estimator_config(c)?, world, n_ticks)
    }

    /// The estimator's configuration in a trial of `c` (validated): the lab's, with `c`'s
    /// reading, parameter overrides and modality. The overrides change the estimator
    /// only: the stream stays the lab's.
    fn estimator_config(&self, c: &Condition) -> Result<EstimatorConfig, ExperimentError> {
        let mut config = self.config.estimator_with(c.variant, &c.params)?;
        config.modality = c.modality;
        Ok(config)
    }

    /// [`Lab::trial_estimator`] with the estimator's configuration `est_config`
    /// ([`Lab::estimator_config`] of `c`) already built.
    fn trial_estimator_with(
        &self,
        c: &Condition,
        est_config: EstimatorConfig,
        world: &World,
        n_ticks: usize,
    ) -> Result<(Estimator<Arc<GaussianProcess>>, TrialSteps), ExperimentError> {
        let trial = &self.config.trial;
        let x_true0 = world.home_x();
        let x0: Vec<f64> = x_true0
            .iter()
            .map(|x| x + trial.initial_error_rad)
            .collect();
        let mut estimator = Estimator::new(est_config, Arc::clone(&self.gv.gp), &x0)?;
        // SPEC.md §4: the settle phase always uses proprioception.
        estimator.set_modality(Modality::Proprioception);
        let phases = PhaseTicks::of(trial, self.config.estimator.dt_s, n_ticks);
        let readout = trial.readout_accumulator(
            self.config.estimator.dt_s,
            self.config.world.experimenter.stroke.period_s,
        );
        let steps = TrialSteps::new(phases, c.modality, readout, &estimator, x_true0);
        Ok((estimator, steps))
    }

    /// The first steps of the trials on `stream` of the conditions that differ from `c`
    /// only in their fake arm (distance, side): run once, for all of them, as far as they
    /// do not depend on it ([`TrialSteps::fake_arm_free`]); [`Lab::run_on_from`] runs each
    /// trial's rest. The rows are those of [`Lab::run_on`], bit for bit. The lab keeps it:
    /// a later family of the same stream and modality whose estimator differs only in what
    /// these steps have not read (vision's parameters: a fit's next point in b1 and a1)
    /// starts from it ([`Estimator::reconfigured`]).
    ///
    /// # Errors
    /// As [`Lab::run_on`].
    pub(crate) fn shared_prefix(
        &self,
        stream: &WorldStream,
        c: &Condition,
        cancel: &Cancel,
    ) -> Result<Prefix, ExperimentError> {
        Self::check_stream(stream, c)?;
        let key = (c.seed, c.synchrony, stream.ticks().len(), c.modality);
        let config = self.estimator_config(c)?;
        if let Some(prefix) = self.prefixes.resumed(&key, &config) {
            return Ok(prefix);
        }
        let (mut estimator, mut steps) =
            self.trial_estimator_with(c, config, stream.world(), stream.ticks().len())?;
        let ticks = steps.fake_arm_free(estimator.config(), stream.ticks());
        let mut view = FakeArmView::new(stream.world(), &self.fake_arm(c))?;
        driver::run(
            &mut Source::Replay(stream),
            Drive::perceiving(&mut estimator, &mut steps, &mut view),
            &mut [],
            cancel,
            0..ticks,
        )?;
        let prefix = Prefix {
            estimator,
            steps,
            ticks,
        };
        if ticks > 0 {
            self.prefixes.keep(key, prefix.clone());
        }
        Ok(prefix)
    }

    /// The row of the trial of `c` (a condition of `prefix`'s family, on its stream) from
    /// `prefix` on: [`Lab::run_on`]'s row.
    ///
    /// # Errors
    /// As [`Lab::run_on`].
    pub(crate) fn run_on_from(
        &self,
        stream: &WorldStream,
        c: &Condition,
        prefix: &Prefix,
        cancel: &Cancel,
    ) -> Result<TrialRow, ExperimentError> {
        Self::check_stream(stream, c)?;
        let options = TrialOptions {
            cancel: cancel.clone(),
            ..TrialOptions::default()
        };
        Ok(self
            .replay_from(stream, c, prefix.clone(), &options, None)?
            .row)
    }

    /// [`ExperimentError::Config`] if `c` is not valid or not of `stream`'s seed and
    /// synchrony.
    fn check_stream(stream: &WorldStream, c: &Condition) -> Result<(), ExperimentError> {
        c.validate()?;
        if stream.seed() != c.seed || stream.synchrony() != c.synchrony {
            return Err(ExperimentError::Config {
                key: "stream".to_owned(),
                value: format!("seed {}, {:?}", stream.seed(), stream.synchrony()),
                reason: format!("the condition needs seed {}, {:?}", c.seed, c.synchrony),
            });
        }
        Ok(())
    }

    /// The trial of `c` replayed on `stream`.
    fn replay(
        &self,
        stream: &WorldStream,
        c: &Condition,
        options: &TrialOptions,
        log: Option<&mut Logger>,
    ) -> Result<TrialOutcome, ExperimentError> {
        let (estimator, steps) = self.trial_estimator(c, stream.world(), stream.ticks().len())?;
        let start = Prefix {
            estimator,
            steps,
            ticks: 0,
        };
        self.replay_from(stream, c, start, options, log)
    }

    /// The trial of `c` replayed on `stream` after the steps of `prefix` (none for a whole
    /// trial; a record or a log only of a whole trial).
    fn replay_from(
        &self,
        stream: &WorldStream,
        c: &Condition,
        prefix: Prefix,
        options: &TrialOptions,
        log: Option<&mut Logger>,
    ) -> Result<TrialOutcome, ExperimentError> {
        let Prefix {
            mut estimator,
            mut steps,
            ticks: start,
        } = prefix;
        debug_assert!(start == 0 || !(options.record || log.is_some()));
        let mut source = Source::Replay(stream);
        let n_ticks = stream.ticks().len();
        let mut view = FakeArmView::new(source.world(), &self.fake_arm(c))?;
        // The view's noise stream where it would be after seeing the prefix's ticks.
        for _ in 0..start {
            view.observe();
        }
        let mut record = options
            .record
            .then(|| TrialRecord::with_capacity(estimator.empty_trace(n_ticks), n_ticks));
        let mut observers: Vec<&mut dyn Observer> = Vec::new();
        if let Some(r) = record.as_mut() {
            observers.push(r);
        }
        if let Some(l) = log {
            observers.push(l);
        }
        driver::run(
            &mut source,
            Drive::perceiving(&mut estimator, &mut steps, &mut view),
            &mut observers,
            &options.cancel,
            start..n_ticks,
        )?;
        let totals = steps.finish(&estimator);
        Ok(TrialOutcome {
            row: totals.row(
                c,
                &source.touch_log(),
                &self.config.trial,
                estimator.config(),
            ),
            record,
            x_true_rad: steps.x_true,
            belief_rad: estimator.state().belief().to_vec(),
            log: None,
        })
    }

    /// Runs the trial of `condition` in a live world with the action `action` (SPEC.md
    /// "Action (active inference)"): the settle phase is the paper's (perception only, the
    /// arm held); from the stimulation's start the action commands the estimated joints'
    /// velocities after every estimator step (the other joints: 0), or, clamped, the arm is
    /// held and the requested torques are read after every tick. Disabled, the row is
    /// [`Lab::run_trial`]'s.
    ///
    /// `options.record` keeps the per-step action record (the command, the requested
    /// torques, the true and the believed end-effector of every tick); `options.mcap` writes
    /// the trial's MCAP log as it runs: every topic of a replayed trial's log and the
    /// action's ([`rhi_view::log::topics::ACTION`]: the command and the requested torques
    /// while the action acts, the true end-effector's path every step). On an error or a
    /// cancel the log is finished (readable, every step so far) before the error returns.
    ///
    /// # Errors
    /// The errors of the world, the estimator and the action's configuration
    /// ([`rhi_core::CoreError`] naming `action.*`), of the log;
    /// [`ExperimentError::Config`] naming `action.goal_px` or `action.goal_joint_rad` if
    /// the action has a goal (goals are for [`Lab::run_reaching`]), `live` if
    /// `options.live` is set (a closed loop is not served live);
    /// [`ExperimentError::Cancelled`].
    pub fn run_closed_loop(
        &self,
        c: &Condition,
        action: &ActionTrialConfig,
        options: &TrialOptions,
    ) -> Result<ClosedLoopOutcome, ExperimentError> {
        c.validate()?;
        action.refuse_goal()?;
        if options.live.is_some() {
            return Err(ExperimentError::config(
                "live",
                "on",
                "a closed-loop trial is not served live (its log is written)",
            ));
        }
        let world = self.world(self.stream_config(c.seed, c.synchrony))?;
        let log = self.open_log(c, &world, options)?;
        let (mut outcome, log) = finished(log, None, |log| {
            self.closed_loop(Source::live(world), c, action, options, log)
        })?;
        outcome.log = log;
        Ok(outcome)
    }

    fn closed_loop(
        &self,
        mut source: Source<'_>,
        c: &Condition,
        action: &ActionTrialConfig,
        options: &TrialOptions,
        log: Option<&mut Logger>,
    ) -> Result<ClosedLoopOutcome, ExperimentError> {
        let n_ticks = self.n_ticks();
        let (mut estimator, mut steps) = self.trial_estimator(c, source.world(), n_ticks)?;
        let arm = source.world().arm().clone();
        let mut view = FakeArmView::new(source.world(), &self.fake_arm(c))?;
        // Every key of the table against this trial's estimator (a dict from Python reaches
        // here unchecked; the velocity term's bound needs the estimator's Δt).
        action.validate(estimator.config())?;
        let act = Action::new(action.action_config(&arm), estimator.config())?;
        let mut second_order = second_order_belief(action, estimator.config())?;
        let timing = ActionTiming {
            enabled: action.enabled,
            clamped: action.clamped,
            start: steps.phases().stimulation,
        };
        let wants_torques = options.record || log.is_some();
        let direction = view.arm().direction();
        let mut actuator = ActionLoop::new(act, timing, arm, direction, wants_torques);
        let mut record = options.record.then(|| ActionRecord::with_capacity(n_ticks));
        let mut observers: Vec<&mut dyn Observer> = Vec::new();
        if let Some(r) = record.as_mut() {
            observers.push(r);
        }
        if let Some(l) = log {
            observers.push(l);
        }
        driver::run(
            &mut source,
            Drive {
                estimator: &mut estimator,
                steps: &mut steps,
                view: &mut view,
                goal: None,
                second_order: second_order.as_mut(),
                action: Some(&mut actuator),
            },
            &mut observers,
            &options.cancel,
            0..n_ticks,
        )?;
        let totals = steps.finish(&estimator);
        let row = totals.row(
            c,
            &source.touch_log(),
            &self.config.trial,
            estimator.config(),
        );
        Ok(ClosedLoopOutcome {
            row: actuator.row(row),
            record: record.map(|r| r.steps),
            log: None,
        })
    }

    /// A reaching trial (SPEC.md "Reaching"): a live world without the fake arm and
    /// without stroking, the own hand visible (own-arm vision on, the study's σ_v), the
    /// belief started `initial_error_rad` off the true joints on every estimated joint; from
    /// the first tick the goal's attractor drives the belief ([`Goal`],
    /// [`Estimator::step_driven`]) and the action (`action`'s gain and limits, the URDF's
    /// by default; `enabled` and `clamped` are not read) commands the joint velocities.
    /// "Reached": the true end-effector within `tolerance_cm` of the goal's world point.
    ///
    /// The goal: `options.goal`, else `action`'s `goal_px` / `goal_joint_rad`, else
    /// [`ReachGoal::WorldOffset`] of [`ReachOptions::DEFAULT_OFFSET_M`] along the default
    /// fake arm's direction (horizontal, toward the body's midline).
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming `reach.duration_s`, `reach.tolerance_cm`,
    /// `reach.initial_error_rad` or `reach.goal` (behind the camera, non-finite), or the
    /// `action.*` key of a bad gain, limit or goal; the errors of the world and the
    /// estimator; [`ExperimentError::Cancelled`].
    pub fn run_reaching(
        &self,
        options: &ReachOptions,
        action: &ActionTrialConfig,
        cancel: &Cancel,
    ) -> Result<ReachOutcome, ExperimentError> {
        let config = self.config();
        let initial_error =
            options.validate(config.trial.initial_error_rad, config.world.sensor_rate_hz)?;
        let mut est_config = config.estimator_with(
            rhi_core::fe::VisuoTactile::Likelihood,
            &crate::params::EstimatorParams::default(),
        )?;
        est_config.own_arm_vision = true;
        est_config.modality = Modality::Both;
        action.validate(&est_config)?;

        let mut w = self.stream_config(options.seed, Synchrony::Synchronous);
        w.experimenter.stroking = false;
        w.fake_arm.present = false;
        let world = self.world(w)?;
        // The default goal's direction is the default fake arm's; the trial has none.
        let direction = FakeArmView::new(&world, &config.world.fake_arm)?
            .arm()
            .direction();
        let absent = FakeArmConfig {
            present: false,
            ..config.world.fake_arm.clone()
        };
        let mut view = FakeArmView::new(&world, &absent)?;
        let arm = world.arm().clone();
        let camera = world.camera().clone();
        let x_true0 = world.home_x();
        let ee0 = point(&arm.end_effector_x(&x_true0)?);

        let (goal, target, goal_m, goal_px) =
            reach_goal(options, action, &arm, &camera, ee0, direction)?;
        let attractor = Goal::new(target, action.goal_gain, &est_config).map_err(|e| {
            ExperimentError::config("reach.goal", format!("{goal:?}"), e.to_string())
        })?;

        let act = Action::new(action.action_config(&arm), &est_config)?;
        let mut second_order = second_order_belief(action, &est_config)?;
        let x0: Vec<f64> = x_true0.iter().map(|x| x + initial_error).collect();
        let mut estimator = Estimator::new(est_config, self.gp().clone(), &x0)?;
        let dt = config.estimator.dt_s;
        let n_ticks = (options.duration_s / dt).round().max(1.0) as usize;
        let mut steps = TrialSteps::new(
            PhaseTicks::from_start(n_ticks),
            Modality::Both,
            ReadoutAccumulator::end(),
            &estimator,
            x_true0,
        );
        steps.belief_from_first_reading = options.belief_from_encoders;
        let timing = ActionTiming {
            enabled: true,
            clamped: false,
            start: 0,
        };
        let mut actuator = ActionLoop::new(act, timing, arm, direction, options.record);
        let mut record = options.record.then(|| ActionRecord::with_capacity(n_ticks));
        let mut distance = ReachDistance::new(goal_m, ee0, options.tolerance_cm);
        let start_distance_cm = distance.last_cm;
        let mut observers: Vec<&mut dyn Observer> = vec![&mut distance];
        if let Some(r) = record.as_mut() {
            observers.push(r);
        }
        let mut source = Source::live(world);
        driver::run(
            &mut source,
            Drive {
                estimator: &mut estimator,
                steps: &mut steps,
                view: &mut view,
                goal: Some(&attractor),
                second_order: second_order.as_mut(),
                action: Some(&mut actuator),
            },
            &mut observers,
            cancel,
            0..n_ticks,
        )?;
        let seen = camera
            .project(&nalgebra::Point3::from(distance.last_ee))
            .pixel_uv;
        Ok(ReachOutcome {
            goal_m,
            goal_px,
            start_distance_cm,
            final_distance_cm: distance.last_cm,
            min_distance_cm: distance.min_cm,
            reached_at_s: distance.reached_at_s,
            final_pixel_error_px: (seen[0] - goal_px[0]).hypot(seen[1] - goal_px[1]),
            final_belief_error_rad: max_abs_diff(estimator.state().belief(), &steps.x_true),
            max_command_rad_s: actuator.max_command_rad_s(),
            record: record.map(|r| r.steps),
        })
    }
}

/// The second-order belief of `action` (`None` without `action.second_order`).
///
/// # Errors
/// [`ExperimentError::Config`] naming the `action.second_order.*` key of a bad value.
fn second_order_belief(
    action: &ActionTrialConfig,
    estimator: &rhi_core::fe::EstimatorConfig,
) -> Result<Option<VelocityBelief>, ExperimentError> {
    action
        .second_order
        .clone()
        .map(|c| {
            VelocityBelief::new(c, estimator).map_err(|e| {
                let (key, value) = match &e {
                    rhi_core::CoreError::InvalidParameter { name, value, .. } => {
                        (format!("action.{name}"), value.to_string())
                    }
                    _ => ("action.second_order".to_owned(), String::new()),
                };
                ExperimentError::Config {
                    key,
                    value,
                    reason: e.to_string(),
                }
            })
        })
        .transpose()
}

fn point(p: &nalgebra::Point3<f64>) -> [f64; 3] {
    [p.x, p.y, p.z]
}

/// Reaching's goal: `options.goal`, else `action`'s `goal_px` / `goal_joint_rad`, else
/// [`ReachOptions::DEFAULT_OFFSET_M`] along `direction` from the initial end-effector
/// `ee0`; with its attractor's target, its world point (NaN for a pixel goal) and its
/// pixels.
///
/// # Errors
/// [`ExperimentError::Config`] naming `reach.goal` for a joint goal of the wrong length or
/// a world point outside the camera image.
fn reach_goal(
    options: &ReachOptions,
    action: &ActionTrialConfig,
    arm: &Arm,
    camera: &rhi_sim::camera::Camera,
    ee0: [f64; 3],
    direction: [f64; 3],
) -> Result<(ReachGoal, GoalTarget, [f64; 3], [f64; 2]), ExperimentError> {
    let goal = options.goal.clone().or_else(|| {
        action
            .goal_px
            .map(ReachGoal::Pixel)
            .or_else(|| action.goal_joint_rad.clone().map(ReachGoal::Joints))
    });
    let goal = goal.unwrap_or_else(|| {
        ReachGoal::WorldOffset(direction.map(|d| d * ReachOptions::DEFAULT_OFFSET_M))
    });
    let project = |p: [f64; 3]| camera.project(&nalgebra::Point3::new(p[0], p[1], p[2]));
    let (target, goal_m, goal_px) = match &goal {
        ReachGoal::Pixel(px) => (
            GoalTarget::Image(camera.pixel_to_normalised(*px)),
            [f64::NAN; 3],
            *px,
        ),
        ReachGoal::Joints(x) => {
            let p = point(&arm.end_effector_x(x).map_err(|_| {
                ExperimentError::config(
                    "reach.goal",
                    format!("{x:?}"),
                    "needs one angle per estimated joint",
                )
            })?);
            (GoalTarget::Joints(x.clone()), p, project(p).pixel_uv)
        }
        ReachGoal::WorldOffset(offset) => {
            let p = [ee0[0] + offset[0], ee0[1] + offset[1], ee0[2] + offset[2]];
            let projection = project(p);
            if !projection.visible.is_visible() {
                return Err(ExperimentError::config(
                    "reach.goal",
                    format!("{offset:?}"),
                    "the goal's world point is not in the camera image",
                ));
            }
            (
                GoalTarget::Image(projection.normalised),
                p,
                projection.pixel_uv,
            )
        }
    };
    Ok((goal, target, goal_m, goal_px))
}

#[cfg(test)]
mod tests {
    use super::{Lab, Prefix};
    use crate::config::{Condition, ExperimentConfig};
    use rhi_core::fe::RubberHandConfig;
    use rhi_sim::cancel::Cancel;
    use rhi_sim::experimenter::Synchrony;

    fn prefix(config: &ExperimentConfig) -> Prefix {
        let lab = Lab::new(config.clone()).unwrap();
        let c = Condition::medial_both(20.0, Synchrony::Synchronous, 3);
        let stream = lab.stream(3, Synchrony::Synchronous).unwrap();
        lab.shared_prefix(&stream, &c, &Cancel::never()).unwrap()
    }

    /// SPEC.md §4: the belief settles untouched, in proprioception only, until the
    /// stimulation starts at `settle_s`: a sweep's trials of one stream share every step
    /// before it (1 s at Δt = 0.05 s: 20). With the rubber hand's latent, which starts at
    /// the first seen o_v, none.
    #[test]
    fn the_settle_phase_is_what_trials_of_one_stream_share() {
        let mut config = ExperimentConfig::default();
        config.trial.duration_s = 3.0;
        config.trial.settle_s = 1.0;
        config.estimator.dt_s = 0.05;
        assert_eq!(prefix(&config).ticks, 20);
        config.estimator.rubber_hand = Some(RubberHandConfig::default());
        assert_eq!(prefix(&config).ticks, 0);
    }
}
