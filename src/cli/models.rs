//! `rhi models`: the fitted rivals (free energy, causal inference, nulls) on one likelihood
//! of the human data, with AIC, BIC, leave-one-distance-out predictive log-likelihood, the
//! fusion-vs-selection verdict, predictive checks and (optionally) a recovery study.

use super::common::{CliError, ConfigArgs, readout_line, result_dir, spinner, trials_bar};
use rhi::experiment::models::{
    CheckOptions, CheckRow, ModelComparison, ModelOptions, ModelSet, Observations, Recovery,
    RecoveryDesign, RecoveryOptions, Rival, compare_models, predictive_checks, read_participants,
    recovery,
};
use rhi::experiment::{ExperimentConfig, human, table1};
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The configuration (the default preset, `calibrated-cycle-mean`: its read-out, the
    /// mean over the last stroke cycle, does not depend on where in the cycle a trial
    /// ends).
    #[command(flatten)]
    config: ConfigArgs,
    /// A Table-I-shaped CSV of human drift (default: the paper's Table I).
    #[arg(long, value_name = "FILE.csv", conflicts_with = "participants")]
    human: Option<PathBuf>,
    /// A per-participant CSV (long: `participant, distance_cm, synchrony, drift_cm`; the
    /// synchronous rows are fitted).
    #[arg(long, value_name = "FILE.csv")]
    participants: Option<PathBuf>,
    /// Output folder: models.csv/json (the table), models_cv.csv/json (every held-out
    /// distance), models_fits.json, verdict.json, checks.csv/json and, with --recovery,
    /// recovery_confusion.csv/json, recovery_parameters.csv/json, recovery.json.
    #[arg(long, default_value = "results/models")]
    out: PathBuf,
    /// The rivals (repeatable; default all eight): null_constant, null_linear, null_bump,
    /// fe_likelihood, fe_gated_fusion, bci_selection, bci_averaging, bci_matching.
    #[arg(long = "rival", value_name = "NAME")]
    rivals: Vec<String>,
    /// A model-recovery study with N simulated data sets per rival (0: none).
    #[arg(
        long,
        value_name = "N",
        default_value_t = 0,
        allow_negative_numbers = true
    )]
    recovery: usize,
    /// The recovery's design: N participants each measured at every distance (default:
    /// the data's own design, a Table-I-like summary of its n per distance).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    recovery_participants: Option<usize>,
    /// Seed of the recovery's simulations.
    #[arg(
        long,
        value_name = "SEED",
        default_value_t = 0,
        allow_negative_numbers = true
    )]
    recovery_seed: u64,
    /// Simulated cohorts per rival of the predictive checks (0: none).
    #[arg(
        long,
        value_name = "N",
        default_value_t = 1000,
        allow_negative_numbers = true
    )]
    checks: usize,
    /// Skip the leave-one-distance-out cross-validation.
    #[arg(long)]
    no_cv: bool,
    /// Grid points per axis of the free-energy surfaces (`models.surface.points`).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    surface_points: Option<usize>,
    /// Print the table as JSON (one object per rival) instead of the text.
    #[arg(long)]
    json: bool,
}

/// Everything a model comparison writes and prints (shared with `rhi compare`).
pub struct Study {
    #[allow(dead_code)] // for callers that go on (rhi compare's verdict)
    pub set: ModelSet,
    pub observations: Observations,
    pub comparison: ModelComparison,
    pub recovery: Option<Recovery>,
    pub checks: Vec<CheckRow>,
    pub seconds: f64,
}

/// The human data of `--human`/`--participants`, Table I by default.
pub fn observations(
    human_csv: Option<&PathBuf>,
    participants: Option<&PathBuf>,
) -> Result<Observations, CliError> {
    Ok(match (human_csv, participants) {
        (_, Some(p)) => Observations::from_participants(&read_participants(p)?)?,
        (Some(h), None) => Observations::from_table(&human::read_table(h)?)?,
        (None, None) => Observations::from_table(&table1())?,
    })
}

/// Builds the set, fits the rivals, runs the checks and the recovery study, with
/// progress bars and Ctrl-C.
pub fn run_study(
    config: ExperimentConfig,
    observations: Observations,
    options: &ModelOptions,
    recovery_options: Option<&RecoveryOptions>,
    checks: usize,
) -> Result<Study, CliError> {
    let started = std::time::Instant::now();
    let cancel = super::common::cancel();
    let bar = spinner("learning g_v in the simulated world");
    let lab = super::common::new_lab(config)?;
    bar.finish_and_clear();
    let readings = options
        .parsed_rivals()?
        .iter()
        .filter(|r| matches!(r, Rival::FreeEnergy(_)))
        .count();
    let points = options.surface.points * options.surface.points * readings;
    let bar = trials_bar(
        points,
        "free-energy surfaces (grid points × seeds × distances)",
    );
    let set = ModelSet::build(
        &lab,
        &observations.distances_cm,
        options,
        &|| bar.inc(1),
        cancel,
    )?;
    bar.finish_and_clear();
    let bar = spinner("fitting the rivals (and their cross-validation folds)");
    let comparison = compare_models(&set, &observations, options, &|| {}, cancel)?;
    bar.finish_and_clear();
    let checks = if checks > 0 {
        let bar = spinner("predictive checks");
        let rows = predictive_checks(
            &set,
            &comparison,
            &observations,
            &CheckOptions {
                cohorts: checks,
                ..CheckOptions::default()
            },
            cancel,
        )?;
        bar.finish_and_clear();
        rows
    } else {
        Vec::new()
    };
    let mut comparison = comparison;
    let recovery = match recovery_options {
        Some(r) => {
            let bar = trials_bar(
                r.datasets * comparison.fits.len(),
                "recovery data sets (every rival refitted to each)",
            );
            let result = recovery(&set, &comparison, &observations, r, &|| bar.inc(1), cancel)?;
            bar.finish_and_clear();
            if let Some(v) = comparison.verdict.as_mut() {
                v.recovery_rate = result.family_rate;
                v.recovery_se = result.family_se;
                v.recovery_datasets = result.family_datasets;
            }
            Some(result)
        }
        None => None,
    };
    let _ = lab;
    Ok(Study {
        set,
        observations,
        comparison,
        recovery,
        checks,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// The fusion-vs-selection verdict of the model comparison on `observations`, with the
/// recovery rate of that comparison on `datasets` data sets simulated from each of the two
/// rivals it compares (the best fusion and the best selection rival, both refitted).
pub fn verdict_study(
    config: ExperimentConfig,
    observations: &Observations,
    datasets: usize,
) -> Result<(ModelComparison, Option<rhi::experiment::models::Verdict>), CliError> {
    let cancel = super::common::cancel();
    let options = ModelOptions::default();
    let bar = spinner("the verdict: learning g_v");
    let lab = super::common::new_lab(config)?;
    bar.set_message("the verdict: free-energy surfaces");
    let set = ModelSet::build(&lab, &observations.distances_cm, &options, &|| {}, cancel)?;
    bar.set_message("the verdict: fitting the rivals");
    let comparison = compare_models(&set, observations, &options, &|| {}, cancel)?;
    bar.finish_and_clear();
    let Some(mut verdict) = comparison.verdict.clone() else {
        return Ok((comparison, None));
    };
    if datasets > 0 {
        let keep = |name: &str| name == verdict.fusion_model || name == verdict.selection_model;
        let reduced = ModelComparison {
            rows: comparison
                .rows
                .iter()
                .filter(|r| keep(&r.model))
                .cloned()
                .collect(),
            cv: Vec::new(),
            fits: comparison
                .fits
                .iter()
                .filter(|f| keep(&f.rival.name()))
                .cloned()
                .collect(),
            verdict: None,
        };
        let bar = trials_bar(2 * datasets, "the verdict's recovery data sets");
        let r = recovery(
            &set,
            &reduced,
            observations,
            &RecoveryOptions {
                datasets,
                ..RecoveryOptions::default()
            },
            &|| bar.inc(1),
            cancel,
        )?;
        bar.finish_and_clear();
        verdict.recovery_rate = r.family_rate;
        verdict.recovery_se = r.family_se;
        verdict.recovery_datasets = r.family_datasets;
    }
    Ok((comparison, Some(verdict)))
}

pub fn run(args: Args) -> Result<(), CliError> {
    // The phase-invariant read-out by default (`rhi calibrate --phase`: the end read-out's
    // fit hangs on the instant of the stroke cycle a 12 s trial ends at).
    let config = args.config.load()?;
    let mut options = ModelOptions::default();
    if !args.rivals.is_empty() {
        options.rivals = args.rivals.clone();
    }
    if let Some(p) = args.surface_points {
        options.surface.points = p;
    }
    if let Some(seed) = args.config.seed {
        options.surface.first_seed = seed;
    }
    options.cross_validate = !args.no_cv;
    options.validate()?;
    let recovery_options = (args.recovery > 0).then(|| RecoveryOptions {
        datasets: args.recovery,
        seed: args.recovery_seed,
        design: match args.recovery_participants {
            Some(n) => RecoveryDesign::Participants { n },
            None => RecoveryDesign::Summary,
        },
        ..RecoveryOptions::default()
    });
    if let Some(r) = &recovery_options {
        r.validate()?;
    }
    let observations = observations(args.human.as_ref(), args.participants.as_ref())?;
    let mut dir = result_dir(
        &args.out,
        "rhi models",
        &(
            &config,
            &options,
            &recovery_options,
            args.checks,
            &observations,
        ),
        0,
        false,
    )?;
    let readout = readout_line(&config);
    let study = run_study(
        config,
        observations,
        &options,
        recovery_options.as_ref(),
        args.checks,
    )?;
    dir.write_table("models", &study.comparison.rows)?;
    dir.write_table("models_cv", &study.comparison.cv)?;
    dir.write_json("models_fits.json", &study.comparison.fits)?;
    dir.write_json(
        "verdict.json",
        std::slice::from_ref(&study.comparison.verdict),
    )?;
    if !study.checks.is_empty() {
        dir.write_table("checks", &study.checks)?;
    }
    if let Some(r) = &study.recovery {
        dir.write_table("recovery_confusion", &r.confusion)?;
        dir.write_table("recovery_parameters", &r.parameters)?;
        dir.write_json("recovery.json", std::slice::from_ref(r))?;
    }
    dir.finish()?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&study.comparison.rows).unwrap_or_default()
        );
        return Ok(());
    }
    println!("{readout}\n");
    print!("{}", format_study(&study));
    println!(
        "\n{:.1} s; wrote models, models_cv (csv/json), models_fits.json, verdict.json{}{} to {}",
        study.seconds,
        if study.checks.is_empty() {
            ""
        } else {
            ", checks (csv/json)"
        },
        if study.recovery.is_some() {
            ", recovery_confusion, recovery_parameters (csv/json), recovery.json"
        } else {
            ""
        },
        args.out.display()
    );
    Ok(())
}

/// The comparison table, the verdict, the checks' SDs and the recovery in text.
pub fn format_study(study: &Study) -> String {
    let mut out = String::new();
    let obs = &study.observations;
    let _ = writeln!(
        out,
        "Model comparison on {} ({} distances, n = {} participant × distance drifts; {})",
        if obs.per_participant() {
            "per-participant drifts"
        } else {
            "a summary table (mean, SD, n per distance)"
        },
        obs.distances_cm.len(),
        obs.n_obs(),
        if obs.per_participant() {
            "the likelihood of each participant's drifts"
        } else {
            "mean ~ N(m, s²/n), (n−1)S²/s² ~ χ²(n−1): a normal population assumed"
        }
    );
    if obs.asynchronous_rows_ignored > 0 {
        let _ = writeln!(
            out,
            "({} asynchronous rows not used: the rivals are fitted to the synchronous drift)",
            obs.asynchronous_rows_ignored
        );
    }
    let _ = writeln!(
        out,
        "\n{:>16} | {:>9} | {:>1} | {:>8} | {:>7} | {:>6} | {:>7} | {:>6} | {:>8} | {:>6} | parameters",
        "model", "family", "k", "logL", "AIC", "ΔAIC", "BIC", "ΔBIC", "CV logL", "weight"
    );
    let _ = writeln!(out, "{}", "-".repeat(120));
    for r in &study.comparison.rows {
        let _ = writeln!(
            out,
            "{:>16} | {:>9} | {:>1} | {:8.2} | {:7.2} | {:6.2} | {:7.2} | {:6.2} | {:8.2} | {:6.3} | {}{}",
            r.model,
            r.family.name(),
            r.k,
            r.log_lik,
            r.aic,
            r.delta_aic,
            r.bic,
            r.delta_bic,
            r.cv_log_lik,
            r.aic_weight,
            r.params,
            if r.leaves_grid {
                " (the population reaches outside its surface's grid)"
            } else {
                ""
            }
        );
    }
    if let Some(v) = &study.comparison.verdict {
        let _ = writeln!(out, "\nVerdict: {}", v.describe());
    }
    if !study.checks.is_empty() {
        let _ = writeln!(
            out,
            "\nPredictive check of the SD across participants (cm): data, and each rival's \
             median [95 %] over simulated cohorts of the data's n"
        );
        let models: Vec<&str> = study
            .comparison
            .rows
            .iter()
            .map(|r| r.model.as_str())
            .collect();
        let _ = write!(out, "{:>8} | {:>5}", "distance", "data");
        for m in &models {
            let _ = write!(out, " | {m:>19}");
        }
        let _ = writeln!(out);
        for &d in &obs.distances_cm {
            let data = study
                .checks
                .iter()
                .find(|c| c.distance_cm == d && c.quantity == "sd_cm")
                .map_or(f64::NAN, |c| c.data);
            let _ = write!(out, "{d:>8} | {data:5.2}");
            for m in &models {
                if let Some(c) = study
                    .checks
                    .iter()
                    .find(|c| c.distance_cm == d && c.quantity == "sd_cm" && c.model == *m)
                {
                    let _ = write!(
                        out,
                        " | {:5.2} [{:5.2}, {:5.2}]",
                        c.predictive_median, c.predictive_lo_95, c.predictive_hi_95
                    );
                }
            }
            let _ = writeln!(out);
        }
        let _ = writeln!(
            out,
            "(checks.csv also holds the share of negative drifts, the skewness and the \
             bimodality coefficient per distance{})",
            if obs.per_participant() {
                ""
            } else {
                "; a summary table gives the data's SD only"
            }
        );
    }
    if let Some(r) = &study.recovery {
        let design = match r.design {
            RecoveryDesign::Summary => "the data's summary design".to_owned(),
            RecoveryDesign::Participants { n } => {
                format!("{n} participants, each at every distance")
            }
        };
        let _ = writeln!(
            out,
            "\nModel recovery ({} data sets per rival, {design}): share won by AIC (rows: the \
             generating rival; columns: the winner)",
            r.datasets
        );
        let names: Vec<String> = study
            .comparison
            .rows
            .iter()
            .map(|x| x.model.clone())
            .collect();
        let _ = write!(out, "{:>16}", "");
        for n in &names {
            let _ = write!(out, " | {:>6}", short(n));
        }
        let _ = writeln!(out, " | own (BIC)");
        for g in &names {
            let _ = write!(out, "{g:>16}");
            for w in &names {
                let share = r
                    .confusion
                    .iter()
                    .find(|c| c.criterion == "aic" && &c.generating == g && &c.winner == w)
                    .map_or(f64::NAN, |c| c.share);
                let _ = write!(out, " | {share:6.2}");
            }
            let own_bic = r
                .correct
                .iter()
                .find(|(m, c, _)| m == g && c == "bic")
                .map_or(f64::NAN, |x| x.2);
            let _ = writeln!(out, " | {own_bic:.2}");
        }
        let _ = writeln!(
            out,
            "fusion vs selection (the best of each): the true family picked in {:.0} % ± {:.0} % \
             of {} data sets",
            100.0 * r.family_rate,
            100.0 * r.family_se,
            r.family_datasets
        );
        if !r.parameters.is_empty() {
            let _ = writeln!(
                out,
                "\nParameter recovery of the free-energy populations (own refits on own data sets)"
            );
            let _ = writeln!(
                out,
                "{:>16} | {:>14} | {:>9} | {:>9} | {:>9} | {:>9}",
                "model", "parameter", "true", "mean est.", "SD est.", "RMSE"
            );
            for p in &r.parameters {
                let _ = writeln!(
                    out,
                    "{:>16} | {:>14} | {:9.4} | {:9.4} | {:9.4} | {:9.4}",
                    p.model, p.parameter, p.true_value, p.mean_estimate, p.sd_estimate, p.rmse
                );
            }
        }
    }
    out
}

fn short(name: &str) -> String {
    name.replace("null_", "n_")
        .replace("fe_likelihood", "fe_lik")
        .replace("fe_gated_fusion", "fe_gat")
        .replace("bci_selection", "bci_sel")
        .replace("bci_averaging", "bci_avg")
        .replace("bci_matching", "bci_mat")
}
