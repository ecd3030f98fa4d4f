//! `rhi design`: simulated power of candidate human studies to tell fusion from
//! selection (rhi_experiment::design): the designs ranked by power per participant-hour,
//! the cheapest reaching the target power, its self-check, the figures.

use super::common::{
    CliError, ConfigArgs, input_error, readout_line, result_dir, spinner, trials_bar,
};
use rhi::experiment::design::{
    CellSets, DesignOptions, DesignResult, DesignRow, design_row, finish, prepare,
};
use rhi::experiment::models::Observations;
use rhi::experiment::{ExperimentError, human};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The configuration (default preset `calibrated-cycle-mean`, as `rhi models`).
    #[command(flatten)]
    config: ConfigArgs,
    /// A Table-I-shaped CSV of human drift the rivals are fitted to (default: Table I).
    #[arg(long, value_name = "FILE.csv")]
    human: Option<PathBuf>,
    /// The candidate designs and how they are judged: a TOML file with the keys of
    /// `--print-design` (every key optional).
    #[arg(long, value_name = "FILE.toml")]
    design: Option<PathBuf>,
    /// Print the design options (the defaults, or `--design`'s) as TOML and exit.
    #[arg(long)]
    print_design: bool,
    /// Simulated studies per design and generating family (`design.studies`).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    studies: Option<usize>,
    /// Studies per family of the self-check of the recommended design
    /// (`design.check_studies`; 0: none).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    check_studies: Option<usize>,
    /// Numbers of participants, comma-separated (`design.participants`).
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "N,N,...",
        allow_negative_numbers = true
    )]
    participants: Option<Vec<usize>>,
    /// Seed of the simulated studies (`design.seed`).
    #[arg(long, value_name = "SEED", allow_negative_numbers = true)]
    design_seed: Option<u64>,
    /// Output folder: design.csv/json (the ranked table), design_predictions.csv/json,
    /// design_check.json, design_fits.json, design_power.svg/png, design_drift.svg/png.
    #[arg(long, default_value = "results/design")]
    out: PathBuf,
    /// Continue an interrupted run in `--out` (same configuration and options): keep the
    /// designs it finished, simulate only the missing ones.
    #[arg(long)]
    resume: bool,
    /// Print the ranked table as JSON instead of the text.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let config = args.config.load_with_default("calibrated-cycle-mean")?;
    let mut options = match &args.design {
        Some(path) => DesignOptions::from_toml_file(path).map_err(input_error)?,
        None => DesignOptions::default(),
    };
    if let Some(n) = args.studies {
        options.studies = n;
    }
    if let Some(n) = args.check_studies {
        options.check_studies = n;
    }
    if let Some(p) = &args.participants {
        options.participants.clone_from(p);
    }
    if let Some(s) = args.design_seed {
        options.seed = s;
    }
    if let Some(seed) = args.config.seed {
        options.surface.first_seed = seed;
        options.human_surface.first_seed = seed;
    }
    if args.print_design {
        let text = toml::to_string_pretty(&options)
            .map_err(|e| CliError::run(format!("cannot print the design options: {e}")))?;
        print!("{text}");
        return Ok(());
    }
    options.validate(&config)?;
    let table = human::table_or_table1(args.human.as_deref()).map_err(input_error)?;
    let observations = Observations::from_table(&table)?;
    let designs = options.designs();
    let mut dir = result_dir(
        &args.out,
        "rhi design",
        &(&config, &options, &observations),
        designs.len(),
        args.resume,
    )?;
    let started = std::time::Instant::now();
    let cancel = super::common::cancel();
    let readout = readout_line(&config);
    let bar = spinner("learning g_v in the simulated world");
    let lab = super::common::new_lab(config)?;
    bar.finish_and_clear();
    let readings = rhi::experiment::design::model_options(&options)
        .parsed_rivals()?
        .iter()
        .filter(|r| matches!(r, rhi::experiment::models::Rival::FreeEnergy(_)))
        .count();
    let points = options.human_surface.points.pow(2) * readings
        + CellSets::points(&designs, &options, readings);
    let bar = trials_bar(
        points,
        "free-energy surfaces of the human data and of the designs' cells (grid points)",
    );
    let boot = AtomicUsize::new(0);
    let prep = prepare(
        &lab,
        &observations,
        &options,
        &|what| {
            if what == "surface" {
                bar.inc(1);
            } else if boot.fetch_add(1, Ordering::Relaxed) == 0 {
                bar.set_message("the rivals' fits and their parametric bootstrap");
            }
        },
        cancel,
    )?;
    bar.finish_and_clear();
    let prepared_s = started.elapsed().as_secs_f64();
    let (journal, mut rows) = dir.journal_of(designs.len(), |i, row: &DesignRow| {
        if row.design == i && row.studies == options.studies {
            Ok(())
        } else {
            Err(format!(
                "its row is not design {i}'s: the journal belongs to another study"
            ))
        }
    })?;
    let kept = rows.iter().filter(|r| r.is_some()).count();
    if kept > 0 {
        eprintln!(
            "rhi: resuming: {kept} of {} designs already finished in {}",
            designs.len(),
            dir.path().display()
        );
    }
    let bar = trials_bar(
        designs.len() * 2 * options.studies,
        "simulated studies (both rivals refitted to each)",
    );
    bar.inc((kept * 2 * options.studies) as u64);
    let search_started = std::time::Instant::now();
    let mut finished = kept;
    for (i, d) in designs.iter().enumerate() {
        if rows[i].is_some() {
            continue;
        }
        match design_row(&prep, d, &options, &|| bar.inc(1), cancel) {
            Ok(row) => {
                journal.append(i, &row)?;
                rows[i] = Some(row);
                finished += 1;
            }
            Err(ExperimentError::Cancelled) => {
                bar.abandon();
                return Err(CliError {
                    message: format!(
                        "interrupted: {finished} of {} designs finished and kept in {} (the \
                         tables are not written); run the same command with --resume to finish",
                        designs.len(),
                        journal.path().display(),
                    ),
                    code: super::EXIT_INTERRUPTED,
                });
            }
            Err(e) => return Err(e.into()),
        }
    }
    bar.finish_and_clear();
    let search_s = search_started.elapsed().as_secs_f64();
    let rows: Vec<DesignRow> = rows.into_iter().flatten().collect();
    let bar = trials_bar(
        2 * options.check_studies,
        "self-check of the recommended design",
    );
    let result = finish(&prep, rows, &options, &|| bar.inc(1), cancel)?;
    bar.finish_and_clear();
    dir.write_table("design", &result.rows)?;
    dir.write_table("design_predictions", &result.predictions)?;
    dir.write_json("design_check.json", std::slice::from_ref(&result.check))?;
    dir.write_json("design_fits.json", &prep.comparison.rows)?;
    let staging = dir.staging()?;
    rhi::report::design::power_figure(
        &staging.join("design_power"),
        &result.rows,
        result.recommended,
        options.target_power,
    )?;
    if let Some(row) = result
        .chosen
        .and_then(|i| result.rows.iter().find(|r| r.design == i))
    {
        rhi::report::design::drift_figure(
            &staging.join("design_drift"),
            &result.predictions,
            &describe(row),
        )?;
    }
    let figures = dir.commit_staged()?;
    dir.finish()?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&result.rows).unwrap_or_default()
        );
        return Ok(());
    }
    println!("{readout}\n");
    print!("{}", format_result(&result, &options));
    println!(
        "\n{:.1} s ({prepared_s:.1} s fits, bootstrap and surfaces; {search_s:.1} s for {} \
         designs × {} studies); wrote design, design_predictions (csv/json), \
         design_check.json, design_fits.json to {}",
        started.elapsed().as_secs_f64(),
        designs.len(),
        2 * options.studies,
        args.out.display()
    );
    for f in &figures {
        println!("figure: {}", f.display());
    }
    Ok(())
}

/// A design in words.
fn describe(r: &DesignRow) -> String {
    format!(
        "N = {}, {} cm, {} s, delays {} s, {}, R = {}",
        r.participants,
        r.distances_cm.replace(';', "/"),
        r.stimulation_s,
        r.delays_s.replace(';', "/"),
        r.synchrony.name(),
        r.repeats
    )
}

/// The best designs, the recommendation and its self-check in text.
pub fn format_result(result: &DesignResult, options: &DesignOptions) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Design study: {} (fusion) against {} (selection), Vuong's likelihood-ratio test at \
         α = {}; {} studies per design and family",
        result.fusion_model, result.selection_model, options.alpha, options.studies
    );
    let _ = writeln!(
        out,
        "\n{:>4} | {:>5} | {:>3} | {:>24} | {:>5} | {:>11} | {:>9} | {:>2} | {:>7} | {:>12} | {:>6} | {:>6} | {:>9}",
        "rank",
        "power",
        "±SE",
        "distances (cm)",
        "stim",
        "delays (s)",
        "synchrony",
        "R",
        "N",
        "part.-hours",
        "fusion",
        "select",
        "power/h"
    );
    let _ = writeln!(out, "{}", "-".repeat(132));
    for r in result.rows.iter().take(15) {
        let _ = writeln!(
            out,
            "{:>4} | {:5.2} | {:3.2} | {:>24} | {:>5} | {:>11} | {:>9} | {:>2} | {:>7} | {:12.1} | {:6.2} | {:6.2} | {:9.4}",
            r.rank,
            r.power,
            r.power_se,
            r.distances_cm.replace(';', "/"),
            r.stimulation_s,
            r.delays_s.replace(';', "/"),
            r.synchrony.name(),
            r.repeats,
            r.participants,
            r.participant_hours,
            r.power_fusion,
            r.power_selection,
            r.power_per_hour
        );
    }
    if result.rows.len() > 15 {
        let _ = writeln!(out, "({} more in design.csv)", result.rows.len() - 15);
    }
    match result
        .recommended
        .and_then(|i| result.rows.iter().find(|r| r.design == i))
    {
        Some(r) => {
            let _ = writeln!(
                out,
                "\nThe cheapest design reaching {:.0} % power: {} — power {:.0} % ± {:.0} % \
                 (fusion {:.0} %, selection {:.0} %), {:.1} participant-hours",
                100.0 * options.target_power,
                describe(r),
                100.0 * r.power,
                100.0 * r.power_se,
                100.0 * r.power_fusion,
                100.0 * r.power_selection,
                r.participant_hours
            );
        }
        None => {
            let best = result
                .rows
                .iter()
                .max_by(|a, b| a.power.total_cmp(&b.power));
            let _ = writeln!(
                out,
                "\nNo candidate design reaches {:.0} % power{}",
                100.0 * options.target_power,
                best.map_or(String::new(), |b| format!(
                    "; the most powerful: {} at {:.0} % ± {:.0} %",
                    describe(b),
                    100.0 * b.power,
                    100.0 * b.power_se
                ))
            );
        }
    }
    if let Some(c) = &result.check {
        let _ = writeln!(
            out,
            "Self-check ({} fresh studies per family): the true family picked in {:.1} % ± {:.1} % \
             (fusion {:.0} %, selection {:.0} %) against the stated {:.1} % ± {:.1} %: z = {:+.2}, {}",
            c.studies,
            100.0 * c.observed_power,
            100.0 * c.observed_se,
            100.0 * c.observed_fusion,
            100.0 * c.observed_selection,
            100.0 * c.stated_power,
            100.0 * c.stated_se,
            c.z,
            if c.consistent {
                "consistent"
            } else {
                "NOT consistent (|z| ≥ 2)"
            }
        );
    }
    out
}
