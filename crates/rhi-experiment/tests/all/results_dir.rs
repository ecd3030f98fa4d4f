//! `ResultDir` on its own (no simulation): the lock, the manifest's life cycle, the
//! journal's reading of a cut last line and of a journal of another study, the staging of
//! figures. The command-level behaviour (Ctrl-C, kill -9, --resume) is in the workspace's
//! `tests/result_folders.rs`.

use rhi_core::fe::{Modality, VisuoTactile};
use rhi_experiment::ExperimentError;
use rhi_experiment::results::{JOURNAL_FILE, MANIFEST_FILE, read_manifest};
use rhi_experiment::{Condition, EstimatorParams, ResultDir, TrialRow};
use rhi_sim::experimenter::Synchrony;
use rhi_sim::fake_arm::Side;
use std::path::PathBuf;

fn folder(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("results_dir-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn condition(seed: u64) -> Condition {
    Condition {
        distance_cm: 15.0,
        side: Side::Medial,
        modality: Modality::Both,
        synchrony: Synchrony::Synchronous,
        variant: VisuoTactile::Likelihood,
        seed,
        params: EstimatorParams::default(),
    }
}

/// A row of `c` with an arbitrary, not round drift (to check exact round trips).
fn row(c: &Condition, drift_cm: f64) -> TrialRow {
    TrialRow {
        distance_cm: c.distance_cm,
        side: c.side,
        modality: c.modality,
        synchrony: c.synchrony,
        variant: c.variant,
        seed: c.seed,
        params: c.params,
        drift_cm,
        relative_drift: drift_cm / c.distance_cm,
        settle_error_rad: 0.1 + drift_cm * 1e-3,
        tactile_onsets: 5,
        visual_onsets: 5,
        duration_s: 12.0,
        readout: rhi_experiment::Readout::End,
        illusion_index: 0.25 + drift_cm * 1e-3,
        visual_drift_cm: f64::NAN,
        estimator_b1: 64.5,
        estimator_a1: 0.04,
    }
}

#[test]
fn a_second_writer_is_locked_out_until_the_first_is_done() {
    let dir = folder("lock");
    let first = ResultDir::open(&dir, "test", "h", 0, false).unwrap();
    match ResultDir::open(&dir, "test", "h", 0, false) {
        Err(ExperimentError::View(rhi_view::ViewError::Locked { path, .. })) => {
            assert_eq!(path, dir)
        }
        other => panic!("expected Locked, got {other:?}"),
    }
    first.finish().unwrap();
    ResultDir::open(&dir, "test", "h", 0, false).unwrap();
}

#[test]
fn the_manifest_says_complete_only_after_finish_and_lists_the_files() {
    let dir = folder("manifest");
    let mut out = ResultDir::open(&dir, "test", "abc", 2, false).unwrap();
    let m = read_manifest(&dir.join(MANIFEST_FILE)).unwrap().unwrap();
    assert!(!m.complete);
    assert_eq!(m.finished, None);
    out.write_csv("t.csv", &[row(&condition(1), 0.5)]).unwrap();
    let staging = out.staging().unwrap();
    std::fs::write(staging.join("b.svg"), "<svg/>").unwrap();
    std::fs::write(staging.join("a.png"), "png").unwrap();
    let moved = out.commit_staged().unwrap();
    assert_eq!(moved, vec![dir.join("a.png"), dir.join("b.svg")]);
    assert!(!staging.exists());
    let m = out.finish().unwrap();
    assert!(m.complete);
    assert!(m.finished.is_some());
    assert_eq!(m.files, ["t.csv", "a.png", "b.svg"]);
    assert_eq!(read_manifest(&dir.join(MANIFEST_FILE)).unwrap().unwrap(), m);
}

#[test]
fn a_new_run_removes_the_listed_files_of_the_old_one_only() {
    let dir = folder("replace");
    let mut out = ResultDir::open(&dir, "test", "one", 0, false).unwrap();
    out.write_json("old.json", &[1.0_f64]).unwrap();
    out.finish().unwrap();
    std::fs::write(dir.join("user.txt"), "kept").unwrap();
    let out = ResultDir::open(&dir, "test", "two", 0, false).unwrap();
    assert!(!dir.join("old.json").exists());
    assert!(dir.join("user.txt").exists());
    out.finish().unwrap();
    // A hand-edited manifest naming a file outside the folder removes nothing there.
    let outside = folder("replace-outside");
    std::fs::create_dir_all(&outside).unwrap();
    let victim = outside.join("keep.txt");
    std::fs::write(&victim, "kept").unwrap();
    let manifest = dir.join(MANIFEST_FILE);
    let text = std::fs::read_to_string(&manifest).unwrap().replace(
        "\"files\": []",
        &format!(
            "\"files\": [\"../results_dir-replace-outside/keep.txt\", {:?}]",
            victim.display().to_string()
        ),
    );
    assert!(
        text.contains("keep.txt"),
        "the manifest was not edited: {text}"
    );
    std::fs::write(&manifest, text).unwrap();
    drop(ResultDir::open(&dir, "test", "three", 0, false).unwrap());
    assert!(victim.exists(), "a file outside the folder was removed");
}

#[test]
fn the_journal_round_trips_rows_exactly_and_skips_a_cut_last_line() {
    let dir = folder("journal");
    let conditions: Vec<Condition> = (1..=3).map(condition).collect();
    let drifts = [0.1 + 0.2, std::f64::consts::PI / 7.0, -1.0e-17];
    {
        let mut out = ResultDir::open(&dir, "test", "h", 3, false).unwrap();
        let (journal, rows) = out.journal(&conditions).unwrap();
        assert!(rows.iter().all(Option::is_none));
        journal.append(2, &row(&conditions[2], drifts[2])).unwrap();
        journal.append(0, &row(&conditions[0], drifts[0])).unwrap();
    }
    // A writer killed in the middle of its third line.
    let path = dir.join(JOURNAL_FILE);
    let mut text = std::fs::read_to_string(&path).unwrap();
    text.push_str("{\"index\":1,\"row\":{\"distance_cm\":15.0,\"si");
    std::fs::write(&path, text).unwrap();

    let mut out = ResultDir::open(&dir, "test", "h", 3, true).unwrap();
    let (_, rows) = out.journal(&conditions).unwrap();
    assert_eq!(rows[0], Some(row(&conditions[0], drifts[0])));
    assert_eq!(rows[1], None);
    assert_eq!(rows[2], Some(row(&conditions[2], drifts[2])));
    // Bit for bit.
    assert_eq!(
        rows[0].as_ref().unwrap().drift_cm.to_bits(),
        drifts[0].to_bits()
    );
}

#[test]
fn a_journal_of_another_study_is_refused_naming_the_line() {
    let dir = folder("foreign");
    let conditions: Vec<Condition> = (1..=2).map(condition).collect();
    {
        let mut out = ResultDir::open(&dir, "test", "h", 2, false).unwrap();
        let (journal, _) = out.journal(&conditions).unwrap();
        journal.append(0, &row(&conditions[0], 0.3)).unwrap();
    }
    let other: Vec<Condition> = (5..=6).map(condition).collect();
    let mut out = ResultDir::open(&dir, "test", "h", 2, true).unwrap();
    match out.journal(&other) {
        Err(ExperimentError::Config { key, value, reason }) => {
            assert_eq!(key, "resume");
            assert!(value.ends_with("line 1"), "{value}");
            assert!(reason.contains("another study"), "{reason}");
        }
        other => panic!("expected a resume error, got {other:?}"),
    }
}

#[test]
fn resume_needs_the_same_command_and_configuration() {
    let dir = folder("resume");
    assert!(matches!(
        ResultDir::open(&dir, "test", "h", 0, true),
        Err(ExperimentError::Config { key, .. }) if key == "resume"
    ));
    ResultDir::open(&dir, "test", "h", 0, false)
        .unwrap()
        .finish()
        .unwrap();
    for (command, hash) in [("other", "h"), ("test", "g")] {
        assert!(matches!(
            ResultDir::open(&dir, command, hash, 0, true),
            Err(ExperimentError::Config { key, .. }) if key == "resume"
        ));
    }
    ResultDir::open(&dir, "test", "h", 0, true).unwrap();
}

#[test]
fn a_row_without_an_illusion_index_reads_back_from_json() {
    // A trial without a felt touch has illusion_index NaN, which JSON writes as null.
    let c = condition(3);
    let mut r = row(&c, 0.5);
    r.illusion_index = f64::NAN;
    let text = serde_json::to_string(&r).unwrap();
    assert!(text.contains("\"illusion_index\":null"), "{text}");
    let back: TrialRow = serde_json::from_str(&text).unwrap();
    assert!(back.illusion_index.is_nan());
    assert_eq!(back.drift_cm, r.drift_cm);
}

#[test]
fn the_visual_drift_reads_back_from_json_off_and_on() {
    // Off (no rubber hand's latent) it is NaN, JSON's null; on, a number.
    let c = condition(3);
    let mut r = row(&c, 0.5);
    let text = serde_json::to_string(&r).unwrap();
    assert!(text.contains("\"visual_drift_cm\":null"), "{text}");
    let back: TrialRow = serde_json::from_str(&text).unwrap();
    assert!(back.visual_drift_cm.is_nan());
    r.visual_drift_cm = -0.125;
    let back: TrialRow = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
    assert_eq!(back.visual_drift_cm, -0.125);
}

#[test]
fn a_journal_row_without_the_estimator_s_values_reads_them_as_nan() {
    // A line written before the row named the estimator's b1 and a1 (or by hand) lacks
    // them: they are NaN, not 0 or 1, and the rest of the row is read.
    let c = condition(3);
    let r = row(&c, 0.5);
    let mut value = serde_json::to_value(&r).unwrap();
    let object = value.as_object_mut().unwrap();
    assert_eq!(object.remove("estimator_b1").unwrap(), 64.5);
    assert_eq!(object.remove("estimator_a1").unwrap(), 0.04);
    let back: TrialRow = serde_json::from_value(value).unwrap();
    assert!(back.estimator_b1.is_nan() && back.estimator_a1.is_nan());
    assert_eq!(back.drift_cm, 0.5);
}

/// The journal's lines as text (each one whole, ending in a newline).
fn journal_text(dir: &std::path::Path) -> String {
    std::fs::read_to_string(dir.join(JOURNAL_FILE)).unwrap()
}

#[test]
fn a_run_without_resume_never_reuses_a_journal_even_without_its_manifest() {
    // `rm D/*` keeps the hidden journal and removes the manifest; a run of another
    // configuration must start from nothing.
    let dir = folder("orphan-journal");
    let conditions: Vec<Condition> = (1..=2).map(condition).collect();
    {
        let mut out = ResultDir::open(&dir, "test", "old", 2, false).unwrap();
        let (journal, _) = out.journal(&conditions).unwrap();
        journal.append(0, &row(&conditions[0], 0.3)).unwrap();
        journal.append(1, &row(&conditions[1], 0.4)).unwrap();
    }
    std::fs::remove_file(dir.join(MANIFEST_FILE)).unwrap();
    let mut out = ResultDir::open(&dir, "test", "new", 2, false).unwrap();
    let (_, rows) = out.journal(&conditions).unwrap();
    assert_eq!(rows, [None, None]);
    assert_eq!(journal_text(&dir), "");
}

#[test]
fn resume_refuses_a_journal_line_of_another_configuration_naming_the_line() {
    let dir = folder("other-hash");
    let conditions: Vec<Condition> = (1..=2).map(condition).collect();
    {
        let mut out = ResultDir::open(&dir, "test", "old", 2, false).unwrap();
        let (journal, _) = out.journal(&conditions).unwrap();
        journal.append(1, &row(&conditions[1], 0.4)).unwrap();
    }
    // A manifest of another configuration put beside the journal (a copied folder, an
    // edited manifest): the journal's own lines say whose they are.
    let manifest = dir.join(MANIFEST_FILE);
    let text = std::fs::read_to_string(&manifest)
        .unwrap()
        .replace("\"old\"", "\"new\"");
    std::fs::write(&manifest, text).unwrap();
    let mut out = ResultDir::open(&dir, "test", "new", 2, true).unwrap();
    match out.journal(&conditions) {
        Err(ExperimentError::Config { key, value, reason }) => {
            assert_eq!(key, "resume");
            assert!(
                value.ends_with(&format!("{JOURNAL_FILE} line 1")),
                "{value}"
            );
            assert!(
                reason.contains("configuration old") && reason.contains("another study"),
                "{reason}"
            );
        }
        other => panic!("expected a resume error, got {other:?}"),
    }
}

#[test]
fn a_torn_last_line_is_cut_before_the_resumed_run_appends() {
    let dir = folder("torn");
    let conditions: Vec<Condition> = (1..=3).map(condition).collect();
    {
        let mut out = ResultDir::open(&dir, "test", "h", 3, false).unwrap();
        let (journal, _) = out.journal(&conditions).unwrap();
        journal.append(0, &row(&conditions[0], 0.1)).unwrap();
    }
    let whole = journal_text(&dir);
    // A full disk (or a kill) in the middle of the second append.
    let mut torn = whole.clone();
    torn.push_str("{\"config_hash\":\"h\",\"index\":1,\"row\":{\"dist");
    std::fs::write(dir.join(JOURNAL_FILE), &torn).unwrap();
    {
        let mut out = ResultDir::open(&dir, "test", "h", 3, true).unwrap();
        let (journal, rows) = out.journal(&conditions).unwrap();
        assert_eq!(rows[0], Some(row(&conditions[0], 0.1)));
        assert_eq!(rows[1], None);
        // The partial bytes are gone before anything is appended.
        assert_eq!(journal_text(&dir), whole);
        journal.append(1, &row(&conditions[1], 0.2)).unwrap();
    }
    // Every line is whole, and a second resume reads all of them (the old code wrote the
    // new line after the partial one, and every later resume failed on it).
    let text = journal_text(&dir);
    assert!(text.ends_with('\n') && text.lines().count() == 2, "{text}");
    for line in text.lines() {
        serde_json::from_str::<serde_json::Value>(line).unwrap();
    }
    let mut out = ResultDir::open(&dir, "test", "h", 3, true).unwrap();
    let (_, rows) = out.journal(&conditions).unwrap();
    assert_eq!(
        rows,
        [
            Some(row(&conditions[0], 0.1)),
            Some(row(&conditions[1], 0.2)),
            None
        ]
    );
}

#[cfg(unix)]
#[test]
fn the_journal_is_never_written_through_a_symbolic_link() {
    let dir = folder("symlink");
    let outside = folder("symlink-outside");
    std::fs::create_dir_all(&outside).unwrap();
    let victim = outside.join("victim.txt");
    std::fs::write(&victim, "untouched\n").unwrap();
    let conditions: Vec<Condition> = (1..=1).map(condition).collect();
    ResultDir::open(&dir, "test", "h", 1, false)
        .unwrap()
        .finish()
        .unwrap();
    std::os::unix::fs::symlink(&victim, dir.join(JOURNAL_FILE)).unwrap();
    // Resumed: the link is refused, naming the journal.
    let mut out = ResultDir::open(&dir, "test", "h", 1, true).unwrap();
    match out.journal(&conditions) {
        Err(ExperimentError::Io { path, source }) => {
            assert_eq!(path, dir.join(JOURNAL_FILE));
            assert!(source.to_string().contains("symbolic link"), "{source}");
        }
        other => panic!("expected an Io error, got {other:?}"),
    }
    drop(out);
    // A new run removes the link itself and writes its own journal in the folder.
    let mut out = ResultDir::open(&dir, "test", "h", 1, false).unwrap();
    let (journal, _) = out.journal(&conditions).unwrap();
    journal.append(0, &row(&conditions[0], 0.5)).unwrap();
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "untouched\n");
    assert!(
        !dir.join(JOURNAL_FILE)
            .symlink_metadata()
            .unwrap()
            .file_type()
            .is_symlink()
    );
}

#[test]
fn a_killed_resume_still_lists_every_file_so_the_next_run_removes_them() {
    let dir = folder("killed-resume");
    let conditions: Vec<Condition> = (1..=1).map(condition).collect();
    let mut out = ResultDir::open(&dir, "test", "h", 1, false).unwrap();
    let (journal, _) = out.journal(&conditions).unwrap();
    journal.append(0, &row(&conditions[0], 0.5)).unwrap();
    out.write_table("trials", &[row(&conditions[0], 0.5)])
        .unwrap();
    let staging = out.staging().unwrap();
    std::fs::write(staging.join("drift.svg"), "<svg/>").unwrap();
    out.commit_staged().unwrap();
    out.finish().unwrap();
    // A resume (with --no-figures) that is killed before it finishes: its manifest must
    // still name the earlier run's tables, figure and journal.
    let mut resumed = ResultDir::open(&dir, "test", "h", 1, true).unwrap();
    let _ = resumed.journal(&conditions).unwrap();
    drop(resumed);
    let m = read_manifest(&dir.join(MANIFEST_FILE)).unwrap().unwrap();
    assert!(!m.complete);
    for name in ["trials.csv", "trials.json", "drift.svg", JOURNAL_FILE] {
        assert!(dir.join(name).exists(), "{name}");
        assert!(
            m.files.iter().any(|f| f == name),
            "{name} not in {:?}",
            m.files
        );
    }
    // A new run of another configuration removes all of them.
    drop(ResultDir::open(&dir, "test", "other", 1, false).unwrap());
    for name in ["trials.csv", "trials.json", "drift.svg", JOURNAL_FILE] {
        assert!(!dir.join(name).exists(), "{name} left beside the new run");
    }
}

#[test]
fn a_file_is_listed_before_it_is_written() {
    // A write that fails (here: a folder in the way of the table, as a full disk would
    // fail it after the earlier tables) leaves a manifest naming every file of the run.
    let dir = folder("listed-first");
    let mut out = ResultDir::open(&dir, "test", "h", 0, false).unwrap();
    out.write_json("first.json", &[1.0_f64]).unwrap();
    std::fs::create_dir_all(dir.join("second.json")).unwrap();
    assert!(out.write_json("second.json", &[2.0_f64]).is_err());
    drop(out);
    let m = read_manifest(&dir.join(MANIFEST_FILE)).unwrap().unwrap();
    assert_eq!(m.files, ["first.json", "second.json"]);
}

#[test]
fn temporaries_of_dead_writers_are_removed_by_the_next_run() {
    let dir = folder("stale");
    std::fs::create_dir_all(&dir).unwrap();
    // Linux's pids are at most 2^22 (pid_max): 4 000 000 000 is never a running process.
    let dead = dir.join(".trials.csv.tmp-4000000000-0");
    let mine = dir.join(format!(".summary.csv.tmp-{}-7", std::process::id()));
    let log = dir.join(".trial.mcap.tmp-4000000000-0");
    let user = dir.join("notes.tmp-4000000000-0");
    for p in [&dead, &mine, &log, &user] {
        std::fs::write(p, "partial").unwrap();
    }
    drop(ResultDir::open(&dir, "test", "h", 0, false).unwrap());
    assert_eq!(dead.exists(), !cfg!(target_os = "linux"));
    // A running writer's temporary, a trial log's (still recoverable) and a file that is
    // not a temporary stay.
    assert!(mine.exists() && log.exists() && user.exists());
}

#[test]
fn an_indexed_journal_gives_back_its_rows_in_order_bit_for_bit_across_a_resume() {
    let dir = folder("journal-indexed");
    let conditions: Vec<Condition> = (1..=4).map(condition).collect();
    let listed = rhi_experiment::Listed::new(&conditions);
    let drifts = [0.1 + 0.2, std::f64::consts::PI / 7.0, -1.0e-17, 1.0 / 3.0];
    {
        let mut out = ResultDir::open(&dir, "test", "h", 4, false).unwrap();
        let journal = out.trial_journal(&listed, 4).unwrap();
        assert_eq!(journal.finished(), Some(0));
        journal.append(3, &row(&conditions[3], drifts[3])).unwrap();
        journal.append(0, &row(&conditions[0], drifts[0])).unwrap();
        assert_eq!(journal.missing(), Some(vec![1, 2]));
        // Not all there: refused, naming the first trial without a line.
        let err = journal.into_rows().unwrap_err().to_string();
        assert!(err.contains("trial 1 has no line"), "{err}");
    }
    // A writer killed in the middle of its third line.
    let path = dir.join(JOURNAL_FILE);
    let mut text = std::fs::read_to_string(&path).unwrap();
    text.push_str("{\"index\":1,\"row\":{\"distance_cm\":15.0,\"si");
    std::fs::write(&path, text).unwrap();

    let mut out = ResultDir::open(&dir, "test", "h", 4, true).unwrap();
    let journal = out.trial_journal(&listed, 4).unwrap();
    assert_eq!(journal.finished(), Some(2));
    assert_eq!(journal.missing(), Some(vec![1, 2]));
    journal.append(2, &row(&conditions[2], drifts[2])).unwrap();
    journal.append(1, &row(&conditions[1], drifts[1])).unwrap();
    let rows = journal.into_rows().unwrap();
    assert_eq!(rows.len(), 4);
    for (i, (c, d)) in conditions.iter().zip(drifts).enumerate() {
        let got = rows.get(i).unwrap();
        assert_eq!(got, row(c, d), "row {i}");
        assert_eq!(got.drift_cm.to_bits(), d.to_bits(), "row {i}");
    }
    assert!(rows.get(4).is_err());
    // The journal of the ordinary reading agrees.
    drop(rows);
    let (_, held) = out.journal(&conditions).unwrap();
    assert!(
        held.iter()
            .zip(&conditions)
            .all(|(r, c)| r.as_ref().is_some_and(|r| r.seed == c.seed))
    );
    // A journal opened without the index has none to read back.
    let (plain, _) = out.journal(&conditions).unwrap();
    assert_eq!(plain.finished(), None);
    assert!(plain.into_rows().is_err());
}

#[test]
fn a_table_written_row_by_row_is_the_table_of_the_rows_and_a_failure_keeps_the_old_file() {
    let dir = folder("table-each");
    let conditions: Vec<Condition> = (1..=3).map(condition).collect();
    let rows: Vec<TrialRow> = conditions
        .iter()
        .zip([0.3, -0.0, f64::NAN])
        .map(|(c, d)| row(c, d))
        .collect();
    let mut out = ResultDir::open(&dir, "test", "h", 3, false).unwrap();
    out.write_table("whole", &rows).unwrap();
    out.write_table_each(
        "each",
        rows.iter().cloned().map(Ok),
        rows.iter().cloned().map(Ok),
    )
    .unwrap();
    for ext in ["csv", "json"] {
        let whole = std::fs::read(dir.join(format!("whole.{ext}"))).unwrap();
        let each = std::fs::read(dir.join(format!("each.{ext}"))).unwrap();
        assert_eq!(whole, each, "{ext}");
    }
    // The JSON is serde_json's of the rows as one array.
    let json = std::fs::read_to_string(dir.join("each.json")).unwrap();
    assert_eq!(json, serde_json::to_string_pretty(&rows).unwrap() + "\n");
    // A row that cannot be made stops the file where it was: the old table stays whole.
    let fail = || {
        rows.iter().cloned().enumerate().map(|(i, r)| {
            if i == 2 {
                Err(ExperimentError::Cancelled)
            } else {
                Ok(r)
            }
        })
    };
    for csv in [true, false] {
        let err = if csv {
            out.write_table_each("each", fail(), rows.iter().cloned().map(Ok))
        } else {
            out.write_table_each("each", rows.iter().cloned().map(Ok), fail())
        };
        assert!(matches!(err, Err(ExperimentError::Cancelled)), "{err:?}");
        let ext = if csv { "csv" } else { "json" };
        let whole = std::fs::read(dir.join(format!("whole.{ext}"))).unwrap();
        assert_eq!(
            std::fs::read(dir.join(format!("each.{ext}"))).unwrap(),
            whole,
            "{ext}"
        );
    }
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}
