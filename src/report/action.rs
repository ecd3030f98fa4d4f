//! The figures of active inference (SPEC.md "Action (active inference)", "Reaching"):
//! the reaching trajectory in the head camera's view, and the active drift and the
//! clamped force against distance beside the perceptual drift. Drawn on their own axes:
//! nothing here draws the camera panel's arms (`figures::camera_view_figure`).

use super::ReportError;
use super::figures::{Backend, FAMILY, PALETTE, svg_and_png_generic};
use plotters::coord::Shift;
use plotters::prelude::*;
use rhi_experiment::action::ReachOutcome;
use rhi_sim::camera::Camera;
use std::path::{Path, PathBuf};

/// The reaching trajectory seen by the head camera: the true and the believed
/// end-effector's paths (projected with `camera.project`), the start and the goal, on
/// image axes (pixels, v downwards). Needs the outcome's record.
///
/// # Errors
/// [`ReportError::Figure`] if the outcome has no record or a file cannot be written.
pub fn reach_camera_figure(
    stem: &Path,
    camera: &Camera,
    outcome: &ReachOutcome,
) -> Result<Vec<PathBuf>, ReportError> {
    let Some(record) = outcome.record.as_ref() else {
        return Err(ReportError::Figure {
            path: stem.to_path_buf(),
            reason: "the reaching outcome has no record (ReachOptions::record)".to_owned(),
        });
    };
    let project = |p: [f64; 3]| {
        let uv = camera
            .project(&nalgebra::Point3::new(p[0], p[1], p[2]))
            .pixel_uv;
        (uv[0], uv[1])
    };
    let truth: Vec<(f64, f64)> = record.iter().map(|s| project(s.end_effector_m)).collect();
    let belief: Vec<(f64, f64)> = record
        .iter()
        .map(|s| project(s.believed_end_effector_m))
        .collect();
    let goal = (outcome.goal_px[0], outcome.goal_px[1]);
    let (w, h) = (
        f64::from(camera.config().width_px),
        f64::from(camera.config().height_px),
    );
    let draw = |root: Backend<'_, '_>| match root {
        Backend::Svg(a) => draw_reach(a, (w, h), &truth, &belief, goal),
        Backend::Png(a) => draw_reach(a, (w, h), &truth, &belief, goal),
    };
    svg_and_png_generic(stem, (640, 520), draw)
}

fn draw_reach<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    (w, h): (f64, f64),
    truth: &[(f64, f64)],
    belief: &[(f64, f64)],
    goal: (f64, f64),
) -> Result<(), String> {
    let mut chart = ChartBuilder::on(root)
        .caption("reaching, seen by the head camera", (FAMILY, 18))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(44)
        .build_cartesian_2d(0.0..w, h..0.0)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("u (px)")
        .y_desc("v (px)")
        .label_style((FAMILY, 11))
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, (name, path)) in [
        ("true end-effector", truth),
        ("believed end-effector", belief),
    ]
    .into_iter()
    .enumerate()
    {
        let colour = PALETTE[i];
        chart
            .draw_series(LineSeries::new(path.to_vec(), colour.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3))
            });
        if let Some(&start) = path.first() {
            chart
                .draw_series(std::iter::once(Circle::new(start, 4, colour.filled())))
                .map_err(|e| e.to_string())?;
        }
    }
    let colour = PALETTE[2];
    chart
        .draw_series(std::iter::once(Cross::new(goal, 9, colour.stroke_width(3))))
        .map_err(|e| e.to_string())?
        .label("goal")
        .legend(move |(x, y)| Cross::new((x + 10, y), 5, colour.stroke_width(2)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font((FAMILY, 11))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .draw()
        .map_err(|e| e.to_string())
}
