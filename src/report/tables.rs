//! The robot-vs-human table of `rhi replicate`.

use rhi_core::fe::{Modality, VisuoTactile};
use rhi_sim::experiment::{HumanDrift, Summary, serde_name};
use rhi_sim::experimenter::Synchrony;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// One distance of the comparison: the human drift of Table I beside the robot's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComparisonRow {
    /// Distance between the real and the fake hand, cm.
    pub distance_cm: f64,
    /// Human mean drift, cm (`None` where the paper has no human condition).
    pub human_mean_cm: Option<f64>,
    /// Human standard deviation, cm.
    pub human_sd_cm: Option<f64>,
    /// Human participants (df + 1).
    pub human_n: Option<u32>,
    /// Robot mean drift over seeds, cm.
    pub robot_mean_cm: Option<f64>,
    /// Robot standard deviation over seeds, cm.
    pub robot_sd_cm: Option<f64>,
    /// Robot trials.
    pub robot_n: Option<usize>,
    /// Human relative drift (mean / distance).
    pub human_relative: Option<f64>,
    /// Robot relative drift (mean / distance).
    pub robot_relative: Option<f64>,
}

/// The robot summaries that stand for "the robot" in the comparison: synchronous
/// stimulation with every modality on, with the given visuo-tactile reading.
pub fn robot_reference(summaries: &[Summary], variant: VisuoTactile) -> Vec<&Summary> {
    summaries
        .iter()
        .filter(|s| {
            s.modality == Modality::Both
                && s.synchrony == Synchrony::Synchronous
                && s.variant == variant
        })
        .collect()
}

/// Joins the human Table I and the robot summaries by distance (sorted by distance).
pub fn comparison(human: &[HumanDrift], robot: &[&Summary]) -> Vec<ComparisonRow> {
    let mut distances: Vec<f64> = human
        .iter()
        .map(|h| h.distance_cm)
        .chain(robot.iter().map(|r| r.distance_cm))
        .collect();
    distances.sort_by(f64::total_cmp);
    distances.dedup();
    distances
        .into_iter()
        .map(|d| {
            let h = human.iter().find(|h| h.distance_cm == d);
            let r = robot.iter().find(|r| r.distance_cm == d);
            ComparisonRow {
                distance_cm: d,
                human_mean_cm: h.map(|h| h.mean_mm / 10.0),
                human_sd_cm: h.map(|h| h.std_mm / 10.0),
                human_n: h.map(HumanDrift::n),
                robot_mean_cm: r.map(|r| r.drift_mean_cm),
                robot_sd_cm: r.map(|r| r.drift_sd_cm),
                robot_n: r.map(|r| r.n),
                human_relative: h.map(HumanDrift::relative_drift),
                robot_relative: r.map(|r| r.relative_mean),
            }
        })
        .collect()
}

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
pub fn format_comparison(rows: &[ComparisonRow]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "distance | human drift (cm) | robot drift (cm) | rel. human | rel. robot"
    );
    let _ = writeln!(
        out,
        "   (cm)  |   mean ± SD      |   mean ± SD      |            |"
    );
    let _ = writeln!(out, "{}", "-".repeat(72));
    for r in rows {
        let _ = writeln!(
            out,
            "{:8.0} | {:>16} | {:>16} | {:>10} | {:>10}",
            r.distance_cm,
            pm(r.human_mean_cm, r.human_sd_cm),
            pm(r.robot_mean_cm, r.robot_sd_cm),
            rel(r.human_relative),
            rel(r.robot_relative),
        );
    }
    out
}

/// Mean drift per modality × synchrony at each distance, as text (the rest of the sweep).
pub fn format_conditions(summaries: &[Summary]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "distance | modality       | synchrony | variant      | n  | drift mean ± SD (cm)"
    );
    let _ = writeln!(out, "{}", "-".repeat(80));
    for s in summaries {
        let _ = writeln!(
            out,
            "{:8.0} | {:<14} | {:<9} | {:<12} | {:<2} | {}{}{}",
            s.distance_cm,
            serde_name(&s.modality),
            serde_name(&s.synchrony),
            serde_name(&s.variant),
            s.n,
            pm(Some(s.drift_mean_cm), Some(s.drift_sd_cm)),
            // The swept estimator parameters of a model-parameter study, if any.
            if s.params.is_empty() { "" } else { " | " },
            s.params.describe(),
        );
    }
    out
}
