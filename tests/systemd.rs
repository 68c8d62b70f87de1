//! The systemd notify protocol, against a notify socket made by the test.

mod common;

use std::os::unix::net::UnixDatagram;
use std::time::{Duration, Instant};

use common::Daemon;

/// Every datagram received until `until` returns true for one, or `limit` passes.
fn receive_until(
    socket: &UnixDatagram,
    limit: Duration,
    mut until: impl FnMut(&str) -> bool,
) -> Vec<String> {
    let deadline = Instant::now() + limit;
    let mut seen = Vec::new();
    let mut buf = [0u8; 4096];
    while Instant::now() < deadline {
        if let Ok(n) = socket.recv(&mut buf) {
            let message = String::from_utf8_lossy(&buf[..n]).into_owned();
            let done = until(&message);
            seen.push(message);
            if done {
                break;
            }
        }
    }
    seen
}

#[tokio::test]
async fn notify_socket_gets_ready_status_watchdog_and_stopping() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("notify");
    let socket = UnixDatagram::bind(&path).unwrap();
    socket
        .set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let mut daemon = Daemon::spawn_under_watchdog(
        ["--simulate"],
        [
            ("NOTIFY_SOCKET", path.as_os_str()),
            ("WATCHDOG_USEC", "200000".as_ref()),
        ],
    );

    let seen = receive_until(&socket, Duration::from_secs(30), |m| m.contains("READY=1"));
    let ready = seen.last().expect("nothing on the notify socket");
    assert!(ready.contains("READY=1"), "{seen:?}");
    assert!(ready.contains("STATUS=avatars: 1;"), "{ready}");
    let _client = daemon.client().await;

    // A 200 ms watchdog is fed at half its interval: several pings within a second.
    let mut pings = 0;
    receive_until(&socket, Duration::from_secs(1), |m| {
        pings += usize::from(m.contains("WATCHDOG=1"));
        false
    });
    assert!(pings >= 5, "{pings} watchdog pings in 1 s");

    daemon.signal("TERM");
    let seen = receive_until(&socket, Duration::from_secs(5), |m| {
        m.contains("STOPPING=1")
    });
    assert!(
        seen.iter().any(|m| m.contains("STOPPING=1")),
        "no STOPPING=1 after SIGTERM: {seen:?}"
    );
    assert!(daemon.exited_within(Duration::from_secs(5)).await.success());
}

#[tokio::test]
async fn without_a_notify_socket_nothing_is_sent_and_it_runs() {
    let mut daemon = Daemon::spawn_with_env(["--simulate"], [("WATCHDOG_USEC", "200000")]);
    let _client = daemon.client().await;
    daemon.signal("TERM");
    assert!(daemon.exited_within(Duration::from_secs(5)).await.success());
}
