//! `rhi compare`: prediction-error fusion (the free-energy estimator) against hypothesis
//! selection (Bayesian causal inference) on the same simulated trials.

use super::common::{CliError, ConfigArgs, out_dir, spinner, trials_bar};
use rhi::experiment::{compare, summarise_compare, write_csv, write_json};
use rhi::report::{figures, tables};
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    config: ConfigArgs,
    /// Output folder for compare_trials.csv/json, compare_summary.csv/json and the
    /// compare figure (SVG and PNG).
    #[arg(long, default_value = "results/compare")]
    out: PathBuf,
    /// Trials per distance and synchrony (overrides `compare.seeds`).
    #[arg(long)]
    seeds: Option<u64>,
    /// Stimulation times of the read-outs, s, comma-separated (overrides
    /// `compare.stimulation_s`).
    #[arg(long, value_delimiter = ',', value_name = "S,S,...")]
    stimulation_s: Option<Vec<f64>>,
    /// Print the summary as JSON on stdout instead of the tables.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let mut config = args.config.load()?;
    if let Some(seeds) = args.seeds {
        config.compare.seeds = seeds;
    }
    if let Some(seed) = args.config.seed {
        config.compare.first_seed = seed;
    }
    if let Some(t) = args.stimulation_s {
        config.compare.stimulation_s = t;
    }
    config.validate()?;
    out_dir(&args.out)?;
    let bar = spinner("learning g_v in the simulated world");
    let lab = super::common::new_lab(config)?;
    bar.finish_and_clear();
    let c = lab.config().compare.clone();
    let worlds = c.synchrony.len() * c.seeds as usize;
    let bar = trials_bar(worlds, "compare (one world per seed and synchrony)");
    let rows = compare(&lab, &c, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let summaries = summarise_compare(&rows);
    write_csv(&rows, &args.out.join("compare_trials.csv"))?;
    write_json(&rows, &args.out.join("compare_trials.json"))?;
    write_csv(&summaries, &args.out.join("compare_summary.csv"))?;
    write_json(&summaries, &args.out.join("compare_summary.json"))?;
    let written = figures::compare_figure(&args.out.join("compare"), &c, &rows, &summaries)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&summaries).unwrap_or_default()
        );
    } else {
        print!("{}", tables::format_compare(&c, &summaries));
        println!(
            "\n{} rows ({} worlds × {} distances × {} accounts × {} times); wrote \
             compare_trials.csv/json, compare_summary.csv/json and {} to {}",
            rows.len(),
            worlds,
            c.distances_cm.len(),
            c.accounts().len(),
            c.stimulation_s.len(),
            written
                .iter()
                .filter_map(|p| p.file_name().map(|f| f.to_string_lossy().into_owned()))
                .collect::<Vec<_>>()
                .join(", "),
            args.out.display()
        );
    }
    Ok(())
}
