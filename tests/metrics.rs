//! The `/metrics` endpoint of a daemon with a UDP destination: the output counters move.

mod common;

use std::io::{Read as _, Write as _};
use std::net::{TcpStream, UdpSocket};
use std::path::Path;
use std::time::{Duration, Instant};

use common::Daemon;

fn scrape(address: &str) -> String {
    let mut stream = TcpStream::connect(address).unwrap();
    stream
        .write_all(b"GET /metrics HTTP/1.1\r\nHost: mocapd\r\nConnection: close\r\n\r\n")
        .unwrap();
    let mut response = String::new();
    stream.read_to_string(&mut response).unwrap();
    assert!(response.starts_with("HTTP/1.1 200"), "{response}");
    response
}

/// The value of the first sample line starting with `series`.
fn sample(text: &str, series: &str) -> Option<f64> {
    text.lines()
        .find(|l| l.starts_with(series))
        .and_then(|l| l.rsplit(' ').next())
        .and_then(|v| v.parse().ok())
}

#[tokio::test]
async fn udp_output_and_stream_counters_are_exported() {
    let receiver = UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let metrics = format!("127.0.0.1:{port}");
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("mocapd.toml");
    std::fs::write(
        &config,
        format!(
            "[metrics]\nlisten = \"{metrics}\"\n\n[udp]\n[[udp.destination]]\naddress = \"{}\"\navatar = 0\n\n\
             [[avatar]]\nid = 0\nrate_hz = 60\n\n[[source]]\nkind = \"simulated\"\navatar = 0\n",
            receiver.local_addr().unwrap()
        ),
    )
    .unwrap();
    let daemon = Daemon::spawn([Path::new("--config"), &config]);
    let _client = daemon.client().await;
    let destination = format!(
        "mocap_output_frames_sent_total{{output=\"udp\",avatar=\"0\",destination=\"{}\"}}",
        receiver.local_addr().unwrap()
    );
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let text = scrape(&metrics);
        if sample(&text, &destination).is_some_and(|n| n >= 10.0) {
            assert_eq!(sample(&text, "mocap_udp_active_leases"), Some(0.0));
            assert!(text.contains("mocap_frames_in_total{avatar=\"0\"}"));
            break;
        }
        assert!(Instant::now() < deadline, "{text}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}
