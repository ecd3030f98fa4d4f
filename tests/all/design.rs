//! `rhi design` (crates/rhi-experiment/src/design/): bad input is refused naming its key
//! before anything runs; a seeded run writes the same table byte for byte at one and two
//! threads; `--resume` after a run cut short (its journal holding only the first designs,
//! as a kill leaves it) ends with the same table; the power grows with N on a fixed
//! design; the figures and the manifest are written.
//!
//! Each test drives the real binary (`CARGO_BIN_EXE_rhi`) on a small grid with cheap
//! surfaces and fits, in its own temporary folder.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn rhi() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rhi"))
}

fn folder(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("design-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A small grid: two distance sets, one length, sync only, N ∈ {4, 16, 64}; cheap fits.
const SMALL: &str = r#"
distance_sets_cm = [[15.0, 40.0], [5.0, 40.0]]
stimulation_s = [7.0]
delays_s = [[0.0]]
synchrony = ["sync_only"]
participants = [4, 16, 64]
studies = 12
check_studies = 0
bootstrap = 3
rivals = ["fe_likelihood", "bci_matching"]
bci_trials = 20
[surface]
points = 5
seeds = 1
[human_surface]
points = 7
seeds = 1
[human_fit]
max_iterations = 200
restarts = 0
screen_iterations = 40
[fit]
max_iterations = 40
restarts = 0
screen_iterations = 0
"#;

fn design_file(dir: &Path, text: &str) -> PathBuf {
    let path = dir.join("design.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn run(dir: &Path, design: &Path, out: &str, threads: usize, extra: &[&str]) -> Output {
    let output = rhi()
        .arg("design")
        .arg("--design")
        .arg(design)
        .arg("--out")
        .arg(dir.join(out))
        .args(extra)
        .env("RAYON_NUM_THREADS", threads.to_string())
        .output()
        .unwrap();
    assert!(
        output.status.success() || !extra.is_empty(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

fn refused(args: &[&str], design: Option<&str>, key: &str) {
    let dir = folder(&format!("bad-{}", key.replace('.', "-")));
    let mut c = rhi();
    c.arg("design").arg("--out").arg(dir.join("out"));
    if let Some(text) = design {
        c.arg("--design").arg(design_file(&dir, text));
    }
    let out = c.args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains(key), "expected {key} in: {stderr}");
    // Refused before anything was built: no result folder.
    assert!(!dir.join("out").exists(), "{stderr}");
}

#[test]
fn bad_input_is_refused_naming_its_key() {
    refused(&["--participants", "1"], None, "design.participants");
    refused(&[], Some("delays_s = [[0.0, 2.5]]\n"), "design.delays_s");
    refused(&[], Some("delays_s = []\n"), "design.delays_s");
    refused(
        &[],
        Some("distance_sets_cm = []\n"),
        "design.distance_sets_cm",
    );
    refused(&[], Some("stimulation_s = []\n"), "design.stimulation_s");
    refused(
        &[],
        Some("synchrony = [\"sometimes\"]\n"),
        "design.synchrony",
    );
    refused(&[], Some("studys = 3\n"), "design");
}

fn table(dir: &Path, out: &str) -> Vec<u8> {
    std::fs::read(dir.join(out).join("design.csv")).unwrap()
}

#[test]
fn a_seeded_run_is_the_same_at_one_and_two_threads_and_resumes_to_the_same_table() {
    let dir = folder("seeded");
    let design = design_file(&dir, SMALL);
    let one = run(&dir, &design, "one", 1, &[]);
    let two = run(&dir, &design, "two", 2, &[]);
    assert_eq!(table(&dir, "one"), table(&dir, "two"));
    assert_eq!(
        std::fs::read(dir.join("one/design_predictions.csv")).unwrap(),
        std::fs::read(dir.join("two/design_predictions.csv")).unwrap()
    );
    let text = String::from_utf8_lossy(&one.stdout);
    assert!(text.contains("Design study:"), "{text}");
    let _ = two;
    for f in [
        "design.json",
        "design_power.svg",
        "design_power.png",
        "design_drift.svg",
    ] {
        assert!(dir.join("one").join(f).exists(), "{f}");
    }
    let manifest = std::fs::read_to_string(dir.join("one/rhi-manifest.json")).unwrap();
    assert!(manifest.contains("\"complete\": true") && manifest.contains("design_power.svg"));

    // A run cut short: its journal holds the first two of the six designs (what a kill
    // after two designs leaves), the manifest not complete.
    let cut = dir.join("cut");
    std::fs::create_dir_all(&cut).unwrap();
    let journal = std::fs::read_to_string(dir.join("one/.rhi-journal.jsonl")).unwrap();
    let lines: Vec<&str> = journal.lines().collect();
    assert_eq!(lines.len(), 6);
    std::fs::write(
        cut.join(".rhi-journal.jsonl"),
        format!("{}\n{}\n{{\"config_h", lines[0], lines[1]),
    )
    .unwrap();
    let manifest = manifest.replace("\"complete\": true", "\"complete\": false");
    std::fs::write(cut.join("rhi-manifest.json"), manifest).unwrap();
    let resumed = run(&dir, &design, "cut", 2, &["--resume"]);
    let stderr = String::from_utf8_lossy(&resumed.stderr);
    assert!(resumed.status.success(), "{stderr}");
    assert!(stderr.contains("resuming: 2 of 6 designs"), "{stderr}");
    assert_eq!(table(&dir, "one"), table(&dir, "cut"));

    // Another study's folder is not resumed.
    let other = design_file(&dir, &SMALL.replace("studies = 12", "studies = 13"));
    let refused = run(&dir, &other, "one", 1, &["--resume"]);
    assert_eq!(refused.status.code(), Some(2));
}

#[test]
fn the_power_grows_with_the_participants_on_a_fixed_design() {
    let dir = folder("growth");
    let design = design_file(
        &dir,
        &SMALL
            .replace("[[15.0, 40.0], [5.0, 40.0]]", "[[5.0, 15.0, 40.0]]")
            .replace("participants = [4, 16, 64]", "participants = [4, 32, 256]")
            .replace("max_iterations = 40", "max_iterations = 200")
            .replace("studies = 12", "studies = 40"),
    );
    run(&dir, &design, "out", 2, &[]);
    let text = std::fs::read_to_string(dir.join("out/design.json")).unwrap();
    let rows: Vec<serde_json::Value> = serde_json::from_str(&text).unwrap();
    let mut by_n: Vec<(u64, f64, f64)> = rows
        .iter()
        .map(|r| {
            (
                r["participants"].as_u64().unwrap(),
                r["power"].as_f64().unwrap(),
                r["power_se"].as_f64().unwrap(),
            )
        })
        .collect();
    by_n.sort_by_key(|r| r.0);
    // Monotone within the Monte-Carlo error (2 SE of the difference).
    for w in by_n.windows(2) {
        let se = (w[0].2.powi(2) + w[1].2.powi(2)).sqrt();
        assert!(w[1].1 >= w[0].1 - 2.0 * se, "{by_n:?}");
    }
    // And it does rise over a 64-fold N.
    assert!(by_n[2].1 > by_n[0].1, "{by_n:?}");
    // Every row: a power and a wrong-pick share in [0, 1] that add up to at most 1.
    for r in &rows {
        let p = r["power"].as_f64().unwrap();
        let w = r["wrong"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&p) && (0.0..=1.0).contains(&w) && p + w <= 1.0 + 1e-12);
    }
}
