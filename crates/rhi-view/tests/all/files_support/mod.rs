//! What the file tests share: a fresh folder per test and its listing.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};

/// A fresh, empty folder for one test (`prefix` names the test file, `name` the test).
pub fn folder(prefix: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rhi-{prefix}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Every file name in `dir`, sorted.
pub fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// This test binary run again as its test `test` (a child process), with `env_key` set to
/// `path`, and the first stdout line of the child's own output that starts with one of
/// `markers` (from the marker on: libtest prints "test NAME ... " before it on its line).
/// The child's stdout keeps being drained, so that it never writes to a closed pipe.
pub fn spawn_self(
    test: &str,
    env_key: &str,
    path: &Path,
    markers: &'static [&'static str],
) -> (std::process::Child, String) {
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};
    // `test` is the function's path from the crate root (`module_path!()`'s form); libtest
    // names a test without the crate's own name.
    let name = test.split_once("::").map_or(test, |(_, rest)| rest);
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args(["--exact", name, "--nocapture"])
        .args(["--test-threads", "1"])
        .env(env_key, path)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if let Some(at) = markers.iter().filter_map(|m| line.find(m)).min() {
                let _ = tx.send(line[at..].to_owned());
            }
        }
    });
    let line = rx
        .recv_timeout(std::time::Duration::from_secs(60))
        .expect("the child process reports within 60 s");
    (child, line)
}
