//! A trial that fails midway still leaves a finished, readable MCAP file.

use std::path::{Path, PathBuf};

use rhi_view::ViewError;
use rhi_view::log::{FreeEnergy, Joints, LogOptions, TrialLog, topics};

fn temp_path(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("rhi-sim-{}-{name}.mcap", std::process::id()))
}

/// (topic, log time ns, decoded JSON) of every message in file order.
fn read_all(bytes: &[u8], ignore_end_magic: bool) -> Vec<(String, u64, serde_json::Value)> {
    let stream = if ignore_end_magic {
        mcap::MessageStream::new_with_options(bytes, mcap::read::Options::IgnoreEndMagic.into())
    } else {
        mcap::MessageStream::new(bytes)
    };
    stream
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (
                m.channel.topic.clone(),
                m.log_time,
                serde_json::from_slice(&m.data).unwrap(),
            )
        })
        .collect()
}

/// A trial that logs two topics at 20 Hz and fails with an injected error at step 25.
fn failing_trial(path: &Path) -> Result<(), ViewError> {
    let mut log = TrialLog::create(path)?;
    for k in 0..100u32 {
        let t = f64::from(k) * 0.05;
        log.write(
            topics::JOINTS_TRUE,
            t,
            &Joints {
                angles_rad: vec![t, -t, 2.0 * t],
            },
        )?;
        if k == 25 {
            // The injected failure: the world returns an error between two topics.
            return Err(ViewError::Config {
                key: "world.injected".into(),
                value: format!("step {k}"),
                reason: "injected failure".into(),
            });
        }
        log.write(topics::ESTIMATOR_FREE_ENERGY, t, &FreeEnergy { f: -t })?;
    }
    log.finish()?;
    Ok(())
}

#[test]
fn a_trial_aborted_by_an_error_leaves_a_finished_file_with_every_message_before_it() {
    let path = temp_path("abort-error");
    let err = failing_trial(&path).unwrap_err();
    assert!(matches!(err, ViewError::Config { .. }), "{err}");

    let bytes = std::fs::read(&path).unwrap();
    // Finished: it ends with the magic and has a summary with statistics.
    assert_eq!(&bytes[bytes.len() - 8..], b"\x89MCAP0\r\n");
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary written on drop");
    let stats = summary.stats.unwrap();
    // Steps 0..=25 wrote /joints/true, steps 0..=24 /estimator/free_energy.
    assert_eq!(stats.message_count, 26 + 25);
    assert_eq!(stats.message_end_time, 1_250_000_000);

    let messages = read_all(&bytes, false);
    assert_eq!(messages.len(), 51);
    for (i, (topic, log_time, value)) in messages.iter().enumerate() {
        let k = i / 2;
        let t = k as f64 * 0.05;
        assert_eq!(*log_time, k as u64 * 50_000_000);
        if i % 2 == 0 {
            assert_eq!(topic, "/joints/true");
            let j: Joints = serde_json::from_value(value.clone()).unwrap();
            assert!((j.angles_rad[2] - 2.0 * t).abs() < 1e-15);
        } else {
            assert_eq!(topic, "/estimator/free_energy");
            assert!((value["f"].as_f64().unwrap() + t).abs() < 1e-15);
        }
    }
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn a_trial_that_panics_leaves_a_finished_file() {
    let path = temp_path("abort-panic");
    let p = path.clone();
    let outcome = std::panic::catch_unwind(move || {
        let mut log = TrialLog::create(&p).unwrap();
        for k in 0..10u32 {
            let t = f64::from(k) * 0.05;
            log.write(topics::ESTIMATOR_FREE_ENERGY, t, &FreeEnergy { f: t })
                .unwrap();
        }
        panic!("injected panic mid-trial");
    });
    assert!(outcome.is_err());
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary written while unwinding");
    assert_eq!(summary.stats.unwrap().message_count, 10);
    assert_eq!(read_all(&bytes, false).len(), 10);
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn a_process_killed_without_unwinding_keeps_everything_up_to_the_last_flush() {
    // `mem::forget` skips every destructor, like a killed process: nothing after the last
    // periodic flush reaches the file, and the file has no summary or end magic. The log
    // was never renamed into place: what there is lies in its temporary.
    let path = temp_path("abort-forget");
    let mut log = TrialLog::create_with(
        &path,
        LogOptions {
            flush_interval_s: 1.0,
            ..Default::default()
        },
    )
    .unwrap();
    for k in 0..50u32 {
        // 0 … 2.45 s: flushes after the messages at 1.0 s and 2.0 s.
        let t = f64::from(k) * 0.05;
        log.write(topics::ESTIMATOR_FREE_ENERGY, t, &FreeEnergy { f: t })
            .unwrap();
    }
    let temporary = log.temporary_path().to_path_buf();
    std::mem::forget(log);
    assert!(
        !path.exists(),
        "the final path is never a half-written file"
    );
    let bytes = std::fs::read(&temporary).unwrap();
    assert_ne!(&bytes[bytes.len() - 8..], b"\x89MCAP0\r\n", "not finished");
    let messages = read_all(&bytes, true);
    // Steps 0..=40 (t ≤ 2.0 s) were flushed.
    assert_eq!(messages.len(), 41);
    assert_eq!(messages.last().unwrap().1, 2_000_000_000);
    std::fs::remove_file(&temporary).unwrap();
    // A killed process also leaves its lock file, `.NAME.lock` beside the log (the system
    // released the lock itself, so the next writer takes it): the test removes it, or every
    // run would leave one in the temporary directory.
    let name = path.file_name().unwrap().to_string_lossy();
    let lock = path.with_file_name(format!(".{name}.lock"));
    assert!(lock.exists(), "{}", lock.display());
    std::fs::remove_file(&lock).unwrap();
}
