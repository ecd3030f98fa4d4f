//! `rhi trial --video FILE.gif` checked by the `gif` crate's decoder:
//! one frame per 1/fps of trial time (the trial's duration × fps + 1, from t = 0), every
//! frame the size of the still PNG (read back by the `png` crate) and at least the scaled
//! camera image, each frame delayed 1/fps; `.mp4` and `--video` with `--action` fail
//! with a typed error before any trial runs. Also: the `camera_view` figure embeds the
//! rendered view as a bitmap in its SVG.

use std::path::Path;
use std::process::Command;

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("rhi-video-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn rhi(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rhi"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

#[test]
fn the_video_has_one_frame_per_tick_of_its_rate() {
    let dir = tmp("gif");
    // A 7 s trial: 5 s settle, 2 s of stroking.
    std::fs::write(dir.join("short.toml"), "[trial]\nduration_s = 7.0\n").unwrap();
    let out = rhi(
        &[
            "trial",
            "--config",
            "short.toml",
            "--out",
            "out",
            "--video",
            "out/trial.gif",
            "--video-fps",
            "5",
            "--video-still",
            "out/still.png",
        ],
        &dir,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("video: out/trial.gif"), "{stdout}");

    let still = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(dir.join("out/still.png")).unwrap(),
    ));
    let still = still.read_info().unwrap();
    let (sw, sh) = (still.info().width, still.info().height);
    // The camera view at the default scale 0.5 of the 640 × 480 camera fits in a frame.
    assert!(sw >= 320 && sh >= 240, "{sw} × {sh}");

    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options
        .read_info(std::fs::File::open(dir.join("out/trial.gif")).unwrap())
        .unwrap();
    assert_eq!(
        (u32::from(decoder.width()), u32::from(decoder.height())),
        (sw, sh)
    );
    let mut frames = 0;
    while let Some(frame) = decoder.read_next_frame().unwrap() {
        assert_eq!((u32::from(frame.width), u32::from(frame.height)), (sw, sh));
        assert_eq!(frame.delay, 20, "1/5 s in hundredths");
        assert_eq!(frame.buffer.len(), 4 * sw as usize * sh as usize);
        frames += 1;
    }
    // Frames at t = 0, 0.2, …, 7.0 s.
    assert_eq!(frames, 7 * 5 + 1);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn only_gif_is_supported_and_fails_before_the_trial() {
    let dir = tmp("mp4");
    let out = rhi(&["trial", "--out", "out", "--video", "v.mp4"], &dir);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("only .gif is supported"), "{stderr}");
    assert!(!dir.join("out").exists(), "the trial ran");
    assert!(!dir.join("v.mp4").exists());
    let out = rhi(&["trial", "--action", "--video", "v.gif"], &dir);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--video needs a replayed trial"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_camera_view_figure_embeds_the_rendered_view() {
    use rhi::report::figures::{CameraPanel, RgbImage, camera_view_figure};
    let dir = tmp("figure");
    let (w, h) = (64u32, 48u32);
    let rgb: Vec<u8> = (0..w * h)
        .flat_map(|i| [(i % 251) as u8, 10, 200])
        .collect();
    let panel = CameraPanel {
        title: "t".to_owned(),
        image: RgbImage {
            width: w,
            height: h,
            rgb,
        },
        legend: vec![("fake arm".to_owned(), [238, 150, 64])],
        markers: vec![("fake end-effector".to_owned(), [32.0, 24.0])],
    };
    let written = camera_view_figure(&dir.join("camera_view"), (w, h), &[panel]).unwrap();
    let svg = std::fs::read_to_string(&written[0]).unwrap();
    assert!(svg.contains("<image"), "no bitmap in the SVG");
    assert!(svg.contains("data:image/png;base64,"));
    // A pixel-by-pixel fallback would write one <rect> per pixel.
    assert!(svg.matches("<rect").count() < 100);
    let _ = std::fs::remove_dir_all(&dir);
}
