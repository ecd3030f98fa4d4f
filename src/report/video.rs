//! The video of a trial (`rhi trial --video FILE.gif`): each frame the head camera's
//! rendered view (rhi_view::render) with the estimated arm overlaid and the three
//! end-effectors marked, beside the time course of the belief, the prediction errors,
//! g(x) and the drift up to that time (the panels of [`super::scene::time_course_panels`]),
//! encoded as an animated GIF with the `gif` crate.
//!
//! Only GIF: no encoder of MP4 (H.264 or AV1 in an MP4 container) on crates.io is both
//! pure Rust and reasonable to build here (the H.264 encoders bundle C or C++ sources; the
//! pure-Rust AV1 encoder is a very large build), so any other extension is a
//! [`ReportError::Video`] saying so.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use rhi_experiment::{Condition, Lab, TrialOutcome};
use rhi_sim::cancel::Cancel;
use rhi_view::files::AtomicFile;
use rhi_view::render::{RenderOptions, Renderer};
use rhi_view::scene::{BoardConfig, Scene, SceneInput, real_arm_hidden};

use super::ReportError;
use super::figures::{
    FAMILY, MESH_LABELS, PALETTE, Panel, draw_line, fig_err, range_of, register_font,
    tick_formatter,
};
use super::scene::time_course_panels;

/// Largest frame rate of a video, frames per second of trial time: a GIF's frame delay
/// is counted in hundredths of a second, and browsers slow down delays below 2.
pub const MAX_VIDEO_FPS: f64 = 50.0;

/// Options of a trial video. Every field says its default.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoOptions {
    /// Frames per second of trial time; the GIF plays in real time (its frame delay is
    /// 1/fps, rounded to 10 ms). Default 10: a 30 s trial is 300 frames. In (0, 50].
    pub fps: f64,
    /// Size of the camera view relative to the camera's image. Default 0.5 (320 × 240 of
    /// the default 640 × 480 camera); the time-course panels take the same height.
    pub scale: f64,
    /// Also write the last frame to this PNG file. Default `None`.
    pub still: Option<PathBuf>,
}

impl Default for VideoOptions {
    fn default() -> Self {
        Self {
            fps: 10.0,
            scale: 0.5,
            still: None,
        }
    }
}

/// What [`trial_video`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoSummary {
    /// The GIF file.
    pub path: PathBuf,
    /// Frames in it.
    pub frames: usize,
    /// Frame width, px.
    pub width: u32,
    /// Frame height, px.
    pub height: u32,
}

fn video_error(path: &Path, reason: impl Into<String>) -> ReportError {
    ReportError::Video {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// Checks that `path` names a GIF (by its extension, case-insensitive).
///
/// # Errors
/// [`ReportError::Video`] "only .gif is supported: …" for any other extension.
pub fn check_video_path(path: &Path) -> Result<(), ReportError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("gif") => Ok(()),
        Some("mp4") => Err(video_error(
            path,
            "only .gif is supported: no pure-Rust MP4 (H.264/AV1) encoder that builds \
             without a C toolchain or system libraries is used by rhi; write FILE.gif \
             (and convert it, e.g. with ffmpeg, if an .mp4 is needed)",
        )),
        _ => Err(video_error(
            path,
            "only .gif is supported: name the video FILE.gif",
        )),
    }
}

/// Writes the video of `outcome`, a recorded trial ([`rhi_experiment::TrialOptions`]
/// with `record: true`) of `condition` in `lab`, to `path` (atomically), calling
/// `progress(done, total)` after every frame and polling `cancel` before it (a
/// cancelled video leaves no file: [`rhi_experiment::ExperimentError::Cancelled`]).
///
/// The real arm is drawn at the record's true joints, the estimated arm at its belief;
/// the brushes and the skin's proximity come from the lab's simulated stream of the
/// condition's seed and synchrony (the ticks the trial was run on; a closed-loop trial
/// moves its arm away from that stream, so there the brushes are those of the replayed
/// world).
///
/// # Errors
/// [`ReportError::Video`] for a path that is not a `.gif`, bad options, or a trial
/// without its record; errors of the world, the renderer, the drawing or the file.
pub fn trial_video(
    path: &Path,
    lab: &Lab,
    condition: &Condition,
    outcome: &TrialOutcome,
    options: &VideoOptions,
    cancel: &Cancel,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<VideoSummary, ReportError> {
    check_video_path(path)?;
    if !(options.fps.is_finite() && options.fps > 0.0 && options.fps <= MAX_VIDEO_FPS) {
        return Err(video_error(
            path,
            format!(
                "the frame rate {} fps must be in (0, {MAX_VIDEO_FPS}]",
                options.fps
            ),
        ));
    }
    let record = outcome.record.as_ref().ok_or_else(|| {
        video_error(
            path,
            "the trial has no record (run it with TrialOptions { record: true, .. })",
        )
    })?;
    let steps = record.world();
    let Some(last) = steps.last() else {
        return Err(video_error(path, "the trial has no steps"));
    };
    register_font()?;
    let stream = lab.stream(condition.seed, condition.synchrony)?;
    let world = stream.world();
    let view = stream.fake_view(&lab.fake_arm(condition))?;
    let ticks = stream.ticks();
    let arm = world.arm();
    let hidden = real_arm_hidden(&lab.config().estimator, condition.modality);
    let board = BoardConfig::for_side(condition.side);
    let legend = super::scene::view_legend(hidden);
    let mut renderer = Renderer::new(
        world.camera(),
        RenderOptions {
            scale: options.scale,
            ..Default::default()
        },
    )?;
    let (cw, ch) = (renderer.width(), renderer.height());
    // The camera view on the left, the four panels on the right at twice its height.
    let (width, height) = (cw + 2 * cw.max(200), 2 * ch.max(120));
    let (Ok(w16), Ok(h16)) = (u16::try_from(width), u16::try_from(height)) else {
        return Err(video_error(
            path,
            format!("a frame of {width} × {height} px is too large for a GIF"),
        ));
    };
    let (t, panels) = time_course_panels(outcome);
    let ranges: Vec<(f64, f64)> = panels
        .iter()
        .map(|p| range_of(p.series.iter().flat_map(|s| s.values.iter().copied()), 0.05))
        .collect();
    let t_end = last.time_s;
    let n_frames = (t_end * options.fps).floor() as usize + 1;
    let delay_cs = (100.0 / options.fps).round().max(2.0) as u16;
    let trace = record.trace();

    let file = AtomicFile::create(path)?;
    let mut encoder = gif::Encoder::new(file, w16, h16, &[])
        .map_err(|e| video_error(path, format!("GIF encoder: {e}")))?;
    encoder
        .set_repeat(gif::Repeat::Infinite)
        .map_err(|e| video_error(path, format!("GIF encoder: {e}")))?;
    let mut buffer = vec![0u8; 3 * width as usize * height as usize];
    for k in 0..n_frames {
        cancel.check()?;
        let time = k as f64 / options.fps;
        // The last step at or before this frame's time (the first step for earlier times).
        let i = steps.partition_point(|s| s.time_s <= time + 1e-9).max(1) - 1;
        let step = &steps[i];
        let belief = trace.belief().row(i).unwrap_or_default().to_vec();
        let q_true = arm.q_from_x(&step.x_true_rad)?;
        let j = ticks
            .partition_point(|tk| tk.time_s <= step.time_s + 1e-9)
            .max(1)
            - 1;
        let tick = ticks
            .get(j)
            .ok_or_else(|| video_error(path, "the trial's world stream has no ticks"))?;
        let truth = &tick.truth;
        let scene = Scene::new(
            world,
            &SceneInput {
                time_s: step.time_s,
                q_true: &q_true,
                x_hat: Some(&belief),
                proximity: &truth.proximity,
                real_brush_m: truth.real_brush_m,
                seen_brush_m: view.seen_brush_m(tick),
                fake_arm: Some(view.arm()),
                hide_real_arm: hidden,
            },
            &board,
        )?;
        let frame = renderer.render(&scene);
        let markers = super::scene::end_effector_markers(world, view.arm(), &q_true, &belief)?;
        let scale = f64::from(cw) / f64::from(world.camera().image_width_px());
        {
            let root = BitMapBackend::with_buffer(&mut buffer, (width, height)).into_drawing_area();
            draw_frame(
                &root,
                &frame.rgb,
                (cw, ch),
                &markers,
                &legend,
                scale,
                step.time_s,
                &t[..=i.min(t.len().saturating_sub(1))],
                t_end,
                &panels,
                &ranges,
                i,
            )
            .map_err(|e| fig_err(path, e))?;
            root.present().map_err(|e| fig_err(path, e))?;
        }
        let gif_frame = {
            let mut f = gif::Frame::from_rgb_speed(w16, h16, &buffer, 10);
            f.delay = delay_cs;
            f
        };
        encoder
            .write_frame(&gif_frame)
            .map_err(|e| video_error(path, format!("GIF frame {k}: {e}")))?;
        progress(k + 1, n_frames);
    }
    if let Some(still) = &options.still {
        write_png(still, &buffer, width, height)?;
    }
    let file = encoder
        .into_inner()
        .map_err(|e| video_error(path, format!("GIF encoder: {e}")))?;
    let path = file.commit()?;
    Ok(VideoSummary {
        path,
        frames: n_frames,
        width,
        height,
    })
}

/// Writes an RGB8 picture as a PNG file, atomically.
fn write_png(path: &Path, rgb: &[u8], width: u32, height: u32) -> Result<(), ReportError> {
    let mut bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut bytes, width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder
            .write_header()
            .map_err(|e| video_error(path, format!("PNG: {e}")))?;
        writer
            .write_image_data(rgb)
            .map_err(|e| video_error(path, format!("PNG: {e}")))?;
    }
    rhi_view::files::write_atomic(path, &bytes)?;
    Ok(())
}

/// One video frame: the camera view with the markers and the time on the left, the
/// panels up to step `i` on the right.
#[allow(clippy::too_many_arguments)]
fn draw_frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    view: &[u8],
    (cw, ch): (u32, u32),
    markers: &[(String, [f64; 2])],
    legend: &[(String, [u8; 3])],
    scale: f64,
    time_s: f64,
    t: &[f64],
    t_end: f64,
    panels: &[Panel],
    ranges: &[(f64, f64)],
    i: usize,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (width, height) = root.dim_in_pixel();
    let (left, right) = root.split_horizontally(cw);
    // The view, vertically centred, with the time above it and the legend below.
    let top = (height.saturating_sub(ch) / 2) as i32;
    let element = BitMapElement::with_ref((0, top), (cw, ch), view)
        .ok_or_else(|| "the rendered camera view has the wrong size".to_owned())?;
    left.draw(&element).map_err(|e| e.to_string())?;
    for (k, (_, p)) in markers.iter().enumerate() {
        let colour = PALETTE[(k + 3) % PALETTE.len()];
        let at = ((p[0] * scale) as i32, top + (p[1] * scale) as i32);
        left.draw(&Cross::new(at, 6, colour.stroke_width(2)))
            .map_err(|e| e.to_string())?;
    }
    left.draw(&Text::new(
        format!("t = {time_s:5.2} s"),
        (8, (top - 28).max(4)),
        (FAMILY, 18).into_font().color(&BLACK),
    ))
    .map_err(|e| e.to_string())?;
    for (k, (name, _)) in markers.iter().enumerate() {
        let colour = PALETTE[(k + 3) % PALETTE.len()];
        let y = top + ch as i32 + 12 + 16 * k as i32;
        left.draw(&Cross::new((14, y), 5, colour.stroke_width(2)))
            .map_err(|e| e.to_string())?;
        left.draw(&Text::new(
            name.clone(),
            (26, y - 7),
            (FAMILY, 12).into_font().color(&BLACK),
        ))
        .map_err(|e| e.to_string())?;
    }
    let _ = width;
    // The colours of the view, in a second column beside the markers.
    for (k, (name, [r, g, b])) in legend.iter().enumerate() {
        let y = top + ch as i32 + 12 + 16 * k as i32;
        let x = (cw / 2) as i32;
        left.draw(&Rectangle::new(
            [(x, y - 5), (x + 14, y + 5)],
            RGBColor(*r, *g, *b).filled(),
        ))
        .map_err(|e| e.to_string())?;
        left.draw(&Text::new(
            name.clone(),
            (x + 20, y - 7),
            (FAMILY, 12).into_font().color(&BLACK),
        ))
        .map_err(|e| e.to_string())?;
    }
    let areas = right.split_evenly((panels.len().max(1), 1));
    for ((area, panel), &(y0, y1)) in areas.iter().zip(panels).zip(ranges) {
        let (x_label, y_label) = video_axis_labels(panel);
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, (FAMILY, 12))
            .margin(4)
            .x_label_area_size(28)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..t_end.max(1e-9), y0..y1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_label_formatter(&tick_formatter(0.0, t_end.max(1e-9), MESH_LABELS))
            .y_labels(VIDEO_Y_LABELS)
            .y_label_formatter(&tick_formatter(y0, y1, VIDEO_Y_LABELS))
            .axis_desc_style((FAMILY, 10))
            .label_style((FAMILY, 10))
            .draw()
            .map_err(|e| e.to_string())?;
        for (k, s) in panel.series.iter().enumerate() {
            let pts: Vec<(f64, f64)> = t
                .iter()
                .copied()
                .zip(s.values.iter().copied().take(i + 1))
                .filter(|(_, v)| v.is_finite())
                .collect();
            draw_line(&mut chart, pts, PALETTE[k % PALETTE.len()], s.dashed, None)?;
        }
    }
    Ok(())
}

/// Labels on the y axis of a plot panel of the video (its panels are short).
const VIDEO_Y_LABELS: usize = 5;

/// The axis labels of a plot panel of the video: time in seconds, and the panel's
/// quantity with its unit ([`Panel::y_label`]).
pub fn video_axis_labels(panel: &Panel) -> (String, String) {
    ("time (s)".to_owned(), panel.y_label.clone())
}
