//! One trial of SPEC.md §4, and the [`Lab`] that runs trials with one learned g_v.

use super::config::{Condition, ExperimentConfig};
use super::params::EstimatorParams;
use super::serde_name;
use crate::SimError;
use crate::experimenter::Synchrony;
use crate::experimenter::{Edge, Sense};
use crate::fake_arm::{FakeArm, FakeArmConfig};
use crate::learn::LearnedGv;
use crate::log::{self, TrialLog};
use crate::world::{Tick, World, WorldConfig};
use rhi_core::fe::{Estimator, Modality, Sensations, State};
use rhi_core::gp::GaussianProcess;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One row of the result table: the outcome of one trial.
///
/// Serialised (CSV, JSON) as flat columns in the order of the fields, the overridden
/// estimator parameters ([`TrialRow::params`]) as one column each right after `seed`
/// (none without a parameter sweep).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct TrialRow {
    /// Distance between the real and the fake end-effector, cm.
    pub distance_cm: f64,
    /// The fake arm's side.
    pub side: crate::fake_arm::Side,
    /// The modality of the stimulation phase.
    pub modality: Modality,
    /// Synchronous or asynchronous stroking.
    pub synchrony: crate::experimenter::Synchrony,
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
    /// Trial length, s.
    pub duration_s: f64,
}

impl Serialize for TrialRow {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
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
        } = self;
        let mut s = serializer.serialize_struct("TrialRow", 17)?;
        s.serialize_field("distance_cm", distance_cm)?;
        s.serialize_field("side", side)?;
        s.serialize_field("modality", modality)?;
        s.serialize_field("synchrony", synchrony)?;
        s.serialize_field("variant", variant)?;
        s.serialize_field("seed", seed)?;
        params.serialize_fields(&mut s)?;
        s.serialize_field("drift_cm", drift_cm)?;
        s.serialize_field("relative_drift", relative_drift)?;
        s.serialize_field("settle_error_rad", settle_error_rad)?;
        s.serialize_field("tactile_onsets", tactile_onsets)?;
        s.serialize_field("visual_onsets", visual_onsets)?;
        s.serialize_field("duration_s", duration_s)?;
        s.end()
    }
}

/// One estimator step of a recorded trial (what the time-course figure draws).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Trial time, s.
    pub time_s: f64,
    /// The true angles of the estimated joints x, rad.
    pub x_true_rad: Vec<f64>,
    /// The belief x̂, rad.
    pub belief_rad: Vec<f64>,
    /// The prior μ_x, rad.
    pub prior_rad: Vec<f64>,
    /// Prior error units e_x.
    pub e_x: Vec<f64>,
    /// Proprioceptive error units e_p.
    pub e_p: Vec<f64>,
    /// Visuo-tactile error units e_vt (1 for `likelihood`, 2 for `gated_fusion`).
    pub e_vt: Vec<f64>,
    /// g_v(x̂), normalised image units.
    pub g_v: [f64; 2],
    /// g_t(x̂).
    pub g_t: f64,
    /// Tactile activation s_t.
    pub touch: f64,
    /// Seen touch location o_v, normalised image units.
    pub seen_touch: Option<[f64; 2]>,
    /// Negative free energy as the estimator reports it.
    pub free_energy: f64,
    /// Drift toward the fake arm at this step, cm.
    pub drift_cm: f64,
}

/// What a trial returns.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialOutcome {
    /// The result row.
    pub row: TrialRow,
    /// Every step, when recording was asked for.
    pub steps: Vec<StepRecord>,
    /// The true estimated joints at the end, rad.
    pub x_true_rad: Vec<f64>,
    /// The final belief, rad.
    pub belief_rad: Vec<f64>,
    /// The MCAP file written, if any.
    pub log: Option<PathBuf>,
}

/// What to keep of a trial besides its row.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrialOptions {
    /// Keep every step ([`TrialOutcome::steps`]).
    pub record: bool,
    /// Write every time series to this MCAP file.
    pub mcap: Option<PathBuf>,
}

/// An experiment with its learned visual forward model: runs trials of any condition.
#[derive(Debug, Clone)]
pub struct Lab {
    config: ExperimentConfig,
    gv: LearnedGv,
}

impl Lab {
    /// Validates `config`, builds the world without a fake arm and learns g_v in it.
    ///
    /// # Errors
    /// Any configuration error, naming its key; errors of the world or of the GP fit.
    pub fn new(config: ExperimentConfig) -> Result<Self, SimError> {
        config.validate()?;
        let world = World::new(config.world.clone())?;
        let gv = crate::learn::learn_gv(world.arm(), world.camera(), &config.learn)?;
        Ok(Self { config, gv })
    }

    /// A lab with an already learned g_v (e.g. shared between calibration steps).
    ///
    /// # Errors
    /// Any configuration error, naming its key.
    pub fn with_gv(config: ExperimentConfig, gv: LearnedGv) -> Result<Self, SimError> {
        config.validate()?;
        Ok(Self { config, gv })
    }

    /// A lab whose g_v is refitted to an already sampled training set (the data of
    /// [`Lab::gv`]): what a worker process rebuilds from a shipped lab without sampling the
    /// world again. The fit is deterministic, so the same data give the same g_v, bit for
    /// bit.
    ///
    /// # Errors
    /// Any configuration error, naming its key; [`SimError::Config`] with key
    /// `learn.training_set` if the data's lengths disagree or its inputs are not
    /// `estimator.n_joints` wide; errors of the GP fit.
    pub fn with_training_set(
        config: ExperimentConfig,
        data: crate::learn::TrainingSet,
    ) -> Result<Self, SimError> {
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
            return Err(SimError::Config {
                key: "learn.training_set".to_owned(),
                value: format!("{n} samples"),
                reason: format!(
                    "every part needs the same number of samples (≥ 1), and the joint \
                     angles {width} values each (estimator.n_joints)"
                ),
            });
        }
        let (gp, fit) = crate::learn::fit_gp(&data)?;
        Ok(Self {
            config,
            gv: LearnedGv { gp, fit, data },
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ExperimentConfig {
        &self.config
    }

    /// The learned visual forward model and its training data.
    pub fn gv(&self) -> &LearnedGv {
        &self.gv
    }

    /// The Gaussian process g_v.
    pub fn gp(&self) -> &GaussianProcess {
        &self.gv.gp
    }

    /// The world configuration of a condition: the lab's world with the condition's
    /// distance, side, synchrony and seed, stroking from the end of the settle phase.
    pub fn world_config(&self, c: &Condition) -> WorldConfig {
        let mut w = self.config.world.clone();
        w.fake_arm.distance_cm = c.distance_cm;
        w.fake_arm.side = c.side;
        w.experimenter.synchrony = c.synchrony;
        w.experimenter.start_s = self.config.trial.settle_s;
        w.seed = c.seed;
        w
    }

    /// Simulates the world of seed `seed` and synchrony `synchrony` for a whole trial: the
    /// physics, the skin and the brushes, with the fake arm of `c` (any distance: see
    /// [`World::fake_observations`]).
    ///
    /// # Errors
    /// Errors of the world.
    pub fn stream(&self, c: &Condition) -> Result<Stream, SimError> {
        let mut world = World::new(self.world_config(c))?;
        let n = self.n_ticks();
        let mut ticks = Vec::with_capacity(n);
        for _ in 0..n {
            ticks.push(world.tick()?);
        }
        Ok(Stream {
            seed: c.seed,
            synchrony: c.synchrony,
            world,
            ticks,
        })
    }

    /// Estimator steps of a trial.
    pub fn n_ticks(&self) -> usize {
        (self.config.trial.duration_s / self.config.estimator.dt_s).round() as usize
    }

    /// Runs one trial (SPEC.md §4): the belief starts `initial_error_rad` off on every joint,
    /// settles with proprioception only and no touch, then the condition's modality runs
    /// during the visuo-tactile stimulation until `duration_s`.
    ///
    /// # Errors
    /// Errors of the world, of the estimator (e.g. divergence, naming the step and the term)
    /// and of the log. A log being written is finished before the error is returned, so it
    /// holds every message up to the failure.
    pub fn run_trial(
        &self,
        condition: &Condition,
        options: &TrialOptions,
    ) -> Result<TrialOutcome, SimError> {
        let stream = self.stream(condition)?;
        self.run_on(&stream, condition, options)
    }

    /// Runs the trial of `condition` on an already simulated `stream` (which must have the
    /// condition's seed and synchrony): the same numbers as [`Lab::run_trial`].
    ///
    /// # Errors
    /// As [`Lab::run_trial`]; [`SimError::Config`] if the stream is of another seed or
    /// synchrony.
    pub fn run_on(
        &self,
        stream: &Stream,
        condition: &Condition,
        options: &TrialOptions,
    ) -> Result<TrialOutcome, SimError> {
        if stream.seed != condition.seed || stream.synchrony != condition.synchrony {
            return Err(SimError::Config {
                key: "stream".to_owned(),
                value: format!("seed {}, {:?}", stream.seed, stream.synchrony),
                reason: format!(
                    "the condition needs seed {}, {:?}",
                    condition.seed, condition.synchrony
                ),
            });
        }
        let mut log = match &options.mcap {
            Some(path) => Some(open_log(path, condition, &self.config)?),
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
        stream: &Stream,
        c: &Condition,
        options: &TrialOptions,
        mut log: Option<&mut TrialLog>,
    ) -> Result<TrialOutcome, SimError> {
        let trial = &self.config.trial;
        let world = &stream.world;
        let arm = world.arm();
        let fake_config = FakeArmConfig {
            distance_cm: c.distance_cm,
            side: c.side,
            ..self.config.world.fake_arm.clone()
        };
        let (fake, seen) = world.fake_observations(&fake_config, stream.ticks.len())?;
        let toward = fake.direction();
        let drift_of = |x_hat: &[f64], x: &[f64]| -> Result<f64, SimError> {
            let d = arm.end_effector_x(x_hat)? - arm.end_effector_x(x)?;
            Ok(100.0 * (d.x * toward[0] + d.y * toward[1]))
        };

        // The overrides change the estimator only: the stream stays the lab's.
        let mut est_config = self.config.estimator_with(c.variant, &c.params)?;
        est_config.modality = c.modality;
        let x_true0 = world.home_x();
        let x0: Vec<f64> = x_true0
            .iter()
            .map(|x| x + trial.initial_error_rad)
            .collect();
        let mut estimator = Estimator::new(est_config, self.gv.gp.clone(), &x0)?;
        // SPEC.md §4: the settle phase always uses proprioception.
        estimator.set_modality(Modality::Proprioception);

        let n_ticks = stream.ticks.len();
        let settle_ticks = (trial.settle_s / self.config.estimator.dt_s).round() as usize;
        let mut steps = Vec::with_capacity(if options.record { n_ticks } else { 0 });
        let mut settle_error_rad = f64::NAN;
        let (mut tactile_onsets, mut visual_onsets) = (0u32, 0u32);
        let mut x_true = x_true0;
        let mut drift_cm = 0.0;
        let mut sensations = Sensations::proprioceptive(&x_true);
        for (k, tick) in stream.ticks.iter().enumerate() {
            if k == settle_ticks {
                settle_error_rad = max_abs_diff(estimator.state().belief(), &x_true);
                estimator.set_modality(c.modality);
            }
            for e in &tick.truth.touch_events {
                if e.edge == Edge::Onset {
                    match e.sense {
                        Sense::Tactile => tactile_onsets += 1,
                        Sense::Visual => visual_onsets += 1,
                    }
                }
            }
            x_true.clone_from(&tick.truth.estimated_joints_rad);
            sensations.clone_from(&tick.sensations);
            sensations.seen_touch = seen[k];
            if k == 0 {
                // Start the error units at their equilibrium for the first sensation (the
                // fast-error-unit limit): from zero error units the paper's values need
                // 5.2 s, not 5 s, to bring a 0.2 rad error below 0.01 rad (SPEC.md §5.1).
                estimator.equilibrate_error_units(&sensations)?;
            }
            let state = estimator.step(&sensations)?;
            drift_cm = drift_of(state.belief(), &x_true)?;
            if let Some(log) = log.as_deref_mut() {
                log_step(log, world, tick, &sensations, &fake, state)?;
            }
            if options.record {
                steps.push(StepRecord {
                    time_s: tick.time_s,
                    x_true_rad: x_true.clone(),
                    belief_rad: state.belief().to_vec(),
                    prior_rad: state.prior().to_vec(),
                    e_x: state.e_x().to_vec(),
                    e_p: state.e_p().to_vec(),
                    e_vt: state.e_vt().to_vec(),
                    g_v: *state.g_v(),
                    g_t: state.g_t(),
                    touch: sensations.touch,
                    seen_touch: sensations.seen_touch,
                    free_energy: state.free_energy(),
                    drift_cm,
                });
            }
        }
        if settle_ticks >= n_ticks {
            settle_error_rad = max_abs_diff(estimator.state().belief(), &x_true);
        }
        let belief = estimator.state().belief().to_vec();
        Ok(TrialOutcome {
            row: TrialRow {
                distance_cm: c.distance_cm,
                side: c.side,
                modality: c.modality,
                synchrony: c.synchrony,
                variant: c.variant,
                seed: c.seed,
                params: c.params,
                drift_cm,
                relative_drift: drift_cm / c.distance_cm,
                settle_error_rad,
                tactile_onsets,
                visual_onsets,
                duration_s: trial.duration_s,
            },
            steps,
            x_true_rad: x_true,
            belief_rad: belief,
            log: None,
        })
    }
}

/// The simulated world of one seed and synchrony over a whole trial, shared by every
/// distance, side, modality and reading of that seed ([`Lab::stream`]).
#[derive(Debug)]
pub struct Stream {
    seed: u64,
    synchrony: Synchrony,
    world: World,
    ticks: Vec<Tick>,
}

impl Stream {
    /// The seed of the simulated world.
    pub fn seed(&self) -> u64 {
        self.seed
    }
    /// The ticks, one per estimator step.
    pub fn ticks(&self) -> &[Tick] {
        &self.ticks
    }
    /// The world after the trial (its arm, camera, configuration).
    pub fn world(&self) -> &World {
        &self.world
    }
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn open_log(path: &Path, c: &Condition, config: &ExperimentConfig) -> Result<TrialLog, SimError> {
    let mut log = TrialLog::create(path)?;
    let mut entries = BTreeMap::new();
    entries.insert("distance_cm".to_owned(), c.distance_cm.to_string());
    entries.insert("side".to_owned(), serde_name(&c.side));
    entries.insert("modality".to_owned(), serde_name(&c.modality));
    entries.insert("synchrony".to_owned(), serde_name(&c.synchrony));
    entries.insert("variant".to_owned(), serde_name(&c.variant));
    entries.insert("seed".to_owned(), c.seed.to_string());
    for (name, value) in c.params.iter() {
        entries.insert(format!("estimator.{name}"), value.to_string());
    }
    entries.insert(
        "config".to_owned(),
        serde_json::to_string(config).unwrap_or_default(),
    );
    log.write_metadata("rhi.trial", entries)?;
    Ok(log)
}

fn log_step(
    log: &mut TrialLog,
    world: &World,
    tick: &Tick,
    sensations: &Sensations,
    fake: &FakeArm,
    state: &State,
) -> Result<(), SimError> {
    use log::messages as m;
    use log::topics as t;
    let time = tick.time_s;
    let truth = &tick.truth;
    let camera = world.camera();
    log.write(
        t::JOINTS_TRUE,
        time,
        &m::Joints {
            angles_rad: truth.estimated_joints_rad.clone(),
        },
    )?;
    log.write(
        t::JOINTS_MEASURED,
        time,
        &m::Joints {
            angles_rad: sensations.joints_rad.clone(),
        },
    )?;
    log.write(
        t::HAND_OWN_PX,
        time,
        &m::HandPixel::new(
            camera,
            &truth.end_effector_m.into(),
            truth.own_hand_observed_px,
        ),
    )?;
    log.write(
        t::HAND_FAKE_PX,
        time,
        &m::HandPixel::new(
            camera,
            fake.end_effector(),
            sensations.seen_touch.map(|o| camera.normalised_to_pixel(o)),
        ),
    )?;
    log.write(
        t::SKIN_PROXIMITY,
        time,
        &m::SkinProximity {
            proximity: truth.proximity.clone(),
            touch: sensations.touch,
        },
    )?;
    for e in &truth.touch_events {
        let kind = match (e.sense, e.edge) {
            (Sense::Visual, Edge::Onset) => m::TouchKind::VisualOnset,
            (Sense::Visual, Edge::Offset) => m::TouchKind::VisualEnd,
            (Sense::Tactile, Edge::Onset) => m::TouchKind::TactileOnset,
            (Sense::Tactile, Edge::Offset) => m::TouchKind::TactileEnd,
        };
        log.write(
            t::TOUCH_EVENTS,
            e.time_s,
            &m::TouchEvent {
                kind,
                time_s: e.time_s,
                stroke: None,
            },
        )?;
    }
    let ee = world
        .arm()
        .end_effector_x(state.belief())
        .ok()
        .map(|p| [p.x, p.y, p.z]);
    log.write(
        t::ESTIMATOR_BELIEF,
        time,
        &m::Belief {
            x_hat_rad: state.belief().to_vec(),
            end_effector_m: ee,
        },
    )?;
    log.write(
        t::ESTIMATOR_PRIOR,
        time,
        &m::Prior {
            mu_x_rad: state.prior().to_vec(),
        },
    )?;
    log.write(
        t::ESTIMATOR_ERRORS,
        time,
        &m::ErrorUnits {
            e_x: state.e_x().to_vec(),
            e_p: state.e_p().to_vec(),
            e_v: state.e_v().to_vec(),
            e_vt: state.e_vt().to_vec(),
        },
    )?;
    let g_v = *state.g_v();
    log.write(
        t::ESTIMATOR_G_V,
        time,
        &m::VisualPrediction {
            normalised: g_v,
            pixel_uv: camera.normalised_to_pixel(g_v),
        },
    )?;
    log.write(
        t::ESTIMATOR_G_T,
        time,
        &m::TouchLikelihood {
            g_t: state.g_t(),
            s_t: sensations.touch,
            synchrony_s: sensations.synchrony_s,
        },
    )?;
    log.write(
        t::ESTIMATOR_FREE_ENERGY,
        time,
        &m::FreeEnergy {
            f: state.free_energy(),
        },
    )?;
    Ok(())
}
