//! The figures of active inference (SPEC.md "Action (active inference)", "Reaching"):
//! the reaching trajectory in the head camera's view, and the active drift and the
//! clamped force against distance beside the perceptual drift. Drawn on their own axes:
//! nothing here draws the camera panel's arms (`figures::camera_view_figure`).

use super::ReportError;
use super::figures::{
    Backend, FAMILY, LegendEntry, MESH_LABELS, PALETTE, Sample, legend_below, svg_and_png_generic,
    tick_formatter,
};
use plotters::coord::Shift;
use plotters::prelude::*;
use rhi_experiment::ReachOutcome;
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
    let entries = [
        LegendEntry::new("true end-effector", Sample::Line(PALETTE[0], false)),
        LegendEntry::new("believed end-effector", Sample::Line(PALETTE[1], false)),
        LegendEntry::new("goal", Sample::Cross(PALETTE[2])),
    ];
    let (root, _) = legend_below(root, &entries)?;
    let mut chart = ChartBuilder::on(&root)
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
        .x_label_formatter(&tick_formatter(0.0, w, MESH_LABELS))
        .y_label_formatter(&tick_formatter(0.0, h, MESH_LABELS))
        .label_style((FAMILY, 11))
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, path) in [truth, belief].into_iter().enumerate() {
        let colour = PALETTE[i];
        chart
            .draw_series(LineSeries::new(path.to_vec(), colour.stroke_width(2)))
            .map_err(|e| e.to_string())?;
        if let Some(&start) = path.first() {
            chart
                .draw_series(std::iter::once(Circle::new(start, 4, colour.filled())))
                .map_err(|e| e.to_string())?;
        }
    }
    let colour = PALETTE[2];
    chart
        .draw_series(std::iter::once(Cross::new(goal, 9, colour.stroke_width(3))))
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// One point of [`action_distance_figure`]: means over seeds at one distance and
/// synchrony (NaN where the quantity was not measured, e.g. the force of a free arm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionPoint {
    /// Distance between the real and the fake end-effector, cm.
    pub distance_cm: f64,
    /// Synchronous (true) or asynchronous stroking.
    pub synchronous: bool,
    /// The belief's drift toward the fake arm (the perceptual drift), cm.
    pub drift_cm: f64,
    /// The true end-effector's displacement toward the fake arm (the active drift), cm.
    pub true_displacement_cm: f64,
    /// Clamped: the end-effector force toward the fake arm, N.
    pub force_n: f64,
}

/// The means of closed-loop rows per distance and synchrony (over seeds and any other
/// factor), ascending in distance. NaN values are left out of a mean (all NaN: NaN).
#[must_use]
pub fn action_points(rows: &[rhi_experiment::ActionRow]) -> Vec<ActionPoint> {
    use rhi_sim::experimenter::Synchrony;
    let mean = |v: Vec<f64>| {
        let v: Vec<f64> = v.into_iter().filter(|x| !x.is_nan()).collect();
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let mut keys: Vec<(f64, bool)> = rows
        .iter()
        .map(|r| (r.row.distance_cm, r.row.synchrony == Synchrony::Synchronous))
        .collect();
    keys.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)));
    keys.dedup();
    keys.into_iter()
        .map(|(d, sync)| {
            let group: Vec<_> = rows
                .iter()
                .filter(|r| {
                    r.row.distance_cm == d && (r.row.synchrony == Synchrony::Synchronous) == sync
                })
                .collect();
            let clamped: Vec<_> = group.iter().filter(|r| r.clamped).collect();
            let free: Vec<_> = group.iter().filter(|r| !r.clamped).collect();
            ActionPoint {
                distance_cm: d,
                synchronous: sync,
                drift_cm: mean(free.iter().map(|r| r.row.drift_cm).collect()),
                true_displacement_cm: mean(free.iter().map(|r| r.true_displacement_cm).collect()),
                force_n: mean(clamped.iter().map(|r| r.force_toward_fake_n).collect()),
            }
        })
        .collect()
}

/// Active drift and force against distance beside the perceptual drift: three panels,
/// (a) the belief's drift, (b) the true end-effector's displacement, (c) the clamped
/// force, each against distance, synchronous solid and asynchronous dashed.
///
/// # Errors
/// [`ReportError::Figure`] if a file cannot be written.
pub fn action_distance_figure(
    stem: &Path,
    points: &[ActionPoint],
) -> Result<Vec<PathBuf>, ReportError> {
    let draw = |root: Backend<'_, '_>| match root {
        Backend::Svg(a) => draw_action_distance(a, points),
        Backend::Png(a) => draw_action_distance(a, points),
    };
    let panels = action_panels(points).len() as u32;
    svg_and_png_generic(stem, (400 * panels.max(1), 400), draw)
}

/// What a panel reads of a point.
type Read = fn(&ActionPoint) -> f64;

/// A panel of the action figure: title, y-axis label, what it reads.
pub type ActionPanel = (&'static str, &'static str, Read);

/// The panels of the action figure for `points`: the drift and the active drift always,
/// the force only where a point has one (clamped sweeps): a sweep of free arms draws no
/// empty force panel.
pub fn action_panels(points: &[ActionPoint]) -> Vec<ActionPanel> {
    let mut panels: Vec<ActionPanel> = vec![
        ("(a) perceptual drift (belief)", "drift (cm)", |p| {
            p.drift_cm
        }),
        (
            "(b) active drift (true end-effector)",
            "displacement (cm)",
            |p| p.true_displacement_cm,
        ),
    ];
    if points.iter().any(|p| p.force_n.is_finite()) {
        panels.push((
            "(c) force toward the fake arm (clamped sweeps)",
            "force (N)",
            |p| p.force_n,
        ));
    }
    panels
}

fn draw_action_distance<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    points: &[ActionPoint],
) -> Result<(), String> {
    let panels = action_panels(points);
    let areas = root.split_evenly((1, panels.len()));
    let (x0, x1) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.distance_cm), hi.max(p.distance_cm))
        });
    let (x0, x1) = if x0.is_finite() && x1 > x0 {
        (x0 - 2.0, x1 + 2.0)
    } else {
        (0.0, 50.0)
    };
    let entries = [
        LegendEntry::new("synchronous", Sample::Line(PALETTE[0], false)),
        LegendEntry::new("asynchronous", Sample::Line(PALETTE[1], false)),
    ];
    for (area, (title, unit, value)) in areas.iter().zip(panels) {
        let (area, _) = legend_below(area, &entries)?;
        let values: Vec<f64> = points.iter().map(value).filter(|v| v.is_finite()).collect();
        let lo = values.iter().copied().fold(0.0_f64, f64::min);
        let hi = values.iter().copied().fold(0.0_f64, f64::max);
        let pad = ((hi - lo) * 0.1).max(1e-3);
        let mut chart = ChartBuilder::on(&area)
            .caption(title, (FAMILY, 16))
            .margin(8)
            .x_label_area_size(32)
            .y_label_area_size(52)
            .build_cartesian_2d(x0..x1, (lo - pad)..(hi + pad))
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("distance (cm)")
            .y_desc(unit)
            .x_label_formatter(&tick_formatter(x0, x1, MESH_LABELS))
            .y_label_formatter(&tick_formatter(lo - pad, hi + pad, MESH_LABELS))
            .label_style((FAMILY, 12))
            .draw()
            .map_err(|e| e.to_string())?;
        for (i, sync) in [true, false].into_iter().enumerate() {
            let pts: Vec<(f64, f64)> = points
                .iter()
                .filter(|p| p.synchronous == sync && value(p).is_finite())
                .map(|p| (p.distance_cm, value(p)))
                .collect();
            if pts.is_empty() {
                continue;
            }
            let colour = PALETTE[i];
            let style = if sync {
                colour.stroke_width(2)
            } else {
                colour.mix(0.8).stroke_width(1)
            };
            chart
                .draw_series(LineSeries::new(pts.clone(), style))
                .map_err(|e| e.to_string())?;
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(distance_cm: f64, synchronous: bool, force_n: f64) -> ActionPoint {
        ActionPoint {
            distance_cm,
            synchronous,
            drift_cm: 1.0,
            true_displacement_cm: 0.5,
            force_n,
        }
    }

    #[test]
    fn the_force_panel_is_drawn_only_with_force_data() {
        let free = [point(15.0, true, f64::NAN), point(15.0, false, f64::NAN)];
        let panels = action_panels(&free);
        assert_eq!(panels.len(), 2);
        assert!(
            panels
                .iter()
                .all(|(title, unit, _)| !title.contains("force") && !unit.contains("N)"))
        );
        let clamped = [point(15.0, true, f64::NAN), point(20.0, true, 0.2)];
        let panels = action_panels(&clamped);
        assert_eq!(panels.len(), 3);
        assert!(panels[2].0.contains("force") && panels[2].1 == "force (N)");
        // Every panel's axis says its unit.
        for (_, unit, _) in &panels {
            assert!(unit.ends_with("(cm)") || unit.ends_with("(N)"), "{unit}");
        }
    }
}

/// One reaching trial of [`reach_noise_figure`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachNoisePoint {
    /// The encoders' noise σ_q, degrees.
    pub noise_deg: f64,
    /// The true end-effector's distance to the goal at the trial's end, cm.
    pub final_cm: f64,
    /// When it first came within the tolerance, s (`None`: never).
    pub reached_s: Option<f64>,
}

/// Reaching against encoder noise: (a) the final distance to the goal, (b) the time to
/// reach, each trial a point at its noise level (a trial never reached has no point in
/// (b)); the tolerance `tolerance_cm` dashed in (a).
///
/// # Errors
/// [`ReportError::Figure`] if a file cannot be written.
pub fn reach_noise_figure(
    stem: &Path,
    points: &[ReachNoisePoint],
    tolerance_cm: f64,
) -> Result<Vec<PathBuf>, ReportError> {
    let draw = |root: Backend<'_, '_>| match root {
        Backend::Svg(a) => draw_reach_noise(a, points, tolerance_cm),
        Backend::Png(a) => draw_reach_noise(a, points, tolerance_cm),
    };
    svg_and_png_generic(stem, (800, 400), draw)
}

fn draw_reach_noise<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    points: &[ReachNoisePoint],
    tolerance_cm: f64,
) -> Result<(), String> {
    let x_max = points.iter().map(|p| p.noise_deg).fold(1.0, f64::max) * 1.08;
    let finals: Vec<(f64, f64)> = points.iter().map(|p| (p.noise_deg, p.final_cm)).collect();
    let times: Vec<(f64, f64)> = points
        .iter()
        .filter_map(|p| p.reached_s.map(|t| (p.noise_deg, t)))
        .collect();
    let y_final = finals
        .iter()
        .map(|p| p.1)
        .fold(2.0 * tolerance_cm, f64::max)
        * 1.08;
    let y_time = times.iter().map(|p| p.1).fold(5.0, f64::max) * 1.08;
    let panels = root.split_evenly((1, 2));
    let specs = [
        (
            "(a) distance to the goal at the end",
            "distance (cm)",
            &finals,
            y_final,
        ),
        (
            "(b) time to reach within the tolerance",
            "time (s)",
            &times,
            y_time,
        ),
    ];
    for (k, (panel, (title, y_desc, series, y_max))) in panels.iter().zip(specs).enumerate() {
        let mut chart = ChartBuilder::on(panel)
            .caption(title, (FAMILY, 15))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(44)
            .build_cartesian_2d(-0.02 * x_max..x_max, 0.0..y_max)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("encoder noise σ_q (°)")
            .y_desc(y_desc)
            .x_label_formatter(&tick_formatter(0.0, x_max, MESH_LABELS))
            .y_label_formatter(&tick_formatter(0.0, y_max, MESH_LABELS))
            .label_style((FAMILY, 11))
            .draw()
            .map_err(|e| e.to_string())?;
        let colour = PALETTE[k];
        chart
            .draw_series(series.iter().map(|&p| Circle::new(p, 3, colour.filled())))
            .map_err(|e| e.to_string())?;
        if k == 0 {
            chart
                .draw_series(DashedLineSeries::new(
                    [(0.0, tolerance_cm), (x_max, tolerance_cm)],
                    6,
                    4,
                    PALETTE[2].stroke_width(1),
                ))
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}
