//! The MCAP log of a trial ([`rhi_view::log`]) as an observer of its steps: every topic of
//! every step as the trial runs, and the action's topics in a closed loop.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rhi_sim::perception::{Edge, Sense};
use rhi_sim::world::World;
use rhi_view::log::{LiveOptions, LogOptions, TrialLog, messages as m, topics as t, views};
use rhi_view::render::{RenderOptions, Renderer};
use rhi_view::scene::{BoardConfig, Scene, real_arm_hidden};

use super::observe::{Acted, Observer, Step};
use super::outcome::KeepLive;
use crate::ExperimentError;
use crate::config::{Condition, ExperimentConfig};
use crate::serde_name;

/// Default rate of `/camera/image` and `/scene`, Hz of trial time.
pub const DEFAULT_IMAGE_RATE_HZ: f64 = 10.0;

/// Segments around a cylinder or sphere in the logged images
/// ([`rhi_view::render::RenderOptions::segments`]).
pub const IMAGE_SEGMENTS: usize = 8;

/// The log of a trial being written, with the head camera's renderer.
pub(crate) struct Logger {
    log: TrialLog,
    renderer: Option<Renderer>,
    hide_real_arm: bool,
    board: BoardConfig,
    image_period_s: f64,
    next_image_s: f64,
    // The latest step's true end-effector (the action's path is logged after the step).
    end_effector_m: [f64; 3],
}

impl Logger {
    /// Creates the log of a trial of condition `c` in `world` (any world of the lab: its
    /// camera and arm) and writes its metadata record `rhi.trial` (the condition, the
    /// overridden parameters, the read-out and the whole configuration as JSON), the URDF
    /// and the camera calibration. `image_rate_hz` (default [`DEFAULT_IMAGE_RATE_HZ`], 0
    /// for none) is the rate of `/camera/image` and `/scene`.
    ///
    /// # Errors
    /// Errors of the log; [`ExperimentError::Config`] naming `log.image_rate_hz` for a
    /// negative or non-finite image rate.
    pub(crate) fn open(
        path: &Path,
        c: &Condition,
        config: &ExperimentConfig,
        world: &World,
        live: Option<&LiveOptions>,
        image_rate_hz: Option<f64>,
        cancel: &rhi_sim::cancel::Cancel,
    ) -> Result<Self, ExperimentError> {
        let rate = image_rate_hz.unwrap_or(DEFAULT_IMAGE_RATE_HZ);
        if !(rate.is_finite() && rate >= 0.0) {
            return Err(ExperimentError::config(
                "log.image_rate_hz",
                rate,
                "must be finite and ≥ 0 (0: no images)",
            ));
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
        // Ctrl-C ends a paced (live) write, or the wait for a first client, at once; the
        // trial polls the flag itself.
        let mut log = TrialLog::create_stoppable(
            path,
            LogOptions {
                live: live.cloned(),
                ..LogOptions::default()
            },
            cancel,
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
        Ok(Self {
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
            end_effector_m: [f64::NAN; 3],
        })
    }

    /// Finishes the log ([`TrialLog::finish`]); with `keep_live`, its live view (if any)
    /// is left there serving ([`TrialLog::finish_serving`]).
    pub(crate) fn finish(self, keep_live: Option<&KeepLive>) -> Result<PathBuf, ExperimentError> {
        let Some(keep) = keep_live else {
            return Ok(self.log.finish()?);
        };
        let (path, server) = self.log.finish_serving()?;
        if let Some(server) = server {
            keep.put(server);
        }
        Ok(path)
    }
}

/// Runs `trial` with the log `log` (if any) among its observers, and finishes the log
/// either way: on success the outcome gets the log's path (and `keep_live` the log's live
/// view, still serving); on an error the log is closed (readable, every step so far), its
/// live view stopped, and the trial's error is returned.
pub(crate) fn finished<T>(
    log: Option<Logger>,
    keep_live: Option<&KeepLive>,
    trial: impl FnOnce(Option<&mut Logger>) -> Result<T, ExperimentError>,
) -> Result<(T, Option<PathBuf>), ExperimentError> {
    let Some(mut log) = log else {
        return Ok((trial(None)?, None));
    };
    match trial(Some(&mut log)) {
        Ok(outcome) => Ok((outcome, Some(log.finish(keep_live)?))),
        Err(e) => {
            // Keep the error of the trial; the log is closed (and readable) either way.
            let _ = log.finish(None);
            Err(e)
        }
    }
}

impl Logger {
    /// The world's topics of a step: the joints, the hands, the skin, the touch events, the
    /// drift and the frames (true and estimated arm).
    fn write_world(&mut self, s: &Step<'_>, belief: &[f64]) -> Result<(), ExperimentError> {
        let log = &mut self.log;
        let time = s.tick.time_s;
        let truth = &s.tick.truth;
        let camera = s.world.camera();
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
                angles_rad: s.sensations.joints_rad.clone(),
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
                s.view.arm().end_effector(),
                s.sensations
                    .seen_touch
                    .map(|o| camera.normalised_to_pixel(o)),
            ),
        )?;
        log.write(
            t::SKIN_PROXIMITY,
            time,
            &m::SkinProximity {
                proximity: truth.proximity.clone(),
                touch: s.sensations.touch,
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
        log.write(
            t::JOINTS_CHAIN,
            time,
            &m::Joints {
                angles_rad: truth.joints_rad.clone(),
            },
        )?;
        log.write(
            t::TRIAL_DRIFT,
            time,
            &m::Drift {
                drift_cm: s.drift_cm,
                visual_drift_cm: (!s.visual_drift_cm.is_nan()).then_some(s.visual_drift_cm),
            },
        )?;
        let arm = s.world.arm();
        log.write_foxglove(
            t::TF,
            time,
            &views::frame_transforms(arm, camera, &truth.joints_rad, &arm.q_from_x(belief)?, time)?,
        )?;
        Ok(())
    }

    /// At the image rate: the scene and the head camera's rendered view.
    fn write_picture(&mut self, s: &Step<'_>, belief: &[f64]) -> Result<(), ExperimentError> {
        let time = s.tick.time_s;
        let log = &mut self.log;
        if let Some(renderer) = self.renderer.as_mut()
            && time + 1e-9 >= self.next_image_s
        {
            // The first step, then one image period after the last image (to within 1 ns).
            self.next_image_s = time + self.image_period_s;
            let scene = Scene::of_tick(
                s.world,
                s.tick,
                s.view,
                Some(belief),
                self.hide_real_arm,
                &self.board,
            )?;
            let seen = s
                .sensations
                .seen_touch
                .map(|_| *s.view.arm().end_effector());
            log.write_foxglove(t::SCENE, time, &views::scene_update(&scene, seen.as_ref()))?;
            let (width, height) = (renderer.width(), renderer.height());
            let rgb = renderer.render_rgb(&scene);
            let image = views::raw_image(width, height, rgb, time);
            log.write_foxglove(t::CAMERA_IMAGE, time, &image)?;
        }
        Ok(())
    }

    /// The estimator's topics of a step: belief, prior, error units, g_v, g_t, F.
    fn write_estimator(&mut self, s: &Step<'_>, belief: Vec<f64>) -> Result<(), ExperimentError> {
        let log = &mut self.log;
        let time = s.tick.time_s;
        let camera = s.world.camera();
        let state = s.state;
        let arm = s.world.arm();
        let ee = arm.end_effector_x(&belief).ok().map(|p| [p.x, p.y, p.z]);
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
                s_t: s.sensations.touch,
                synchrony_s: s.sensations.synchrony_s,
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
}

impl Observer for Logger {
    fn reads_every_step(&self) -> bool {
        true
    }

    fn step(&mut self, s: &Step<'_>) -> Result<(), ExperimentError> {
        self.end_effector_m = s.tick.truth.end_effector_m;
        let belief = s.state.belief().to_vec();
        // The order of the messages is the log's layout: the world, the picture, the estimator.
        self.write_world(s, &belief)?;
        self.write_picture(s, &belief)?;
        self.write_estimator(s, belief)
    }

    fn acted(&mut self, time_s: f64, acted: &Acted<'_>) -> Result<(), ExperimentError> {
        let path = |displacement: Option<f64>, force: Option<f64>| m::EndEffectorPath {
            position_m: self.end_effector_m,
            displacement_toward_fake_cm: displacement,
            force_toward_fake_n: force,
        };
        match acted {
            Acted::Held => self
                .log
                .write(t::ACTION_END_EFFECTOR, time_s, &path(None, None))?,
            Acted::Reference => {
                self.log
                    .write(t::ACTION_END_EFFECTOR, time_s, &path(Some(0.0), None))?;
            }
            Acted::Command {
                command,
                torques,
                displacement_cm,
                force_n,
            } => {
                self.log.write(
                    t::ACTION_COMMAND,
                    time_s,
                    &m::ActionCommand {
                        command_rad_s: command.to_vec(),
                    },
                )?;
                self.log.write(
                    t::ACTION_TORQUES,
                    time_s,
                    &m::JointTorques {
                        torques_nm: torques.to_vec(),
                    },
                )?;
                self.log.write(
                    t::ACTION_END_EFFECTOR,
                    time_s,
                    &path(Some(*displacement_cm), *force_n),
                )?;
            }
        }
        Ok(())
    }
}
