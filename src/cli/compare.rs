//! `rhi compare`: prediction-error fusion (the free-energy estimator) against hypothesis
//! selection (Bayesian causal inference) on the same simulated trials.

use super::common::{CliError, ConfigArgs, result_dir, spinner, trials_bar};
use rhi::experiment::Readout;
use rhi::experiment::region::{RegionOptions, region};
use rhi::experiment::{compare_with, human, summarise_compare};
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
    #[arg(long, allow_negative_numbers = true)]
    seeds: Option<u64>,
    /// Stimulation times of the read-outs, s, comma-separated (overrides
    /// `compare.stimulation_s`).
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "S,S,...",
        allow_negative_numbers = true
    )]
    stimulation_s: Option<Vec<f64>>,
    /// Print JSON on stdout instead of the tables: `{"summary": [...], "verdict": {...}}`
    /// (the summary's rows as in compare_summary.json; the verdict as in verdict.json,
    /// null under `--no-verdict`).
    #[arg(long)]
    json: bool,
    /// Read the verdict over the Δχ² ≤ 4 region of the calibration instead of at one
    /// point: the free-energy drift's shape (graded, all-or-none) at points of the region
    /// and the causal-inference observer's over ranges of its parameters (see
    /// `rhi_experiment::region`). Writes region_points.csv/json and
    /// region_summary.csv/json to `--out`.
    #[arg(long)]
    region: bool,
    /// Free-energy points of the region (the fit included; `--region`).
    #[arg(
        long,
        value_name = "N",
        requires = "region",
        allow_negative_numbers = true
    )]
    region_samples: Option<usize>,
    /// Blocks of `--seeds` trials the region's shares are averaged over, with their
    /// seed-to-seed SE (`region.blocks`; `--region`).
    #[arg(
        long,
        value_name = "N",
        requires = "region",
        allow_negative_numbers = true
    )]
    region_blocks: Option<usize>,
    /// A Table-I-shaped CSV of human drift for the region's χ² and the verdict's model
    /// comparison (default Table I).
    #[arg(long, value_name = "FILE.csv")]
    human: Option<PathBuf>,
    /// Skip the verdict (the model comparison of `rhi models`: the fitted fusion and
    /// selection rivals on one likelihood of the human data, with its recovery rate).
    #[arg(long)]
    no_verdict: bool,
    /// Recovery data sets per rival behind the verdict's recovery rate.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 40,
        allow_negative_numbers = true
    )]
    verdict_recovery: usize,
}

pub fn run(args: Args) -> Result<(), CliError> {
    if args.region {
        return run_region(args);
    }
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
    // `rhi compare` reads the free-energy drift at each stimulation time, during the
    // stroking: `--readout` chooses that reading (`compare.fe_window_s`): `end` the instant
    // value, `cycle-mean` the mean over the last stroke cycle (or `trial.cycle_window_s`).
    // The localisation protocol has no stimulation times to read at: rejected, naming it.
    if let Some(r) = args.config.readout {
        config.compare.fe_window_s = match r {
            Readout::End => 0.0,
            Readout::CycleMean => config
                .trial
                .cycle_window_s
                .unwrap_or(config.world.experimenter.stroke.period_s),
            Readout::Localisation => {
                return Err(CliError::config(
                    "--readout localisation: rhi compare reads the drift at stimulation times \
                     during the stroking; use end or cycle-mean",
                ));
            }
        };
    }
    config.validate()?;
    let mut dir = result_dir(&args.out, "rhi compare", &config, 0, false)?;
    let bar = spinner("learning g_v in the simulated world");
    let lab = super::common::new_lab(config)?;
    bar.finish_and_clear();
    let c = lab.config().compare.clone();
    let worlds = c.synchrony.len() * c.seeds as usize;
    let bar = trials_bar(worlds, "compare (one world per seed and synchrony)");
    let rows = compare_with(&lab, &c, &|| bar.inc(1), super::common::cancel())?;
    bar.finish_and_clear();
    let summaries = summarise_compare(&rows);
    // The verdict is the model comparison's: fitted against fitted, on the human data,
    // under the phase-invariant read-out of `rhi models` unless a preset is named.
    let verdict = if args.no_verdict {
        None
    } else {
        let observations = super::models::observations(args.human.as_ref(), None)?;
        let config = args.config.load()?;
        let (comparison, verdict) =
            super::models::verdict_study(config, &observations, args.verdict_recovery)?;
        dir.write_table("verdict_models", &comparison.rows)?;
        dir.write_json("verdict.json", std::slice::from_ref(&verdict))?;
        verdict
    };
    dir.write_table("compare_trials", &rows)?;
    dir.write_table("compare_summary", &summaries)?;
    let staging = dir.staging()?;
    // Named as drawn (in the staging folder); the same names once moved into place.
    let written = figures::compare_figure(&staging.join("compare"), &c, &rows, &summaries)?;
    dir.commit_staged()?;
    dir.finish()?;
    if args.json {
        // The summary and the verdict (null under --no-verdict), one object.
        let out = serde_json::json!({ "summary": &summaries, "verdict": &verdict });
        println!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
    } else {
        println!(
            "free-energy read-out: {}\n",
            if c.fe_window_s > 0.0 {
                format!(
                    "mean drift over the {} s before each stimulation time",
                    c.fe_window_s
                )
            } else {
                "the drift at each stimulation time (instant)".to_owned()
            }
        );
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
        match &verdict {
            Some(v) => println!(
                "\nVerdict (fitted against fitted, `rhi models`; shapes above are at one \
                 parameter point and decide nothing): {}\n(wrote verdict_models.csv/json and \
                 verdict.json)",
                v.describe()
            ),
            None if !args.no_verdict => {
                println!("\nVerdict: none (the comparison needs a fusion and a selection rival)")
            }
            None => {}
        }
    }
    Ok(())
}

/// `rhi compare --region`.
fn run_region(args: Args) -> Result<(), CliError> {
    let config = args.config.load()?;
    let mut options = RegionOptions::default();
    if let Some(n) = args.region_samples {
        options.samples = n;
        options.bci_samples = n;
        options.max_draws = options.max_draws.max(25 * n);
    }
    if let Some(seeds) = args.seeds {
        options.seeds = seeds;
    }
    if let Some(blocks) = args.region_blocks {
        options.blocks = blocks;
    }
    if let Some(seed) = args.config.seed {
        options.first_seed = seed;
    }
    options.validate()?;
    let human =
        human::table_or_table1(args.human.as_deref()).map_err(super::common::input_error)?;
    let out = if args.out == std::path::Path::new("results/compare") {
        PathBuf::from("results/region")
    } else {
        args.out.clone()
    };
    let mut dir = result_dir(&out, "rhi compare --region", &(&config, &options), 0, false)?;
    let bar = spinner("learning g_v in the simulated world");
    let lab = super::common::new_lab(config)?;
    bar.finish_and_clear();
    let bar = trials_bar(
        options.blocks * (options.samples + options.bci_samples * options.bci_readouts.len()),
        "region points (after the calibration and the draws)",
    );
    let started = std::time::Instant::now();
    let result = region(
        &lab,
        &human,
        &options,
        &|| bar.inc(1),
        super::common::cancel(),
    )?;
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    dir.write_table("region_points", &result.points)?;
    dir.write_table("region_summary", &result.summary)?;
    dir.finish()?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&result.summary).unwrap_or_default()
        );
        return Ok(());
    }
    println!("{}", super::common::readout_line(lab.config()));
    print!("{}", tables::format_region(&result, &options));
    println!(
        "\n{} loss evaluations drawn, {} points kept; {:.1} s; wrote region_points.csv/json and region_summary.csv/json to {}",
        result.draws,
        result.kept,
        seconds,
        out.display()
    );
    Ok(())
}
