//! `rhi calibrate`: fit the visuo-tactile likelihood to the human drift of Table I.

use super::common::{CliError, ConfigArgs, spinner};
use rhi::experiment::calibrate::{CalibParam, CalibrationOptions, calibrate};
use rhi::experiment::{Lab, human, table1};
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    config: ConfigArgs,
    /// Parameters to fit (repeatable): b1, a1, b2. Default: b1 and a1.
    #[arg(long = "fit", value_enum)]
    fit: Vec<ParamArg>,
    /// Seeds per distance.
    #[arg(long)]
    seeds: Option<u64>,
    /// Nelder–Mead iterations at most.
    #[arg(long)]
    max_iterations: Option<u64>,
    /// A Table-I-shaped CSV of human drift (default: the paper's Table I).
    #[arg(long, value_name = "FILE.csv")]
    human: Option<PathBuf>,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum ParamArg {
    B1,
    A1,
    B2,
}

pub fn run(args: Args) -> Result<(), CliError> {
    // The calibration starts from the paper's values (SPEC.md §1: preset `calibrated` is
    // `paper` except the fitted parameters).
    let config = args.config.load_with_default("paper")?;
    let mut options = CalibrationOptions::default();
    if !args.fit.is_empty() {
        options.params = args
            .fit
            .iter()
            .map(|p| match p {
                ParamArg::B1 => CalibParam::B1,
                ParamArg::A1 => CalibParam::A1,
                ParamArg::B2 => CalibParam::B2,
            })
            .collect();
    }
    if let Some(s) = args.seeds {
        options.seeds = s;
    }
    if let Some(m) = args.max_iterations {
        options.max_iterations = m;
    }
    if let Some(seed) = args.config.seed {
        options.first_seed = seed;
    }
    let human = match &args.human {
        Some(path) => human::read_table(path)?,
        None => table1(),
    };
    let bar = spinner("learning g_v in the simulated world");
    let lab = Lab::new(config)?;
    bar.set_message("calibrating (each step is a sweep over distances × seeds)");
    let result = calibrate(&lab, &human, &options)?;
    bar.finish_and_clear();
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&result).unwrap_or_default()
        );
        return Ok(());
    }
    println!(
        "Calibration of the visuo-tactile likelihood to the human drift ({} seeds per distance, {} loss evaluations)\n",
        options.seeds, result.evaluations
    );
    println!("fitted parameters:");
    for (name, value) in &result.params {
        println!("  {name} = {value:.6}");
    }
    println!(
        "\nresidual χ² = Σ ((robot − human) / human SEM)² = {:.4} over {} distances\n",
        result.chi2,
        result.points.len()
    );
    println!("distance | human mean ± SEM (cm) | robot mean ± SD (cm) |      z");
    println!("{}", "-".repeat(66));
    for p in &result.points {
        println!(
            "{:8.0} | {:10.3} ± {:6.3}     | {:9.3} ± {:6.3}    | {:6.2}",
            p.distance_cm, p.human_mean_cm, p.human_sem_cm, p.robot_mean_cm, p.robot_sd_cm, p.z
        );
    }
    Ok(())
}
