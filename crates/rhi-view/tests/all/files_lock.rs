//! A path lock excludes a second writer, in another thread or another process, and dies
//! with its process.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Child;
use std::sync::mpsc;
use std::time::Duration;

use rhi_view::ViewError;
use rhi_view::files::PathLock;

use crate::files_support;

/// Set in a child process of this test binary: the path the child locks.
const CHILD_LOCK_ENV: &str = "RHI_TEST_LOCK_CHILD";

fn folder(name: &str) -> PathBuf {
    files_support::folder("lock", name)
}

fn assert_locked(result: Result<PathLock, ViewError>, path: &Path) {
    match result {
        Err(e @ ViewError::Locked { .. }) => {
            let ViewError::Locked { path: named, lock } = &e else {
                unreachable!()
            };
            assert_eq!(named, path);
            assert!(lock.exists(), "{lock:?}");
            let message = e.to_string();
            assert!(message.contains(&path.display().to_string()), "{message}");
            assert!(
                message.contains("another rhi process or thread is writing it"),
                "{message}"
            );
        }
        other => panic!("expected ViewError::Locked, got {other:?}"),
    }
}

#[test]
fn a_second_lock_of_a_file_fails_until_the_first_is_dropped() {
    let dir = folder("twice");
    let path = dir.join("trial.mcap");
    let first = PathLock::acquire(&path).unwrap();
    assert_eq!(first.lock_path(), dir.join(".trial.mcap.lock"));
    assert_locked(PathLock::acquire(&path), &path);
    // Another file of the same folder is not locked.
    let other = PathLock::acquire(dir.join("other.mcap")).unwrap();
    drop(first);
    assert!(!dir.join(".trial.mcap.lock").exists(), "removed on drop");
    let again = PathLock::acquire(&path).unwrap();
    drop((again, other));
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_folder_lock_lives_inside_the_folder() {
    let dir = folder("folder");
    let lock = PathLock::acquire(&dir).unwrap();
    assert_eq!(lock.lock_path(), dir.join(".rhi.lock"));
    assert_locked(PathLock::acquire(&dir), &dir);
    drop(lock);
    PathLock::acquire(&dir).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn another_thread_cannot_take_a_held_lock() {
    let dir = folder("threads");
    let path = dir.join("sweep.csv");
    let (locked_tx, locked_rx) = mpsc::channel();
    let (release_tx, release_rx) = mpsc::channel::<()>();
    let holder = {
        let path = path.clone();
        std::thread::spawn(move || {
            let lock = PathLock::acquire(&path).unwrap();
            locked_tx.send(()).unwrap();
            release_rx.recv().unwrap();
            drop(lock);
        })
    };
    locked_rx.recv_timeout(Duration::from_secs(30)).unwrap();
    let contender = {
        let path = path.clone();
        std::thread::spawn(move || PathLock::acquire(&path).map(|_| ()))
    };
    match contender.join().unwrap() {
        Err(ViewError::Locked { path: named, .. }) => assert_eq!(named, path),
        other => panic!("{other:?}"),
    }
    release_tx.send(()).unwrap();
    holder.join().unwrap();
    let path2 = path.clone();
    std::thread::spawn(move || PathLock::acquire(&path2).map(|_| ()))
        .join()
        .unwrap()
        .unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Not a test of its own: in a child process (with [`CHILD_LOCK_ENV`] set) it takes the
/// lock, says so on stdout and holds it until its stdin closes or it is killed.
#[test]
fn child_process_holding_a_lock() {
    let Ok(path) = std::env::var(CHILD_LOCK_ENV) else {
        return;
    };
    match PathLock::acquire(&path) {
        Ok(lock) => {
            println!("LOCKED");
            std::io::stdout().flush().unwrap();
            let mut line = String::new();
            let _ = std::io::stdin().read_line(&mut line);
            drop(lock);
        }
        Err(e @ ViewError::Locked { .. }) => println!("REFUSED {e}"),
        Err(e) => println!("ERROR {e}"),
    }
}

/// This test binary run as [`child_process_holding_a_lock`] on `path`, and its first
/// stdout line that says what happened.
fn spawn_child(path: &Path) -> (Child, String) {
    files_support::spawn_self(
        concat!(module_path!(), "::child_process_holding_a_lock"),
        CHILD_LOCK_ENV,
        path,
        &["LOCKED", "REFUSED", "ERROR"],
    )
}

#[test]
fn another_process_cannot_take_a_held_lock_and_a_killed_holder_leaves_no_stale_lock() {
    let dir = folder("processes");
    let path = dir.join("trial.mcap");

    // This process holds the lock: the child is refused, naming the path.
    let lock = PathLock::acquire(&path).unwrap();
    let (mut child, line) = spawn_child(&path);
    child.wait().unwrap();
    assert!(line.starts_with("REFUSED"), "{line}");
    assert!(line.contains("another rhi process or thread"), "{line}");
    assert!(line.contains(&path.display().to_string()), "{line}");
    drop(lock);

    // The child holds it: this process is refused.
    let (mut child, line) = spawn_child(&path);
    assert_eq!(line, "LOCKED");
    assert_locked(PathLock::acquire(&path), &path);
    // SIGKILL: no destructor runs, the lock file stays, but the OS releases the lock.
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        dir.join(".trial.mcap.lock").exists(),
        "left by the killed child"
    );
    let lock = PathLock::acquire(&path).unwrap();
    drop(lock);

    // A holder that ends normally releases it too.
    let (mut child, line) = spawn_child(&path);
    assert_eq!(line, "LOCKED");
    drop(child.stdin.take());
    assert!(child.wait().unwrap().success());
    PathLock::acquire(&path).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}
