//! One trial of SPEC.md §4, and the [`Lab`] that runs trials with one learned g_v.

use crate::ExperimentError;
use crate::cache::StreamCache;
use crate::config::{Condition, ExperimentConfig, Readout};
use crate::params::EstimatorParams;
use crate::record::{StepWorld, TrialRecord};
use crate::trial_log;
use rhi_core::fe::{Estimator, Modality, Sensations};
use rhi_core::gp::GaussianProcess;
use rhi_sim::camera::Camera;
use rhi_sim::cancel::Cancel;
use rhi_sim::experimenter::Synchrony;
use rhi_sim::fake_arm::{FakeArm, FakeArmConfig};
use rhi_sim::learn::LearnedGv;
use rhi_sim::perception::Sense;
use rhi_sim::robot::Arm;
use rhi_sim::stream::WorldStream;
use rhi_sim::world::{World, WorldConfig};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::Arc;

/// One row of the result table: the outcome of one trial.
///
/// Serialised (CSV, JSON) as flat columns in the order of the fields, the overridden
/// estimator parameters ([`TrialRow::params`]) as one column each right after `seed`
/// (none without a parameter sweep).
///
/// Equality is field by field, with a NaN equal to a NaN (a value that does not exist:
/// `illusion_index` without a felt touch, `visual_drift_cm` without the rubber hand's
/// latent), so that the same trial twice compares equal.
#[derive(Debug, Clone, Deserialize)]
pub struct TrialRow {
    /// Distance between the real and the fake end-effector, cm.
    pub distance_cm: f64,
    /// The fake arm's side.
    pub side: rhi_sim::fake_arm::Side,
    /// The modality of the stimulation phase.
    pub modality: Modality,
    /// Synchronous or asynchronous stroking.
    pub synchrony: rhi_sim::experimenter::Synchrony,
    /// The visuo-tactile reading.
    pub variant: rhi_core::fe::VisuoTactile,
    /// The trial's seed.
    pub seed: u64,
    /// The estimator parameters this trial overrode (a model-parameter sweep).
    #[serde(flatten)]
    pub params: EstimatorParams,
    /// Drift of the estimated end-effector toward the fake arm at the end of the trial, cm
    /// (SPEC.md §4: horizontal, along the direction toward the fake arm; positive = toward).
    pub drift_cm: f64,
    /// `drift_cm / distance_cm`.
    pub relative_drift: f64,
    /// Largest |x̂ − x| over the estimated joints at the end of the settle phase, rad.
    pub settle_error_rad: f64,
    /// Tactile onsets (skin) during the trial.
    pub tactile_onsets: u32,
    /// Visual touch onsets (the fake arm's brush) during the trial.
    pub visual_onsets: u32,
    /// Trial length, s (the world's: under the localisation read-out with its
    /// localisation phases).
    pub duration_s: f64,
    /// How `drift_cm` was read ([`Readout`]).
    #[serde(default)]
    pub readout: Readout,
    /// The robot illusion index (SPEC.md §4): the mean over the stimulation's steps with a
    /// felt touch of g_t / (a1·a2) = exp(−b1·‖g_v(x̂) − o_v‖²)·exp(−b2·δ²), in [0, 1]: how
    /// plausible the model finds it that the touch it feels is the one it sees. NaN when
    /// no touch was felt during the stimulation (or a1·a2 = 0).
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub illusion_index: f64,
    /// Visual drift, cm (SPEC.md §4, "Visual drift"): the rubber hand's estimate r̂
    /// back-projected onto the fake hand's horizontal plane, minus the true fake hand,
    /// along the direction toward the real arm (positive = toward the real arm), read as
    /// `drift_cm` is (`readout`: under `localisation` post − pre). NaN without the rubber
    /// hand's latent (`estimator.rubber_hand` unset: the paper's model has none).
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub visual_drift_cm: f64,
}

/// `a == b`, or both NaN.
pub(crate) fn same_f64(a: f64, b: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan())
}

impl PartialEq for TrialRow {
    fn eq(&self, other: &Self) -> bool {
        // Exhaustive on purpose: a new field fails to compile here.
        let TrialRow {
            distance_cm,
            side,
            modality,
            synchrony,
            variant,
            seed,
            params,
            drift_cm,
            relative_drift,
            settle_error_rad,
            tactile_onsets,
            visual_onsets,
            duration_s,
            readout,
            illusion_index,
            visual_drift_cm,
        } = self;
        same_f64(*distance_cm, other.distance_cm)
            && *side == other.side
            && *modality == other.modality
            && *synchrony == other.synchrony
            && *variant == other.variant
            && *seed == other.seed
            && *params == other.params
            && same_f64(*drift_cm, other.drift_cm)
            && same_f64(*relative_drift, other.relative_drift)
            && same_f64(*settle_error_rad, other.settle_error_rad)
            && *tactile_onsets == other.tactile_onsets
            && *visual_onsets == other.visual_onsets
            && same_f64(*duration_s, other.duration_s)
            && *readout == other.readout
            && same_f64(*illusion_index, other.illusion_index)
            && same_f64(*visual_drift_cm, other.visual_drift_cm)
    }
}

pub(crate) fn nan() -> f64 {
    f64::NAN
}

/// JSON writes a NaN as `null`; read it back as NaN (a journal's row of a trial without a
/// felt touch).
pub(crate) fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

impl Serialize for TrialRow {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut s = serializer.serialize_struct("TrialRow", 20)?;
        self.serialize_fields(&mut s)?;
        s.end()
    }
}

impl TrialRow {
    /// The row's columns into a struct serializer, in order (for a table that extends the
    /// trial table, e.g. the closed-loop trial's `ActionRow`).
    pub(crate) fn serialize_fields<S: serde::ser::SerializeStruct>(
        &self,
        s: &mut S,
    ) -> Result<(), S::Error> {
        // Exhaustive on purpose: a new field fails to compile here.
        let TrialRow {
            distance_cm,
            side,
            modality,
            synchrony,
            variant,
            seed,
            params,
            drift_cm,
            relative_drift,
            settle_error_rad,
            tactile_onsets,
            visual_onsets,
            duration_s,
            readout,
            illusion_index,
            visual_drift_cm,
        } = self;
        s.serialize_field("distance_cm", distance_cm)?;
        s.serialize_field("side", side)?;
        s.serialize_field("modality", modality)?;
        s.serialize_field("synchrony", synchrony)?;
        s.serialize_field("variant", variant)?;
        s.serialize_field("seed", seed)?;
        params.serialize_fields(s)?;
        s.serialize_field("drift_cm", drift_cm)?;
        s.serialize_field("relative_drift", relative_drift)?;
        s.serialize_field("settle_error_rad", settle_error_rad)?;
        s.serialize_field("tactile_onsets", tactile_onsets)?;
        s.serialize_field("visual_onsets", visual_onsets)?;
        s.serialize_field("duration_s", duration_s)?;
        s.serialize_field("readout", readout)?;
        s.serialize_field("illusion_index", illusion_index)?;
        s.serialize_field("visual_drift_cm", visual_drift_cm)?;
        Ok(())
    }
}

/// What a trial returns.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialOutcome {
    /// The result row.
    pub row: TrialRow,
    /// Every step (the estimator's trace and the world's side of each step), when
    /// recording was asked for.
    pub record: Option<TrialRecord>,
    /// The true estimated joints at the end, rad.
    pub x_true_rad: Vec<f64>,
    /// The final belief, rad.
    pub belief_rad: Vec<f64>,
    /// The MCAP file written, if any.
    pub log: Option<PathBuf>,
}

/// What to keep of a trial besides its row, and how to stop it.
#[derive(Debug, Clone, Default)]
pub struct TrialOptions {
    /// Keep every step ([`TrialOutcome::record`]).
    pub record: bool,
    /// Write every time series to this MCAP file.
    pub mcap: Option<PathBuf>,
    /// Polled before every world tick and estimator step: once set, the trial ends with
    /// [`ExperimentError::Cancelled`] (its log, if any, is finished and readable).
    pub cancel: Cancel,
    /// With [`TrialOptions::mcap`]: serve the log live as well (the Foxglove WebSocket
    /// protocol on 127.0.0.1, paced at trial time; [`rhi_view::log::LiveOptions`]).
    pub live: Option<rhi_view::log::LiveOptions>,
    /// With [`TrialOptions::mcap`]: the rate of the rendered head camera (`/camera/image`)
    /// and of `/scene`, Hz of trial time; `None` for the default
    /// ([`crate::trial_log::DEFAULT_IMAGE_RATE_HZ`], 10 Hz), 0 for none.
    pub image_rate_hz: Option<f64>,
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
}

impl Lab {
    /// Validates `config`, builds the world without a fake arm and learns g_v in it.
    ///
    /// # Errors
    /// Any configuration error, naming its key; errors of the world or of the GP fit.
    pub fn new(config: ExperimentConfig) -> Result<Self, ExperimentError> {
        config.validate()?;
        let arm = World::load_arm(&config.world)?;
        let world = World::with_arm(config.world.clone(), arm.clone())?;
        let gv = rhi_sim::learn::learn_gv(world.arm(), world.camera(), &config.learn)?;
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
        let (gp, fit) = rhi_sim::learn::fit_gp(&data)?;
        Ok(Self {
            config,
            arm,
            gv: LearnedGv { gp, fit, data },
            warnings: Vec::new(),
            streams: Arc::default(),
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
    /// the end of the settle phase, every random stream seeded with `seed`. Its fake arm is
    /// the lab's (`world.fake_arm`); a condition's fake arm is a view on the stream
    /// ([`WorldStream::fake_view`]), which changes nothing else of it.
    pub fn stream_config(&self, seed: u64, synchrony: Synchrony) -> WorldConfig {
        let mut w = self.config.world.clone();
        w.experimenter.synchrony = synchrony;
        w.experimenter.start_s = self.config.trial.stimulation_start_s();
        w.experimenter.stop_s = self.config.trial.stimulation_stop_s();
        w.seed = seed;
        w
    }

    /// The world of a condition with its own fake arm in place (for pictures of the
    /// scene): [`Lab::stream_config`] with the condition's distance and side.
    pub fn world_config(&self, c: &Condition) -> WorldConfig {
        let mut w = self.stream_config(c.seed, c.synchrony);
        w.fake_arm = self.fake_arm(c);
        w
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
        let stream = self.stream_with(condition.seed, condition.synchrony, &options.cancel)?;
        self.run_on(&stream, condition, options)
    }

    /// Runs the trial of `condition` on an already simulated `stream` (which must have the
    /// condition's seed and synchrony): the same numbers as [`Lab::run_trial`].
    ///
    /// # Errors
    /// As [`Lab::run_trial`]; [`ExperimentError::Config`] if the stream is of another seed or
    /// synchrony.
    pub fn run_on(
        &self,
        stream: &WorldStream,
        condition: &Condition,
        options: &TrialOptions,
    ) -> Result<TrialOutcome, ExperimentError> {
        condition.validate()?;
        if stream.seed() != condition.seed || stream.synchrony() != condition.synchrony {
            return Err(ExperimentError::Config {
                key: "stream".to_owned(),
                value: format!("seed {}, {:?}", stream.seed(), stream.synchrony()),
                reason: format!(
                    "the condition needs seed {}, {:?}",
                    condition.seed, condition.synchrony
                ),
            });
        }
        let mut log = match &options.mcap {
            Some(path) => Some(trial_log::open(
                path,
                condition,
                &self.config,
                stream.world(),
                options.live.as_ref(),
                options.image_rate_hz,
            )?),
            None => None,
        };
        let result = self.run_in(stream, condition, options, log.as_mut());
        match (log, result) {
            (Some(log), Ok(mut outcome)) => {
                outcome.log = Some(log.finish()?);
                Ok(outcome)
            }
            (Some(log), Err(e)) => {
                // Keep the error of the trial; the log is closed (and readable) either way.
                let _ = log.finish();
                Err(e)
            }
            (None, result) => result,
        }
    }

    fn run_in(
        &self,
        stream: &WorldStream,
        c: &Condition,
        options: &TrialOptions,
        mut log: Option<&mut trial_log::Logger>,
    ) -> Result<TrialOutcome, ExperimentError> {
        let trial = &self.config.trial;
        let arm = stream.arm();
        let view = stream.fake_view(&self.fake_arm(c))?;
        let seen = view.seen();

        // The overrides change the estimator only: the stream stays the lab's.
        let mut est_config = self.config.estimator_with(c.variant, &c.params)?;
        est_config.modality = c.modality;
        let x_true0 = stream.world().home_x();
        let x0: Vec<f64> = x_true0
            .iter()
            .map(|x| x + trial.initial_error_rad)
            .collect();
        let mut estimator = Estimator::new(est_config, self.gv.gp.clone(), &x0)?;
        // SPEC.md §4: the settle phase always uses proprioception.
        estimator.set_modality(Modality::Proprioception);

        let ticks = stream.ticks();
        let n_ticks = ticks.len();
        // The record is kept for the caller, or for the log, which writes its last row.
        let mut record = (options.record || log.is_some())
            .then(|| TrialRecord::with_capacity(estimator.empty_trace(n_ticks), n_ticks));
        let mut steps = TrialSteps::new(&self.config, c.modality, &estimator, n_ticks, x_true0);
        let fake = TrialFake {
            arm,
            fake: view.arm(),
            camera: stream.world().camera(),
        };
        let mut sensations = Sensations::proprioceptive(&steps.x_true);
        for (k, tick) in ticks.iter().enumerate() {
            options.cancel.check()?;
            sensations.clone_from(&tick.sensations);
            sensations.seen_touch = seen[k];
            let state = steps.step(
                &mut estimator,
                k,
                tick.time_s,
                &tick.truth.estimated_joints_rad,
                &sensations,
                record.is_some(),
                &fake,
            )?;
            if let Some(record) = record.as_mut() {
                record.push(
                    state,
                    StepWorld {
                        time_s: tick.time_s,
                        x_true_rad: steps.x_true.clone(),
                        touch: sensations.touch,
                        seen_touch: sensations.seen_touch,
                        synchrony_s: sensations.synchrony_s,
                        drift_cm: steps.drift_cm,
                        visual_drift_cm: steps.visual_drift_cm,
                    },
                );
                if let Some(log) = log.as_deref_mut() {
                    trial_log::step(log, stream.world(), tick, &sensations, view.arm(), record)?;
                }
            }
        }
        let totals = steps.finish(&estimator);
        let touch = stream.touch_log();
        let belief = estimator.state().belief().to_vec();
        Ok(TrialOutcome {
            row: totals.row(c, touch, trial),
            record: record.filter(|_| options.record),
            x_true_rad: steps.x_true,
            belief_rad: belief,
            log: None,
        })
    }
}

/// Where a trial's drifts are read: the real arm, the fake arm and the head camera.
pub(crate) struct TrialFake<'a> {
    pub(crate) arm: &'a Arm,
    pub(crate) fake: &'a FakeArm,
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
    /// The row of the trial of `c` with these totals and the touches of `touch`.
    pub(crate) fn row(
        &self,
        c: &Condition,
        touch: &rhi_sim::perception::TouchLog,
        trial: &crate::config::TrialConfig,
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
        }
    }
}

/// The per-step protocol every trial shares, replayed on a stream ([`Lab::run_on`]) or
/// in a live world (the closed loop of `action.rs`), SPEC.md §4: the settle phase with
/// proprioception only, the trial's modality from the stimulation's start, proprioception
/// only again once the box is covered (localisation read-out), the error units started at
/// their equilibrium, the settle error, the illusion index's sum and both read-outs.
pub(crate) struct TrialSteps {
    modality: Modality,
    n_ticks: usize,
    settle_ticks: usize,
    stimulation_ticks: usize,
    covered_ticks: usize,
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
}

impl TrialSteps {
    /// A trial of `n_ticks` steps in modality `modality`, the arm at `x_true0`.
    pub(crate) fn new<M: rhi_core::ForwardModel>(
        config: &ExperimentConfig,
        modality: Modality,
        estimator: &Estimator<M>,
        n_ticks: usize,
        x_true0: Vec<f64>,
    ) -> Self {
        let trial = &config.trial;
        let dt = config.estimator.dt_s;
        Self {
            modality,
            n_ticks,
            settle_ticks: (trial.settle_s / dt).round() as usize,
            // Under the localisation read-out the box is covered outside the stimulation:
            // the pre-stimulation localisations and everything after the stroking stops
            // use proprioception only (no sight of the fake arm, no touch), SPEC.md §4.
            stimulation_ticks: (trial.stimulation_start_s() / dt).round() as usize,
            covered_ticks: trial
                .stimulation_stop_s()
                .map_or(usize::MAX, |stop| (stop / dt).round() as usize),
            x_true: x_true0,
            settle_error_rad: f64::NAN,
            readout: ReadoutAccumulator::new(config),
            // The rubber hand's estimate, read the same way (NaN throughout when it is off).
            visual_readout: ReadoutAccumulator::new(config),
            drift_cm: 0.0,
            visual_drift_cm: f64::NAN,
            plausibility_sum: 0.0,
            plausibility_steps: 0,
            likelihood_scale: estimator.config().a1 * estimator.config().a2,
        }
    }

    /// The tick at which the stimulation starts.
    pub(crate) fn stimulation_ticks(&self) -> usize {
        self.stimulation_ticks
    }

    /// Step `k` (world time `time_s`, true estimated joints `x_true`, sensations
    /// `sensations`): the protocol's switches, then one estimator step and its
    /// bookkeeping. The drifts are read where the read-out reads them and at the last
    /// step, or at every step with `read_every_step` (a record).
    ///
    /// # Errors
    /// The estimator's and the drift's.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn step<'e, M: rhi_core::ForwardModel>(
        &mut self,
        estimator: &'e mut Estimator<M>,
        k: usize,
        time_s: f64,
        x_true: &[f64],
        sensations: &Sensations,
        read_every_step: bool,
        at: &TrialFake<'_>,
    ) -> Result<&'e rhi_core::fe::State, ExperimentError> {
        if k == self.settle_ticks {
            self.settle_error_rad = max_abs_diff(estimator.state().belief(), &self.x_true);
        }
        if k == self.stimulation_ticks {
            estimator.set_modality(self.modality);
        }
        if k == self.covered_ticks {
            estimator.set_modality(Modality::Proprioception);
        }
        self.x_true.clear();
        self.x_true.extend_from_slice(x_true);
        if k == 0 {
            // Start the error units at their equilibrium for the first sensation (the
            // fast-error-unit limit): from zero error units the paper's values need
            // 5.2 s, not 5 s, to bring a 0.2 rad error below 0.01 rad (SPEC.md §5.1).
            estimator.equilibrate_error_units(sensations)?;
        }
        let state = estimator.step(sensations)?;
        if (self.stimulation_ticks..self.covered_ticks).contains(&k) && sensations.touch > 0.0 {
            self.plausibility_sum += state.g_t();
            self.plausibility_steps += 1;
        }
        // The drifts' forward kinematics and back-projection are a large share of a trial
        // without a record: they run only at the steps the read-out reads (the two
        // accumulators read at the same times) and the last one.
        if read_every_step || k + 1 == self.n_ticks || self.readout.reads(time_s) {
            self.drift_cm = at.fake.drift_cm(at.arm, state.belief(), &self.x_true)?;
            self.readout.add(time_s, self.drift_cm);
            self.visual_drift_cm = state
                .rubber_hand()
                .map_or(f64::NAN, |r| at.fake.visual_drift_cm(at.camera, r.estimate));
            self.visual_readout.add(time_s, self.visual_drift_cm);
        }
        Ok(state)
    }

    /// The row's numbers after the last step.
    pub(crate) fn finish<M: rhi_core::ForwardModel>(
        &self,
        estimator: &Estimator<M>,
    ) -> TrialTotals {
        let settle_error_rad = if self.settle_ticks >= self.n_ticks {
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

/// What a trial's read-out ([`Readout`]) averages, by world time, and the sums.
pub(crate) struct ReadoutAccumulator {
    readout: Readout,
    // Under `CycleMean`: steps at or after this time are averaged.
    window_start_s: f64,
    // Under `Localisation`: the times still to read (each read at the first step at or
    // after it), in order.
    pre_s: std::collections::VecDeque<f64>,
    post_s: std::collections::VecDeque<f64>,
    sum_pre: f64,
    n_pre: usize,
    sum_post: f64,
    n_post: usize,
}

impl ReadoutAccumulator {
    /// Half a step of slack on the times, against rounding.
    pub(crate) fn new(config: &ExperimentConfig) -> Self {
        let trial = &config.trial;
        let slack = 0.5 * config.estimator.dt_s;
        let window = trial.cycle_window(config.world.experimenter.stroke.period_s);
        let (pre, post) = match trial.readout {
            Readout::Localisation => trial.localisation_times_s(),
            _ => (Vec::new(), Vec::new()),
        };
        let shift = |v: Vec<f64>| v.into_iter().map(|t| t - slack).collect();
        Self {
            readout: trial.readout,
            window_start_s: trial.world_duration_s() - window + slack,
            pre_s: shift(pre),
            post_s: shift(post),
            sum_pre: 0.0,
            n_pre: 0,
            sum_post: 0.0,
            n_post: 0,
        }
    }

    /// Whether [`ReadoutAccumulator::add`] at world time `time_s` would use the drift
    /// (`End` reads only the last step's, which the caller passes to `drift_cm`).
    pub(crate) fn reads(&self, time_s: f64) -> bool {
        match self.readout {
            Readout::End => false,
            Readout::CycleMean => time_s >= self.window_start_s,
            Readout::Localisation => {
                self.pre_s.front().is_some_and(|&t| time_s >= t)
                    || self.post_s.front().is_some_and(|&t| time_s >= t)
            }
        }
    }

    /// The drift of the step at world time `time_s`.
    pub(crate) fn add(&mut self, time_s: f64, drift_cm: f64) {
        match self.readout {
            Readout::End => {}
            Readout::CycleMean => {
                if time_s >= self.window_start_s {
                    self.sum_post += drift_cm;
                    self.n_post += 1;
                }
            }
            Readout::Localisation => {
                while self.pre_s.front().is_some_and(|&t| time_s >= t) {
                    self.pre_s.pop_front();
                    self.sum_pre += drift_cm;
                    self.n_pre += 1;
                }
                while self.post_s.front().is_some_and(|&t| time_s >= t) {
                    self.post_s.pop_front();
                    self.sum_post += drift_cm;
                    self.n_post += 1;
                }
            }
        }
    }

    /// The trial's drift, given the drift at its last step (NaN if a phase read nothing).
    pub(crate) fn drift_cm(&self, last_cm: f64) -> f64 {
        let mean = |sum: f64, n: usize| if n == 0 { f64::NAN } else { sum / n as f64 };
        match self.readout {
            Readout::End => last_cm,
            Readout::CycleMean => mean(self.sum_post, self.n_post),
            Readout::Localisation => {
                mean(self.sum_post, self.n_post) - mean(self.sum_pre, self.n_pre)
            }
        }
    }
}

pub(crate) fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
