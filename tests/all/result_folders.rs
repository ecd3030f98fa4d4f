//! Result folders of the `rhi` command (crates/rhi-experiment/src/results.rs): Ctrl-C stops
//! a sweep promptly with exit 130 and keeps the finished trials; `--resume` after an
//! interrupt or a `kill -9` ends with the same tables, byte for byte, as an uninterrupted
//! run; a second writer is refused; a new run never leaves an old run's files beside its
//! own; the manifest says `complete: true` only at the end.
//!
//! Each test drives the real binary (`CARGO_BIN_EXE_rhi`) in its own temporary folder.
//! Signals are sent with the system's `kill` command (Unix only).

#![cfg(unix)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn rhi() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rhi"))
}

/// A fresh folder under the target directory's temporary space.
fn folder(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("result_folders-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A study of `seeds` seeds × 3 distances × the default modalities.
fn study(dir: &Path, seeds: u32, first_seed: u32) -> PathBuf {
    let path = dir.join("study.toml");
    std::fs::write(
        &path,
        format!(
            "[grid]\ndistances_cm = [15.0, 25.0, 30.0]\nseeds = {seeds}\nfirst_seed = {first_seed}\n"
        ),
    )
    .unwrap();
    path
}

fn sweep(config: &Path, out: &Path, resume: bool) -> Command {
    let mut c = rhi();
    c.arg("sweep")
        .arg("--config")
        .arg(config)
        .arg("--out")
        .arg(out);
    if resume {
        c.arg("--resume");
    }
    c
}

fn run(mut c: Command) -> Output {
    c.output().unwrap()
}

fn spawn(mut c: Command) -> Child {
    c.stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn signal(child: &Child, name: &str) {
    let status = Command::new("kill")
        .arg(format!("-{name}"))
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(status.success(), "kill -{name} failed");
}

fn manifest(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("rhi-manifest.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn journal_lines(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join(".rhi-journal.jsonl"))
        .map(|t| t.lines().count())
        .unwrap_or(0)
}

/// Waits until the journal of `dir` holds at least `n` trials (the run is under way).
fn wait_for_trials(dir: &Path, n: usize, child: &mut Child) {
    let start = Instant::now();
    while journal_lines(dir) < n {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before {n} trials were journaled"
        );
        assert!(start.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(20));
    }
}

const TABLES: [&str; 4] = ["trials.csv", "trials.json", "summary.csv", "summary.json"];

fn assert_same_tables(a: &Path, b: &Path) {
    for name in TABLES {
        let x = std::fs::read(a.join(name)).unwrap();
        let y = std::fs::read(b.join(name)).unwrap();
        assert!(
            x == y,
            "{name} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

/// Seeds of the long study (3 distances × the default grid's sides and modalities each).
const SEEDS: u32 = 30;

#[test]
fn ctrl_c_stops_a_sweep_keeps_its_trials_and_resume_finishes_it() {
    let dir = folder("ctrl-c");
    let config = study(&dir, SEEDS, 1);
    let whole = dir.join("whole");
    let out = run(sweep(&config, &whole, false));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(manifest(&whole)["complete"], true);
    let trials = std::fs::read_to_string(whole.join("trials.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert_eq!(manifest(&whole)["trials"], trials);
    assert_eq!(journal_lines(&whole), trials);

    let cut = dir.join("cut");
    let mut child = spawn(sweep(&config, &cut, false));
    wait_for_trials(&cut, 20, &mut child);
    signal(&child, "INT");
    let sent = Instant::now();
    let status = child.wait().unwrap();
    let stopped = sent.elapsed();
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
    assert_eq!(status.code(), Some(130), "{stderr}");
    // The old code ran on for 12–26 s; a tick is well under a millisecond. The bound
    // is loose for a loaded 2-core machine; the measured latency is in the README.
    assert!(
        stopped < Duration::from_secs(3),
        "stopped {stopped:?} after SIGINT"
    );
    assert!(stderr.contains("--resume"), "{stderr}");
    let kept = journal_lines(&cut);
    assert!(kept >= 20 && kept < trials, "kept {kept} of {trials}");
    assert_eq!(manifest(&cut)["complete"], false);
    for name in TABLES {
        assert!(
            !cut.join(name).exists(),
            "{name} written by an interrupted run"
        );
    }

    let out = run(sweep(&config, &cut, true));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(
        said.contains(&format!("resuming: {kept} of {trials}")),
        "{said}"
    );
    assert_same_tables(&whole, &cut);
    let m = manifest(&cut);
    assert_eq!(m["complete"], true);
    assert_eq!(m["trials"], trials);
    assert_eq!(m["config_hash"], manifest(&whole)["config_hash"]);
}

#[test]
fn a_killed_sweep_resumes_to_the_same_tables() {
    let dir = folder("kill-9");
    let config = study(&dir, SEEDS, 7);
    let cut = dir.join("cut");
    let mut child = spawn(sweep(&config, &cut, false));
    wait_for_trials(&cut, 30, &mut child);
    signal(&child, "KILL");
    child.wait().unwrap();
    assert_eq!(manifest(&cut)["complete"], false);

    let out = run(sweep(&config, &cut, true));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let whole = dir.join("whole");
    let out = run(sweep(&config, &whole, false));
    assert!(out.status.success());
    assert_same_tables(&whole, &cut);
}

#[test]
fn resume_refuses_another_study_or_an_empty_folder() {
    let dir = folder("resume-other");
    let out_dir = dir.join("out");
    let empty = run(sweep(&study(&dir, 2, 1), &out_dir, true));
    assert_eq!(empty.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&empty.stderr).contains("nothing to resume"));

    let first = run(sweep(&study(&dir, 2, 1), &out_dir, false));
    assert!(first.status.success());
    let other = run(sweep(&study(&dir, 2, 5), &out_dir, true));
    assert_eq!(other.status.code(), Some(2));
    let said = String::from_utf8_lossy(&other.stderr);
    assert!(
        said.contains("`resume`") && said.contains("holds a run of"),
        "{said}"
    );
}

#[test]
fn a_second_writer_of_a_folder_is_refused() {
    let dir = folder("locked");
    let config = study(&dir, SEEDS, 1);
    let out_dir = dir.join("out");
    let mut first = spawn(sweep(&config, &out_dir, false));
    wait_for_trials(&out_dir, 1, &mut first);
    let second = run(sweep(&config, &out_dir, false));
    let _ = first.kill();
    first.wait().unwrap();
    assert_eq!(second.status.code(), Some(1));
    let said = String::from_utf8_lossy(&second.stderr);
    assert!(
        said.contains("another rhi process or thread is writing it"),
        "{said}"
    );
}

#[test]
fn a_new_run_removes_the_files_of_the_old_one() {
    let dir = folder("replace");
    let out_dir = dir.join("out");
    let mut first = rhi();
    first
        .args(["replicate", "--seeds", "1", "--out"])
        .arg(&out_dir);
    let out = run(first);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let files = |m: &serde_json::Value| -> Vec<String> {
        m["files"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f.as_str().unwrap().to_owned())
            .collect()
    };
    let old = files(&manifest(&out_dir));
    assert!(old.iter().any(|f| f == "drift.png"), "{old:?}");
    // A file rhi did not write stays.
    std::fs::write(out_dir.join("notes.txt"), "mine").unwrap();

    let mut second = rhi();
    second
        .args([
            "replicate",
            "--seeds",
            "1",
            "--seed",
            "9",
            "--no-figures",
            "--out",
        ])
        .arg(&out_dir);
    let out = run(second);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m = manifest(&out_dir);
    assert_eq!(m["complete"], true);
    for name in &old {
        let listed = files(&m).contains(name);
        assert_eq!(
            out_dir.join(name).exists(),
            listed,
            "{name}: on disk must mean listed by the new manifest"
        );
    }
    assert!(!out_dir.join("drift.png").exists());
    assert!(out_dir.join("notes.txt").exists());
    // No temporaries or staging left behind.
    for entry in std::fs::read_dir(&out_dir).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(
            !name.contains(".tmp-") && name != ".rhi-staging" && name != ".rhi.lock",
            "left behind: {name}"
        );
    }
}

#[test]
fn a_folder_whose_manifest_was_removed_never_resumes_another_study() {
    // `rm D/*` removes the tables and the manifest but keeps the hidden journal. A sweep
    // of another configuration without --resume printed "resuming: 6 of 6" and wrote the
    // old configuration's drifts as its own.
    let dir = folder("orphan-journal");
    let old = study(&dir, 2, 1);
    let out_dir = dir.join("out");
    assert!(run(sweep(&old, &out_dir, false)).status.success());
    assert!(journal_lines(&out_dir) > 0);
    for entry in std::fs::read_dir(&out_dir).unwrap() {
        let path = entry.unwrap().path();
        if !path.file_name().unwrap().to_string_lossy().starts_with('.') {
            std::fs::remove_file(path).unwrap();
        }
    }
    let new = dir.join("new.toml");
    std::fs::write(
        &new,
        std::fs::read_to_string(&old).unwrap() + "[estimator]\nb1 = 45.0\n",
    )
    .unwrap();
    let out = run(sweep(&new, &out_dir, false));
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{said}");
    assert!(!said.contains("resuming"), "{said}");
    // The truth: the new configuration run into a fresh folder.
    let fresh = dir.join("fresh");
    assert!(run(sweep(&new, &fresh, false)).status.success());
    assert_same_tables(&fresh, &out_dir);
}
