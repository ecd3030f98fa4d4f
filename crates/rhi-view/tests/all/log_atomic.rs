//! A trial log appears at its path only when finished, and one path has one writer.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use rhi_view::ViewError;
use rhi_view::files::{PathLock, temporaries};
use rhi_view::log::{self, FreeEnergy, Joints, LogEnd, LogOptions, TrialLog, topics};

/// Set in a child process of this test binary: the log path the child writes until killed.
const CHILD_LOG_ENV: &str = "RHI_TEST_LOG_CHILD";

const END_MAGIC: &[u8] = b"\x89MCAP0\r\n";

use crate::files_support;

fn folder(name: &str) -> PathBuf {
    files_support::folder("log-atomic", name)
}

use files_support::names;

/// Step k of the deterministic test trial: /joints/true then /estimator/free_energy.
fn write_step(log: &mut TrialLog, k: u32) {
    let t = f64::from(k) * 0.05;
    let angles_rad = vec![t, -t, f64::from(k)];
    log.write(topics::JOINTS_TRUE, t, &Joints { angles_rad })
        .unwrap();
    log.write(
        topics::ESTIMATOR_FREE_ENERGY,
        t,
        &FreeEnergy { f: -f64::from(k) },
    )
    .unwrap();
}

/// Checks that `messages` are exactly the first messages [`write_step`] writes from k = 0.
fn assert_steps_prefix(messages: &[log::LoggedMessage]) {
    for (i, m) in messages.iter().enumerate() {
        let k = (i / 2) as u32;
        assert_eq!(m.log_time_ns, u64::from(k) * 50_000_000, "message {i}");
        // The Foxglove SDK's writer numbers each channel's messages from 1.
        assert_eq!(m.sequence, k + 1, "message {i}");
        if i % 2 == 0 {
            assert_eq!(m.topic, "/joints/true");
            assert_eq!(m.data["angles_rad"][2], f64::from(k), "message {i}");
        } else {
            assert_eq!(m.topic, "/estimator/free_energy");
            assert_eq!(m.data["f"], -f64::from(k), "message {i}");
        }
    }
}

#[test]
fn the_log_is_written_beside_its_path_and_renamed_into_place_on_finish() {
    let dir = folder("finish");
    let path = dir.join("trial.mcap");
    std::fs::write(&path, b"an older log").unwrap();
    let mut log = TrialLog::create(&path).unwrap();
    let temporary = log.temporary_path().to_path_buf();
    let pattern = format!(".trial.mcap.tmp-{}-", std::process::id());
    assert!(
        temporary
            .file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with(&pattern),
        "{temporary:?}"
    );
    for k in 0..200 {
        write_step(&mut log, k);
    }
    log.flush().unwrap();
    // While it writes: the old file is intact, the temporary grows, the path is locked.
    assert_eq!(std::fs::read(&path).unwrap(), b"an older log");
    assert!(std::fs::metadata(&temporary).unwrap().len() > 1000);
    assert_eq!(
        names(&dir),
        [
            ".trial.mcap.lock".to_owned(),
            temporary
                .file_name()
                .unwrap()
                .to_string_lossy()
                .into_owned(),
            "trial.mcap".to_owned()
        ]
    );
    assert_eq!(log.finish().unwrap(), path);
    assert_eq!(
        names(&dir),
        ["trial.mcap"],
        "no temporary, no lock file left"
    );
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[bytes.len() - 8..], END_MAGIC);
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.stats.unwrap().message_count, 400);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_second_log_on_the_same_path_fails_with_the_lock_error() {
    let dir = folder("twice");
    let path = dir.join("trial.mcap");
    let mut first = TrialLog::create(&path).unwrap();
    write_step(&mut first, 0);
    match TrialLog::create(&path) {
        Err(e @ ViewError::Locked { .. }) => {
            assert!(e.to_string().contains(&path.display().to_string()), "{e}");
            assert!(
                e.to_string().contains("another rhi process or thread"),
                "{e}"
            );
        }
        other => panic!("expected ViewError::Locked, got {other:?}"),
    }
    // From another thread too.
    let p = path.clone();
    let from_thread = std::thread::spawn(move || TrialLog::create(&p).map(|_| ()))
        .join()
        .unwrap();
    assert!(
        matches!(from_thread, Err(ViewError::Locked { .. })),
        "{from_thread:?}"
    );
    // The refused attempts left the first log alone.
    write_step(&mut first, 1);
    first.finish().unwrap();
    let contents = log::read(&path).unwrap();
    assert_eq!(contents.end, LogEnd::Complete);
    assert_eq!(contents.messages.len(), 4);
    assert_steps_prefix(&contents.messages);
    // Finished, the path is free again.
    TrialLog::create(&path).unwrap().finish().unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Not a test of its own: in a child process (with [`CHILD_LOG_ENV`] set) it writes a
/// log step after step, flushing every 0.1 s of trial time, until it is killed (or 120 s
/// have passed).
#[test]
fn child_process_writing_a_log() {
    let Ok(path) = std::env::var(CHILD_LOG_ENV) else {
        return;
    };
    let mut log = TrialLog::create_with(
        &path,
        LogOptions {
            flush_interval_s: 0.1,
            chunk_size_bytes: 4096,
            ..Default::default()
        },
    )
    .unwrap();
    println!("WRITING {}", log.temporary_path().display());
    let start = Instant::now();
    let mut k = 0;
    while start.elapsed() < Duration::from_secs(120) {
        write_step(&mut log, k);
        k += 1;
        if k % 20 == 0 {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

#[test]
fn a_writer_killed_with_sigkill_leaves_a_recoverable_temporary_and_no_final_file() {
    let dir = folder("sigkill");
    let path = dir.join("trial.mcap");
    let (mut child, line) = files_support::spawn_self(
        concat!(module_path!(), "::child_process_writing_a_log"),
        CHILD_LOG_ENV,
        &path,
        &["WRITING "],
    );
    let temporary = PathBuf::from(&line["WRITING ".len()..]);
    // Wait until the temporary holds many flushed chunks.
    let deadline = Instant::now() + Duration::from_secs(60);
    while std::fs::metadata(&temporary).map_or(0, |m| m.len()) < 200_000 {
        assert!(Instant::now() < deadline, "the child wrote too little");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL on Unix: no destructor, no finish.
    child.wait().unwrap();

    assert!(!path.exists(), "no half-written final file");
    assert_eq!(
        temporaries(&path).unwrap(),
        std::slice::from_ref(&temporary)
    );
    match log::read(&path) {
        Err(e @ ViewError::Unfinished { .. }) => {
            let ViewError::Unfinished {
                temporary: named, ..
            } = &e
            else {
                unreachable!()
            };
            assert_eq!(named, &temporary);
            assert!(
                e.to_string().contains(&temporary.display().to_string()),
                "{e}"
            );
        }
        other => panic!("expected ViewError::Unfinished, got {other:?}"),
    }
    let bytes = std::fs::read(&temporary).unwrap();
    assert_ne!(&bytes[bytes.len() - 8..], END_MAGIC);
    let contents = log::read(&temporary).unwrap();
    let LogEnd::Truncated {
        readable_bytes,
        unreadable_bytes,
    } = contents.end
    else {
        panic!("a killed log is truncated: {:?}", contents.end);
    };
    assert_eq!(readable_bytes + unreadable_bytes, bytes.len() as u64);
    // ≥ 200 kB of flushed chunks of ~ 100 bytes a message.
    assert!(
        contents.messages.len() > 1000,
        "{}",
        contents.messages.len()
    );
    assert_steps_prefix(&contents.messages);
    // The mcap crate's own streaming reader, lenient about the missing end, agrees.
    let peer: Vec<(String, u64)> = mcap::MessageStream::new_with_options(
        &bytes[..readable_bytes as usize],
        mcap::read::Options::IgnoreEndMagic.into(),
    )
    .unwrap()
    .map(|m| {
        let m = m.unwrap();
        (m.channel.topic.clone(), m.log_time)
    })
    .collect();
    let ours: Vec<(String, u64)> = contents
        .messages
        .iter()
        .map(|m| (m.topic.clone(), m.log_time_ns))
        .collect();
    assert_eq!(ours, peer);
    // The OS released the killed writer's lock: the path can be written again.
    drop(PathLock::acquire(&path).unwrap());
    TrialLog::create(&path).unwrap().finish().unwrap();
    assert!(log::read(&path).unwrap().is_complete());
    std::fs::remove_dir_all(&dir).unwrap();
}
