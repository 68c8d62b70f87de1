//! Log lines: JSON objects for journald with `--log-format json`, levels from `RUST_LOG`.

use std::io::{BufRead as _, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The lines mocapd writes to standard error with these settings: the first `n`, or what came
/// within `wait`.
fn first_lines(format: &str, rust_log: &str, n: usize, wait: Duration) -> Vec<String> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_mocapd"))
        .args([
            "--simulate",
            "--listen",
            "127.0.0.1:0",
            "--log-format",
            format,
        ])
        .env("RUST_LOG", rust_log)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let deadline = Instant::now() + wait;
    let mut lines = Vec::new();
    while lines.len() < n {
        let left = deadline.saturating_duration_since(Instant::now());
        match rx.recv_timeout(left) {
            Ok(line) => lines.push(line),
            Err(_) => break,
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    lines
}

#[test]
fn json_lines_are_objects_with_level_target_and_message() {
    let lines = first_lines("json", "info", 2, Duration::from_secs(20));
    assert_eq!(lines.len(), 2, "{lines:?}");
    for line in &lines {
        let value: serde_json::Value = serde_json::from_str(line).expect(line);
        assert!(value["level"].is_string(), "{line}");
        assert!(value["target"].is_string(), "{line}");
        assert!(value["fields"]["message"].is_string(), "{line}");
    }
}

#[test]
fn rust_log_sets_the_level() {
    let lines = first_lines("json", "mocapd=info,warn", 1, Duration::from_secs(20));
    assert!(
        lines.iter().any(|l| l.contains("\"target\":\"mocapd::")),
        "no mocapd line at RUST_LOG=mocapd=info: {lines:?}"
    );
    let lines = first_lines("human", "warn", 1, Duration::from_secs(2));
    assert!(
        lines.iter().all(|l| !l.contains("INFO")),
        "an info line at RUST_LOG=warn: {lines:?}"
    );
}
