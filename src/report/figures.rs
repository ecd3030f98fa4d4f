//! The figures of `rhi replicate` and `rhi compare`, drawn with plotters as SVG and PNG.
//!
//! Each figure is drawn by one function generic over the plotters backend, so the SVG and
//! the PNG are the same drawing.

use super::ReportError;
use plotters::coord::Shift;
use plotters::prelude::*;
use rhi_experiment::{CompareConfig, CompareRow, CompareSummary, serde_name};
use rhi_sim::experimenter::Synchrony;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// The font every figure uses, shipped with the project so that no system font is needed.
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
pub(crate) const FAMILY: &str = "sans-serif";

pub(crate) fn register_font() -> Result<(), ReportError> {
    static ONCE: Once = Once::new();
    let mut result = Ok(());
    ONCE.call_once(|| {
        if plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_err() {
            result = Err(ReportError::Figure {
                path: PathBuf::from("assets/fonts/DejaVuSans.ttf"),
                reason: "the embedded font could not be parsed".to_owned(),
            });
        }
    });
    result
}

pub(crate) fn fig_err(path: &Path, e: impl std::fmt::Display) -> ReportError {
    ReportError::Figure {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// A mean with its spread at one distance, for one group (humans or the robot).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriftPoint {
    /// Distance between the real and the fake hand, cm.
    pub distance_cm: f64,
    /// Mean drift toward the fake hand, cm.
    pub mean_cm: f64,
    /// Standard deviation of the drift, cm.
    pub sd_cm: f64,
}

const HUMAN: RGBColor = RGBColor(200, 80, 40);
const ROBOT: RGBColor = RGBColor(30, 90, 180);
const HUMAN_VISUAL: RGBColor = RGBColor(240, 160, 40);
const ROBOT_VISUAL: RGBColor = RGBColor(40, 160, 90);

/// A series of a drift panel: points, colour, legend, horizontal offset (cm).
type DriftSeries<'a> = (&'a [DriftPoint], RGBColor, &'a str, f64);

pub(crate) fn range_of(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = (hi - lo).max(1e-9);
    (lo.min(0.0) - pad * span, hi + pad * span)
}

fn drift_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    y_label: &str,
    human: &[DriftPoint],
    robot: &[DriftPoint],
    extra: &[DriftSeries<'_>],
) -> Result<(), String> {
    let all = human
        .iter()
        .chain(robot.iter())
        .chain(extra.iter().flat_map(|e| e.0.iter()));
    let (y0, y1) = range_of(
        all.clone()
            .flat_map(|p| [p.mean_cm - p.sd_cm, p.mean_cm + p.sd_cm]),
        0.08,
    );
    let (x0, x1) = range_of(all.map(|p| p.distance_cm), 0.08);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FAMILY, 22))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(58)
        .build_cartesian_2d(x0.max(0.0)..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("distance between real and fake hand (cm)")
        .y_desc(y_label)
        .label_style((FAMILY, 14))
        .draw()
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(x0.max(0.0), 0.0), (x1, 0.0)],
            BLACK.mix(0.4),
        )))
        .map_err(|e| e.to_string())?;
    let base: [DriftSeries<'_>; 2] = [
        (human, HUMAN, "humans (Table I)", -0.4),
        (robot, ROBOT, "robot (rhi)", 0.4),
    ];
    for &(points, colour, name, dx) in base.iter().chain(extra) {
        if points.is_empty() {
            continue;
        }
        chart
            .draw_series(points.iter().map(|p| {
                ErrorBar::new_vertical(
                    p.distance_cm + dx,
                    p.mean_cm - p.sd_cm,
                    p.mean_cm,
                    p.mean_cm + p.sd_cm,
                    colour.stroke_width(2),
                    8,
                )
            }))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(LineSeries::new(
                points.iter().map(|p| (p.distance_cm + dx, p.mean_cm)),
                colour.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .label_font((FAMILY, 14))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.3))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// The paper's "results" figure: (a) drift in cm and (b) relative drift, against distance,
/// humans (mean ± SD of Table I) beside the robot (mean ± SD over seeds).
///
/// `relative` points carry drift/distance (dimensionless) in `mean_cm`/`sd_cm`.
///
/// `visual` (with the rubber hand's latent on): the humans' and the robot's visual drift
/// (cm, toward the real hand), drawn in panel (a) beside the proprioceptive drift. Empty
/// robot points draw neither.
pub fn drift_figure(
    stem: &Path,
    human: &[DriftPoint],
    robot: &[DriftPoint],
    human_relative: &[DriftPoint],
    robot_relative: &[DriftPoint],
    visual: (&[DriftPoint], &[DriftPoint]),
) -> Result<Vec<PathBuf>, ReportError> {
    fn draw<DB: DrawingBackend>(
        root: &DrawingArea<DB, Shift>,
        h: &[DriftPoint],
        r: &[DriftPoint],
        hr: &[DriftPoint],
        rr: &[DriftPoint],
        visual: (&[DriftPoint], &[DriftPoint]),
    ) -> Result<(), String> {
        let panels = root.split_evenly((1, 2));
        let extra: Vec<DriftSeries<'_>> = if visual.1.is_empty() {
            Vec::new()
        } else {
            vec![
                (visual.0, HUMAN_VISUAL, "humans, visual drift (text)", -0.8),
                (
                    visual.1,
                    ROBOT_VISUAL,
                    "robot, visual drift (its estimate)",
                    0.8,
                ),
            ]
        };
        let y_label = if extra.is_empty() {
            "drift toward the fake hand (cm)"
        } else {
            "drift toward the fake hand; visual: toward the real (cm)"
        };
        drift_panel(&panels[0], "(a) drift", y_label, h, r, &extra)?;
        drift_panel(
            &panels[1],
            "(b) relative drift",
            "drift / distance",
            hr,
            rr,
            &[],
        )?;
        Ok(())
    }
    svg_and_png_generic(stem, (1200, 480), |b| match b {
        Backend::Svg(a) => draw(a, human, robot, human_relative, robot_relative, visual),
        Backend::Png(a) => draw(a, human, robot, human_relative, robot_relative, visual),
    })
}

/// One drawing target, so figure code is written once for both file types.
#[allow(missing_debug_implementations)] // plotters' drawing areas are not Debug
pub enum Backend<'a, 'b> {
    /// The SVG file.
    Svg(&'a DrawingArea<SVGBackend<'b>, Shift>),
    /// The PNG file.
    Png(&'a DrawingArea<BitMapBackend<'b>, Shift>),
}

pub(crate) fn svg_and_png_generic<F>(
    stem: &Path,
    size: (u32, u32),
    draw: F,
) -> Result<Vec<PathBuf>, ReportError>
where
    F: Fn(Backend<'_, '_>) -> Result<(), String>,
{
    register_font()?;
    let svg = stem.with_extension("svg");
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fig_err(&svg, e))?;
        draw(Backend::Svg(&root)).map_err(|e| fig_err(&svg, e))?;
        root.present().map_err(|e| fig_err(&svg, e))?;
    }
    // plotters-svg writes embedded bitmaps as `data:png;base64,…`, which is not a media
    // type; browsers and viewers expect `data:image/png`.
    let text = text.replace("\"data:png;base64,", "\"data:image/png;base64,");
    rhi_view::files::write_atomic(&svg, text.as_bytes())?;
    let png = stem.with_extension("png");
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fig_err(&png, e))?;
        draw(Backend::Png(&root)).map_err(|e| fig_err(&png, e))?;
        root.present().map_err(|e| fig_err(&png, e))?;
    }
    Ok(vec![svg, png])
}

/// One named time series for the time-course figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// Values, one per time step.
    pub values: Vec<f64>,
    /// Drawn dashed (e.g. the ground truth).
    pub dashed: bool,
}

/// One panel of the time-course figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// Y-axis label.
    pub y_label: String,
    /// The series drawn in it.
    pub series: Vec<Series>,
}

pub(crate) const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
    RGBColor(127, 127, 127),
];

/// The paper's Fig. "resultsrh (b)": stacked panels over time (joint beliefs vs truth,
/// error units, g(x)), with a vertical line where stimulation starts.
pub fn time_course_figure(
    stem: &Path,
    t_s: &[f64],
    stimulation_start_s: f64,
    panels: &[Panel],
) -> Result<Vec<PathBuf>, ReportError> {
    fn draw<DB: DrawingBackend>(
        root: &DrawingArea<DB, Shift>,
        t_s: &[f64],
        t_stim: f64,
        panels: &[Panel],
    ) -> Result<(), String> {
        let areas = root.split_evenly((panels.len().max(1), 1));
        let t1 = t_s.last().copied().unwrap_or(1.0);
        for (area, panel) in areas.iter().zip(panels) {
            let (y0, y1) = range_of(
                panel.series.iter().flat_map(|s| s.values.iter().copied()),
                0.05,
            );
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, (FAMILY, 18))
                .margin(8)
                .x_label_area_size(34)
                .y_label_area_size(64)
                .build_cartesian_2d(0.0..t1, y0..y1)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc("time (s)")
                .y_desc(&panel.y_label)
                .label_style((FAMILY, 13))
                .draw()
                .map_err(|e| e.to_string())?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(t_stim, y0), (t_stim, y1)],
                    BLACK.mix(0.5),
                )))
                .map_err(|e| e.to_string())?;
            for (i, s) in panel.series.iter().enumerate() {
                let pts: Vec<(f64, f64)> =
                    t_s.iter().copied().zip(s.values.iter().copied()).collect();
                let colour = PALETTE[i % PALETTE.len()];
                draw_line(&mut chart, pts, colour, s.dashed, Some(s.name.clone()))?;
            }
            draw_legend(&mut chart)?;
        }
        Ok(())
    }
    let height = 260 * panels.len().max(1) as u32;
    svg_and_png_generic(stem, (1000, height), |b| match b {
        Backend::Svg(a) => draw(a, t_s, stimulation_start_s, panels),
        Backend::Png(a) => draw(a, t_s, stimulation_start_s, panels),
    })
}

/// An RGB8 picture (rows top to bottom, 3 bytes a pixel).
#[derive(Debug, Clone, PartialEq)]
pub struct RgbImage {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// `width · height · 3` bytes.
    pub rgb: Vec<u8>,
}

impl RgbImage {
    /// The picture resampled to `width × height` by averaging the source pixels under
    /// each target pixel (box filter; nearest pixel when enlarging).
    pub fn resized(&self, width: u32, height: u32) -> RgbImage {
        let (sw, sh) = (self.width as usize, self.height as usize);
        let (tw, th) = (width as usize, height as usize);
        let mut rgb = Vec::with_capacity(3 * tw * th);
        if sw == 0 || sh == 0 || self.rgb.len() < 3 * sw * sh {
            rgb.resize(3 * tw * th, 255);
            return RgbImage { width, height, rgb };
        }
        let span = |t: usize, tn: usize, sn: usize| {
            let a = t * sn / tn;
            let b = ((t + 1) * sn).div_ceil(tn).max(a + 1).min(sn);
            a..b
        };
        for ty in 0..th {
            let ys = span(ty, th, sh);
            for tx in 0..tw {
                let xs = span(tx, tw, sw);
                let mut sum = [0u32; 3];
                let mut n = 0u32;
                for y in ys.clone() {
                    for x in xs.clone() {
                        let k = 3 * (y * sw + x);
                        for (c, total) in sum.iter_mut().enumerate() {
                            *total += u32::from(self.rgb[k + c]);
                        }
                        n += 1;
                    }
                }
                rgb.extend(sum.map(|v| ((v + n / 2) / n.max(1)) as u8));
            }
        }
        RgbImage { width, height, rgb }
    }
}

/// One panel of the camera-view picture.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraPanel {
    /// Panel title, e.g. the modality.
    pub title: String,
    /// The head camera's rendered view (rhi_view::render), the background of the panel;
    /// its pixels span the whole camera image.
    pub image: RgbImage,
    /// Legend of the picture's colours: (text, colour).
    pub legend: Vec<(String, [u8; 3])>,
    /// Marked points: (legend, pixel of the camera image).
    pub markers: Vec<(String, [f64; 2])>,
}

/// The paper's Fig. "resultsrh (a)": the scene from the head camera, one panel per
/// modality: the rendered view with the real, fake and estimated end-effector marked.
pub fn camera_view_figure(
    stem: &Path,
    image_size_px: (u32, u32),
    panels: &[CameraPanel],
) -> Result<Vec<PathBuf>, ReportError> {
    fn draw<DB: DrawingBackend>(
        root: &DrawingArea<DB, Shift>,
        (w, h): (u32, u32),
        panels: &[CameraPanel],
    ) -> Result<(), String> {
        let areas = root.split_evenly((1, panels.len().max(1)));
        for (area, panel) in areas.iter().zip(panels) {
            // v grows downwards in images: flip the axis so the picture is upright.
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, (FAMILY, 18))
                .margin(6)
                .x_label_area_size(28)
                .y_label_area_size(40)
                .build_cartesian_2d(0.0..f64::from(w), f64::from(h)..0.0)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .disable_mesh()
                .label_style((FAMILY, 11))
                .draw()
                .map_err(|e| e.to_string())?;
            // The picture fills the plotting area: pixel (0, 0) of the camera at its
            // top-left corner, (w, h) at its bottom-right.
            let (pw, ph) = chart.plotting_area().dim_in_pixel();
            let picture = panel.image.resized(pw, ph);
            let element = BitMapElement::with_owned_buffer((0.0, 0.0), (pw, ph), picture.rgb)
                .ok_or_else(|| "the rendered camera view has the wrong size".to_owned())?;
            chart
                .draw_series(std::iter::once(element))
                .map_err(|e| e.to_string())?;
            for (name, [r, g, b]) in &panel.legend {
                let colour = RGBColor(*r, *g, *b);
                chart
                    .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                    .map_err(|e| e.to_string())?
                    .label(name.clone())
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 18, y + 5)], colour.filled())
                    });
            }
            for (i, (name, p)) in panel.markers.iter().enumerate() {
                let colour = PALETTE[(i + 3) % PALETTE.len()];
                chart
                    .draw_series(std::iter::once(Cross::new(
                        (p[0], p[1]),
                        8,
                        colour.stroke_width(3),
                    )))
                    .map_err(|e| e.to_string())?
                    .label(name.clone())
                    .legend(move |(x, y)| Cross::new((x + 10, y), 5, colour.stroke_width(2)));
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .label_font((FAMILY, 11))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.3))
                .draw()
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    }
    let n = panels.len().max(1) as u32;
    svg_and_png_generic(stem, (440 * n, 380), |b| match b {
        Backend::Svg(a) => draw(a, image_size_px, panels),
        Backend::Png(a) => draw(a, image_size_px, panels),
    })
}

/// The figure of `rhi compare`: (a) mean drift against distance after the longest
/// stimulation (synchronous solid, asynchronous dashed), (b) mean drift against
/// stimulation time and (c) every trial's drift, both at the distance where the
/// causal-inference observer is most undecided (synchronous), one colour per account.
pub fn compare_figure(
    stem: &Path,
    config: &CompareConfig,
    rows: &[CompareRow],
    summaries: &[CompareSummary],
) -> Result<Vec<PathBuf>, ReportError> {
    let accounts = config.accounts();
    let mut times = config.stimulation_s.clone();
    times.sort_by(f64::total_cmp);
    times.dedup();
    let last = times.last().copied().unwrap_or(f64::NAN);
    let undecided = super::tables::undecided_distance(config, summaries);
    let cell = |a, d, s, t| super::tables::compare_cell(summaries, a, d, s, t);
    let mut by_distance: Vec<Series2> = Vec::new();
    let mut by_time: Vec<Series2> = Vec::new();
    let mut trials: Vec<Vec<f64>> = Vec::new();
    for (i, &a) in accounts.iter().enumerate() {
        for &s in &config.synchrony {
            let points = config
                .distances_cm
                .iter()
                .filter_map(|&d| cell(a, d, s, last).map(|c| (d, c.drift_mean_cm)))
                .collect();
            by_distance.push(Series2 {
                name: format!("{} ({})", a.label(), serde_name(&s)),
                colour: i,
                dashed: s == Synchrony::Asynchronous,
                points,
            });
        }
        by_time.push(Series2 {
            name: a.label(),
            colour: i,
            dashed: false,
            points: times
                .iter()
                .filter_map(|&t| {
                    cell(a, undecided, Synchrony::Synchronous, t).map(|c| (t, c.drift_mean_cm))
                })
                .collect(),
        });
        trials.push(
            rows.iter()
                .filter(|r| {
                    r.account == a
                        && r.distance_cm == undecided
                        && r.synchrony == Synchrony::Synchronous
                        && r.stimulation_s == last
                })
                .map(|r| r.drift_cm)
                .collect(),
        );
    }
    let labels: Vec<String> = accounts.iter().map(|a| a.label()).collect();
    let titles = [
        format!("(a) drift after {last} s of stroking"),
        format!("(b) drift against stimulation time, {undecided} cm, synchronous"),
        format!("(c) every trial, {undecided} cm, synchronous, {last} s"),
    ];
    svg_and_png_generic(stem, (1500, 500), |b| match b {
        Backend::Svg(a) => draw_compare(a, &titles, &by_distance, &by_time, &trials, &labels),
        Backend::Png(a) => draw_compare(a, &titles, &by_distance, &by_time, &trials, &labels),
    })
}

/// A line of the compare figure.
struct Series2 {
    name: String,
    colour: usize,
    dashed: bool,
    points: Vec<(f64, f64)>,
}

fn lines_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    series: &[Series2],
) -> Result<(), String> {
    let all = || series.iter().flat_map(|s| s.points.iter().copied());
    let (x0, x1) = range_of(all().map(|p| p.0), 0.05);
    let (y0, y1) = range_of(all().map(|p| p.1), 0.08);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FAMILY, 17))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(x0.max(0.0)..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc("drift toward the rubber hand (cm)")
        .label_style((FAMILY, 13))
        .draw()
        .map_err(|e| e.to_string())?;
    for s in series {
        let colour = PALETTE[s.colour % PALETTE.len()];
        // Dashed lines (asynchronous) share their solid line's colour and legend entry.
        let label = (!s.dashed).then(|| s.name.clone());
        draw_line(&mut chart, s.points.clone(), colour, s.dashed, label)?;
    }
    draw_legend(&mut chart)
}

pub(crate) type Chart2d<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// One line, solid (2 px) or dashed (1 px), with a legend entry when `label` is given.
pub(crate) fn draw_line<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart2d<'a, DB>,
    points: Vec<(f64, f64)>,
    colour: RGBColor,
    dashed: bool,
    label: Option<String>,
) -> Result<(), String> {
    let style = colour.stroke_width(if dashed { 1 } else { 2 });
    let anno = if dashed {
        chart.draw_series(DashedLineSeries::new(points, 6, 4, style))
    } else {
        chart.draw_series(LineSeries::new(points, style))
    }
    .map_err(|e| e.to_string())?;
    if let Some(label) = label {
        anno.label(label).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
        });
    }
    Ok(())
}

/// The legend box of the lines drawn with a label, top right.
fn draw_legend<'a, DB: DrawingBackend + 'a>(chart: &mut Chart2d<'a, DB>) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FAMILY, 12))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.3))
        .draw()
        .map_err(|e| e.to_string())
}

fn draw_compare<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    titles: &[String; 3],
    by_distance: &[Series2],
    by_time: &[Series2],
    trials: &[Vec<f64>],
    labels: &[String],
) -> Result<(), String> {
    let panels = root.split_evenly((1, 3));
    lines_panel(
        &panels[0],
        &titles[0],
        "distance between real and rubber hand (cm)",
        by_distance,
    )?;
    lines_panel(&panels[1], &titles[1], "stimulation time (s)", by_time)?;
    // (c): one column of points per account, spread sideways by a fixed pattern so
    // that equal drifts stay visible.
    let (y0, y1) = range_of(trials.iter().flatten().copied(), 0.08);
    let n = labels.len().max(1);
    let mut chart = ChartBuilder::on(&panels[2])
        .caption(&titles[2], (FAMILY, 17))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(-0.5..(n as f64 - 0.5), y0..y1)
        .map_err(|e| e.to_string())?;
    let names = labels.to_vec();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n)
        .x_label_formatter(&|x| {
            let k = x.round();
            if (x - k).abs() < 1e-6 && k >= 0.0 {
                names.get(k as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_desc("drift toward the rubber hand (cm)")
        .label_style((FAMILY, 12))
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, values) in trials.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        chart
            .draw_series(values.iter().enumerate().map(|(j, &v)| {
                let jitter = ((j * 37) % 17) as f64 / 16.0 - 0.5;
                Circle::new((i as f64 + 0.6 * jitter, v), 3, colour.mix(0.7).filled())
            }))
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The figure of `rhi calibrate --profile`: one panel per parameter, Δχ² of its profile
/// against log10 of its value (clipped at 10), with the Δχ² = 1 and 4 levels dashed and
/// the best fit marked.
pub fn profile_figure(
    stem: &Path,
    profiles: &rhi_experiment::profile::Profiles,
) -> Result<Vec<PathBuf>, ReportError> {
    let names: Vec<String> = profiles
        .intervals
        .iter()
        .map(|i| i.parameter.clone())
        .collect();
    let curves: Vec<Vec<(f64, f64)>> = names
        .iter()
        .map(|n| {
            profiles
                .points
                .iter()
                .filter(|p| &p.parameter == n && p.delta_chi2.is_finite())
                .map(|p| (p.value.log10(), p.delta_chi2.min(10.0)))
                .collect()
        })
        .collect();
    let best: Vec<f64> = profiles.intervals.iter().map(|i| i.best.log10()).collect();
    let columns = names.len().clamp(1, 3);
    let rows = names.len().div_ceil(columns).max(1);
    let size = (460 * columns as u32, 340 * rows as u32);
    let draw = |root_rows: usize, root_cols: usize| {
        move |b: Backend<'_, '_>| match b {
            Backend::Svg(a) => draw_profiles(a, (root_rows, root_cols), &names, &curves, &best),
            Backend::Png(a) => draw_profiles(a, (root_rows, root_cols), &names, &curves, &best),
        }
    };
    svg_and_png_generic(stem, size, draw(rows, columns))
}

fn draw_profiles<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    grid: (usize, usize),
    names: &[String],
    curves: &[Vec<(f64, f64)>],
    best: &[f64],
) -> Result<(), String> {
    let panels = root.split_evenly(grid);
    for (i, name) in names.iter().enumerate() {
        let Some(area) = panels.get(i) else { break };
        let points = &curves[i];
        // The grid's own span (range_of would reach down to 0, as drift axes do).
        let (lo, hi) = points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.0), hi.max(p.0))
            });
        let (x0, x1) = if lo.is_finite() && hi > lo {
            let pad = 0.03 * (hi - lo);
            (lo - pad, hi + pad)
        } else {
            (-1.0, 1.0)
        };
        let mut chart = ChartBuilder::on(area)
            .caption(format!("profile of {name}"), (FAMILY, 17))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(48)
            .build_cartesian_2d(x0..x1, 0.0..10.5)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(format!("log10 {name}"))
            .y_desc("Δχ² (clipped at 10)")
            .label_style((FAMILY, 13))
            .draw()
            .map_err(|e| e.to_string())?;
        for (level, label) in [(1.0, "Δχ² = 1 (68 %)"), (4.0, "Δχ² = 4 (95 %)")] {
            draw_line(
                &mut chart,
                vec![(x0, level), (x1, level)],
                PALETTE[7],
                true,
                (i == 0).then(|| label.to_owned()),
            )?;
        }
        draw_line(&mut chart, points.clone(), PALETTE[0], false, None)?;
        chart
            .draw_series(
                points
                    .iter()
                    .map(|&p| Circle::new(p, 3, PALETTE[0].filled())),
            )
            .map_err(|e| e.to_string())?;
        if best[i].is_finite() {
            draw_line(
                &mut chart,
                vec![(best[i], 0.0), (best[i], 10.5)],
                PALETTE[1],
                true,
                (i == 0).then(|| "profile minimum".to_owned()),
            )?;
        }
        if i == 0 {
            draw_legend(&mut chart)?;
        }
    }
    Ok(())
}

/// `rhi timecourse`'s figure: drift against stimulation length, one line per read-out
/// (colour) and synchrony (solid synchronous, dashed asynchronous), with error bars of ±1
/// SD, and the paper's qualitative claim (drift rising over the first minute and further
/// over the next ones) drawn in grey as a reference shape: 1 − exp(−t / 60 s) scaled to
/// the largest synchronous mean at the last length. The paper gives no numbers; only the
/// shape is the claim.
pub fn timecourse_figure(
    stem: &Path,
    points: &[rhi_experiment::timecourse::TimecoursePoint],
) -> Result<Vec<PathBuf>, ReportError> {
    use rhi_experiment::config::Readout;
    let readouts = [Readout::End, Readout::CycleMean, Readout::Localisation];
    #[allow(clippy::type_complexity)]
    let mut series: Vec<(String, usize, bool, Vec<(f64, f64, f64)>)> = Vec::new();
    for (colour, r) in readouts.iter().enumerate() {
        for synchrony in [Synchrony::Synchronous, Synchrony::Asynchronous] {
            let mut line: Vec<(f64, f64, f64)> = points
                .iter()
                .filter(|p| p.readout == *r && p.synchrony == synchrony)
                .map(|p| (p.stimulation_s, p.drift_mean_cm, p.drift_sd_cm))
                .collect();
            if line.is_empty() {
                continue;
            }
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
            let name = format!("{} ({})", serde_name(r), serde_name(&synchrony));
            series.push((name, colour, synchrony == Synchrony::Asynchronous, line));
        }
    }
    let t_max = points.iter().map(|p| p.stimulation_s).fold(0.0, f64::max);
    let scale = series
        .iter()
        .filter(|s| !s.2)
        .filter_map(|s| s.3.last().map(|p| p.1))
        .fold(0.0, f64::max);
    let claim: Vec<(f64, f64)> = (0..=100)
        .map(|i| {
            let t = t_max * f64::from(i) / 100.0;
            let shape = |t: f64| 1.0 - (-t / 60.0).exp();
            (t, scale * shape(t) / shape(t_max).max(1e-12))
        })
        .collect();
    let draw = |b: Backend<'_, '_>| match b {
        Backend::Svg(a) => draw_timecourse(a, &series, &claim),
        Backend::Png(a) => draw_timecourse(a, &series, &claim),
    };
    svg_and_png_generic(stem, (900, 560), draw)
}

#[allow(clippy::type_complexity)]
fn draw_timecourse<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    series: &[(String, usize, bool, Vec<(f64, f64, f64)>)],
    claim: &[(f64, f64)],
) -> Result<(), String> {
    let all = || series.iter().flat_map(|s| s.3.iter());
    let (x0, x1) = range_of(all().map(|p| p.0).chain(std::iter::once(0.0)), 0.03);
    let (y0, y1) = range_of(
        all()
            .flat_map(|p| [p.1 - p.2, p.1 + p.2])
            .chain(claim.iter().map(|p| p.1)),
        0.08,
    );
    let mut chart = ChartBuilder::on(root)
        .caption("Drift against the length of the stimulation", (FAMILY, 18))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(58)
        .build_cartesian_2d(x0.max(0.0)..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("stimulation (s)")
        .y_desc("drift toward the rubber hand (cm)")
        .label_style((FAMILY, 13))
        .draw()
        .map_err(|e| e.to_string())?;
    draw_line(
        &mut chart,
        claim.to_vec(),
        PALETTE[7],
        true,
        Some("paper's claim: rising over minutes (shape only)".to_owned()),
    )?;
    for (name, colour, dashed, line) in series {
        let colour = PALETTE[*colour % PALETTE.len()];
        let points: Vec<(f64, f64)> = line.iter().map(|p| (p.0, p.1)).collect();
        draw_line(
            &mut chart,
            points.clone(),
            colour,
            *dashed,
            Some(name.clone()),
        )?;
        chart
            .draw_series(line.iter().filter(|p| p.2.is_finite()).map(|&(t, m, sd)| {
                ErrorBar::new_vertical(t, m - sd, m, m + sd, colour.filled(), 6)
            }))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
            .map_err(|e| e.to_string())?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FAMILY, 12))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.3))
        .draw()
        .map_err(|e| e.to_string())
}
