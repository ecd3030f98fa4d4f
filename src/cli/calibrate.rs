//! `rhi calibrate`: fit the visuo-tactile likelihood to the human drift of Table I.

use super::common::{
    CliError, ConfigArgs, input_error, readout_line, result_dir, spinner, trials_bar,
};
use rhi::core::fe::{Param, VisuoTactile};
use rhi::experiment::bootstrap::{BootstrapOptions, HumanData, bootstrap, read_participants};
use rhi::experiment::calibrate::{
    CalibrationOptions, CalibrationPoint, CalibrationWorlds, calibrate_with, chi2, evaluate,
};
use rhi::experiment::profile::{ProfileOptions, profile};
use rhi::experiment::{ExperimentConfig, HumanDrift, human, table1};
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
    #[arg(long, allow_negative_numbers = true)]
    seeds: Option<u64>,
    /// Nelder–Mead iterations at most.
    #[arg(long, allow_negative_numbers = true)]
    max_iterations: Option<u64>,
    /// A Table-I-shaped CSV of human drift (default: the paper's Table I).
    #[arg(long, value_name = "FILE.csv")]
    human: Option<PathBuf>,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
    /// After the fit, profile the χ² of each parameter of `--profile-param` (the other
    /// fitted parameters re-optimised at every value): prints the Δχ² = 1 and 4 intervals
    /// and the drift they predict at 5 and 10 cm, and writes the profiles and a figure
    /// into `--out`.
    #[arg(long)]
    profile: bool,
    /// Parameters to profile (repeatable; default a1, b1, b2, sigma_p, sigma_vt, lambda).
    #[arg(long = "profile-param", value_parser = parse_param, value_name = "PARAM")]
    profile_params: Vec<Param>,
    /// Grid points per profiled parameter.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    profile_points: Option<usize>,
    /// After the fit, refit to N bootstrap resamples of the human data (per distance: n
    /// participants drawn from Table I's normal, or, with `--participants`, the
    /// participants resampled with replacement): prints percentile intervals of the
    /// fitted parameters and of the drift they predict at 5 and 10 cm, and writes every
    /// replicate into `--out`.
    #[arg(
        long,
        value_name = "N",
        conflicts_with = "profile",
        allow_negative_numbers = true
    )]
    bootstrap: Option<usize>,
    /// Seed of the bootstrap's resampling.
    #[arg(
        long,
        value_name = "SEED",
        default_value_t = 0,
        allow_negative_numbers = true
    )]
    bootstrap_seed: u64,
    /// A per-participant CSV of human drift (`distance_cm,drift_mm`, other columns
    /// ignored): fitted through its per-distance mean, SD and n, and resampled by
    /// participant under `--bootstrap`.
    #[arg(long, value_name = "FILE.csv", conflicts_with = "human")]
    participants: Option<PathBuf>,
    /// Output folder of `--profile` (default results/profile) and `--bootstrap` (default
    /// results/bootstrap).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Do not fit: print the χ² against the human table of the estimator as configured
    /// (the preset, default `calibrated-cycle-mean`, and the file), under the read-out, with the same
    /// seeds and table as a fit.
    #[arg(long, conflicts_with_all = ["profile", "bootstrap", "fit"])]
    evaluate: bool,
    /// Do not fit: print the χ² against the human table of the estimator as configured
    /// (both readings, each its preset's fit) at each trial length of `--lengths` (default
    /// 11 … 13 s in steps of 0.25 s: one stroke cycle around 12 s), the read-out as
    /// configured, and how far each lies above the best (Δχ²). A phase-robust fit stays
    /// within Δχ² ≤ 2.
    #[arg(long, conflicts_with_all = ["profile", "bootstrap", "fit", "evaluate"])]
    phase: bool,
    /// Trial lengths of `--phase`, s, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "S,S,...",
        requires = "phase",
        allow_negative_numbers = true
    )]
    lengths: Option<Vec<f64>>,
    /// The visuo-tactile reading to fit or evaluate (`estimator.visuo_tactile`), with the
    /// preset's values for that reading where the preset was fitted for both.
    #[arg(long, value_enum)]
    reading: Option<ReadingArg>,
}

/// `--reading`'s values.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum ReadingArg {
    Likelihood,
    GatedFusion,
}

impl From<ReadingArg> for VisuoTactile {
    fn from(r: ReadingArg) -> Self {
        match r {
            ReadingArg::Likelihood => Self::Likelihood,
            ReadingArg::GatedFusion => Self::GatedFusion,
        }
    }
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
    let mut config = args
        .config
        .load_with_default(if args.evaluate || args.phase {
            rhi::experiment::presets::DEFAULT_PRESET
        } else {
            "paper"
        })?;
    if let Some(reading) = args.reading {
        config.estimator = config.estimator_for(reading.into());
    }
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
    let data = match (&args.human, &args.participants) {
        (Some(path), _) => HumanData::Table(human::read_table(path).map_err(input_error)?),
        (None, Some(path)) => {
            HumanData::Participants(read_participants(path).map_err(input_error)?)
        }
        (None, None) => HumanData::Table(table1()),
    };
    if let Some(n) = args.bootstrap {
        return run_bootstrap(&args, config, options, &data, n);
    }
    let human = data.table()?;
    if args.evaluate {
        return run_evaluate(&args, config, &options, &human);
    }
    if args.phase {
        return run_phase(&args, config, &options, &human);
    }
    if args.profile {
        return run_profile(&args, config, options, &human);
    }
    let bar = spinner("learning g_v in the simulated world");
    let lab = super::common::new_lab(config)?;
    bar.set_message("calibrating (each step is a sweep over distances × seeds)");
    let result = calibrate_with(&lab, &human, &options, super::common::cancel())?;
    bar.finish_and_clear();
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&with_readout(&result, lab.config())).unwrap_or_default()
        );
        return Ok(());
    }
    println!(
        "Calibration of the visuo-tactile likelihood to the human drift ({} seeds per distance, {} loss evaluations)\n{}\n",
        options.seeds,
        result.evaluations,
        readout_line(lab.config())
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
    print_points(&result.points);
    Ok(())
}

/// The robot against the humans per distance.
fn print_points(points: &[CalibrationPoint]) {
    print!("{}", rhi::report::tables::format_calibration_points(points));
}

/// `--evaluate`: the χ² of the configured estimator, without a fit.
fn run_evaluate(
    args: &Args,
    config: ExperimentConfig,
    options: &CalibrationOptions,
    human: &[HumanDrift],
) -> Result<(), CliError> {
    let bar = spinner("learning g_v in the simulated world");
    let lab = super::common::new_lab(config)?;
    bar.set_message("simulating the calibration's worlds");
    let worlds = CalibrationWorlds::new_with(
        &lab,
        options.seeds,
        options.first_seed,
        super::common::cancel(),
    )?;
    bar.set_message("running the trials");
    let estimator = lab.config().estimator.clone();
    let points = evaluate(&lab, &worlds, &estimator, human)?;
    bar.finish_and_clear();
    let c2 = chi2(&points);
    if args.json {
        let value = serde_json::json!({
            "preset": lab.config().preset,
            "visuo_tactile": estimator.visuo_tactile,
            "b1": estimator.b1,
            "a1": estimator.a1,
            "chi2": c2,
            "points": points,
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&with_readout(&value, lab.config())).unwrap_or_default()
        );
        return Ok(());
    }
    println!(
        "χ² against the human drift of preset `{}` ({:?}: b1 = {:.6}, a1 = {:.6}), not fitted ({} seeds per distance)\n{}\n",
        lab.config().preset,
        estimator.visuo_tactile,
        estimator.b1,
        estimator.a1,
        options.seeds,
        readout_line(lab.config())
    );
    println!(
        "χ² = Σ ((robot − human) / human SEM)² = {c2:.4} over {} distances\n",
        points.len()
    );
    print_points(&points);
    Ok(())
}

/// `value` as JSON with a `readout` key naming the configuration's read-out.
fn with_readout<T: serde::Serialize>(value: &T, config: &ExperimentConfig) -> serde_json::Value {
    let mut v = serde_json::to_value(value).unwrap_or_default();
    let readout = serde_json::Value::from(config.trial.readout.name());
    match v.as_object_mut() {
        Some(o) => {
            o.insert("readout".to_owned(), readout);
            v
        }
        None => serde_json::json!({ "readout": readout, "result": v }),
    }
}

/// `rhi calibrate --profile`.
fn run_profile(
    args: &Args,
    config: ExperimentConfig,
    calibration: CalibrationOptions,
    human: &[HumanDrift],
) -> Result<(), CliError> {
    let mut options = ProfileOptions {
        calibration,
        ..ProfileOptions::default()
    };
    if !args.profile_params.is_empty() {
        options.params = args.profile_params.clone();
    }
    if let Some(n) = args.profile_points {
        options.points = n;
    }
    options.validate()?;
    // The result folder's configuration: the study's and the profile's options.
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results/profile"));
    let mut dir = result_dir(
        &out,
        "rhi calibrate --profile",
        &(&config, &options),
        0,
        false,
    )?;
    let bar = spinner("learning g_v in the simulated world");
    let lab = super::common::new_lab(config)?;
    bar.finish_and_clear();
    let bar = trials_bar(options.params.len() * options.points, "profile points");
    let started = std::time::Instant::now();
    let result = profile(
        &lab,
        human,
        &options,
        &|| bar.inc(1),
        super::common::cancel(),
    )?;
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    dir.write_table("profile_points", &result.points)?;
    dir.write_table("profile_intervals", &result.intervals)?;
    dir.write_json("profile_fit.json", std::slice::from_ref(&result.fit))?;
    let staging = dir.staging()?;
    rhi::report::figures::profile_figure(&staging.join("profile"), &result)?;
    dir.commit_staged()?;
    dir.finish()?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&with_readout(&result.intervals, lab.config()))
                .unwrap_or_default()
        );
        return Ok(());
    }
    println!(
        "Profile likelihoods of the calibration ({} seeds per distance; fit: {}; χ² = {:.3}, smallest found {:.3})\n",
        options.calibration.seeds,
        result
            .fit
            .params
            .iter()
            .map(|(n, v)| format!("{n} = {v:.5}"))
            .collect::<Vec<_>>()
            .join(", "),
        result.fit.chi2,
        result.chi2_min
    );
    println!("{}\n", readout_line(lab.config()));
    print!(
        "{}",
        rhi::report::tables::format_profile_intervals(&result.intervals)
    );
    println!(
        "\n\"open\": Δχ² stays below the level to the grid's edge (×/÷ {} around the best value).\n{} grid points, {} loss evaluations in {:.1} s; wrote profile_points.csv/json, profile_intervals.csv/json, profile_fit.json and profile.svg/png to {}",
        options.span,
        result.points.len(),
        result.evaluations,
        seconds,
        out.display()
    );
    Ok(())
}

/// `rhi calibrate --bootstrap N`.
fn run_bootstrap(
    args: &Args,
    config: ExperimentConfig,
    calibration: CalibrationOptions,
    data: &HumanData,
    replicates: usize,
) -> Result<(), CliError> {
    let mut options = BootstrapOptions {
        replicates,
        seed: args.bootstrap_seed,
        calibration,
        ..BootstrapOptions::default()
    };
    if let Some(m) = args.max_iterations {
        options.max_iterations = m;
    }
    options.validate()?;
    data.table()?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results/bootstrap"));
    let mut dir = result_dir(
        &out,
        "rhi calibrate --bootstrap",
        &(&config, &options),
        0,
        false,
    )?;
    let bar = spinner("learning g_v in the simulated world");
    let lab = super::common::new_lab(config)?;
    bar.finish_and_clear();
    let bar = trials_bar(options.replicates, "bootstrap replicates");
    let started = std::time::Instant::now();
    let result = bootstrap(
        &lab,
        data,
        &options,
        &|| bar.inc(1),
        super::common::cancel(),
    )?;
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    dir.write_csv("bootstrap_replicates.csv", &result.rows())?;
    dir.write_json("bootstrap_replicates.json", &result.replicates)?;
    dir.write_table("bootstrap_intervals", &result.intervals)?;
    dir.write_json("bootstrap_fit.json", std::slice::from_ref(&result.fit))?;
    dir.finish()?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&result.intervals).unwrap_or_default()
        );
        return Ok(());
    }
    let source = match data {
        HumanData::Table(_) => "participants drawn from each distance's normal (mean, SD, n)",
        HumanData::Participants(_) => "participants resampled with replacement per distance",
    };
    println!(
        "Bootstrap of the calibration: {} replicates, {source}; {} seeds per distance; fit: {}; χ² = {:.3}\n",
        options.replicates,
        options.calibration.seeds,
        result
            .fit
            .params
            .iter()
            .map(|(n, v)| format!("{n} = {v:.5}"))
            .collect::<Vec<_>>()
            .join(", "),
        result.fit.chi2
    );
    print!(
        "{}",
        rhi::report::tables::format_bootstrap_intervals(&result.intervals)
    );
    println!(
        "\nCompare with `rhi calibrate --profile` (Δχ² ≤ 1 ≈ 68 %, ≤ 4 ≈ 95 %).\n{} loss evaluations in {:.1} s; wrote bootstrap_replicates.csv/json, bootstrap_intervals.csv/json and bootstrap_fit.json to {}",
        result.evaluations,
        seconds,
        out.display()
    );
    Ok(())
}

/// `--phase`: χ² against the trial's length.
fn run_phase(
    args: &Args,
    config: ExperimentConfig,
    options: &CalibrationOptions,
    human: &[HumanDrift],
) -> Result<(), CliError> {
    let lengths = args
        .lengths
        .clone()
        .unwrap_or_else(rhi::experiment::phase::default_lengths_s);
    let readings = match args.reading {
        Some(r) => vec![r.into()],
        None => vec![VisuoTactile::Likelihood, VisuoTactile::GatedFusion],
    };
    let bar = spinner("learning g_v in the simulated world");
    let lab = super::common::new_lab(config)?;
    bar.finish_and_clear();
    let bar = trials_bar(lengths.len(), "trial lengths");
    let rows = rhi::experiment::phase::chi2_by_length(
        &lab,
        human,
        &lengths,
        &readings,
        options,
        &|| bar.inc(1),
        super::common::cancel(),
    )?;
    bar.finish_and_clear();
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&rows).unwrap_or_default()
        );
        return Ok(());
    }
    println!(
        "χ² against the human drift by trial length, preset `{}` ({} seeds per distance, not fitted)\n{}\n",
        lab.config().preset,
        options.seeds,
        readout_line(lab.config())
    );
    print!("{:>10}", "length (s)");
    for r in &readings {
        print!(" | {:>22}", format!("{r:?} χ² (Δχ²)"));
    }
    println!();
    for &t in &lengths {
        print!("{t:>10.2}");
        for &r in &readings {
            if let Some(row) = rows.iter().find(|x| x.duration_s == t && x.reading == r) {
                print!(" | {:>13.2} ({:>6.2})", row.chi2, row.delta_chi2);
            }
        }
        println!();
    }
    for &r in &readings {
        let worst = rows
            .iter()
            .filter(|x| x.reading == r)
            .map(|x| x.delta_chi2)
            .fold(0.0f64, f64::max);
        println!(
            "{r:?}: largest Δχ² over the lengths {worst:.2}: {}",
            if worst <= 2.0 {
                "within Δχ² ≤ 2 of the best (the fit does not hang on an instant)"
            } else {
                "NOT within Δχ² ≤ 2 of the best: the fit holds at an instant of the stroke cycle"
            }
        );
    }
    Ok(())
}
