//! The MCAP log of a trial (rhi_view::log), written from the step record as the trial runs.

use crate::ExperimentError;
use crate::config::{Condition, ExperimentConfig};
use crate::record::TrialRecord;
use crate::serde_name;
use rhi_core::fe::Sensations;
use rhi_sim::fake_arm::FakeArm;
use rhi_sim::perception::{Edge, Sense};
use rhi_sim::world::{Tick, World};
use rhi_view::log::{LiveOptions, LogOptions, TrialLog, messages as m, topics as t, views};
use rhi_view::render::{RenderOptions, Renderer};
use rhi_view::scene::{BoardConfig, Scene, arm_primitives, real_arm_hidden};
use std::collections::BTreeMap;
use std::path::Path;

/// Default rate of `/camera/image` and `/scene`, Hz of trial time.
pub const DEFAULT_IMAGE_RATE_HZ: f64 = 10.0;

/// Segments around a cylinder or sphere in the logged images.
const IMAGE_SEGMENTS: usize = 8;

/// The log of a trial being written, with the head camera's renderer.
pub(crate) struct Logger {
    log: TrialLog,
    renderer: Option<Renderer>,
    hide_real_arm: bool,
    board: BoardConfig,
    image_period_s: f64,
    next_image_s: f64,
}

impl Logger {
    /// Writes one JSON message ([`TrialLog::write`]).
    ///
    /// # Errors
    /// Errors of the log.
    pub(crate) fn write<M: rhi_view::log::LogMessage>(
        &mut self,
        topic: rhi_view::log::Topic<M>,
        time_s: f64,
        message: &M,
    ) -> Result<(), ExperimentError> {
        Ok(self.log.write(topic, time_s, message)?)
    }

    /// Finishes the log ([`TrialLog::finish`]).
    pub(crate) fn finish(self) -> Result<std::path::PathBuf, ExperimentError> {
        Ok(self.log.finish()?)
    }
}

/// Creates the log of a trial of condition `c` and writes its metadata record `rhi.trial`
/// (the condition, the overridden parameters, the read-out and the whole configuration as
/// JSON), the URDF and the camera calibration. `image_rate_hz` (default
/// [`DEFAULT_IMAGE_RATE_HZ`], 0 for none) is the rate of `/camera/image` and `/scene`.
///
/// # Errors
/// Errors of the log; [`ExperimentError::Config`] for a negative or non-finite image rate.
pub(crate) fn open(
    path: &Path,
    c: &Condition,
    config: &ExperimentConfig,
    world: &World,
    live: Option<&LiveOptions>,
    image_rate_hz: Option<f64>,
) -> Result<Logger, ExperimentError> {
    let rate = image_rate_hz.unwrap_or(DEFAULT_IMAGE_RATE_HZ);
    if !(rate.is_finite() && rate >= 0.0) {
        return Err(ExperimentError::Config {
            key: "log.image_rate_hz".to_owned(),
            value: rate.to_string(),
            reason: "must be finite and ≥ 0 (0: no images)".to_owned(),
        });
    }
    let estimator = config.estimator_with(c.variant, &c.params)?;
    let renderer = if rate > 0.0 {
        // 8 segments around a cylinder or sphere instead of 20: the 117 skin cells'
        // spheres are most of the triangles, and at 640×480 the picture looks the same.
        Some(Renderer::new(
            world.camera(),
            RenderOptions {
                segments: IMAGE_SEGMENTS,
                ..RenderOptions::default()
            },
        )?)
    } else {
        None
    };
    let mut log = TrialLog::create_with(
        path,
        LogOptions {
            live: live.cloned(),
            ..LogOptions::default()
        },
    )?;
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
    // How the trial's drift is read (the whole protocol is in "config", trial section).
    entries.insert("readout".to_owned(), serde_name(&config.trial.readout));
    entries.insert(
        "config".to_owned(),
        serde_json::to_string(config).unwrap_or_default(),
    );
    log.write_metadata("rhi.trial", entries)?;
    // What Foxglove draws the scene with: once, at time 0.
    let urdf = match &config.world.urdf {
        Some(path) => std::fs::read_to_string(path).map_err(|e| ExperimentError::Io {
            path: path.clone(),
            source: e,
        })?,
        None => rhi_sim::robot::UR5_URDF.to_owned(),
    };
    log.write(
        t::ROBOT_DESCRIPTION,
        0.0,
        &views::RobotDescription {
            data: views::urdf_with_visuals(&urdf),
        },
    )?;
    log.write_foxglove(
        t::CAMERA_CALIBRATION,
        0.0,
        &views::camera_calibration(world.camera(), 0.0),
    )?;
    Ok(Logger {
        log,
        renderer,
        hide_real_arm: real_arm_hidden(&estimator, c.modality),
        board: BoardConfig::for_side(c.side),
        image_period_s: if rate > 0.0 {
            1.0 / rate
        } else {
            f64::INFINITY
        },
        next_image_s: 0.0,
    })
}

/// Writes the messages of the last step of `record` (which used `tick` of the stream and
/// the `sensations` built from it, with the fake arm `fake`).
///
/// # Errors
/// Errors of the log.
pub(crate) fn step(
    logger: &mut Logger,
    world: &World,
    tick: &Tick,
    sensations: &Sensations,
    fake: &FakeArm,
    record: &TrialRecord,
) -> Result<(), ExperimentError> {
    let log = &mut logger.log;
    let k = record.len().saturating_sub(1);
    let trace = record.trace();
    let row = |s: rhi_core::fe::TraceSeries<'_>| s.row(k).unwrap_or_default().to_vec();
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
    let belief = row(trace.belief());
    log.write(
        t::JOINTS_CHAIN,
        time,
        &m::Joints {
            angles_rad: truth.joints_rad.clone(),
        },
    )?;
    if let Some(w) = record.world().last() {
        log.write(
            t::TRIAL_DRIFT,
            time,
            &m::Drift {
                drift_cm: w.drift_cm,
                visual_drift_cm: (!w.visual_drift_cm.is_nan()).then_some(w.visual_drift_cm),
            },
        )?;
    }
    let arm = world.arm();
    log.write_foxglove(
        t::TF,
        time,
        &views::frame_transforms(
            arm,
            camera,
            &truth.joints_rad,
            &arm.q_from_x(&belief)?,
            time,
        )?,
    )?;
    if let Some(renderer) = logger.renderer.as_mut()
        && time + 1e-9 >= logger.next_image_s
    {
        // The first step, then one image period after the last image (to within 1 ns).
        logger.next_image_s = time + logger.image_period_s;
        let mut scene = Scene::of_tick(
            world,
            tick,
            Some(&belief),
            logger.hide_real_arm,
            &logger.board,
        )?;
        // The stream's world stands its own fake arm; the trial's is the condition's
        // (the real forearm translated: the same rotation, so the seen brush is moved by
        // the difference of the two forearms' origins).
        let present = fake.config().present;
        scene.fake_arm = if present {
            Some(arm_primitives(fake.arm(), fake.q())?)
        } else {
            None
        };
        let shift = fake.world_from_forearm().translation.vector
            - world.fake_arm().world_from_forearm().translation.vector;
        scene.seen_brush = scene
            .seen_brush
            .take()
            .filter(|_| present)
            .map(|mut parts| {
                for p in &mut parts {
                    p.pose = nalgebra::Translation3::from(shift) * p.pose;
                }
                parts
            });
        let seen = sensations.seen_touch.map(|_| *fake.end_effector());
        log.write_foxglove(t::SCENE, time, &views::scene_update(&scene, seen.as_ref()))?;
        let frame = renderer.render(&scene);
        log.write_foxglove(t::CAMERA_IMAGE, time, &views::raw_image(frame, time))?;
    }
    let ee = world
        .arm()
        .end_effector_x(&belief)
        .ok()
        .map(|p| [p.x, p.y, p.z]);
    log.write(
        t::ESTIMATOR_BELIEF,
        time,
        &m::Belief {
            x_hat_rad: belief,
            end_effector_m: ee,
        },
    )?;
    log.write(
        t::ESTIMATOR_PRIOR,
        time,
        &m::Prior {
            mu_x_rad: row(trace.prior()),
        },
    )?;
    log.write(
        t::ESTIMATOR_ERRORS,
        time,
        &m::ErrorUnits {
            e_x: row(trace.e_x()),
            e_p: row(trace.e_p()),
            e_v: row(trace.e_v()),
            e_vt: row(trace.e_vt()),
        },
    )?;
    let g_v = row(trace.g_v());
    let g_v = [
        g_v.first().copied().unwrap_or(f64::NAN),
        g_v.get(1).copied().unwrap_or(f64::NAN),
    ];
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
            g_t: trace.g_t().get(k).copied().unwrap_or(f64::NAN),
            s_t: sensations.touch,
            synchrony_s: sensations.synchrony_s,
        },
    )?;
    log.write(
        t::ESTIMATOR_FREE_ENERGY,
        time,
        &m::FreeEnergy {
            f: trace.free_energy().get(k).copied().unwrap_or(f64::NAN),
        },
    )?;
    Ok(())
}
