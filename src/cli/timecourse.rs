//! `rhi timecourse`: drift against stimulation length, per read-out and synchrony.

use super::common::{CliError, ConfigArgs, result_dir, spinner, trials_bar};
use rhi::experiment::serde_name;
use rhi::experiment::timecourse::{TimecourseOptions, timecourse};
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    config: ConfigArgs,
    /// Stimulation lengths, s, comma-separated (default 2, 5, 10, 20, 30, 60, 90, 120,
    /// 180, 240, 300).
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "S,S,...",
        allow_negative_numbers = true
    )]
    stimulation_s: Option<Vec<f64>>,
    /// Trials per read-out, synchrony and length.
    #[arg(long, allow_negative_numbers = true)]
    seeds: Option<u64>,
    /// Distance between the real and the fake hand, cm.
    #[arg(long, default_value_t = 15.0, allow_negative_numbers = true)]
    distance_cm: f64,
    /// Output folder for timecourse_trials.csv/json, timecourse_summary.csv/json and the
    /// figure timecourse.svg/png.
    #[arg(long, default_value = "results/timecourse")]
    out: PathBuf,
    /// Print the summary as JSON on stdout instead of the table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let config = args.config.load()?;
    let mut options = TimecourseOptions {
        distance_cm: args.distance_cm,
        ..TimecourseOptions::default()
    };
    // `--readout` restricts the time course to that read-out; without it, all three.
    if args.config.readout.is_some() {
        options.readouts = vec![config.trial.readout];
    }
    if let Some(t) = &args.stimulation_s {
        options.stimulation_s.clone_from(t);
    }
    if let Some(s) = args.seeds {
        options.seeds = s;
    }
    if let Some(seed) = args.config.seed {
        options.first_seed = seed;
    }
    options.validate()?;
    let mut dir = result_dir(&args.out, "rhi timecourse", &(&config, &options), 0, false)?;
    let bar = spinner("learning g_v in the simulated world");
    let lab = super::common::new_lab(config)?;
    bar.finish_and_clear();
    let n = options.stimulation_s.len()
        * options.readouts.len()
        * options.synchrony.len()
        * options.seeds as usize;
    let bar = trials_bar(n, "trials (one world each)");
    let started = std::time::Instant::now();
    let (rows, points) = timecourse(&lab, &options, &|| bar.inc(1), super::common::cancel())?;
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    dir.write_table("timecourse_trials", &rows)?;
    dir.write_table("timecourse_summary", &points)?;
    let staging = dir.staging()?;
    let written = rhi::report::figures::timecourse_figure(&staging.join("timecourse"), &points)?;
    dir.commit_staged()?;
    dir.finish()?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&points).unwrap_or_default()
        );
        return Ok(());
    }
    let mut columns = Vec::new();
    for &r in &options.readouts {
        for &s in &options.synchrony {
            columns.push((r, s));
        }
    }
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Drift toward the rubber hand at {} cm against the length of the stimulation, cm \
         (mean ± SD over {} trials; preset {})\n",
        options.distance_cm,
        options.seeds,
        lab.config().preset
    );
    let _ = write!(out, "{:>8} |", "stim. s");
    for (r, s) in &columns {
        let _ = write!(out, " {:>25} |", format!("{} {}", r.name(), serde_name(s)));
    }
    let _ = writeln!(out);
    let _ = writeln!(out, "{}", "-".repeat(10 + 28 * columns.len()));
    for &t in &options.stimulation_s {
        let _ = write!(out, "{t:8.0} |");
        for (r, s) in &columns {
            let cell = points
                .iter()
                .find(|p| p.readout == *r && p.synchrony == *s && p.stimulation_s == t);
            let text = cell.map_or_else(
                || "—".to_owned(),
                |p| format!("{:7.3} ± {:6.3}", p.drift_mean_cm, p.drift_sd_cm),
            );
            let _ = write!(out, " {text:>25} |");
        }
        let _ = writeln!(out);
    }
    print!("{out}");
    println!(
        "\nThe paper's claim (Discussion, with Tsakiris & Haggard 2005): the drift rises over \
         the first minute of stimulation and further over the next ones; the figure draws \
         it as a reference shape.\n{} trials in {:.1} s; wrote timecourse_trials.csv/json, \
         timecourse_summary.csv/json and {} to {}",
        rows.len(),
        seconds,
        written
            .iter()
            .filter_map(|p| p.file_name().map(|f| f.to_string_lossy().into_owned()))
            .collect::<Vec<_>>()
            .join(", "),
        args.out.display()
    );
    Ok(())
}
