//! `rhi sweep --config FILE.toml`: any grid of conditions.

use super::common::{
    CliError, ConfigArgs, readout_line, result_dir, run_journaled_set, spinner, trials_bar,
};
use rhi::experiment::{ExperimentConfig, GridConditions, Summariser, summarise};
use rhi::report::tables;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    config: ConfigArgs,
    /// Output folder for trials.csv/json and summary.csv/json.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Print the full configuration (preset + file) as TOML and exit: every key a file may set.
    #[arg(long)]
    print_config: bool,
    /// Continue an interrupted sweep in `--out` (same configuration): keep the trials it
    /// finished, run only the missing ones.
    #[arg(long)]
    resume: bool,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let config = args.config.load()?;
    if args.print_config {
        print!("{}", with_unset_trial_keys(&config, to_toml(&config)?));
        return Ok(());
    }
    let grid = config.grid.clone();
    let conditions = GridConditions::new(&grid)?;
    let trials = conditions.len();
    let mut dir = result_dir(&args.out, "rhi sweep", &config, trials, args.resume)?;
    let bar = spinner("learning g_v in the simulated world");
    let lab = super::common::new_lab(config)?;
    bar.finish_and_clear();
    let bar = trials_bar(trials, "sweep");
    let mut figures = Vec::new();
    let summaries = if lab.config().action.enabled {
        // The closed loop (SPEC.md "Action (active inference)"): live worlds, no journal.
        if args.resume {
            return Err(CliError::config(
                "--resume: the closed-loop sweep (`[action] enabled = true`) keeps no journal; \
                 run it again without --resume"
                    .to_owned(),
            ));
        }
        let action = lab.config().action.clone();
        let action_rows = rhi::experiment::sweep_closed_loop(
            &lab,
            &grid.conditions(),
            &action,
            &|_, _| bar.inc(1),
            super::common::cancel(),
        )?;
        bar.finish_and_clear();
        let rows: Vec<_> = action_rows.iter().map(|r| r.row.clone()).collect();
        dir.write_table("trials", &action_rows)?;
        let staging = dir.staging()?;
        let points = rhi::report::action::action_points(&action_rows);
        rhi::report::action::action_distance_figure(&staging.join("action_distance"), &points)?;
        figures = dir.commit_staged()?;
        summarise(&rows)
    } else {
        // The rows are read back from the journal, twice (the summary's sums, then its
        // deviations), and never held.
        let rows = run_journaled_set(&lab, &mut dir, &conditions, trials, &bar)?;
        bar.finish_and_clear();
        let bar = spinner("writing trials.csv/json and summary.csv/json");
        let summary = std::cell::RefCell::new(Summariser::default());
        let csv = (0..trials).map(|i| {
            let row = rows.get(i)?;
            summary.borrow_mut().add(&row);
            Ok(row)
        });
        let json = (0..trials).map(|i| {
            let row = rows.get(i)?;
            summary.borrow_mut().deviation(&row);
            Ok(row)
        });
        dir.write_table_each("trials", csv, json)?;
        bar.finish_and_clear();
        summary.into_inner().finish()
    };
    dir.write_table("summary", &summaries)?;
    dir.finish()?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&summaries).unwrap_or_default()
        );
    } else {
        println!("{}\n", readout_line(lab.config()));
        print!("{}", tables::format_conditions(&summaries));
        println!(
            "\n{trials} trials; wrote trials.csv/json and summary.csv/json to {}",
            args.out.display()
        );
        for f in &figures {
            println!("figure: {}", f.display());
        }
    }
    Ok(())
}

fn to_toml(config: &ExperimentConfig) -> Result<String, CliError> {
    let text = toml::to_string_pretty(config)
        .map_err(|e| CliError::run(format!("cannot print the configuration: {e}")))?;
    // TOML has no null: an unset `world.urdf` (the project's own UR5) and an unset
    // `estimator.slow` (the paper's model) would vanish from the listing, so they are shown
    // as comments that a user can uncomment.
    let mut text = text;
    if config.estimator.slow.is_none() {
        let slow = rhi::core::fe::SlowLevel::default();
        text = text.replacen(
            "\n[world]\n",
            &format!(
                "# [estimator.slow]  # default: unset, the paper's model; the table switches on \
                 the slow level (SPEC.md §1)\n# kappa = {:?}\n# sigma_b = {:?}\n\n[world]\n",
                slow.kappa, slow.sigma_b
            ),
            1,
        );
    }
    if config.estimator.rubber_hand.is_none() {
        let rubber = rhi::core::fe::RubberHandConfig::default();
        text = text.replacen(
            "\n[world]\n",
            &format!(
                "# [estimator.rubber_hand]  # default: unset, the paper's model; the table \
                 switches on the rubber hand's estimate (SPEC.md §1)\n# sigma_r = {:?}\n\
                 # sigma_o = {:?}\n\n[world]\n",
                rubber.sigma_r, rubber.sigma_o
            ),
            1,
        );
    }
    if config.world.urdf.is_some() {
        return Ok(text);
    }
    Ok(text.replacen(
        "[world]\n",
        "[world]\n# urdf = \"path/to/robot.urdf\"  # default: unset, the project's own UR5 (assets/ur5.urdf)\n",
        1,
    ))
}

/// `text` (the TOML of `config`) with an unset `trial.cycle_window_s` (one stroke period)
/// shown as a comment under `[trial]`: TOML has no null, so it would vanish from the listing.
fn with_unset_trial_keys(config: &ExperimentConfig, text: String) -> String {
    if config.trial.cycle_window_s.is_some() {
        return text;
    }
    text.replacen(
        "[trial]\n",
        &format!(
            "[trial]\n# cycle_window_s = {:?}  # default: unset, one stroke period (world.experimenter.stroke.period_s), at most the stimulation; read-out cycle_mean only\n",
            config.world.experimenter.stroke.period_s
        ),
        1,
    )
}
