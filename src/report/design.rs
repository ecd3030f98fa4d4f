//! The figures of `rhi design`: the power against the number of participants, per
//! design, and each rival's predicted drift over the chosen design with its spread.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use rhi_experiment::design::{DesignRow, PredictionRow};

use super::ReportError;
use super::figures::{
    Backend, LegendEntry, PALETTE, PanelLayout, PixelRect, Sample, draw_bar_series, draw_line,
    legend_below, mesh_chart, range_of, svg_and_png_generic,
};

pub use super::figures::BarLine;

/// The most designs the power figure draws (the recommended one's family first, then the
/// best by power per participant-hour).
pub const POWER_LINES: usize = 8;

/// The power figure's lines: designs that differ only in N form a line (power ± 2 SE
/// against N); the line of `recommended` first, then the others in the table's order
/// (ranked), at most [`POWER_LINES`].
pub fn power_lines(rows: &[DesignRow], recommended: Option<usize>) -> Vec<BarLine> {
    type Key = (String, u64, String, &'static str, u32);
    let key = |r: &DesignRow| -> Key {
        (
            r.distances_cm.clone(),
            r.stimulation_s.to_bits(),
            r.delays_s.clone(),
            r.synchrony.name(),
            r.repeats,
        )
    };
    let mut order: Vec<Key> = Vec::new();
    if let Some(r) = recommended.and_then(|i| rows.iter().find(|r| r.design == i)) {
        order.push(key(r));
    }
    for r in rows {
        let k = key(r);
        if !order.contains(&k) {
            order.push(k);
        }
    }
    order
        .into_iter()
        .take(POWER_LINES)
        .enumerate()
        .map(|(i, k)| {
            let mut points: Vec<(f64, f64, f64)> = rows
                .iter()
                .filter(|r| key(r) == k)
                .map(|r| (r.participants as f64, r.power, 2.0 * r.power_se))
                .collect();
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            let name = format!(
                "{} cm, {} s, delays {} s, {}, R = {}{}",
                k.0.replace(';', "/"),
                f64::from_bits(k.1),
                k.2.replace(';', "/"),
                k.3,
                k.4,
                if i == 0 && recommended.is_some() {
                    " (recommended)"
                } else {
                    ""
                }
            );
            (name, i, false, points)
        })
        .collect()
}

/// The drift figure's lines: per rival and stroking, mean drift ± its population SD
/// against distance (solid: free energy and causal inference; dashed: the nulls), each
/// line shifted sideways by a few millimetres so that the bars stay apart.
pub fn drift_lines(predictions: &[PredictionRow]) -> Vec<BarLine> {
    let mut keys: Vec<(String, String)> = Vec::new();
    for p in predictions {
        let k = (p.model.clone(), p.stroking.clone());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let mut models: Vec<String> = Vec::new();
    for p in predictions {
        if !models.contains(&p.model) {
            models.push(p.model.clone());
        }
    }
    let centre = (keys.len() as f64 - 1.0) / 2.0;
    keys.into_iter()
        .enumerate()
        .map(|(i, (model, stroking))| {
            let colour = models.iter().position(|m| *m == model).unwrap_or(0);
            let shift = 0.12 * (i as f64 - centre);
            let points: Vec<(f64, f64, f64)> = predictions
                .iter()
                .filter(|p| p.model == model && p.stroking == stroking)
                .map(|p| (p.distance_cm + shift, p.mean_cm, p.sd_cm))
                .collect();
            let dashed = model.starts_with("null_");
            (format!("{model}, {stroking}"), colour, dashed, points)
        })
        .collect()
}

/// Draws lines with error bars on `root`, the legend under the plot; `hline` a dotted
/// reference level (the target power). Returns the layout.
pub(crate) fn draw_bar_lines<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    (x_desc, y_desc): (&str, &str),
    lines: &[BarLine],
    hline: Option<(f64, &str)>,
) -> Result<PanelLayout, String> {
    let all = || lines.iter().flat_map(|l| l.3.iter());
    let (x0, x1) = range_of(all().map(|p| p.0), 0.05);
    let (y0, y1) = range_of(
        all()
            .flat_map(|p| [p.1 - p.2, p.1 + p.2])
            .chain(hline.map(|h| h.0)),
        0.08,
    );
    let mut entries: Vec<LegendEntry> = Vec::new();
    if let Some((_, name)) = hline {
        entries.push(LegendEntry::new(name, Sample::Line(PALETTE[7], true)));
    }
    entries.extend(lines.iter().map(|(name, colour, dashed, _)| {
        LegendEntry::new(
            name.clone(),
            Sample::Line(PALETTE[*colour % PALETTE.len()], *dashed),
        )
    }));
    let (chart_area, legend) = legend_below(root, &entries)?;
    let mut chart = mesh_chart(
        &chart_area,
        (title, 18),
        (x0..x1, y0..y1),
        (x_desc, y_desc),
        13,
    )?;
    let mut data: Vec<(i32, i32)> = Vec::new();
    if let Some((level, _)) = hline {
        draw_line(
            &mut chart,
            vec![(x0, level), (x1, level)],
            PALETTE[7],
            true,
            None,
        )?;
    }
    draw_bar_series(&mut chart, lines, &mut data)?;
    Ok(PanelLayout {
        plot: PixelRect::of(chart.plotting_area()),
        data: PixelRect::bounding(data),
        legend,
    })
}

/// `stem`.svg and `stem`.png: power against N (mean ± 2 SE) per design, the target as a
/// dotted line.
///
/// # Errors
/// [`ReportError::Figure`] naming the file.
pub fn power_figure(
    stem: &Path,
    rows: &[DesignRow],
    recommended: Option<usize>,
    target: f64,
) -> Result<Vec<PathBuf>, ReportError> {
    let lines = power_lines(rows, recommended);
    let target_name = format!("target power {:.0} %", 100.0 * target);
    let draw = |b: Backend<'_, '_>| {
        let args = (
            "Power of the likelihood-ratio test (fusion vs selection), ± 2 SE",
            ("participants N", "power"),
            &lines[..],
            Some((target, target_name.as_str())),
        );
        match b {
            Backend::Svg(a) => draw_bar_lines(a, args.0, args.1, args.2, args.3),
            Backend::Png(a) => draw_bar_lines(a, args.0, args.1, args.2, args.3),
        }
        .map(drop)
    };
    svg_and_png_generic(stem, (1000, 760), draw)
}

/// `stem`.svg and `stem`.png: every rival's predicted drift over the chosen design
/// (mean ± population SD against distance, one line per stroking).
///
/// # Errors
/// [`ReportError::Figure`] naming the file.
pub fn drift_figure(
    stem: &Path,
    predictions: &[PredictionRow],
    design_name: &str,
) -> Result<Vec<PathBuf>, ReportError> {
    let lines = drift_lines(predictions);
    let title = format!("Predicted drift, mean ± SD between participants: {design_name}");
    let draw = |b: Backend<'_, '_>| {
        let desc = (
            "distance between the hands (cm)",
            "drift toward the rubber hand (cm)",
        );
        match b {
            Backend::Svg(a) => draw_bar_lines(a, &title, desc, &lines, None),
            Backend::Png(a) => draw_bar_lines(a, &title, desc, &lines, None),
        }
        .map(drop)
    };
    let height = 620 + 18 * u32::try_from(lines.len()).unwrap_or(0);
    svg_and_png_generic(stem, (1000, height.min(1800)), draw)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rhi_experiment::design::SynchronyDesign;

    fn row(design: usize, participants: usize, power: f64, delays: &str) -> DesignRow {
        DesignRow {
            rank: 0,
            design,
            distances_cm: "15;20".to_owned(),
            stimulation_s: 10.0,
            delays_s: delays.to_owned(),
            synchrony: SynchronyDesign::SyncOnly,
            repeats: 10,
            participants,
            participant_conditions: 2 * participants,
            participant_hours: participants as f64,
            power,
            power_se: 0.03,
            power_fusion: power,
            power_selection: power,
            wrong: 0.0,
            aic_recovery: power,
            mean_llr_fusion: 1.0,
            mean_llr_selection: 1.0,
            power_per_hour: power / participants as f64,
            studies: 100,
        }
    }

    #[test]
    fn designs_differing_in_n_only_form_one_line_sorted_by_n() {
        let rows = vec![
            row(1, 40, 0.9, "0"),
            row(0, 10, 0.4, "0"),
            row(2, 10, 0.5, "0;0.3"),
        ];
        let lines = power_lines(&rows, Some(2));
        assert_eq!(lines.len(), 2);
        assert!(lines[0].0.contains("recommended") && lines[0].0.contains("0/0.3"));
        let xs: Vec<f64> = lines[1].3.iter().map(|p| p.0).collect();
        assert_eq!(xs, vec![10.0, 40.0]);
        assert!((lines[1].3[0].2 - 0.06).abs() < 1e-12, "± 2 SE");
    }

    #[test]
    fn the_legend_is_under_the_plot_off_the_data() {
        crate::report::figures::register_font().unwrap();
        let rows: Vec<DesignRow> = (0..4)
            .map(|i| row(i, 10 << i, 0.2 * i as f64 + 0.3, "0"))
            .collect();
        let lines = power_lines(&rows, None);
        let mut pixels = vec![255u8; 3 * 1000 * 760];
        let root = BitMapBackend::with_buffer(&mut pixels, (1000, 760)).into_drawing_area();
        let layout = draw_bar_lines(&root, "t", ("x", "y"), &lines, Some((0.8, "target"))).unwrap();
        let legend = layout.legend.unwrap();
        let data = layout.data.unwrap();
        assert!(!legend.overlaps(&data) && !legend.overlaps(&layout.plot));
    }
}
