//! The text tables of `rhi replicate` (robot vs human) and `rhi compare`: how the tables
//! that rhi-experiment computes are printed.

use rhi_experiment::tables::ComparisonRow;
use rhi_experiment::{Account, CompareConfig, CompareSummary, NearDistance, Summary, serde_name};
use rhi_sim::experimenter::Synchrony;
use std::fmt::Write as _;

fn pm(mean: Option<f64>, sd: Option<f64>) -> String {
    match (mean, sd) {
        (Some(m), Some(s)) => format!("{m:6.2} ± {s:5.2}"),
        _ => format!("{:>14}", "—"),
    }
}

fn rel(v: Option<f64>) -> String {
    v.map_or_else(|| format!("{:>8}", "—"), |v| format!("{v:8.3}"))
}

/// The comparison as the aligned text table `rhi replicate` prints.
///
/// With the rubber hand's latent on (any row with a robot visual drift) two more columns
/// follow: the humans' visual drift (the paper reports 30 cm only) and the robot's.
pub fn format_comparison(rows: &[ComparisonRow]) -> String {
    let visual = rows.iter().any(|r| r.robot_visual_mean_cm.is_some());
    let mut out = String::new();
    let _ = write!(
        out,
        "distance | human drift (cm) | robot drift (cm) | rel. human | rel. robot"
    );
    if visual {
        let _ = write!(out, " | human visual (cm) | robot visual (cm)");
    }
    let _ = writeln!(out);
    let _ = write!(
        out,
        "   (cm)  |   mean ± SD      |   mean ± SD      |            |"
    );
    if visual {
        let _ = write!(out, "            |   mean ± SD       |   mean ± SD");
    }
    let _ = writeln!(out);
    let _ = writeln!(out, "{}", "-".repeat(if visual { 112 } else { 72 }));
    for r in rows {
        let _ = write!(
            out,
            "{:8.0} | {:>16} | {:>16} | {:>10} | {:>10}",
            r.distance_cm,
            pm(r.human_mean_cm, r.human_sd_cm),
            pm(r.robot_mean_cm, r.robot_sd_cm),
            rel(r.human_relative),
            rel(r.robot_relative),
        );
        if visual {
            let _ = write!(
                out,
                " | {:>17} | {:>17}",
                pm(r.human_visual_mean_cm, r.human_visual_sd_cm),
                pm(r.robot_visual_mean_cm, r.robot_visual_sd_cm),
            );
        }
        let _ = writeln!(out);
    }
    if visual {
        let _ = writeln!(
            out,
            "visual drift: the rubber hand's estimate r̂ minus the fake hand, toward the real \
             hand (SPEC.md §4); humans: the paper's text, 30 cm only, sign's direction not stated"
        );
    }
    out
}

/// The near-distance block of `rhi replicate`: the robot's drift at 5, 10
/// and 15 cm, and whether it is larger at 10 cm than at 15 cm (the paper's claim), with
/// the difference's standard error: "undecided" within 2 SE of 0
/// ([`rhi_experiment::verdict`]).
pub fn format_near(rows: &[NearDistance]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "distance | preset     | read-out     | n  | robot drift mean ± SD (cm)"
    );
    let _ = writeln!(out, "{}", "-".repeat(72));
    for r in rows {
        let _ = writeln!(
            out,
            "{:8.0} | {:<10} | {:<12} | {:<2} | {}",
            r.distance_cm,
            r.preset,
            serde_name(&r.readout),
            r.n,
            pm(Some(r.drift_mean_cm), Some(r.drift_sd_cm)),
        );
    }
    if let Some(d) = rhi_experiment::replicate::near_difference(rows) {
        use rhi_experiment::verdict::{DECIDED_SE, Direction};
        let verdict = match d.direction() {
            Direction::Larger => "the robot's drift is larger at 10 cm than at 15 cm".to_owned(),
            Direction::Smaller => "the robot's drift is smaller at 10 cm than at 15 cm".to_owned(),
            Direction::Undecided => {
                format!("undecided: the difference is within {DECIDED_SE} SE of 0")
            }
        };
        let _ = writeln!(out, "10 cm − 15 cm: {}: {verdict}", d.describe("cm"));
    }
    out
}

/// Mean drift per modality × synchrony at each distance, as text (the rest of the sweep).
///
/// With the rubber hand's latent on (any summary with a visual drift) a visual-drift
/// column follows the drift.
pub fn format_conditions(summaries: &[Summary]) -> String {
    let visual = summaries.iter().any(|s| !s.visual_drift_mean_cm.is_nan());
    let mut out = String::new();
    let _ = writeln!(
        out,
        "distance | modality       | synchrony | variant      | n  | drift mean ± SD (cm){}",
        if visual { " | visual drift (cm)" } else { "" }
    );
    let _ = writeln!(out, "{}", "-".repeat(if visual { 100 } else { 80 }));
    for s in summaries {
        let visual_cell = if visual {
            format!(
                " | {}",
                pm(Some(s.visual_drift_mean_cm), Some(s.visual_drift_sd_cm))
            )
        } else {
            String::new()
        };
        let _ = writeln!(
            out,
            "{:8.0} | {:<14} | {:<9} | {:<12} | {:<2} | {}{}{}{}",
            s.distance_cm,
            serde_name(&s.modality),
            serde_name(&s.synchrony),
            serde_name(&s.variant),
            s.n,
            pm(Some(s.drift_mean_cm), Some(s.drift_sd_cm)),
            visual_cell,
            // The swept estimator parameters of a model-parameter study, if any.
            if s.params.is_empty() { "" } else { " | " },
            s.params.describe(),
        );
    }
    out
}

/// The summary of `account` in one condition.
pub fn compare_cell(
    summaries: &[CompareSummary],
    account: Account,
    distance_cm: f64,
    synchrony: Synchrony,
    stimulation_s: f64,
) -> Option<&CompareSummary> {
    summaries.iter().find(|s| {
        s.account == account
            && s.distance_cm == distance_cm
            && s.synchrony == synchrony
            && s.stimulation_s == stimulation_s
    })
}

/// The distance where the causal-inference observer is most undecided after the longest
/// synchronous stimulation: the mean posterior of a common cause nearest 0.5 (the
/// middle distance when no read-out was run).
pub fn undecided_distance(config: &CompareConfig, summaries: &[CompareSummary]) -> f64 {
    let last = config
        .stimulation_s
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let undecided = summaries
        .iter()
        .filter(|s| {
            matches!(s.account, Account::CausalInference(_))
                && s.synchrony == Synchrony::Synchronous
                && s.stimulation_s == last
                && s.posterior_mean.is_finite()
        })
        .min_by(|a, b| {
            (a.posterior_mean - 0.5)
                .abs()
                .total_cmp(&(b.posterior_mean - 0.5).abs())
        });
    undecided.map_or_else(
        || config.distances_cm[config.distances_cm.len() / 2],
        |s| s.distance_cm,
    )
}

/// What `rhi compare` prints: for each synchrony, the mean drift of every account at the
/// longest stimulation, the shape of the per-trial drift distributions (bimodality
/// coefficient / fraction intermediate), and the drift against stimulation time at the
/// distance where the causal-inference observer is most undecided.
pub fn format_compare(config: &CompareConfig, summaries: &[CompareSummary]) -> String {
    let accounts = config.accounts();
    let mut times = config.stimulation_s.clone();
    times.sort_by(f64::total_cmp);
    times.dedup();
    let Some(&last) = times.last() else {
        return String::new();
    };
    let mut out = String::new();
    let header = |out: &mut String, first: &str, posterior: bool| {
        let _ = write!(out, "{first:>8} |");
        for a in &accounts {
            let _ = write!(out, " {:>15} |", a.label());
        }
        if posterior {
            let _ = write!(out, " {:>6}", "P(C=1)");
        }
        let _ = writeln!(out);
        let _ = writeln!(out, "{}", "-".repeat(10 + 18 * accounts.len() + 7));
    };
    let posterior_of = |d: f64, s: Synchrony, t: f64| {
        accounts
            .iter()
            .filter_map(|&a| compare_cell(summaries, a, d, s, t))
            .find(|c| c.posterior_mean.is_finite())
            .map_or_else(
                || format!("{:>6}", "—"),
                |c| format!("{:6.2}", c.posterior_mean),
            )
    };
    for &synchrony in &config.synchrony {
        let name = serde_name(&synchrony);
        let n = config.seeds;
        let _ = writeln!(
            out,
            "Drift toward the rubber hand after {last} s of {name} stroking, cm \
             (mean ± SD over {n} trials)"
        );
        header(&mut out, "distance", true);
        for &d in &config.distances_cm {
            let _ = write!(out, "{d:8.0} |");
            for &a in &accounts {
                let cell = compare_cell(summaries, a, d, synchrony, last);
                let _ = write!(
                    out,
                    " {:>15} |",
                    pm(cell.map(|c| c.drift_mean_cm), cell.map(|c| c.drift_sd_cm))
                );
            }
            let _ = writeln!(out, " {}", posterior_of(d, synchrony, last));
        }
        let _ = writeln!(
            out,
            "\nShape of the per-trial drifts ({name}, {last} s): bimodality coefficient / \
             fraction intermediate\n(BC > 0.555 suggests two modes; a normal distribution \
             has BC 0.33 and 0.59 intermediate, two separated clusters 0 intermediate)"
        );
        header(&mut out, "distance", false);
        for &d in &config.distances_cm {
            let _ = write!(out, "{d:8.0} |");
            for &a in &accounts {
                let cell = compare_cell(summaries, a, d, synchrony, last);
                let text = cell.map_or_else(
                    || "—".to_owned(),
                    |c| format!("{} / {}", num(c.bimodality), num(c.intermediate_fraction)),
                );
                let _ = write!(out, " {text:>15} |");
            }
            let _ = writeln!(out);
        }
        let _ = writeln!(out);
    }
    let d = undecided_distance(config, summaries);
    let _ = writeln!(
        out,
        "Drift against stimulation time at {d} cm (synchronous; where the causal-inference \
         observer is most undecided), cm"
    );
    header(&mut out, "time (s)", true);
    for &t in &times {
        let _ = write!(out, "{t:8.0} |");
        for &a in &accounts {
            let cell = compare_cell(summaries, a, d, Synchrony::Synchronous, t);
            let _ = write!(
                out,
                " {:>15} |",
                pm(cell.map(|c| c.drift_mean_cm), cell.map(|c| c.drift_sd_cm))
            );
        }
        let _ = writeln!(out, " {}", posterior_of(d, Synchrony::Synchronous, t));
    }
    out
}

fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.2}")
    } else {
        "—".to_owned()
    }
}

/// The printed table of `rhi compare --region`: per distance and account, the fraction of
/// the region's points where the drift is graded and where it is all-or-none.
pub fn format_region(
    result: &rhi_experiment::region::Region,
    options: &rhi_experiment::region::RegionOptions,
) -> String {
    let mut accounts: Vec<rhi_experiment::Account> = Vec::new();
    for s in &result.summary {
        if !accounts.contains(&s.account) {
            accounts.push(s.account);
        }
    }
    let mut out = String::new();
    let fe_points = result
        .summary
        .iter()
        .find(|s| matches!(s.account, rhi_experiment::Account::FreeEnergy(_)))
        .map_or(0, |s| s.points);
    let _ = writeln!(
        out,
        "The verdict over a region (Δχ² ≤ {} of the calibration: χ² min {:.3}; {} free-energy \
         points, the fit included; causal inference over σ_felt {:?} cm, σ_seen {:?} cm, \
         p_common {:?}; {} synchronous trials per point and distance in each of {} blocks of \
         seeds; ± is the seed-to-seed SE of a share over the blocks)",
        options.delta_chi2,
        result.chi2_min,
        fe_points,
        options.sigma_felt_cm,
        options.sigma_seen_cm,
        options.p_common,
        options.seeds,
        options.blocks
    );
    let _ = writeln!(
        out,
        "Fraction of the points where the drift is graded / all-or-none (graded: ≥ 0.3 \
         intermediate and BC < 5/9; all-or-none: < 0.3 intermediate and BC ≥ 5/9)\n"
    );
    let _ = write!(out, "{:>8} |", "distance");
    for a in &accounts {
        let _ = write!(out, " {:>23} |", a.label());
    }
    let _ = writeln!(out);
    let _ = writeln!(out, "{}", "-".repeat(10 + 26 * accounts.len()));
    for &d in &options.distances_cm {
        let _ = write!(out, "{d:8.0} |");
        for &a in &accounts {
            let cell = result
                .summary
                .iter()
                .find(|s| s.account == a && s.distance_cm == d);
            let text = cell.map_or_else(
                || "—".to_owned(),
                |s| {
                    if s.blocks > 1 {
                        format!(
                            "{:.2}±{:.2} / {:.2}±{:.2}",
                            s.graded, s.graded_se, s.all_or_none, s.all_or_none_se
                        )
                    } else {
                        format!("{:.2} / {:.2}", s.graded, s.all_or_none)
                    }
                },
            );
            let _ = write!(out, " {text:>23} |");
        }
        let _ = writeln!(out);
    }
    out
}
