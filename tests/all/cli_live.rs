//! `rhi trial --live` from the outside: the address is printed also when the output is
//! piped (it went through a progress bar, which prints nothing without a terminal);
//! `--wait-for-client` replays nothing until a WebSocket client has connected, and Ctrl-C
//! while it waits exits 130 without a log; `--hold` keeps serving after the trial, its
//! log complete, until Ctrl-C, which then exits 0.
//!
//! Trials here are 3 s (1 s settling) at 20 × real time, without images.
#![cfg(unix)]

use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

use tungstenite::client::IntoClientRequest;

/// Long enough for a debug build to learn g_v and simulate a short world.
const STARTUP: Duration = Duration::from_secs(60);

fn folder(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("cli_live-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("short.toml"),
        "[trial]\nduration_s = 3.0\nsettle_s = 1.0\n",
    )
    .unwrap();
    dir
}

/// `rhi trial --live` on the short trial of `dir`, a free port, 20 × real time, with
/// `extra` flags; stdout and stderr piped.
fn spawn(dir: &Path, extra: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_rhi"))
        .args(["trial", "--config"])
        .arg(dir.join("short.toml"))
        .args([
            "--live",
            "--port",
            "0",
            "--speed",
            "20",
            "--image-rate-hz",
            "0",
        ])
        .args(extra)
        .arg("--out")
        .arg(dir.join("out"))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The lines of a child's stream, as they come.
fn lines(stream: impl std::io::Read + Send + 'static) -> Receiver<String> {
    let (send, receive) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stream).lines().map_while(Result::ok) {
            if send.send(line).is_err() {
                break;
            }
        }
    });
    receive
}

/// Reads `lines` until one contains `needle` (returned), panicking after `timeout`.
fn line_with(
    lines: &Receiver<String>,
    needle: &str,
    timeout: Duration,
    seen: &mut Vec<String>,
) -> String {
    let end = Instant::now() + timeout;
    loop {
        let left = end.saturating_duration_since(Instant::now());
        match lines.recv_timeout(left) {
            Ok(line) => {
                seen.push(line.clone());
                if line.contains(needle) {
                    return line;
                }
            }
            Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => {
                panic!("no line with {needle:?} within {timeout:?}; saw: {seen:#?}")
            }
        }
    }
}

/// The port of the line `... ws://127.0.0.1:PORT ...`.
fn port_of(line: &str) -> u16 {
    let rest = line
        .split("ws://127.0.0.1:")
        .nth(1)
        .unwrap_or_else(|| panic!("no address in {line:?}"));
    let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
    let port: u16 = digits.parse().unwrap();
    assert_ne!(port, 0, "{line}");
    port
}

/// The child's exit status, or a panic (and the child killed) after `timeout`.
fn exit_within(child: &mut Child, timeout: Duration) -> ExitStatus {
    let end = Instant::now() + timeout;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if Instant::now() > end {
            let _ = child.kill();
            panic!("still running after {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn interrupt(child: &Child) {
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: sends SIGINT to the child this test spawned (and has not yet waited for).
    #[allow(unsafe_code)]
    let done = unsafe { libc::kill(pid, libc::SIGINT) };
    assert_eq!(done, 0);
}

/// Waits until the live server accepts TCP connections on `port` (it binds after the
/// world is simulated).
fn wait_until_listening(port: u16) {
    let end = Instant::now() + STARTUP;
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(Instant::now() < end, "nothing listens on {port}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A Foxglove WebSocket client (subprotocol `foxglove.sdk.v1`, the SDK's) on `port`,
/// reading in a thread: the topics advertised to it, sent when it ends.
fn foxglove_client(port: u16) -> Receiver<Vec<String>> {
    let mut request = format!("ws://127.0.0.1:{port}")
        .into_client_request()
        .unwrap();
    request.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        tungstenite::http::HeaderValue::from_static("foxglove.sdk.v1"),
    );
    let stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(30)))
        .unwrap();
    let (mut socket, response) = tungstenite::client(request, stream).unwrap();
    assert_eq!(
        response
            .headers()
            .get("Sec-WebSocket-Protocol")
            .and_then(|v| v.to_str().ok()),
        Some("foxglove.sdk.v1")
    );
    let (send, receive) = channel();
    std::thread::spawn(move || {
        let mut topics = Vec::new();
        while let Ok(message) = socket.read() {
            if let tungstenite::Message::Text(text) = message {
                let value: serde_json::Value = serde_json::from_str(text.as_str()).unwrap();
                if value["op"] == "advertise" {
                    for channel in value["channels"].as_array().unwrap() {
                        topics.push(channel["topic"].as_str().unwrap().to_owned());
                    }
                }
            }
        }
        let _ = send.send(topics);
    });
    receive
}

/// Files in `dir` (names).
fn files(dir: &Path) -> Vec<String> {
    match std::fs::read_dir(dir) {
        Ok(entries) => entries
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect(),
        Err(_) => Vec::new(),
    }
}

#[test]
fn the_address_is_printed_when_the_output_is_piped() {
    let dir = folder("piped");
    let mut child = spawn(&dir, &[]);
    let err = lines(child.stderr.take().unwrap());
    let out = lines(child.stdout.take().unwrap());
    let mut seen = Vec::new();
    let line = line_with(&err, "ws://127.0.0.1:", STARTUP, &mut seen);
    port_of(&line);
    assert!(exit_within(&mut child, STARTUP).success(), "{seen:#?}");
    let stdout: Vec<String> = out.iter().collect();
    assert!(stdout.iter().any(|l| l.starts_with("log: ")), "{stdout:#?}");
    assert!(dir.join("out/trial.mcap").exists());
}

#[test]
fn wait_for_client_replays_nothing_until_a_client_connects() {
    let dir = folder("wait");
    let mut child = spawn(&dir, &["--wait-for-client"]);
    let err = lines(child.stderr.take().unwrap());
    let _out = lines(child.stdout.take().unwrap());
    let mut seen = Vec::new();
    let line = line_with(&err, "ws://127.0.0.1:", STARTUP, &mut seen);
    assert!(line.contains("first client"), "{line}");
    let port = port_of(&line);
    wait_until_listening(port);
    // The whole trial takes 0.15 s at 20 × real time: ten times that, and nothing ran.
    std::thread::sleep(Duration::from_millis(1500));
    assert!(
        child.try_wait().unwrap().is_none(),
        "ended without a client"
    );
    // Only the lock of the log's path, no log nor its temporary.
    assert_eq!(
        files(&dir.join("out")),
        vec![".trial.mcap.lock".to_owned()],
        "written before a client connected"
    );
    let topics = foxglove_client(port);
    let status = exit_within(&mut child, STARTUP);
    assert!(status.success(), "{status:?}");
    // The client was served the trial: every channel is advertised as it is first written.
    let topics = topics.recv_timeout(Duration::from_secs(30)).unwrap();
    for topic in ["/joints/true", "/estimator/belief", "/trial/drift"] {
        assert!(
            topics.iter().any(|t| t == topic),
            "{topic} not in {topics:?}"
        );
    }
    let log = rhi::view::log::read(dir.join("out/trial.mcap")).unwrap();
    assert!(matches!(log.end, rhi::view::log::LogEnd::Complete));
    assert!(!log.messages.is_empty());
}

#[test]
fn ctrl_c_while_waiting_for_a_client_exits_130_and_writes_no_log() {
    let dir = folder("wait-interrupted");
    let mut child = spawn(&dir, &["--wait-for-client"]);
    let err = lines(child.stderr.take().unwrap());
    let _out = lines(child.stdout.take().unwrap());
    let mut seen = Vec::new();
    let port = port_of(&line_with(&err, "ws://127.0.0.1:", STARTUP, &mut seen));
    // Listening: the world is simulated and the trial waits for its client.
    wait_until_listening(port);
    interrupt(&child);
    let status = exit_within(&mut child, Duration::from_secs(20));
    assert_eq!(status.code(), Some(130));
    let message = line_with(&err, "rhi: error:", Duration::from_secs(5), &mut seen);
    assert!(
        message.contains("waiting for a live client") && message.contains("no log was written"),
        "{message}"
    );
    assert!(
        files(&dir.join("out")).is_empty(),
        "left behind: {:?}",
        files(&dir.join("out"))
    );
}

#[test]
fn hold_keeps_serving_the_complete_log_until_ctrl_c_then_exits_0() {
    let dir = folder("hold");
    let mut child = spawn(&dir, &["--hold"]);
    let err = lines(child.stderr.take().unwrap());
    let _out = lines(child.stdout.take().unwrap());
    let mut seen = Vec::new();
    let port = port_of(&line_with(&err, "ws://127.0.0.1:", STARTUP, &mut seen));
    let holding = line_with(&err, "holding the live view", STARTUP, &mut seen);
    assert!(holding.contains("is complete"), "{holding}");
    // The trial is over (0.15 s); the process is still there, and its log is finished.
    std::thread::sleep(Duration::from_millis(500));
    assert!(
        child.try_wait().unwrap().is_none(),
        "ended instead of holding"
    );
    let log = rhi::view::log::read(dir.join("out/trial.mcap")).unwrap();
    assert!(matches!(log.end, rhi::view::log::LogEnd::Complete));
    assert_eq!(files(&dir.join("out")), vec!["trial.mcap".to_owned()]);
    // Still serving: a client connecting now is advertised the log's channels.
    let topics = foxglove_client(port);
    std::thread::sleep(Duration::from_millis(300));
    interrupt(&child);
    let status = exit_within(&mut child, Duration::from_secs(20));
    assert_eq!(status.code(), Some(0), "{seen:#?}");
    line_with(&err, "live view stopped", Duration::from_secs(5), &mut seen);
    let topics = topics.recv_timeout(Duration::from_secs(30)).unwrap();
    assert!(
        topics.iter().any(|t| t == "/joints/true"),
        "not advertised: {topics:?}"
    );
}
