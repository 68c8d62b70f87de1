//! Configured destinations: every frame (or every n-th) arrives on loopback with its id and
//! capture time, a receiver that never reads does not hold the store's writer up, and the
//! counters add up.

mod common;

use std::sync::Arc;
use std::time::Duration;

use common::{drain, receiver, shutdown};
use mocap_core::AvatarId;
use mocap_udp::{DestinationConfig, Field, Packet, UdpConfig, UdpError, UdpStream, decode};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn destinations_get_their_frames_decimated_and_split() {
    let (store, mut writer) = common::store();
    let (full_rx, full) = receiver().await;
    let (thin_rx, thin) = receiver().await;
    let mut decimated = DestinationConfig::unicast(thin, AvatarId(0));
    decimated.decimation = 3;
    decimated.fields = vec![Field::Orientation];
    let config = UdpConfig {
        destination: vec![DestinationConfig::unicast(full, AvatarId(0)), decimated],
        ..UdpConfig::default()
    };
    let (stop, rx) = shutdown();
    let stream = UdpStream::start(Arc::clone(&store), &config, &rx).unwrap();
    assert_eq!(stream.control_addr(), None);
    // Read while feeding, so no receive buffer overflows on a slow machine.
    let full_reader =
        tokio::spawn(async move { drain(&full_rx, Duration::from_secs(3), 60).await });
    let thin_reader =
        tokio::spawn(async move { drain(&thin_rx, Duration::from_secs(3), 10).await });
    common::feed(&mut writer, 0..30, 240.0).await;

    let got = full_reader.await.unwrap();
    assert_eq!(got.len(), 60, "two chunks a frame with all fields");
    for (sequence, d) in (0u32..).zip(&got) {
        assert!(d.len() <= 1400);
        let Ok(Packet::Frame(c)) = decode(d) else {
            panic!("not a frame chunk")
        };
        assert_eq!(c.sequence, sequence, "sequence counts datagrams");
        assert_eq!(u64::from(sequence / 2), c.frame_id.0);
        assert_eq!(
            c.capture_time.0,
            common::T0_US + c.frame_id.0 * common::PERIOD_US
        );
    }
    let got = thin_reader.await.unwrap();
    let ids: Vec<u64> = got
        .iter()
        .map(|d| match decode(d) {
            Ok(Packet::Frame(c)) => c.frame_id.0,
            other => panic!("{other:?}"),
        })
        .collect();
    assert_eq!(ids, (0..30).step_by(3).collect::<Vec<_>>());

    // A sender counts a datagram after its send returns, which may be after it was received.
    let deadline = tokio::time::Instant::now() + Duration::from_secs(2);
    let mut stats = stream.stats();
    while (stats.destinations[0].sent.datagrams_sent < 60
        || stats.destinations[1].sent.frames_sent < 10)
        && tokio::time::Instant::now() < deadline
    {
        tokio::time::sleep(Duration::from_millis(10)).await;
        stats = stream.stats();
    }
    assert_eq!(stats.destinations[0].sent.frames_sent, 30);
    assert_eq!(stats.destinations[0].sent.datagrams_sent, 60);
    assert_eq!(stats.destinations[1].sent.frames_sent, 10);
    assert_eq!(stats.destinations[1].sent.bytes_sent, 10 * (36 + 59 * 16));
    assert_eq!(stats.destinations[0].sent.send_errors, 0);
    stop.send(true).unwrap();
    stream.join().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_receiver_that_never_reads_never_holds_the_writer() {
    let (store, mut writer) = common::store();
    // Bound but never read: its buffer fills and the kernel drops the rest.
    let (_stalled, addr) = receiver().await;
    let config = UdpConfig {
        destination: vec![DestinationConfig::unicast(addr, AvatarId(0))],
        ..UdpConfig::default()
    };
    let (stop, rx) = shutdown();
    let stream = UdpStream::start(Arc::clone(&store), &config, &rx).unwrap();
    let suit = common::suit();
    let frames: Vec<_> = (0..5_000).map(|id| common::frame(&suit, id)).collect();
    let start = tokio::time::Instant::now();
    for frame in frames {
        writer.push(frame).unwrap();
    }
    // 5000 pushes are pointer stores, a broadcast and two non-blocking sends each (the sender
    // runs on the writer's thread): far below two seconds even in debug builds.
    assert!(
        start.elapsed() < Duration::from_secs(2),
        "{:?}",
        start.elapsed()
    );
    // Every frame was either sent or skipped as lagged: nothing queues without bound.
    let deadline = tokio::time::Instant::now() + Duration::from_secs(10);
    loop {
        let s = stream.stats().destinations[0].sent;
        if s.frames_sent + s.lagged_frames == 5_000 {
            assert!(s.datagrams_sent + s.dropped + s.send_errors == 2 * s.frames_sent);
            break;
        }
        assert!(tokio::time::Instant::now() < deadline, "{s:?}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    stop.send(true).unwrap();
    stream.join().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_refused_start_leaves_nothing_sending() {
    let (store, _writer) = common::store();
    let (_rx_socket, addr) = receiver().await;
    // The control port is taken, so the start fails after the destinations were checked.
    let taken = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let config = UdpConfig {
        listen: Some(taken.local_addr().unwrap()),
        destination: vec![DestinationConfig::unicast(addr, AvatarId(0))],
        ..UdpConfig::default()
    };
    let (_stop, rx) = shutdown();
    let refused = UdpStream::start(Arc::clone(&store), &config, &rx);
    assert!(matches!(refused, Err(UdpError::Io { .. })), "{refused:?}");
    assert_eq!(store.avatar(AvatarId(0)).unwrap().tap_count(), 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_ends_every_task() {
    let (store, _writer) = common::store();
    let (_rx_socket, addr) = receiver().await;
    let config = UdpConfig {
        listen: Some("127.0.0.1:0".parse().unwrap()),
        destination: vec![DestinationConfig::unicast(addr, AvatarId(0))],
        ..UdpConfig::default()
    };
    let (stop, rx) = shutdown();
    let stream = UdpStream::start(Arc::clone(&store), &config, &rx).unwrap();
    let frames = store.avatar(AvatarId(0)).unwrap();
    assert_eq!(
        frames.tap_count(),
        1,
        "the destination sends from the writer"
    );
    stop.send(true).unwrap();
    tokio::time::timeout(Duration::from_secs(5), stream.join())
        .await
        .expect("tasks end on shutdown");
    assert_eq!(frames.tap_count(), 0, "nothing sends after shutdown");
}

#[tokio::test]
async fn bad_config_is_refused_with_the_key() {
    let (store, _writer) = common::store();
    let (_stop, rx) = shutdown();
    let addr = "127.0.0.1:9".parse().unwrap();
    let mut d = DestinationConfig::unicast(addr, AvatarId(0));
    d.decimation = 0;
    let config = UdpConfig {
        destination: vec![d],
        ..UdpConfig::default()
    };
    let err = UdpStream::start(Arc::clone(&store), &config, &rx).unwrap_err();
    assert!(
        matches!(&err, UdpError::Config { key, .. } if key == "udp.destination[0].decimation"),
        "{err}"
    );
    // An avatar the store does not have.
    let config = UdpConfig {
        destination: vec![DestinationConfig::unicast(addr, AvatarId(5))],
        ..UdpConfig::default()
    };
    assert!(matches!(
        UdpStream::start(Arc::clone(&store), &config, &rx),
        Err(UdpError::Store(_))
    ));
}

#[test]
fn config_reads_from_toml() {
    let config: UdpConfig = toml::from_str(
        r#"
        listen = "127.0.0.1:39600"
        allow = ["127.0.0.0/8", "192.168.1.0/24"]
        lease_seconds = 20
        max_datagram_bytes = 1200

        [[destination]]
        address = "127.0.0.1:39601"
        fields = ["orientation"]
        decimation = 2

        [[destination]]
        address = "239.255.42.99:39601"
        avatar = 1
        ttl = 2
        interface = "127.0.0.1"
        max_rate_hz = 30
        "#,
    )
    .unwrap();
    config.validate().unwrap();
    assert_eq!(config.allow.len(), 2);
    assert_eq!(config.destination[0].fields, vec![Field::Orientation]);
    assert_eq!(config.destination[1].ttl, Some(2));
    assert_eq!(config.destination[1].avatar, AvatarId(1));
    assert!(
        toml::from_str::<UdpConfig>("lease = 3").is_err(),
        "unknown keys are errors"
    );
    let bad: UdpConfig =
        toml::from_str("[[destination]]\naddress = \"239.1.2.3:5\"\ninterface = \"eth0\"").unwrap();
    assert!(bad.validate().is_err());
}
