//! Active inference from Python: `rhi.run_closed_loop` and `rhi.run_reaching`
//! (rhi_experiment::action; SPEC.md "Action (active inference)", "Reaching").

use pyo3::prelude::*;
use pyo3::types::PyDict;
use rhi_experiment::{ActionStep, ActionTrialConfig, ReachGoal, ReachOptions, TrialOptions};

use crate::conv;
use crate::errors;
use crate::experiment::PyLab;
use crate::experiment::columns::{columns, single_row};

/// One row as a dict of plain values (the columns' single entries).
fn flat_row<'py, T: serde::Serialize>(py: Python<'py>, row: &T) -> PyResult<Bound<'py, PyDict>> {
    single_row(py, &columns(py, std::slice::from_ref(row))?)
}

/// The per-step action record as columns: "time_s" (T), "command_rad_s", "torques_nm",
/// "belief_rad", "joints_rad" (T, n), "end_effector_m", "believed_end_effector_m" (T, 3).
fn steps_of<'py>(py: Python<'py>, record: &[ActionStep]) -> PyResult<Bound<'py, PyDict>> {
    let t = record.len();
    let n = record.first().map_or(0, |s| s.command_rad_s.len());
    let d = PyDict::new(py);
    let time: Vec<f64> = record.iter().map(|s| s.time_s).collect();
    d.set_item("time_s", conv::array1(py, &time))?;
    let wide = |f: &dyn Fn(&ActionStep) -> Vec<f64>, width: usize| -> PyResult<_> {
        let flat: Vec<f64> = record.iter().flat_map(f).collect();
        conv::array2(py, &flat, t, width)
    };
    d.set_item("command_rad_s", wide(&|s| s.command_rad_s.clone(), n)?)?;
    d.set_item("torques_nm", wide(&|s| s.torques_nm.clone(), n)?)?;
    d.set_item("belief_rad", wide(&|s| s.belief_rad.clone(), n)?)?;
    d.set_item("joints_rad", wide(&|s| s.joints_rad.clone(), n)?)?;
    d.set_item("end_effector_m", wide(&|s| s.end_effector_m.to_vec(), 3)?)?;
    d.set_item(
        "believed_end_effector_m",
        wide(&|s| s.believed_end_effector_m.to_vec(), 3)?,
    )?;
    Ok(d)
}

fn action_of(lab: &PyLab, action: Option<&Bound<'_, PyAny>>) -> PyResult<ActionTrialConfig> {
    let base = lab.lab().config().action.clone();
    conv::dict_over(action, "action", &base, "action", "action")
}

/// Runs the closed-loop trial of one condition (rhi_experiment's `Lab::run_closed_loop`)
/// without the GIL. `action`: a dict over the lab's `[action]` table ("enabled",
/// "clamped", "gain", "max_velocity_rad_s", "saturation", "sigma_p", "sigma_v",
/// "sigma_velocity", "second_order"; default: the lab's); a bad value raises
/// `rhi.ConfigError` naming `action.<key>`. Returns (row, steps): the row as a dict (the
/// trial table's columns and "action", "clamped", "true_displacement_cm",
/// "peak_true_displacement_cm", "force_toward_fake_n", "max_command_rad_s"), and with
/// `record` the per-step action record as columns, else None. `mcap`: also write the
/// trial's MCAP log there (every topic of a replayed trial's log and the action's
/// `/action/command`, `/action/torques`, `/action/end_effector`; images at 10 Hz).
#[pyfunction]
#[pyo3(signature = (lab, distance_cm = 15.0, *, side = "medial", modality = "both", synchrony = "synchronous", variant = None, seed = 1, action = None, record = false, mcap = None))]
#[allow(clippy::too_many_arguments)]
pub fn run_closed_loop<'py>(
    py: Python<'py>,
    lab: &PyLab,
    distance_cm: f64,
    side: &str,
    modality: &str,
    synchrony: &str,
    variant: Option<&str>,
    #[pyo3(from_py_with = conv::seed)] seed: u64,
    action: Option<&Bound<'py, PyAny>>,
    record: bool,
    mcap: Option<std::path::PathBuf>,
) -> PyResult<(Bound<'py, PyDict>, Option<Bound<'py, PyDict>>)> {
    let c = lab.condition(distance_cm, side, modality, synchrony, variant, seed)?;
    let action = action_of(lab, action)?;
    let inner = lab.lab();
    let est = inner
        .config()
        .estimator_with(c.variant, &c.params)
        .map_err(errors::experiment)?;
    action.validate(&est).map_err(errors::experiment)?;
    let outcome = errors::interruptible(py, "run_closed_loop", |cancel| {
        let options = TrialOptions {
            record,
            mcap: mcap.clone(),
            cancel: cancel.clone(),
            ..TrialOptions::default()
        };
        inner.run_closed_loop(&c, &action, &options)
    })?;
    let row = flat_row(py, &outcome.row)?;
    let steps = match &outcome.record {
        Some(r) => Some(steps_of(py, r)?),
        None => None,
    };
    Ok((row, steps))
}

/// Runs a reaching trial (rhi_experiment's `Lab::run_reaching`) without the GIL. The goal:
/// `goal_px` (pixels u, v), `goal_joint_rad` (one angle per estimated joint) or
/// `goal_offset_m` (a world offset from the initial end-effector, projected into the
/// image), at most one; none: the `action` dict's / lab's `goal_px` / `goal_joint_rad`,
/// else 10 cm toward the default fake arm's side. `action`: as in `run_closed_loop`
/// (also "goal_px", "goal_joint_rad", "goal_gain"). Returns (outcome, steps): the outcome
/// as a dict ("goal_m", "goal_px", "start_distance_cm", "final_distance_cm",
/// "min_distance_cm", "reached_at_s" (None: never), "final_pixel_error_px",
/// "final_belief_error_rad", "max_command_rad_s"), and with `record` the per-step record
/// as columns, else None. `belief_from_encoders`: start the belief at the first encoder
/// reading instead of `initial_error_rad` off. The `action` dict takes the second-order
/// belief as "second_order" (a dict of `SecondOrderConfig`'s keys) and the action's own
/// variances as "sigma_p", "sigma_v", "sigma_velocity", the limits as "saturation".
#[pyfunction]
#[pyo3(signature = (lab, *, action = None, seed = 0, goal_px = None, goal_joint_rad = None, goal_offset_m = None, duration_s = 5.0, tolerance_cm = 1.0, initial_error_rad = None, record = false, belief_from_encoders = false))]
#[allow(clippy::too_many_arguments)]
pub fn run_reaching<'py>(
    py: Python<'py>,
    lab: &PyLab,
    action: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = conv::seed)] seed: u64,
    goal_px: Option<&Bound<'py, PyAny>>,
    goal_joint_rad: Option<&Bound<'py, PyAny>>,
    goal_offset_m: Option<&Bound<'py, PyAny>>,
    duration_s: f64,
    tolerance_cm: f64,
    initial_error_rad: Option<f64>,
    record: bool,
    belief_from_encoders: bool,
) -> PyResult<(Bound<'py, PyDict>, Option<Bound<'py, PyDict>>)> {
    let action = action_of(lab, action)?;
    let mut goals = Vec::new();
    if let Some(px) = goal_px {
        let v = conv::vector(px, "goal_px", Some(2))?;
        goals.push(ReachGoal::Pixel([v[0], v[1]]));
    }
    if let Some(x) = goal_joint_rad {
        goals.push(ReachGoal::Joints(conv::vector(x, "goal_joint_rad", None)?));
    }
    if let Some(o) = goal_offset_m {
        let v = conv::vector(o, "goal_offset_m", Some(3))?;
        goals.push(ReachGoal::WorldOffset([v[0], v[1], v[2]]));
    }
    if goals.len() > 1 {
        return Err(errors::error(
            errors::Kind::Config,
            "give at most one of goal_px, goal_joint_rad, goal_offset_m",
        ));
    }
    let options = ReachOptions {
        seed,
        goal: goals.pop(),
        duration_s,
        tolerance_cm,
        initial_error_rad,
        record,
        belief_from_encoders,
    };
    let inner = lab.lab();
    let outcome = errors::interruptible(py, "run_reaching", |cancel| {
        inner.run_reaching(&options, &action, cancel)
    })?;
    let d = PyDict::new(py);
    d.set_item("goal_m", outcome.goal_m.to_vec())?;
    d.set_item("goal_px", outcome.goal_px.to_vec())?;
    d.set_item("start_distance_cm", outcome.start_distance_cm)?;
    d.set_item("final_distance_cm", outcome.final_distance_cm)?;
    d.set_item("min_distance_cm", outcome.min_distance_cm)?;
    d.set_item("reached_at_s", outcome.reached_at_s)?;
    d.set_item("final_pixel_error_px", outcome.final_pixel_error_px)?;
    d.set_item("final_belief_error_rad", outcome.final_belief_error_rad)?;
    d.set_item("max_command_rad_s", outcome.max_command_rad_s)?;
    let steps = match &outcome.record {
        Some(r) => Some(steps_of(py, r)?),
        None => None,
    };
    Ok((d, steps))
}
