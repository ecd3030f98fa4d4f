//! What the figures draw of a trial: its time course and the scene seen by the head camera.

use super::ReportError;
use super::figures::{CameraPanel, Panel, RgbImage, Series};
use rhi_experiment::{Condition, Lab, TrialOutcome};
use rhi_sim::fake_arm::FakeArm;
use rhi_sim::world::World;
use rhi_view::render::{Frame, Palette, RenderOptions, render};
use rhi_view::scene::{BoardConfig, Scene, SceneInput, real_arm_hidden};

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
            name: format!("x{} belief", j + 1),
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
            title: "joint angles: belief (x hat), prior μ_x, truth x".to_owned(),
            y_label: "angle (rad)".to_owned(),
            series: joints,
        },
        Panel {
            title: "prediction errors".to_owned(),
            y_label: "precision-weighted error (a.u.)".to_owned(),
            series: errors,
        },
        Panel {
            title: "g(x): visual prediction, seen touch, touch likelihood".to_owned(),
            y_label: "normalised value (a.u.)".to_owned(),
            series: g,
        },
        Panel {
            title: "end-effector drift".to_owned(),
            y_label: "drift (cm)".to_owned(),
            series: drift,
        },
    ];
    (t, panels)
}

/// The legend of a rendered camera view's colours (the renderer's default palette).
pub fn view_legend(hidden: bool) -> Vec<(String, [u8; 3])> {
    let palette = Palette::default();
    let mut legend = vec![
        (
            if hidden {
                "real arm (hand hidden)".to_owned()
            } else {
                "real arm".to_owned()
            },
            palette.real_arm,
        ),
        ("fake arm".to_owned(), palette.fake_arm),
        ("estimated arm (overlay)".to_owned(), palette.estimated_arm),
    ];
    if hidden {
        legend.push(("board".to_owned(), palette.board));
    }
    legend
}

/// A rendered frame as an image for the figures.
pub fn frame_image(frame: Frame) -> RgbImage {
    RgbImage {
        width: frame.width,
        height: frame.height,
        rgb: frame.rgb,
    }
}

/// The pixels of the real, fake and estimated end-effector (camera image, px) and their
/// legend texts.
pub fn end_effector_markers(
    world: &World,
    fake: &FakeArm,
    q_true: &[f64],
    belief_rad: &[f64],
) -> Result<Vec<(String, [f64; 2])>, ReportError> {
    let arm = world.arm();
    let camera = world.camera();
    let px = |p: nalgebra::Point3<f64>| camera.project(&p).pixel_uv;
    Ok(vec![
        (
            "real end-effector".to_owned(),
            px(arm.end_effector(q_true)?),
        ),
        ("fake end-effector".to_owned(), px(*fake.end_effector())),
        (
            "estimated end-effector".to_owned(),
            px(arm.end_effector_x(belief_rad)?),
        ),
    ])
}

/// One panel of the camera-view picture (the paper's Fig. "resultsrh (a)"): the head
/// camera's rendered view (rhi_view::render) of the real arm (behind the board when the
/// condition hides it), the fake arm, the brushes at rest and the arm at the final belief
/// of `outcome` as a translucent overlay, with the three end-effectors marked.
pub fn camera_panel(
    lab: &Lab,
    condition: &Condition,
    outcome: &TrialOutcome,
    title: &str,
) -> Result<CameraPanel, ReportError> {
    let mut live = lab.live_world(condition)?;
    let tick = live.tick()?;
    let (world, fake) = (live.world(), live.view().arm());
    let hidden = real_arm_hidden(&lab.config().estimator, condition.modality);
    let home = world.home_q().to_vec();
    let scene = Scene::new(
        world,
        &SceneInput {
            time_s: 0.0,
            q_true: &home,
            x_hat: Some(&outcome.belief_rad),
            proximity: &tick.truth.proximity,
            real_brush_m: tick.truth.real_brush_m,
            seen_brush_m: live.view().seen_brush_m(&tick),
            fake_arm: Some(fake),
            hide_real_arm: hidden,
        },
        &BoardConfig::for_side(condition.side),
    )?;
    let frame = render(world.camera(), &scene, RenderOptions::default())?;
    Ok(CameraPanel {
        title: title.to_owned(),
        image: frame_image(frame),
        legend: view_legend(hidden),
        markers: end_effector_markers(world, fake, &home, &outcome.belief_rad)?,
    })
}
