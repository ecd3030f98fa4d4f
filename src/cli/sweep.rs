//! `rhi sweep --config FILE.toml`: any grid of conditions.

use super::common::{CliError, ConfigArgs, out_dir, spinner, trials_bar};
use rhi::experiment::{ExperimentConfig, summarise, sweep, write_csv, write_json};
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
}

pub fn run(args: Args) -> Result<(), CliError> {
    let config = args.config.load()?;
    if args.print_config {
        print!("{}", to_toml(&config)?);
        return Ok(());
    }
    out_dir(&args.out)?;
    let bar = spinner("learning g_v in the simulated world");
    let lab = super::common::new_lab(config)?;
    bar.finish_and_clear();
    let conditions = lab.config().grid.conditions();
    let bar = trials_bar(conditions.len(), "sweep");
    let rows = sweep(&lab, &conditions, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let summaries = summarise(&rows);
    write_csv(&rows, &args.out.join("trials.csv"))?;
    write_json(&rows, &args.out.join("trials.json"))?;
    write_csv(&summaries, &args.out.join("summary.csv"))?;
    write_json(&summaries, &args.out.join("summary.json"))?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&summaries).unwrap_or_default()
        );
    } else {
        print!("{}", tables::format_conditions(&summaries));
        println!(
            "\n{} trials; wrote trials.csv/json and summary.csv/json to {}",
            rows.len(),
            args.out.display()
        );
    }
    Ok(())
}

fn to_toml(config: &ExperimentConfig) -> Result<String, CliError> {
    let text = toml::to_string_pretty(config)
        .map_err(|e| CliError::run(format!("cannot print the configuration: {e}")))?;
    // TOML has no null: an unset `world.urdf` (the project's own UR5) would vanish from the
    // listing, so it is shown as a comment that a user can uncomment.
    if config.world.urdf.is_some() {
        return Ok(text);
    }
    Ok(text.replacen(
        "[world]\n",
        "[world]\n# urdf = \"path/to/robot.urdf\"  # default: unset, the project's own UR5 (assets/ur5.urdf)\n",
        1,
    ))
}
