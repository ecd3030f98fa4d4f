//! `rhi calibrate`: fit the visuo-tactile likelihood to the human drift of Table I.

use super::common::{CliError, ConfigArgs, spinner};
use rhi::core::fe::Param;
use rhi::experiment::calibrate::{CalibrationOptions, calibrate};
use rhi::experiment::{human, table1};
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    config: ConfigArgs,
    /// Parameters to fit (repeatable): any estimator parameter (a1, b1, a2, b2, lambda,
    /// sigma_x, sigma_p, sigma_v, sigma_vt). Default: b1 and a1.
    #[arg(long = "fit", value_parser = parse_param, value_name = "PARAM")]
    fit: Vec<Param>,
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

/// An estimator parameter by its name in rhi-core's registry.
fn parse_param(name: &str) -> Result<Param, String> {
    Param::from_name(name).ok_or_else(|| {
        format!(
            "`{name}` is not an estimator parameter; known: {}",
            Param::names()
        )
    })
}

pub fn run(args: Args) -> Result<(), CliError> {
    // The calibration starts from the paper's values (SPEC.md §1: preset `calibrated` is
    // `paper` except the fitted parameters).
    let config = args.config.load_with_default("paper")?;
    let mut options = CalibrationOptions::default();
    if !args.fit.is_empty() {
        options.params = args.fit.clone();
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
    let lab = super::common::new_lab(config)?;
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
