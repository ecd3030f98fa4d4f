//! The text tables of `rhi replicate` (robot vs human) and `rhi compare`: how the tables
//! that rhi-experiment computes are printed.

use rhi_experiment::tables::ComparisonRow;
use rhi_experiment::{Account, CompareConfig, CompareSummary, NearDistance, Summary, serde_name};
use rhi_sim::experimenter::Synchrony;
use std::fmt::Write as _;

/// How the cells of a [`TextTable`] column are aligned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Align {
    /// Padded on the right.
    Left,
    /// Padded on the left (numbers).
    Right,
}

/// A column of a [`TextTable`]: its least width and how its header and cells are aligned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Column {
    /// The column is at least this wide (characters), wider when a cell is.
    pub min_width: usize,
    /// Alignment of the header lines' cells.
    pub header: Align,
    /// Alignment of the rows' cells.
    pub cells: Align,
}

impl Column {
    /// A column at least `min_width` wide, its header left-aligned, its cells right-aligned.
    #[must_use]
    pub const fn number(min_width: usize) -> Self {
        Self {
            min_width,
            header: Align::Left,
            cells: Align::Right,
        }
    }

    /// A column at least `min_width` wide, header and cells left-aligned.
    #[must_use]
    pub const fn text(min_width: usize) -> Self {
        Self {
            min_width,
            header: Align::Left,
            cells: Align::Left,
        }
    }
}

/// A text table whose every column is as wide as its widest cell (in characters, so `±`
/// and `—` count one), at least its [`Column::min_width`]: a negative, long or missing value
/// widens its column instead of shifting the columns after it. Cells are joined by
/// ` | `; the header lines, a rule of `-` as wide as the table, then the rows; trailing
/// spaces are trimmed.
#[derive(Debug, Clone, Default)]
pub struct TextTable {
    columns: Vec<Column>,
    header: Vec<Vec<String>>,
    rows: Vec<Vec<String>>,
}

impl TextTable {
    /// An empty table of these columns.
    #[must_use]
    pub fn new(columns: Vec<Column>) -> Self {
        Self {
            columns,
            header: Vec::new(),
            rows: Vec::new(),
        }
    }

    /// Adds a header line (missing cells are blank).
    pub fn header<S: ToString>(&mut self, cells: &[S]) -> &mut Self {
        self.header
            .push(cells.iter().map(ToString::to_string).collect());
        self
    }

    /// Adds a row (missing cells are blank).
    pub fn row(&mut self, cells: Vec<String>) -> &mut Self {
        self.rows.push(cells);
        self
    }

    /// The width of every column: its widest header or row cell, at least its least width.
    #[must_use]
    pub fn widths(&self) -> Vec<usize> {
        self.columns
            .iter()
            .enumerate()
            .map(|(i, c)| {
                self.header
                    .iter()
                    .chain(&self.rows)
                    .filter_map(|line| line.get(i))
                    .map(|cell| cell.chars().count())
                    .fold(c.min_width, usize::max)
            })
            .collect()
    }

    /// The table's width: its columns and separators.
    #[must_use]
    pub fn width(&self) -> usize {
        let widths = self.widths();
        widths.iter().sum::<usize>() + 3 * widths.len().saturating_sub(1)
    }

    fn line(&self, out: &mut String, cells: &[String], widths: &[usize], header: bool) {
        let mut line = String::new();
        for (i, (column, &w)) in self.columns.iter().zip(widths).enumerate() {
            if i > 0 {
                line.push_str(" | ");
            }
            let cell = cells.get(i).map_or("", String::as_str);
            let align = if header { column.header } else { column.cells };
            let _ = match align {
                Align::Left => write!(line, "{cell:<w$}"),
                Align::Right => write!(line, "{cell:>w$}"),
            };
        }
        let _ = writeln!(out, "{}", line.trim_end());
    }

    /// The table as text, every line ending with a newline.
    #[must_use]
    pub fn render(&self) -> String {
        let widths = self.widths();
        let mut out = String::new();
        for cells in &self.header {
            self.line(&mut out, cells, &widths, true);
        }
        let _ = writeln!(out, "{}", "-".repeat(self.width()));
        for cells in &self.rows {
            self.line(&mut out, cells, &widths, false);
        }
        out
    }
}

fn pm(mean: Option<f64>, sd: Option<f64>) -> String {
    match (mean, sd) {
        (Some(m), Some(s)) if m.is_finite() || s.is_finite() => {
            format!("{} ± {}", fixed(m, 2, 6), fixed(s, 2, 5))
        }
        _ => format!("{:>14}", "—"),
    }
}

/// `v` with `decimals` decimals, right-aligned in `width`; a value that rounds to zero is
/// written without a sign ("0.00", never "-0.00"); NaN is "—".
pub fn fixed(v: f64, decimals: usize, width: usize) -> String {
    if v.is_nan() {
        return format!("{:>width$}", "—");
    }
    let text = format!("{v:.decimals$}");
    let text = match text.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_owned(),
        _ => text,
    };
    format!("{text:>width$}")
}

fn rel(v: Option<f64>) -> String {
    v.map_or_else(|| format!("{:>8}", "—"), |v| fixed(v, 3, 8))
}

/// The comparison as the aligned text table `rhi replicate` prints.
///
/// With the rubber hand's latent on (any row with a robot visual drift) two more columns
/// follow: the humans' visual drift (the paper reports 30 cm only) and the robot's.
pub fn format_comparison(rows: &[ComparisonRow]) -> String {
    let visual = rows.iter().any(|r| r.robot_visual_mean_cm.is_some());
    let mut columns = vec![
        Column::number(8),
        Column::number(16),
        Column::number(16),
        Column::number(10),
        Column::number(10),
    ];
    let mut first = vec![
        "distance",
        "human drift (cm)",
        "robot drift (cm)",
        "rel. human",
        "rel. robot",
    ];
    let mut second = vec!["   (cm)", "  mean ± SD", "  mean ± SD", "", ""];
    if visual {
        columns.extend([Column::number(17), Column::number(17)]);
        first.extend(["human visual (cm)", "robot visual (cm)"]);
        second.extend(["  mean ± SD", "  mean ± SD"]);
    }
    let mut table = TextTable::new(columns);
    table.header(&first).header(&second);
    for r in rows {
        let mut cells = vec![
            format!("{:.0}", r.distance_cm),
            pm(r.human_mean_cm, r.human_sd_cm),
            pm(r.robot_mean_cm, r.robot_sd_cm),
            rel(r.human_relative),
            rel(r.robot_relative),
        ];
        if visual {
            cells.push(pm(r.human_visual_mean_cm, r.human_visual_sd_cm));
            cells.push(pm(r.robot_visual_mean_cm, r.robot_visual_sd_cm));
        }
        table.row(cells);
    }
    let mut out = table.render();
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
    let mut table = TextTable::new(vec![
        Column::number(8),
        Column::text(10),
        Column::text(12),
        Column::text(2),
        Column::text(14),
    ]);
    table.header(&[
        "distance",
        "preset",
        "read-out",
        "n",
        "robot drift mean ± SD (cm)",
    ]);
    for r in rows {
        table.row(vec![
            format!("{:.0}", r.distance_cm),
            r.preset.to_string(),
            serde_name(&r.readout),
            r.n.to_string(),
            pm(Some(r.drift_mean_cm), Some(r.drift_sd_cm)),
        ]);
    }
    let mut out = table.render();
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
/// column follows the drift; the swept estimator parameters of a model-parameter study,
/// if any, come last.
pub fn format_conditions(summaries: &[Summary]) -> String {
    let visual = summaries.iter().any(|s| !s.visual_drift_mean_cm.is_nan());
    let params = summaries.iter().any(|s| !s.params.is_empty());
    let mut columns = vec![
        Column::number(8),
        Column::text(14),
        Column::text(9),
        Column::text(12),
        Column::text(2),
        Column::text(20),
    ];
    let mut header = vec![
        "distance",
        "modality",
        "synchrony",
        "variant",
        "n",
        "drift mean ± SD (cm)",
    ];
    if visual {
        columns.push(Column::text(17));
        header.push("visual drift (cm)");
    }
    if params {
        columns.push(Column::text(0));
        header.push("parameters");
    }
    let mut table = TextTable::new(columns);
    table.header(&header);
    for s in summaries {
        let mut cells = vec![
            format!("{:.0}", s.distance_cm),
            serde_name(&s.modality),
            serde_name(&s.synchrony),
            serde_name(&s.variant),
            s.n.to_string(),
            pm(Some(s.drift_mean_cm), Some(s.drift_sd_cm)),
        ];
        if visual {
            cells.push(pm(Some(s.visual_drift_mean_cm), Some(s.visual_drift_sd_cm)));
        }
        if params {
            cells.push(s.params.describe());
        }
        table.row(cells);
    }
    table.render()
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
    // A table of the accounts' columns (and the posterior's), its first column `first`.
    let table = |first: &str, posterior: bool| {
        let right = Column {
            header: Align::Right,
            ..Column::number(15)
        };
        let mut columns = vec![Column {
            min_width: 8,
            ..right
        }];
        columns.extend(accounts.iter().map(|_| right));
        let mut header = vec![first.to_owned()];
        header.extend(accounts.iter().map(|a| a.label()));
        if posterior {
            columns.push(Column {
                min_width: 6,
                ..right
            });
            header.push("P(C=1)".to_owned());
        }
        let mut table = TextTable::new(columns);
        table.header(&header);
        table
    };
    let posterior_of = |d: f64, s: Synchrony, t: f64| {
        accounts
            .iter()
            .filter_map(|&a| compare_cell(summaries, a, d, s, t))
            .find(|c| c.posterior_mean.is_finite())
            .map_or_else(|| "—".to_owned(), |c| fixed(c.posterior_mean, 2, 6))
    };
    let drifts = |d: f64, s: Synchrony, t: f64| {
        let mut cells = Vec::new();
        for &a in &accounts {
            let cell = compare_cell(summaries, a, d, s, t);
            cells.push(pm(
                cell.map(|c| c.drift_mean_cm),
                cell.map(|c| c.drift_sd_cm),
            ));
        }
        cells
    };
    for &synchrony in &config.synchrony {
        let name = serde_name(&synchrony);
        let n = config.seeds;
        let _ = writeln!(
            out,
            "Drift toward the rubber hand after {last} s of {name} stroking, cm \
             (mean ± SD over {n} trials)"
        );
        let mut means = table("distance", true);
        for &d in &config.distances_cm {
            let mut cells = vec![format!("{d:.0}")];
            cells.extend(drifts(d, synchrony, last));
            cells.push(posterior_of(d, synchrony, last));
            means.row(cells);
        }
        out.push_str(&means.render());
        let _ = writeln!(
            out,
            "\nShape of the per-trial drifts ({name}, {last} s): bimodality coefficient / \
             fraction intermediate\n(BC > 0.555 suggests two modes; a normal distribution \
             has BC 0.33 and 0.59 intermediate, two separated clusters 0 intermediate)"
        );
        let mut shapes = table("distance", false);
        for &d in &config.distances_cm {
            let mut cells = vec![format!("{d:.0}")];
            for &a in &accounts {
                let cell = compare_cell(summaries, a, d, synchrony, last);
                cells.push(cell.map_or_else(
                    || "—".to_owned(),
                    |c| format!("{} / {}", num(c.bimodality), num(c.intermediate_fraction)),
                ));
            }
            shapes.row(cells);
        }
        out.push_str(&shapes.render());
        let _ = writeln!(out);
    }
    let d = undecided_distance(config, summaries);
    let _ = writeln!(
        out,
        "Drift against stimulation time at {d} cm (synchronous; where the causal-inference \
         observer is most undecided), cm"
    );
    let mut over_time = table("time (s)", true);
    for &t in &times {
        let mut cells = vec![format!("{t:.0}")];
        cells.extend(drifts(d, Synchrony::Synchronous, t));
        cells.push(posterior_of(d, Synchrony::Synchronous, t));
        over_time.row(cells);
    }
    out.push_str(&over_time.render());
    out
}

fn num(v: f64) -> String {
    if v.is_finite() {
        fixed(v, 2, 0)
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
    let right = Column {
        header: Align::Right,
        ..Column::number(15)
    };
    let mut columns = vec![Column {
        min_width: 8,
        ..right
    }];
    columns.extend(accounts.iter().map(|_| right));
    let mut header = vec!["distance".to_owned()];
    header.extend(accounts.iter().map(|a| a.label()));
    let mut table = TextTable::new(columns);
    table.header(&header);
    for &d in &options.distances_cm {
        let mut cells = vec![format!("{d:.0}")];
        for &a in &accounts {
            let cell = result
                .summary
                .iter()
                .find(|s| s.account == a && s.distance_cm == d);
            cells.push(cell.map_or_else(
                || "—".to_owned(),
                |s| {
                    if s.blocks > 1 {
                        format!(
                            "{}±{} / {}±{}",
                            fixed(s.graded, 2, 0),
                            fixed(s.graded_se, 2, 0),
                            fixed(s.all_or_none, 2, 0),
                            fixed(s.all_or_none_se, 2, 0)
                        )
                    } else {
                        format!("{} / {}", fixed(s.graded, 2, 0), fixed(s.all_or_none, 2, 0))
                    }
                },
            ));
        }
        table.row(cells);
    }
    out.push_str(&table.render());
    out
}

/// The robot against the humans per distance, as `rhi calibrate` prints it.
pub fn format_calibration_points(points: &[rhi_experiment::calibrate::CalibrationPoint]) -> String {
    let mut table = TextTable::new(vec![
        Column::number(8),
        Column::number(21),
        Column::number(20),
        Column {
            header: Align::Right,
            ..Column::number(6)
        },
    ]);
    table.header(&[
        "distance",
        "human mean ± SEM (cm)",
        "robot mean ± SD (cm)",
        "z",
    ]);
    for p in points {
        table.row(vec![
            format!("{:.0}", p.distance_cm),
            format!(
                "{} ± {}",
                fixed(p.human_mean_cm, 3, 0),
                fixed(p.human_sem_cm, 3, 6)
            ),
            format!(
                "{} ± {}",
                fixed(p.robot_mean_cm, 3, 0),
                fixed(p.robot_sd_cm, 3, 6)
            ),
            fixed(p.z, 2, 6),
        ]);
    }
    table.render()
}

/// A profile's bound: its value, or "open" where the profile did not cross the threshold.
fn open_or_nan(v: f64) -> String {
    if v.is_finite() {
        fixed(v, 4, 0)
    } else {
        "open".to_owned()
    }
}

/// The profile intervals of `rhi calibrate --profile`.
pub fn format_profile_intervals(intervals: &[rhi_experiment::profile::ProfileInterval]) -> String {
    let mut table = TextTable::new(vec![
        Column {
            header: Align::Left,
            ..Column::text(9)
        },
        Column {
            header: Align::Right,
            ..Column::number(8)
        },
        Column::number(21),
        Column::number(21),
        Column::number(20),
        Column::number(21),
    ]);
    table.header(&[
        "parameter",
        "best",
        "Δχ² ≤ 1: low … high",
        "Δχ² ≤ 4: low … high",
        "drift 5 cm (Δχ² ≤ 4)",
        "drift 10 cm (Δχ² ≤ 4)",
    ]);
    for i in intervals {
        table.row(vec![
            i.parameter.clone(),
            fixed(i.best, 4, 0),
            format!("{} … {}", open_or_nan(i.lo_1), open_or_nan(i.hi_1)),
            format!("{} … {}", open_or_nan(i.lo_4), open_or_nan(i.hi_4)),
            format!(
                "{} … {} cm",
                fixed(i.drift_5cm_lo_4, 3, 0),
                fixed(i.drift_5cm_hi_4, 3, 0)
            ),
            format!(
                "{} … {} cm",
                fixed(i.drift_10cm_lo_4, 3, 0),
                fixed(i.drift_10cm_hi_4, 3, 0)
            ),
        ]);
    }
    table.render()
}

/// The bootstrap intervals of `rhi calibrate --bootstrap`.
pub fn format_bootstrap_intervals(
    intervals: &[rhi_experiment::bootstrap::BootstrapInterval],
) -> String {
    let mut table = TextTable::new(vec![
        Column::text(10),
        Column {
            header: Align::Right,
            ..Column::number(9)
        },
        Column {
            header: Align::Right,
            ..Column::number(8)
        },
        Column::number(21),
        Column::number(21),
    ]);
    table.header(&[
        "quantity",
        "estimate",
        "median",
        "68 %: 16 … 84 %",
        "95 %: 2.5 … 97.5 %",
    ]);
    for i in intervals {
        table.row(vec![
            i.quantity.clone(),
            fixed(i.estimate, 4, 0),
            fixed(i.median, 4, 0),
            format!("{} … {}", fixed(i.lo_68, 4, 0), fixed(i.hi_68, 4, 0)),
            format!("{} … {}", fixed(i.lo_95, 4, 0), fixed(i.hi_95, 4, 0)),
        ]);
    }
    table.render()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rhi_experiment::calibrate::CalibrationPoint;
    use rhi_experiment::{EstimatorParams, Readout};

    /// The character columns of the `|` separators of every line but the rule, which must
    /// be one and the same, and the rule as wide as the widest line.
    fn assert_aligned(text: &str) {
        let lines: Vec<&str> = text.lines().collect();
        let rule = lines
            .iter()
            .find(|l| !l.is_empty() && l.chars().all(|c| c == '-'))
            .unwrap_or_else(|| panic!("no rule in\n{text}"));
        let bars = |l: &str| -> Vec<usize> {
            l.chars()
                .enumerate()
                .filter(|&(_, c)| c == '|')
                .map(|(i, _)| i)
                .collect()
        };
        let table: Vec<&str> = lines
            .iter()
            .copied()
            .filter(|l| l.contains(" | "))
            .collect();
        let first = bars(table[0]);
        for line in &table {
            // A line may end before its last cells (blank header cells are trimmed).
            let b = bars(line);
            assert_eq!(b, first[..b.len()], "misaligned:\n{text}");
            assert!(line.chars().count() <= rule.chars().count(), "{text}");
        }
    }

    fn comparison_row(distance_cm: f64, mean: f64, sd: f64, relative: f64) -> ComparisonRow {
        ComparisonRow {
            distance_cm,
            human_mean_cm: Some(1.49),
            human_sd_cm: Some(2.71),
            human_n: Some(10),
            robot_mean_cm: Some(mean),
            robot_sd_cm: Some(sd),
            robot_n: Some(10),
            human_relative: None,
            robot_relative: Some(relative),
            readout: Readout::End,
            human_visual_mean_cm: None,
            human_visual_sd_cm: None,
            robot_visual_mean_cm: Some(-mean),
            robot_visual_sd_cm: Some(sd),
        }
    }

    #[test]
    fn a_negative_or_wide_value_shifts_no_column_of_the_comparison() {
        let text = format_comparison(&[
            comparison_row(15.0, 1.39, 0.03, 0.092),
            comparison_row(20.0, -1234.567, 12_345.6, -81.5),
            comparison_row(150.0, -0.004, 0.0, -0.0001),
        ]);
        assert_aligned(&text);
        assert!(!text.contains("-0.00"), "{text}");
    }

    #[test]
    fn long_names_and_negative_drifts_shift_no_column_of_the_conditions() {
        use rhi_core::fe::{Modality, VisuoTactile};
        use rhi_sim::experimenter::Synchrony;
        use rhi_sim::fake_arm::Side;
        let summary = |synchrony, mean: f64, n| Summary {
            distance_cm: 15.0,
            side: Side::Medial,
            modality: Modality::VisuoTactile,
            synchrony,
            variant: VisuoTactile::GatedFusion,
            params: EstimatorParams::default(),
            n,
            drift_mean_cm: mean,
            drift_sd_cm: 0.5,
            relative_mean: 0.0,
            relative_sd: 0.0,
            readout: Readout::End,
            visual_drift_mean_cm: f64::NAN,
            visual_drift_sd_cm: f64::NAN,
        };
        let text = format_conditions(&[
            summary(Synchrony::Synchronous, 3.29, 10),
            summary(Synchrony::Asynchronous, -0.03, 1000),
            summary(Synchrony::Asynchronous, -123.456, 2),
        ]);
        assert_aligned(&text);
        let near = format_near(&[
            NearDistance {
                distance_cm: 5.0,
                preset: "calibrated-localisation".to_owned(),
                readout: Readout::CycleMean,
                n: 100,
                drift_mean_cm: -0.63,
                drift_sd_cm: 0.06,
            },
            NearDistance {
                distance_cm: 10.0,
                preset: "paper".to_owned(),
                readout: Readout::End,
                n: 2,
                drift_mean_cm: 1.13,
                drift_sd_cm: 0.04,
            },
        ]);
        assert_aligned(near.split("10 cm −").next().unwrap_or(""));
    }

    #[test]
    fn the_calibration_points_are_aligned_with_negative_and_wide_values() {
        let point = |distance_cm, robot_mean_cm, z| CalibrationPoint {
            distance_cm,
            human_mean_cm: 1.489,
            human_sem_cm: 0.606,
            robot_mean_cm,
            robot_sd_cm: 0.048,
            z,
        };
        let text = format_calibration_points(&[
            point(15.0, 1.346, -0.24),
            point(20.0, -12_345.678, -1234.5),
            point(25.0, -0.0001, -0.001),
        ]);
        assert_aligned(&text);
        assert!(!text.contains("-0.00"), "{text}");
    }

    #[test]
    fn fixed_writes_no_negative_zero() {
        assert_eq!(fixed(-0.0001, 2, 0), "0.00");
        assert_eq!(fixed(-0.0, 1, 0), "0.0");
        assert_eq!(fixed(-0.006, 2, 6), " -0.01");
        assert_eq!(fixed(f64::NAN, 2, 3), "  —");
    }
}
