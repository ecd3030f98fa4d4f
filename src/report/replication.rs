//! The replication's figures: what `rhi replicate` draws, for the command and for Python.

use std::path::{Path, PathBuf};

use rhi_core::fe::Modality;
use rhi_experiment::tables::ComparisonRow;
use rhi_experiment::{Cancel, Condition, Lab, TrialOptions};
use rhi_sim::experimenter::Synchrony;

use super::ReportError;
use super::figures::{DriftPoint, camera_view_figure, drift_figure, time_course_figure};
use super::scene;

/// Distance of the trials drawn in `time_course` and `camera_view`, cm.
pub const FIGURE_DISTANCE_CM: f64 = 15.0;

/// The figures of `rhi replicate` (and of Python's `Lab.replicate(figures=True)`, the
/// same files), drawn into the folder `out`: `drift` (the paper's results figure from
/// `comparison`), `time_course` (one recorded trial at [`FIGURE_DISTANCE_CM`]) and
/// `camera_view` (one rendered panel per modality), each as SVG and PNG. Every trial polls
/// `cancel`.
///
/// # Errors
/// The trials' and the figures' ([`ReportError`]).
pub fn replication_figures(
    lab: &Lab,
    out: &Path,
    comparison: &[ComparisonRow],
    cancel: &Cancel,
) -> Result<Vec<PathBuf>, ReportError> {
    let point = |d: f64, m: Option<f64>, s: Option<f64>| {
        m.map(|m| DriftPoint {
            distance_cm: d,
            mean_cm: m,
            sd_cm: s.unwrap_or(0.0),
        })
    };
    let human: Vec<_> = comparison
        .iter()
        .filter_map(|r| point(r.distance_cm, r.human_mean_cm, r.human_sd_cm))
        .collect();
    let robot: Vec<_> = comparison
        .iter()
        .filter_map(|r| point(r.distance_cm, r.robot_mean_cm, r.robot_sd_cm))
        .collect();
    let human_visual: Vec<_> = comparison
        .iter()
        .filter_map(|r| point(r.distance_cm, r.human_visual_mean_cm, r.human_visual_sd_cm))
        .collect();
    let robot_visual: Vec<_> = comparison
        .iter()
        .filter_map(|r| point(r.distance_cm, r.robot_visual_mean_cm, r.robot_visual_sd_cm))
        .collect();
    let relative = |pts: &[DriftPoint]| -> Vec<DriftPoint> {
        pts.iter()
            .map(|p| DriftPoint {
                distance_cm: p.distance_cm,
                mean_cm: p.mean_cm / p.distance_cm,
                sd_cm: p.sd_cm / p.distance_cm,
            })
            .collect()
    };
    let mut written = drift_figure(
        &out.join("drift"),
        &human,
        &robot,
        &relative(&human),
        &relative(&robot),
        (&human_visual, &robot_visual),
    )?;

    let grid = &lab.config().grid;
    let condition = |modality| Condition {
        distance_cm: FIGURE_DISTANCE_CM,
        side: grid.sides[0],
        modality,
        synchrony: Synchrony::Synchronous,
        variant: lab.config().estimator.visuo_tactile,
        seed: grid.first_seed,
        params: Default::default(),
    };
    let record = TrialOptions {
        record: true,
        mcap: None,
        cancel: cancel.clone(),
        live: None,
        image_rate_hz: None,
        keep_live: None,
    };
    let both = condition(Modality::Both);
    let outcome = lab.run_trial(&both, &record)?;
    let (t, panels) = scene::time_course_panels(&outcome);
    written.extend(time_course_figure(
        &out.join("time_course"),
        &t,
        // After the pre-stimulation localisations under the localisation read-out.
        lab.config().trial.stimulation_start_s(),
        &panels,
    )?);

    let mut camera_panels = Vec::new();
    for (modality, title) in [
        (Modality::Proprioception, "proprioception"),
        (Modality::VisuoTactile, "visuo-tactile"),
        (Modality::Both, "proprio. + visuo-tactile"),
    ] {
        let c = condition(modality);
        let outcome = lab.run_trial(&c, &record)?;
        camera_panels.push(scene::camera_panel(lab, &c, &outcome, title)?);
    }
    let camera = &lab.config().world.camera;
    written.extend(camera_view_figure(
        &out.join("camera_view"),
        (camera.width_px, camera.height_px),
        &camera_panels,
    )?);
    Ok(written)
}
