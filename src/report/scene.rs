//! What the figures draw of a trial: its time course and the scene seen by the head camera.

use super::ReportError;
use super::figures::{ArmDrawing, CameraPanel, Panel, Series};
use rhi_experiment::{Condition, Lab, TrialOutcome};
use rhi_sim::robot::Arm;
use rhi_sim::world::World;

/// The panels of the time-course figure (the paper's Fig. "resultsrh (b)") of a recorded
/// trial: joint beliefs and priors against the truth, error units, g(x) and the touch, and
/// the drift. Returns the time axis and the panels.
pub fn time_course_panels(outcome: &TrialOutcome) -> (Vec<f64>, Vec<Panel>) {
    let Some(record) = outcome.record.as_ref() else {
        return (Vec::new(), Vec::new());
    };
    let trace = record.trace();
    let world = record.world();
    let t: Vec<f64> = world.iter().map(|s| s.time_s).collect();
    let n = trace.n_joints();
    let col = |series: rhi_core::fe::TraceSeries<'_>, j: usize| -> Vec<f64> {
        series.rows().map(|r| r[j]).collect()
    };
    let world_col = |f: &dyn Fn(&rhi_experiment::StepWorld) -> f64| -> Vec<f64> {
        world.iter().map(f).collect()
    };
    let mut joints = Vec::new();
    for j in 0..n {
        joints.push(Series {
            name: format!("x̂{} belief", j + 1),
            values: col(trace.belief(), j),
            dashed: false,
        });
        joints.push(Series {
            name: format!("μ{} prior", j + 1),
            values: col(trace.prior(), j),
            dashed: false,
        });
        joints.push(Series {
            name: format!("x{} true", j + 1),
            values: world_col(&|s| s.x_true_rad[j]),
            dashed: true,
        });
    }
    let mut errors = Vec::new();
    for j in 0..n {
        errors.push(Series {
            name: format!("e_p{}", j + 1),
            values: col(trace.e_p(), j),
            dashed: false,
        });
    }
    let n_vt = trace.e_vt().width();
    for j in 0..n_vt {
        errors.push(Series {
            name: format!("e_vt{}", j + 1),
            values: col(trace.e_vt(), j),
            dashed: false,
        });
    }
    let g = vec![
        Series {
            name: "g_v u (norm.)".to_owned(),
            values: col(trace.g_v(), 0),
            dashed: false,
        },
        Series {
            name: "g_v v (norm.)".to_owned(),
            values: col(trace.g_v(), 1),
            dashed: false,
        },
        Series {
            name: "o_v u (norm.)".to_owned(),
            values: world_col(&|s| s.seen_touch.map_or(f64::NAN, |o| o[0])),
            dashed: true,
        },
        Series {
            name: "g_t".to_owned(),
            values: trace.g_t().to_vec(),
            dashed: false,
        },
        Series {
            name: "s_t touch".to_owned(),
            values: world_col(&|s| s.touch),
            dashed: true,
        },
    ];
    let drift = vec![Series {
        name: "drift toward the fake arm".to_owned(),
        values: world_col(&|s| s.drift_cm),
        dashed: false,
    }];
    let panels = vec![
        Panel {
            title: "joint angles: belief x̂, prior μ_x, truth x".to_owned(),
            y_label: "rad".to_owned(),
            series: joints,
        },
        Panel {
            title: "prediction errors".to_owned(),
            y_label: "error unit".to_owned(),
            series: errors,
        },
        Panel {
            title: "g(x): visual prediction, seen touch, touch likelihood".to_owned(),
            y_label: "value".to_owned(),
            series: g,
        },
        Panel {
            title: "end-effector drift".to_owned(),
            y_label: "cm".to_owned(),
            series: drift,
        },
    ];
    (t, panels)
}

fn chain_px(arm: &Arm, q: &[f64], world: &World) -> Result<Vec<[f64; 2]>, ReportError> {
    let camera = world.camera();
    Ok(arm
        .link_poses(q)?
        .iter()
        .map(|pose| {
            let p = nalgebra::Point3::from(pose.translation.vector);
            camera.project(&p).pixel_uv
        })
        .collect())
}

/// One panel of the camera-view picture (the paper's Fig. "resultsrh (a)"): the real arm,
/// the fake arm and the arm at the final belief of `outcome`, seen by the head camera, with
/// the three end-effectors marked.
pub fn camera_panel(
    lab: &Lab,
    condition: &Condition,
    outcome: &TrialOutcome,
    title: &str,
) -> Result<CameraPanel, ReportError> {
    let world = World::new(lab.world_config(condition))?;
    let arm = world.arm();
    let real = chain_px(arm, world.home_q(), &world)?;
    let fake_arm = world.fake_arm();
    let fake = chain_px(fake_arm.arm(), fake_arm.q(), &world)?;
    let q_hat = arm.q_from_x(&outcome.belief_rad)?;
    let estimated = chain_px(arm, &q_hat, &world)?;
    let last = |c: &[[f64; 2]]| c.last().copied().unwrap_or([f64::NAN; 2]);
    Ok(CameraPanel {
        title: title.to_owned(),
        markers: vec![
            ("real end-effector".to_owned(), last(&real)),
            ("fake end-effector".to_owned(), last(&fake)),
            ("estimated end-effector".to_owned(), last(&estimated)),
        ],
        arms: vec![
            ArmDrawing {
                name: "real arm (hidden)".to_owned(),
                chain_px: real,
                outline: false,
            },
            ArmDrawing {
                name: "fake arm".to_owned(),
                chain_px: fake,
                outline: false,
            },
            ArmDrawing {
                name: "estimated arm".to_owned(),
                chain_px: estimated,
                outline: true,
            },
        ],
    })
}
