//! Bad input to the `rhi` command is exit code 2 with a message naming the file, key or
//! flag and the value, before anything runs; the README's syntax is the command's.
//! Before: a missing `--config` file and a non-UTF-8 CSV exited 1, a duplicated distance
//! ran its trials twice, `--speed 1e-300` ran unpaced, and `--goal-px u,v` was rejected.

use crate::common::{folder, rhi};
use std::process::{Command, Output};

/// Exit 2 and stderr containing every one of `said`.
fn refused(out: &Output, said: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    for s in said {
        assert!(err.contains(s), "{s:?} not in: {err}");
    }
}

#[test]
fn input_errors_exit_2_naming_the_file_key_and_value() {
    let dir = folder("refused");
    let missing = dir.join("missing.toml");
    let missing = missing.to_str().unwrap();
    refused(
        &rhi(&["sweep", "--config", missing, "--out", "x"]),
        &[missing, "cannot read it"],
    );

    let latin1 = dir.join("human.csv");
    std::fs::write(&latin1, b"distance_cm,mean_mm\n15,1\n20,caf\xe9\n").unwrap();
    let latin1 = latin1.to_str().unwrap();
    refused(
        &rhi(&["calibrate", "--human", latin1]),
        &[latin1, "line 3", "not UTF-8"],
    );

    let study = dir.join("twice.toml");
    std::fs::write(&study, "[grid]\ndistances_cm = [15.0, 30.0, 15.0]\n").unwrap();
    let out = dir.join("out");
    refused(
        &rhi(&[
            "sweep",
            "--config",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]),
        &["grid.distances_cm", "= 15", "twice"],
    );
    assert!(!out.exists(), "nothing is written for a refused study");

    let misspelt = dir.join("misspelt.toml");
    std::fs::write(&misspelt, "[grid]\nseedz = 3\n").unwrap();
    refused(
        &rhi(&["sweep", "--config", misspelt.to_str().unwrap()]),
        &["line 2: grid.seedz", "= seedz", "unknown field"],
    );

    refused(
        &rhi(&["trial", "--live", "--speed", "1e-300"]),
        &["--speed", "log.live.speed", "at least 0.001"],
    );
}

#[test]
fn the_goal_in_the_image_is_written_u_comma_v_as_the_readme_says() {
    let dir = folder("goal");
    for (args, name) in [
        (["320,240"].as_slice(), "comma"),
        (&["320", "240"], "space"),
    ] {
        let out = dir.join(name);
        let mut all = vec![
            "trial",
            "--reach",
            "--reach-duration-s",
            "0.2",
            "--image-rate-hz",
            "0",
            "--json",
            "--out",
            out.to_str().unwrap(),
            "--goal-px",
        ];
        all.extend_from_slice(args);
        let run = rhi(&all);
        assert!(
            run.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        let reach: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("reach.json")).unwrap())
                .unwrap();
        assert_eq!(
            reach[0]["goal_px"],
            serde_json::json!([320.0, 240.0]),
            "{args:?}"
        );
    }
}

/// Under a file size limit (`ulimit -f`) rhi died of SIGXFSZ without a word; a full disk
/// read "MCAP error: attempted another write after a write method failed". Now both are
/// the log's error with the system's reason, exit 1, and nothing is left behind.
#[cfg(unix)]
#[test]
fn a_file_size_limit_is_an_error_naming_the_file_and_the_reason() {
    let dir = folder("fsize");
    let out = dir.join("trial");
    // 200 blocks of 512 B: the log's first chunks fit, its images do not.
    let run = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -f 200; exec \"$0\" trial --image-rate-hz 10 --out '{}'",
            out.display()
        ))
        .arg(env!("CARGO_BIN_EXE_rhi"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{err}");
    assert!(
        err.contains("trial.mcap") && err.contains("File too large"),
        "{err}"
    );
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

/// A negative number is a value, not an unknown flag: `--distance-cm -5` read "unexpected
/// argument '-5'"; now the distance's own check refuses it, naming the flag.
#[test]
fn a_negative_distance_is_parsed_and_refused_naming_the_flag() {
    let dir = folder("negative");
    let out = dir.join("out");
    let run = rhi(&[
        "trial",
        "--distance-cm",
        "-5",
        "--out",
        out.to_str().unwrap(),
    ]);
    refused(&run, &["--distance-cm", "-5", "[0.1, 500] cm"]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(!err.contains("unexpected argument"), "{err}");
    // The other numeric flags take negative values too, and refuse them by their checks.
    refused(
        &rhi(&["trial", "--live", "--speed", "-2"]),
        &["--speed", "log.live.speed"],
    );
}

/// A video of another kind than GIF is bad usage (exit 2, before the trial), as the exit
/// codes of docs/guide/commands.md say; it was 1, a failure while running.
#[test]
fn a_video_that_is_not_a_gif_is_refused_with_exit_2() {
    let dir = folder("mp4");
    let out = dir.join("out");
    refused(
        &rhi(&["trial", "--video", "x.mp4", "--out", out.to_str().unwrap()]),
        &["--video", "x.mp4", "only .gif is supported"],
    );
    assert!(!out.join("trial.mcap").exists(), "the trial ran");
}

/// `--wait-for-client` and `--hold` are options of the live view: without `--live` they
/// are bad usage.
#[test]
fn wait_for_client_and_hold_need_live() {
    for flag in ["--wait-for-client", "--hold"] {
        refused(&rhi(&["trial", flag]), &[flag, "--live"]);
    }
}
