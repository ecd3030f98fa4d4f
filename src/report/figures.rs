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

/// A rectangle of pixels of a drawing, half-open ranges (plotters' backend coordinates).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PixelRect {
    /// Columns.
    pub x: std::ops::Range<i32>,
    /// Rows.
    pub y: std::ops::Range<i32>,
}

impl PixelRect {
    /// The pixels of a drawing area.
    pub(crate) fn of<DB: DrawingBackend, CT: plotters::coord::CoordTranslate>(
        area: &DrawingArea<DB, CT>,
    ) -> Self {
        let (x, y) = area.get_pixel_range();
        Self { x, y }
    }

    /// The smallest rectangle holding every pixel of `points` (`None` for none).
    pub fn bounding(points: impl IntoIterator<Item = (i32, i32)>) -> Option<Self> {
        let mut rect: Option<Self> = None;
        for (x, y) in points {
            let r = rect.get_or_insert(Self {
                x: x..x + 1,
                y: y..y + 1,
            });
            r.x = r.x.start.min(x)..r.x.end.max(x + 1);
            r.y = r.y.start.min(y)..r.y.end.max(y + 1);
        }
        rect
    }

    /// Whether the two share a pixel.
    #[must_use]
    pub fn overlaps(&self, other: &Self) -> bool {
        self.x.start < other.x.end
            && other.x.start < self.x.end
            && self.y.start < other.y.end
            && other.y.start < self.y.end
    }
}

/// Where the parts of a figure's panel were drawn: its plotting area, the bounding box of
/// its data (each point through the chart's coordinate mapping) and its legend's box.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PanelLayout {
    /// The plotting area (inside the axes).
    pub plot: PixelRect,
    /// The data's pixels (lines, points, error bars), if any.
    pub data: Option<PixelRect>,
    /// The legend, if drawn.
    pub legend: Option<PixelRect>,
}

/// How a legend entry's sample is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Sample {
    /// A line, solid or dashed.
    Line(RGBColor, bool),
    /// A filled box (a colour of a picture).
    Swatch(RGBColor),
    /// A cross (a marked point).
    Cross(RGBColor),
}

/// One entry of a legend.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LegendEntry {
    pub text: String,
    pub sample: Sample,
}

impl LegendEntry {
    pub(crate) fn new(text: impl Into<String>, sample: Sample) -> Self {
        Self {
            text: text.into(),
            sample,
        }
    }
}

const LEGEND_FONT_PX: u32 = 12;
const LEGEND_ROW_PX: i32 = 17;
const LEGEND_SAMPLE_PX: i32 = 22;
const LEGEND_GAP_PX: i32 = 16;

/// The position of every entry, (column x, row), flowing left to right in `width` px.
fn legend_flow<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[LegendEntry],
    width: i32,
) -> Vec<(i32, i32)> {
    let font: TextStyle<'_> = (FAMILY, LEGEND_FONT_PX).into_font().into();
    let (mut x, mut row) = (8, 0);
    let mut at = Vec::with_capacity(entries.len());
    for e in entries {
        let text_w = area
            .estimate_text_size(&e.text, &font)
            .map_or(7 * e.text.chars().count() as i32, |(w, _)| w as i32);
        let w = LEGEND_SAMPLE_PX + 6 + text_w;
        if x > 8 && x + w > width - 8 {
            x = 8;
            row += 1;
        }
        at.push((x, row));
        x += w + LEGEND_GAP_PX;
    }
    at
}

/// Splits `area` into the part a chart is built on and a strip under it, where the legend
/// `entries` are drawn, outside the plot: a legend never covers data. Returns the chart's
/// part and the legend's box (`None` without entries).
pub(crate) fn legend_below<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[LegendEntry],
) -> Result<(DrawingArea<DB, Shift>, Option<PixelRect>), String> {
    if entries.is_empty() {
        return Ok((area.clone(), None));
    }
    let (width, height) = area.dim_in_pixel();
    let flow = legend_flow(area, entries, width as i32);
    let rows = flow.iter().map(|&(_, r)| r).max().unwrap_or(0) + 1;
    let strip = (rows * LEGEND_ROW_PX + 8).min(height as i32 / 2).max(0);
    let (chart, legend) = area.split_vertically(height as i32 - strip);
    let font = (FAMILY, LEGEND_FONT_PX).into_font().color(&BLACK);
    for (e, &(x, row)) in entries.iter().zip(&flow) {
        let y = 4 + row * LEGEND_ROW_PX + LEGEND_ROW_PX / 2;
        let s = LEGEND_SAMPLE_PX;
        match e.sample {
            Sample::Line(colour, false) => legend.draw(&PathElement::new(
                vec![(x, y), (x + s, y)],
                colour.stroke_width(2),
            )),
            Sample::Line(colour, true) => {
                for k in (0..s).step_by(8) {
                    legend
                        .draw(&PathElement::new(
                            vec![(x + k, y), (x + (k + 5).min(s), y)],
                            colour.stroke_width(1),
                        ))
                        .map_err(|e| e.to_string())?;
                }
                Ok(())
            }
            Sample::Swatch(colour) => legend.draw(&Rectangle::new(
                [(x + 4, y - 5), (x + s - 4, y + 5)],
                colour.filled(),
            )),
            Sample::Cross(colour) => {
                legend.draw(&Cross::new((x + s / 2, y), 5, colour.stroke_width(2)))
            }
        }
        .map_err(|e| e.to_string())?;
        legend
            .draw(&Text::new(
                e.text.clone(),
                (x + s + 6, y - LEGEND_FONT_PX as i32 / 2 - 1),
                font.clone(),
            ))
            .map_err(|e| e.to_string())?;
    }
    let rect = PixelRect::of(&legend);
    Ok((chart, Some(rect)))
}

/// The tick labels of an axis over `lo..hi` as plotters places them (its key points for
/// at most `labels` labels): each with the fewest decimals that write every tick exactly,
/// and a tick that rounds to zero as "0", never "-0.0" (a tick at −1e-17, the sum of
/// steps, printed so).
pub(crate) fn tick_formatter(lo: f64, hi: f64, labels: usize) -> impl Fn(&f64) -> String {
    use plotters::coord::ranged1d::Ranged;
    let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    let range: plotters::coord::types::RangedCoordf64 = (a..b).into();
    let ticks = range.key_points(labels);
    let decimals = (0..=6)
        .find(|&d| {
            let scale = 10f64.powi(d);
            ticks
                .iter()
                .all(|t| ((t * scale).round() / scale - t).abs() <= 1e-9 * t.abs().max(1.0))
        })
        .unwrap_or(6) as usize;
    move |v: &f64| super::tables::fixed(*v, decimals, 0)
}

/// Plotters' default number of labels on an axis of the mesh.
pub(crate) const MESH_LABELS: usize = 10;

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

/// The legend text of a drift series: its name and what its error bars are.
pub fn drift_legend_text(name: &str) -> String {
    format!("{name}: mean ± SD")
}

fn drift_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    y_label: &str,
    human: &[DriftPoint],
    robot: &[DriftPoint],
    extra: &[DriftSeries<'_>],
) -> Result<PanelLayout, String> {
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
    let x0 = x0.max(0.0);
    let base: [DriftSeries<'_>; 2] = [
        (human, HUMAN, "humans (Table I)", -0.4),
        (robot, ROBOT, "robot (rhi, over seeds)", 0.4),
    ];
    let drawn: Vec<DriftSeries<'_>> = base
        .iter()
        .chain(extra)
        .filter(|s| !s.0.is_empty())
        .copied()
        .collect();
    let entries: Vec<LegendEntry> = drawn
        .iter()
        .map(|&(_, colour, name, _)| {
            LegendEntry::new(drift_legend_text(name), Sample::Line(colour, false))
        })
        .collect();
    let (chart_area, legend) = legend_below(area, &entries)?;
    let mut chart = mesh_chart(
        &chart_area,
        (title, 22),
        (x0..x1, y0..y1),
        ("distance between real and fake hand (cm)", y_label),
        14,
    )?;
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(x0, 0.0), (x1, 0.0)],
            BLACK.mix(0.4),
        )))
        .map_err(|e| e.to_string())?;
    let mut data = Vec::new();
    for &(points, colour, _, dx) in &drawn {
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
            .map_err(|e| e.to_string())?;
        for p in points.iter() {
            for y in [p.mean_cm - p.sd_cm, p.mean_cm + p.sd_cm] {
                data.push(chart.backend_coord(&(p.distance_cm + dx, y)));
            }
        }
    }
    Ok(PanelLayout {
        plot: PixelRect::of(chart.plotting_area()),
        data: PixelRect::bounding(data),
        legend,
    })
}

/// Draws the drift figure on `root`: the layout of its two panels.
pub(crate) fn draw_drift<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    h: &[DriftPoint],
    r: &[DriftPoint],
    hr: &[DriftPoint],
    rr: &[DriftPoint],
    visual: (&[DriftPoint], &[DriftPoint]),
) -> Result<Vec<PanelLayout>, String> {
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
    Ok(vec![
        drift_panel(&panels[0], "(a) drift", y_label, h, r, &extra)?,
        drift_panel(
            &panels[1],
            "(b) relative drift",
            "drift / distance",
            hr,
            rr,
            &[],
        )?,
    ])
}

/// The paper's "results" figure: (a) drift in cm and (b) relative drift, against distance,
/// humans (mean ± SD of Table I) beside the robot (mean ± SD over seeds); the legend,
/// under each panel, says that the bars are ± 1 SD.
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
    svg_and_png_generic(stem, DRIFT_SIZE, |b| {
        match b {
            Backend::Svg(a) => draw_drift(a, human, robot, human_relative, robot_relative, visual),
            Backend::Png(a) => draw_drift(a, human, robot, human_relative, robot_relative, visual),
        }
        .map(drop)
    })
}

/// The drift figure's size, px.
pub(crate) const DRIFT_SIZE: (u32, u32) = (1200, 500);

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

/// Draws the time-course figure on `root`: the layout of each panel.
pub(crate) fn draw_time_course<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    t_s: &[f64],
    t_stim: f64,
    panels: &[Panel],
) -> Result<Vec<PanelLayout>, String> {
    let areas = root.split_evenly((panels.len().max(1), 1));
    let t1 = t_s.last().copied().unwrap_or(1.0);
    let mut layouts = Vec::new();
    for (area, panel) in areas.iter().zip(panels) {
        let (y0, y1) = range_of(
            panel.series.iter().flat_map(|s| s.values.iter().copied()),
            0.05,
        );
        let entries: Vec<LegendEntry> = panel
            .series
            .iter()
            .enumerate()
            .map(|(i, s)| {
                LegendEntry::new(
                    s.name.clone(),
                    Sample::Line(PALETTE[i % PALETTE.len()], s.dashed),
                )
            })
            .collect();
        let (chart_area, legend) = legend_below(area, &entries)?;
        let mut chart = ChartBuilder::on(&chart_area)
            .caption(&panel.title, (FAMILY, 18))
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..t1, y0..y1)
            .map_err(|e| e.to_string())?;
        let (fx, fy) = (
            tick_formatter(0.0, t1, MESH_LABELS),
            tick_formatter(y0, y1, MESH_LABELS),
        );
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(&panel.y_label)
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .label_style((FAMILY, 13))
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(t_stim, y0), (t_stim, y1)],
                BLACK.mix(0.5),
            )))
            .map_err(|e| e.to_string())?;
        let mut data = Vec::new();
        for (i, s) in panel.series.iter().enumerate() {
            let pts: Vec<(f64, f64)> = t_s
                .iter()
                .copied()
                .zip(s.values.iter().copied())
                .filter(|p| p.1.is_finite())
                .collect();
            data.extend(pts.iter().map(|p| chart.backend_coord(p)));
            let colour = PALETTE[i % PALETTE.len()];
            draw_line(&mut chart, pts, colour, s.dashed, None)?;
        }
        layouts.push(PanelLayout {
            plot: PixelRect::of(chart.plotting_area()),
            data: PixelRect::bounding(data),
            legend,
        });
    }
    Ok(layouts)
}

/// The time-course figure's size for `panels` panels, px.
pub(crate) fn time_course_size(panels: usize) -> (u32, u32) {
    (1000, 300 * panels.max(1) as u32)
}

/// The paper's Fig. "resultsrh (b)": stacked panels over time (joint beliefs vs truth,
/// error units, g(x)), with a vertical line where stimulation starts; each panel's
/// legend under it.
pub fn time_course_figure(
    stem: &Path,
    t_s: &[f64],
    stimulation_start_s: f64,
    panels: &[Panel],
) -> Result<Vec<PathBuf>, ReportError> {
    svg_and_png_generic(stem, time_course_size(panels.len()), |b| {
        match b {
            Backend::Svg(a) => draw_time_course(a, t_s, stimulation_start_s, panels),
            Backend::Png(a) => draw_time_course(a, t_s, stimulation_start_s, panels),
        }
        .map(drop)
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

/// Draws the camera-view figure on `root`: the layout of each panel (its data: the
/// picture).
pub(crate) fn draw_camera_view<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    (w, h): (u32, u32),
    panels: &[CameraPanel],
) -> Result<Vec<PanelLayout>, String> {
    let areas = root.split_evenly((1, panels.len().max(1)));
    let mut layouts = Vec::new();
    for (area, panel) in areas.iter().zip(panels) {
        let mut entries: Vec<LegendEntry> = panel
            .legend
            .iter()
            .map(|(name, [r, g, b])| {
                LegendEntry::new(name.clone(), Sample::Swatch(RGBColor(*r, *g, *b)))
            })
            .collect();
        entries.extend(panel.markers.iter().enumerate().map(|(i, (name, _))| {
            LegendEntry::new(
                name.clone(),
                Sample::Cross(PALETTE[(i + 3) % PALETTE.len()]),
            )
        }));
        // Under the picture: the real arm is in the picture, and nothing covers it.
        let (chart_area, legend) = legend_below(area, &entries)?;
        // v grows downwards in images: flip the axis so the picture is upright.
        let mut chart = ChartBuilder::on(&chart_area)
            .caption(&panel.title, (FAMILY, 18))
            .margin(6)
            .x_label_area_size(28)
            .y_label_area_size(40)
            .build_cartesian_2d(0.0..f64::from(w), f64::from(h)..0.0)
            .map_err(|e| e.to_string())?;
        let (fx, fy) = (
            tick_formatter(0.0, f64::from(w), MESH_LABELS),
            tick_formatter(0.0, f64::from(h), MESH_LABELS),
        );
        chart
            .configure_mesh()
            .disable_mesh()
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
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
        for (i, (_, p)) in panel.markers.iter().enumerate() {
            let colour = PALETTE[(i + 3) % PALETTE.len()];
            chart
                .draw_series(std::iter::once(Cross::new(
                    (p[0], p[1]),
                    8,
                    colour.stroke_width(3),
                )))
                .map_err(|e| e.to_string())?;
        }
        let plot = PixelRect::of(chart.plotting_area());
        layouts.push(PanelLayout {
            data: Some(plot.clone()),
            plot,
            legend,
        });
    }
    Ok(layouts)
}

/// The camera-view figure's size for `panels` panels, px.
pub(crate) fn camera_view_size(panels: usize) -> (u32, u32) {
    (440 * panels.max(1) as u32, 460)
}

/// The paper's Fig. "resultsrh (a)": the scene from the head camera, one panel per
/// modality: the rendered view with the real, fake and estimated end-effector marked,
/// the legend under the picture.
pub fn camera_view_figure(
    stem: &Path,
    image_size_px: (u32, u32),
    panels: &[CameraPanel],
) -> Result<Vec<PathBuf>, ReportError> {
    svg_and_png_generic(stem, camera_view_size(panels.len()), |b| {
        match b {
            Backend::Svg(a) => draw_camera_view(a, image_size_px, panels),
            Backend::Png(a) => draw_camera_view(a, image_size_px, panels),
        }
        .map(drop)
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
    // Dashed lines (asynchronous) share their solid line's colour and legend entry.
    let entries: Vec<LegendEntry> = series
        .iter()
        .filter(|s| !s.dashed)
        .map(|s| {
            LegendEntry::new(
                s.name.clone(),
                Sample::Line(PALETTE[s.colour % PALETTE.len()], false),
            )
        })
        .collect();
    let (area, _) = legend_below(area, &entries)?;
    let mut chart = ChartBuilder::on(&area)
        .caption(title, (FAMILY, 17))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(x0.max(0.0)..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    let (fx, fy) = (
        tick_formatter(x0.max(0.0), x1, MESH_LABELS),
        tick_formatter(y0, y1, MESH_LABELS),
    );
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc("drift toward the rubber hand (cm)")
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style((FAMILY, 13))
        .draw()
        .map_err(|e| e.to_string())?;
    for s in series {
        let colour = PALETTE[s.colour % PALETTE.len()];
        draw_line(&mut chart, s.points.clone(), colour, s.dashed, None)?;
    }
    Ok(())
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
    let fy = tick_formatter(y0, y1, MESH_LABELS);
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
        .y_label_formatter(&fy)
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
    let entries = [
        LegendEntry::new(
            "Δχ² = 1 (68 %), Δχ² = 4 (95 %)",
            Sample::Line(PALETTE[7], true),
        ),
        LegendEntry::new("profile minimum", Sample::Line(PALETTE[1], true)),
    ];
    let (root, _) = legend_below(root, &entries)?;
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
        let (fx, fy) = (
            tick_formatter(x0, x1, MESH_LABELS),
            tick_formatter(0.0, 10.5, MESH_LABELS),
        );
        chart
            .configure_mesh()
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .x_desc(format!("log10 {name}"))
            .y_desc("Δχ² (clipped at 10)")
            .label_style((FAMILY, 13))
            .draw()
            .map_err(|e| e.to_string())?;
        for level in [1.0, 4.0] {
            draw_line(
                &mut chart,
                vec![(x0, level), (x1, level)],
                PALETTE[7],
                true,
                None,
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
                None,
            )?;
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
    let mut series: Vec<BarLine> = Vec::new();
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
    let draw = |b: Backend<'_, '_>| {
        match b {
            Backend::Svg(a) => draw_timecourse(a, &series, &claim),
            Backend::Png(a) => draw_timecourse(a, &series, &claim),
        }
        .map(drop)
    };
    svg_and_png_generic(stem, (900, 620), draw)
}

/// A chart on `area` over the ranges, its caption (text, px) above and its mesh drawn: the
/// axis descriptions (x, y), [`tick_formatter`]'s ticks, tick labels of `label_px`.
pub(crate) fn mesh_chart<'a, DB: DrawingBackend + 'a>(
    area: &'a DrawingArea<DB, Shift>,
    (title, caption_px): (&str, u32),
    (x, y): (std::ops::Range<f64>, std::ops::Range<f64>),
    (x_desc, y_desc): (&str, &str),
    label_px: u32,
) -> Result<Chart2d<'a, DB>, String> {
    let (fx, fy) = (
        tick_formatter(x.start, x.end, MESH_LABELS),
        tick_formatter(y.start, y.end, MESH_LABELS),
    );
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FAMILY, caption_px))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(58)
        .build_cartesian_2d(x, y)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style((FAMILY, label_px))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(chart)
}

/// A line with error bars: name, colour index, dashed, (x, y, ± half-width) points (the
/// time-course figure's and `rhi design`'s).
pub type BarLine = (String, usize, bool, Vec<(f64, f64, f64)>);

/// Draws each of `lines` (the line, its error bars, a marker per point) on `chart` and
/// adds the ends of its bars to `data` (backend pixels, for the layout checks).
pub(crate) fn draw_bar_series<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart2d<'a, DB>,
    lines: &[BarLine],
    data: &mut Vec<(i32, i32)>,
) -> Result<(), String> {
    for (_, colour, dashed, line) in lines {
        let colour = PALETTE[*colour % PALETTE.len()];
        let points: Vec<(f64, f64)> = line.iter().map(|p| (p.0, p.1)).collect();
        draw_line(chart, points.clone(), colour, *dashed, None)?;
        chart
            .draw_series(
                line.iter().filter(|p| p.2.is_finite()).map(|&(x, m, h)| {
                    ErrorBar::new_vertical(x, m - h, m, m + h, colour.filled(), 6)
                }),
            )
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
            .map_err(|e| e.to_string())?;
        for &(x, m, h) in line {
            let h = if h.is_finite() { h } else { 0.0 };
            data.push(chart.backend_coord(&(x, m - h)));
            data.push(chart.backend_coord(&(x, m + h)));
        }
    }
    Ok(())
}

/// Draws `rhi timecourse`'s figure on `root`, the legend under the plot: its layout.
pub(crate) fn draw_timecourse<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    series: &[BarLine],
    claim: &[(f64, f64)],
) -> Result<PanelLayout, String> {
    let all = || series.iter().flat_map(|s| s.3.iter());
    let (x0, x1) = range_of(all().map(|p| p.0).chain(std::iter::once(0.0)), 0.03);
    let (y0, y1) = range_of(
        all()
            .flat_map(|p| [p.1 - p.2, p.1 + p.2])
            .chain(claim.iter().map(|p| p.1)),
        0.08,
    );
    let claim_name = "paper's claim: rising over minutes (shape only)";
    let mut entries = vec![LegendEntry::new(claim_name, Sample::Line(PALETTE[7], true))];
    entries.extend(series.iter().map(|(name, colour, dashed, _)| {
        LegendEntry::new(
            format!("{name}, mean ± SD"),
            Sample::Line(PALETTE[*colour % PALETTE.len()], *dashed),
        )
    }));
    let (chart_area, legend) = legend_below(root, &entries)?;
    let x0 = x0.max(0.0);
    let mut chart = mesh_chart(
        &chart_area,
        ("Drift against the length of the stimulation", 18),
        (x0..x1, y0..y1),
        ("stimulation (s)", "drift toward the rubber hand (cm)"),
        13,
    )?;
    draw_line(&mut chart, claim.to_vec(), PALETTE[7], true, None)?;
    let mut data: Vec<(i32, i32)> = claim.iter().map(|p| chart.backend_coord(p)).collect();
    draw_bar_series(&mut chart, series, &mut data)?;
    Ok(PanelLayout {
        plot: PixelRect::of(chart.plotting_area()),
        data: PixelRect::bounding(data),
        legend,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A white bitmap of `size` to draw on (the PNG's backend, without a file).
    fn canvas(size: (u32, u32)) -> Vec<u8> {
        vec![255; 3 * (size.0 * size.1) as usize]
    }

    /// Every legend is drawn, off the plotting area and off the data's pixels.
    fn assert_legends_clear(layouts: &[PanelLayout]) {
        assert!(!layouts.is_empty());
        for l in layouts {
            let legend = l.legend.as_ref().expect("a legend");
            let data = l.data.as_ref().expect("data");
            assert!(
                !legend.overlaps(data),
                "legend {legend:?} over data {data:?}"
            );
            assert!(
                !legend.overlaps(&l.plot),
                "legend {legend:?} in plot {:?}",
                l.plot
            );
            // The data is where the chart's mapping put it: inside the plotting area
            // (error bars end inside it, up to their 1 px stroke).
            assert!(data.x.start >= l.plot.x.start - 1 && data.x.end <= l.plot.x.end + 1);
            assert!(data.y.start >= l.plot.y.start - 1 && data.y.end <= l.plot.y.end + 1);
        }
    }

    fn points(sign: f64) -> Vec<DriftPoint> {
        [10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0]
            .iter()
            .enumerate()
            .map(|(i, &d)| DriftPoint {
                distance_cm: d,
                // Largest at the far right, where a legend in the upper right used to sit.
                mean_cm: sign * (0.5 + 0.3 * i as f64),
                sd_cm: 0.4,
            })
            .collect()
    }

    #[test]
    fn the_drift_legends_are_off_the_data_and_name_the_bars_sd() {
        register_font().unwrap();
        let mut buffer = canvas(DRIFT_SIZE);
        let root = BitMapBackend::with_buffer(&mut buffer, DRIFT_SIZE).into_drawing_area();
        let (h, r) = (points(1.0), points(-1.0));
        let layouts = draw_drift(&root, &h, &r, &h, &r, (&h, &r)).unwrap();
        assert_eq!(layouts.len(), 2);
        assert_legends_clear(&layouts);
        // The code draws mean ± sd_cm, the standard deviation (DriftPoint::sd_cm).
        assert!(drift_legend_text("robot").ends_with("mean ± SD"));
    }

    #[test]
    fn the_time_course_legends_are_off_the_data() {
        register_font().unwrap();
        let t: Vec<f64> = (0..240).map(|i| f64::from(i) * 0.05).collect();
        let series = |k: usize| Series {
            name: format!("series {k} with a long name"),
            values: t.iter().map(|&x| (x * (k as f64 + 1.0)).sin()).collect(),
            dashed: k % 2 == 1,
        };
        let panels: Vec<Panel> = (0..3)
            .map(|p| Panel {
                title: format!("panel {p}"),
                y_label: "value (a.u.)".to_owned(),
                series: (0..9).map(series).collect(),
            })
            .collect();
        let size = time_course_size(panels.len());
        let mut buffer = canvas(size);
        let root = BitMapBackend::with_buffer(&mut buffer, size).into_drawing_area();
        let layouts = draw_time_course(&root, &t, 5.0, &panels).unwrap();
        assert_eq!(layouts.len(), 3);
        assert_legends_clear(&layouts);
    }

    #[test]
    fn the_timecourse_legend_is_off_the_data() {
        register_font().unwrap();
        let line = |k: usize, dashed| {
            let name = format!("read-out {k}");
            let pts = [2.0_f64, 10.0, 60.0, 300.0]
                .iter()
                .map(|&t| (t, (t / 60.0).min(3.0) * (k as f64 + 1.0), 0.3))
                .collect();
            (name, k, dashed, pts)
        };
        let series: Vec<BarLine> = (0..3)
            .flat_map(|k| [line(k, false), line(k, true)])
            .collect();
        let claim: Vec<(f64, f64)> = (0..=10)
            .map(|i| {
                (
                    30.0 * f64::from(i),
                    9.0 * (1.0 - (-f64::from(i) / 2.0).exp()),
                )
            })
            .collect();
        let size = (900, 620);
        let mut buffer = canvas(size);
        let root = BitMapBackend::with_buffer(&mut buffer, size).into_drawing_area();
        let layout = draw_timecourse(&root, &series, &claim).unwrap();
        assert_legends_clear(&[layout]);
    }

    #[test]
    fn the_camera_view_legend_is_off_the_picture() {
        register_font().unwrap();
        let (w, h) = (64, 48);
        let panel = CameraPanel {
            title: "both".to_owned(),
            image: RgbImage {
                width: w,
                height: h,
                rgb: vec![128; (3 * w * h) as usize],
            },
            legend: vec![
                ("real arm (hidden)".to_owned(), [200, 200, 200]),
                ("fake arm".to_owned(), [200, 150, 100]),
                ("skin cells".to_owned(), [40, 200, 40]),
            ],
            markers: vec![
                ("real end-effector".to_owned(), [60.0, 44.0]),
                ("fake end-effector".to_owned(), [4.0, 44.0]),
                ("estimated end-effector".to_owned(), [32.0, 24.0]),
            ],
        };
        let panels = vec![panel.clone(), panel];
        let size = camera_view_size(panels.len());
        let mut buffer = canvas(size);
        let root = BitMapBackend::with_buffer(&mut buffer, size).into_drawing_area();
        let layouts = draw_camera_view(&root, (w, h), &panels).unwrap();
        // The picture (where the real arm is) is the whole plotting area.
        assert_legends_clear(&layouts);
    }

    #[test]
    fn no_tick_label_is_a_negative_zero() {
        use plotters::coord::ranged1d::Ranged;
        for (lo, hi) in [
            (-0.3, 0.3),
            (-1e-12, 1.0),
            (-0.15, 0.45),
            (-2.5, 7.5),
            (-0.021, 0.013),
            (-120.0, 35.0),
            (0.0, 640.0),
        ] {
            let format = tick_formatter(lo, hi, MESH_LABELS);
            let range: plotters::coord::types::RangedCoordf64 = (lo..hi).into();
            let ticks = range.key_points(MESH_LABELS);
            let labels: Vec<String> = ticks.iter().map(&format).collect();
            for (t, l) in ticks.iter().zip(&labels) {
                let zero = l
                    .trim_start_matches('-')
                    .chars()
                    .all(|c| c == '0' || c == '.');
                assert!(!(zero && l.starts_with('-')), "{lo}..{hi}: {t} → {l:?}");
                assert!(!l.contains('−'), "{l}");
                // Each label is its tick, to the decimals shown.
                let value: f64 = l.parse().unwrap();
                assert!((value - t).abs() < 1e-6 * t.abs().max(1.0), "{t} → {l}");
            }
            let mut distinct = labels.clone();
            distinct.dedup();
            assert_eq!(distinct.len(), labels.len(), "{labels:?}");
            // The sum of steps that lands beside zero.
            assert_eq!(format(&-1e-17).trim_start_matches('-'), format(&-1e-17));
        }
    }
}
