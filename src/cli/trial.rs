//! `rhi trial`: one trial, with its MCAP log.

use super::common::{CliError, ConfigArgs, out_dir, readout_line, spinner};
use rhi::experiment::{Condition, KeepLive, Lab, TrialOptions};
use rhi::sim::experimenter::Synchrony;
use rhi::sim::fake_arm::Side;
use rhi::view::log::LiveOptions;
use rhi_core::fe::{Modality, VisuoTactile};
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    config: ConfigArgs,
    /// Distance between the real and the fake end-effector, cm.
    #[arg(long, default_value_t = 15.0, allow_negative_numbers = true)]
    distance_cm: f64,
    /// Side of the fake arm.
    #[arg(long, value_enum, default_value = "medial")]
    side: SideArg,
    /// Modality of the stimulation phase.
    #[arg(long, value_enum, default_value = "both")]
    modality: ModalityArg,
    /// Synchronous or asynchronous stroking.
    #[arg(long, value_enum, default_value = "sync")]
    synchrony: SynchronyArg,
    /// Visuo-tactile reading (default: the configuration's).
    #[arg(long, value_enum)]
    variant: Option<VariantArg>,
    /// Output folder; the log is `<out>/trial.mcap`.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Print the result row as JSON.
    #[arg(long)]
    json: bool,
    /// Active inference: the arm acts on its prediction errors from the stimulation's
    /// start (the `[action]` table's `enabled`; SPEC.md §1 "Action (active inference)").
    /// The trial runs in a live world; its log `<out>/trial.mcap` also holds the action's
    /// topics (`/action/command`, `/action/torques`, `/action/end_effector`).
    #[arg(long)]
    action: bool,
    /// With `--action`: the arm is clamped and the force toward the fake arm is measured.
    #[arg(long)]
    clamped: bool,
    /// Serve the trial live to Foxglove as it runs (the Foxglove WebSocket protocol on
    /// 127.0.0.1, the same channels as the log, paced at trial time; Ctrl-C stops it).
    /// Open it in Foxglove with "Open connection", ws://127.0.0.1:PORT.
    #[arg(long)]
    live: bool,
    /// With `--live`: the TCP port on 127.0.0.1.
    #[arg(
        long,
        default_value_t = 8765,
        requires = "live",
        allow_negative_numbers = true
    )]
    port: u16,
    /// With `--live`: trial seconds per wall-clock second (1 = real time).
    #[arg(
        long,
        default_value_t = 1.0,
        requires = "live",
        allow_negative_numbers = true
    )]
    speed: f64,
    /// With `--live`: the trial does not start until the first client has connected (the
    /// world is simulated before; the log is opened only then). Ctrl-C while waiting exits
    /// with 130 and writes no log.
    #[arg(long, requires = "live")]
    wait_for_client: bool,
    /// With `--live`: after the trial, keep serving the live view until Ctrl-C (which then
    /// exits with 0). The log is finished and in place before the hold begins.
    #[arg(long, requires = "live")]
    hold: bool,
    /// Rate of the rendered head camera (`/camera/image`) and of `/scene` in the log, Hz
    /// of trial time; 0 for none.
    #[arg(long, default_value_t = rhi::experiment::DEFAULT_IMAGE_RATE_HZ, allow_negative_numbers = true)]
    image_rate_hz: f64,
    /// Also write a video of the trial to FILE.gif: the head camera's rendered view with
    /// the estimated arm overlaid, beside the time course of the belief, the errors and
    /// the drift. Only .gif is supported.
    #[arg(long, value_name = "FILE.gif")]
    video: Option<PathBuf>,
    /// Frames of the video per second of trial time (it plays in real time), in (0, 50].
    #[arg(
        long,
        default_value_t = 10.0,
        requires = "video",
        allow_negative_numbers = true
    )]
    video_fps: f64,
    /// Size of the video's camera view relative to the camera's image.
    #[arg(
        long,
        default_value_t = 0.5,
        requires = "video",
        allow_negative_numbers = true
    )]
    video_scale: f64,
    /// Also write the video's last frame to FILE.png.
    #[arg(long, value_name = "FILE.png", requires = "video")]
    video_still: Option<PathBuf>,
    /// Reaching (SPEC.md "Reaching"): no fake arm, no stroking, the own hand visible, the
    /// belief `trial.initial_error_rad` off; a goal attracts the belief and the action
    /// follows it. The goal: `--goal-px`, `--goal-offset-cm`, the `[action]` table's
    /// `goal_px` / `goal_joint_rad`, else 10 cm toward the default fake arm's side. Writes
    /// `<out>/reach.json` (the outcome and its per-step record).
    #[arg(long, conflicts_with_all = ["action", "clamped", "video"])]
    reach: bool,
    /// With `--reach`: the goal in the camera image, pixels `u,v` (or `u v`).
    #[arg(long, value_delimiter = ',', num_args = 1..=2, requires = "reach", allow_negative_numbers = true)]
    goal_px: Option<Vec<f64>>,
    /// With `--reach`: the goal as an offset from the initial end-effector in the world,
    /// cm `x,y,z` (or `x y z`; projected into the image).
    #[arg(
        long,
        value_delimiter = ',',
        num_args = 1..=3,
        allow_negative_numbers = true,
        requires = "reach",
        conflicts_with = "goal_px"
    )]
    goal_offset_cm: Option<Vec<f64>>,
    /// With `--reach`: the trial's length, s.
    #[arg(
        long,
        default_value_t = 5.0,
        requires = "reach",
        allow_negative_numbers = true
    )]
    reach_duration_s: f64,
    /// With `--reach`: start the belief at the first encoder reading instead of
    /// `trial.initial_error_rad` off (Oliver et al.'s start). A study file's `[action]`
    /// table sets the rest (`sigma_p`, `saturation`, `[action.second_order]`).
    #[arg(long, requires = "reach")]
    belief_from_encoders: bool,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum SideArg {
    Medial,
    Lateral,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ModalityArg {
    Proprioception,
    Visuotactile,
    Both,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum SynchronyArg {
    Sync,
    Async,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum VariantArg {
    Likelihood,
    GatedFusion,
}

/// `rhi trial`: three kinds of trial behind one command, each its own code path below: a
/// reaching trial (`--reach`, `super::reach`), a closed-loop trial (`--action`,
/// [`run_closed_loop`]) and the replayed trial ([`run_replayed`]).
pub fn run(args: Args) -> Result<(), CliError> {
    let (config, live) = config_of(&args)?;
    out_dir(&args.out)?;
    if args.reach {
        return super::reach::run(
            config,
            &super::reach::Goal {
                px: args.goal_px.as_deref(),
                offset_cm: args.goal_offset_cm.as_deref(),
                duration_s: args.reach_duration_s,
                belief_from_encoders: args.belief_from_encoders,
            },
            &args.out,
            args.json,
        );
    }
    let condition = condition_of(&args, &config)?;
    let bar = spinner("learning g_v in the simulated world");
    let lab = super::common::new_lab(config)?;
    bar.set_message(format!("trial: {}", condition));
    if lab.config().action.enabled {
        run_closed_loop(&args, &lab, &condition, &bar)
    } else {
        run_replayed(&args, &lab, &condition, live, &bar)
    }
}

/// The configuration with the trial's flags over it and the live view's options, the
/// flags' combinations checked before anything runs.
fn config_of(
    args: &Args,
) -> Result<(rhi::experiment::ExperimentConfig, Option<LiveOptions>), CliError> {
    let mut config = args.config.load()?;
    if args.action {
        config.action.enabled = true;
    }
    if args.live && config.action.enabled {
        return Err(CliError::config(
            "--live serves replayed trials only; a trial with --action is not served live (its log <out>/trial.mcap is written)".to_owned(),
        ));
    }
    let live = if args.live {
        let live = LiveOptions {
            port: free_port(args.port)?,
            speed: args.speed,
            wait_for_client: args.wait_for_client,
        };
        live.validate()
            .map_err(|e| CliError::config(format!("--speed: {e}")))?;
        Some(live)
    } else {
        None
    };
    if args.clamped {
        if !config.action.enabled {
            return Err(CliError::config("--clamped needs --action".to_owned()));
        }
        config.action.clamped = true;
    }
    if let Some(video) = &args.video {
        if config.action.enabled {
            return Err(CliError::config(
                "--video needs a replayed trial: it cannot be combined with --action".to_owned(),
            ));
        }
        // Before the trial runs: a wrong extension fails at once.
        // Bad usage: exit 2, as every refused flag.
        rhi::report::video::check_video_path(video)
            .map_err(|e| CliError::config(format!("--video: {e}")))?;
    }
    Ok((config, live))
}

/// The trial's condition, from the flags (the reading defaults to the configuration's).
fn condition_of(
    args: &Args,
    config: &rhi::experiment::ExperimentConfig,
) -> Result<Condition, CliError> {
    let condition = Condition {
        distance_cm: args.distance_cm,
        side: match args.side {
            SideArg::Medial => Side::Medial,
            SideArg::Lateral => Side::Lateral,
        },
        modality: match args.modality {
            ModalityArg::Proprioception => Modality::Proprioception,
            ModalityArg::Visuotactile => Modality::VisuoTactile,
            ModalityArg::Both => Modality::Both,
        },
        synchrony: match args.synchrony {
            SynchronyArg::Sync => Synchrony::Synchronous,
            SynchronyArg::Async => Synchrony::Asynchronous,
        },
        variant: match args.variant {
            Some(VariantArg::Likelihood) => VisuoTactile::Likelihood,
            Some(VariantArg::GatedFusion) => VisuoTactile::GatedFusion,
            None => config.estimator.visuo_tactile,
        },
        seed: config.grid.first_seed,
        params: Default::default(),
    };
    // The one check every entry point shares (study files, Python, this flag).
    condition
        .validate()
        .map_err(|e| CliError::config(format!("--distance-cm: {e}")))?;
    Ok(condition)
}

/// The closed-loop trial (`--action`): a live world, its log with the action's topics.
fn run_closed_loop(
    args: &Args,
    lab: &Lab,
    condition: &Condition,
    bar: &indicatif::ProgressBar,
) -> Result<(), CliError> {
    let action = lab.config().action.clone();
    let log = args.out.join("trial.mcap");
    let options = TrialOptions {
        mcap: Some(log.clone()),
        image_rate_hz: Some(args.image_rate_hz),
        cancel: super::common::cancel().clone(),
        ..TrialOptions::default()
    };
    let outcome = match lab.run_closed_loop(condition, &action, &options) {
        Err(rhi::experiment::ExperimentError::Cancelled) => {
            bar.finish_and_clear();
            return Err(CliError {
                message: format!(
                    "interrupted; the log {} is closed and holds the steps up to the interrupt",
                    log.display()
                ),
                code: super::EXIT_INTERRUPTED,
            });
        }
        other => other?,
    };
    let row = outcome.row;
    bar.finish_and_clear();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&row).unwrap_or_default());
    } else {
        println!(
            "trial: {} (action on{})",
            condition,
            if row.clamped { ", clamped" } else { "" }
        );
        println!("{}", readout_line(lab.config()));
        println!(
            "drift toward the fake arm: {:.3} cm (relative {:.4}); belief error after settling {:.4} rad",
            row.row.drift_cm, row.row.relative_drift, row.row.settle_error_rad
        );
        println!(
            "true end-effector displacement toward the fake arm: {:.3} cm (peak {:.3} cm); largest |a| {:.5} rad/s",
            row.true_displacement_cm, row.peak_true_displacement_cm, row.max_command_rad_s
        );
        if row.clamped {
            println!(
                "clamped: mean end-effector force toward the fake arm {:.3} N",
                row.force_toward_fake_n
            );
        }
        println!("log: {}", log.display());
    }
    Ok(())
}

/// The replayed trial: the stream of its seed and synchrony, its log (served live with
/// `--live`) and, with `--video`, its video.
fn run_replayed(
    args: &Args,
    lab: &Lab,
    condition: &Condition,
    live: Option<LiveOptions>,
    bar: &indicatif::ProgressBar,
) -> Result<(), CliError> {
    let options = TrialOptions {
        // The video draws every step.
        record: args.video.is_some(),
        mcap: Some(args.out.join("trial.mcap")),
        cancel: super::common::cancel().clone(),
        live: live.clone(),
        image_rate_hz: Some(args.image_rate_hz),
        keep_live: args.hold.then(KeepLive::new),
    };
    if let Some(live) = &live {
        // On stderr, and without the progress bar (which prints nothing without a
        // terminal): the address is there also when the output is piped.
        let line = live_address_line(live);
        bar.suspend(|| eprintln!("{line}"));
    }
    let started = std::time::SystemTime::now();
    let outcome = match lab.run_trial(condition, &options) {
        Err(rhi::experiment::ExperimentError::Cancelled) => {
            bar.finish_and_clear();
            let log = args.out.join("trial.mcap");
            // The world is simulated, and a live view waits for its client, before the log
            // is opened: a log from before this run is not this trial's.
            let written = std::fs::metadata(&log)
                .and_then(|m| m.modified())
                .is_ok_and(|t| t >= started);
            let message = if written {
                format!(
                    "interrupted; the log {} is closed and holds the steps up to the interrupt",
                    log.display()
                )
            } else if args.wait_for_client {
                "interrupted before the trial started (while simulating the world or waiting for a live client); no log was written".to_owned()
            } else {
                "interrupted while simulating the world; no log was written".to_owned()
            };
            return Err(CliError {
                message,
                code: super::EXIT_INTERRUPTED,
            });
        }
        other => other?,
    };
    bar.finish_and_clear();
    let video = match &args.video {
        Some(path) => Some(write_video(args, path, lab, condition, &outcome)?),
        None => None,
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&outcome.row).unwrap_or_default()
        );
    } else {
        println!("trial: {}", condition);
        println!("{}", readout_line(lab.config()));
        println!(
            "drift toward the fake arm: {:.3} cm (relative {:.4}); belief error after settling {:.4} rad",
            outcome.row.drift_cm, outcome.row.relative_drift, outcome.row.settle_error_rad
        );
        if !outcome.row.visual_drift_cm.is_nan() {
            println!(
                "visual drift of the rubber hand's estimate toward the real arm: {:.3} cm",
                outcome.row.visual_drift_cm
            );
        }
        if let Some(path) = &outcome.log {
            println!("log: {}", path.display());
        }
        if let Some(v) = &video {
            println!(
                "video: {} ({} frames, {} × {} px)",
                v.path.display(),
                v.frames,
                v.width,
                v.height
            );
        }
    }
    if let Some(server) = options.keep_live.as_ref().and_then(KeepLive::take) {
        hold(server, outcome.log.as_deref());
    }
    Ok(())
}

/// The line that tells where the live view is served (stderr, always).
fn live_address_line(live: &LiveOptions) -> String {
    let wait = if live.wait_for_client {
        "; the trial starts when the first client connects"
    } else {
        ""
    };
    format!(
        "live view: ws://127.0.0.1:{} at {}× real time (after the world is simulated{wait}); Ctrl-C stops",
        live.port, live.speed
    )
}

/// `--hold`: serves the finished trial's live view until Ctrl-C (or SIGTERM), then stops
/// it. Ending the hold is the normal end of the command: it exits with 0.
fn hold(server: rhi::view::log::LiveServer, log: Option<&std::path::Path>) {
    let log = log.map_or_else(String::new, |p| {
        format!("; the log {} is complete", p.display())
    });
    eprintln!(
        "holding the live view at ws://127.0.0.1:{}{log}; Ctrl-C stops",
        server.port()
    );
    let cancel = super::common::cancel();
    while !cancel.is_cancelled() {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    server.stop();
    eprintln!("live view stopped");
}

/// Encodes the video of a recorded trial, with a progress bar over its frames.
fn write_video(
    args: &Args,
    path: &std::path::Path,
    lab: &rhi::experiment::Lab,
    condition: &Condition,
    outcome: &rhi::experiment::TrialOutcome,
) -> Result<rhi::report::video::VideoSummary, CliError> {
    let options = rhi::report::video::VideoOptions {
        fps: args.video_fps,
        scale: args.video_scale,
        still: args.video_still.clone(),
    };
    let bar = indicatif::ProgressBar::new(0);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{msg} [{bar:40}] {pos}/{len} frames ({per_sec}, eta {eta})",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(format!("video {}", path.display()));
    let mut progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let summary = rhi::report::video::trial_video(
        path,
        lab,
        condition,
        outcome,
        &options,
        super::common::cancel(),
        &mut progress,
    );
    bar.finish_and_clear();
    Ok(summary?)
}

/// The live view's port: `port`, or for 0 a free port picked now (the system's choice for
/// a listener bound and closed here), so that the printed address is the one served. The
/// server binds it after the world is simulated; another program taking the port in
/// between makes the bind fail with a message naming it.
fn free_port(port: u16) -> Result<u16, CliError> {
    if port != 0 {
        return Ok(port);
    }
    std::net::TcpListener::bind(("127.0.0.1", 0))
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(|e| {
            CliError::run(format!(
                "--port 0: cannot find a free port on 127.0.0.1: {e}"
            ))
        })
}
