//! `rhi trial --reach`: a reaching trial (SPEC.md "Reaching").

use super::common::{CliError, new_lab, spinner};
use rhi::experiment::ExperimentConfig;
use rhi::experiment::{ReachGoal, ReachOptions};
use std::path::Path;

/// The goal and length given on the command line.
pub struct Goal<'a> {
    pub px: Option<&'a [f64]>,
    pub offset_cm: Option<&'a [f64]>,
    pub duration_s: f64,
    pub belief_from_encoders: bool,
}

pub fn run(
    config: ExperimentConfig,
    goal: &Goal<'_>,
    out: &Path,
    json: bool,
) -> Result<(), CliError> {
    let goal_arg = match (goal.px, goal.offset_cm) {
        (Some(&[u, v]), _) => Some(ReachGoal::Pixel([u, v])),
        (_, Some(&[x, y, z])) => Some(ReachGoal::WorldOffset([x / 100.0, y / 100.0, z / 100.0])),
        (None, None) => None,
        _ => {
            return Err(CliError::config(
                "--goal-px takes u,v and --goal-offset-cm takes x,y,z".to_owned(),
            ));
        }
    };
    let options = ReachOptions {
        seed: config.grid.first_seed,
        goal: goal_arg,
        duration_s: goal.duration_s,
        belief_from_encoders: goal.belief_from_encoders,
        record: true,
        ..ReachOptions::default()
    };
    let bar = spinner("learning g_v in the simulated world");
    let lab = new_lab(config)?;
    bar.set_message("reaching");
    let action = lab.config().action.clone();
    let outcome = lab.run_reaching(&options, &action, super::common::cancel())?;
    let world =
        lab.world(lab.stream_config(options.seed, rhi::sim::experimenter::Synchrony::Synchronous))?;
    let json_path = out.join("reach.json");
    rhi::experiment::write_json(std::slice::from_ref(&outcome), &json_path)?;
    let figures = rhi::report::action::reach_camera_figure(
        &out.join("reach_camera_view"),
        world.camera(),
        &outcome,
    )?;
    bar.finish_and_clear();
    if json {
        let summary = ReachOutcomeSummary::of(&outcome);
        println!(
            "{}",
            serde_json::to_string_pretty(&summary).unwrap_or_default()
        );
        return Ok(());
    }
    println!(
        "reaching: goal at ({:.1}, {:.1}) px, start {:.2} cm from it",
        outcome.goal_px[0], outcome.goal_px[1], outcome.start_distance_cm
    );
    println!(
        "true end-effector to the goal: {:.2} cm at the end, {:.2} cm at its closest; {}",
        outcome.final_distance_cm,
        outcome.min_distance_cm,
        match outcome.reached_at_s {
            Some(t) => format!("within {} cm at {t:.2} s", options.tolerance_cm),
            None => format!("never within {} cm", options.tolerance_cm),
        }
    );
    println!(
        "image error at the end {:.1} px; belief error {:.4} rad; largest |a| {:.4} rad/s",
        outcome.final_pixel_error_px, outcome.final_belief_error_rad, outcome.max_command_rad_s
    );
    println!("record: {}", json_path.display());
    for f in figures {
        println!("figure: {}", f.display());
    }
    Ok(())
}

/// The outcome without its record, for `--json`.
#[derive(serde::Serialize)]
struct ReachOutcomeSummary {
    goal_m: [f64; 3],
    goal_px: [f64; 2],
    start_distance_cm: f64,
    final_distance_cm: f64,
    min_distance_cm: f64,
    reached_at_s: Option<f64>,
    final_pixel_error_px: f64,
    final_belief_error_rad: f64,
    max_command_rad_s: f64,
}

impl ReachOutcomeSummary {
    fn of(o: &rhi::experiment::ReachOutcome) -> Self {
        Self {
            goal_m: o.goal_m,
            goal_px: o.goal_px,
            start_distance_cm: o.start_distance_cm,
            final_distance_cm: o.final_distance_cm,
            min_distance_cm: o.min_distance_cm,
            reached_at_s: o.reached_at_s,
            final_pixel_error_px: o.final_pixel_error_px,
            final_belief_error_rad: o.final_belief_error_rad,
            max_command_rad_s: o.max_command_rad_s,
        }
    }
}
