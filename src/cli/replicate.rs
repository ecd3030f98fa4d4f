//! `rhi replicate`: the README's main job.

use super::common::{
    CliError, ConfigArgs, readout_line, result_dir, run_journaled, spinner, trials_bar,
};
use rhi::experiment::{Replication, near_distances, table1};
use rhi::report::replication::replication_figures;
use rhi::report::tables;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    config: ConfigArgs,
    /// Output folder.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Seeds per condition (overrides the configuration's grid.seeds).
    #[arg(long, allow_negative_numbers = true)]
    seeds: Option<u64>,
    /// Print the comparison as JSON on stdout instead of the text tables.
    #[arg(long)]
    json: bool,
    /// Skip the figures.
    #[arg(long)]
    no_figures: bool,
    /// Continue an interrupted run in `--out` (same configuration): keep the trials it
    /// finished, run the others.
    #[arg(long)]
    resume: bool,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let mut config = args.config.load()?;
    if let Some(seeds) = args.seeds {
        config.grid.seeds = seeds;
    }
    config.validate()?;
    if config.action.enabled {
        // Not built: the replication's comparison with Table I and its figures
        // of the closed loop. Said, rather than silently running the perceptual trials.
        return Err(CliError::config(
            "`[action] enabled = true`: `rhi replicate` runs the paper's perceptual trials \
             only; run the closed-loop trials with `rhi sweep` (trials.csv gains the action's \
             columns) or `rhi trial --action`"
                .to_owned(),
        ));
    }
    let n = config.grid.conditions().len();
    let mut dir = result_dir(&args.out, "rhi replicate", &config, n, args.resume)?;
    let started = Instant::now();

    let bar = spinner("learning g_v in the simulated world");
    let lab = super::common::new_lab(config)?;
    bar.finish_and_clear();
    let gv_fit = &lab.gv().fit;
    eprintln!(
        "g_v learned from {} samples (σ_f² fitted; log marginal likelihood {:.1})",
        lab.gp().n_train(),
        gv_fit.lml_final
    );

    let conditions = lab.config().grid.conditions();
    let bar = trials_bar(n, "robot sweep");
    let rows = run_journaled(&lab, &mut dir, &conditions, &bar)?;
    bar.finish_and_clear();
    let Replication {
        rows,
        summaries,
        comparison,
    } = {
        let replication = Replication::of(&lab, rows, &table1());
        replication.write_into(&mut dir)?;
        replication
    };
    // The near distances of the paper's claim (10 cm against 15 cm), measured beside the grid.
    let bar = super::common::spinner("near distances (5, 10, 15 cm)");
    let near = near_distances(&lab, super::common::cancel())?;
    bar.finish_and_clear();
    dir.write_table("near_distances", &near)?;

    let mut figures = Vec::new();
    if !args.no_figures {
        let staging = dir.staging()?;
        replication_figures(&lab, &staging, &comparison, super::common::cancel())?;
        figures = dir.commit_staged()?;
    }
    dir.finish()?;
    let elapsed = started.elapsed().as_secs_f64();

    if args.json {
        let doc = serde_json::json!({
            "readout": lab.config().trial.readout.name(),
            "comparison": comparison,
            "summary": summaries,
            "near_distances": near,
            "trials": rows.len(),
            "seconds": elapsed,
            "out": args.out,
        });
        println!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
    } else {
        println!(
            "Robot (preset `{}`, synchronous, proprioception + visuo-tactile, {} seeds) vs humans (Table I):\n",
            lab.config().preset,
            lab.config().grid.seeds
        );
        println!("{}\n", readout_line(lab.config()));
        print!("{}", tables::format_comparison(&comparison));
        println!("\nEvery condition of the sweep:\n");
        print!("{}", tables::format_conditions(&summaries));
        println!("\nThe near distances ({}):\n", rhi::experiment::NEAR_CLAIM);
        print!("{}", tables::format_near(&near));
        println!(
            "\n{} trials (+ {} near-distance trials) in {:.1} s; wrote trials.csv/json, summary.csv/json, comparison.csv/json, near_distances.csv/json{} to {}",
            rows.len(),
            near.iter().map(|r| r.n).sum::<usize>(),
            elapsed,
            if figures.is_empty() {
                ""
            } else {
                " and the figures"
            },
            args.out.display()
        );
    }
    Ok(())
}
